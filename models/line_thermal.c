#include "line_thermal.h"

#include "air.h"

const double line_thermal_c[LINE_THERMAL_MODES] = {0.7013, 0.1808, 0.0840, 0.0339};
const double line_thermal_d[LINE_THERMAL_MODES] = {5.828, 41.51, 328.7, 6284.0};

double line_thermal_relaxation(double kappa_R2, const double *theta) {
    double sum = 0.0;
    for (int k = 0; k < LINE_THERMAL_MODES; k++) sum += line_thermal_d[k] * theta[k];
    return kappa_R2 * sum;
}

void line_thermal_rates(double kappa_R2, double a, const double *theta, double *dtheta) {
    for (int k = 0; k < LINE_THERMAL_MODES; k++)
        dtheta[k] = line_thermal_c[k] * a - line_thermal_d[k] * kappa_R2 * theta[k];
}

void line_thermal_apply(double kappa_R2, const double *v, double *Lv) {
    const double coupling = (AIR_GAMMA - 1.0) * line_thermal_relaxation(kappa_R2, v);
    for (int k = 0; k < LINE_THERMAL_MODES; k++)
        Lv[k] = -line_thermal_d[k] * kappa_R2 * v[k] - line_thermal_c[k] * coupling;
}

/* (1 + g lambda_k) z_k + g (gamma - 1) c_k S = r_k with S = sum lambda_j z_j:
 * S = [sum lambda_k r_k / (1 + g lambda_k)] / [1 + g (gamma - 1) sum lambda_k c_k / (1 + g lambda_k)].
 * factors: 1 / (1 + g lambda_k), lambda_k / (1 + g lambda_k) / den (the weights of S), g (gamma - 1) c_k / (1 + g
 * lambda_k) (K each). */
void line_thermal_factor(double kappa_R2, double g, double *factors) {
    const int K = LINE_THERMAL_MODES;
    double den = 1.0;
    for (int k = 0; k < K; k++) {
        const double lambda = line_thermal_d[k] * kappa_R2;
        const double inv = 1.0 / (1.0 + g * lambda);
        factors[k] = inv;
        factors[K + k] = lambda * inv;
        factors[2 * K + k] = g * (AIR_GAMMA - 1.0) * line_thermal_c[k] * inv;
        den += g * (AIR_GAMMA - 1.0) * lambda * line_thermal_c[k] * inv;
    }
    for (int k = 0; k < K; k++) factors[K + k] /= den;
}

void line_thermal_solve_factored(const double *factors, double *r) {
    const int K = LINE_THERMAL_MODES;
    double S = 0.0;
    for (int k = 0; k < K; k++) S += factors[K + k] * r[k];
    for (int k = 0; k < K; k++) r[k] = r[k] * factors[k] - factors[2 * K + k] * S;
}

void line_thermal_solve(double kappa_R2, double g, double *r) {
    double factors[LINE_THERMAL_FACTORS];
    line_thermal_factor(kappa_R2, g, factors);
    line_thermal_solve_factored(factors, r);
}
