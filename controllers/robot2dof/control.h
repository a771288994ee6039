/* What the two controllers of the 2-DOF robot share (Herzig et al. 2018, sections 4 and 6): the control model's
 * data, the pneumatic states F_pneu and K_pneu (eqs. 8, 15), the A-T transformation (eq. 14) and its inverse, the
 * pressurization law (eqs. 36, 52), the gains from the closed-loop stiffness and damping (eqs. 63, 67), joint
 * references from a Cartesian one (eq. 4) and the valve inversion (ISO 6358 through models/valve.c).
 *
 * Index conventions: cylinder i = 0 is the paper's cylinder 1 (vertical, y1, the linkage's first joint), i = 1 is
 * cylinder 2 (horizontal, y2). Chambers are ordered p1, n1, p2, n2 (P = cap side). Every struct below is plain
 * doubles after its first members, declared by one field list so that a binding can build it from the names the
 * library reports (robot_control_layout). SI units throughout. */
#ifndef ROBOT2DOF_CONTROL_H
#define ROBOT2DOF_CONTROL_H

#include <stddef.h>

#include "linkage2dof.h"
#include "valve.h"

/* X(name, count) */
#define ROBOT_MODEL_FIELDS(X)                                                                                       \
    X(area_p, 2)              /* m2, S_p1, S_p2 (cap side) */                                                       \
    X(area_n, 2)              /* m2, S_n1, S_n2 (rod side) */                                                       \
    X(coulomb, 2)             /* N, F_c1, F_c2 of the friction compensation */                                      \
    X(viscous, 2)             /* N s/m, F_v1, F_v2 */                                                               \
    X(friction_velocity, 2)   /* m/s, width of the tanh that smooths sign(v) in the compensation */                 \
    X(polytropic_exponent, 1) /* k of eq. 13 */                                                                     \
    X(gas_constant, 1)        /* r, J/(kg K) */                                                                     \
    X(temperature, 1)         /* T of eq. 13 and of the valve model, K */                                           \
    X(p_supply, 1)            /* Pa abs */                                                                          \
    X(p_atm, 1)               /* Pa abs */

/* Measurements and references, read every sample. */
#define ROBOT_INPUT_FIELDS(X)                                                                                       \
    X(y, 2)                   /* m, piston positions y1, y2 (eq. 10) */                                             \
    X(v, 2)                   /* m/s */                                                                             \
    X(p, 4)                   /* Pa abs, chambers p1 n1 p2 n2 */                                                    \
    X(position, 2)            /* m, Cartesian reference (x_cd, y_cd) */                                             \
    X(velocity, 2)            /* m/s, its derivatives (a C^3 reference, section 5) */                               \
    X(acceleration, 2)        /* m/s2 */                                                                            \
    X(jerk, 2)                /* m/s3 */                                                                            \
    X(stiffness_pneu, 2)      /* N/m, K*_pneu1, K*_pneu2 */                                                         \
    X(stiffness_pneu_rate, 2) /* N/(m s), their rates (a C^1 reference) */                                          \
    X(stiffness_cl, 2)        /* N/m, Cartesian closed-loop stiffness K_clx, K_cly */                               \
    X(damping_cl, 2)          /* N s/m, joint closed-loop damping B_cl1, B_cl2 */

/* What a step computes (the commands and, for recording, the internal variables). */
/* (u, stiffness, joint_ref first and together: the block's outputs, read in one go) */
#define ROBOT_OUTPUT_FIELDS(X)                                                                                      \
    X(u, 4)                   /* valve commands -1..1, chambers p1 n1 p2 n2 */                                      \
    X(stiffness, 2)           /* N/m, K_pneu1, K_pneu2 (eq. 15) */                                                  \
    X(joint_ref, 2)           /* m, y_d1, y_d2 */                                                                   \
    X(mass_flow, 4)           /* kg/s, chamber flows asked of the valves */                                         \
    X(flow_active, 2)         /* kg/s, q_mA1, q_mA2 (eq. 14) */                                                     \
    X(flow_pressurizing, 2)   /* kg/s, q_mT1, q_mT2 */                                                              \
    X(force_pneu, 2)          /* N, F_pneu1, F_pneu2 (eq. 8) */                                                     \
    X(force_ref, 2)           /* N, the pneumatic force asked for: F*_pneu1, F*_pneu2 */                            \
    X(force_ref_rate, 2)      /* N/s, its time derivative */                                                        \
    X(joint_ref_velocity, 2)  /* m/s */                                                                             \
    X(error, 8)               /* z1 .. z8 of section 5 (backstepping; the impedance fills z3, z4, z7, z8) */       \
    X(joint_gain, 4)          /* C1, C2, C5, C6 (eq. 63) */                                                         \
    X(stiffness_joint, 2)     /* N/m, K_cl1, K_cl2 (eq. 67) */                                                      \
    X(inertia_joint, 2)       /* kg, the control model's m1 = M r2^2/(d6^2 cos theta5) and M */                     \
    X(saturated, 4)           /* 1 where a valve command was clipped to +-1 */

#define ROBOT_STRUCT_FIELD(name, count) double name[count];
typedef struct {
    LinkageParams linkage; /* geometry, payload, gravity (strokes l1, l2 included) */
    ValveTable valve;      /* the table of all four valves */
    ROBOT_MODEL_FIELDS(ROBOT_STRUCT_FIELD)
} RobotModel;
typedef struct {
    ROBOT_INPUT_FIELDS(ROBOT_STRUCT_FIELD)
} RobotInputs;
typedef struct {
    ROBOT_OUTPUT_FIELDS(ROBOT_STRUCT_FIELD)
} RobotOutputs;
#undef ROBOT_STRUCT_FIELD

/* "Struct:field:count,..." for RobotModel (after linkage, valve), RobotInputs, RobotOutputs and the gain and
 * state structs of backstepping.h and impedance.h. */
const char *robot_control_layout(void);

/* Check the model; on a problem write a message naming it and return nonzero. */
int robot_model_check(const RobotModel *m, char *message, size_t size);

/* Pneumatic state of cylinder i from its chamber pressures (eqs. 8, 15; control model volumes S L(y)). */
typedef struct {
    double length_p, length_n; /* m, L_p = l/2 + y, L_n = l/2 - y */
    double force;              /* N, F_pneu = P_p S_p - P_n S_n */
    double force_atm;          /* N, F_pext = P_atm (S_p - S_n) */
    double stiffness;          /* N/m, K_pneu */
} Pneumatic;
void robot_pneumatic(const RobotModel *m, int i, double y, double p_p, double p_n, Pneumatic *out);

/* Smoothed Coulomb + viscous friction of cylinder i, F_f = F_c tanh(v/v_c) + F_v v, and dF_f/dv. */
double robot_friction(const RobotModel *m, int i, double v, double *slope);

/* dK_pneu/dt of eq. 16 for flows q_A, q_T. */
double robot_stiffness_rate(const RobotModel *m, int i, double y, double v, const Pneumatic *s, double q_A,
                            double q_T);

/* The pressurization flow q_T (eqs. 36, 52 with the sign of eq. 36, ERRATA): makes dz/dt = -gain z for the
 * stiffness error z = K_pneu - K*, given the active flow q_A. */
double robot_pressurizing_flow(const RobotModel *m, int i, double y, double v, const Pneumatic *s, double q_A,
                               double stiffness_ref, double stiffness_ref_rate, double gain);

/* Inverse of eq. 14: chamber flows (q_p, q_n) for (q_A, q_T). */
void robot_chamber_flows(const RobotModel *m, int i, double y, double q_A, double q_T, double *q_p, double *q_n);

/* Valve command -1..1 for a mass flow q (kg/s) into a chamber at pressure p through one working port (the other
 * vented): the plant's own ISO 6358 edges and table inverse (models/valve.c), the closed edge's leak included.
 * *saturated = 1 when the flow asked for is beyond full opening. */
double robot_valve_command(const RobotModel *m, double q, double p, int *saturated);

/* From (q_A, q_T) of both cylinders to the four chamber flows and valve commands (out->mass_flow, u, saturated;
 * also out->flow_active, flow_pressurizing). */
void robot_valve_commands(const RobotModel *m, const RobotInputs *in, const double *q_A, const double *q_T,
                          RobotOutputs *out);

/* Advance the force-error integrals (N s) of both cylinders by dt, each frozen while one of its valves is
 * saturated (anti-windup: the integral cannot help a valve that is already fully open). */
void robot_integrate(const RobotOutputs *out, const double *force_error, double dt, double *integral);

/* The two positive roots C_a >= C_b of eq. 63: m (C_a C_b + 1) = K and m (C_a + C_b) = B (eqs. 60, 62).
 * Returns 1 (and the critically damped or smallest admissible pair) when K <= m or B is below the bound of eq. 64. */
int robot_joint_gains(double stiffness, double damping, double inertia, double *c_a, double *c_b);

/* Diagonal of the joint stiffness J^T diag(K_x, K_y) J (eq. 67) at a pose. */
void robot_joint_stiffness(const LinkagePose *pose, const double *stiffness_cl, double *stiffness_joint);

/* Joint references (y_d1, y_d2) and their first three derivatives from the Cartesian reference: eq. 4 at the
 * reference and, for the derivatives, 5-point central differences of eq. 4 along the reference's cubic Taylor
 * expansion (exact for the given derivatives; h = 1 ms: truncation ~h^4, rounding ~eps/h^3 ~1e-8 m/s^3).
 * Nonzero when the reference leaves the workspace. */
int robot_joint_reference(const RobotModel *m, const RobotInputs *in, double *q, double *dq, double *ddq,
                          double *dddq);

#endif
