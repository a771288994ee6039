/* Closed-chain 2-DOF mechanism of Herzig et al. (2018), sections 2-3: two prismatic actuated joints (the
 * cylinders), two passive revolute joints and a cut joint, a point payload M at the end effector O2.
 *
 *   cylinder 2 (horizontal): its rod is the arm, r2 = y2 + k2 from the pivot O to O2, at angle theta1 from -y
 *   cylinder 1 (vertical):   r4 = y1 + k1 closes the triangle O-A-B (|OA| = d3, |OB| = d6) and sets theta1
 *
 *   eq. 2:  sin(theta1 - gamma3) = (d3^2 + d6^2 - r4^2) / (2 d3 d6)
 *   eq. 3:  x_c = r2 sin(theta1),  y_c = -r2 cos(theta1)          (gravity along -y)
 *   eq. 10: y_i in [-l_i/2, l_i/2] is the piston position of cylinder i (0 at mid-stroke)
 *
 * Joint vector q = (y1, y2), velocities (v1, v2). Dynamics (Lagrange, point mass, eqs. 5-9 re-derived):
 *   T = M/2 (r2'^2 + r2^2 th1'(r4)^2 r4'^2),  V = M g y_c
 *   Mq q'' + C(q, q') + G(q) = f + J^T F_ext
 * with th1' = dtheta1/dr4 = -r4 / (d3 d6 cos(theta1 - gamma3)) = -1 / (d6 cos(theta5)) and
 *   Mq = diag(M r2^2 th1'^2 + m_rod1, M + m_rod2)
 *   C  = (2 M r2 r2' th1'^2 r4' + M r2^2 th1' th1'' r4'^2,  -M r2 th1'^2 r4'^2)
 *   G  = (M g r2 sin(theta1) th1',  -M g cos(theta1))
 * f = forces of the cylinders on their rods along the extension (pneumatic, friction, end stops: models/cylinder.c),
 * F_ext the external force on O2 in the base frame, J = d(x_c, y_c)/d(y1, y2) (eq. 65). The pistons and rods
 * (m_rod, zero in the paper's model) move along their joints.
 *
 * The cylinders' end stops hold the joints within the strokes; linkage_check refuses geometries whose singular
 * configurations (flat triangle: cos(theta5) = 0, or r2 = 0) lie within 10 % of a stroke beyond the limits. */
#ifndef LINKAGE2DOF_H
#define LINKAGE2DOF_H

#include <stddef.h>

typedef struct {
    double d3, d6;            /* m, |OA| (pivot to the fixed joint of cylinder 1) and |OB| (to its joint on the arm) */
    double gamma3;            /* rad, angle of OA (Table 2) */
    double k1, k2;            /* m, r4 = y1 + k1, r2 = y2 + k2 (eq. 10) */
    double stroke1, stroke2;  /* m, l1, l2: y_i in [-l_i/2, l_i/2] */
    double mass;              /* kg, payload M at O2 */
    double rod_mass1, rod_mass2; /* kg, piston and rod moving along joint i (their rotation with the arm neglected) */
    double gravity;           /* m/s^2, along -y */
} LinkageParams;

/* Overrun beyond a stroke limit, as a fraction of the stroke, within which the geometry must stay regular: the
 * cylinders' end stops (models/cylinder.c) keep the overrun far below it. */
#define LINKAGE_OVERRUN_MARGIN 0.1

typedef struct {
    double theta1, theta3, theta5; /* rad, passive and cut joints (eq. 2) */
    double r2, r4;                 /* m */
    double dtheta1, ddtheta1;      /* dtheta1/dr4 (1/m), d2theta1/dr4^2 (1/m^2) */
    double xc, yc;                 /* m, end effector (eq. 3) */
    double jacobian[4];            /* row-major d(x_c, y_c)/d(y1, y2) (eq. 65) */
} LinkagePose;

typedef struct {
    double inertia[2];  /* kg, diagonal of Mq */
    double coriolis[2]; /* N, centrifugal and Coriolis terms C */
    double gravity[2];  /* N, G */
    double external[2]; /* N, J^T F_ext (eq. 66) */
} LinkageForces;

/* Check the parameters; on a problem write a message naming it and return nonzero. */
int linkage_check(const LinkageParams *p, char *message, size_t size);

/* Kinematics at q = (y1, y2): eqs. 2, 3, 7, 65. Nonzero when r4 or r2 is outside the regular range (no triangle,
 * or r2 <= 0); the pose is then not written. */
int linkage_pose(const LinkageParams *p, const double *q, LinkagePose *pose);

/* Inverse kinematics, eq. 4: joints q = (y1, y2) for the end effector at (x_c, y_c). Nonzero when the point is
 * not reachable by the branch of eq. 2 (|theta1 - gamma3| >= pi/2, or no triangle). */
int linkage_inverse(const LinkageParams *p, double xc, double yc, double *q);

/* The terms of eq. 5 at the pose and velocities v for the external force F_ext = (F_ex, F_ey) on O2; needs linkage_pose first. */
void linkage_forces(const LinkageParams *p, const LinkagePose *pose, const double *v, double F_ex, double F_ey,
                    LinkageForces *forces);

/* Joint accelerations of eq. 5 for cylinder forces f (N, end stops included) and the terms above. */
void linkage_accelerations(const LinkageForces *forces, const double *f, double *a);

/* End-effector velocity J v (m/s). */
void linkage_cartesian_velocity(const LinkagePose *pose, const double *v, double *velocity);

/* Kinetic plus gravitational energy (J) at (q, v); needs linkage_pose. */
double linkage_energy(const LinkageParams *p, const LinkagePose *pose, const double *v);

#endif
