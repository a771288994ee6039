/* The adapter's side of the rig protocol (rig_client.h, PROTOCOL.md "Handshake" and "Exchange"). */
#define _GNU_SOURCE /* ppoll */
#include "rig_client.h"

#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <netdb.h>
#include <poll.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

int64_t rig_now_ns(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

static int fail(RigClient *c, const char *format, ...) {
    va_list args;
    va_start(args, format);
    vsnprintf(c->message, sizeof c->message, format, args);
    va_end(args);
    return 1;
}

/* The session is over: no more exchanges. The socket stays for close()'s BYE. */
static RigStatus end_session(RigClient *c) {
    c->open = 0;
    return RIG_FAILED;
}

static uint32_t random_nonce(void) {
    uint64_t z = (uint64_t)rig_now_ns() ^ ((uint64_t)getpid() << 32);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull; /* splitmix64 finalizer */
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    z ^= z >> 31;
    return (uint32_t)z | 1u;
}

/* 1: readable, 0: until_ns passed. */
static int wait_readable(int fd, int64_t until_ns) {
    for (;;) {
        const int64_t left = until_ns - rig_now_ns();
        if (left <= 0) return 0;
        struct pollfd p = {.fd = fd, .events = POLLIN};
        const struct timespec ts = {.tv_sec = left / 1000000000, .tv_nsec = left % 1000000000};
        const int r = ppoll(&p, 1, &ts, NULL);
        if (r > 0) return 1; /* POLLIN or POLLERR: recv tells which */
        if (r == 0) return 0;
        if (errno != EINTR) return 1;
    }
}

/* One datagram: 1 decoded into f, 0 none pending, -1 socket error (errno), 2 not a valid frame (counted). */
static int receive(RigClient *c, PlFrame *f) {
    uint8_t buf[PL_MAX_FRAME];
    const ssize_t n = recv(c->fd, buf, sizeof buf, MSG_DONTWAIT);
    if (n < 0) return errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR ? 0 : -1;
    if (pl_decode(buf, (size_t)n, f) != PL_OK) {
        c->rejected++;
        return 2;
    }
    return 1;
}

static int send_frame(RigClient *c, PlFrame *f) {
    uint8_t buf[PL_MAX_FRAME];
    const int n = pl_encode(buf, sizeof buf, f);
    if (n < 0) {
        errno = EINVAL;
        return -1;
    }
    return send(c->fd, buf, (size_t)n, 0) == n ? 0 : -1;
}

/* NTP's estimate of the rig's clock offset from one exchange (t1 sent, t2 received by the rig, t3 sent by the rig,
 * t4 received): ((t2 - t1) + (t3 - t4)) / 2, wrong by at most half its round trip (t4 - t1) - (t3 - t2). The
 * estimate of the smallest round trip is kept, and renewed every RIG_OFFSET_WINDOW exchanges so that the drift
 * between two computers' clocks is followed. */
static void update_offset(RigClient *c, int64_t t1, int64_t t2, int64_t t3, int64_t t4) {
    const int64_t rtt = (t4 - t1) - (t3 - t2), offset = ((t2 - t1) + (t3 - t4)) / 2;
    if (!c->offset_known || rtt < c->offset_rtt_ns) {
        c->clock_offset_ns = offset, c->offset_rtt_ns = rtt;
        c->offset_known = 1;
    }
    if (c->offset_samples == 0 || rtt < c->window_rtt_ns) c->window_offset_ns = offset, c->window_rtt_ns = rtt;
    if (++c->offset_samples == RIG_OFFSET_WINDOW) { /* the last window's best, even if an older one was better */
        c->clock_offset_ns = c->window_offset_ns, c->offset_rtt_ns = c->window_rtt_ns;
        c->offset_samples = 0;
    }
}

static void accept_measurement(RigClient *c, const PlFrame *f, int64_t received_ns) {
    const PlMeasurement *m = &f->body.measurement;
    update_offset(c, (int64_t)m->command_timestamp_ns, (int64_t)m->receive_ns, (int64_t)f->header.timestamp_ns,
                  received_ns);
    c->round_trip = ((double)(received_ns - (int64_t)m->command_timestamp_ns) -
                     (double)((int64_t)f->header.timestamp_ns - (int64_t)m->receive_ns)) * 1e-9;
    const int64_t sample = (int64_t)m->sample_ns - c->clock_offset_ns;
    for (size_t i = 0; i < c->config.n_measure; i++) {
        if (m->valid >> i & 1u) c->values[i] = m->values[i];
        else c->dropouts++;
    }
    c->valid = m->valid;
    c->sample_ns = sample;
    c->sample_age = (double)(received_ns - sample) * 1e-9;
    c->sample_time = (double)(sample - c->anchor_ns) * 1e-9;
    c->rig_commands_lost = m->commands_lost;
    c->rig_rejected = m->rejected;
}

static const char *notice_text(const PlNotice *n) { return n->text[0] ? n->text : pl_reason_text(n->reason); }

static int check_config(RigClient *c, const RigClientConfig *k) {
    if (!k->host || !k->host[0]) return fail(c, "rig address is empty");
    if (strlen(k->host) >= sizeof c->host) return fail(c, "rig address '%s' is longer than %zu characters", k->host, sizeof c->host - 1);
    if (k->port < 1 || k->port > 65535) return fail(c, "port = %d is outside the allowed range [1, 65535]", k->port);
    if (!(k->period > 0.0 && k->period <= 10.0)) return fail(c, "period = %g s is outside the allowed range (0, 10] s", k->period);
    if (!(k->receive_timeout > 0.0 && k->receive_timeout <= 10.0))
        return fail(c, "receive_timeout = %g s is outside the allowed range (0, 10] s", k->receive_timeout);
    if (k->max_missed < 1) return fail(c, "max_missed = %d must be >= 1", k->max_missed);
    if (k->n_command < 1 || k->n_command > PL_MAX_CHANNELS || k->n_measure < 1 || k->n_measure > PL_MAX_CHANNELS)
        return fail(c, "the contract has %zu command and %zu measurement channels; the protocol carries 1 to %d each",
                    k->n_command, k->n_measure, PL_MAX_CHANNELS);
    for (size_t i = 0; i < k->n_command; i++)
        if (!isfinite(k->safe_command[i])) return fail(c, "safe command %zu is not a finite number", i);
    return 0;
}

static int connect_socket(RigClient *c) {
    char port[16];
    snprintf(port, sizeof port, "%d", c->config.port);
    struct addrinfo hints = {.ai_family = AF_UNSPEC, .ai_socktype = SOCK_DGRAM}, *found = NULL;
    const int r = getaddrinfo(c->host, port, &hints, &found);
    if (r != 0) return fail(c, "cannot resolve the rig address '%s': %s", c->host, gai_strerror(r));
    int fd = -1, err = 0;
    for (struct addrinfo *a = found; a && fd < 0; a = a->ai_next) {
        fd = socket(a->ai_family, a->ai_socktype, a->ai_protocol);
        if (fd >= 0 && connect(fd, a->ai_addr, a->ai_addrlen) != 0) {
            err = errno;
            close(fd);
            fd = -1;
        }
    }
    freeaddrinfo(found);
    if (fd < 0) return fail(c, "cannot open a UDP socket to %s:%d: %s", c->host, c->config.port, strerror(err));
    fcntl(fd, F_SETFL, fcntl(fd, F_GETFL) | O_NONBLOCK);
    c->fd = fd;
    return 0;
}

int rig_client_open(RigClient *c, const RigClientConfig *config) {
    memset(c, 0, sizeof *c);
    c->fd = -1;
    if (check_config(c, config)) return 1;
    c->config = *config;
    snprintf(c->host, sizeof c->host, "%s", config->host);
    memcpy(c->safe_command, config->safe_command, config->n_command * sizeof(double));
    c->config.host = c->host;
    c->config.safe_command = c->safe_command;
    c->period_ns = (int64_t)llround(config->period * 1e9);
    c->timeout_ns = (int64_t)llround(config->receive_timeout * 1e9);
    for (size_t i = 0; i < PL_MAX_CHANNELS; i++) c->values[i] = NAN;
    if (connect_socket(c)) return 1;

    PlFrame hello = {.header = {.type = PL_HELLO}};
    hello.body.hello = (PlHello){.nonce = random_nonce(), .contract_hash = config->contract_hash,
                                 .period_ns = (uint64_t)c->period_ns, .n_command = (uint8_t)config->n_command,
                                 .n_measure = (uint8_t)config->n_measure};
    memcpy(hello.body.hello.safe_command, c->safe_command, config->n_command * sizeof(double));
    c->nonce = hello.body.hello.nonce;

    const int64_t deadline = rig_now_ns() + (int64_t)(RIG_HANDSHAKE_TIMEOUT_S * 1e9);
    int refused = 0, welcomed = 0;
    char busy[PL_TEXT_SIZE + 1] = "";
    while (rig_now_ns() < deadline) {
        hello.header.timestamp_ns = (uint64_t)rig_now_ns();
        if (send_frame(c, &hello) != 0 && errno == ECONNREFUSED) refused = 1;
        int64_t retry = rig_now_ns() + (int64_t)(RIG_HELLO_RETRY_S * 1e9);
        if (retry > deadline) retry = deadline;
        while (wait_readable(c->fd, retry)) {
            PlFrame f;
            int r;
            while ((r = receive(c, &f)) != 0) {
                if (r < 0) {
                    if (errno != ECONNREFUSED) return fail(c, "rig %s:%d: %s", c->host, config->port, strerror(errno));
                    refused = 1;
                    break;
                }
                if (r != 1) continue;
                const int64_t now = rig_now_ns();
                if (f.header.type == PL_WELCOME && f.body.welcome.nonce == c->nonce) {
                    const PlWelcome *w = &f.body.welcome;
                    if (w->contract_hash != config->contract_hash)
                        return fail(c, "rig %s:%d serves contract 0x%08x, the adapter has 0x%08x", c->host,
                                    config->port, w->contract_hash, config->contract_hash);
                    c->session = f.header.session;
                    update_offset(c, (int64_t)w->hello_timestamp_ns, (int64_t)w->receive_ns,
                                  (int64_t)f.header.timestamp_ns, now);
                    c->watchdog_periods = w->watchdog_periods;
                    c->rig_flags = w->flags;
                    memcpy(c->rig_name, w->rig_name, sizeof c->rig_name);
                    welcomed = 1;
                } else if (f.header.type == PL_REJECT && f.body.notice.nonce == c->nonce) {
                    if (f.body.notice.reason != PL_REASON_BUSY)
                        return fail(c, "rig %s:%d refused the session (%s): %s", c->host, config->port,
                                    pl_reason_text(f.body.notice.reason), notice_text(&f.body.notice));
                    snprintf(busy, sizeof busy, "%s", notice_text(&f.body.notice));
                } else if (welcomed && f.header.type == PL_MEASUREMENT && f.header.session == c->session &&
                           f.body.measurement.command_sequence == PL_SEQ_INITIAL &&
                           f.body.measurement.n == config->n_measure) {
                    c->anchor_ns = now;
                    accept_measurement(c, &f, now);
                    c->open = 1;
                    return 0;
                } else if (f.header.session != c->session || !welcomed) {
                    c->rejected++;
                }
            }
            if (refused) break;
        }
        if (refused) { /* nothing listens (yet): wait out the retry interval */
            const int64_t left = retry - rig_now_ns();
            if (left > 0) nanosleep(&(struct timespec){.tv_sec = left / 1000000000, .tv_nsec = left % 1000000000}, NULL);
        }
    }
    if (welcomed)
        return fail(c, "rig %s:%d opened session %u but sent no initial measurement within %g s", c->host, config->port,
                    c->session, RIG_HANDSHAKE_TIMEOUT_S);
    if (busy[0])
        return fail(c, "rig %s:%d stayed busy for %g s: %s", c->host, config->port, RIG_HANDSHAKE_TIMEOUT_S, busy);
    if (refused)
        return fail(c, "no rig server at %s:%d: connection refused for %g s (nothing listens on that UDP port)", c->host,
                    config->port, RIG_HANDSHAKE_TIMEOUT_S);
    return fail(c, "no answer from a rig at %s:%d within %g s (handshake timeout)", c->host, config->port,
                RIG_HANDSHAKE_TIMEOUT_S);
}

RigStatus rig_client_exchange(RigClient *c, double t, const double *command) {
    if (!c->open) {
        if (!c->message[0]) fail(c, "no rig session is open");
        return RIG_FAILED;
    }
    const int64_t start = rig_now_ns();
    if (c->exchanges == 0) c->anchor_ns = start;
    const int64_t deadline = c->anchor_ns + (int64_t)(c->exchanges + 1) * c->period_ns;
    PlFrame cmd = {.header = {.type = PL_COMMAND, .session = c->session, .sequence = c->sequence,
                              .timestamp_ns = (uint64_t)start}};
    cmd.body.command.n = (uint8_t)c->config.n_command;
    memcpy(cmd.body.command.values, command, c->config.n_command * sizeof(double));
    if (send_frame(c, &cmd) != 0) {
        fail(c, errno == ECONNREFUSED ? "rig %s:%d is gone at t = %.6f s: connection refused (the server is not running)"
                                      : "rig %s:%d: sending the command of t = %.6f s failed: %s",
             c->host, c->config.port, t, strerror(errno));
        return end_session(c);
    }
    int got = 0;
    const int64_t until = start + c->timeout_ns;
    while (!got && wait_readable(c->fd, until)) {
        PlFrame f;
        int r;
        while (!got && (r = receive(c, &f)) != 0) {
            if (r < 0) {
                fail(c, errno == ECONNREFUSED ? "rig %s:%d is gone at t = %.6f s: connection refused (the server is not running)"
                                              : "rig %s:%d at t = %.6f s: %s",
                     c->host, c->config.port, t, strerror(errno));
                return end_session(c);
            }
            if (r != 1) continue;
            if (f.header.session != c->session) {
                c->rejected++;
                continue;
            }
            if (f.header.type == PL_BYE) {
                fail(c, "the rig ended session %u at t = %.6f s (%s): %s", c->session, t,
                     pl_reason_text(f.body.notice.reason), notice_text(&f.body.notice));
                return end_session(c);
            }
            if (f.header.type != PL_MEASUREMENT) continue; /* a repeated WELCOME of the handshake */
            const PlMeasurement *m = &f.body.measurement;
            if (m->n != c->config.n_measure) {
                c->rejected++;
                continue;
            }
            if (m->flags & PL_FLAG_SAFE_STATE) {
                fail(c, "the rig holds its safe command at t = %.6f s and ignores session %u", t, c->session);
                return end_session(c);
            }
            const int32_t d = pl_seq_diff(m->command_sequence, c->sequence);
            if (d < 0) {
                c->late++;
                continue;
            }
            if (d > 0) {
                c->rejected++;
                continue;
            }
            accept_measurement(c, &f, rig_now_ns());
            got = 1;
        }
    }
    const int64_t end = rig_now_ns();
    c->slack = (double)(deadline - end) * 1e-9;
    if (end > deadline) c->overruns++;
    c->exchanges++;
    c->sequence++;
    if (got) {
        c->consecutive_missed = 0;
        return RIG_OK;
    }
    c->lost++;
    c->consecutive_missed++;
    c->sample_age = (double)(end - c->sample_ns) * 1e-9;
    if (c->consecutive_missed >= c->config.max_missed) {
        fail(c, "%d measurements missed in a row (max_missed = %d): none within receive_timeout = %g ms of the command "
                "of t = %.6f s; the rig at %s:%d does not answer",
             c->consecutive_missed, c->config.max_missed, c->config.receive_timeout * 1e3, t, c->host, c->config.port);
        return end_session(c);
    }
    fail(c, "deadline missed: no measurement within receive_timeout = %g ms of the command of t = %.6f s "
            "(sequence %u); the outputs hold the sample of %.3f ms ago",
         c->config.receive_timeout * 1e3, t, c->sequence - 1, c->sample_age * 1e3);
    return RIG_MISSED;
}

void rig_client_close(RigClient *c) {
    if (c->fd < 0) return;
    if (c->session) {
        PlFrame bye = {.header = {.type = PL_BYE, .session = c->session, .sequence = c->sequence,
                                  .timestamp_ns = (uint64_t)rig_now_ns()}};
        bye.body.notice.reason = PL_REASON_CLIENT;
        snprintf(bye.body.notice.text, sizeof bye.body.notice.text, "adapter terminated");
        send_frame(c, &bye); /* best effort: if it is lost, the rig's watchdog applies the safe command */
    }
    close(c->fd);
    c->fd = -1;
    c->open = 0;
}

size_t rig_client_size(void) { return sizeof(RigClient); }

int rig_client_open_with(RigClient *c, const char *host, int port, double period, double receive_timeout,
                         int max_missed, size_t n_command, size_t n_measure, uint32_t contract_hash,
                         const double *safe_command) {
    const RigClientConfig config = {.host = host, .port = port, .period = period, .receive_timeout = receive_timeout,
                                    .max_missed = max_missed, .n_command = n_command, .n_measure = n_measure,
                                    .contract_hash = contract_hash, .safe_command = safe_command};
    return rig_client_open(c, &config);
}

double rig_client_value(const RigClient *c, size_t channel) {
    return channel < c->config.n_measure ? c->values[channel] : NAN;
}

double rig_client_get(const RigClient *c, const char *name) {
    static const struct { const char *name; size_t offset; int kind; } fields[] = {
#define COUNTER(f) {#f, offsetof(RigClient, f), 0}
#define REAL(f) {#f, offsetof(RigClient, f), 1}
        COUNTER(exchanges), COUNTER(overruns), COUNTER(lost), COUNTER(late), COUNTER(rejected), COUNTER(dropouts),
        REAL(slack), REAL(round_trip), REAL(sample_age), REAL(sample_time),
#undef COUNTER
#undef REAL
    };
    for (size_t i = 0; i < sizeof fields / sizeof fields[0]; i++) {
        if (strcmp(name, fields[i].name) != 0) continue;
        const char *p = (const char *)c + fields[i].offset;
        if (fields[i].kind == 0) return (double)*(const uint64_t *)(const void *)p;
        return *(const double *)(const void *)p;
    }
    if (strcmp(name, "session") == 0) return c->session;
    if (strcmp(name, "clock_offset") == 0) return (double)c->clock_offset_ns * 1e-9;
    if (strcmp(name, "rig_commands_lost") == 0) return c->rig_commands_lost;
    if (strcmp(name, "rig_rejected") == 0) return c->rig_rejected;
    if (strcmp(name, "watchdog_periods") == 0) return c->watchdog_periods;
    if (strcmp(name, "valid") == 0) return c->valid;
    if (strcmp(name, "open") == 0) return c->open;
    return NAN;
}

const char *rig_client_message(const RigClient *c) { return c->message; }
