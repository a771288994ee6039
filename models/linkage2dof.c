#include "linkage2dof.h"

#include <math.h>

#include "require.h"

/* sin(theta1 - gamma3) of eq. 2 for a cylinder-1 length r4 */
static double triangle_sine(const LinkageParams *p, double r4) {
    return (p->d3 * p->d3 + p->d6 * p->d6 - r4 * r4) / (2.0 * p->d3 * p->d6);
}

int linkage_check(const LinkageParams *p, char *message, size_t size) {
    REQUIRE(p->d3 > 0.0, "linkage_d3 = %g m must be > 0", p->d3);
    REQUIRE(p->d6 > 0.0, "linkage_d6 = %g m must be > 0", p->d6);
    REQUIRE(p->stroke1 > 0.0, "cylinder1_stroke = %g m must be > 0", p->stroke1);
    REQUIRE(p->stroke2 > 0.0, "cylinder2_stroke = %g m must be > 0", p->stroke2);
    REQUIRE(p->mass > 0.0, "payload_mass = %g kg must be > 0", p->mass);
    REQUIRE(p->rod_mass1 >= 0.0 && p->rod_mass2 >= 0.0,
            "cylinder1_piston_mass = %g kg and cylinder2_piston_mass = %g kg must be >= 0", p->rod_mass1, p->rod_mass2);
    REQUIRE(p->gravity >= 0.0, "gravity = %g m/s2 must be >= 0", p->gravity);
    /* the regular range, with the overrun margin beyond each stroke limit */
    const double m1 = LINKAGE_OVERRUN_MARGIN * p->stroke1, m2 = LINKAGE_OVERRUN_MARGIN * p->stroke2;
    const double r4_lo = p->k1 - 0.5 * p->stroke1 - m1, r4_hi = p->k1 + 0.5 * p->stroke1 + m1;
    const double r2_lo = p->k2 - 0.5 * p->stroke2 - m2;
    REQUIRE(r2_lo > 0.0,
            "linkage_k2 = %g m: the arm r2 = y2 + k2 must stay > 0 down to y2 = -cylinder2_stroke/2 - %g m "
            "(end-stop margin), but reaches %g m", p->k2, m2, r2_lo);
    REQUIRE(r4_lo > fabs(p->d3 - p->d6) && r4_hi < p->d3 + p->d6,
            "linkage_k1 = %g m: cylinder 1 length r4 in [%g, %g] m (stroke plus end-stop margin) must stay within "
            "(|d3 - d6|, d3 + d6) = (%g, %g) m, where the triangle of eq. 2 is not flat",
            p->k1, r4_lo, r4_hi, fabs(p->d3 - p->d6), p->d3 + p->d6);
    return 0;
}

int linkage_pose(const LinkageParams *p, const double *q, LinkagePose *pose) {
    const double d3 = p->d3, d6 = p->d6;
    const double r4 = q[0] + p->k1, r2 = q[1] + p->k2;
    const double s = triangle_sine(p, r4);
    if (!(r4 > 0.0 && r2 > 0.0 && fabs(s) < 1.0)) return 1;
    const double c = sqrt(1.0 - s * s); /* cos(theta1 - gamma3) > 0 on the branch of eq. 2 */
    const double theta1 = p->gamma3 + asin(s);
    pose->theta1 = theta1;
    pose->theta3 = -asin((r4 * r4 + d3 * d3 - d6 * d6) / (2.0 * r4 * d3));
    pose->theta5 = asin((r4 * r4 + d6 * d6 - d3 * d3) / (2.0 * r4 * d6));
    pose->r2 = r2;
    pose->r4 = r4;
    /* d(theta1)/dr4 from eq. 2: c dtheta1 = -r4/(d3 d6); then d2(theta1)/dr4^2 with dc/dr4 = s r4 / (c d3 d6) */
    const double dtheta1 = -r4 / (d3 * d6 * c);
    pose->dtheta1 = dtheta1;
    pose->ddtheta1 = -(1.0 - r4 * r4 * s / (d3 * d6 * c * c)) / (d3 * d6 * c);
    const double st = sin(theta1), ct = cos(theta1);
    pose->xc = r2 * st;
    pose->yc = -r2 * ct;
    pose->jacobian[0] = r2 * dtheta1 * ct; /* dx_c/dy1 */
    pose->jacobian[1] = st;                /* dx_c/dy2 */
    pose->jacobian[2] = r2 * dtheta1 * st; /* dy_c/dy1 */
    pose->jacobian[3] = -ct;               /* dy_c/dy2 */
    return 0;
}

int linkage_inverse(const LinkageParams *p, double xc, double yc, double *q) {
    const double theta1 = atan2(xc, -yc);
    const double r2 = -yc * cos(theta1) + xc * sin(theta1);
    const double phase = theta1 - p->gamma3;
    if (!(fabs(phase) < 0.5 * 3.14159265358979323846 && r2 > 0.0)) return 1;
    const double r4_squared = p->d3 * p->d3 + p->d6 * p->d6 - 2.0 * p->d3 * p->d6 * sin(phase);
    if (!(r4_squared > 0.0)) return 1;
    q[0] = sqrt(r4_squared) - p->k1;
    q[1] = r2 - p->k2;
    return 0;
}

void linkage_forces(const LinkageParams *p, const LinkagePose *pose, const double *v, double F_ex, double F_ey,
                    LinkageForces *out) {
    const double M = p->mass, r2 = pose->r2, d1 = pose->dtheta1, d2 = pose->ddtheta1;
    const double v1 = v[0], v2 = v[1];
    out->inertia[0] = M * r2 * r2 * d1 * d1 + p->rod_mass1;
    out->inertia[1] = M + p->rod_mass2;
    /* dT/dr4' = M r2^2 th1'^2 r4'; its time derivative minus dT/dr4 gives the two terms of C_1 (Coriolis factor 2) */
    out->coriolis[0] = 2.0 * M * r2 * v2 * d1 * d1 * v1 + M * r2 * r2 * d1 * d2 * v1 * v1;
    out->coriolis[1] = -M * r2 * d1 * d1 * v1 * v1;
    out->gravity[0] = M * p->gravity * r2 * sin(pose->theta1) * d1; /* dV/dr4, V = -M g r2 cos(theta1) */
    out->gravity[1] = -M * p->gravity * cos(pose->theta1);          /* dV/dr2 */
    const double *J = pose->jacobian;
    out->external[0] = J[0] * F_ex + J[2] * F_ey;
    out->external[1] = J[1] * F_ex + J[3] * F_ey;
}

void linkage_accelerations(const LinkageForces *t, const double *f, double *a) {
    for (int i = 0; i < 2; i++)
        a[i] = (f[i] + t->external[i] - t->coriolis[i] - t->gravity[i]) / t->inertia[i];
}

void linkage_cartesian_velocity(const LinkagePose *pose, const double *v, double *velocity) {
    const double *J = pose->jacobian;
    velocity[0] = J[0] * v[0] + J[1] * v[1];
    velocity[1] = J[2] * v[0] + J[3] * v[1];
}

double linkage_energy(const LinkageParams *p, const LinkagePose *pose, const double *v) {
    const double w = pose->r2 * pose->dtheta1 * v[0]; /* tangential speed of O2 */
    return 0.5 * p->mass * (v[1] * v[1] + w * w) + 0.5 * (p->rod_mass1 * v[0] * v[0] + p->rod_mass2 * v[1] * v[1]) +
           p->mass * p->gravity * pose->yc;
}
