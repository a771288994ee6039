/* The contract between the FMI-version-free core (instance.c, values.c, fmustate.c) and one model
 * (fmus/<model>/model.c). No FMI type appears here: the same model is built as FMI 2.0 and FMI 3.0.
 *
 * Each model folder has a config.h that declares, once, every variable of the FMU:
 *
 *   #define MODEL_IDENTIFIER actuator
 *   #define MODEL_DESCRIPTION "..."
 *   #define MODEL_STATES 264            (most continuous states: FMI 2 declares this many; the model uses nx)
 *   #define MODEL_VARIABLES(X, A) \
 *       X(REAL, p_supply, "p_supply", parameter, fixed, "Pa", 6e5, 1e5, 2e6, "Supply pressure (source)") \
 *       X(STRING, server, "server_address", parameter, fixed, "", "localhost:4840", 0, 0, "Rig server") \
 *       A(REAL, valve_opening, 8, "valve_opening", parameter, fixed, "1", VALVE_OPENING_START, 0, 1, "...")
 *
 *   X(type, field, name, causality, variability, unit, start, min, max, description)   scalar
 *   A(type, field, dim, name, causality, variability, unit, start_array, min, max, description)   array "name[i]"
 *
 * type is REAL, INTEGER or STRING (scalar only; start a string literal, min/max unused); causality parameter |
 * input | output. min < max bounds a parameter: it is checked where it is set and again at initialization, with a
 * message naming the parameter, its value and the range. Inputs and parameters must be finite.
 *
 * Optional declarations:
 *   #define MODEL_STRUCTURAL_PARAMETERS(S) S(line_segments)
 *       INTEGER parameters that size the state vector. FMI 3 declares them structural (set in Configuration
 *       Mode) and the state arrays with <Dimension valueReference=...>; FMI 2 declares them as parameters.
 *   #define MODEL_STATE_BLOCKS(FIXED, SIZED) \
 *       SIZED("line.x", 2, line_segments, "N cell air masses (kg), then N face mass flows (kg/s)") \
 *       FIXED("cylinder.x", 3, "piston position (m), velocity (m/s), bristle deflection (m)")
 *       The state vector in the order the model packs it, as FMI 3 declares it: a FIXED block has a fixed
 *       number of states, a SIZED block rows x (value of a structural parameter), row by row. Default: one FIXED
 *       block "x" of MODEL_STATES. The core checks that the model's nx equals the declared count.
 *   #define MODEL_CONTRACT "actuator"   the plant contract (fmus/contracts/<name>.csv) the FMU implements
 *   #define MODEL_HAS_STIFF_PART        the model provides model_stiff_* (below) for the solver's stiff method;
 *   #define MODEL_STIFF_SIZE n          with it: doubles of inst->stiff_operator, where model_stiff_freeze keeps L
 *   #define MODEL_HAS_DO_STEP           a step model: Co-Simulation only, no states and no solver; the model
 *                                       implements model_do_step (e.g. an adapter to hardware)
 *   #define MODEL_HAS_TERMINATE         the model implements model_terminate (release what configure took)
 *
 * From this one declaration come the C struct of values (Variables), the value references (vr_<field>), the
 * checks, and - through modeldescription.c - both modelDescription.xml files, so that C and XML cannot drift. */
#ifndef MODEL_H
#define MODEL_H

#include <math.h>
#include <stddef.h>
#include <stdio.h>

#include "config.h"
#include "instance.h"
#include "solver.h"

#define MODEL_STRING_SIZE 256 /* bytes a String variable holds, the terminating NUL included */
#define MODEL_MESSAGE_SIZE 512
#define NO_LIMIT INFINITY

#ifdef MODEL_HAS_DO_STEP
#undef MODEL_STATES
#define MODEL_STATES 0
#undef MODEL_STATE_BLOCKS
#define MODEL_STATE_BLOCKS(FIXED, SIZED)
#endif
#ifndef MODEL_STATE_BLOCKS
#define MODEL_STATE_BLOCKS(FIXED, SIZED) FIXED("x", MODEL_STATES, "continuous states")
#endif
#ifndef MODEL_STRUCTURAL_PARAMETERS
#define MODEL_STRUCTURAL_PARAMETERS(S)
#endif

#define FIELD_REAL(field) double field;
#define FIELD_INTEGER(field) int field;
#define FIELD_STRING(field) char field[MODEL_STRING_SIZE];
#define FIELD_SCALAR(type, field, ...) FIELD_##type(field)
#define CTYPE_REAL double
#define CTYPE_INTEGER int
#define FIELD_ARRAY(type, field, dim, ...) CTYPE_##type field[dim];
typedef struct {
    MODEL_VARIABLES(FIELD_SCALAR, FIELD_ARRAY)
} Variables;

#define VR_SCALAR(type, field, ...) vr_##field,
#define VR_ARRAY(type, field, dim, ...) vr_##field, vr_##field##_last = vr_##field + (dim)-1,
#define BLOCK_COUNT(...) +1
enum {
    MODEL_VARIABLES(VR_SCALAR, VR_ARRAY) vr_states_begin,
    MODEL_STATE_BLOCK_COUNT = 0 MODEL_STATE_BLOCKS(BLOCK_COUNT, BLOCK_COUNT)
};
/* FMI 2: state i has value reference vr_states_begin + i, its derivative vr_states_begin + MODEL_STATES + i.
 * FMI 3: vr_states_begin is the independent variable time, then one array per state block, then one per
 * derivative block. */
#define VR_TIME vr_states_begin
#define VR_BLOCK(b) (vr_states_begin + 1 + (b))
#define VR_DERIVATIVE_BLOCK(b) (vr_states_begin + 1 + MODEL_STATE_BLOCK_COUNT + (b))

struct ModelInstance {
    /* --- what a model reads and writes --- */
    Variables v;                    /* every declared variable: parameters and inputs in, outputs out */
    size_t nx;                      /* states in use: model_configure sets it */
    double time;                    /* s; the model only reads it */
    char message[MODEL_MESSAGE_SIZE]; /* why a model function returned nonzero */
    void *model_data;               /* the model's own (the rig adapter's connection): set by model_configure,
                                       released by model_terminate */
    /* --- the core's own --- */
    const ApiProfile *api;
    Importer importer;
    InterfaceType type;
    State state;
    const char *function;           /* the API function being executed, for messages */
    char instance_name[128];
    int logging_on;
    double tolerance;               /* relative tolerance of the co-simulation solver */
    int tolerance_defined;          /* set by the importer; else v.solver_tolerance */
    int stop_time_defined;
    double stop_time;
    int initialized;                /* x, dx, nominal hold the model's nx states (initialization succeeded once) */
    int outputs_valid;              /* v's outputs and dx agree with time, x and the inputs */
    int model_started;              /* model_configure succeeded and model_terminate is due (step models) */
    size_t capacity;                /* length of x, dx, nominal; the solver workspace holds this many states */
    double *x, *dx, *nominal, *work;
    Solver solver;
#ifdef MODEL_HAS_STIFF_PART
    double stiff_operator[MODEL_STIFF_SIZE]; /* the model's frozen stiff operator (model_stiff_freeze writes it) */
#endif
};

/* --- implemented by each model (model.c) --- */

/* Check what min/max cannot (relations between parameters), then set nx. Nonzero: message in inst->message. */
int model_configure(ModelInstance *inst);
#ifdef MODEL_HAS_DO_STEP
/* Advance from t to t + h with the current inputs; write the outputs into inst->v. Nonzero: message says why.
 * MODEL_STEP_DISCARD: the step did not complete as asked (a rig's measurement did not come), but the model is at
 * t + h with its outputs held and can go on: the importer gets Discard and may call the next step. */
#define MODEL_STEP_DISCARD 2
int model_do_step(ModelInstance *inst, double t, double h);
#else
/* Initial state x[0..nx-1] and the nominal magnitude of each state (for error control). */
void model_initial_state(ModelInstance *inst, double *x, double *nominal);
/* Derivatives dx[0..nx-1] at (t, x) with the current inputs; also writes the outputs into inst->v.
 * Nonzero: the state is not physical (message in inst->message). */
int model_derivatives(ModelInstance *inst, double t, const double *x, double *dx);
#endif
#ifdef MODEL_HAS_STIFF_PART
/* The stiff linear part for the solver (solver.h, SolverProblem): freeze L at (t, x), L v, (I - g L)^-1 r. */
int model_stiff_freeze(ModelInstance *inst, double t, const double *x);
void model_stiff_apply(ModelInstance *inst, const double *v, double *Lv);
int model_stiff_solve(ModelInstance *inst, double g, double *r);
#endif
#ifdef MODEL_HAS_TERMINATE
/* Called once after a successful model_configure, when the instance terminates, resets or is freed. */
void model_terminate(ModelInstance *inst);
#endif

/* --- provided by the core --- */
void model_log(ModelInstance *inst, Status status, const char *category, const char *format, ...)
    __attribute__((format(printf, 4, 5)));

/* GUID: a hash of the declaration, computed identically by the FMU and by the XML generator. */
#define GUID_SCALAR(type, field, name, causality, ...) h = guid_mix(h, name #type #causality);
#define GUID_ARRAY(type, field, dim, name, causality, ...) h = guid_mix(h, name #type #causality #dim);
static inline unsigned long long guid_mix(unsigned long long h, const char *s) {
    while (*s) h = (h ^ (unsigned char)*s++) * 1099511628211ULL;
    return h;
}
static inline void model_guid(char *buf, size_t size) {
    unsigned long long h = 14695981039346656037ULL;
    MODEL_VARIABLES(GUID_SCALAR, GUID_ARRAY)
    const unsigned long long g = guid_mix(h ^ (unsigned long long)MODEL_STATES, "states");
    snprintf(buf, size, "{%08llx-%04llx-%04llx-%04llx-%012llx}", h >> 32, (h >> 16) & 0xffff, h & 0xffff,
             g >> 48, g & 0xffffffffffffULL);
}

#endif
