#include "line_friction.h"

#include <math.h>

#define PI 3.14159265358979323846

const double line_friction_m[LINE_FRICTION_TERMS] = {1.526, 3.707, 8.856, 22.00, 149.1};
const double line_friction_n[LINE_FRICTION_TERMS] = {32.16, 184.0, 1039.0, 5948.0, 59746.0};

static const double LOG10_15_29 = 1.18440748541232; /* log10(15.29) */
static const double LN_10 = 2.30258509299404568;
static const double RE_LAMINAR = 2300.0, RE_TURBULENT = 4000.0;

double line_friction_reynolds(double q, double D, double mu) { return 4.0 * fabs(q) / (PI * D * mu); }

double line_friction_turbulent_weight(double Re) {
    if (Re <= RE_LAMINAR) return 0.0;
    if (Re >= RE_TURBULENT) return 1.0;
    const double s = (Re - RE_LAMINAR) / (RE_TURBULENT - RE_LAMINAR);
    return s * s * (3.0 - 2.0 * s);
}

/* Darcy factors: laminar 64/Re (Hagen-Poiseuille), turbulent 0.3164 Re^-1/4 (Blasius). The friction force per
 * face, lambda (l/D) rho v^2/2 A, gives dq/dt = -f q with f = lambda |v| / (2 D) = (nu / (2 D^2)) lambda Re. */
double line_friction_coefficient(int law, double q, double rho, double D, double mu) {
    const double nu_term = mu / (rho * D * D); /* nu / D^2, 1/s */
    const double Re = line_friction_reynolds(q, D, mu);
    switch (law) {
    case LINE_FRICTION_PAPER: /* eq. (16): (32 mu/D^2 + 0.158 Re^(3/4) mu/D^2) / rho */
        return nu_term * (32.0 + 0.158 * sqrt(Re * sqrt(Re)));
    case LINE_FRICTION_LAMINAR:
        return 32.0 * nu_term;
    default: {
        const double w = line_friction_turbulent_weight(Re);
        if (w == 0.0) return 32.0 * nu_term;
        const double turbulent = 0.5 * 0.3164 * sqrt(Re * sqrt(Re)); /* lambda Re / 2 = 0.1582 Re^(3/4) */
        return nu_term * ((1.0 - w) * 32.0 + w * turbulent);
    }
    }
}

double line_friction_turbulent_shift(int law, double Re) {
    if (law == LINE_FRICTION_LAMINAR) return 0.0;
    const double w = line_friction_turbulent_weight(Re);
    if (w == 0.0) return 0.0;
    /* Re^kappa with kappa = log10(15.29) - 0.0567 log10(Re), as exp(kappa ln Re): one log and one exp (this runs
     * per face and evaluation) */
    const double ln_Re = log(Re);
    const double kappa = LOG10_15_29 - 0.0567 * ln_Re / LN_10;
    return w * exp(kappa * ln_Re) / 12.86;
}

double line_friction_unsteady(const LineFrictionFace *face, double q, const double *w, double *dw) {
    double sum = 0.0;
    for (int k = 0; k < LINE_FRICTION_TERMS; k++) {
        const double y = q - w[k];
        sum += line_friction_m[k] * y;
        dw[k] = (line_friction_n[k] + face->shift) * face->nu_R2 * y;
    }
    return 4.0 * face->nu_R2 * sum;
}

void line_friction_apply(const LineFrictionFace *face, double vq, const double *vw, double *Lq, double *Lw) {
    double sum = 0.0;
    for (int k = 0; k < LINE_FRICTION_TERMS; k++) {
        const double y = vq - vw[k];
        sum += line_friction_m[k] * y;
        Lw[k] = (line_friction_n[k] + face->shift) * face->nu_R2 * y;
    }
    *Lq = -face->steady * vq - 4.0 * face->nu_R2 * sum;
}

/* (I - g L) z = r with b_k = 4 nu_R2 m_k, r_k = (n_k + B) nu_R2:
 *   (1 + g f + g sum b) z_q - g sum b_k z_k = r_q,   -g r_k z_q + (1 + g r_k) z_k = r_wk
 * -> z_k = (r_wk + g r_k z_q) / (1 + g r_k), and z_q (1 + g f + g sum b_k / (1 + g r_k)) = r_q + g sum b_k r_wk / (1 + g r_k).
 * The pivot is >= 1 for g >= 0: always solvable. factors: 1 / (1 + g r_k), g b_k / (1 + g r_k), g r_k / (1 + g r_k)
 * (K each), then 1 / pivot. */
void line_friction_factor(const LineFrictionFace *face, double g, double *factors) {
    const int K = LINE_FRICTION_TERMS;
    double pivot = 1.0 + g * face->steady;
    for (int k = 0; k < K; k++) {
        const double rate = (line_friction_n[k] + face->shift) * face->nu_R2;
        const double inv = 1.0 / (1.0 + g * rate);
        factors[k] = inv;
        factors[K + k] = g * 4.0 * face->nu_R2 * line_friction_m[k] * inv;
        factors[2 * K + k] = g * rate * inv;
        pivot += factors[K + k];
    }
    factors[3 * K] = 1.0 / pivot;
}

void line_friction_solve_factored(const double *factors, double *rq, double *rw) {
    const int K = LINE_FRICTION_TERMS;
    double rhs = *rq;
    for (int k = 0; k < K; k++) rhs += factors[K + k] * rw[k];
    const double zq = rhs * factors[3 * K];
    *rq = zq;
    for (int k = 0; k < K; k++) rw[k] = rw[k] * factors[k] + factors[2 * K + k] * zq;
}

void line_friction_solve(const LineFrictionFace *face, double g, double *rq, double *rw) {
    double factors[LINE_FRICTION_FACTORS];
    line_friction_factor(face, g, factors);
    line_friction_solve_factored(factors, rq, rw);
}
