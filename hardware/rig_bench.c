/* A real-time commander for the rig server: the adapter's client (rig_client.c) stepped by an absolute
 * monotonic clock (clock_nanosleep TIMER_ABSTIME, no drift), for the bench (hardware/bench.py) and the watchdog
 * test (it is killed mid-run). Prints one JSON line: p50 / p99 / max of the round trip, the deadline slack and
 * the wake-up lateness, and the counters.
 *
 *   rig_bench --port P --command u --measure p_valve_a,... [--host 127.0.0.1] [--period-ms 1] [--duration-s 60]
 *             [--timeout-ms 0.5] [--amplitude 0.2]
 * The command is a 1 Hz sine of that amplitude on every command channel. */
#define _GNU_SOURCE
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/prctl.h>
#include <time.h>

#include "rig_client.h"

static int compare(const void *a, const void *b) {
    const double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* min, p01, p50, p99, max of v[0..n-1] (sorts v) */
static void print_stats(const char *name, double *v, size_t n) {
    if (n == 0) {
        printf(",\"%s\":null", name);
        return;
    }
    qsort(v, n, sizeof *v, compare);
    const size_t p99 = (size_t)ceil(0.99 * (double)n) - 1, p01 = n - 1 - p99;
    printf(",\"%s\":{\"min\":%.9g,\"p01\":%.9g,\"p50\":%.9g,\"p99\":%.9g,\"max\":%.9g}", name, v[0], v[p01],
           v[(n - 1) / 2], v[p99], v[n - 1]);
}

static double option(int argc, char **argv, const char *name, double fallback) {
    for (int i = 1; i + 1 < argc; i++)
        if (strcmp(argv[i], name) == 0) {
            char *end;
            const double v = strtod(argv[i + 1], &end);
            if (end == argv[i + 1] || *end) {
                fprintf(stderr, "rig_bench: %s %s is not a number\n", name, argv[i + 1]);
                exit(2);
            }
            return v;
        }
    return fallback;
}

static const char *text_option(int argc, char **argv, const char *name, const char *fallback) {
    for (int i = 1; i + 1 < argc; i++)
        if (strcmp(argv[i], name) == 0) return argv[i + 1];
    return fallback;
}

static size_t split(char *text, const char **items) {
    size_t n = 0;
    for (char *save = NULL, *tok = strtok_r(text, ",", &save); tok && n < PL_MAX_CHANNELS; tok = strtok_r(NULL, ",", &save))
        items[n++] = tok;
    return n;
}

int main(int argc, char **argv) {
    const char *host = text_option(argc, argv, "--host", "127.0.0.1");
    char command_text[1024], measure_text[4096];
    snprintf(command_text, sizeof command_text, "%s", text_option(argc, argv, "--command", ""));
    snprintf(measure_text, sizeof measure_text, "%s", text_option(argc, argv, "--measure", ""));
    const char *command[PL_MAX_CHANNELS], *measure[PL_MAX_CHANNELS];
    const size_t n_command = split(command_text, command), n_measure = split(measure_text, measure);
    const int port = (int)option(argc, argv, "--port", 0);
    const double period = option(argc, argv, "--period-ms", 1.0) * 1e-3;
    const double duration = option(argc, argv, "--duration-s", 60.0);
    const double timeout = option(argc, argv, "--timeout-ms", 500.0 * period) * 1e-3;
    const double amplitude = option(argc, argv, "--amplitude", 0.2);
    if (port <= 0 || !(period > 0) || !(duration > 0) || !n_command || !n_measure) {
        fprintf(stderr, "usage: rig_bench --port P --command NAMES --measure NAMES [--host H] [--period-ms T] "
                        "[--duration-s D] [--timeout-ms T] [--amplitude A]\n");
        return 2;
    }
    const double safe[PL_MAX_CHANNELS] = {0};
    double u[PL_MAX_CHANNELS];
    static RigClient c;
    const RigClientConfig config = {.host = host, .port = port, .period = period, .receive_timeout = timeout,
                                    .max_missed = 1000000, .n_command = n_command, .n_measure = n_measure,
                                    .contract_hash = pl_contract_hash(command, n_command, measure, n_measure),
                                    .safe_command = safe};
    if (rig_client_open(&c, &config) != 0) {
        fprintf(stderr, "rig_bench: %s\n", c.message);
        return 1;
    }
    prctl(PR_SET_TIMERSLACK, 1UL); /* the default 50 us of timer slack would be a twentieth of a 1 ms period */
    printf("{\"event\":\"open\",\"session\":%u}\n", c.session);
    fflush(stdout);
    const size_t n = (size_t)llround(duration / period);
    double *rtt = calloc(n, sizeof *rtt), *slack = calloc(n, sizeof *slack), *late = calloc(n, sizeof *late);
    if (!rtt || !slack || !late) return 1;
    size_t n_rtt = 0, missed = 0, done = 0, overruns = 0;
    const int64_t period_ns = (int64_t)llround(period * 1e9);
    const int64_t anchor = rig_now_ns() + period_ns;
    int status = 0;
    for (size_t k = 0; k < n; k++) {
        const int64_t due = anchor + (int64_t)k * period_ns;
        const struct timespec ts = {.tv_sec = due / 1000000000, .tv_nsec = due % 1000000000};
        while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL) == EINTR) {
        }
        late[k] = (double)(rig_now_ns() - due) * 1e-9;
        const double t = (double)k * period;
        for (size_t i = 0; i < n_command; i++) u[i] = amplitude * sin(2.0 * 3.14159265358979 * t);
        const RigStatus s = rig_client_exchange(&c, t, u);
        slack[k] = (double)(due + period_ns - rig_now_ns()) * 1e-9; /* against this loop's schedule */
        if (slack[k] < 0) overruns++;
        done = k + 1;
        if (s == RIG_OK) rtt[n_rtt++] = c.round_trip;
        else missed++;
        if (s == RIG_FAILED) {
            fprintf(stderr, "rig_bench: %s\n", c.message);
            status = 1;
            break;
        }
    }
    rig_client_close(&c); /* first: the statistics below take time the rig's watchdog would count */
    printf("{\"event\":\"done\",\"steps\":%zu,\"missed\":%zu,\"overruns\":%zu,\"late\":%llu,\"rejected\":%llu,"
           "\"period\":%.9g", done, missed, overruns, (unsigned long long)c.late,
           (unsigned long long)c.rejected, period);
    print_stats("round_trip", rtt, n_rtt);
    print_stats("slack", slack, done);
    print_stats("wake_late", late, done);
    printf("}\n");
    free(rtt), free(slack), free(late);
    return status;
}
