/* Multiple-sliding-surface force control with the two-segment line model (Turkseven & Ueda 2017, sections IV-V).
 * The derivation, the deviations from the paper and their reasons are in controllers/mss.py.
 *
 *   h_bar = R T A_t / (f_bar V_bar L_t)                                                          (24)
 *   Phi_d = dF_D/dt + G + kp1 e1 + ki1 w1,  e1 = F_D - F_E                         (30, feedback over h_bar)
 *   F_Vd  = F_P + Phi_d / h_bar                                               (line_inertia = 0, eq. 30)
 *   F_Vd  = F_P + (Phi_d + (dPhi_d/dt + kphi (Phi_d - Phi)) / f_bar) / h_bar            (line_inertia = 1)
 *   C     = (dF_Vd/dt + kp2 e2 + ki2 w2 + R T (mdot_c1 A1 - mdot_c2 A2)/(V_L/2)) / psi_T(V_L/2, V_L/2)   (32)
 *
 * F_P and mdot_ci from the line observer (estimators.h), the valve inverted with ctrl_command_for_rate. */
#include <math.h>
#include <stddef.h>
#include <stdio.h>

#include "estimators.h"
#include "filters.h"
#include "shaping.h"
#include "valve_inverse.h"

typedef struct {
    CtrlPlant plant;
    /* parameters */
    double kp1, ki1, kp2, ki2, cutoff_hz, inertia_terms, line_inertia, lead_cutoff_hz, kphi, leak_compensation;
    double observer_friction, observer_substeps, port_filter_hz;
    double sample_time;
    CtrlShaping shaping; /* options and state of the reference side (shaping.h) */
    /* state */
    CtrlLineObserver observer;
    CtrlDerivative dz[3], dFVd, dPhi;
    CtrlLowPass port_filter;
    double w1, w2, u_prev;
    /* variables (the last step's) */
    double F_D, dF_D, e1, e2, F_Vd, F_V, F_P, G, C, h_bar, Phi_d, Phi, p_a, p_b, limited;
} Mss;

static const CtrlPort INPUTS[] = {CTRL_ACTUATOR_INPUTS};
static const CtrlPort OUTPUTS[] = {
    {"u", "1", "valve command -1..1"},
    {"p_chamber_a_est", "Pa", "line-observer estimate of chamber A pressure"},
    {"p_chamber_b_est", "Pa", "line-observer estimate of chamber B pressure"},
    {"F_Vd", "N", "desired valve force (virtual input, eq. 30)"},
    {"F_V", "N", "valve force P_v1 A1 - P_v2 A2 from the measured valve pressures (eq. 26)"},
    {"F_P_est", "N", "actuator force from the observer's chamber pressures (eq. 3)"},
    {"h_bar", "1/s", "averaged quasi-static line coefficient (eq. 24)"},
};

#define P(name, unit, lo, hi, flags, description) {#name, unit, offsetof(Mss, name), lo, hi, flags, description}
static const CtrlField PARAMETERS[] = {
    P(kp1, "1/s", 0.0, 1e4, CTRL_LO_OPEN, "outer proportional gain (eq. 30, divided by h_bar)"),
    P(ki1, "1/s^2", 0.0, 1e8, 0, "outer integral gain (eq. 30, divided by h_bar)"),
    P(kp2, "1/s", 0.0, 1e5, CTRL_LO_OPEN, "inner proportional gain (eq. 32)"),
    P(ki2, "1/s^2", 0.0, 1e10, 0, "inner integral gain (eq. 32)"),
    P(cutoff_hz, "Hz", 0.0, 0.0, CTRL_LO_OPEN | CTRL_NYQUIST, "cut-off of the filtered differentiators"),
    P(inertia_terms, "1", 0, 1, CTRL_INTEGER, "1: G includes M z''' + B z'' (ERRATA on eq. 6), 0: not"),
    P(line_inertia, "1", 0, 1, CTRL_INTEGER, "1: F_Vd restores the line-inertia term of eq. 22 (lead), 0: eq. 30"),
    P(lead_cutoff_hz, "Hz", 0.0, 0.0, CTRL_LO_OPEN | CTRL_NYQUIST, "cut-off of the differentiator of that lead"),
    P(kphi, "1/s", 0.0, 1e5, 0, "gain of the flow-force-rate surface (line inertia)"),
    P(leak_compensation, "1", 0, 1, CTRL_INTEGER, "1: the valve inversion models the closed edges' leak"),
    CTRL_SHAPING_PARAMETERS(Mss),
    P(observer_friction, "1", -1, 2, CTRL_INTEGER,
      "observer friction law: 1 eq. 16 (paper), 0 blended, 2 laminar, -1 the plant's line_friction"),
    P(observer_substeps, "1", 1, 100, CTRL_INTEGER, "integration steps of the line observer per sample"),
    P(port_filter_hz, "Hz", 0.0, 0.0, CTRL_NYQUIST, "low-pass of the valve force in the inner loop (bilinear), 0: none"),
};
#define V(name, unit, description) {#name, unit, offsetof(Mss, name), 0, 0, 0, description}
static const CtrlField VARIABLES[] = {
    V(F_D, "N", "the reference the error uses (after rate limit, prefilter, preview delay)"),
    V(dF_D, "N/s", "the feed-forward reference rate (scaled)"),
    V(e1, "N", "force error F_D - F_E (eq. 28)"),
    V(e2, "N", "valve-force error F_Vd - F_V (eq. 29)"),
    V(w1, "N s", "integral of e1"),
    V(w2, "N s", "integral of e2"),
    V(G, "N/s", "eq. 6"),
    V(Phi_d, "N/s", "desired flow force rate"),
    V(Phi, "N/s", "the observer's flow force rate R T (A1 mdot_c1/V_c1 - A2 mdot_c2/V_c2)"),
    V(C, "m3/(s Pa)", "signed conductance asked for"),
    V(u_prev, "1", "the last command"),
    V(limited, "1", "1: F_Vd was limited to what supply and exhaust can produce"),
};

static int prepare(void *self, char *message, size_t size) {
    Mss *c = self;
    if (c->observer_friction < 0) {
        snprintf(message, size, "observer_friction = -1 (the plant's law) must be resolved to the plant's "
                 "line_friction before the controller is prepared");
        return 1;
    }
    if (c->observer_substeps < 1) {
        snprintf(message, size, "observer_substeps = %g must be >= 1", c->observer_substeps);
        return 1;
    }
    ctrl_line_observer_init(&c->observer, &c->plant, (int)c->observer_substeps, (int)c->observer_friction);
    for (int i = 0; i < 3; i++) ctrl_derivative_init(&c->dz[i], c->cutoff_hz, c->sample_time);
    if (ctrl_shaping_prepare(&c->shaping, c->sample_time, c->cutoff_hz, message, size)) return 1;
    ctrl_derivative_init(&c->dFVd, c->cutoff_hz, c->sample_time);
    ctrl_derivative_init(&c->dPhi, c->lead_cutoff_hz, c->sample_time);
    return 0;
}

static void reset(void *self) {
    Mss *c = self;
    ctrl_line_observer_reset(&c->observer);
    for (int i = 0; i < 3; i++) ctrl_derivative_reset(&c->dz[i]);
    ctrl_shaping_reset(&c->shaping);
    ctrl_derivative_reset(&c->dFVd);
    ctrl_derivative_reset(&c->dPhi);
    ctrl_low_pass_init(&c->port_filter, c->port_filter_hz, c->sample_time);
    c->w1 = c->w2 = c->u_prev = 0.0;
    c->F_D = c->dF_D = c->e1 = c->e2 = c->F_Vd = c->F_V = c->F_P = c->G = c->C = c->Phi_d = c->Phi = c->limited = 0.0;
    c->h_bar = c->p_a = c->p_b = NAN;
}

static void step(void *self, const double *in, double *out) {
    Mss *c = self;
    const CtrlPlant *p = &c->plant;
    CtrlLineObserver *obs = &c->observer;
    const double dt = c->sample_time, A1 = p->area_a, A2 = p->area_b, RT = p->RT;
    const double F_E = in[IN_F_LOAD], pva = in[IN_P_VALVE_A], pvb = in[IN_P_VALVE_B];
    const double x = in[IN_X_PISTON];
    ctrl_line_observer_advance(obs, pva, pvb, x, dt);
    double V1, V2;
    ctrl_line_volumes(p, x, &V1, &V2);
    const double P1 = obs->X[0] / V1, P2 = obs->X[1] / V2;
    c->p_a = P1;
    c->p_b = P2;
    const double F_P = P1 * A1 - P2 * A2;
    const double F_V = pva * A1 - pvb * A2;
    /* eq. 24: R T A_t / (f_bar V_bar L_t) with f_bar, V_bar and A_t/L_t the means of the two sides */
    const double f1 = ctrl_line_observer_friction(obs, 0, pva, x), f2 = ctrl_line_observer_friction(obs, 1, pvb, x);
    const double gain = 0.5 * (p->line[0].area / p->line[0].length + p->line[1].area / p->line[1].length);
    const double h_bar = RT * gain / (0.5 * (f1 + f2) * 0.5 * (V1 + V2));

    const double zd = ctrl_derivative_update(&c->dz[0], x);
    const double zdd = ctrl_derivative_update(&c->dz[1], zd);
    const double zddd = ctrl_derivative_update(&c->dz[2], zdd);
    double F_D, dF_D, z_dot;
    ctrl_shaping_update(&c->shaping, in[IN_F_REF], in[IN_F_REF_PREVIEW], &F_D, &dF_D, &z_dot);
    if (isnan(z_dot)) z_dot = zd;
    double G = P1 * A1 * A1 * z_dot / V1 + P2 * A2 * A2 * z_dot / V2;
    if (c->inertia_terms != 0.0) G += p->mass * zddd + p->damping * zdd;
    G *= c->shaping.options.volume_scale;

    /* outer surface: desired valve force (eq. 30, feedback divided by h_bar) */
    const double e1 = F_D - F_E;
    const double Phi_d = dF_D + G + c->kp1 * e1 + c->ki1 * c->w1;
    const double dPhi_d = ctrl_derivative_update(&c->dPhi, Phi_d);
    double F_Vd, Phi = 0.0;
    if (c->line_inertia != 0.0) {
        const double f_bar = 0.5 * (obs->f[0] + obs->f[1]);
        Phi = RT * (A1 * obs->q[0] / V1 - A2 * obs->q[1] / V2); /* the observer's flow force rate */
        F_Vd = F_P + (Phi_d + (dPhi_d + c->kphi * (Phi_d - Phi)) / f_bar) / h_bar;
    } else {
        F_Vd = F_P + Phi_d / h_bar;
    }
    const double lo = p->p_atm * A1 - p->p_supply * A2, hi = p->p_supply * A1 - p->p_atm * A2;
    const int limited = F_Vd > hi || F_Vd < lo;
    F_Vd = fmin(fmax(F_Vd, lo), hi);
    if (!(limited && (F_Vd >= hi) == (e1 > 0)) && ctrl_shaping_integrate(&c->shaping, e1)) c->w1 += e1 * dt;
    const double dF_Vd = ctrl_derivative_update(&c->dFVd, F_Vd);

    /* inner surface: valve command (eq. 32), the valve half of each line as the port volume */
    const double e2 = F_Vd - (c->port_filter_hz > 0.0 ? ctrl_low_pass_update(&c->port_filter, F_V) : F_V);
    const double wa = RT * A1 / (0.5 * p->line[0].volume), wb = RT * A2 / (0.5 * p->line[1].volume);
    const double num = dF_Vd + c->kp2 * e2 + c->ki2 * c->w2 + (wa * obs->q[0] - wb * obs->q[1]);
    double C, psi_T;
    const double u = ctrl_command_for_rate(p, num, wa, wb, pva, pvb, c->u_prev, c->leak_compensation != 0.0, &C,
                                           &psi_T);
    const double C_max = p->table.conductance[p->table.points - 1];
    if (!(fabs(C) >= C_max && (C > 0) == (e2 > 0))) c->w2 += e2 * dt;
    c->F_D = F_D;
    c->dF_D = dF_D;
    c->e1 = e1;
    c->e2 = e2;
    c->F_Vd = F_Vd;
    c->F_V = F_V;
    c->F_P = F_P;
    c->G = G;
    c->C = C;
    c->Phi_d = Phi_d;
    c->Phi = Phi;
    c->h_bar = h_bar;
    c->limited = limited;
    c->u_prev = u;
    out[0] = u;
    out[1] = P1;
    out[2] = P2;
    out[3] = F_Vd;
    out[4] = F_V;
    out[5] = F_P;
    out[6] = h_bar;
}

CTRL_DEFINE_CLASS(CTRL_MSS, Mss, "mss",
                  "multiple-sliding-surface force control with the two-segment line observer "
                   "(Turkseven & Ueda 2017, eqs. 13-33)");
