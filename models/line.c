#include "line.h"

#include <math.h>
#include <stdio.h>

#include "air.h"

#define PI 3.14159265358979323846
#define KT LINE_THERMAL_MODES
#define KF LINE_FRICTION_TERMS

static const double CP = AIR_GAMMA * AIR_GAS_CONSTANT / (AIR_GAMMA - 1.0); /* J/(kg K) */

typedef struct {
    int n;
    double area, radius, dx;
    double volume[2]; /* node 0, nodes 1..N-1 */
    double gain[2];   /* A / l of faces 0..N-2 and of face N-1 */
} Geometry;

static Geometry geometry_of(const LineParams *p) {
    Geometry g;
    g.n = p->segments;
    g.radius = 0.5 * p->diameter;
    g.area = PI * g.radius * g.radius;
    g.dx = p->length / (g.n - 0.5);
    g.volume[0] = 0.5 * g.area * g.dx;
    g.volume[1] = g.area * g.dx;
    g.gain[0] = g.area / g.dx;
    g.gain[1] = 2.0 * g.area / g.dx;
    return g;
}

static inline double node_volume(const Geometry *g, int i) { return g->volume[i > 0]; }

static int unsteady(const LineParams *p) { return p->model == LINE_MODEL_UNSTEADY_THERMAL; }

/* Both models carry every state (the FMUs declare a fixed count per segment); the steady model keeps the thermal
 * modes and filtered flows at 0. */
size_t line_state_count(const LineParams *p) { return (size_t)p->segments * (2 + KT + KF); }

int line_check(const LineParams *p, char *message, size_t size) {
    if (p->segments < 1 || p->segments > LINE_MAX_SEGMENTS) {
        snprintf(message, size, "line_segments = %d is outside [1, %d]", p->segments, LINE_MAX_SEGMENTS);
        return 1;
    }
    if (p->model < 0 || p->model >= LINE_MODELS) {
        snprintf(message, size, "line_model = %d is not allowed; allowed: 0 (steady friction, isothermal), "
                 "1 (unsteady friction and wall heat transfer)", p->model);
        return 1;
    }
    if (p->friction < 0 || p->friction >= LINE_FRICTION_LAWS) {
        snprintf(message, size, "line_friction = %d is not allowed; allowed: 0 (laminar/Blasius blended), "
                 "1 (Turkseven & Ueda eq. 16), 2 (laminar)", p->friction);
        return 1;
    }
    if (!(p->length > 0.0)) {
        snprintf(message, size, "line_length = %g m must be > 0", p->length);
        return 1;
    }
    if (!(p->diameter > 0.0)) {
        snprintf(message, size, "line_diameter = %g m must be > 0", p->diameter);
        return 1;
    }
    return 0;
}

void line_initial_state(const LineParams *p, double p0, double *x) {
    const Geometry g = geometry_of(p);
    const size_t count = line_state_count(p);
    for (size_t i = 0; i < count; i++) x[i] = 0.0;
    for (int i = 0; i < g.n; i++) x[i] = p0 * node_volume(&g, i) / (AIR_GAS_CONSTANT * p->temperature);
}

void line_state_nominals(const LineParams *p, double p_nominal, double *nominal) {
    const Geometry g = geometry_of(p);
    const int n = g.n;
    /* flow scale: 1e-3 kg/s, the order of a proportional valve's full flow (LH-05 choked at 6 bar: 4e-3 kg/s) */
    const double q = 1e-3;
    for (int i = 0; i < n; i++) {
        nominal[i] = p_nominal * node_volume(&g, i) / (AIR_GAS_CONSTANT * p->temperature);
        nominal[n + i] = q;
    }
    /* temperatures on the scale of the wall temperature (dp/p = dT/T: the masses' relative error), filtered flows
     * on the flow scale */
    for (int i = 0; i < n * KT; i++) nominal[2 * n + i] = p->temperature;
    for (int i = 0; i < n * KF; i++) nominal[2 * n + n * KT + i] = q;
}

static double node_temperature(const LineParams *p, const double *x, int i) {
    double T = p->temperature;
    if (unsteady(p))
        for (int k = 0; k < KT; k++) T += x[2 * p->segments + i * KT + k];
    return T;
}

double line_inlet_pressure(const LineParams *p, const double *x) {
    const Geometry g = geometry_of(p);
    return x[0] / g.volume[0] * AIR_GAS_CONSTANT * node_temperature(p, x, 0);
}

/* Node temperatures, densities and pressures; the downstream end (index n) from the port-b inputs. */
typedef struct {
    double T[LINE_MAX_SEGMENTS + 1], rho[LINE_MAX_SEGMENTS + 1], P[LINE_MAX_SEGMENTS + 1];
} NodeState;

static int node_state(const LineParams *p, const Geometry *g, const double *x, const LinePortInputs *in, NodeState *s,
                      char *message, size_t size) {
    const int n = g->n;
    for (int i = 0; i < n; i++) {
        const double T = node_temperature(p, x, i);
        const double rho = x[i] / node_volume(g, i);
        if (!(rho > 0.0 && T > 0.0)) {
            if (message)
                snprintf(message, size, "line node %d of %d not physical: density %g kg/m3, temperature %g K (the "
                         "line was emptied faster than it can be refilled)", i + 1, n, rho, T);
            return 1;
        }
        s->T[i] = T, s->rho[i] = rho, s->P[i] = rho * AIR_GAS_CONSTANT * T;
    }
    s->T[n] = unsteady(p) ? in->T_b : p->temperature;
    s->P[n] = in->p_b;
    s->rho[n] = in->p_b / (AIR_GAS_CONSTANT * s->T[n]);
    return 0;
}

static inline LineFrictionFace face_of(const LineParams *p, const Geometry *g, const NodeState *s, int j, double q) {
    const double rho = 0.5 * (s->rho[j] + s->rho[j + 1]);
    LineFrictionFace f;
    f.steady = line_friction_coefficient(p->friction, q, rho, p->diameter, p->viscosity);
    f.nu_R2 = p->viscosity / (rho * g->radius * g->radius);
    f.shift = line_friction_turbulent_shift(p->friction, line_friction_reynolds(q, p->diameter, p->viscosity));
    return f;
}

static inline double kappa_R2_of(const LineParams *p, const Geometry *g, const NodeState *s, int i) {
    return p->viscosity / (LINE_PRANDTL * s->rho[i] * g->radius * g->radius);
}

/* The mass a face transports is its flow state q times phi(r), r = rho_up / rho_face (rho_face the mean of its two
 * nodes): phi = 1 while the upstream node holds at least a third of the downstream density (r >= 1/2), so small
 * signals, steady flow and the linearization are untouched; below, phi = 1 - (1 - 2r)^2 (C1 at r = 1/2) falls to 0
 * as the upstream node empties. It keeps every node's mass positive where the inertial flow state alone would
 * overdraw a node after an expansion wave (the real outflow of a near-empty volume chokes: rho c A -> 0); the
 * pressure force then turns q around. Mass and enthalpy use the same transported flow, so both balances hold. */
static inline double transport_factor(const NodeState *s, int j, double q) {
    const double up = q >= 0.0 ? s->rho[j] : s->rho[j + 1];
    const double r = up / (0.5 * (s->rho[j] + s->rho[j + 1]));
    if (r >= 0.5) return 1.0;
    const double d = 1.0 - 2.0 * r;
    return 1.0 - d * d;
}

int line_derivatives(const LineParams *p, const double *x, const LinePortInputs *in, double *dx, LinePortOutputs *out,
                     char *message, size_t size) {
    const Geometry g = geometry_of(p);
    const int n = g.n;
    NodeState s;
    if (node_state(p, &g, x, in, &s, message, size)) return 1;
    const double *M = x, *q = x + n, *theta = x + 2 * n, *w = x + 2 * n + n * KT;
    double *dM = dx, *dq = dx + n, *dtheta = dx + 2 * n, *dw = dx + 2 * n + n * KT;

    if (!unsteady(p))
        for (int i = 2 * n; i < n * (2 + KT + KF); i++) dx[i] = 0.0;
    /* momentum per face: dq/dt = A (p_up - p_down) / l - friction (convective momentum flux neglected) */
    for (int j = 0; j < n; j++) {
        const LineFrictionFace f = face_of(p, &g, &s, j, q[j]);
        double force = g.gain[j == n - 1] * (s.P[j] - s.P[j + 1]) - f.steady * q[j];
        if (unsteady(p)) force -= line_friction_unsteady(&f, q[j], w + j * KF, dw + j * KF);
        dq[j] = force;
    }

    /* transported mass flow per face */
    double flux[LINE_MAX_SEGMENTS];
    for (int j = 0; j < n; j++) flux[j] = q[j] * transport_factor(&s, j, q[j]);

    /* mass (and energy) per node */
    for (int i = 0; i < n; i++) {
        const double in_left = i == 0 ? in->m_flow_a : flux[i - 1];
        dM[i] = in_left - flux[i];
        if (!unsteady(p)) continue;
        /* enthalpy entering, relative to the node's own: H = sum_in m c_p (T_up - T) (upwind; leaving air carries T) */
        double H = 0.0;
        if (in_left > 0.0) H += in_left * CP * ((i == 0 ? in->T_a : s.T[i - 1]) - s.T[i]);
        if (flux[i] < 0.0) H -= flux[i] * CP * (s.T[i + 1] - s.T[i]);
        const double kappa_R2 = kappa_R2_of(p, &g, &s, i);
        const double relax = line_thermal_relaxation(kappa_R2, theta + i * KT);
        const double a = AIR_GAMMA * (AIR_GAS_CONSTANT * s.T[i] * dM[i] + H) / (M[i] * CP) - (AIR_GAMMA - 1.0) * relax;
        line_thermal_rates(kappa_R2, a, theta + i * KT, dtheta + i * KT);
    }
    out->p_a = s.P[0];
    out->T_a = s.T[0];
    out->m_flow_b = flux[n - 1];
    out->T_b = s.T[n - 1];
    return 0;
}

double line_mass(const LineParams *p, const double *x) {
    double sum = 0.0;
    for (int i = 0; i < p->segments; i++) sum += x[i];
    return sum;
}


double line_internal_energy(const LineParams *p, const double *x) {
    double sum = 0.0;
    for (int i = 0; i < p->segments; i++) sum += x[i] * node_temperature(p, x, i);
    return sum * CP / AIR_GAMMA;
}

double line_wall_heat_flow(const LineParams *p, const double *x) {
    if (!unsteady(p)) return 0.0;
    const Geometry g = geometry_of(p);
    double sum = 0.0;
    for (int i = 0; i < g.n; i++) {
        const double rho = x[i] / node_volume(&g, i);
        const double kappa_R2 = p->viscosity / (LINE_PRANDTL * rho * g.radius * g.radius);
        sum -= x[i] * CP * line_thermal_relaxation(kappa_R2, x + 2 * g.n + i * KT);
    }
    return sum;
}

/* Operator layout: per face (steady, nu_R2, shift), per node kappa_R2, the inlet node's decay rate
 * inlet_conductance dp_0/dM_0 (1/s, dp_0/dM_0 = R T_0 / V_0 at fixed temperature), then the factors of
 * (I - g L) for the last g (line_stiff_solve; g = NaN after a freeze): per face, per node, and g. */
#define INLET_RATE(n) (4 * (size_t)(n))
#define FACE_FACTORS(n) (INLET_RATE(n) + 1)
#define NODE_FACTORS(n) (FACE_FACTORS(n) + (size_t)(n) * LINE_FRICTION_FACTORS)
#define FACTORED_G(n) (NODE_FACTORS(n) + (size_t)(n) * LINE_THERMAL_FACTORS)
size_t line_stiff_size(const LineParams *p) { return LINE_STIFF_SIZE(p->segments); }
_Static_assert(LINE_STIFF_SIZE(1) == FACTORED_G(1) + 1, "LINE_STIFF_SIZE matches the layout");

void line_stiff_freeze(const LineParams *p, const double *x, const LinePortInputs *in, double inlet_conductance,
                       double *op) {
    const Geometry g = geometry_of(p);
    const int n = g.n;
    NodeState s;
    if (node_state(p, &g, x, in, &s, NULL, 0)) {
        /* not physical: no stiff part (the derivative rejects the state) */
        for (size_t i = 0; i < line_stiff_size(p); i++) op[i] = 0.0;
        op[FACTORED_G(n)] = NAN;
        return;
    }
    for (int j = 0; j < n; j++) {
        const LineFrictionFace f = face_of(p, &g, &s, j, x[n + j]);
        op[3 * j] = f.steady, op[3 * j + 1] = unsteady(p) ? f.nu_R2 : 0.0, op[3 * j + 2] = f.shift;
    }
    for (int i = 0; i < n; i++) op[3 * n + i] = unsteady(p) ? kappa_R2_of(p, &g, &s, i) : 0.0;
    op[INLET_RATE(n)] = inlet_conductance * AIR_GAS_CONSTANT * s.T[0] / g.volume[0];
    op[FACTORED_G(n)] = NAN;
}

static inline LineFrictionFace frozen_face(const double *op, int j) {
    return (LineFrictionFace){.steady = op[3 * j], .nu_R2 = op[3 * j + 1], .shift = op[3 * j + 2]};
}

void line_stiff_apply(const LineParams *p, const double *op, const double *v, double *Lv) {
    const int n = p->segments;
    for (int i = 0; i < n; i++) Lv[i] = 0.0;
    Lv[0] = -op[INLET_RATE(n)] * v[0];
    if (!unsteady(p)) {
        for (int j = 0; j < n; j++) Lv[n + j] = -op[3 * j] * v[n + j];
        for (int i = 2 * n; i < n * (2 + KT + KF); i++) Lv[i] = 0.0;
        return;
    }
    const size_t w0 = 2 * (size_t)n + (size_t)n * KT;
    for (int j = 0; j < n; j++) {
        const LineFrictionFace f = frozen_face(op, j);
        line_friction_apply(&f, v[n + j], v + w0 + j * KF, Lv + n + j, Lv + w0 + j * KF);
    }
    for (int i = 0; i < n; i++) line_thermal_apply(op[3 * n + i], v + 2 * n + i * KT, Lv + 2 * n + i * KT);
}

/* The divisions of the blocks' eliminations depend on g only: done once per g (the stages of one step share it). */
void line_stiff_solve(const LineParams *p, double *op, double g, double *r) {
    const int n = p->segments;
    r[0] /= 1.0 + g * op[INLET_RATE(n)];
    if (!unsteady(p)) {
        for (int j = 0; j < n; j++) r[n + j] /= 1.0 + g * op[3 * j];
        return;
    }
    double *face_factors = op + FACE_FACTORS(n), *node_factors = op + NODE_FACTORS(n);
    if (op[FACTORED_G(n)] != g) {
        for (int j = 0; j < n; j++) {
            const LineFrictionFace f = frozen_face(op, j);
            line_friction_factor(&f, g, face_factors + j * LINE_FRICTION_FACTORS);
        }
        for (int i = 0; i < n; i++) line_thermal_factor(op[3 * n + i], g, node_factors + i * LINE_THERMAL_FACTORS);
        op[FACTORED_G(n)] = g;
    }
    const size_t w0 = 2 * (size_t)n + (size_t)n * KT;
    for (int j = 0; j < n; j++) line_friction_solve_factored(face_factors + j * LINE_FRICTION_FACTORS, r + n + j, r + w0 + j * KF);
    for (int i = 0; i < n; i++) line_thermal_solve_factored(node_factors + i * LINE_THERMAL_FACTORS, r + 2 * n + i * KT);
}
