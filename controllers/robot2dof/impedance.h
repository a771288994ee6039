/* Linear impedance control with gravity compensation of the 2-DOF robot, in C for speed; the structure (Fig. 7 of
 * Herzig et al. 2018 is not in the text) and why are in impedance.py. */
#ifndef ROBOT2DOF_IMPEDANCE_H
#define ROBOT2DOF_IMPEDANCE_H

#include "control.h"

#define IMPEDANCE_GAIN_FIELDS(X)                                                                                    \
    X(force_gain, 1)            /* 1/s, inner force loop, proportional */                                           \
    X(force_integral, 1)        /* 1/s^2, inner force loop, integral */                                             \
    X(stiffness_gain, 1)        /* 1/s, pneumatic stiffness loop (eqs. 36, 52) */                                   \
    X(gravity_compensation, 1)  /* 1: add G(q) of the linkage, 0: not */                                            \
    X(friction_compensation, 1) /* 1: add the model's F_f(v), 0: not */

#define IMPEDANCE_STATE_FIELDS(X) X(integral, 2) /* N s, of the force errors of cylinders 1, 2 */

#define ROBOT_STRUCT_FIELD(name, count) double name[count];
typedef struct {
    IMPEDANCE_GAIN_FIELDS(ROBOT_STRUCT_FIELD)
} ImpedanceGains;
typedef struct {
    IMPEDANCE_STATE_FIELDS(ROBOT_STRUCT_FIELD)
} ImpedanceState;
#undef ROBOT_STRUCT_FIELD

int impedance_evaluate(const RobotModel *m, const ImpedanceGains *g, const ImpedanceState *s, const RobotInputs *in,
                       RobotOutputs *out);
int impedance_step(const RobotModel *m, const ImpedanceGains *g, ImpedanceState *s, const RobotInputs *in,
                   double dt, RobotOutputs *out);

#endif
