/* The co-simulation solvers: integrate dx/dt = f(t, x) from t to t_end through a narrow callback interface.
 * They know neither FMI nor any model: the FMU core (or a test) fills a SolverProblem and owns every buffer.
 *
 *   SolverProblem p = {.derivatives = f, .context = model, .n = nx, .nominal = nominal, .rtol = 1e-6};
 *   Solver s; solver_init(&s, workspace, capacity);       workspace: solver_workspace_size(capacity) doubles
 *   if (solver_advance(&s, &p, x, &t, t_end, message, sizeof message)) -> failed, message says why
 *
 * A problem with a stiff part also sets the three stiff_* hooks; the solver then uses a method that treats the
 * model's stiff operator implicitly (the hooks are the model's business: e.g. block-diagonal local Jacobians of
 * the line's friction and heat-transfer states): the additive IMEX Runge-Kutta ARK3(2)4L[2]SA, with the error
 * estimate filtered through (I - h gamma L)^-1. stiff_solve is called with one g for all solves of a step (the
 * model may keep its factors for that g). Without the hooks the explicit Dormand-Prince 5(4) is used. */
#ifndef SOLVER_H
#define SOLVER_H

#include <stddef.h>

typedef struct {
    /* dx = f(t, x). Nonzero: x is not a physical state (e.g. a negative pressure); the step is rejected and
     * retried with a smaller one. The model may write a reason into its own message buffer. */
    int (*derivatives)(void *context, double t, const double *x, double *dx);
    /* Optional stiff linear part. stiff_freeze(t, x) fixes a linear operator L at (t, x) (the stiff terms of the
     * Jacobian); stiff_apply(v, Lv) writes L v; stiff_solve(g, r) overwrites r with (I - g L)^-1 r. Nonzero from
     * freeze or solve: the operator cannot be formed or inverted at this state (the step is rejected). */
    int (*stiff_freeze)(void *context, double t, const double *x);
    void (*stiff_apply)(void *context, const double *v, double *Lv);
    int (*stiff_solve)(void *context, double g, double *r);
    void *context;
    size_t n;              /* states in use */
    const double *nominal; /* n positive magnitudes of the states: absolute error scale rtol * nominal */
    double rtol;           /* relative tolerance */
} SolverProblem;

/* Plain data: a Solver can be copied (FMU state) or serialized field by field with the first n doubles of its
 * workspace (the derivative at the current point); the rest of the workspace is scratch. */
typedef struct {
    double h;                    /* step size carried from step to step, s (0: choose one) */
    double error_ratio_previous; /* for the PI step-size controller */
    int have_derivative;         /* workspace[0..n-1] holds f(t, x) at the current point */
    long steps, rejected, evaluations;
    double *work;                /* caller-owned, solver_workspace_size(capacity) doubles */
    size_t capacity;             /* largest n the workspace holds */
} Solver;

/* Doubles of workspace a solver for up to `capacity` states needs (every method); a constant expression, so
 * that a fixed-size instance can hold the workspace inline. */
#define SOLVER_VECTORS 14 /* enough for either IMEX tableau (2 stages + 2: 10 or 14) and the explicit method (9) */
#define SOLVER_WORKSPACE_SIZE(capacity) (SOLVER_VECTORS * (size_t)(capacity))
static inline size_t solver_workspace_size(size_t capacity) { return SOLVER_WORKSPACE_SIZE(capacity); }
void solver_init(Solver *s, double *workspace, size_t capacity);
/* Forget the step size and the derivative (new initial state). */
void solver_reset(Solver *s);
/* An input changed: the derivative at the current point is stale; the step size is kept. */
void solver_inputs_changed(Solver *s);
/* Integrate x from *t to t_end; on success *t = t_end and workspace[0..n-1] = f(t_end, x). Nonzero on failure
 * with a message naming the cause (the state at *t is the last accepted one). */
int solver_advance(Solver *s, const SolverProblem *p, double *x, double *t, double t_end, char *message,
                   size_t message_size);

#endif
