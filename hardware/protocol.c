/* Frame encoding and decoding of the rig protocol; the byte offsets are the tables of PROTOCOL.md. */
#include "protocol.h"

#include <string.h>

/* payload offsets (from the start of the frame) */
enum {
    OFF_MAGIC = 0, OFF_VERSION = 4, OFF_TYPE = 5, OFF_LENGTH = 6, OFF_SESSION = 8, OFF_SEQUENCE = 12,
    OFF_TIMESTAMP = 16,
    /* HELLO */
    HELLO_NONCE = 24, HELLO_CONTRACT = 28, HELLO_PERIOD = 32, HELLO_N_COMMAND = 40, HELLO_N_MEASURE = 41,
    HELLO_SAFE = 44,
    /* WELCOME */
    WELCOME_NONCE = 24, WELCOME_CONTRACT = 28, WELCOME_HELLO_TIME = 32, WELCOME_RECEIVE = 40,
    WELCOME_WATCHDOG = 48, WELCOME_FLAGS = 50, WELCOME_NAME = 52, WELCOME_END = 68,
    /* REJECT, BYE */
    NOTICE_NONCE = 24, NOTICE_REASON = 28, NOTICE_TEXT = 32, NOTICE_END = 96,
    /* COMMAND */
    COMMAND_N = 24, COMMAND_VALUES = 28,
    /* MEASUREMENT */
    MEAS_COMMAND_SEQ = 24, MEAS_FLAGS = 28, MEAS_COMMAND_TIME = 32, MEAS_RECEIVE = 40, MEAS_SAMPLE = 48,
    MEAS_VALID = 56, MEAS_LOST = 60, MEAS_REJECTED = 64, MEAS_N = 68, MEAS_VALUES = 72
};

static uint32_t crc_bytes(uint32_t crc, const uint8_t *p, size_t size) {
    for (size_t i = 0; i < size; i++) {
        crc ^= p[i];
        for (int k = 0; k < 8; k++) crc = (crc >> 1) ^ (0x82F63B78u & (0u - (crc & 1u)));
    }
    return crc;
}

uint32_t pl_crc32c(const void *data, size_t size) { return crc_bytes(0xFFFFFFFFu, data, size) ^ 0xFFFFFFFFu; }

static uint32_t crc_text(uint32_t crc, const char *s) { return crc_bytes(crc, (const uint8_t *)s, strlen(s)); }

uint32_t pl_contract_hash(const char *const *command, size_t n_command, const char *const *measure, size_t n_measure) {
    uint32_t crc = 0xFFFFFFFFu;
    for (size_t i = 0; i < n_command; i++) crc = crc_text(crc_text(crc_text(crc, "c:"), command[i]), "\n");
    for (size_t i = 0; i < n_measure; i++) crc = crc_text(crc_text(crc_text(crc, "m:"), measure[i]), "\n");
    return crc ^ 0xFFFFFFFFu;
}

size_t pl_frame_size(uint8_t type, size_t n) {
    switch (type) {
    case PL_HELLO: return HELLO_SAFE + 8 * n + PL_CRC_SIZE;
    case PL_WELCOME: return WELCOME_END + PL_CRC_SIZE;
    case PL_REJECT:
    case PL_BYE: return NOTICE_END + PL_CRC_SIZE;
    case PL_COMMAND: return COMMAND_VALUES + 8 * n + PL_CRC_SIZE;
    case PL_MEASUREMENT: return MEAS_VALUES + 8 * n + PL_CRC_SIZE;
    default: return 0;
    }
}

/* --- little-endian fields --- */

static void put16(uint8_t *p, uint16_t v) { p[0] = (uint8_t)v, p[1] = (uint8_t)(v >> 8); }
static void put32(uint8_t *p, uint32_t v) {
    for (int i = 0; i < 4; i++) p[i] = (uint8_t)(v >> (8 * i));
}
static void put64(uint8_t *p, uint64_t v) {
    for (int i = 0; i < 8; i++) p[i] = (uint8_t)(v >> (8 * i));
}
static void put_real(uint8_t *p, double v) {
    uint64_t bits;
    memcpy(&bits, &v, sizeof bits); /* IEEE 754 binary64 on every platform this runs on */
    put64(p, bits);
}
static uint16_t get16(const uint8_t *p) { return (uint16_t)(p[0] | (p[1] << 8)); }
static uint32_t get32(const uint8_t *p) {
    uint32_t v = 0;
    for (int i = 3; i >= 0; i--) v = (v << 8) | p[i];
    return v;
}
static uint64_t get64(const uint8_t *p) {
    uint64_t v = 0;
    for (int i = 7; i >= 0; i--) v = (v << 8) | p[i];
    return v;
}
static double get_real(const uint8_t *p) {
    const uint64_t bits = get64(p);
    double v;
    memcpy(&v, &bits, sizeof v);
    return v;
}
static void put_text(uint8_t *p, const char *text, size_t size) {
    size_t n = 0;
    while (n < size && text[n]) n++;
    memcpy(p, text, n);
    memset(p + n, 0, size - n);
}
static void get_text(const uint8_t *p, char *text, size_t size) {
    size_t n = 0;
    while (n < size && p[n]) n++;
    memcpy(text, p, n);
    text[n] = 0;
}

static size_t body_channels(const PlFrame *f) {
    switch (f->header.type) {
    case PL_HELLO: return f->body.hello.n_command;
    case PL_COMMAND: return f->body.command.n;
    case PL_MEASUREMENT: return f->body.measurement.n;
    default: return 0;
    }
}

int pl_encode(uint8_t *buf, size_t size, const PlFrame *f) {
    const size_t n = body_channels(f);
    if (n > PL_MAX_CHANNELS || (f->header.type == PL_HELLO && f->body.hello.n_measure > PL_MAX_CHANNELS))
        return PL_ERR_CHANNELS;
    const size_t length = pl_frame_size(f->header.type, n);
    if (length == 0) return PL_ERR_TYPE;
    if (size < length) return PL_ERR_BUFFER;
    memset(buf, 0, length); /* reserved bytes are zero */
    buf[0] = PL_MAGIC_0, buf[1] = PL_MAGIC_1, buf[2] = PL_MAGIC_2, buf[3] = PL_MAGIC_3;
    buf[OFF_VERSION] = PL_VERSION;
    buf[OFF_TYPE] = f->header.type;
    put16(buf + OFF_LENGTH, (uint16_t)length);
    put32(buf + OFF_SESSION, f->header.session);
    put32(buf + OFF_SEQUENCE, f->header.sequence);
    put64(buf + OFF_TIMESTAMP, f->header.timestamp_ns);
    switch (f->header.type) {
    case PL_HELLO: {
        const PlHello *h = &f->body.hello;
        put32(buf + HELLO_NONCE, h->nonce);
        put32(buf + HELLO_CONTRACT, h->contract_hash);
        put64(buf + HELLO_PERIOD, h->period_ns);
        buf[HELLO_N_COMMAND] = h->n_command;
        buf[HELLO_N_MEASURE] = h->n_measure;
        for (size_t i = 0; i < n; i++) put_real(buf + HELLO_SAFE + 8 * i, h->safe_command[i]);
        break;
    }
    case PL_WELCOME: {
        const PlWelcome *w = &f->body.welcome;
        put32(buf + WELCOME_NONCE, w->nonce);
        put32(buf + WELCOME_CONTRACT, w->contract_hash);
        put64(buf + WELCOME_HELLO_TIME, w->hello_timestamp_ns);
        put64(buf + WELCOME_RECEIVE, w->receive_ns);
        put16(buf + WELCOME_WATCHDOG, w->watchdog_periods);
        put16(buf + WELCOME_FLAGS, w->flags);
        put_text(buf + WELCOME_NAME, w->rig_name, PL_NAME_SIZE);
        break;
    }
    case PL_REJECT:
    case PL_BYE:
        put32(buf + NOTICE_NONCE, f->body.notice.nonce);
        put16(buf + NOTICE_REASON, f->body.notice.reason);
        put_text(buf + NOTICE_TEXT, f->body.notice.text, PL_TEXT_SIZE);
        break;
    case PL_COMMAND:
        buf[COMMAND_N] = (uint8_t)n;
        for (size_t i = 0; i < n; i++) put_real(buf + COMMAND_VALUES + 8 * i, f->body.command.values[i]);
        break;
    case PL_MEASUREMENT: {
        const PlMeasurement *m = &f->body.measurement;
        put32(buf + MEAS_COMMAND_SEQ, m->command_sequence);
        put32(buf + MEAS_FLAGS, m->flags);
        put64(buf + MEAS_COMMAND_TIME, m->command_timestamp_ns);
        put64(buf + MEAS_RECEIVE, m->receive_ns);
        put64(buf + MEAS_SAMPLE, m->sample_ns);
        put32(buf + MEAS_VALID, m->valid);
        put32(buf + MEAS_LOST, m->commands_lost);
        put32(buf + MEAS_REJECTED, m->rejected);
        buf[MEAS_N] = (uint8_t)n;
        for (size_t i = 0; i < n; i++) put_real(buf + MEAS_VALUES + 8 * i, m->values[i]);
        break;
    }
    }
    put32(buf + length - PL_CRC_SIZE, pl_crc32c(buf, length - PL_CRC_SIZE));
    return (int)length;
}

int pl_decode(const uint8_t *buf, size_t size, PlFrame *f) {
    if (size < PL_HEADER_SIZE + PL_CRC_SIZE) return PL_ERR_SHORT;
    if (buf[0] != PL_MAGIC_0 || buf[1] != PL_MAGIC_1 || buf[2] != PL_MAGIC_2 || buf[3] != PL_MAGIC_3)
        return PL_ERR_MAGIC;
    if (buf[OFF_VERSION] != PL_VERSION) return PL_ERR_VERSION;
    if (get16(buf + OFF_LENGTH) != size) return PL_ERR_LENGTH;
    if (get32(buf + size - PL_CRC_SIZE) != pl_crc32c(buf, size - PL_CRC_SIZE)) return PL_ERR_CHECKSUM;
    const uint8_t type = buf[OFF_TYPE];
    size_t n = 0;
    switch (type) {
    case PL_HELLO:
        if (size < HELLO_SAFE + PL_CRC_SIZE) return PL_ERR_LENGTH;
        n = buf[HELLO_N_COMMAND];
        if (n > PL_MAX_CHANNELS || buf[HELLO_N_MEASURE] > PL_MAX_CHANNELS) return PL_ERR_CHANNELS;
        break;
    case PL_WELCOME:
    case PL_REJECT:
    case PL_BYE: break;
    case PL_COMMAND:
        if (size < COMMAND_VALUES + PL_CRC_SIZE) return PL_ERR_LENGTH;
        n = buf[COMMAND_N];
        break;
    case PL_MEASUREMENT:
        if (size < MEAS_VALUES + PL_CRC_SIZE) return PL_ERR_LENGTH;
        n = buf[MEAS_N];
        break;
    default: return PL_ERR_TYPE;
    }
    if (n > PL_MAX_CHANNELS) return PL_ERR_CHANNELS;
    if (pl_frame_size(type, n) != size) return PL_ERR_LENGTH;

    memset(f, 0, sizeof *f);
    f->header.type = type;
    f->header.session = get32(buf + OFF_SESSION);
    f->header.sequence = get32(buf + OFF_SEQUENCE);
    f->header.timestamp_ns = get64(buf + OFF_TIMESTAMP);
    switch (type) {
    case PL_HELLO: {
        PlHello *h = &f->body.hello;
        h->nonce = get32(buf + HELLO_NONCE);
        h->contract_hash = get32(buf + HELLO_CONTRACT);
        h->period_ns = get64(buf + HELLO_PERIOD);
        h->n_command = buf[HELLO_N_COMMAND];
        h->n_measure = buf[HELLO_N_MEASURE];
        for (size_t i = 0; i < n; i++) h->safe_command[i] = get_real(buf + HELLO_SAFE + 8 * i);
        break;
    }
    case PL_WELCOME: {
        PlWelcome *w = &f->body.welcome;
        w->nonce = get32(buf + WELCOME_NONCE);
        w->contract_hash = get32(buf + WELCOME_CONTRACT);
        w->hello_timestamp_ns = get64(buf + WELCOME_HELLO_TIME);
        w->receive_ns = get64(buf + WELCOME_RECEIVE);
        w->watchdog_periods = get16(buf + WELCOME_WATCHDOG);
        w->flags = get16(buf + WELCOME_FLAGS);
        get_text(buf + WELCOME_NAME, w->rig_name, PL_NAME_SIZE);
        break;
    }
    case PL_REJECT:
    case PL_BYE:
        f->body.notice.nonce = get32(buf + NOTICE_NONCE);
        f->body.notice.reason = get16(buf + NOTICE_REASON);
        get_text(buf + NOTICE_TEXT, f->body.notice.text, PL_TEXT_SIZE);
        break;
    case PL_COMMAND:
        f->body.command.n = (uint8_t)n;
        for (size_t i = 0; i < n; i++) f->body.command.values[i] = get_real(buf + COMMAND_VALUES + 8 * i);
        break;
    case PL_MEASUREMENT: {
        PlMeasurement *m = &f->body.measurement;
        m->command_sequence = get32(buf + MEAS_COMMAND_SEQ);
        m->flags = get32(buf + MEAS_FLAGS);
        m->command_timestamp_ns = get64(buf + MEAS_COMMAND_TIME);
        m->receive_ns = get64(buf + MEAS_RECEIVE);
        m->sample_ns = get64(buf + MEAS_SAMPLE);
        m->valid = get32(buf + MEAS_VALID);
        m->commands_lost = get32(buf + MEAS_LOST);
        m->rejected = get32(buf + MEAS_REJECTED);
        m->n = (uint8_t)n;
        for (size_t i = 0; i < n; i++) m->values[i] = get_real(buf + MEAS_VALUES + 8 * i);
        break;
    }
    }
    return PL_OK;
}

const char *pl_result_text(int result) {
    switch (result) {
    case PL_OK: return "ok";
    case PL_ERR_SHORT: return "shorter than a header and checksum";
    case PL_ERR_MAGIC: return "not a rig protocol frame (magic is not \"PLRG\")";
    case PL_ERR_VERSION: return "another protocol version";
    case PL_ERR_LENGTH: return "length does not match the frame type's layout";
    case PL_ERR_CHECKSUM: return "CRC-32C mismatch";
    case PL_ERR_TYPE: return "unknown frame type";
    case PL_ERR_CHANNELS: return "more channels than the protocol carries (32)";
    case PL_ERR_BUFFER: return "buffer too small for the frame";
    default: return "unknown result";
    }
}

const char *pl_reason_text(int reason) {
    switch (reason) {
    case PL_REASON_NONE: return "none";
    case PL_REASON_VERSION: return "protocol version";
    case PL_REASON_CONTRACT: return "contract mismatch";
    case PL_REASON_TIMING: return "period or step not served";
    case PL_REASON_SAFE_COMMAND: return "safe command out of range";
    case PL_REASON_BUSY: return "another session is live";
    case PL_REASON_DRIVER: return "driver failure";
    case PL_REASON_WATCHDOG: return "watchdog";
    case PL_REASON_SHUTDOWN: return "server shutdown";
    case PL_REASON_CLIENT: return "adapter ended the session";
    default: return "unknown reason";
    }
}
