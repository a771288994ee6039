/* Two embedded Runge-Kutta methods behind one interface (solver.h), both with a PI step-size controller
 * (Gustafsson) and an error norm weighted per state by (rtol |x| + rtol * nominal); the step size is carried across
 * communication steps and the last step of each interval is shortened to land on the communication point.
 *   - explicit Dormand & Prince (1980) 5(4) with first-same-as-last, for problems without a stiff part;
 *   - additive (IMEX) Runge-Kutta of Kennedy & Carpenter (2003, Appl. Numer. Math. 44, 139-181) for problems with
 *     one: the model's frozen stiff operator L (solver.h) goes through the L-stable ESDIRK tableau, f - L x through
 *     the explicit one, whose stability region is kept for the non-stiff (acoustic) modes. L is frozen at the start
 *     of each step; each implicit stage is one solve with (I - h gamma L). ARK3(2)4L[2]SA by default (4 stages:
 *     per step 3 solves and 4 evaluations); ARK4(3)6L[2]SA with -DARK_TABLEAU=ark436 (6 stages: 5 and 6). On the
 *     actuator at 10 m the third-order pair costs fewer evaluations per simulated ms at every tolerance from 1e-6
 *     to 1e-3 (14.0 against 16.8 at 1e-6, 5.1 against 7.1 at 1e-3; sine input), its error staying far inside the
 *     golden-trace bands at the default 1e-6. */
#include "solver.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#ifndef ARK_TABLEAU
#define ARK_TABLEAU ark324
#endif

static const double c2 = 1.0 / 5, c3 = 3.0 / 10, c4 = 4.0 / 5, c5 = 8.0 / 9;
static const double a21 = 1.0 / 5;
static const double a31 = 3.0 / 40, a32 = 9.0 / 40;
static const double a41 = 44.0 / 45, a42 = -56.0 / 15, a43 = 32.0 / 9;
static const double a51 = 19372.0 / 6561, a52 = -25360.0 / 2187, a53 = 64448.0 / 6561, a54 = -212.0 / 729;
static const double a61 = 9017.0 / 3168, a62 = -355.0 / 33, a63 = 46732.0 / 5247, a64 = 49.0 / 176,
                    a65 = -5103.0 / 18656;
static const double b1 = 35.0 / 384, b3 = 500.0 / 1113, b4 = 125.0 / 192, b5 = -2187.0 / 6784, b6 = 11.0 / 84;
/* error coefficients: b (5th order) minus b-hat (4th order) */
static const double e1 = 71.0 / 57600, e3 = -71.0 / 16695, e4 = 71.0 / 1920, e5 = -17253.0 / 339200,
                    e6 = 22.0 / 525, e7 = -1.0 / 40;

#define MAX_STEPS_PER_INTERVAL 20000 /* a 1 ms interval at 50 ns steps: no healthy model needs more */

void solver_init(Solver *s, double *workspace, size_t capacity) {
    memset(s, 0, sizeof *s);
    s->work = workspace;
    s->capacity = capacity;
    solver_reset(s);
}

void solver_reset(Solver *s) {
    s->h = 0.0;
    s->error_ratio_previous = 1e-4;
    s->have_derivative = 0;
}

void solver_inputs_changed(Solver *s) { s->have_derivative = 0; }

/* Non-finite derivatives need no check here: they make the error estimate NaN, which rejects the step. */
static int evaluate(Solver *s, const SolverProblem *p, double t, const double *x, double *dx) {
    s->evaluations++;
    return p->derivatives(p->context, t, x, dx);
}

/* One attempted step of size h from (t, x): the new state in y, its weighted error norm, and f(t + h, y) in a
 * workspace vector (returned through *derivative). Nonzero: a stage was at a non-physical state (reject). */
typedef int (*StepAttempt)(Solver *s, const SolverProblem *p, double t, const double *x, double h, double *y,
                           double *norm, double **derivative);

static double error_norm(const SolverProblem *p, const double *x, const double *y, const double *err) {
    double norm = 0.0;
    for (size_t i = 0; i < p->n; i++) {
        const double scale = p->rtol * (fabs(x[i]) > fabs(y[i]) ? fabs(x[i]) : fabs(y[i])) + p->rtol * p->nominal[i];
        const double r = err[i] / scale;
        norm += r * r;
    }
    return sqrt(norm / (double)p->n);
}

/* Dormand-Prince 5(4); workspace: k[0..6], stage state, error (9 vectors). k[0] = f(t, x) on entry. */
static int dopri_attempt(Solver *s, const SolverProblem *p, double t, const double *x, double h, double *y,
                         double *norm, double **derivative) {
    const size_t n = p->n;
    double *k[7];
    for (int i = 0; i < 7; i++) k[i] = s->work + (size_t)i * s->capacity;
    double *err = s->work + 8 * s->capacity;
    size_t i;
    for (i = 0; i < n; i++) y[i] = x[i] + h * a21 * k[0][i];
    if (evaluate(s, p, t + c2 * h, y, k[1])) return 1;
    for (i = 0; i < n; i++) y[i] = x[i] + h * (a31 * k[0][i] + a32 * k[1][i]);
    if (evaluate(s, p, t + c3 * h, y, k[2])) return 1;
    for (i = 0; i < n; i++) y[i] = x[i] + h * (a41 * k[0][i] + a42 * k[1][i] + a43 * k[2][i]);
    if (evaluate(s, p, t + c4 * h, y, k[3])) return 1;
    for (i = 0; i < n; i++) y[i] = x[i] + h * (a51 * k[0][i] + a52 * k[1][i] + a53 * k[2][i] + a54 * k[3][i]);
    if (evaluate(s, p, t + c5 * h, y, k[4])) return 1;
    for (i = 0; i < n; i++)
        y[i] = x[i] + h * (a61 * k[0][i] + a62 * k[1][i] + a63 * k[2][i] + a64 * k[3][i] + a65 * k[4][i]);
    if (evaluate(s, p, t + h, y, k[5])) return 1;
    for (i = 0; i < n; i++)
        y[i] = x[i] + h * (b1 * k[0][i] + b3 * k[2][i] + b4 * k[3][i] + b5 * k[4][i] + b6 * k[5][i]);
    if (evaluate(s, p, t + h, y, k[6])) return 1;
    for (i = 0; i < n; i++)
        err[i] = h * (e1 * k[0][i] + e3 * k[2][i] + e4 * k[3][i] + e5 * k[4][i] + e6 * k[5][i] + e7 * k[6][i]);
    *norm = error_norm(p, x, y, err);
    *derivative = k[6];
    return 0;
}

/* Additive Runge-Kutta tableaux (Kennedy & Carpenter 2003): explicit A_E, implicit ESDIRK A_I with diagonal gamma
 * (first stage explicit, stiffly accurate: the last row of A_I is b), shared weights b and embedded b^. */
#define ARK_STAGES_MAX 6
typedef struct {
    int stages;
    double order; /* of the error estimate (the embedded method's order + 1), h^order */
    double gamma;
    double c[ARK_STAGES_MAX], ae[ARK_STAGES_MAX][ARK_STAGES_MAX], ai[ARK_STAGES_MAX][ARK_STAGES_MAX];
    double b[ARK_STAGES_MAX], bhat[ARK_STAGES_MAX];
} ArkTableau;

/* ARK4(3)6L[2]SA, Tables 3-4 of the ERK and ESDIRK parts. */
static const ArkTableau ark436 __attribute__((unused)) = {
    6, 4.0, 0.25,
    {0.0, 0.5, 83.0 / 250, 31.0 / 50, 17.0 / 20, 1.0},
    {{0},
     {0.5},
     {13861.0 / 62500, 6889.0 / 62500},
     {-116923316275.0 / 2393684061468, -2731218467317.0 / 15368042101831, 9408046702089.0 / 11113171139209},
     {-451086348788.0 / 2902428689909, -2682348792572.0 / 7519795681897, 12662868775082.0 / 11960479115383,
      3355817975965.0 / 11060851509271},
     {647845179188.0 / 3216320057751, 73281519250.0 / 8382639484533, 552539513391.0 / 3454668386233,
      3354512671639.0 / 8306763924573, 4040.0 / 17871}},
    {{0},
     {0.25},
     {8611.0 / 62500, -1743.0 / 31250},
     {5012029.0 / 34652500, -654441.0 / 2922500, 174375.0 / 388108},
     {15267082809.0 / 155376265600, -71443401.0 / 120774400, 730878875.0 / 902184768, 2285395.0 / 8070912},
     {82889.0 / 524892, 0.0, 15625.0 / 83664, 69875.0 / 102672, -2260.0 / 8211}},
    {82889.0 / 524892, 0.0, 15625.0 / 83664, 69875.0 / 102672, -2260.0 / 8211, 0.25},
    {4586570599.0 / 29645900160, 0.0, 178811875.0 / 945068544, 814220225.0 / 1159782912, -3700637.0 / 11593932,
     61727.0 / 225920}};

/* ARK3(2)4L[2]SA, Tables 1-2: 4 stages, 3 implicit solves and 4 evaluations per step against 5 and 6. */
#define ARK3_GAMMA (1767732205903.0 / 4055673282236)
static const ArkTableau ark324 __attribute__((unused)) = {
    4, 3.0, ARK3_GAMMA,
    {0.0, 2.0 * ARK3_GAMMA, 3.0 / 5, 1.0},
    {{0},
     {1767732205903.0 / 2027836641118},
     {5535828885825.0 / 10492691773637, 788022342437.0 / 10882634858940},
     {6485989280629.0 / 16251701735622, -4246266847089.0 / 9704473918619, 10755448449292.0 / 10357097424841}},
    {{0},
     {ARK3_GAMMA},
     {2746238789719.0 / 10658868560708, -640167445237.0 / 6845629431997},
     {1471266399579.0 / 7840856788654, -4482444167858.0 / 7529755066697, 11266239266428.0 / 11593286722821}},
    {1471266399579.0 / 7840856788654, -4482444167858.0 / 7529755066697, 11266239266428.0 / 11593286722821,
     ARK3_GAMMA},
    {2756255671327.0 / 12835298489170, -10771552573575.0 / 22201958757719, 9247589265047.0 / 10645013368117,
     2193209047091.0 / 5459859503100}};

static const ArkTableau *const ark = &ARK_TABLEAU;

/* Workspace: F[0..s-1] = f(Y_i), LY[0..s-1] = L Y_i, and one scratch vector (2 s + 2 vectors with y). F[0] = f(t, x)
 * on entry. Stage i: Y_i = (I - h gamma L)^-1 [x + h sum_j (a_E,ij (F_j - LY_j) + a_I,ij LY_j)], and
 * L Y_i = (Y_i - rhs) / (h gamma) without another product. */
static int ark_attempt(Solver *s, const SolverProblem *p, double t, const double *x, double h, double *y,
                       double *norm, double **derivative) {
    const size_t n = p->n, cap = s->capacity;
    const int stages = ark->stages;
    double *F[ARK_STAGES_MAX], *LY[ARK_STAGES_MAX];
    for (int i = 0; i < stages; i++) F[i] = s->work + (size_t)i * cap, LY[i] = s->work + (size_t)(stages + i) * cap;
    double *rhs = s->work + (size_t)(2 * stages) * cap; /* y is the last vector (solver_advance) */
    if (p->stiff_freeze(p->context, t, x)) return 1;
    p->stiff_apply(p->context, x, LY[0]);
    const double hg = h * ark->gamma;
    const double inv_hg = 1.0 / hg;
    for (int stage = 1; stage < stages; stage++) {
        /* one pass per earlier stage: rhs = x + h sum_j (a_E F_j + (a_I - a_E) LY_j) */
        memcpy(rhs, x, n * sizeof(double));
        for (int j = 0; j < stage; j++) {
            const double ae = h * ark->ae[stage][j], ai = h * (ark->ai[stage][j] - ark->ae[stage][j]);
            const double *Fj = F[j], *Lj = LY[j];
            for (size_t i = 0; i < n; i++) rhs[i] += ae * Fj[i] + ai * Lj[i];
        }
        memcpy(y, rhs, n * sizeof(double));
        if (p->stiff_solve(p->context, hg, y)) return 1;
        double *Ls = LY[stage];
        for (size_t i = 0; i < n; i++) Ls[i] = (y[i] - rhs[i]) * inv_hg;
        if (evaluate(s, p, t + ark->c[stage] * h, y, F[stage])) return 1;
    }
    /* y = x + h sum_j b_j F_j, and the embedded difference h sum_j (b_j - b^_j) F_j into rhs */
    memcpy(y, x, n * sizeof(double));
    memset(rhs, 0, n * sizeof(double));
    for (int j = 0; j < stages; j++) {
        const double b = h * ark->b[j], e = h * (ark->b[j] - ark->bhat[j]);
        const double *Fj = F[j];
        for (size_t i = 0; i < n; i++) y[i] += b * Fj[i], rhs[i] += e * Fj[i];
    }
    /* the embedded difference filtered through (I - h gamma L)^-1, as Radau5's estimate (Hairer & Wanner 1996,
     * sec. IV.8): unfiltered, a stiff component's difference grows like h lambda times its (damped) error and
     * would set the step instead of the error */
    if (p->stiff_solve(p->context, hg, rhs)) return 1;
    *norm = error_norm(p, x, y, rhs);
    /* f at the new point, into LY[1] (free now) */
    if (evaluate(s, p, t + h, y, LY[1])) return 1;
    *derivative = LY[1];
    return 0;
}

int solver_advance(Solver *s, const SolverProblem *p, double *x, double *time, double t_end, char *message,
                   size_t message_size) {
    const size_t n = p->n;
    if (n > s->capacity) {
        snprintf(message, message_size, "solver: %zu states but the workspace holds %zu", n, s->capacity);
        return 1;
    }
    const int stiff = p->stiff_freeze && p->stiff_apply && p->stiff_solve;
    const StepAttempt attempt = stiff ? ark_attempt : dopri_attempt;
    const double order = stiff ? ark->order : 5.0; /* of the error estimate, h^order */
    double *f0 = s->work, *y = s->work + (SOLVER_VECTORS - 1) * s->capacity;
    double t = *time;
    const double span = t_end - t;
    if (span <= 0.0) return 0;
    const double h_min = 1e-14 * fmax(fabs(t_end), 1.0);

    if (!s->have_derivative) {
        if (evaluate(s, p, t, x, f0)) goto fail;
        for (size_t i = 0; i < n; i++) {
            if (!isfinite(f0[i])) {
                snprintf(message, message_size, "derivative of state %zu is not finite at t = %.9g s", i + 1, t);
                goto fail;
            }
        }
        s->have_derivative = 1;
    }
    if (s->h <= 0.0) s->h = fmin(span, 1e-5);

    for (long iter = 0; t < t_end; iter++) {
        if (iter >= MAX_STEPS_PER_INTERVAL) {
            snprintf(message, message_size,
                     "more than %d solver steps between t = %.9g s and %.9g s (step size %.3g s): the model is too stiff "
                     "for these parameters", MAX_STEPS_PER_INTERVAL, *time, t_end, s->h);
            goto fail;
        }
        double h = s->h;
        int last = 0;
        if (t + h >= t_end || t + 1.01 * h >= t_end) {
            h = t_end - t;
            last = 1;
        }
        double norm, *derivative;
        /* a stage at a non-physical trial state (e.g. a negative pressure) rejects the step, like a large error */
        if (attempt(s, p, t, x, h, y, &norm, &derivative)) goto reject;
        if (norm <= 1.0 || (h <= h_min && isfinite(norm))) {
            t = last ? t_end : t + h;
            memcpy(x, y, n * sizeof(double));
            memcpy(f0, derivative, n * sizeof(double));
            s->steps++;
            /* PI controller (exponents 0.7/order and 0.4/order), bounded growth */
            double factor = 0.9 * pow(fmax(norm, 1e-10), -0.7 / order) * pow(s->error_ratio_previous, 0.4 / order);
            factor = fmin(5.0, fmax(0.2, factor));
            s->error_ratio_previous = fmax(norm, 1e-4);
            if (!last || h > s->h) s->h = h * factor;
            else s->h = fmax(s->h, h * factor);
            continue;
        }
        s->h = h * fmax(0.2, 0.9 * pow(norm, -1.0 / order));
        if (isnan(norm)) snprintf(message, message_size, "derivatives not finite at t = %.9g s", t + h);
        else snprintf(message, message_size, "error estimate %.3g times the tolerance", norm);
        goto shrunk;
    reject:
        s->h = 0.25 * h;
    shrunk:
        s->rejected++;
        if (s->h < h_min) {
            char reason[256];
            snprintf(reason, sizeof reason, "%s", message);
            snprintf(message, message_size,
                     "solver step size fell below %.3g s at t = %.9g s: the state is diverging (last: %s)", h_min, t,
                     reason);
            goto fail;
        }
    }
    *time = t_end;
    return 0;
fail:
    *time = t;
    return 1;
}
