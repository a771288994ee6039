/* Backstepping position + pneumatic stiffness control of the 2-DOF robot (Herzig et al. 2018, sections 5-6), in C
 * for speed; the derivation and every deviation from the paper are in backstepping.py. */
#ifndef ROBOT2DOF_BACKSTEPPING_H
#define ROBOT2DOF_BACKSTEPPING_H

#include "control.h"

#define BACKSTEPPING_GAIN_FIELDS(X)                                                                                 \
    X(C3, 1)          /* 1/s, force error gain of cylinder 2 (eq. 31) */                                            \
    X(C4, 1)          /* 1/s, stiffness error gain of cylinder 2 (eq. 36) */                                        \
    X(Ki3, 1)         /* 1/s^2, force error integral gain of cylinder 2 */                                          \
    X(C7, 1)          /* 1/s, force error gain of cylinder 1 (eq. 47) */                                            \
    X(C8, 1)          /* 1/s, stiffness error gain of cylinder 1 (eq. 52) */                                        \
    X(Ki7, 1)         /* 1/s^2, force error integral gain of cylinder 1 */                                          \
    X(joint_gains, 4) /* 1/s, C1, C2, C5, C6 given directly; all 0: from K_cl and B_cl (eqs. 63, 67) each sample */ \
    X(gravity_joint2, 1) /* 1: the linkage's gravity on joint 2 in F*_pneu2; 0: none, as eq. 27 (the paper) */

#define BACKSTEPPING_STATE_FIELDS(X) X(integral, 2) /* N s: z7i (cylinder 1), z3i (cylinder 2) */

#define ROBOT_STRUCT_FIELD(name, count) double name[count];
typedef struct {
    BACKSTEPPING_GAIN_FIELDS(ROBOT_STRUCT_FIELD)
} BacksteppingGains;
typedef struct {
    BACKSTEPPING_STATE_FIELDS(ROBOT_STRUCT_FIELD)
} BacksteppingState;
#undef ROBOT_STRUCT_FIELD

/* The control law at the inputs, without advancing the integrals. Nonzero: 1 the measured pose or 2 the reference
 * is outside the linkage's regular range (outputs not written). */
int backstepping_evaluate(const RobotModel *m, const BacksteppingGains *g, const BacksteppingState *s,
                          const RobotInputs *in, RobotOutputs *out);

/* One controller sample: evaluate, then integrate the force errors over dt (s), except on a cylinder whose valve
 * is saturated (anti-windup). */
int backstepping_step(const RobotModel *m, const BacksteppingGains *g, BacksteppingState *s, const RobotInputs *in,
                      double dt, RobotOutputs *out);

#endif
