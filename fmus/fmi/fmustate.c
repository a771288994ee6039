/* FMU state: the instance's plain data as one byte string, which is both the state object the API hands out
 * (Get/Set/Free) and its serialized form. It holds what a continuation depends on - variables, time, state of the
 * state machine, tolerance, the states with their derivatives and nominals, and the solver's persistent part
 * (solver.h: step size, controller memory, counters and the derivative at the current point) - so that it
 * continues bit-identically when restored into any instance of the same build, API and interface type, e.g. a
 * fresh one. Byte order and layout are this platform's, as the FMI standard allows.
 *
 * Layout: Header | Variables | x[n] | dx[n] | nominal[n] | solver derivative[n] | FNV-1a checksum (8 bytes), where
 * n = nx once initialized, else 0. */
#include <stdlib.h>
#include <string.h>

#include "core.h"

static const char magic[8] = {'P', 'L', 'F', 'M', 'U', 'S', 'T', '1'};

typedef struct {
    char magic[8];
    char guid[48];
    char api[16];
    uint64_t size; /* of the whole state, checksum included */
    uint64_t variables_size;
    uint64_t nx, stored; /* the model's states, and how many the arrays hold (nx if initialized, else 0) */
    int32_t interface, state, tolerance_defined, stop_time_defined, initialized, outputs_valid, have_derivative, pad;
    double time, tolerance, stop_time, step_size, error_ratio_previous;
    int64_t steps, rejected, evaluations;
} Header;

#define ARRAYS 4

static size_t state_size(uint64_t stored) {
    return sizeof(Header) + sizeof(Variables) + (size_t)(ARRAYS * stored) * sizeof(double) + sizeof(uint64_t);
}

static uint64_t checksum(const unsigned char *bytes, size_t n) {
    uint64_t h = 14695981039346656037ULL;
    for (size_t i = 0; i < n; i++) h = (h ^ bytes[i]) * 1099511628211ULL;
    return h;
}

static Status unsupported(ModelInstance *inst) {
#ifdef MODEL_HAS_DO_STEP
    return instance_unsupported(inst, "a step model's state (hardware) can't be stored: canGetAndSetFMUState = false");
#else
    (void)inst;
    return STATUS_OK;
#endif
}

static void capture(const ModelInstance *inst, unsigned char *bytes) {
    Header h;
    memset(&h, 0, sizeof h);
    memcpy(h.magic, magic, sizeof magic);
    model_guid(h.guid, sizeof h.guid);
    snprintf(h.api, sizeof h.api, "%s", inst->api->name);
    const size_t n = core_live_states(inst);
    h.size = state_size(n);
    h.variables_size = sizeof(Variables);
    h.nx = inst->nx;
    h.stored = n;
    h.initialized = inst->initialized;
    h.interface = (int32_t)inst->type;
    h.state = (int32_t)inst->state;
    h.tolerance_defined = inst->tolerance_defined;
    h.stop_time_defined = inst->stop_time_defined;
    h.outputs_valid = inst->outputs_valid;
    h.have_derivative = inst->solver.have_derivative;
    h.time = inst->time;
    h.tolerance = inst->tolerance;
    h.stop_time = inst->stop_time;
    h.step_size = inst->solver.h;
    h.error_ratio_previous = inst->solver.error_ratio_previous;
    h.steps = inst->solver.steps;
    h.rejected = inst->solver.rejected;
    h.evaluations = inst->solver.evaluations;
    unsigned char *p = bytes;
    memcpy(p, &h, sizeof h), p += sizeof h;
    memcpy(p, &inst->v, sizeof inst->v), p += sizeof inst->v;
    const double *arrays[ARRAYS] = {inst->x, inst->dx, inst->nominal, inst->work};
    for (int a = 0; a < ARRAYS; a++) {
        if (n) memcpy(p, arrays[a], n * sizeof(double));
        p += n * sizeof(double);
    }
    const uint64_t sum = checksum(bytes, (size_t)(p - bytes));
    memcpy(p, &sum, sizeof sum);
}

/* Whether bytes[0..size) is a state this instance can take; if not, logs why. */
static Status check(ModelInstance *inst, const unsigned char *bytes, size_t size, Header *h, Variables *v) {
    if (size < sizeof *h + sizeof *v + sizeof(uint64_t))
        return instance_error(inst, "%zu bytes are too few for an FMU state of this FMU", size);
    memcpy(h, bytes, sizeof *h);
    if (memcmp(h->magic, magic, sizeof magic) != 0) return instance_error(inst, "not an FMU state of this FMU");
    char guid[48];
    model_guid(guid, sizeof guid);
    if (strncmp(h->guid, guid, sizeof guid) != 0)
        return instance_error(inst, "the FMU state is of another build (GUID %.47s, this binary %s)", h->guid, guid);
    if (strncmp(h->api, inst->api->name, sizeof h->api) != 0)
        return instance_error(inst, "the FMU state is of the %.15s interface, this instance uses %s", h->api,
                              inst->api->name);
    if (h->size != size)
        return instance_error(inst, "the FMU state is %zu bytes but its header describes %llu", size,
                              (unsigned long long)h->size);
    if (h->variables_size != sizeof *v)
        return instance_error(inst, "the FMU state's variables take %llu bytes, this build's %zu",
                              (unsigned long long)h->variables_size, sizeof *v);
    if (h->stored > (1u << 24) || h->stored != (h->initialized ? h->nx : 0) || size != state_size(h->stored))
        return instance_error(inst, "the FMU state's header is inconsistent: %llu states stored of %llu (%s), "
                              "%zu bytes", (unsigned long long)h->stored, (unsigned long long)h->nx,
                              h->initialized ? "initialized" : "not initialized", size);
    uint64_t sum;
    memcpy(&sum, bytes + size - sizeof sum, sizeof sum);
    if (sum != checksum(bytes, size - sizeof sum)) return instance_error(inst, "the FMU state is corrupt (checksum)");
    if (h->interface != (int32_t)inst->type)
        return instance_error(inst, "the FMU state is of another interface type than this instance");
    if (h->state < 0 || h->state >= STATE_COUNT || !inst->api->state_names[h->state])
        return instance_error(inst, "the FMU state records an unknown state %d", (int)h->state);
    memcpy(v, bytes + sizeof *h, sizeof *v);
    const size_t capacity = inst->api->sized_states ? declared_states(v) : (size_t)MODEL_STATES;
    if (h->stored > capacity || (inst->api->sized_states && h->initialized && h->nx != capacity))
        return instance_error(inst, "the FMU state has %llu states, this instance %zu", (unsigned long long)h->nx,
                              capacity);
    return STATUS_OK;
}

Status instance_get_fmu_state(ModelInstance *inst, void **state) {
    Status status = unsupported(inst);
    if (status == STATUS_OK) status = instance_require(inst, state, "FMUState pointer");
    if (status != STATUS_OK) return status;
    unsigned char *bytes = realloc(*state, state_size(core_live_states(inst)));
    if (!bytes) return instance_error(inst, "out of memory for the FMU state");
    capture(inst, bytes);
    *state = bytes;
    return STATUS_OK;
}

/* The size an FMU state object records, after checking that it is one. */
static Status object_size(ModelInstance *inst, const void *state, size_t *size) {
    Status status = unsupported(inst);
    if (status == STATUS_OK) status = instance_require(inst, state, "FMUState");
    if (status != STATUS_OK) return status;
    Header h;
    memcpy(&h, state, sizeof h);
    if (memcmp(h.magic, magic, sizeof magic) != 0) return instance_error(inst, "not an FMU state of this FMU");
    *size = (size_t)h.size;
    return STATUS_OK;
}

Status instance_set_fmu_state(ModelInstance *inst, const void *state) {
    size_t size;
    Status status = object_size(inst, state, &size);
    Header h;
    Variables v;
    if (status == STATUS_OK) status = check(inst, state, size, &h, &v);
    if (status != STATUS_OK) return status;
    if (inst->api->sized_states && core_allocate(inst, declared_states(&v)))
        return instance_error(inst, "out of memory for %llu states", (unsigned long long)h.nx);
    for (size_t i = 0; i < N_DECLARATIONS; i++) /* strings stay terminated whatever the bytes */
        if (declarations[i].type == TYPE_STRING) ((char *)&v + declarations[i].offset)[MODEL_STRING_SIZE - 1] = 0;
    inst->v = v;
    inst->nx = (size_t)h.nx;
    inst->type = (InterfaceType)h.interface;
    inst->state = (State)h.state;
    inst->tolerance_defined = h.tolerance_defined;
    inst->stop_time_defined = h.stop_time_defined;
    inst->initialized = h.initialized;
    inst->outputs_valid = h.outputs_valid;
    inst->time = h.time;
    inst->tolerance = h.tolerance;
    inst->stop_time = h.stop_time;
    inst->solver.h = h.step_size;
    inst->solver.error_ratio_previous = h.error_ratio_previous;
    inst->solver.have_derivative = h.have_derivative;
    inst->solver.steps = h.steps;
    inst->solver.rejected = h.rejected;
    inst->solver.evaluations = h.evaluations;
    const unsigned char *p = (const unsigned char *)state + sizeof h + sizeof v;
    double *arrays[ARRAYS] = {inst->x, inst->dx, inst->nominal, inst->work};
    for (int a = 0; a < ARRAYS; a++, p += h.stored * sizeof(double))
        if (h.stored) memcpy(arrays[a], p, (size_t)h.stored * sizeof(double));
    return STATUS_OK;
}

Status instance_free_fmu_state(ModelInstance *inst, void **state) {
    const Status status = instance_require(inst, state, "FMUState pointer");
    if (status != STATUS_OK) return status;
    free(*state);
    *state = NULL;
    return STATUS_OK;
}

Status instance_serialized_size(ModelInstance *inst, const void *state, size_t *size) {
    const Status status = instance_require(inst, size, "size pointer");
    return status != STATUS_OK ? status : object_size(inst, state, size);
}

Status instance_serialize(ModelInstance *inst, const void *state, unsigned char bytes[], size_t size) {
    size_t needed;
    Status status = object_size(inst, state, &needed);
    if (status == STATUS_OK) status = instance_require(inst, bytes, "serializedState");
    if (status != STATUS_OK) return status;
    if (size < needed) return instance_error(inst, "size = %zu but the FMU state needs %zu bytes", size, needed);
    memcpy(bytes, state, needed);
    return STATUS_OK;
}

Status instance_deserialize(ModelInstance *inst, const unsigned char bytes[], size_t size, void **state) {
    Status status = unsupported(inst);
    if (status == STATUS_OK) status = instance_require(inst, bytes, "serializedState");
    if (status == STATUS_OK) status = instance_require(inst, state, "FMUState pointer");
    if (status != STATUS_OK) return status;
    Header h;
    Variables v;
    status = check(inst, bytes, size, &h, &v);
    if (status != STATUS_OK) return status;
    unsigned char *copy = realloc(*state, size);
    if (!copy) return instance_error(inst, "out of memory for the FMU state");
    memcpy(copy, bytes, size);
    *state = copy;
    return STATUS_OK;
}
