"""Standard sliding-mode force controller (Turkseven & Ueda 2017, section III, eqs. 1-12).

The step is compiled C (controllers/native/smc.c, one call per sample through controllers.native_lib); this
module is its Block and its documentation.

Model ("standard", Fig. 2): each line is a dead volume lumped into its chamber, V_ci = V_pi + V_L,i, at one
homogeneous pressure P_ci; the valve flow fills it directly (eq. 1, isothermal):

    d(P_ci V_ci)/dt = mdot_vi R T                                                     (1), mass form

The block integrates this in the mass form (exact for any piston motion, no dV/dt needed) with the valve flow of
the command it sent, evaluated from the measured valve-port pressures through the same table and ISO 6358
function as the plant (models/valve.c).  That is the standard-model chamber-pressure estimate
(controllers.estimators.StandardModelEstimator runs it alone, e.g. on recorded data).

Force dynamics (eqs. 3-7): with F_E = F_P - P_atm A_p - M z'' - B z' (eq. 4) and eq. 1,

    psi_T(V_c1, V_c2) C = dF_E/dt + G,    psi_T = R T (psi_1 A1/V_c1 + psi_2 A2/V_c2)            (7), (8)
    G = P_c1 A1 dV_c1/dt / V_c1 - P_c2 A2 dV_c2/dt / V_c2 + M z''' + B z''                      (6)

where C is the signed conductance of the opened edges (the "control input u" of the paper) and psi_1, psi_2 >= 0
are the flows per conductance of the edges a command of that sign opens .
G, per ../shared/papers/ERRATA.md: the paper prints ``M z'' + B z'``, which is not a rate of force; differentiating eq. 4 gives
``M z''' + B z''``.  Those are the consistent terms (option ``inertia_terms = 1``), but the default leaves them
out (``inertia_terms = 0``, G = the two volume terms only), for both controllers.  Reason, checked in
simulation: with the load cell behind the moving mass (the plant's F_load is the environment spring), eq. 4 says
``M z''' + B z'' = dF_P/dt - dF_E/dt``; feeding it into the command feeds back dF_P/dt, the very rate the
command sets, with unit gain (closed only through the lag of the three cascaded 50 Hz differentiators), and the
loop chattered at full valve opening on the 10 m line.  The chamber pressures in G are the standard-model
estimates.

Control (eqs. 9-12): e = F_D - F_E (F_E the load cell), s = e + lambda int e, sat(s/phi) the boundary layer,

    C = (dF_D/dt + G + lambda e + k sat(s/phi)) / psi_T                                             (12)

which makes ds/dt = -k sat(s/phi) on the design model (7), so L = s^2/2 decreases: dL/dt = -k s sat(s/phi) <= 0.
The sign of the numerator picks the flow direction, hence which psi's enter psi_T; |C| goes through the inverse of
the valve table (smallest opening that reaches it; below the leak: 0).  Addition (``leak_compensation = 1``,
default, same in both controllers): the two edges a command leaves closed still leak at the table's row-1
conductance; their flow (same table, same pressures) is subtracted from the numerator before dividing by psi_T
(controllers/native/valve_inverse.h), so the command inverts the plant's four-edge valve and not
only its two open edges.  It matters where the needed conductance is a few times the leak (short lines).  psi uses the measured valve pressures
(Fig. 2 of the paper: "valve pressures are utilized to calculate the control input").

Derivatives (z', z'', z''' of the position, dF_D/dt) are taken by first-order filtered differentiators
(controllers/native/filters.h, Tustin, cut-off ``cutoff_hz``, 50 Hz in the paper).

Additions to the paper, both inactive in the linear regime: the integral of e is frozen while the valve is at full
opening in the direction the error asks for (anti-windup), and the estimated masses are kept positive.

Options added to the paper's laws, the same for both controllers (env_stiffness, prediction_s, preview_s,
integral_band, reference_rate_limit, prefilter_hz, feedforward_scale, volume_scale): controllers/native/shaping.h;
their values: controllers.tuning, item 8.  The standard model accepts the plant's whole line-length range.
"""

from __future__ import annotations

from typing import Any, Mapping

from . import tuning
from .native_lib import NativeController

__all__ = ["StandardSMC"]


class StandardSMC(NativeController):
    """Sliding-mode force control on the standard (lumped-line) model, eqs. 1-12.

    Gains (:meth:`gain_specs` lists them with units and ranges): ``lambda`` (1/s), ``k`` (N/s), ``phi`` (N),
    ``cutoff_hz`` (Hz), options ``inertia_terms``, ``leak_compensation`` (0/1) and those of
    controllers/native/shaping.h.  Missing gains: the tuning rule's (:meth:`default_gains`).  Plant and sample time: see controllers.native_lib.NativeController.
    """

    plant = "actuator"
    kind = "smc"
    description = "standard sliding-mode force control on the lumped-line model (Turkseven & Ueda 2017, eqs. 1-12)"

    @classmethod
    def default_gains(cls, plant: Mapping[str, Any] | None, sample_time: float = 1e-3) -> dict:
        """The gains of the tuning rule (controllers.tuning) for this plant and sample time."""
        return tuning.default_gains(plant, cls.kind, sample_time)
