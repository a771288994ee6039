/* The linear impedance law; its structure and the reasons for it are in impedance.py. */
#include "impedance.h"

#include <math.h>

int impedance_evaluate(const RobotModel *m, const ImpedanceGains *g, const ImpedanceState *st, const RobotInputs *in,
                       RobotOutputs *out) {
    LinkagePose pose;
    if (linkage_pose(&m->linkage, in->y, &pose)) return 1;
    double q_ref[2];
    if (linkage_inverse(&m->linkage, in->position[0], in->position[1], q_ref)) return 2;
    const double *J = pose.jacobian, det = J[0] * J[3] - J[1] * J[2];
    const double k = m->polytropic_exponent[0], rT = m->gas_constant[0] * m->temperature[0];
    const double stroke[2] = {m->linkage.stroke1, m->linkage.stroke2};

    /* Cartesian spring-damper: F = K (p_d - p) + D (dp_d/dt - dp/dt), D = J^-T diag(B_cl) J^-1, so that the joint
     * damping is B_cl as for the backstepping controller; joint forces J^T F */
    double velocity[2];
    linkage_cartesian_velocity(&pose, in->v, velocity);
    const double e[2] = {in->position[0] - pose.xc, in->position[1] - pose.yc};
    const double de[2] = {in->velocity[0] - velocity[0], in->velocity[1] - velocity[1]};
    const double dq[2] = {(J[3] * de[0] - J[1] * de[1]) / det, (-J[2] * de[0] + J[0] * de[1]) / det}; /* J^-1 de */
    const double *K = in->stiffness_cl, *B = in->damping_cl;
    double tau[2];
    tau[0] = J[0] * K[0] * e[0] + J[2] * K[1] * e[1] + B[0] * dq[0];
    tau[1] = J[1] * K[0] * e[0] + J[3] * K[1] * e[1] + B[1] * dq[1];

    LinkageForces terms;
    linkage_forces(&m->linkage, &pose, in->v, 0.0, 0.0, &terms);
    double q_A[2], q_T[2], Kq[2];
    robot_joint_stiffness(&pose, K, Kq);
    for (int i = 0; i < 2; i++) {
        Pneumatic s;
        robot_pneumatic(m, i, in->y[i], in->p[2 * i], in->p[2 * i + 1], &s);
        double slope;
        const double friction = g->friction_compensation[0] > 0.0 ? robot_friction(m, i, in->v[i], &slope) : 0.0;
        const double gravity = g->gravity_compensation[0] > 0.0 ? terms.gravity[i] : 0.0;
        /* inner loop: F_pneu - F_pext - F_f = tau + G, a PI on the force error with the model's -K_pneu v of
         * eq. 16 cancelled */
        const double F_ref = s.force_atm + friction + gravity + tau[i];
        const double z = s.force - F_ref;
        q_A[i] = stroke[i] / (2.0 * k * rT) *
                 (s.stiffness * in->v[i] - g->force_gain[0] * z - g->force_integral[0] * st->integral[i]);
        q_T[i] = robot_pressurizing_flow(m, i, in->y[i], in->v[i], &s, q_A[i], in->stiffness_pneu[i],
                                         in->stiffness_pneu_rate[i], g->stiffness_gain[0]);
        out->force_pneu[i] = s.force, out->stiffness[i] = s.stiffness, out->force_ref[i] = F_ref;
        out->force_ref_rate[i] = 0.0;
        out->error[i == 0 ? 6 : 2] = z;
        out->error[i == 0 ? 7 : 3] = s.stiffness - in->stiffness_pneu[i];
        out->error[i == 0 ? 4 : 0] = in->y[i] - q_ref[i];
        out->error[i == 0 ? 5 : 1] = -dq[i];
        out->joint_ref[i] = q_ref[i];
        out->joint_ref_velocity[i] = in->v[i] + dq[i];
        out->stiffness_joint[i] = Kq[i];
        out->inertia_joint[i] = terms.inertia[i];
    }
    for (int j = 0; j < 4; j++) out->joint_gain[j] = 0.0;
    robot_valve_commands(m, in, q_A, q_T, out);
    return 0;
}

int impedance_step(const RobotModel *m, const ImpedanceGains *g, ImpedanceState *s, const RobotInputs *in, double dt,
                   RobotOutputs *out) {
    const int status = impedance_evaluate(m, g, s, in, out);
    if (status) return status;
    const double force_error[2] = {out->error[6], out->error[2]};
    robot_integrate(out, force_error, dt, s->integral);
    return 0;
}
