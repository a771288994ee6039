"""Backstepping position + pneumatic stiffness control of the 2-DOF robot (Herzig et al. 2018, sections 4-6).

The law runs in C (controllers/robot2dof/backstepping.c, one call per sample); this module is its Python block and
the record of its derivation. Symbols as in the paper; cylinder 2 (horizontal, y2) is steps 1-4, cylinder 1
(vertical, y1) steps 5-8; r2 = y2 + k2, m1 = M r2^2/(d6^2 cos theta5).

Control model (section 4). Chambers: eq. 13 (polytropic k, temperature T, volumes S L(y) without dead volume);
with F_pneu (eq. 8), K_pneu (eq. 15) and the A-T flows (eq. 14) it is eq. 16, whose second line was re-derived
from eqs. 13 and 15 (it holds as printed; tests/test_robot_control.py checks it numerically). Mechanics: eq. 18
with the Coriolis factor 2 of eq. 18 and Appendix A (the true Lagrangian gives exactly 2 v1 v2 / r2 in v1', at
every theta5; eqs. 43/44 print 1 -- ERRATA):

    v2' = (F_pneu2 - F_pext2 - F_f2) / M                                               (eq. 27, no gravity)
    v1' = (F_pneu1 - F_pext1 - F_f1) / m1 - 2 v1 v2 / r2 + g d6 sin(theta1) / r2        (eq. 18)

Friction F_fi = F_ci tanh(v_i / v_ci) + F_vi v_i: the paper's sign() smoothed with the plant's own width (FMU
parameter cylinder<i>_smoothing_velocity), so that its derivative exists; F_f' = F_c/v_c sech^2 + F_v enters the
rates below where the paper has only the viscous b2 = F_v2 (eqs. 30/31; ERRATA: b2 is F_v2).

Cylinder 2, steps 1-3 (eqs. 23-31). z1 = y2 - y_d2, z2 = v2 - v_d2 + C1 z1,
    F*_pneu2 = F_pext2 + F_f2 + M (a_d2 + (C1^2 - 1) z1 - (C1 + C2) z2)                              (eq. 28)
gives z2' = z3/M - z1 - C2 z2 with z3 = F_pneu2 - F*_pneu2. With V1 = (z1^2 + z2^2 + z3^2 + Ki3 z3i^2)/2,
V1' = -C1 z1^2 - C2 z2^2 + z3 (z2/M + z3' + Ki3 z3i); z3' = 2krT q_mA2/l2 - K_pneu2 v2 - dF*_pneu2/dt, so
    q_mA2 = l2/(2krT) (dF*_pneu2/dt + K_pneu2 v2 - C3 z3 - Ki3 z3i - z2/M)
    dF*_pneu2/dt = F_f2' v2' + M (j_d2 + (C1^2 - 1)(z2 - C1 z1) - (C1 + C2)(z3/M - z1 - C2 z2))
which is eq. 31 term by term (f0..f4) and gives V1' = -C1 z1^2 - C2 z2^2 - C3 z3^2 (eq. 33).

Step 4 (eqs. 34-36): q_mT2 of eq. 36 makes z4' = -C4 z4 for z4 = K_pneu2 - K*_pneu2.

Cylinder 1, steps 5-7 (eqs. 39-49, re-derived). z5 = y1 - y_d1, z6 = v1 - v_d1 + C5 z5 (eqs. 39-42). With
P = M r2/(d6^2 cos theta5) (so m1 = P r2) and w = a_d1 + (C5^2 - 1) z5 - (C5 + C6) z6,
    F*_pneu1 = F_pext1 + F_f1 + P (2 v1 v2 - g d6 sin(theta1) + r2 w)                               (eq. 44)
gives z6' = z7/m1 - z5 - C6 z6 (eq. 46, first line: d6^2 cos theta5 / (M r2^2) = 1/m1). Deviations:
* eq. 44's Coriolis term carries the factor 2 of the model (see above);
* eq. 48's weights C5, C6, C7 leave cross terms C5 z5 z6 - C6 z5 z6 in V3' (ERRATA); with unit weights,
  V3 = (z5^2 + z6^2 + z7^2 + Ki7 z7i^2)/2, V3' = -C5 z5^2 - C6 z6^2 + z7 (z6/m1 + z7' + Ki7 z7i), and
      q_mA1 = l1/(2krT) (dF*_pneu1/dt + K_pneu1 v1 - C7 z7 - Ki7 z7i - z6/m1)                        (eq. 47)
  gives V3' = -C5 z5^2 - C6 z6^2 - C7 z7^2 (eq. 49). The cross term is z6/m1 = d6^2 cos theta5 z6/(M r2^2):
  eq. 47 prints d6 where d6^2 belongs (ERRATA);
* Appendix A is replaced by the exact time derivative of eq. 44 along the control model, with B the bracket:
      dF*_pneu1/dt = F_f1' v1' + P' B + P B'
      P'  = M v2/(d6^2 cos theta5) + M r2 sin(theta5) theta5' v1/(d6^2 cos^2 theta5),
            theta5' = (r4^2 + d3^2 - d6^2)/(2 r4^2 d6 cos theta5)   (d/dr4 of eq. 2's theta5)
      B'  = 2 (v1' v2 + v1 v2') - g d6 cos(theta1) theta1' v1 + v2 w + r2 w',   theta1' = -1/(d6 cos theta5)
      w'  = j_d1 + (C5^2 - 1)(v1 - v_d1) - (C5 + C6)(v1' - a_d1 + C5 (v1 - v_d1))
  with v1', v2' of the control model above (Appendix A adds gravity and a centrifugal term to v2' that the
  control model does not have, and drops the sin(theta5) of d(1/cos theta5)/dt). tests/test_robot_control.py
  checks it against a central difference of eq. 44 along the control model.

Step 8 (eqs. 50-52): q_mT1 with the sign of eq. 36: + 2 y1 q_mA1/l1 (eq. 52 prints -, ERRATA; it follows from
eq. 16, whose q_mA term is -B1 y q_mA with B1/B2 = 2/l).

With V = V1 + V2 + V3 + V4, V' = -sum C_i z_i^2 on the control model for gains held constant (eq. 56); the test
checks this identity at random states.

Gains (section 6). C3, C4, Ki3, C7, C8, Ki7: the paper's 150, 200, 1500, 150, 200, 1500 ("K_i8" is K_i7,
ERRATA). C1, C2, C5, C6 from the desired joint stiffness and damping by eq. 63 (roots of eqs. 60, 62:
m (C_a C_b + 1) = K_cl, m (C_a + C_b) = B_cl; the larger root is C1, C5 as printed), with the joint stiffness
from the Cartesian one by eq. 67, both evaluated at the measured pose every sample, as is m1. Their rates are
left out of the dF*/dt above, as in the paper (at a constant pose they vanish). Below the damping bound of eq. 64
the pair is made critically damped; K_cl <= m keeps the smaller root at 1e-3 1/s (tuning.py refuses such gains up
front at the reference pose).

Gravity on joint 2 (option ``gravity_joint2``, default off: the paper's law). The control model of cylinder 2 (eq.
27, M v2' = F_pneu2 - F_pext2 - F_f2) has no gravity, but the linkage's y_c depends on y2 (eq. 4), so gravity has a
component on joint 2: G2 = -0.28 N at the section 7.2 pose (0.35, -0.005) m, -1.95 N at (0.3, -0.03) m on the
section 7.1 path. The law leaves a joint-2 offset -G2/K_cl2 there: 0.14 mm statically at 7.2's pose (cancels in
Table 4's displacements), 0.9-1 mm along 7.1's path, where the impedance controller (exact gravity) has none. With the
option, F*_pneu2 of eq. 28 carries the linkage's static G2(q) (its rate is left out of dF*_pneu2/dt: it is
G2' = dG2/dq v, small at these speeds).

Joint references: eq. 4 at the Cartesian reference; their first three derivatives by central differences of eq.
4 along the reference's cubic Taylor expansion (control.h robot_joint_reference). Chamber flows: the inverse of
eq. 14. Valves: ISO 6358 of the plant's table, one working port per chamber, the closed edge's leak included
(control.c robot_valve_command; every valve function is the plant's models/valve.c). The force-error integrals
are frozen while a valve of that cylinder is saturated (anti-windup; not in the paper).
"""

from __future__ import annotations

from .block import RobotController
from .tuning import BACKSTEPPING_GAINS

__all__ = ["BacksteppingController"]


class BacksteppingController(RobotController):
    """Backstepping position + pneumatic stiffness control (Herzig et al. 2018, eqs. 14-67), C step.

    Args:
        plant: physical parameters named as the robot2dof FMU's (defaults: the FMU's).
        gains: C3, C4, Ki3, C7, C8, Ki7 (1/s, 1/s^2), polytropic_exponent (k of eq. 13), joint_gains
            ([C1, C2, C5, C6] in 1/s, or all 0: from K_cl, B_cl by eqs. 63/67), gravity_joint2 (1: the
            linkage's gravity on joint 2 in F*_pneu2, which eq. 27 omits; default 0, the paper's law); None: the
            paper's.
        sample_time: controller period, s.
        reference: the task (controllers.robot2dof.references.RobotReference, or anything with ``values(t)``);
            None: the reference signals are inputs (controllers.robot2dof.block).
        task: the task as a scenario's [controller] keys (controllers.robot2dof.references.TASK_KEYS), instead
            of ``reference``.
    """

    kind = "backstepping"
    description = "backstepping position + pneumatic stiffness control (Herzig et al. 2018, eqs. 14-67)"
    GAINS = BACKSTEPPING_GAINS
    _c_kind = "backstepping"
    _gain_struct, _state_struct = "BacksteppingGains", "BacksteppingState"

    def _fill_gains(self, c, g):
        for name in ("C3", "C4", "Ki3", "C7", "C8", "Ki7"):
            getattr(c, name)[0] = g[name]
        c.joint_gains[:] = g["joint_gains"]
        c.gravity_joint2[0] = g["gravity_joint2"]
