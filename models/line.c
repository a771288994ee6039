#include "line.h"

#include <math.h>
#include <stdio.h>

#include "air.h"

#define PI 3.14159265358979323846

int line_check(const LineParams *p, char *message, size_t size) {
    if (p->segments < 1 || p->segments > LINE_MAX_SEGMENTS) {
        snprintf(message, size, "line_segments = %d is outside [1, %d]", p->segments, LINE_MAX_SEGMENTS);
        return 1;
    }
    if (p->friction < LINE_FRICTION_BLENDED || p->friction > LINE_FRICTION_LAMINAR) {
        snprintf(message, size, "line_friction = %d is outside [0, 2]", p->friction);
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

static double cell_volume(const LineParams *p) {
    return 0.25 * PI * p->diameter * p->diameter * p->length / p->segments;
}

void line_initial_state(const LineParams *p, double p0, double *x) {
    const int n = p->segments;
    const double m0 = p0 * cell_volume(p) / (AIR_GAS_CONSTANT * p->temperature);
    for (int i = 0; i < n; i++) {
        x[i] = m0;
        x[n + i] = 0.0;
    }
}

void line_state_nominals(const LineParams *p, double p_nominal, double *nominal) {
    const int n = p->segments;
    const double m0 = p_nominal * cell_volume(p) / (AIR_GAS_CONSTANT * p->temperature);
    /* flow scale: 1e-3 kg/s, the order of a proportional valve's full flow (LH-05 choked at 6 bar: 4e-3 kg/s) */
    const double q = 1e-3;
    for (int i = 0; i < n; i++) {
        nominal[i] = m0;
        nominal[n + i] = q;
    }
}

/* Reynolds number Re = rho v D / mu = 4 |q| / (pi D mu), independent of density.
 * Darcy factors: laminar 64/Re (Hagen-Poiseuille), turbulent 0.3164 Re^-1/4 (Blasius). The friction force per
 * face, lambda (l/D) rho v^2/2 A, gives dq/dt = -f q with f = lambda |v| / (2 D) = (nu / (2 D^2)) lambda Re. */
static inline double friction_coefficient(int friction, double q, double rho, double D, double mu) {
    const double nu_term = mu / (rho * D * D); /* nu / D^2, 1/s */
    const double Re = 4.0 * fabs(q) / (PI * D * mu);
    switch (friction) {
    case LINE_FRICTION_PAPER: /* eq. (16): (32 mu/D^2 + 0.158 Re^(3/4) mu/D^2) / rho */
        return nu_term * (32.0 + 0.158 * sqrt(Re * sqrt(Re)));
    case LINE_FRICTION_LAMINAR:
        return 32.0 * nu_term;
    default: {
        const double lo = 2300.0, hi = 4000.0;
        if (Re <= lo) return 32.0 * nu_term;
        const double turbulent = 0.5 * 0.3164 * sqrt(Re * sqrt(Re)); /* lambda Re / 2 = 0.1582 Re^(3/4) */
        if (Re >= hi) return nu_term * turbulent;
        const double s = (Re - lo) / (hi - lo), w = s * s * (3.0 - 2.0 * s);
        return nu_term * ((1.0 - w) * 32.0 + w * turbulent);
    }
    }
}

double line_friction_coefficient(int friction, double q, double rho, double D, double mu) {
    return friction_coefficient(friction, q, rho, D, mu);
}

void line_derivatives(const LineParams *p, const double *x, double m_flow_a, double p_b, double *dx, double *p_a,
                      double *m_flow_b) {
    const int n = p->segments;
    const double *m = x, *q = x + n;
    double *dm = dx, *dq = dx + n;
    const double volume = cell_volume(p);
    const double area = volume * n / p->length;
    const double dxl = p->length / n;
    const double RT = AIR_GAS_CONSTANT * p->temperature;
    const double gain = area * RT / dxl; /* dq/dt per unit density difference across a full face */
    const double inv_volume = 1.0 / volume;

    /* mass balance per cell */
    dm[0] = m_flow_a - q[0];
    for (int i = 1; i < n; i++) dm[i] = q[i - 1] - q[i];

    /* momentum per face: dq/dt = A (p_up - p_down) / l - f q (convective momentum flux neglected) */
    double rho_up = m[0] * inv_volume;
    for (int j = 0; j < n; j++) {
        const int last = (j == n - 1);
        const double rho_down = last ? p_b / RT : m[j + 1] * inv_volume;
        const double f = friction_coefficient(p->friction, q[j], 0.5 * (rho_up + rho_down), p->diameter,
                                                   p->viscosity);
        dq[j] = (last ? 2.0 : 1.0) * gain * (rho_up - rho_down) - f * q[j]; /* the last face is dx/2 long */
        rho_up = rho_down;
    }
    *p_a = m[0] * inv_volume * RT;
    *m_flow_b = q[n - 1];
}

double line_inlet_pressure(const LineParams *p, const double *x) {
    return x[0] / cell_volume(p) * AIR_GAS_CONSTANT * p->temperature;
}

double line_mass(const LineParams *p, const double *x) {
    double sum = 0.0;
    for (int i = 0; i < p->segments; i++) sum += x[i];
    return sum;
}
