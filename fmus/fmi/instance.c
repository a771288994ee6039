/* The instance core: life cycle, the state-machine check, logging, initialization, the solver coupling and the
 * Model Exchange state vector. It knows no FMI version (instance.h) and no physics (model.h). */
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>

#include "core.h"

#define STRINGIFY_(x) #x
#define STRINGIFY(x) STRINGIFY_(x)

/* --- logging --- */

static void emit(const ModelInstance *inst, Status status, const char *category, const char *text) {
    if (status < STATUS_WARNING && !inst->logging_on) return;
    inst->importer.log(&inst->importer, inst->instance_name, status, category, text);
}

void model_log(ModelInstance *inst, Status status, const char *category, const char *format, ...) {
    char text[MODEL_MESSAGE_SIZE + 256];
    va_list args;
    va_start(args, format);
    vsnprintf(text, sizeof text, format, args);
    va_end(args);
    emit(inst, status, category, text);
}

static Status fail_with(ModelInstance *inst, const char *text) {
    emit(inst, STATUS_ERROR, "logStatusError", text);
    inst->state = inst->api->error_state;
    return STATUS_ERROR;
}

Status instance_error(ModelInstance *inst, const char *format, ...) {
    char body[MODEL_MESSAGE_SIZE + 256], text[sizeof body + 64];
    va_list args;
    va_start(args, format);
    vsnprintf(body, sizeof body, format, args);
    va_end(args);
    snprintf(text, sizeof text, "%s: %s", inst->function, body);
    return fail_with(inst, text);
}

/* Model Exchange: a trial state of the importer's integrator is not physical; it may retry with a smaller step. */
static Status discard(ModelInstance *inst, const char *reason) {
    char text[MODEL_MESSAGE_SIZE + 64];
    snprintf(text, sizeof text, "%s: %s", inst->function, reason);
    emit(inst, STATUS_DISCARD, "logStatusDiscard", text);
    return STATUS_DISCARD;
}

Status instance_require(ModelInstance *inst, const void *pointer, const char *argument) {
    return pointer ? STATUS_OK : instance_error(inst, "%s is NULL", argument);
}

Status instance_unsupported(ModelInstance *inst, const char *reason) { return instance_error(inst, "%s", reason); }

void instance_set_logging(ModelInstance *inst, int on) { inst->logging_on = on; }
double instance_time(const ModelInstance *inst) { return inst->time; }

/* --- the state machine --- */

static const char *interface_name(unsigned interfaces) {
    return interfaces == FOR_ME ? "Model Exchange" : interfaces == FOR_CS ? "Co-Simulation" : "Scheduled Execution";
}

int instance_enter(ModelInstance *inst, const Rule *rule) {
    if (!inst) return 0;
    inst->function = rule->function;
    if (!(rule->interfaces & (1u << inst->type))) {
        instance_error(inst, "only for %s; this instance was instantiated for %s", interface_name(rule->interfaces),
                       interface_name(1u << inst->type));
        return 0;
    }
    if (rule->states & (1u << inst->state)) return 1;
    /* name the allowed states this instance's interface type has */
    const unsigned other = inst->type == INTERFACE_CO_SIMULATION ? IN_EVENT | IN_CONTINUOUS : IN_STEP;
    char allowed[256] = "";
    size_t length = 0;
    for (int s = 0; s < STATE_COUNT && length < sizeof allowed; s++) {
        if (!(rule->states & ~other & (1u << s)) || !inst->api->state_names[s]) continue;
        length += (size_t)snprintf(allowed + length, sizeof allowed - length, "%s%s", length ? ", " : "",
                                   inst->api->state_names[s]);
    }
    char text[384];
    snprintf(text, sizeof text, "%s called in state %s; allowed: %s", rule->function,
             inst->api->state_names[inst->state], length ? allowed : "none (not reachable in this FMU)");
    fail_with(inst, text);
    return 0;
}

/* --- life cycle --- */

static void set_defaults(Variables *v) {
    for (size_t i = 0; i < N_DECLARATIONS; i++) {
        const Declaration *d = &declarations[i];
        char *field = (char *)v + d->offset;
        if (d->type == TYPE_STRING) {
            snprintf(field, MODEL_STRING_SIZE, "%s", d->start_string);
            continue;
        }
        for (int j = 0; j < d->dim; j++) {
            const double value = d->start_array ? d->start_array[j] : d->start;
            if (d->type == TYPE_REAL) ((double *)field)[j] = value;
            else ((int *)field)[j] = (int)value;
        }
    }
}

static void reset_values(ModelInstance *inst) {
    memset(&inst->v, 0, sizeof inst->v);
    set_defaults(&inst->v);
    inst->time = 0.0;
    inst->nx = 0;
    inst->initialized = 0;
    inst->outputs_valid = 0;
    inst->tolerance = 1e-6;
    inst->tolerance_defined = 0;
    inst->stop_time_defined = 0;
    inst->stop_time = 0.0;
    solver_init(&inst->solver, inst->work, inst->capacity);
}

int core_allocate(ModelInstance *inst, size_t n) {
    if (inst->x && inst->capacity == n) return 0;
    double *block = calloc(3 * n + SOLVER_WORKSPACE_SIZE(n) + 1, sizeof(double));
    if (!block) return 1;
    free(inst->x);
    inst->x = block;
    inst->dx = block + n;
    inst->nominal = block + 2 * n;
    inst->work = block + 3 * n;
    inst->capacity = n;
    solver_init(&inst->solver, inst->work, n);
    return 0;
}

ModelInstance *instance_new(const ApiProfile *api, const Importer *importer, const char *name, InterfaceType type,
                            const char *token, int logging_on) {
    const char *label = name && *name ? name : STRINGIFY(MODEL_IDENTIFIER);
    char expected[64], text[320];
    model_guid(expected, sizeof expected);
    if (!token || strcmp(token, expected) != 0)
        snprintf(text, sizeof text, "GUID %s does not match this binary's %s: modelDescription.xml and binary are "
                 "from different builds", token ? token : "(null)", expected);
    else if (type != INTERFACE_MODEL_EXCHANGE && type != INTERFACE_CO_SIMULATION)
        snprintf(text, sizeof text, "unknown interface type %d", (int)type);
#ifdef MODEL_HAS_DO_STEP
    else if (type == INTERFACE_MODEL_EXCHANGE)
        snprintf(text, sizeof text, "%s is a step model: Co-Simulation only", STRINGIFY(MODEL_IDENTIFIER));
#endif
    else
        text[0] = 0;
    if (text[0]) {
        importer->log(importer, label, STATUS_ERROR, "logStatusError", text);
        return NULL;
    }
    ModelInstance *inst = calloc(1, sizeof *inst);
    if (!inst) return NULL;
    inst->api = api;
    inst->importer = *importer;
    inst->type = type;
    inst->function = "Instantiate";
    snprintf(inst->instance_name, sizeof inst->instance_name, "%s", label);
    inst->logging_on = logging_on;
    if (!api->sized_states && core_allocate(inst, MODEL_STATES)) {
        free(inst);
        return NULL;
    }
    reset_values(inst);
    inst->state = STATE_INSTANTIATED;
    return inst;
}

static void stop_model(ModelInstance *inst) {
#ifdef MODEL_HAS_TERMINATE
    if (inst->model_started) model_terminate(inst);
#endif
    inst->model_started = 0;
}

void instance_free(ModelInstance *inst) {
    if (!inst) return;
    stop_model(inst);
    free(inst->x);
    free(inst);
}

Status instance_setup_experiment(ModelInstance *inst, int tolerance_defined, double tolerance, double start_time,
                                 int stop_time_defined, double stop_time) {
    if (tolerance_defined && !(tolerance >= 1e-12 && tolerance <= 1e-2))
        return instance_error(inst, "tolerance = %g is outside the allowed range [1e-12, 0.01]", tolerance);
    if (!isfinite(start_time)) return instance_error(inst, "startTime = %g s is not a finite number", start_time);
    if (stop_time_defined && !(isfinite(stop_time) && stop_time >= start_time))
        return instance_error(inst, "stopTime = %g s must be finite and >= startTime = %g s", stop_time, start_time);
    if (tolerance_defined) {
        inst->tolerance = tolerance;
        inst->tolerance_defined = 1;
    }
    inst->time = start_time;
    inst->stop_time_defined = stop_time_defined;
    inst->stop_time = stop_time;
    return STATUS_OK;
}

Status instance_enter_configuration(ModelInstance *inst) {
    if (structural_offsets[0] == (size_t)-1)
        return instance_error(inst, "this FMU has no structural parameters to configure");
    inst->state = STATE_CONFIGURATION;
    return STATUS_OK;
}

Status instance_exit_configuration(ModelInstance *inst) {
    inst->state = STATE_INSTANTIATED;
    return STATUS_OK;
}

Status instance_enter_initialization(ModelInstance *inst) {
    inst->state = STATE_INITIALIZATION;
    inst->outputs_valid = 0;
    return STATUS_OK;
}

/* Ranges, model checks, initial state, first evaluation of the outputs. */
static Status initialize(ModelInstance *inst) {
#ifdef MODEL_HAS_DO_STEP
    if (inst->model_started) return STATUS_OK;
#endif
    inst->initialized = 0; /* until x holds a state of the model as configured now */
    if (core_check_parameters(inst) || model_configure(inst)) return instance_error(inst, "%s", inst->message);
#ifdef MODEL_HAS_DO_STEP
    inst->model_started = 1;
    inst->outputs_valid = 1;
    return STATUS_OK;
#else
    if (inst->api->sized_states) {
        const size_t declared = declared_states(&inst->v);
        if (inst->nx != declared)
            return instance_error(inst, "internal: the model uses %zu states, its state blocks declare %zu", inst->nx,
                                  declared);
        if (core_allocate(inst, declared)) return instance_error(inst, "out of memory for %zu states", declared);
    } else if (inst->nx > MODEL_STATES) {
        return instance_error(inst, "internal: model needs %zu states, the FMU declares %d", inst->nx, MODEL_STATES);
    }
    if (!inst->tolerance_defined) inst->tolerance = inst->v.solver_tolerance;
    model_initial_state(inst, inst->x, inst->nominal);
    inst->initialized = 1;
    solver_init(&inst->solver, inst->work, inst->capacity);
    if (model_derivatives(inst, inst->time, inst->x, inst->dx))
        return instance_error(inst, "initial state rejected: %s", inst->message);
    inst->outputs_valid = 1;
    return STATUS_OK;
#endif
}

Status instance_exit_initialization(ModelInstance *inst) {
    const Status status = initialize(inst);
    if (status != STATUS_OK) return status;
    inst->state = inst->type == INTERFACE_CO_SIMULATION ? STATE_STEP : STATE_EVENT;
    return STATUS_OK;
}

Status instance_enter_state(ModelInstance *inst, State state) {
    inst->state = state;
    return STATUS_OK;
}

Status instance_terminate(ModelInstance *inst) {
    stop_model(inst);
    inst->state = STATE_TERMINATED;
    return STATUS_OK;
}

Status instance_reset(ModelInstance *inst) {
    stop_model(inst);
    reset_values(inst);
    inst->state = STATE_INSTANTIATED;
    return STATUS_OK;
}

/* --- outputs --- */

static Status update_outputs(ModelInstance *inst) {
#ifdef MODEL_HAS_DO_STEP
    (void)inst; /* a step model's outputs are what its last step wrote */
#else
    if (inst->outputs_valid || !inst->initialized) return STATUS_OK;
    if (model_derivatives(inst, inst->time, inst->x, inst->dx)) {
        if (inst->type == INTERFACE_MODEL_EXCHANGE) return discard(inst, inst->message);
        return instance_error(inst, "%s", inst->message);
    }
    inst->outputs_valid = 1;
#endif
    return STATUS_OK;
}

Status core_prepare_outputs(ModelInstance *inst) {
    switch (inst->state) {
    case STATE_INITIALIZATION:
        return inst->outputs_valid ? STATUS_OK : initialize(inst);
    case STATE_EVENT:
    case STATE_CONTINUOUS:
    case STATE_STEP:
    case STATE_TERMINATED:
        return update_outputs(inst);
    default: /* start values before initialization; after an error the values as they are, for debugging */
        return STATUS_OK;
    }
}

void core_invalidate(ModelInstance *inst) {
    inst->outputs_valid = 0;
    solver_inputs_changed(&inst->solver);
}

/* --- Co-Simulation --- */

#ifndef MODEL_HAS_DO_STEP
static int solver_derivatives(void *context, double t, const double *x, double *dx) {
    return model_derivatives((ModelInstance *)context, t, x, dx);
}
#ifdef MODEL_HAS_STIFF_PART
static int solver_stiff_freeze(void *context, double t, const double *x) {
    return model_stiff_freeze((ModelInstance *)context, t, x);
}
static void solver_stiff_apply(void *context, const double *v, double *Lv) {
    model_stiff_apply((ModelInstance *)context, v, Lv);
}
static int solver_stiff_solve(void *context, double g, double *r) {
    return model_stiff_solve((ModelInstance *)context, g, r);
}
#define STIFF_HOOKS .stiff_freeze = solver_stiff_freeze, .stiff_apply = solver_stiff_apply, \
                    .stiff_solve = solver_stiff_solve,
#else
#define STIFF_HOOKS
#endif
#endif

Status instance_do_step(ModelInstance *inst, double t, double h) {
    if (!isfinite(t)) return instance_error(inst, "currentCommunicationPoint = %g s is not a finite number", t);
    if (!(h > 0.0 && isfinite(h))) return instance_error(inst, "communication step size = %g s must be > 0", h);
    if (fabs(t - inst->time) > 1e-9 * fmax(1.0, fabs(t)))
        return instance_error(inst, "currentCommunicationPoint = %.12g s but the FMU is at %.12g s", t, inst->time);
    if (inst->stop_time_defined && t + h > inst->stop_time + 1e-9 * fmax(1.0, fabs(inst->stop_time)))
        return instance_error(inst, "the step to %.12g s goes past stopTime = %.12g s", t + h, inst->stop_time);
    inst->time = t;
#ifdef MODEL_HAS_DO_STEP
    const int stepped = model_do_step(inst, t, h);
    if (stepped && stepped != MODEL_STEP_DISCARD) return instance_error(inst, "%s", inst->message);
    inst->time = t + h;
    if (stepped == MODEL_STEP_DISCARD) return discard(inst, inst->message);
#else
    const SolverProblem problem = {.derivatives = solver_derivatives, STIFF_HOOKS.context = inst, .n = inst->nx,
                                   .nominal = inst->nominal, .rtol = inst->tolerance};
    if (solver_advance(&inst->solver, &problem, inst->x, &inst->time, t + h, inst->message, sizeof inst->message)) {
        inst->outputs_valid = 0; /* the outputs are those of a rejected trial state */
        return instance_error(inst, "%s", inst->message);
    }
    /* the solver's last evaluation was at the new point: outputs in inst->v, derivatives in its workspace */
    memcpy(inst->dx, inst->work, inst->nx * sizeof(double));
    inst->outputs_valid = 1;
#endif
    return STATUS_OK;
}

/* --- Model Exchange --- */

size_t instance_state_count(const ModelInstance *inst) {
    return inst->api->sized_states ? declared_states(&inst->v) : (size_t)MODEL_STATES;
}

Status instance_set_time(ModelInstance *inst, double t) {
    if (!isfinite(t)) return instance_error(inst, "time = %g s is not a finite number", t);
    inst->time = t;
    inst->outputs_valid = 0;
    return STATUS_OK;
}

static Status check_vector(ModelInstance *inst, const void *values, size_t n) {
    const size_t expected = instance_state_count(inst);
    if (n != expected) return instance_error(inst, "expected nx = %zu but was %zu", expected, n);
    return n > 0 ? instance_require(inst, values, "array") : STATUS_OK;
}

Status instance_get_vector(ModelInstance *inst, StateVector which, double values[], size_t n) {
    Status status = check_vector(inst, values, n);
    if (status != STATUS_OK) return status;
    if (which == VECTOR_DERIVATIVES || inst->state == STATE_INITIALIZATION) {
        status = core_prepare_outputs(inst);
        if (status > STATUS_WARNING) return status;
    }
    const double *source = which == VECTOR_STATES ? inst->x : which == VECTOR_DERIVATIVES ? inst->dx : inst->nominal;
    const size_t live = core_live_states(inst);
    for (size_t i = 0; i < n; i++) {
        const double value = i < live ? source[i] : 0.0;
        values[i] = which == VECTOR_NOMINALS ? (value > 0.0 ? value : 1.0) : value;
    }
    return STATUS_OK;
}

Status instance_set_states(ModelInstance *inst, const double x[], size_t n) {
    const Status status = check_vector(inst, x, n);
    if (status != STATUS_OK) return status;
    const size_t live = core_live_states(inst);
    for (size_t i = 0; i < live; i++) {
        if (isfinite(x[i])) continue;
        char reason[96];
        snprintf(reason, sizeof reason, "state %zu = %g is not a finite number; the states were not changed", i + 1,
                 x[i]);
        return discard(inst, reason);
    }
    if (live) memcpy(inst->x, x, live * sizeof(double));
    inst->outputs_valid = 0;
    return STATUS_OK;
}
