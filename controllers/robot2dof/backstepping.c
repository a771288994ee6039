/* The backstepping law; the derivation (and where it departs from the print) is in backstepping.py. */
#include "backstepping.h"

#include <math.h>

int backstepping_evaluate(const RobotModel *m, const BacksteppingGains *g, const BacksteppingState *st,
                          const RobotInputs *in, RobotOutputs *out) {
    LinkagePose pose;
    if (linkage_pose(&m->linkage, in->y, &pose)) return 1;
    double qd[2], vd[2], ad[2], jd[2];
    if (robot_joint_reference(m, in, qd, vd, ad, jd)) return 2;
    const double M = m->linkage.mass, grav = m->linkage.gravity, d3 = m->linkage.d3, d6 = m->linkage.d6;
    const double k = m->polytropic_exponent[0], rT = m->gas_constant[0] * m->temperature[0];
    const double l1 = m->linkage.stroke1, l2 = m->linkage.stroke2;
    const double y1 = in->y[0], y2 = in->y[1], v1 = in->v[0], v2 = in->v[1];
    const double r2 = pose.r2, r4 = pose.r4, c5 = cos(pose.theta5), s5 = sin(pose.theta5);
    const double s1 = sin(pose.theta1), c1 = cos(pose.theta1);
    Pneumatic n1, n2;
    robot_pneumatic(m, 0, y1, in->p[0], in->p[1], &n1);
    robot_pneumatic(m, 1, y2, in->p[2], in->p[3], &n2);

    /* control model of cylinder 1 (eq. 18): m1 v1' + 2 P v1 v2 - P g d6 sin(theta1) + F_f1 = F_pneu1 - F_pext1 */
    const double P = M * r2 / (d6 * d6 * c5), m1 = P * r2;
    double Kq[2], C1, C2, C5, C6;
    robot_joint_stiffness(&pose, in->stiffness_cl, Kq);
    if (g->joint_gains[0] > 0.0 && g->joint_gains[1] > 0.0 && g->joint_gains[2] > 0.0 && g->joint_gains[3] > 0.0) {
        C1 = g->joint_gains[0], C2 = g->joint_gains[1], C5 = g->joint_gains[2], C6 = g->joint_gains[3];
    } else {
        robot_joint_gains(Kq[1], in->damping_cl[1], M, &C1, &C2);
        robot_joint_gains(Kq[0], in->damping_cl[0], m1, &C5, &C6);
    }
    /* friction in F* with its Coulomb part, in the rate of F* only the viscous slope F_v as eqs. 30/31 (backstepping.py) */
    double slope1, slope2;
    const double Ff1 = robot_friction(m, 0, v1, &slope1), Ff2 = robot_friction(m, 1, v2, &slope2);
    const double dFf1 = m->viscous[0], dFf2 = m->viscous[1];

    /* cylinder 2, steps 1-4 (eqs. 23-36) */
    const double z1 = y2 - qd[1], z2 = v2 - vd[1] + C1 * z1;
    double G2 = 0.0; /* option gravity_joint2: the linkage's gravity on joint 2, which eq. 27 leaves out */
    if (g->gravity_joint2[0] > 0.0) {
        LinkageForces terms;
        linkage_forces(&m->linkage, &pose, in->v, 0.0, 0.0, &terms);
        G2 = terms.gravity[1];
    }
    const double Fs2 = n2.force_atm + Ff2 + G2 + M * (ad[1] + (C1 * C1 - 1.0) * z1 - (C1 + C2) * z2); /* eq. 28 */
    const double z3 = n2.force - Fs2;
    const double acc2 = (n2.force - n2.force_atm - Ff2) / M; /* v2' of the control model (eq. 27) */
    const double dz1 = z2 - C1 * z1, dz2 = z3 / M - z1 - C2 * z2;
    const double dFs2 = dFf2 * acc2 + M * (jd[1] + (C1 * C1 - 1.0) * dz1 - (C1 + C2) * dz2);
    const double qA2 = l2 / (2.0 * k * rT) *
                       (dFs2 + n2.stiffness * v2 - g->C3[0] * z3 - g->Ki3[0] * st->integral[1] - z2 / M); /* eq. 31 */
    const double qT2 = robot_pressurizing_flow(m, 1, y2, v2, &n2, qA2, in->stiffness_pneu[1],
                                               in->stiffness_pneu_rate[1], g->C4[0]); /* eq. 36 */

    /* cylinder 1, steps 5-8 (eqs. 39-52): F*_pneu1 = F_pext1 + F_f1 + P B with B = 2 v1 v2 - g d6 sin(theta1) + r2 w */
    const double z5 = y1 - qd[0], z6 = v1 - vd[0] + C5 * z5;
    const double w = ad[0] + (C5 * C5 - 1.0) * z5 - (C5 + C6) * z6;
    const double B = 2.0 * v1 * v2 - grav * d6 * s1 + r2 * w;
    const double Fs1 = n1.force_atm + Ff1 + P * B; /* eq. 44, Coriolis factor 2 */
    const double z7 = n1.force - Fs1;
    const double acc1 = (n1.force - n1.force_atm - Ff1) / m1 - 2.0 * v1 * v2 / r2 + grav * d6 * s1 / r2;
    /* dF*_pneu1/dt along the control model (replaces Appendix A) */
    const double dtheta5 = (r4 * r4 + d3 * d3 - d6 * d6) / (2.0 * r4 * r4 * d6 * c5); /* dtheta5/dr4 */
    const double dP = M * v2 / (d6 * d6 * c5) + M * r2 * s5 * dtheta5 * v1 / (d6 * d6 * c5 * c5);
    const double dw = jd[0] + (C5 * C5 - 1.0) * (v1 - vd[0]) - (C5 + C6) * (acc1 - ad[0] + C5 * (v1 - vd[0]));
    const double dB = 2.0 * (acc1 * v2 + v1 * acc2) - grav * d6 * c1 * pose.dtheta1 * v1 + v2 * w + r2 * dw;
    const double dFs1 = dFf1 * acc1 + dP * B + P * dB;
    const double qA1 = l1 / (2.0 * k * rT) *
                       (dFs1 + n1.stiffness * v1 - g->C7[0] * z7 - g->Ki7[0] * st->integral[0] - z6 / m1); /* eq. 47 */
    const double qT1 = robot_pressurizing_flow(m, 0, y1, v1, &n1, qA1, in->stiffness_pneu[0],
                                               in->stiffness_pneu_rate[0], g->C8[0]); /* eq. 52 */

    const double q_A[2] = {qA1, qA2}, q_T[2] = {qT1, qT2};
    robot_valve_commands(m, in, q_A, q_T, out);
    out->force_pneu[0] = n1.force, out->force_pneu[1] = n2.force;
    out->stiffness[0] = n1.stiffness, out->stiffness[1] = n2.stiffness;
    out->force_ref[0] = Fs1, out->force_ref[1] = Fs2;
    out->force_ref_rate[0] = dFs1, out->force_ref_rate[1] = dFs2;
    out->joint_ref[0] = qd[0], out->joint_ref[1] = qd[1];
    out->joint_ref_velocity[0] = vd[0], out->joint_ref_velocity[1] = vd[1];
    const double z[8] = {z1, z2, z3, n2.stiffness - in->stiffness_pneu[1], z5, z6, z7,
                         n1.stiffness - in->stiffness_pneu[0]};
    for (int i = 0; i < 8; i++) out->error[i] = z[i];
    out->joint_gain[0] = C1, out->joint_gain[1] = C2, out->joint_gain[2] = C5, out->joint_gain[3] = C6;
    out->stiffness_joint[0] = Kq[0], out->stiffness_joint[1] = Kq[1];
    out->inertia_joint[0] = m1, out->inertia_joint[1] = M;
    return 0;
}

int backstepping_step(const RobotModel *m, const BacksteppingGains *g, BacksteppingState *s, const RobotInputs *in,
                      double dt, RobotOutputs *out) {
    const int status = backstepping_evaluate(m, g, s, in, out);
    if (status) return status;
    const double force_error[2] = {out->error[6], out->error[2]}; /* z7, z3 */
    robot_integrate(out, force_error, dt, s->integral);
    return 0;
}
