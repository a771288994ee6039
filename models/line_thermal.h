/* Heat exchange between the gas of one line node and the tube wall, as relaxing thermal modes.
 *
 * Per node: mass M, volume V, temperature T = T_wall + sum_k theta_k, pressure p = M R T / V. With the enthalpy
 * flowing in H = sum_in m_f c_p (T_up,f - T) and the wall heat flow Q = -M c_p sum_k lambda_k theta_k:
 *   energy    M c_p dT/dt = V dp/dt + H + Q
 *   modes     dtheta_k/dt = c_k a - lambda_k theta_k,   a = (V dp/dt + H) / (M c_p)  (adiabatic temperature rate)
 * with sum c_k = 1, lambda_k = d_k kappa / R^2, kappa = nu / Pr. Solved for the rates (Lambda = sum lambda_k theta_k):
 *   V dp/dt = gamma R T dM/dt + (gamma - 1) H - gamma R M Lambda,   a = (gamma R T dM/dt + gamma H) / (M c_p) - (gamma - 1) Lambda
 * Linearised about rest this gives the node's compliance (V / R T0) [1 - beta F(s^ Pr)], beta = (gamma - 1)/gamma,
 * F = sum c_k s^/(s^ + d_k), against Bergh-Tijdeman's exact 1/n = 1 - beta I2(sqrt(s^ Pr)) / I0(sqrt(s^ Pr)); the
 * exact partial fractions are c_k = 4/j0k^2, d_k = j0k^2. At rest theta -> 0: the gas relaxes to the wall. */
#ifndef LINE_THERMAL_H
#define LINE_THERMAL_H

#define LINE_THERMAL_MODES 4

/* Prandtl number of air at 300 K, Incropera & DeWitt Table A.4 (as cosim/bergh_tijdeman.py). */
#define LINE_PRANDTL 0.707

/* The mode weights c_k and rates d_k: a 4-mode fit of F with sum c = 1 (the set "fitT4" of
 * ../shared/data/line-model-feasibility.md: max relative error of F 0.73 % over s^ Pr = 0.07 .. 1.4e4). */
extern const double line_thermal_c[LINE_THERMAL_MODES];
extern const double line_thermal_d[LINE_THERMAL_MODES];

/* Lambda = sum_k lambda_k theta_k (1/s times K), with kappa_R2 = kappa / R^2 (1/s). */
double line_thermal_relaxation(double kappa_R2, const double *theta);

/* dtheta_k = c_k a - lambda_k theta_k for the adiabatic temperature rate a (K/s). */
void line_thermal_rates(double kappa_R2, double a, const double *theta, double *dtheta);

/* The node's block of the stiff operator on theta (the theta-dependence of a through Lambda):
 *   L theta = -lambda theta - (gamma - 1) c (lambda . theta).
 * apply: Lv = L v. solve: r <- (I - g L)^-1 r in O(K) (diagonal plus rank one, Sherman-Morrison). */
void line_thermal_apply(double kappa_R2, const double *v, double *Lv);
void line_thermal_solve(double kappa_R2, double g, double *r);
/* The same solve in two parts (as line_friction_factor): the divisions once per g (LINE_THERMAL_FACTORS doubles). */
#define LINE_THERMAL_FACTORS (3 * LINE_THERMAL_MODES)
void line_thermal_factor(double kappa_R2, double g, double *factors);
void line_thermal_solve_factored(const double *factors, double *r);

#endif
