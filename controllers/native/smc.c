/* Standard sliding-mode force control on the lumped-line model (Turkseven & Ueda 2017, section III, eqs. 1-12).
 * The derivation, the deviations from the paper and their reasons are in controllers/smc.py.
 *
 *   psi_T(V_c1, V_c2) C = dF_E/dt + G,   G = P_c1 A1 dV_c1/dt / V_c1 - P_c2 A2 dV_c2/dt / V_c2 [+ M z''' + B z'']
 *   s = e + lambda int e,  C = (dF_D/dt + G + lambda e + k sat(s/phi)) / psi_T                     (7), (10), (12)
 *
 * with the chamber pressures of the standard-model estimator (estimators.h) and the valve inverted with
 * ctrl_command_for_rate (valve_inverse.h). */
#include <math.h>
#include <stddef.h>

#include "estimators.h"
#include "filters.h"
#include "shaping.h"
#include "valve_inverse.h"

typedef struct {
    CtrlPlant plant;
    /* parameters */
    double lambda, k, phi, cutoff_hz, inertia_terms, leak_compensation;
    double sample_time;
    CtrlShaping shaping; /* options and state of the reference side (shaping.h) */
    /* state */
    CtrlStandardEstimator estimator;
    CtrlDerivative dz[3];
    double w, u_prev;
    /* variables (the last step's) */
    double F_D, dF_D, e, s, G, psi_T, C, p_a, p_b, saturated;
} Smc;

static const CtrlPort INPUTS[] = {CTRL_ACTUATOR_INPUTS};
static const CtrlPort OUTPUTS[] = {
    {"u", "1", "valve command -1..1"},
    {"p_chamber_a_est", "Pa", "standard-model estimate of chamber A pressure"},
    {"p_chamber_b_est", "Pa", "standard-model estimate of chamber B pressure"},
    {"F_P_est", "N", "actuator force P_c1 A1 - P_c2 A2 from the estimates"},
    {"s", "N", "sliding variable"},
};

#define P(name, unit, lo, hi, flags, description) {#name, unit, offsetof(Smc, name), lo, hi, flags, description}
static const CtrlField PARAMETERS[] = {
    P(lambda, "1/s", 0.0, 1e4, CTRL_LO_OPEN, "sliding-surface integral gain (eq. 10)"),
    P(k, "N/s", 0.0, 1e7, CTRL_LO_OPEN, "reaching gain (eq. 12)"),
    P(phi, "N", 0.0, 1e4, CTRL_LO_OPEN, "boundary-layer thickness (eq. 11)"),
    P(cutoff_hz, "Hz", 0.0, 0.0, CTRL_LO_OPEN | CTRL_NYQUIST, "cut-off of the filtered differentiators"),
    P(inertia_terms, "1", 0, 1, CTRL_INTEGER, "1: G includes M z''' + B z'' (ERRATA on eq. 6), 0: not"),
    P(leak_compensation, "1", 0, 1, CTRL_INTEGER, "1: the valve inversion models the closed edges' leak"),
    CTRL_SHAPING_PARAMETERS(Smc),
};
#define V(name, unit, description) {#name, unit, offsetof(Smc, name), 0, 0, 0, description}
static const CtrlField VARIABLES[] = {
    V(F_D, "N", "the reference the error uses (after rate limit, prefilter, preview delay)"),
    V(dF_D, "N/s", "the feed-forward reference rate (scaled)"),
    V(e, "N", "force error F_D - F_E"),
    V(s, "N", "sliding variable"),
    V(w, "N s", "integral of the force error"),
    V(G, "N/s", "eq. 6"),
    V(psi_T, "N/(s m3/(s Pa))", "eq. 8 for the opened edges"),
    V(C, "m3/(s Pa)", "signed conductance asked for"),
    V(u_prev, "1", "the last command"),
    V(saturated, "1", "1: the integral was frozen (valve fully open in the error's direction)"),
};

static int prepare(void *self, char *message, size_t size) {
    Smc *c = self;
    ctrl_standard_estimator_init(&c->estimator, &c->plant);
    for (int i = 0; i < 3; i++) ctrl_derivative_init(&c->dz[i], c->cutoff_hz, c->sample_time);
    if (ctrl_shaping_prepare(&c->shaping, c->sample_time, c->cutoff_hz, message, size)) return 1;
    return 0;
}

static void reset(void *self) {
    Smc *c = self;
    ctrl_standard_estimator_reset(&c->estimator);
    for (int i = 0; i < 3; i++) ctrl_derivative_reset(&c->dz[i]);
    ctrl_shaping_reset(&c->shaping);
    c->w = c->u_prev = 0.0;
    c->F_D = c->dF_D = c->e = c->s = c->G = c->psi_T = c->C = c->saturated = 0.0;
    c->p_a = c->p_b = NAN;
}

static double sat(double x) { return x >= -1.0 && x <= 1.0 ? x : (x > 0 ? 1.0 : -1.0); }

static void step(void *self, const double *in, double *out) {
    Smc *c = self;
    const CtrlPlant *p = &c->plant;
    const double dt = c->sample_time, A1 = p->area_a, A2 = p->area_b;
    const double F_E = in[IN_F_LOAD], pva = in[IN_P_VALVE_A], pvb = in[IN_P_VALVE_B];
    const double x = in[IN_X_PISTON];
    double V1, V2, P1, P2;
    ctrl_standard_volumes(p, x, &V1, &V2);
    ctrl_standard_estimator_advance(&c->estimator, c->u_prev, pva, pvb, x, dt, &P1, &P2);
    c->p_a = P1;
    c->p_b = P2;

    const double zd = ctrl_derivative_update(&c->dz[0], x);
    const double zdd = ctrl_derivative_update(&c->dz[1], zd);
    const double zddd = ctrl_derivative_update(&c->dz[2], zdd);
    /* eq. 6 with dV_c1/dt = A1 z', dV_c2/dt = -A2 z'; the inertia terms per ERRATA (time derivative of eq. 4) */
    double F_D, dF_D, z_dot;
    ctrl_shaping_update(&c->shaping, in[IN_F_REF], in[IN_F_REF_PREVIEW], &F_D, &dF_D, &z_dot);
    if (isnan(z_dot)) z_dot = zd;
    double G = P1 * A1 * A1 * z_dot / V1 + P2 * A2 * A2 * z_dot / V2;
    if (c->inertia_terms != 0.0) G += p->mass * zddd + p->damping * zdd;
    G *= c->shaping.options.volume_scale;
    c->G = G;

    const double e = F_D - F_E;
    const double s = e + c->lambda * c->w;
    const double num = dF_D + G + c->lambda * e + c->k * sat(s / c->phi);
    double C, psi_T;
    const double u = ctrl_command_for_rate(p, num, p->RT * A1 / V1, p->RT * A2 / V2, pva, pvb, c->u_prev,
                                           c->leak_compensation != 0.0, &C, &psi_T);
    /* anti-windup: freeze int e while the valve is fully open in the direction e asks for */
    const double C_max = p->table.conductance[p->table.points - 1];
    c->saturated = fabs(C) >= C_max && (C > 0) == (e > 0);
    if (c->saturated == 0.0 && ctrl_shaping_integrate(&c->shaping, e)) c->w += e * dt;
    c->F_D = F_D;
    c->dF_D = dF_D;
    c->e = e;
    c->s = s;
    c->psi_T = psi_T;
    c->C = C;
    c->u_prev = u;
    out[0] = u;
    out[1] = P1;
    out[2] = P2;
    out[3] = P1 * A1 - P2 * A2;
    out[4] = s;
}

CTRL_DEFINE_CLASS(CTRL_SMC, Smc, "smc",
                  "standard sliding-mode force control on the lumped-line model (Turkseven & Ueda 2017, eqs. 1-12)");
