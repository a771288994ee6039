/* Wall friction of one line face (mass-flow form): the steady laws and the unsteady, frequency-dependent part.
 *
 * Momentum of a face of length l carrying the mass flow q (kg/s):
 *   dq/dt = A (p_up - p_down) / l - F,
 *   F     = f(q) q + (4 nu / R^2) sum_k m_k (q - w_k),        f: steady coefficient (1/s), R: tube radius
 *   dw_k/dt = (n_k + B) (nu / R^2) (q - w_k)                  one filtered flow w_k per term
 *
 * The unsteady part is Zielke's (1968) laminar convolution 2 tau_w / R = (4 mu / R^2) int W(t - u) dV/du du with
 * W(tau) = sum_k m_k exp(-n_k tau), tau = nu t / R^2, written with y_k = q - w_k (equal for constant nu), so that
 * no dq/dt is needed. In the Laplace domain, with s^ = s R^2 / nu:
 *   -A dp/dx = s q G(s^),  G = 1 + 8/s^ + 4 sum_k m_k / (s^ + n_k)
 * against the exact laminar (Womersley) G = I0(sqrt s^) / I2(sqrt s^). At low frequency G -> 8/s^ + 1 + 4 sum m/n:
 * the steady law plus the 4/3 inertance correction of a parabolic profile (sum m/n = 1/12 exactly; 0.0823 here).
 *
 * Turbulent regime: Vardy & Brown's smooth-pipe weighting function (J. Sound Vib. 259(5), 2003, 1011-1036),
 * W(tau) = A* exp(-B* tau) / sqrt(tau), A* = 1/(2 sqrt(pi)), B* = Re^kappa / 12.86, kappa = log10(15.29 Re^-0.0567),
 * equals the laminar W (whose small-tau limit is A* / sqrt(tau)) times exp(-B* tau). Multiplying a sum of exponentials
 * by exp(-B* tau) shifts every n_k by B*; B = w(Re) B*(Re) with the same smooth Re 2300-4000 blend w as the steady law
 * (B = 0 for the laminar law). */
#ifndef LINE_FRICTION_H
#define LINE_FRICTION_H

#define LINE_FRICTION_TERMS 5

typedef enum {
    LINE_FRICTION_BLENDED = 0, /* Hagen-Poiseuille below Re 2300, Blasius above 4000, smoothstep between (default) */
    LINE_FRICTION_PAPER = 1,   /* Turkseven & Ueda eq. (16)/(43): laminar + turbulent terms added */
    LINE_FRICTION_LAMINAR = 2  /* Hagen-Poiseuille at every Reynolds number */
} LineFriction;
#define LINE_FRICTION_LAWS 3

/* The weighting-function terms m_k, n_k (dimensionless): a 5-term fit of Zielke's W (the set "fit5" of
 * ../shared/data/line-model-feasibility.md: max relative error of G - 1 2.1 % over s^ = 0.1 .. 2e4). */
extern const double line_friction_m[LINE_FRICTION_TERMS];
extern const double line_friction_n[LINE_FRICTION_TERMS];

/* Reynolds number 4 |q| / (pi D mu), independent of density. */
double line_friction_reynolds(double q, double diameter, double viscosity);

/* Steady friction coefficient f (1/s) in dq/dt = ... - f q, for mass flow q (kg/s) at density rho (kg/m^3). */
double line_friction_coefficient(int law, double q, double rho, double diameter, double viscosity);

/* Weight of the turbulent law at Reynolds number Re: 0 below 2300, 1 above 4000, smoothstep between. */
double line_friction_turbulent_weight(double Re);

/* Shift B (dimensionless) of every n_k at Reynolds number Re for the steady law `law`. */
double line_friction_turbulent_shift(int law, double Re);

/* The frozen (linear) friction of one face: F = steady q + nu_R2 (4 sum m_k (q - w_k)), dw_k = (n_k + shift) nu_R2 (q - w_k). */
typedef struct {
    double steady; /* f, 1/s */
    double nu_R2;  /* nu / R^2, 1/s */
    double shift;  /* B */
} LineFrictionFace;

/* Unsteady friction term (4 nu/R^2) sum m_k (q - w_k) (1/s times kg/s); writes dw[k]. */
double line_friction_unsteady(const LineFrictionFace *face, double q, const double *w, double *dw);

/* The face's block of the stiff operator on (q, w_1..w_K), with the face's pressure force left out:
 *   L (q, w) = (-(steady + 4 nu_R2 sum m) q + 4 nu_R2 sum m_k w_k,  (n_k + shift) nu_R2 (q - w_k)).
 * apply: (Lq, Lw) = L (vq, vw). solve: (rq, rw) <- (I - g L)^-1 (rq, rw), in O(K) (arrowhead elimination). */
void line_friction_apply(const LineFrictionFace *face, double vq, const double *vw, double *Lq, double *Lw);
void line_friction_solve(const LineFrictionFace *face, double g, double *rq, double *rw);
/* The same solve in two parts, for many right-hand sides with one g (the stages of a step): the divisions once
 * (factors: LINE_FRICTION_FACTORS doubles), then line_friction_solve_factored per right-hand side. */
#define LINE_FRICTION_FACTORS (3 * LINE_FRICTION_TERMS + 1)
void line_friction_factor(const LineFrictionFace *face, double g, double *factors);
void line_friction_solve_factored(const double *factors, double *rq, double *rw);

#endif
