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
 * S = [sum lambda_k r_k / (1 + g lambda_k)] / [1 + g (gamma - 1) sum lambda_k c_k / (1 + g lambda_k)]. */
void line_thermal_solve(double kappa_R2, double g, double *r) {
    double num = 0.0, den = 1.0, inv[LINE_THERMAL_MODES];
    for (int k = 0; k < LINE_THERMAL_MODES; k++) {
        const double lambda = line_thermal_d[k] * kappa_R2;
        inv[k] = 1.0 / (1.0 + g * lambda);
        num += lambda * r[k] * inv[k];
        den += g * (AIR_GAMMA - 1.0) * lambda * line_thermal_c[k] * inv[k];
    }
    const double S = num / den;
    for (int k = 0; k < LINE_THERMAL_MODES; k++) r[k] = (r[k] - g * (AIR_GAMMA - 1.0) * line_thermal_c[k] * S) * inv[k];
}
