/* Variable access: a value reference names a declared variable (config.h), a block of states or its derivatives,
 * or (FMI 3) time. Every reference, type, per-variable rule of when it may be set, and value (finite; parameters
 * within their range) is checked before anything is read or written, so a refused call changes nothing. */
#include <stdlib.h>
#include <string.h>

#include "core.h"

typedef enum { TARGET_DECLARED, TARGET_STATE, TARGET_DERIVATIVE, TARGET_TIME } TargetKind;

typedef struct {
    TargetKind kind;
    VarType type;             /* as the API types it */
    const Declaration *d;     /* TARGET_DECLARED: the declaration and the element in it */
    int element;
    size_t first, count;      /* values: first state index and how many (1 for a scalar) */
    const char *block;        /* FMI 3 state block name */
} Target;

void core_element_name(const Declaration *d, int j, char *buf, size_t size) {
    if (d->dim > 1) snprintf(buf, size, "%s[%d]", d->name, j + 1);
    else snprintf(buf, size, "%s", d->name);
}

static void target_name(const ModelInstance *inst, const Target *t, char *buf, size_t size) {
    switch (t->kind) {
    case TARGET_DECLARED: core_element_name(t->d, t->element, buf, size); break;
    case TARGET_TIME: snprintf(buf, size, "time"); break;
    default:
        if (inst->api->sized_states) snprintf(buf, size, t->kind == TARGET_STATE ? "%s" : "der(%s)", t->block);
        else snprintf(buf, size, t->kind == TARGET_STATE ? "x[%zu]" : "der(x[%zu])", t->first + 1);
    }
}

static int resolve(ModelInstance *inst, ValueReference vr, Target *t) {
    memset(t, 0, sizeof *t);
    t->count = 1;
    t->type = TYPE_REAL;
    if (vr < (ValueReference)vr_states_begin) {
        t->kind = TARGET_DECLARED;
        t->d = declaration_of(vr, &t->element);
        t->type = t->d->type;
        if (t->type == TYPE_INTEGER && inst->api->sized_states && declaration_is_structural(t->d)) t->type = TYPE_UINT64;
        return 1;
    }
    const size_t k = vr - (ValueReference)vr_states_begin, n = most_states(), blocks = block_count();
    if (!inst->api->sized_states && k < 2 * n) {
        t->kind = k < n ? TARGET_STATE : TARGET_DERIVATIVE;
        t->first = k % n;
        return 1;
    }
    if (inst->api->sized_states && k == 0) {
        t->kind = TARGET_TIME;
        return 1;
    }
    if (inst->api->sized_states && k <= 2 * blocks) {
        const int b = (int)((k - 1) % blocks);
        t->kind = k - 1 < blocks ? TARGET_STATE : TARGET_DERIVATIVE;
        for (int i = 0; i < b; i++) t->first += block_size(i, &inst->v);
        t->count = block_size(b, &inst->v);
        t->block = state_blocks[b].name;
        return 1;
    }
    instance_error(inst, "unknown value reference %u", vr);
    return 0;
}

/* Resolve and type-check every reference; their values must fill exactly nvalues. */
static Status check_references(ModelInstance *inst, VarType type, const ValueReference vr[], size_t nvr,
                               const void *values, size_t nvalues) {
    if (nvr > 0 && !vr) return instance_error(inst, "value reference array is NULL");
    if (nvalues > 0 && !values) return instance_error(inst, "value array is NULL");
    size_t total = 0;
    for (size_t i = 0; i < nvr; i++) {
        Target t;
        if (!resolve(inst, vr[i], &t)) return STATUS_ERROR;
        if (t.type != type) {
            char name[160];
            target_name(inst, &t, name, sizeof name);
            return instance_error(inst, "%s is a %s variable (value reference %u)", name,
                                  inst->api->type_names[t.type], vr[i]);
        }
        total += t.count;
    }
    if (total != nvalues)
        return instance_error(inst, "the value references need nValues = %zu but it was %zu", total, nvalues);
    return STATUS_OK;
}

Status instance_get(ModelInstance *inst, VarType type, const ValueReference vr[], size_t nvr, void *values,
                    size_t nvalues) {
    Status status = check_references(inst, type, vr, nvr, values, nvalues);
    if (status != STATUS_OK || nvr == 0) return status;
    status = core_prepare_outputs(inst);
    if (status > STATUS_WARNING) return status;
    size_t at = 0;
    for (size_t i = 0; i < nvr; i++) {
        Target t;
        resolve(inst, vr[i], &t);
        const char *field = t.d ? (const char *)&inst->v + t.d->offset : NULL;
        switch (t.kind) {
        case TARGET_DECLARED:
            if (type == TYPE_REAL) ((double *)values)[at] = ((const double *)field)[t.element];
            else if (type == TYPE_INTEGER) ((int *)values)[at] = ((const int *)field)[t.element];
            else if (type == TYPE_UINT64) ((uint64_t *)values)[at] = (uint64_t)((const int *)field)[t.element];
            else ((const char **)values)[at] = field;
            break;
        case TARGET_TIME: ((double *)values)[at] = inst->time; break;
        default: {
            const double *source = t.kind == TARGET_STATE ? inst->x : inst->dx;
            for (size_t c = 0; c < t.count; c++)
                ((double *)values)[at + c] = t.first + c < core_live_states(inst) ? source[t.first + c] : 0.0;
        }
        }
        at += t.count;
    }
    return STATUS_OK;
}

/* --- setting --- */

/* 0 if value is allowed for element j of declaration d (parameters: finite and within their range). */
/* `exact`: the value as the importer gave it, when a double cannot show it (a UInt64 above 2^53); NULL: formatted. */
static int out_of_range(const Declaration *d, int j, double value, const char *exact, char *message, size_t size) {
    const int bounded = d->min < d->max;
    if (isfinite(value) && (!bounded || (value >= d->min && value <= d->max))) return 0;
    char name[160];
    core_element_name(d, j, name, sizeof name);
    const char *unit = strcmp(d->unit, "1") == 0 ? "" : d->unit;
    char shown[64]; /* an Integer's value in full */
    if (exact) snprintf(shown, sizeof shown, "%s", exact);
    else if (d->type == TYPE_REAL) snprintf(shown, sizeof shown, "%.6g", value);
    else snprintf(shown, sizeof shown, "%.0f", value);
    if (bounded)
        snprintf(message, size, "parameter %s = %s%s%s is outside the allowed range [%.6g, %.6g]%s%s", name, shown,
                 *unit ? " " : "", unit, d->min, d->max, *unit ? " " : "", unit);
    else
        snprintf(message, size, "parameter %s = %s%s%s is not a finite number", name, shown, *unit ? " " : "", unit);
    return 1;
}

int core_check_parameters(ModelInstance *inst) {
    for (size_t i = 0; i < N_DECLARATIONS; i++) {
        const Declaration *d = &declarations[i];
        if (d->causality != CAUSALITY_parameter || d->type == TYPE_STRING) continue;
        const char *field = (const char *)&inst->v + d->offset;
        for (int j = 0; j < d->dim; j++) {
            const double value = d->type == TYPE_REAL ? ((const double *)field)[j] : ((const int *)field)[j];
            if (out_of_range(d, j, value, NULL, inst->message, sizeof inst->message)) return 1;
        }
    }
    return 0;
}

/* Whether target t may be set in the instance's state; if not, the reason in message. */
static int settable(const ModelInstance *inst, const Target *t, char *message, size_t size) {
    char name[160];
    target_name(inst, t, name, sizeof name);
    const char *const *states = inst->api->state_names;
    if (t->kind == TARGET_TIME || t->kind == TARGET_DERIVATIVE) {
        snprintf(message, size, "%s is calculated and can't be set", name);
        return 0;
    }
    if (t->kind == TARGET_STATE) {
        if (inst->api->sized_states && inst->state == STATE_CONTINUOUS) return 1;
        snprintf(message, size, "%s is a continuous state: set the states with SetContinuousStates%s", name,
                 inst->api->sized_states ? " or in ContinuousTimeMode" : "");
        return 0;
    }
    const Causality causality = t->d->causality;
    if (causality == CAUSALITY_output || causality == CAUSALITY_local) {
        snprintf(message, size, "%s is an output and can't be set", name);
        return 0;
    }
    const int structural = t->type == TYPE_UINT64;
    if (structural && inst->state != STATE_CONFIGURATION) {
        snprintf(message, size, "%s is a structural parameter: set it in %s (the FMU is in %s)", name,
                 states[STATE_CONFIGURATION], states[inst->state]);
        return 0;
    }
    if (!structural && inst->state == STATE_CONFIGURATION) {
        snprintf(message, size, "%s is not a structural parameter: only those can be set in %s", name,
                 states[STATE_CONFIGURATION]);
        return 0;
    }
    if (causality == CAUSALITY_parameter && !structural && inst->state != STATE_INSTANTIATED &&
        inst->state != STATE_INITIALIZATION) {
        snprintf(message, size, "%s is a fixed parameter and can't be set after initialization", name);
        return 0;
    }
    return 1;
}

/* Whether the value at index `at` of values may be stored into t; if not, the reason in message. */
static int acceptable(const Target *t, VarType type, const void *values, size_t at, char *message, size_t size) {
    if (t->kind == TARGET_STATE) {
        for (size_t c = 0; c < t->count; c++) {
            const double x = ((const double *)values)[at + c];
            if (isfinite(x)) continue;
            snprintf(message, size, "%s[%zu] = %g is not a finite number", t->block, c + 1, x);
            return 0;
        }
        return 1;
    }
    char name[160];
    core_element_name(t->d, t->element, name, sizeof name);
    if (type == TYPE_STRING) {
        const char *s = ((const char *const *)values)[at];
        if (!s) snprintf(message, size, "%s: the value is NULL", name);
        else if (strlen(s) >= MODEL_STRING_SIZE)
            snprintf(message, size, "%s is %zu bytes long; at most %d fit", name, strlen(s), MODEL_STRING_SIZE - 1);
        else return 1;
        return 0;
    }
    const double value = type == TYPE_REAL      ? ((const double *)values)[at]
                         : type == TYPE_INTEGER ? (double)((const int *)values)[at]
                                                : (double)((const uint64_t *)values)[at];
    char exact[24];
    if (type == TYPE_UINT64) snprintf(exact, sizeof exact, "%llu", (unsigned long long)((const uint64_t *)values)[at]);
    if (t->d->causality == CAUSALITY_parameter)
        return !out_of_range(t->d, t->element, value, type == TYPE_UINT64 ? exact : NULL, message, size);
    if (isfinite(value)) return 1;
    snprintf(message, size, "input %s = %g is not a finite number", name, value);
    return 0;
}

static void store(ModelInstance *inst, const Target *t, VarType type, const void *values, size_t at) {
    if (t->kind == TARGET_STATE) {
        for (size_t c = 0; c < t->count && t->first + c < core_live_states(inst); c++)
            inst->x[t->first + c] = ((const double *)values)[at + c];
        inst->outputs_valid = 0;
        return;
    }
    char *field = (char *)&inst->v + t->d->offset;
    if (type == TYPE_REAL) ((double *)field)[t->element] = ((const double *)values)[at];
    else if (type == TYPE_INTEGER) ((int *)field)[t->element] = ((const int *)values)[at];
    else if (type == TYPE_UINT64) ((int *)field)[t->element] = (int)((const uint64_t *)values)[at];
    else memcpy(field, ((const char *const *)values)[at], strlen(((const char *const *)values)[at]) + 1);
    if (t->d->causality == CAUSALITY_input) core_invalidate(inst);
    else inst->outputs_valid = 0; /* a parameter set in Initialization Mode: the initial state is recomputed */
}

Status instance_set(ModelInstance *inst, VarType type, const ValueReference vr[], size_t nvr, const void *values,
                    size_t nvalues) {
    const Status status = check_references(inst, type, vr, nvr, values, nvalues);
    if (status != STATUS_OK) return status;
    char message[MODEL_MESSAGE_SIZE];
    size_t at = 0;
    for (size_t i = 0; i < nvr; i++) {
        Target t;
        resolve(inst, vr[i], &t);
        if (!settable(inst, &t, message, sizeof message) || !acceptable(&t, type, values, at, message, sizeof message))
            return instance_error(inst, "%s", message);
        at += t.count;
    }
    at = 0;
    for (size_t i = 0; i < nvr; i++) {
        Target t;
        resolve(inst, vr[i], &t);
        store(inst, &t, type, values, at);
        at += t.count;
    }
    return STATUS_OK;
}

Status instance_none_of(ModelInstance *inst, const char *kind, const ValueReference vr[], size_t nvr) {
    if (nvr == 0) return STATUS_OK;
    if (!vr) return instance_error(inst, "value reference array is NULL");
    return instance_error(inst, "value reference %u is not a %s: this FMU has none", vr[0], kind);
}
