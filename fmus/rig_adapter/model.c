/* The rig adapter as a step model: model_configure opens the session (handshake, the rig's initial sample),
 * model_do_step is one exchange (hardware/rig_client.c), model_terminate ends it (BYE: the rig applies the safe
 * command). The channels are the contract's, in its order: inputs with role command out, outputs with role
 * measured or truth in; outputs with role diagnostic are NaN. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "model.h"
#include "rig_client.h"

typedef struct {
    const char *name, *role;
    size_t offset; /* in Variables */
} Channel;

#define ADAPTER_CHANNEL(field, name, causality, role, reference) {name, role, offsetof(Variables, field)},
static const Channel contract[] = {ADAPTER_CONTRACT_ROLES(ADAPTER_CHANNEL)};
#define N_CONTRACT (sizeof contract / sizeof contract[0])

typedef struct {
    RigClient client;
    size_t n_command, n_measure;
    const Channel *command[PL_MAX_CHANNELS], *measure[PL_MAX_CHANNELS];
} Adapter;

static double *field(ModelInstance *inst, const Channel *c) { return (double *)((char *)&inst->v + c->offset); }

static int is_measurement(const char *role) { return strcmp(role, "measured") == 0 || strcmp(role, "truth") == 0; }

static void write_outputs(ModelInstance *inst, const Adapter *a) {
    const RigClient *c = &a->client;
    Variables *v = &inst->v;
    for (size_t i = 0; i < a->n_measure; i++) *field(inst, a->measure[i]) = c->values[i];
    v->deadline_slack = c->slack;
    v->overruns = (int)c->overruns;
    v->lost_frames = (int)c->lost;
    v->late_frames = (int)c->late;
    v->rejected_frames = (int)c->rejected;
    v->sensor_dropouts = (int)c->dropouts;
    v->last_sample_age = c->sample_age;
    v->sample_time = c->sample_time;
    v->round_trip = c->round_trip;
}

int model_configure(ModelInstance *inst) {
    Adapter *a = calloc(1, sizeof *a);
    if (!a) {
        snprintf(inst->message, sizeof inst->message, "out of memory for the rig adapter");
        return 1;
    }
    const char *command_names[PL_MAX_CHANNELS], *measure_names[PL_MAX_CHANNELS];
    for (size_t i = 0; i < N_CONTRACT; i++) {
        const Channel *c = &contract[i];
        if (strcmp(c->role, "command") == 0 && a->n_command < PL_MAX_CHANNELS) {
            command_names[a->n_command] = c->name;
            a->command[a->n_command++] = c;
        } else if (is_measurement(c->role) && a->n_measure < PL_MAX_CHANNELS) {
            measure_names[a->n_measure] = c->name;
            a->measure[a->n_measure++] = c;
        } else if (strcmp(c->role, "diagnostic") == 0) {
            *field(inst, c) = NAN; /* model internals: no rig measures them */
        }
    }
    if (a->n_command != ADAPTER_COMMANDS) {
        snprintf(inst->message, sizeof inst->message, "internal: the contract has %d inputs but %zu command channels",
                 ADAPTER_COMMANDS, a->n_command);
        free(a);
        return 1;
    }
    const Variables *v = &inst->v;
    if (v->receive_timeout > v->period)
        model_log(inst, STATUS_WARNING, "logStatusWarning",
                  "receive_timeout = %g ms is longer than period = %g ms: a step that waits for it overruns",
                  v->receive_timeout * 1e3, v->period * 1e3);
    const RigClientConfig config = {.host = v->rig_host, .port = v->rig_port, .period = v->period,
                                    .receive_timeout = v->receive_timeout, .max_missed = v->max_missed,
                                    .n_command = a->n_command, .n_measure = a->n_measure,
                                    .contract_hash = pl_contract_hash(command_names, a->n_command, measure_names,
                                                                      a->n_measure),
                                    .safe_command = v->safe_command};
    if (rig_client_open(&a->client, &config) != 0) {
        snprintf(inst->message, sizeof inst->message, "%s", a->client.message);
        rig_client_close(&a->client);
        free(a);
        return 1;
    }
    inst->model_data = a;
    write_outputs(inst, a);
    const RigClient *c = &a->client;
    model_log(inst, STATUS_OK, "logEvents", "session %u with %s rig '%s' at %s:%d, period %g ms, watchdog %u periods",
              c->session, (c->rig_flags & PL_RIG_EMULATED) ? "an emulated" : "a", c->rig_name, c->host,
              c->config.port, v->period * 1e3, c->watchdog_periods);
    return 0;
}

int model_do_step(ModelInstance *inst, double t, double h) {
    Adapter *a = inst->model_data;
    const double period = inst->v.period;
    if (fabs(h - period) > 1e-9 * period) {
        snprintf(inst->message, sizeof inst->message,
                 "doStep with step size %g s, but the rig runs one command per period = %g s", h, period);
        return 1;
    }
    double command[PL_MAX_CHANNELS];
    for (size_t i = 0; i < a->n_command; i++) command[i] = *field(inst, a->command[i]);
    const RigStatus status = rig_client_exchange(&a->client, t, command);
    write_outputs(inst, a);
    if (status == RIG_OK) return 0;
    snprintf(inst->message, sizeof inst->message, "%s", a->client.message);
    return status == RIG_MISSED ? MODEL_STEP_DISCARD : 1;
}

void model_terminate(ModelInstance *inst) {
    Adapter *a = inst->model_data;
    if (!a) return;
    const RigClient *c = &a->client;
    model_log(inst, STATUS_OK, "logEvents",
              "session %u ends after %llu steps: %llu overruns, %llu lost, %llu late, %llu rejected frames, "
              "%llu dropouts; the rig counted %u lost commands", c->session, (unsigned long long)c->exchanges,
              (unsigned long long)c->overruns, (unsigned long long)c->lost, (unsigned long long)c->late,
              (unsigned long long)c->rejected, (unsigned long long)c->dropouts, c->rig_commands_lost);
    rig_client_close(&a->client);
    free(a);
    inst->model_data = NULL;
}
