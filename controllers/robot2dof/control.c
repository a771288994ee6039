#include "control.h"

#include <math.h>
#include <stdio.h>

#include "backstepping.h"
#include "impedance.h"
#include "require.h"

/* "Name:size:field=count,...;..." (size in bytes, from sizeof) */
#define LAYOUT_FIELD(name, count) #name "=" #count ","
#define LAYOUT_STRUCT(S, FIELDS) n += snprintf(layout + n, sizeof layout - n, "%s" #S ":%zu:" FIELDS(LAYOUT_FIELD), \
                                               n ? ";" : "", sizeof(S));
const char *robot_control_layout(void) {
    static char layout[4096];
    int n = 0;
    LAYOUT_STRUCT(RobotModel, ROBOT_MODEL_FIELDS)
    LAYOUT_STRUCT(RobotInputs, ROBOT_INPUT_FIELDS)
    LAYOUT_STRUCT(RobotOutputs, ROBOT_OUTPUT_FIELDS)
    LAYOUT_STRUCT(BacksteppingGains, BACKSTEPPING_GAIN_FIELDS)
    LAYOUT_STRUCT(BacksteppingState, BACKSTEPPING_STATE_FIELDS)
    LAYOUT_STRUCT(ImpedanceGains, IMPEDANCE_GAIN_FIELDS)
    LAYOUT_STRUCT(ImpedanceState, IMPEDANCE_STATE_FIELDS)
    return layout;
}
#undef LAYOUT_STRUCT
#undef LAYOUT_FIELD


int robot_model_check(const RobotModel *m, char *message, size_t size) {
    if (linkage_check(&m->linkage, message, size) || valve_check(&m->valve, "valve", message, size)) return 1;
    for (int i = 0; i < 2; i++) {
        REQUIRE(m->area_p[i] > m->area_n[i] && m->area_n[i] > 0.0,
                "cylinder %d: areas S_p = %g m2 and S_n = %g m2 must satisfy S_p > S_n > 0", i + 1, m->area_p[i],
                m->area_n[i]);
        REQUIRE(m->coulomb[i] >= 0.0 && m->viscous[i] >= 0.0 && m->friction_velocity[i] > 0.0,
                "cylinder %d: friction F_c = %g N, F_v = %g N.s/m must be >= 0 and its smoothing velocity %g m/s > 0",
                i + 1, m->coulomb[i], m->viscous[i], m->friction_velocity[i]);
    }
    REQUIRE(m->polytropic_exponent[0] >= 1.0 && m->polytropic_exponent[0] <= 1.4,
            "polytropic exponent k = %g is outside [1, 1.4]", m->polytropic_exponent[0]);
    REQUIRE(m->gas_constant[0] > 0.0 && m->temperature[0] > 0.0, "r = %g J/(kg K) and T = %g K must be > 0",
            m->gas_constant[0], m->temperature[0]);
    REQUIRE(m->p_supply[0] > m->p_atm[0] && m->p_atm[0] > 0.0, "p_supply = %g Pa must be > p_atm = %g Pa > 0",
            m->p_supply[0], m->p_atm[0]);
    return 0;
}

static double stroke(const RobotModel *m, int i) { return i == 0 ? m->linkage.stroke1 : m->linkage.stroke2; }

void robot_pneumatic(const RobotModel *m, int i, double y, double p_p, double p_n, Pneumatic *s) {
    const double l = stroke(m, i);
    s->length_p = 0.5 * l + y;
    s->length_n = 0.5 * l - y;
    s->force = p_p * m->area_p[i] - p_n * m->area_n[i];
    s->force_atm = m->p_atm[0] * (m->area_p[i] - m->area_n[i]);
    s->stiffness = m->polytropic_exponent[0] * (p_p * m->area_p[i] / s->length_p + p_n * m->area_n[i] / s->length_n);
}

double robot_friction(const RobotModel *m, int i, double v, double *slope) {
    const double w = m->friction_velocity[i], t = tanh(v / w);
    *slope = m->coulomb[i] * (1.0 - t * t) / w + m->viscous[i];
    return m->coulomb[i] * t + m->viscous[i] * v;
}

/* eq. 16, second line: A1 = 2(k+1), A2 = k(k+1), B1 = 2 k^2 r T / l, B2 = k^2 r T */
double robot_stiffness_rate(const RobotModel *m, int i, double y, double v, const Pneumatic *s, double q_A,
                            double q_T) {
    const double k = m->polytropic_exponent[0], rT = m->gas_constant[0] * m->temperature[0], l = stroke(m, i);
    const double A1 = 2.0 * (k + 1.0), A2 = k * (k + 1.0), B1 = 2.0 * k * k * rT / l, B2 = k * k * rT;
    return (A1 * v * y * s->stiffness - A2 * v * s->force - B1 * y * q_A + B2 * q_T) / (s->length_p * s->length_n);
}

double robot_pressurizing_flow(const RobotModel *m, int i, double y, double v, const Pneumatic *s, double q_A,
                               double stiffness_ref, double stiffness_ref_rate, double gain) {
    const double k = m->polytropic_exponent[0], rT = m->gas_constant[0] * m->temperature[0], l = stroke(m, i);
    const double A1 = 2.0 * (k + 1.0), A2 = k * (k + 1.0), B2 = k * k * rT;
    const double z = s->stiffness - stiffness_ref;
    return ((stiffness_ref_rate - gain * z) * s->length_p * s->length_n + A2 * v * s->force -
            A1 * v * y * s->stiffness) / B2 + 2.0 * y * q_A / l;
}

void robot_chamber_flows(const RobotModel *m, int i, double y, double q_A, double q_T, double *q_p, double *q_n) {
    const double l = stroke(m, i);
    *q_p = (0.5 * l + y) / l * (q_A + q_T);
    *q_n = (0.5 * l - y) / l * (q_T - q_A);
}

double robot_valve_command(const RobotModel *m, double q, double p, int *saturated) {
    const ValveTable *t = &m->valve;
    const double r = t->laminar_ratio, T = m->temperature[0], ps = m->p_supply[0], pe = m->p_atm[0];
    double C_leak, b_leak;
    valve_edge(t, -1.0, &C_leak, &b_leak);
    /* u > 0 opens supply -> chamber and leaves chamber -> exhaust at the leak; u < 0 the other way round */
    const double leak_in = iso6358_mass_flow(C_leak, b_leak, r, ps, p, T, T);
    const double leak_out = iso6358_mass_flow(C_leak, b_leak, r, p, pe, T, T);
    const int filling = q >= leak_in - leak_out;
    double b = b_leak, u = 0.0, C = 0.0;
    for (int pass = 0; pass < 2; pass++) { /* b depends on the opening: once with the leak's, once with the found */
        const double psi = filling ? iso6358_mass_flow(1.0, b, r, ps, p, T, T) : iso6358_mass_flow(1.0, b, r, p, pe, T, T);
        C = filling ? (q + leak_out) / psi : (leak_in - q) / psi;
        if (!(psi > 0.0) || !isfinite(C)) C = INFINITY;
        const double s = valve_opening_for_conductance(t, C);
        u = filling ? s : -s;
        double C_open;
        valve_edge(t, s, &C_open, &b);
    }
    *saturated = C > t->conductance[t->points - 1];
    return fmax(-1.0, fmin(1.0, u));
}

void robot_valve_commands(const RobotModel *m, const RobotInputs *in, const double *q_A, const double *q_T,
                          RobotOutputs *out) {
    for (int i = 0; i < 2; i++) {
        out->flow_active[i] = q_A[i], out->flow_pressurizing[i] = q_T[i];
        robot_chamber_flows(m, i, in->y[i], q_A[i], q_T[i], &out->mass_flow[2 * i], &out->mass_flow[2 * i + 1]);
    }
    for (int j = 0; j < 4; j++) {
        int saturated;
        out->u[j] = robot_valve_command(m, out->mass_flow[j], in->p[j], &saturated);
        out->saturated[j] = saturated;
    }
}

void robot_integrate(const RobotOutputs *out, const double *force_error, double dt, double *integral) {
    for (int i = 0; i < 2; i++)
        if (!(out->saturated[2 * i] || out->saturated[2 * i + 1])) integral[i] += force_error[i] * dt;
}

int robot_joint_gains(double K, double B, double m, double *c_a, double *c_b) {
    const double floor = 1e-3; /* 1/s, the smallest gain kept when K <= m */
    int clipped = 0;
    double disc = B * B - 4.0 * m * (K - m);
    if (disc < 0.0) disc = 0.0, clipped = 1; /* below the damping bound of eq. 64: critically damped instead */
    const double root = sqrt(disc);
    *c_a = (B + root) / (2.0 * m);
    *c_b = (B - root) / (2.0 * m);
    if (!(*c_b > floor)) *c_b = floor, clipped = 1; /* K <= m (eq. 64) */
    return clipped;
}

void robot_joint_stiffness(const LinkagePose *pose, const double *K, double *Kq) {
    const double *J = pose->jacobian; /* row-major d(x, y)/d(y1, y2) */
    Kq[0] = K[0] * J[0] * J[0] + K[1] * J[2] * J[2];
    Kq[1] = K[0] * J[1] * J[1] + K[1] * J[3] * J[3];
}

int robot_joint_reference(const RobotModel *m, const RobotInputs *in, double *q, double *dq, double *ddq,
                          double *dddq) {
    const double h = 1e-3;
    double qs[5][2]; /* at tau = -2h, -h, 0, h, 2h */
    for (int k = 0; k < 5; k++) {
        const double tau = (k - 2) * h;
        double p[2];
        for (int a = 0; a < 2; a++)
            p[a] = in->position[a] + tau * (in->velocity[a] + tau * (0.5 * in->acceleration[a] + tau * in->jerk[a] / 6.0));
        if (linkage_inverse(&m->linkage, p[0], p[1], qs[k])) return 1;
    }
    for (int a = 0; a < 2; a++) {
        const double f2 = qs[0][a], f1 = qs[1][a], f0 = qs[2][a], g1 = qs[3][a], g2 = qs[4][a];
        q[a] = f0;
        dq[a] = (-g2 + 8.0 * g1 - 8.0 * f1 + f2) / (12.0 * h);
        ddq[a] = (-g2 + 16.0 * g1 - 30.0 * f0 + 16.0 * f1 - f2) / (12.0 * h * h);
        dddq[a] = (g2 - 2.0 * g1 + 2.0 * f1 - f2) / (2.0 * h * h * h);
    }
    return 0;
}
