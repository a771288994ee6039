/* The adapter's side of the rig protocol: open a session, one command/measurement exchange per communication
 * step, the counters, the safe stop. Used by the rig adapter FMU and, through ctypes, by the tests and the bench.
 * The caller owns the RigClient (no allocation); every failure leaves a message in client->message. */
#ifndef RIG_CLIENT_H
#define RIG_CLIENT_H

#include <stddef.h>
#include <stdint.h>

#include "protocol.h"

#define RIG_MESSAGE_SIZE 384
#define RIG_HANDSHAKE_TIMEOUT_S 2.0 /* a server starting up or a stalled session's watchdog gets this long */
#define RIG_HELLO_RETRY_S 0.1       /* HELLO is resent at this interval during the handshake */
#define RIG_OFFSET_WINDOW 1024      /* exchanges over which the clock offset of the fastest round trip is kept */

typedef struct {
    const char *host;          /* name or address of the rig's I/O server */
    int port;                  /* its UDP port */
    double period;             /* s: the communication step, one command per period */
    double receive_timeout;    /* s: how long an exchange waits for its measurement */
    int max_missed;            /* this many missed measurements in a row fail the session */
    size_t n_command, n_measure;
    uint32_t contract_hash;    /* pl_contract_hash of the channel names */
    const double *safe_command; /* n_command values */
} RigClientConfig;

typedef enum {
    RIG_OK = 0,     /* the measurement arrived */
    RIG_MISSED = 1, /* no measurement within receive_timeout: the held values stay (fmi2Discard) */
    RIG_FAILED = 2  /* the session is over (fmi2Error): rig gone, watchdog tripped, too many misses */
} RigStatus;

typedef struct {
    RigClientConfig config;
    double safe_command[PL_MAX_CHANNELS];
    char host[128];
    int fd;
    int open;                 /* a session is live */
    uint32_t session, nonce, sequence;
    int64_t clock_offset_ns;  /* rig clock - local clock (update_offset in rig_client.c) */
    int64_t offset_rtt_ns, window_offset_ns, window_rtt_ns;
    int offset_known, offset_samples;
    int64_t anchor_ns;        /* local time of the first exchange: deadlines are anchor + (k + 1) period */
    int64_t period_ns, timeout_ns;
    uint16_t watchdog_periods;
    uint16_t rig_flags;
    char rig_name[PL_NAME_SIZE + 1];

    /* the latest measurement (invalid channels keep their last valid value, NaN before the first) */
    double values[PL_MAX_CHANNELS];
    int64_t sample_ns;        /* local clock */
    uint32_t valid;           /* validity mask of the latest measurement */

    /* counters and the last exchange's timing */
    uint64_t exchanges, overruns, lost, late, rejected, dropouts;
    int consecutive_missed;
    double slack;             /* s: deadline minus the end of the exchange (< 0: overrun) */
    double round_trip;        /* s: send to receive, minus the rig's own processing time */
    double sample_age;        /* s: end of the exchange minus the held sample's time */
    double sample_time;       /* s: the held sample's time, local clock, since the first exchange */
    uint32_t rig_commands_lost, rig_rejected; /* the rig's own counters, from its latest measurement */
    char message[RIG_MESSAGE_SIZE];
} RigClient;

/* Monotonic clock, ns. */
int64_t rig_now_ns(void);

/* Socket and handshake (HELLO, WELCOME, initial MEASUREMENT). 0: open, values hold the rig's state at the
 * start; nonzero: message says why (name resolution, refused, rejected with the rig's reason, timeout). */
int rig_client_open(RigClient *c, const RigClientConfig *config);

/* One communication step at simulation time t (for messages): send command[0..n_command-1], wait for the
 * measurement that follows it. */
RigStatus rig_client_exchange(RigClient *c, double t, const double *command);

/* End the session (BYE: the rig applies the safe command) and close the socket. Safe to call twice. */
void rig_client_close(RigClient *c);

/* For ctypes users (tests, bench), which mirror no struct: its size, open with the fields of RigClientConfig as
 * arguments, and named read-outs. */
size_t rig_client_size(void);
int rig_client_open_with(RigClient *c, const char *host, int port, double period, double receive_timeout,
                         int max_missed, size_t n_command, size_t n_measure, uint32_t contract_hash,
                         const double *safe_command);
double rig_client_value(const RigClient *c, size_t channel);
/* exchanges, overruns, lost, late, rejected, dropouts, slack, round_trip, sample_age, sample_time, session,
 * rig_commands_lost, rig_rejected, watchdog_periods, valid; NaN for an unknown name */
double rig_client_get(const RigClient *c, const char *name);
const char *rig_client_message(const RigClient *c);

#endif
