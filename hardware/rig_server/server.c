/* The rig's I/O server: the protocol loop (PROTOCOL.md), one session at a time, the watchdog that applies the
 * safe command when commands stop, fault injection, and a report of what happened as JSON lines on stdout
 * (hardware/emulator.py reads them). What moves the valve and reads the sensors is a Driver (driver.h).
 *
 *   rig_server --port 50000 --driver fmu --driver-option binary=... --command u --measure p_valve_a,...
 *
 * `rig_server --help` lists the options. SIGINT / SIGTERM: safe command, BYE to the live session, final report,
 * exit 0. SIGUSR1: a report of the counters. */
#define _GNU_SOURCE
#include <arpa/inet.h>
#include <errno.h>
#include <getopt.h>
#include <inttypes.h>
#include <math.h>
#include <netinet/in.h>
#include <poll.h>
#include <sched.h>
#include <signal.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include "driver.h"
#include "faults.h"
#include "protocol.h"

#define MAX_DRIVER_OPTIONS 1024

typedef struct {
    int port;
    const char *bind_address;
    Driver *driver;
    char *command_names[PL_MAX_CHANNELS], *measure_names[PL_MAX_CHANNELS];
    size_t n_command, n_measure;
    uint32_t contract_hash;
    int watchdog_periods;
    double command_min, command_max;
    int64_t min_period_ns, max_period_ns;
    double rig_safe[PL_MAX_CHANNELS];
    char rig_name[PL_NAME_SIZE + 1];
    Faults faults;
    uint64_t kill_after_commands;
    double kill_after_s;
    int realtime;
    int n_driver_options;
    char *driver_options[MAX_DRIVER_OPTIONS];
} Config;

typedef struct {
    int live;        /* a session was opened and has not ended */
    int commanded;   /* it has received a command */
    int ended;       /* PlReason it ended with (0: not ended) */
    uint32_t id, nonce;
    struct sockaddr_storage peer;
    socklen_t peer_length;
    int64_t period_ns;
    double safe[PL_MAX_CHANNELS], command[PL_MAX_CHANNELS];
    uint32_t last_sequence, commands_lost, reply_sequence;
    int64_t last_command_ns;
    int safe_pending;  /* the driver's safe() failed: retried every period */
    int64_t safe_retry_ns;
    uint8_t initial[PL_MAX_FRAME]; /* the initial MEASUREMENT, resent with a repeated HELLO */
    size_t initial_length;
} Session;

typedef struct {
    uint64_t frames_in, rejected_format, rejected_session, rejected_type, busy, sessions, commands, replies, stale,
        commands_lost, nonfinite_commands, clamped, dropped_commands, dropped_replies, dropped_handshake, delayed,
        queue_full, dropouts, watchdog_trips, driver_faults;
    int64_t timer_late_max_ns, cycle_max_ns;
    double cycle_sum_ns;
} Counters;

static volatile sig_atomic_t stop_signal = 0, report_signal = 0;
static Config cfg;
static Session session;
static Counters counters;
static FrameQueue queue;
static int sock = -1;

static void on_signal(int sig) {
    if (sig == SIGUSR1) report_signal = 1;
    else stop_signal = sig;
}

static int64_t now_ns(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

static uint64_t rejected_total(void) {
    return counters.rejected_format + counters.rejected_session + counters.rejected_type;
}

/* --- report: one JSON object per line on stdout --- */

static void json_begin(const char *event) { printf("{\"event\":\"%s\",\"t_ns\":%" PRId64, event, now_ns()); }
static void json_int(const char *key, int64_t v) { printf(",\"%s\":%" PRId64, key, v); }
static void json_real(const char *key, double v) {
    if (isfinite(v)) printf(",\"%s\":%.17g", key, v);
    else printf(",\"%s\":null", key);
}
static void json_text(const char *key, const char *text) {
    printf(",\"%s\":\"", key);
    for (const char *c = text; *c; c++) {
        if (*c == '"' || *c == '\\') printf("\\%c", *c);
        else if ((unsigned char)*c < 0x20) printf("\\u%04x", *c);
        else putchar(*c);
    }
    putchar('"');
}
static void json_reals(const char *key, const double *v, size_t n) {
    printf(",\"%s\":[", key);
    for (size_t i = 0; i < n; i++) printf(i ? ",%.17g" : "%.17g", v[i]);
    putchar(']');
}
static void json_end(void) {
    printf("}\n");
    fflush(stdout);
}

static void report_counters(const char *event) {
    json_begin(event);
#define C(name) json_int(#name, (int64_t)counters.name);
    C(frames_in) C(rejected_format) C(rejected_session) C(rejected_type) C(busy) C(sessions) C(commands) C(replies)
    C(stale) C(commands_lost) C(nonfinite_commands) C(clamped) C(dropped_commands) C(dropped_replies)
    C(dropped_handshake) C(delayed) C(queue_full) C(dropouts) C(watchdog_trips) C(driver_faults)
#undef C
    json_int("rejected", (int64_t)rejected_total());
    json_int("timer_late_max_ns", counters.timer_late_max_ns);
    json_int("cycle_max_ns", counters.cycle_max_ns);
    json_real("cycle_mean_ns", counters.commands ? counters.cycle_sum_ns / (double)counters.commands : NAN);
    json_int("session", session.id);
    json_end();
}

static void note_late(int64_t late_ns) {
    if (late_ns > counters.timer_late_max_ns) counters.timer_late_max_ns = late_ns;
}

/* --- sending --- */

typedef enum { OUT_REPLY, OUT_HANDSHAKE, OUT_DIRECT } OutKind;

/* Encode f (header timestamp = now), apply the faults unless OUT_DIRECT, send or queue. Returns the length. */
static int send_frame(PlFrame *f, const struct sockaddr_storage *to, socklen_t to_length, OutKind kind,
                      uint8_t *copy) {
    uint8_t buf[PL_MAX_FRAME];
    f->header.timestamp_ns = (uint64_t)now_ns();
    const int n = pl_encode(buf, sizeof buf, f);
    if (n < 0) {
        fprintf(stderr, "rig_server: internal: cannot encode a frame of type %u: %s\n", f->header.type, pl_result_text(n));
        return n;
    }
    if (copy) memcpy(copy, buf, (size_t)n);
    if (kind != OUT_DIRECT && faults_hit(&cfg.faults, cfg.faults.loss_out)) {
        if (kind == OUT_REPLY) counters.dropped_replies++;
        else counters.dropped_handshake++;
        return n;
    }
    const int64_t delay = kind == OUT_DIRECT ? 0 : faults_delay(&cfg.faults);
    if (delay > 0) {
        if (queue_push(&queue, now_ns() + delay, buf, (size_t)n, to, to_length) != 0) counters.queue_full++;
        else counters.delayed++;
        return n;
    }
    sendto(sock, buf, (size_t)n, 0, (const struct sockaddr *)to, to_length);
    return n;
}

/* text into a notice's PL_TEXT_SIZE bytes: whole if it fits, else cut after the last whole word that leaves room
 * for a "…" (U+2026, 3 bytes of UTF-8), never inside a word or a UTF-8 character. The JSON report has it whole. */
static void notice_text(char *out, const char *text) {
    static const char ellipsis[] = "\xe2\x80\xa6";
    const size_t n = strlen(text), room = PL_TEXT_SIZE - (sizeof ellipsis - 1);
    if (n <= PL_TEXT_SIZE) {
        memcpy(out, text, n + 1);
        return;
    }
    size_t cut = room;
    while (cut > room / 2 && text[cut] != ' ') cut--; /* at a space: the word before it is whole */
    if (text[cut] != ' ') /* one word longer than half the field: cut it, at a character boundary */
        for (cut = room; cut > 0 && ((unsigned char)text[cut] & 0xC0) == 0x80; cut--) {}
    while (cut > 0 && (text[cut - 1] == ' ' || text[cut - 1] == ',' || text[cut - 1] == ':')) cut--;
    memcpy(out, text, cut);
    memcpy(out + cut, ellipsis, sizeof ellipsis);
}

static void send_notice(uint8_t type, uint32_t session_id, uint32_t nonce, int reason, const char *text,
                        const struct sockaddr_storage *to, socklen_t to_length, OutKind kind) {
    PlFrame f = {.header = {.type = type, .session = session_id}};
    f.body.notice.nonce = nonce;
    f.body.notice.reason = (uint16_t)reason;
    notice_text(f.body.notice.text, text);
    send_frame(&f, to, to_length, kind, NULL);
}

static int same_peer(const struct sockaddr_storage *a, socklen_t la, const struct sockaddr_storage *b, socklen_t lb) {
    return la == lb && memcmp(a, b, la) == 0;
}

static void peer_text(const struct sockaddr_storage *a, char *text, size_t size) {
    char host[INET6_ADDRSTRLEN] = "?";
    int port = 0;
    if (a->ss_family == AF_INET) {
        const struct sockaddr_in *s = (const struct sockaddr_in *)a;
        inet_ntop(AF_INET, &s->sin_addr, host, sizeof host);
        port = ntohs(s->sin_port);
    } else if (a->ss_family == AF_INET6) {
        const struct sockaddr_in6 *s = (const struct sockaddr_in6 *)a;
        inet_ntop(AF_INET6, &s->sin6_addr, host, sizeof host);
        port = ntohs(s->sin6_port);
    }
    snprintf(text, size, "%s:%d", host, port);
}

/* --- sessions --- */

static void apply_safe(const double *command) {
    char msg[DRIVER_MSG_SIZE] = "";
    if (cfg.driver->safe(cfg.driver, command, msg) == 0) {
        session.safe_pending = 0;
        return;
    }
    session.safe_pending = 1;
    session.safe_retry_ns = now_ns() + (session.period_ns > 0 ? session.period_ns : 1000000);
    json_begin("safe_failed");
    json_text("message", msg);
    json_end();
}

/* End the live session: safe command, report, BYE to the adapter (except when it said BYE itself). */
static void end_session(int reason, const char *text) {
    if (!session.live || session.ended) return;
    session.ended = reason;
    apply_safe(session.safe);
    if (reason != PL_REASON_CLIENT)
        send_notice(PL_BYE, session.id, 0, reason, text, &session.peer, session.peer_length,
                    reason == PL_REASON_SHUTDOWN ? OUT_DIRECT : OUT_HANDSHAKE);
    json_begin("session_end");
    json_int("session", session.id);
    json_text("reason", pl_reason_text(reason));
    json_text("message", text);
    json_int("commands_lost", session.commands_lost);
    json_reals("safe_command", session.safe, cfg.n_command);
    json_int("safe_applied", !session.safe_pending);
    json_end();
}

static void watchdog_trip(int64_t now, int64_t due) {
    const int64_t quiet = now - session.last_command_ns;
    note_late(now - due);
    counters.watchdog_trips++;
    char text[PL_TEXT_SIZE + 1];
    snprintf(text, sizeof text, "no command for %d periods (%.3g ms): safe command applied", cfg.watchdog_periods,
             (double)quiet * 1e-6);
    json_begin("watchdog");
    json_int("session", session.id);
    json_int("periods", cfg.watchdog_periods);
    json_int("period_ns", session.period_ns);
    json_int("last_command_ns", session.last_command_ns);
    json_int("last_sequence", session.last_sequence);
    json_int("trip_ns", now);
    json_int("quiet_ns", quiet);
    json_int("late_ns", now - due);
    json_int("timer_late_max_ns", counters.timer_late_max_ns);
    json_reals("safe_command", session.safe, cfg.n_command);
    json_end();
    end_session(PL_REASON_WATCHDOG, text);
}

static void reject_hello(const PlFrame *f, const struct sockaddr_storage *from, socklen_t from_length, int reason,
                         const char *format, ...) {
    char text[DRIVER_MSG_SIZE]; /* whole in the report; the REJECT carries what fits (notice_text) */
    va_list args;
    va_start(args, format);
    vsnprintf(text, sizeof text, format, args);
    va_end(args);
    if (reason == PL_REASON_BUSY) counters.busy++;
    send_notice(PL_REJECT, 0, f->body.hello.nonce, reason, text, from, from_length, OUT_HANDSHAKE);
    char peer[64];
    peer_text(from, peer, sizeof peer);
    json_begin("reject");
    json_text("peer", peer);
    json_text("reason", pl_reason_text(reason));
    json_text("message", text);
    json_end();
}

static uint32_t new_session_id(uint32_t avoid) {
    static uint64_t state;
    if (!state) state = (uint64_t)now_ns() ^ ((uint64_t)getpid() << 40);
    uint32_t id;
    do {
        uint64_t z = (state += 0x9E3779B97F4A7C15ull);
        z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
        z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
        id = (uint32_t)(z ^ (z >> 31));
    } while (id == 0 || id == avoid);
    return id;
}

/* Sensor dropout (fault injection) and channels the driver could not read: valid bit cleared, value NaN. */
static void apply_dropout(double *values, uint32_t *valid) {
    for (size_t i = 0; i < cfg.n_measure; i++) {
        if ((*valid >> i & 1u) && faults_hit(&cfg.faults, cfg.faults.dropout)) *valid &= ~(1u << i);
        if (!(*valid >> i & 1u)) {
            values[i] = NAN;
            counters.dropouts++;
        }
    }
}

static void send_welcome(const PlFrame *hello, int64_t received) {
    PlFrame w = {.header = {.type = PL_WELCOME, .session = session.id}};
    w.body.welcome = (PlWelcome){.nonce = session.nonce, .contract_hash = cfg.contract_hash,
                                 .hello_timestamp_ns = hello->header.timestamp_ns, .receive_ns = (uint64_t)received,
                                 .watchdog_periods = (uint16_t)cfg.watchdog_periods,
                                 .flags = cfg.driver->emulated ? PL_RIG_EMULATED : 0};
    memcpy(w.body.welcome.rig_name, cfg.rig_name, sizeof w.body.welcome.rig_name);
    send_frame(&w, &session.peer, session.peer_length, OUT_HANDSHAKE, NULL);
}

static void resend_initial(void) {
    if (faults_hit(&cfg.faults, cfg.faults.loss_out)) {
        counters.dropped_handshake++;
        return;
    }
    sendto(sock, session.initial, session.initial_length, 0, (const struct sockaddr *)&session.peer, session.peer_length);
}

static void handle_hello(const PlFrame *f, const struct sockaddr_storage *from, socklen_t from_length, int64_t now) {
    const PlHello *h = &f->body.hello;
    if (session.live && !session.ended && session.nonce == h->nonce &&
        same_peer(&session.peer, session.peer_length, from, from_length)) {
        send_welcome(f, now); /* the WELCOME or the initial measurement was lost: the same session again */
        resend_initial();
        return;
    }
    if (h->n_command != cfg.n_command || h->n_measure != cfg.n_measure)
        {
            reject_hello(f, from, from_length, PL_REASON_CONTRACT, "rig has %zu command, %zu measured channels; asked %u, %u",
                            cfg.n_command, cfg.n_measure, h->n_command, h->n_measure);
            return;
        }
    if (h->contract_hash != cfg.contract_hash)
        {
            reject_hello(f, from, from_length, PL_REASON_CONTRACT, "contract 0x%08x, the rig serves 0x%08x",
                            h->contract_hash, cfg.contract_hash);
            return;
        }
    if ((int64_t)h->period_ns < cfg.min_period_ns || (int64_t)h->period_ns > cfg.max_period_ns)
        {
            reject_hello(f, from, from_length, PL_REASON_TIMING, "period %.6g ms outside the rig's [%.6g, %.6g] ms",
                            (double)h->period_ns * 1e-6, (double)cfg.min_period_ns * 1e-6, (double)cfg.max_period_ns * 1e-6);
            return;
        }
    for (size_t i = 0; i < cfg.n_command; i++)
        if (!(h->safe_command[i] >= cfg.command_min && h->safe_command[i] <= cfg.command_max))
            {
            reject_hello(f, from, from_length, PL_REASON_SAFE_COMMAND, "safe command %g outside [%g, %g]",
                                h->safe_command[i], cfg.command_min, cfg.command_max);
            return;
        }
    if (session.live && !session.ended && session.commanded &&
        now - session.last_command_ns < cfg.watchdog_periods * session.period_ns)
        {
            reject_hello(f, from, from_length, PL_REASON_BUSY, "session %u is commanded (%.3g ms ago)", session.id,
                            (double)(now - session.last_command_ns) * 1e-6);
            return;
        }
    if (session.live && !session.ended) end_session(PL_REASON_BUSY, "replaced by a new session");

    const uint32_t old = session.id;
    memset(&session, 0, sizeof session);
    session.id = new_session_id(old);
    session.nonce = h->nonce;
    session.peer = *from;
    session.peer_length = from_length;
    session.period_ns = (int64_t)h->period_ns;
    memcpy(session.safe, h->safe_command, cfg.n_command * sizeof(double));
    memcpy(session.command, h->safe_command, cfg.n_command * sizeof(double));

    const DriverSession ds = {.n_command = cfg.n_command, .n_measure = cfg.n_measure,
                              .command_names = (const char *const *)cfg.command_names,
                              .measure_names = (const char *const *)cfg.measure_names,
                              .period_ns = session.period_ns, .safe_command = session.safe};
    PlFrame m = {.header = {.type = PL_MEASUREMENT, .session = session.id}};
    PlMeasurement *mm = &m.body.measurement;
    char msg[DRIVER_MSG_SIZE] = "";
    int64_t sample_ns = 0;
    if (cfg.driver->begin(cfg.driver, &ds, mm->values, &mm->valid, &sample_ns, msg) != 0) {
        counters.driver_faults++;
        {
            reject_hello(f, from, from_length, PL_REASON_DRIVER, "%s", msg);
            return;
        }
    }
    session.live = 1;
    counters.sessions++;
    send_welcome(f, now);
    apply_dropout(mm->values, &mm->valid);
    mm->command_sequence = PL_SEQ_INITIAL;
    mm->command_timestamp_ns = f->header.timestamp_ns;
    mm->receive_ns = (uint64_t)now;
    mm->sample_ns = (uint64_t)(sample_ns ? sample_ns : now);
    mm->rejected = (uint32_t)rejected_total();
    mm->n = (uint8_t)cfg.n_measure;
    m.header.sequence = session.reply_sequence++;
    session.initial_length = (size_t)send_frame(&m, &session.peer, session.peer_length, OUT_HANDSHAKE, session.initial);

    char peer[64];
    peer_text(from, peer, sizeof peer);
    json_begin("session");
    json_int("session", session.id);
    json_text("peer", peer);
    json_int("period_ns", session.period_ns);
    json_reals("safe_command", session.safe, cfg.n_command);
    json_end();
}

static void handle_command(const PlFrame *f, const struct sockaddr_storage *from, socklen_t from_length, int64_t now) {
    const int ours = session.live && f->header.session == session.id &&
                     same_peer(&session.peer, session.peer_length, from, from_length);
    if (!ours) {
        counters.rejected_session++;
        return;
    }
    if (session.ended) { /* tell the adapter why its session is over */
        send_notice(PL_BYE, session.id, 0, session.ended, "session ended", from, from_length, OUT_HANDSHAKE);
        return;
    }
    const uint32_t seq = f->header.sequence;
    if (session.commanded && pl_seq_diff(seq, session.last_sequence) <= 0) {
        counters.stale++;
        return;
    }
    const uint32_t gap = session.commanded ? seq - session.last_sequence - 1 : seq;
    session.commands_lost += gap;
    counters.commands_lost += gap;
    session.commanded = 1;
    session.last_sequence = seq;
    session.last_command_ns = now;
    counters.commands++;
    for (size_t i = 0; i < cfg.n_command; i++) {
        double v = f->body.command.values[i];
        if (!isfinite(v)) {
            counters.nonfinite_commands++;
            continue; /* the previous command stays */
        }
        if (v < cfg.command_min || v > cfg.command_max) {
            counters.clamped++;
            v = v < cfg.command_min ? cfg.command_min : cfg.command_max;
        }
        session.command[i] = v;
    }

    PlFrame m = {.header = {.type = PL_MEASUREMENT, .session = session.id}};
    PlMeasurement *mm = &m.body.measurement;
    char msg[DRIVER_MSG_SIZE] = "";
    int64_t sample_ns = 0;
    const int64_t t0 = now_ns();
    const int r = cfg.driver->cycle(cfg.driver, seq, now, session.command, mm->values, &mm->valid, &sample_ns, msg);
    const int64_t cycle = now_ns() - t0;
    counters.cycle_sum_ns += (double)cycle;
    if (cycle > counters.cycle_max_ns) counters.cycle_max_ns = cycle;
    if (r != 0) {
        counters.driver_faults++;
        end_session(PL_REASON_DRIVER, msg);
        return;
    }
    apply_dropout(mm->values, &mm->valid);
    mm->command_sequence = seq;
    mm->command_timestamp_ns = f->header.timestamp_ns;
    mm->receive_ns = (uint64_t)now;
    mm->sample_ns = (uint64_t)(sample_ns ? sample_ns : now);
    mm->commands_lost = session.commands_lost;
    mm->rejected = (uint32_t)rejected_total();
    mm->n = (uint8_t)cfg.n_measure;
    m.header.sequence = session.reply_sequence++;
    send_frame(&m, &session.peer, session.peer_length, OUT_REPLY, NULL);
    counters.replies++;
    if (cfg.kill_after_commands && counters.commands >= cfg.kill_after_commands) {
        fprintf(stderr, "rig_server: fault injection: killed after %" PRIu64 " commands\n", counters.commands);
        raise(SIGKILL);
    }
}

static void handle_bye(const PlFrame *f, const struct sockaddr_storage *from, socklen_t from_length) {
    if (session.live && f->header.session == session.id && same_peer(&session.peer, session.peer_length, from, from_length))
        end_session(PL_REASON_CLIENT, f->body.notice.text);
    else
        counters.rejected_session++;
}

static void handle_datagram(const uint8_t *buf, size_t n, const struct sockaddr_storage *from, socklen_t from_length,
                            int64_t now) {
    counters.frames_in++;
    PlFrame f;
    const int r = pl_decode(buf, n, &f);
    if (r != PL_OK) {
        counters.rejected_format++;
        return;
    }
    if (faults_hit(&cfg.faults, cfg.faults.loss_in)) {
        if (f.header.type == PL_COMMAND) counters.dropped_commands++;
        else counters.dropped_handshake++;
        return;
    }
    switch (f.header.type) {
    case PL_HELLO: handle_hello(&f, from, from_length, now); break;
    case PL_COMMAND: handle_command(&f, from, from_length, now); break;
    case PL_BYE: handle_bye(&f, from, from_length); break;
    default: counters.rejected_type++; /* WELCOME, REJECT, MEASUREMENT are the rig's own frames */
    }
}

/* --- options --- */

static void usage(FILE *out) {
    fprintf(out,
            "usage: rig_server --port PORT --command NAMES --measure NAMES [options]\n"
            "  --port PORT             UDP port (0: any free one, reported in the \"ready\" line)\n"
            "  --bind ADDRESS          address to listen on (default 127.0.0.1; 0.0.0.0 for a rig on a LAN)\n"
            "  --command NAMES         command channels, comma-separated, contract order (e.g. u)\n"
            "  --measure NAMES         measurement channels, comma-separated, contract order\n"
            "  --driver NAME           fmu (a plant model: the emulator) or daq-stub (default fmu)\n"
            "  --driver-option K=V     passed to the driver (repeatable; see driver_fmu.c)\n"
            "  --watchdog-periods N    safe command after N periods without a command (default 10)\n"
            "  --command-range LO,HI   commands are clamped to it, safe commands must lie in it (default -1,1)\n"
            "  --safe-command V[,V..]  the rig's own safe command, before any session (default 0)\n"
            "  --min-period-ms T, --max-period-ms T   periods the rig serves (default 0.1, 1000)\n"
            "  --rig-name NAME         reported to the adapter (default: the driver's name)\n"
            "  --realtime              lock memory and run SCHED_FIFO (a rig PC; needs the privilege)\n"
            "fault injection:\n"
            "  --loss P                drop arriving frames and replies, each with probability P\n"
            "  --loss-in P, --loss-out P   the two separately\n"
            "  --delay-ms D, --jitter-ms J delay each reply by D plus uniform [0, J] ms\n"
            "  --dropout P             each channel of each sample reads nothing with probability P\n"
            "  --kill-after-commands N, --kill-after-s S   die (SIGKILL) after N commands / S s after the first\n"
            "  --seed S                seed of the fault stream (default 1)\n");
}

static size_t split_list(char *text, char **items, size_t max, const char *what) {
    size_t n = 0;
    for (char *save = NULL, *tok = strtok_r(text, ",", &save); tok; tok = strtok_r(NULL, ",", &save)) {
        if (n == max) {
            fprintf(stderr, "rig_server: %s lists more than %zu channels\n", what, max);
            exit(2);
        }
        items[n++] = tok;
    }
    return n;
}

static double number(const char *text, const char *option, double lo, double hi) {
    char *end;
    const double v = strtod(text, &end);
    if (end == text || *end || !(v >= lo && v <= hi)) {
        fprintf(stderr, "rig_server: %s = %s is not a number in [%g, %g]\n", option, text, lo, hi);
        exit(2);
    }
    return v;
}

static void parse_options(int argc, char **argv) {
    enum { O_PORT = 256, O_BIND, O_COMMAND, O_MEASURE, O_DRIVER, O_DRIVER_OPTION, O_WATCHDOG, O_RANGE, O_SAFE,
           O_MIN_PERIOD, O_MAX_PERIOD, O_NAME, O_REALTIME, O_LOSS, O_LOSS_IN, O_LOSS_OUT, O_DELAY, O_JITTER,
           O_DROPOUT, O_KILL_N, O_KILL_S, O_SEED, O_HELP };
    static const struct option options[] = {
        {"port", 1, 0, O_PORT}, {"bind", 1, 0, O_BIND}, {"command", 1, 0, O_COMMAND}, {"measure", 1, 0, O_MEASURE},
        {"driver", 1, 0, O_DRIVER}, {"driver-option", 1, 0, O_DRIVER_OPTION},
        {"watchdog-periods", 1, 0, O_WATCHDOG}, {"command-range", 1, 0, O_RANGE}, {"safe-command", 1, 0, O_SAFE},
        {"min-period-ms", 1, 0, O_MIN_PERIOD}, {"max-period-ms", 1, 0, O_MAX_PERIOD}, {"rig-name", 1, 0, O_NAME},
        {"realtime", 0, 0, O_REALTIME}, {"loss", 1, 0, O_LOSS}, {"loss-in", 1, 0, O_LOSS_IN},
        {"loss-out", 1, 0, O_LOSS_OUT}, {"delay-ms", 1, 0, O_DELAY}, {"jitter-ms", 1, 0, O_JITTER},
        {"dropout", 1, 0, O_DROPOUT}, {"kill-after-commands", 1, 0, O_KILL_N}, {"kill-after-s", 1, 0, O_KILL_S},
        {"seed", 1, 0, O_SEED}, {"help", 0, 0, O_HELP}, {0, 0, 0, 0}};
    cfg.port = -1;
    cfg.bind_address = "127.0.0.1";
    cfg.driver = &driver_fmu;
    cfg.watchdog_periods = 10; /* PROTOCOL.md, "Watchdog": why 10 */
    cfg.command_min = -1.0, cfg.command_max = 1.0;
    cfg.min_period_ns = 100000, cfg.max_period_ns = 1000000000;
    cfg.faults.rng = 1;
    char *safe_text = NULL, *items[PL_MAX_CHANNELS];
    int o;
    while ((o = getopt_long(argc, argv, "", options, NULL)) != -1) {
        switch (o) {
        case O_PORT: cfg.port = (int)number(optarg, "--port", 0, 65535); break;
        case O_BIND: cfg.bind_address = optarg; break;
        case O_COMMAND: cfg.n_command = split_list(optarg, cfg.command_names, PL_MAX_CHANNELS, "--command"); break;
        case O_MEASURE: cfg.n_measure = split_list(optarg, cfg.measure_names, PL_MAX_CHANNELS, "--measure"); break;
        case O_DRIVER:
            if (strcmp(optarg, "fmu") == 0) cfg.driver = &driver_fmu;
            else if (strcmp(optarg, "daq-stub") == 0) cfg.driver = &driver_daq_stub;
            else {
                fprintf(stderr, "rig_server: --driver %s is not one of fmu, daq-stub\n", optarg);
                exit(2);
            }
            break;
        case O_DRIVER_OPTION:
            if (cfg.n_driver_options == MAX_DRIVER_OPTIONS) {
                fprintf(stderr, "rig_server: more than %d --driver-option\n", MAX_DRIVER_OPTIONS);
                exit(2);
            }
            cfg.driver_options[cfg.n_driver_options++] = optarg;
            break;
        case O_WATCHDOG: cfg.watchdog_periods = (int)number(optarg, "--watchdog-periods", 1, 10000); break;
        case O_RANGE: {
            if (split_list(optarg, items, 2, "--command-range") != 2) {
                fprintf(stderr, "rig_server: --command-range expects LO,HI\n");
                exit(2);
            }
            cfg.command_min = number(items[0], "--command-range LO", -1e300, 1e300);
            cfg.command_max = number(items[1], "--command-range HI", cfg.command_min, 1e300);
            break;
        }
        case O_SAFE: safe_text = optarg; break;
        case O_MIN_PERIOD: cfg.min_period_ns = (int64_t)(number(optarg, "--min-period-ms", 1e-3, 1e4) * 1e6); break;
        case O_MAX_PERIOD: cfg.max_period_ns = (int64_t)(number(optarg, "--max-period-ms", 1e-3, 1e4) * 1e6); break;
        case O_NAME: snprintf(cfg.rig_name, sizeof cfg.rig_name, "%s", optarg); break;
        case O_REALTIME: cfg.realtime = 1; break;
        case O_LOSS: cfg.faults.loss_in = cfg.faults.loss_out = number(optarg, "--loss", 0, 1); break;
        case O_LOSS_IN: cfg.faults.loss_in = number(optarg, "--loss-in", 0, 1); break;
        case O_LOSS_OUT: cfg.faults.loss_out = number(optarg, "--loss-out", 0, 1); break;
        case O_DELAY: cfg.faults.delay_ns = (int64_t)(number(optarg, "--delay-ms", 0, 1e4) * 1e6); break;
        case O_JITTER: cfg.faults.jitter_ns = (int64_t)(number(optarg, "--jitter-ms", 0, 1e4) * 1e6); break;
        case O_DROPOUT: cfg.faults.dropout = number(optarg, "--dropout", 0, 1); break;
        case O_KILL_N: cfg.kill_after_commands = (uint64_t)number(optarg, "--kill-after-commands", 1, 1e15); break;
        case O_KILL_S: cfg.kill_after_s = number(optarg, "--kill-after-s", 1e-6, 1e9); break;
        case O_SEED: cfg.faults.rng = (uint64_t)number(optarg, "--seed", 0, 1e15); break;
        case O_HELP: usage(stdout); exit(0);
        default: usage(stderr); exit(2);
        }
    }
    if (optind < argc) {
        fprintf(stderr, "rig_server: unexpected argument '%s'\n", argv[optind]);
        exit(2);
    }
    if (cfg.port < 0 || !cfg.n_command || !cfg.n_measure) {
        fprintf(stderr, "rig_server: --port, --command and --measure are required\n");
        usage(stderr);
        exit(2);
    }
    if (cfg.min_period_ns > cfg.max_period_ns) {
        fprintf(stderr, "rig_server: --min-period-ms is above --max-period-ms\n");
        exit(2);
    }
    size_t n_safe = safe_text ? split_list(safe_text, items, PL_MAX_CHANNELS, "--safe-command") : 0;
    if (safe_text && n_safe != cfg.n_command) {
        fprintf(stderr, "rig_server: --safe-command has %zu values for %zu command channels\n", n_safe, cfg.n_command);
        exit(2);
    }
    for (size_t i = 0; i < cfg.n_command; i++) {
        cfg.rig_safe[i] = safe_text ? number(items[i], "--safe-command", cfg.command_min, cfg.command_max) : 0.0;
        if (!safe_text && !(0.0 >= cfg.command_min && 0.0 <= cfg.command_max)) {
            fprintf(stderr, "rig_server: --command-range excludes 0: give --safe-command\n");
            exit(2);
        }
    }
    if (!cfg.rig_name[0]) snprintf(cfg.rig_name, sizeof cfg.rig_name, "%s", cfg.driver->name);
    cfg.contract_hash = pl_contract_hash((const char *const *)cfg.command_names, cfg.n_command,
                                         (const char *const *)cfg.measure_names, cfg.n_measure);
}

/* --- main --- */

static int open_socket(void) {
    struct sockaddr_in a = {.sin_family = AF_INET, .sin_port = htons((uint16_t)cfg.port)};
    if (inet_pton(AF_INET, cfg.bind_address, &a.sin_addr) != 1) {
        fprintf(stderr, "rig_server: --bind %s is not an IPv4 address\n", cfg.bind_address);
        return -1;
    }
    const int fd = socket(AF_INET, SOCK_DGRAM, 0);
    if (fd < 0 || bind(fd, (struct sockaddr *)&a, sizeof a) != 0) {
        fprintf(stderr, "rig_server: cannot listen on %s:%d: %s\n", cfg.bind_address, cfg.port, strerror(errno));
        return -1;
    }
    socklen_t length = sizeof a;
    getsockname(fd, (struct sockaddr *)&a, &length);
    cfg.port = ntohs(a.sin_port);
    return fd;
}

static void go_realtime(void) {
    if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0)
        fprintf(stderr, "rig_server: --realtime: mlockall failed: %s\n", strerror(errno));
    const struct sched_param p = {.sched_priority = 80};
    if (sched_setscheduler(0, SCHED_FIFO, &p) != 0)
        fprintf(stderr, "rig_server: --realtime: SCHED_FIFO failed: %s (runs with normal priority)\n", strerror(errno));
}

int main(int argc, char **argv) {
    parse_options(argc, argv);
    char msg[DRIVER_MSG_SIZE] = "";
    if (cfg.driver->open(cfg.driver, cfg.n_driver_options, cfg.driver_options, msg) != 0) {
        fprintf(stderr, "rig_server: %s\n", msg);
        cfg.driver->close(cfg.driver);
        return 2; /* like a bad option: refused before serving */
    }
    if (cfg.driver->safe(cfg.driver, cfg.rig_safe, msg) != 0) fprintf(stderr, "rig_server: safe command: %s\n", msg);
    sock = open_socket();
    if (sock < 0) return 1;
    if (cfg.realtime) go_realtime();
    prctl(PR_SET_TIMERSLACK, 1UL); /* the watchdog and the delay queue wake on time, not up to 50 us later */

    sigset_t blocked, unblocked;
    sigemptyset(&blocked);
    sigaddset(&blocked, SIGINT);
    sigaddset(&blocked, SIGTERM);
    sigaddset(&blocked, SIGUSR1);
    sigprocmask(SIG_BLOCK, &blocked, &unblocked);
    sigdelset(&unblocked, SIGINT);
    sigdelset(&unblocked, SIGTERM);
    sigdelset(&unblocked, SIGUSR1);
    struct sigaction sa = {.sa_handler = on_signal};
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
    sigaction(SIGUSR1, &sa, NULL);

    json_begin("ready");
    json_int("port", cfg.port);
    json_text("driver", cfg.driver->name);
    char hash[16];
    snprintf(hash, sizeof hash, "0x%08x", cfg.contract_hash);
    json_text("contract_hash", hash);
    json_int("watchdog_periods", cfg.watchdog_periods);
    json_int("pid", getpid());
    json_end();

    int64_t kill_at = 0;
    while (!stop_signal) {
        int64_t now = now_ns();
        int64_t due = INT64_MAX;
        const int64_t watchdog_due = session.last_command_ns + cfg.watchdog_periods * session.period_ns;
        if (session.live && session.commanded && !session.ended && watchdog_due < due) due = watchdog_due;
        if (session.safe_pending && session.safe_retry_ns < due) due = session.safe_retry_ns;
        const QueuedFrame *head = queue_head(&queue);
        if (head && head->due_ns < due) due = head->due_ns;
        if (cfg.kill_after_s > 0 && !kill_at && counters.commands) kill_at = now + (int64_t)(cfg.kill_after_s * 1e9);
        if (kill_at && kill_at < due) due = kill_at;

        struct pollfd p = {.fd = sock, .events = POLLIN};
        struct timespec ts, *timeout = NULL;
        if (due != INT64_MAX) {
            const int64_t left = due > now ? due - now : 0;
            ts.tv_sec = left / 1000000000;
            ts.tv_nsec = left % 1000000000;
            timeout = &ts;
        }
        if (ppoll(&p, 1, timeout, &unblocked) < 0 && errno != EINTR) {
            fprintf(stderr, "rig_server: poll: %s\n", strerror(errno));
            break;
        }
        /* the frames first: a command that arrived before a deadline passed keeps the watchdog quiet, and a
         * report counts every frame that arrived before it was asked for */
        for (;;) {
            uint8_t buf[PL_MAX_FRAME + 1];
            struct sockaddr_storage from;
            socklen_t from_length = sizeof from;
            const ssize_t n = recvfrom(sock, buf, sizeof buf, MSG_DONTWAIT, (struct sockaddr *)&from, &from_length);
            if (n < 0) break;
            handle_datagram(buf, (size_t)n, &from, from_length, now_ns());
        }
        if (report_signal) {
            report_signal = 0;
            report_counters("counters");
        }
        now = now_ns();
        if (kill_at && now >= kill_at) {
            fprintf(stderr, "rig_server: fault injection: killed %.3f s after the first command\n", cfg.kill_after_s);
            raise(SIGKILL);
        }
        if (session.live && session.commanded && !session.ended) {
            const int64_t watchdog_due = session.last_command_ns + cfg.watchdog_periods * session.period_ns;
            if (now >= watchdog_due) watchdog_trip(now, watchdog_due);
        }
        if (session.safe_pending && now >= session.safe_retry_ns) apply_safe(session.safe);
        while ((head = queue_head(&queue)) && head->due_ns <= now) {
            note_late(now - head->due_ns);
            sendto(sock, head->bytes, head->length, 0, (const struct sockaddr *)&head->to, head->to_length);
            queue_pop(&queue);
        }
    }
    if (session.live && !session.ended) end_session(PL_REASON_SHUTDOWN, "the rig server stops");
    report_counters("stopped");
    cfg.driver->close(cfg.driver);
    close(sock);
    return 0;
}
