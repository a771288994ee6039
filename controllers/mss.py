"""Multiple-sliding-surface force controller with a two-segment line model (Turkseven & Ueda 2017, IV-V).

The step is compiled C (controllers/native/mss.c and estimators.c, one call per sample through
controllers.native_lib); this module is its Block and its documentation.  Lines are per side (lengths and
diameters of lines A and B may differ): the observer runs each side with its own line, eq. 24 averages the two
sides' A_t/L_t, f and V_c, and eq. 32 takes each side's V_L/2 as its valve-port volume.

Line observer (eqs. 13-18).  Each side i is two isothermal control volumes: the valve half of the line (volume
V_L/2, pressure P_vi, *measured*) and the actuator half plus the chamber (V_ci = V_pi + V_L/2, pressure P_ci).
The air column between them carries the mass flow mdot_ci:

    d(P_ci V_ci)/dt = mdot_ci R T                                                      (14), mass form (18)
    d mdot_ci/dt   = (P_vi - P_ci) A_t/L_t - f(mdot_ci, P_vi, P_ci) mdot_ci             (13)
    f = (mu/(rho D^2)) (32 + 0.158 Re^(3/4)),  Re = 4|mdot|/(pi D mu),  rho = (P_vi + P_ci)/(2 R T)   (16), (17)

driven by the measured valve pressures and the measured piston position (through V_ci); states P_ci V_ci and
mdot_ci as in eq. 18.  Between two samples the valve pressure and the position are interpolated linearly and the
model is integrated in ``observer_substeps`` steps of symplectic Euler with the friction implicit (its
coefficient taken at the start of the sample)
(mdot' = (mdot + h (P_v - P_c) A_t/L_t)/(1 + h f), then (P V)' = P V + h R T mdot'): unconditionally stable in the
friction, energy-preserving in the lossless part.  f is the C function of the plant library with the paper's
friction model (models/line.c line_friction_coefficient) by default, which over-estimates friction (ERRATA) on
purpose.

Controller (eqs. 24-33).  Design model (27), h_bar the quasi-static averaged line coefficient (24):

    dF_E/dt = h_bar (F_V - F_P) - G + d1,        h_bar = R T A_t / (f_bar V_bar L_t)
    dF_V/dt = psi_T(V_L/2, V_L/2) C - R T (mdot_c1 A1 - mdot_c2 A2)/(V_L/2) + d2

with F_V = P_v1 A1 - P_v2 A2 (measured valve force, 26), F_P = P_c1 A1 - P_c2 A2 and G of eq. 6 (chamber
volumes V_ci = V_pi + V_L/2; the inertia terms M z''' + B z'' are off by default, see controllers.smc).

* Which F_P (ERRATA): F_P is the observer's, P_c1_hat A1 - P_c2_hat A2.  F_P from the load cell through eq. 4
  would close a loop of gain ~1 through the resonant line (it chatters at the line's half-wave mode).
* Virtual input, eq. 30 rearranged:

      F_Vd = F_P + (dF_D/dt + G + kp1 e1 + ki1 w1) / h_bar,      e1 = F_D - F_E,  w1 = int e1

  The paper adds ``kp1 e1 + ki1 w1`` outside the division by h_bar; substituting that into (27) gives
  de1/dt = -h_bar (kp1 e1 + ki1 w1) + h_bar e2, not its eq. 31.  Dividing the feedback by h_bar gives eq. 31 as
  printed, de1/dt = -kp1 e1 - ki1 w1 + h_bar e2, so the designed force poles do not move with h_bar (which
  changes tenfold with the flow regime through f and with the line length).  kp1 is then in 1/s, ki1 in 1/s^2.
  F_Vd is limited to what supply and exhaust can produce, and w1 is frozen while it is limited.
* Line inertia (ERRATA on eq. 24; option ``line_inertia``, default 1): eq. 22 keeps a term
  -(d mdot_c/dt) R T/(f V_c) that the paper drops ("the inertia of the air is neglected").  Without it the
  model between F_V and F_P is still second order, Phi' + f Phi = f h_bar (F_V - F_P) for the flow force rate
  Phi = R T (A1 mdot_c1/V_c1 - A2 mdot_c2/V_c2), and eq. 30 leaves a lag 1/(1 + s/f) in the outer loop: with
  f ~ 10 1/s (laminar) it sits below the force poles and the loop rang (2 m: unstable).  Restoring the term on
  the desired trajectory Phi_d = dF_D/dt + G + kp1 e1 + ki1 w1 gives

      F_Vd = F_P + (Phi_d + (dPhi_d/dt + kphi (Phi_d - Phi)) / f_bar) / h_bar    (line_inertia = 1; 0: eq. 30)

  which makes Phi converge to Phi_d at the rate f_bar + kphi in the averaged model: a third surface on the flow
  force rate Phi = R T (A1 mdot_c1/V_c1 - A2 mdot_c2/V_c2), taken from the observer's flows.  With kphi = 0 the
  rate is the friction rate f_bar alone, which falls with pressure (f ~ 1/rho): at the valve's null pressure
  (~4.5 bar) the 2 m loop drifted into a slow oscillation; the tuning rule sets kphi = omega_L.  dPhi_d/dt is a filtered derivative
  with its own cut-off ``lead_cutoff_hz`` (the tuning rule puts it at the model's line mode omega_L: above it the
  two-segment model does not describe the line, and the lead would only amplify the line's higher modes).
* k_i1 (ERRATA): with the observer's F_P inside F_Vd, F_E is the integral of kp1 e1 + ki1 w1 on the design
  model, so ki1 makes the loop type 2 (second integrator): zero error on ramps, but a zero at -ki1/kp1 and an
  overshoot on steps (13.5 % for the double pole of the tuning rule, the same as the SMC's).
* Valve command, eq. 32, with psi_T(V_L/2, V_L/2) (ERRATA: eq. 8 with both chamber volumes replaced by V_L/2):

      C = (dF_Vd/dt + kp2 e2 + ki2 w2 + R T (mdot_c1 A1 - mdot_c2 A2)/(V_L/2)) / psi_T(V_L/2, V_L/2),
      e2 = F_Vd - F_V, w2 = int e2

  giving de2/dt = -kp2 e2 - ki2 w2 on the design model (33).  psi uses the measured valve pressures; the flows
  mdot_ci are the observer's.

Lyapunov function (the paper's eq. 34 weights the integrals so that the cross terms in w do not cancel; the
weights below make them cancel exactly):

    L = e1^2/2 + ki1 w1^2/2 + c (e2^2/2 + ki2 w2^2/2),   dL/dt = -kp1 e1^2 + h_bar e1 e2 - c kp2 e2^2 (+ d terms)

negative definite for c > h_bar^2/(4 kp1 kp2) (Young's inequality as in eqs. 36-39).  The tests check it on a
simulation of the two-segment model (eqs. 13-18, of which (27) is the reduction) with a rigid environment.

Valve inversion: as the SMC (controllers.smc), with its leak compensation.  Observer friction: eq. 16 by default
(``observer_friction = 1``); 0 selects the plant's laminar/Blasius blend, 2 laminar only, -1 the plant's own
steady law (its parameter ``line_friction``).  Eq. 16 over-estimates friction on purpose (ERRATA: at Re ~ 1000
the added turbulent term nearly doubles the laminar one); the quasi-static lag of the chamber behind the valve,
f V_c L/(R T A_t), grows with it.  Against the plant's blended friction that costs the observer its accuracy at
low frequency: at 0.5 Hz on 5-10 m it lags the true chamber pressure by 12-28 ms and its MSE is 10-18x the
standard model's; with the plant's law (-1) it lags ~1 ms and is 4-16x better than the standard model
(replayed on the same records; tests/test_controllers.py checks the 10 m / 2 Hz case).

Inner loop (eq. 32) at the sample scale: the valve port of a distributed line answers a change of valve flow
within one sample with its characteristic impedance c/A_t, L/(2 c T_s) times more than the V_L/2 node of the
design model; the tuning rule keeps kp2 <= c/L, and ``port_filter_hz`` (bilinear low-pass of the valve force in
the loop, with a zero at the Nyquist frequency) removes the aliased high line modes (controllers.tuning, item 4).

Known limitations, measured on actuator.fmu: the internal loop F_V -> observer -> F_P -> F_Vd has unit gain at
DC and is lightly damped at the observer's line mode; the derivative cut-off at the line's half-wave mode and
the kphi surface (controllers.tuning, items 6-7) are what keep it stable at the valve's null pressure.  On short
lines that loop is fast and the method does not apply: the MSS takes lines of 2-100 m (LINE_RANGE_REASON; the
plant FMU and the SMC take 0.01-100 m).

Options added to the paper's laws, the same for both controllers (env_stiffness, prediction_s, preview_s,
integral_band, reference_rate_limit, prefilter_hz, feedforward_scale, volume_scale): controllers/native/shaping.h;
their values: controllers.tuning, item 8.

Derivatives (dF_D/dt, dF_Vd/dt, z', z'', z''') by first-order filtered differentiators at ``cutoff_hz`` (50 Hz in
the paper), Tustin (controllers/native/filters.h).
"""

from __future__ import annotations

from typing import Any, Mapping

from . import tuning
from .native_lib import NativeController

__all__ = ["MultipleSurfaceController", "LINE_RANGE_REASON"]

LINE_RANGE_REASON = (
    " of the MSS: its two-segment line model is for long lines (the paper's 2-10 m); below 2 m the loop through"
    " the observer's line mode does not settle (measured on actuator.fmu: 1.5 m overshoots a step 190-210 %, 1 m"
    " holds a 22 Hz oscillation, 0.5 m saturates the valve). The SMC (kind = \"smc\") takes the plant's whole"
    " range, down to 0.01 m")


class MultipleSurfaceController(NativeController):
    """Cascaded (multiple sliding surface) force control on the two-segment line model, sections IV-V.

    Gains (:meth:`gain_specs` lists them with units and ranges): ``kp1`` (1/s), ``ki1`` (1/s^2), ``kp2`` (1/s),
    ``ki2`` (1/s^2), ``cutoff_hz``, ``lead_cutoff_hz`` (Hz), ``kphi`` (1/s), options ``inertia_terms``,
    ``line_inertia``, ``leak_compensation`` (0/1), ``observer_friction`` (0/1/2), ``observer_substeps`` (1..100).
    and the options of controllers/native/shaping.h.  Missing gains: the tuning rule's (:meth:`default_gains`).
    """

    plant = "actuator"
    kind = "mss"
    description = ("multiple-sliding-surface force control with the two-segment line observer "
                   "(Turkseven & Ueda 2017, eqs. 13-33)")
    PAPER_OPTIONS = {**NativeController.PAPER_OPTIONS, "port_filter_hz": 0.0}
    NARROWED = {"line_length": (2.0, 100.0, LINE_RANGE_REASON)}

    def resolve_gains(self, gains: dict) -> dict:
        """``observer_friction = -1``: the plant's steady friction law (``line_a_friction``, ``line_b_friction``;
        the observer runs one law on both sides)."""
        if gains.get("observer_friction") == -1:
            laws = {int(self.plant_data[f"line_{side}_friction"]) for side in "ab"}
            if len(laws) > 1:
                raise ValueError(f"gain observer_friction = -1 (the plant's law) needs one law on both lines, but "
                                 f"line_a_friction and line_b_friction are {sorted(laws)}")
            gains = dict(gains, observer_friction=laws.pop())
        return gains

    @classmethod
    def default_gains(cls, plant: Mapping[str, Any] | None, sample_time: float = 1e-3) -> dict:
        """The gains of the tuning rule (controllers.tuning) for this plant and sample time."""
        return tuning.default_gains(plant, cls.kind, sample_time)
