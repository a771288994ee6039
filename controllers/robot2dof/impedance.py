"""Linear impedance control with gravity compensation for the 2-DOF robot (Herzig et al. 2018, section 7, the
comparison controller). The law runs in C (controllers/robot2dof/impedance.c); this module is its block and the
record of its structure.

Fig. 7 (its architecture) is an image that the text does not describe beyond "a classical linear impedance
controller without force sensor ... with gravity compensation" which, unlike the backstepping controller, "does
not take into account the nonlinear inertial dynamic", and whose pneumatic stiffness tracking is "similar". The
structure chosen, and why:

1. Outer law, a Cartesian spring-damper through J^T (Hogan's impedance without inertia shaping):
       F = K (p_d - p) + D (dp_d/dt - dp/dt),   tau = J^T F + G(q) + F_f(v)
   with K = diag(K_clx, K_cly), the measured end-effector position p and velocity J v, G the linkage's exact
   gravity term (eq. 9, both joints), F_f the friction model of the backstepping controller (option
   ``friction_compensation``, default on, so that the two controllers see the plant alike). D = J^-T diag(B_cl1,
   B_cl2) J^-1: the joint damping is then B_cl, the same closed-loop damping the backstepping controller is given
   (eqs. 61-62), so one scenario value means the same for both. Statically tau = J^T K (p_d - p) + G: the
   displacement under a load F_ext is exactly K^-1 F_ext at the loaded pose (J^T at the measured pose), so its
   Cartesian stiffness is K in every direction; the backstepping controller's is K only at the unloaded pose
   (eq. 67 is not conservative, section 7.2).
2. Inner loop, a linear force loop on the A-T model (eq. 16): q_mA = l/(2krT) (K_pneu v - C_F z - K_iF int z),
   z = F_pneu - (F_pext + tau), i.e. the model's -K_pneu v cancelled and a PI on the force error. There is no
   feed-forward of the reference's rate and no inertial term: that is what makes it "linear" and the
   difference to backstepping, whose dF*/dt carries the inertial dynamics. Gains: the backstepping's C3 = 150 1/s
   and Ki3 = 1500 1/s^2.
3. Pneumatic stiffness: the same pressurization law q_mT (eqs. 36, 52) with C4 = 200 1/s -- "both controllers have
   similar accuracy" on stiffness tracking (section 7.1) because the stiffness loop is the same.
4. Chamber flows by the inverse of eq. 14 and the same valve inversion as the backstepping controller
   (controllers/robot2dof/control.c); force-error integrals frozen while a valve is saturated.
"""

from __future__ import annotations

from .block import RobotController
from .tuning import IMPEDANCE_GAINS

__all__ = ["ImpedanceController"]


class ImpedanceController(RobotController):
    """Linear Cartesian impedance with gravity compensation and an inner force/stiffness loop, C step.

    Args:
        plant: physical parameters named as the robot2dof FMU's (defaults: the FMU's).
        gains: force_gain (1/s), force_integral (1/s^2), stiffness_gain (1/s), gravity_compensation and
            friction_compensation (0 or 1), polytropic_exponent; None: the defaults of controllers.robot2dof.tuning.
        sample_time: controller period, s.
        reference: the task (controllers.robot2dof.references.RobotReference, or anything with ``values(t)``);
            None: the reference signals are inputs (controllers.robot2dof.block).
        task: the task as a scenario's [controller] keys (controllers.robot2dof.references.TASK_KEYS), instead
            of ``reference``.
    """

    kind = "impedance"
    description = "linear Cartesian impedance with gravity compensation, inner force and stiffness loops"
    GAINS = IMPEDANCE_GAINS
    _c_kind = "impedance"
    _gain_struct, _state_struct = "ImpedanceGains", "ImpedanceState"

    def _fill_gains(self, c, g):
        for name in ("force_gain", "force_integral", "stiffness_gain", "gravity_compensation",
                     "friction_compensation"):
            getattr(c, name)[0] = g[name]
