/* The FMU driver: a plant FMU (FMI 2.0 Co-Simulation binary, loaded with dlopen) stands in for the rig's valve
 * and sensors. This is the emulator: the same server code a real rig runs, with a model behind the driver
 * interface.
 *
 * Plant time. The plant advances in whole periods h (the session's period). Command number j of the session
 * (its sequence number, clock=sequence; or the first command's sequence number plus the periods elapsed since it
 * arrived, clock=wall) is applied over [j h, (j + 1) h]. Before applying it the plant catches up to j h holding
 * the previous command, so a lost command leaves the valve where it was for that period, as on a rig.
 *
 * Sampling. sampling=end (default): the reply carries the outputs at (j + 1) h, after the command's period,
 * which is what the simulated FMU's doStep returns; at 0 % loss the emulated loop then reproduces the simulated
 * one exactly. sampling=arrival: the reply carries the outputs at j h, sampled when the command arrived, which is
 * what a DAQ that samples on command arrival returns: one period older.
 *
 * Options (--driver-option key=value, written by hardware/emulator.py from the FMU's modelDescription.xml):
 *   binary=PATH.so  guid=GUID  resources=URI  command_vr=VR[,VR]  measure_vr=VR,VR,...
 *   real=VR:VALUE  integer=VR:VALUE  (parameters, repeatable)  sampling=end|arrival  clock=sequence|wall */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "driver.h"
#include "fmi2.h"
#include "protocol.h"

#define MAX_PARAMETERS 512
#define MAX_CATCH_UP_S 10.0 /* a command this far (plant time) after the previous one is refused */

typedef struct {
    void *library;
#define FMU_POINTER(ret, name, args) ret(*name) args;
    FMI2_FUNCTIONS(FMU_POINTER)
#undef FMU_POINTER
    fmi2Component instance;
    fmi2CallbackFunctions callbacks;
    char binary[1024], guid[128], resources[1024];
    fmi2ValueReference command_vr[PL_MAX_CHANNELS], measure_vr[PL_MAX_CHANNELS];
    size_t n_command_vr, n_measure_vr;
    fmi2ValueReference real_vr[MAX_PARAMETERS], integer_vr[MAX_PARAMETERS];
    double real_value[MAX_PARAMETERS];
    int integer_value[MAX_PARAMETERS];
    size_t n_real, n_integer;
    int sample_at_end, wall_clock;

    size_t n_command, n_measure;
    int64_t period_ns;
    double h;                /* s, = period */
    uint64_t ticks;          /* the plant is at ticks * h */
    double held[PL_MAX_CHANNELS];
    int started;             /* the session's first command has arrived */
    uint32_t first_sequence;
    int64_t first_arrival_ns;
    char last_log[DRIVER_MSG_SIZE];
} FmuDriver;

static FmuDriver fmu_state;

static int fmu_fail(char *msg, const char *format, ...) {
    va_list args;
    va_start(args, format);
    vsnprintf(msg, DRIVER_MSG_SIZE, format, args);
    va_end(args);
    return 1;
}

/* The plant's messages: this project's FMUs pass the whole text as the format (with '%' doubled). */
static void fmu_logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status, fmi2String category,
                       fmi2String message, ...) {
    FmuDriver *f = env;
    char text[DRIVER_MSG_SIZE];
    va_list args;
    va_start(args, message);
    vsnprintf(text, sizeof text, message, args);
    va_end(args);
    if (status >= fmi2Warning) snprintf(f->last_log, sizeof f->last_log, "%s", text);
    fprintf(stderr, "rig_server: plant %s [%s] %s\n", instance ? instance : "", category ? category : "", text);
}

static int parse_vrs(const char *text, fmi2ValueReference *vr, size_t *n, const char *key, char *msg) {
    *n = 0;
    const char *p = text;
    while (*p) {
        char *end;
        const unsigned long v = strtoul(p, &end, 10);
        if (end == p || (*end && *end != ',')) return fmu_fail(msg, "fmu driver: %s=%s is not a list of value references", key, text);
        if (*n == PL_MAX_CHANNELS) return fmu_fail(msg, "fmu driver: %s lists more than %d channels", key, PL_MAX_CHANNELS);
        vr[(*n)++] = (fmi2ValueReference)v;
        p = *end ? end + 1 : end;
    }
    return 0;
}

static int parse_parameter(FmuDriver *f, const char *key, const char *value, char *msg) {
    const int real = strcmp(key, "real") == 0;
    size_t *n = real ? &f->n_real : &f->n_integer;
    if (*n == MAX_PARAMETERS) return fmu_fail(msg, "fmu driver: more than %d %s parameters", MAX_PARAMETERS, key);
    char *end;
    const unsigned long vr = strtoul(value, &end, 10);
    if (end == value || *end != ':') return fmu_fail(msg, "fmu driver: %s=%s: expected VR:VALUE", key, value);
    const char *number = end + 1;
    const double v = strtod(number, &end);
    if (end == number || *end || !isfinite(v)) return fmu_fail(msg, "fmu driver: %s=%s: '%s' is not a finite number", key, value, number);
    if (real) {
        f->real_vr[*n] = (fmi2ValueReference)vr;
        f->real_value[*n] = v;
    } else {
        if (v != (int)v) return fmu_fail(msg, "fmu driver: integer=%s: '%s' is not an integer", value, number);
        f->integer_vr[*n] = (fmi2ValueReference)vr;
        f->integer_value[*n] = (int)v;
    }
    (*n)++;
    return 0;
}

/* A fresh plant instance, parameters set and initialised: the state every session starts from. */
static int start_plant(FmuDriver *f, char *msg) {
    if (f->instance) f->fmi2FreeInstance(f->instance);
    f->last_log[0] = 0;
    f->instance = f->fmi2Instantiate("rig", fmi2CoSimulation, f->guid, f->resources[0] ? f->resources : NULL,
                                     &f->callbacks, fmi2False, fmi2False);
    if (!f->instance) return fmu_fail(msg, "plant FMU: fmi2Instantiate failed: %s", f->last_log);
    fmi2Status st = fmi2OK;
    if (f->n_real) st = f->fmi2SetReal(f->instance, f->real_vr, f->n_real, f->real_value);
    if (st <= fmi2Warning && f->n_integer) st = f->fmi2SetInteger(f->instance, f->integer_vr, f->n_integer, f->integer_value);
    if (st <= fmi2Warning) st = f->fmi2SetupExperiment(f->instance, fmi2False, 0.0, 0.0, fmi2False, 0.0);
    if (st <= fmi2Warning) st = f->fmi2EnterInitializationMode(f->instance);
    if (st <= fmi2Warning) st = f->fmi2ExitInitializationMode(f->instance);
    if (st > fmi2Warning) return fmu_fail(msg, "plant FMU: initialization failed: %s", f->last_log);
    return 0;
}

static int fmu_open(Driver *d, int n_options, char **options, char *msg) {
    FmuDriver *f = d->state;
    memset(f, 0, sizeof *f);
    f->sample_at_end = 1;
    for (int i = 0; i < n_options; i++) {
        char key[32];
        const char *eq = strchr(options[i], '=');
        if (!eq || (size_t)(eq - options[i]) >= sizeof key)
            return fmu_fail(msg, "fmu driver: option '%s' is not key=value", options[i]);
        memcpy(key, options[i], (size_t)(eq - options[i]));
        key[eq - options[i]] = 0;
        const char *value = eq + 1;
        if (strcmp(key, "binary") == 0) snprintf(f->binary, sizeof f->binary, "%s", value);
        else if (strcmp(key, "guid") == 0) snprintf(f->guid, sizeof f->guid, "%s", value);
        else if (strcmp(key, "resources") == 0) snprintf(f->resources, sizeof f->resources, "%s", value);
        else if (strcmp(key, "command_vr") == 0) {
            if (parse_vrs(value, f->command_vr, &f->n_command_vr, key, msg)) return 1;
        } else if (strcmp(key, "measure_vr") == 0) {
            if (parse_vrs(value, f->measure_vr, &f->n_measure_vr, key, msg)) return 1;
        } else if (strcmp(key, "real") == 0 || strcmp(key, "integer") == 0) {
            if (parse_parameter(f, key, value, msg)) return 1;
        } else if (strcmp(key, "sampling") == 0) {
            if (strcmp(value, "end") != 0 && strcmp(value, "arrival") != 0)
                return fmu_fail(msg, "fmu driver: sampling=%s is not one of end, arrival", value);
            f->sample_at_end = strcmp(value, "end") == 0;
        } else if (strcmp(key, "clock") == 0) {
            if (strcmp(value, "sequence") != 0 && strcmp(value, "wall") != 0)
                return fmu_fail(msg, "fmu driver: clock=%s is not one of sequence, wall", value);
            f->wall_clock = strcmp(value, "wall") == 0;
        } else
            return fmu_fail(msg, "fmu driver: unknown option '%s' (binary, guid, resources, command_vr, measure_vr, "
                                 "real, integer, sampling, clock)", key);
    }
    if (!f->binary[0] || !f->guid[0]) return fmu_fail(msg, "fmu driver: the options binary= and guid= are required");
    if (!f->n_command_vr || !f->n_measure_vr) return fmu_fail(msg, "fmu driver: the options command_vr= and measure_vr= are required");
    fprintf(stderr, "rig_server: fmu driver: loading %s\n", f->binary); /* the last word if a corrupt one kills us */
    f->library = dlopen(f->binary, RTLD_NOW | RTLD_LOCAL);
    if (!f->library) return fmu_fail(msg, "fmu driver: cannot load %s: %s", f->binary, dlerror());
#define FMU_LOAD(ret, name, args) *(void **)(&f->name) = dlsym(f->library, #name);
    FMI2_FUNCTIONS(FMU_LOAD)
#undef FMU_LOAD
    const void *needed[] = {(void *)f->fmi2Instantiate, (void *)f->fmi2FreeInstance, (void *)f->fmi2SetupExperiment,
                            (void *)f->fmi2EnterInitializationMode, (void *)f->fmi2ExitInitializationMode,
                            (void *)f->fmi2GetReal, (void *)f->fmi2SetReal, (void *)f->fmi2SetInteger,
                            (void *)f->fmi2DoStep};
    for (size_t i = 0; i < sizeof needed / sizeof needed[0]; i++)
        if (!needed[i]) return fmu_fail(msg, "fmu driver: %s is not an FMI 2.0 Co-Simulation binary (fmi2 functions missing)", f->binary);
    f->callbacks = (fmi2CallbackFunctions){.logger = fmu_logger, .allocateMemory = calloc, .freeMemory = free,
                                           .componentEnvironment = f};
    /* Once now, so that a GUID the binary does not know or a parameter the plant refuses stops the server before
     * it reports ready, with the plant's own message, instead of failing every session. */
    if (start_plant(f, msg)) return 1;
    f->fmi2FreeInstance(f->instance);
    f->instance = NULL;
    return 0;
}

static int sample(FmuDriver *f, double *values, uint32_t *valid, char *msg) {
    const fmi2Status s = f->fmi2GetReal(f->instance, f->measure_vr, f->n_measure, values);
    if (s > fmi2Warning) return fmu_fail(msg, "plant FMU: fmi2GetReal returned %d: %s", s, f->last_log);
    *valid = f->n_measure >= 32 ? 0xFFFFFFFFu : (1u << f->n_measure) - 1u;
    return 0;
}

static int set_command(FmuDriver *f, const double *command, char *msg) {
    memcpy(f->held, command, f->n_command * sizeof(double));
    const fmi2Status s = f->fmi2SetReal(f->instance, f->command_vr, f->n_command, f->held);
    return s > fmi2Warning ? fmu_fail(msg, "plant FMU: fmi2SetReal of the command returned %d: %s", s, f->last_log) : 0;
}

static int advance(FmuDriver *f, char *msg) {
    const double t = (double)f->ticks * f->h; /* the master's k * h, so that both runs step at the same points */
    const fmi2Status s = f->fmi2DoStep(f->instance, t, f->h, fmi2True);
    if (s > fmi2Warning) return fmu_fail(msg, "plant FMU: fmi2DoStep at t = %.6f s returned %d: %s", t, s, f->last_log);
    f->ticks++;
    return 0;
}

static int fmu_begin(Driver *d, const DriverSession *s, double *values, uint32_t *valid, int64_t *sample_ns,
                     char *msg) {
    FmuDriver *f = d->state;
    if (s->n_command != f->n_command_vr || s->n_measure != f->n_measure_vr)
        return fmu_fail(msg, "fmu driver: the contract has %zu command and %zu measurement channels, the driver was "
                             "given %zu and %zu value references", s->n_command, s->n_measure, f->n_command_vr, f->n_measure_vr);
    if (start_plant(f, msg)) return 1;
    f->n_command = s->n_command;
    f->n_measure = s->n_measure;
    f->period_ns = s->period_ns;
    f->h = (double)s->period_ns / 1e9;
    f->ticks = 0;
    f->started = 0;
    *sample_ns = 0; /* the server stamps it */
    return sample(f, values, valid, msg);
}

static int fmu_cycle(Driver *d, uint32_t sequence, int64_t now_ns, const double *command, double *values,
                     uint32_t *valid, int64_t *sample_ns, char *msg) {
    FmuDriver *f = d->state;
    if (!f->started) { /* the session's commands are numbered from 0: the first one seen may not be 0 */
        f->started = 1;
        f->first_sequence = sequence;
        f->first_arrival_ns = now_ns;
    }
    const uint64_t j = f->wall_clock ? f->first_sequence + (uint64_t)llround((double)(now_ns - f->first_arrival_ns) /
                                                                             (double)f->period_ns)
                                     : sequence;
    if (j > f->ticks && (double)(j - f->ticks) * f->h > MAX_CATCH_UP_S)
        return fmu_fail(msg, "fmu driver: command %u comes %.3f s (plant time) after the plant's %.3f s; the emulator "
                             "catches up at most %g s", sequence, (double)(j - f->ticks) * f->h,
                        (double)f->ticks * f->h, MAX_CATCH_UP_S);
    while (f->ticks < j)
        if (advance(f, msg)) return 1;
    if (!f->sample_at_end && sample(f, values, valid, msg)) return 1;
    if (set_command(f, command, msg)) return 1;
    /* a command ahead of its period (clock=wall, an early command) replaces the held one without a step */
    if (f->sample_at_end && f->ticks == j && advance(f, msg)) return 1;
    if (f->sample_at_end && sample(f, values, valid, msg)) return 1;
    *sample_ns = now_ns;
    return 0;
}

static int fmu_safe(Driver *d, const double *command, char *msg) {
    FmuDriver *f = d->state;
    return f->instance ? set_command(f, command, msg) : 0;
}

static void fmu_close(Driver *d) {
    FmuDriver *f = d->state;
    if (f->instance) f->fmi2FreeInstance(f->instance);
    f->instance = NULL;
    if (f->library) dlclose(f->library);
    f->library = NULL;
}

Driver driver_fmu = {.name = "fmu", .emulated = 1, .open = fmu_open, .begin = fmu_begin, .cycle = fmu_cycle,
                     .safe = fmu_safe, .close = fmu_close, .state = &fmu_state};
