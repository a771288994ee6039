/* Tests of the protocol library (hardware/protocol.c): CRC-32C test vectors, the byte layout of known frames,
 * round trips of every frame type, and corrupted, truncated or foreign datagrams rejected.
 *
 *   test_protocol             run the tests; exit status 1 on a failure
 *   test_protocol --examples  print the example frames of PROTOCOL.md as hex (tests/test_hardware_protocol.py
 *                             checks the document against them) */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "protocol.h"

static int failures = 0;

#define CHECK(cond, ...)                                                  \
    do {                                                                  \
        if (!(cond)) {                                                    \
            failures++;                                                   \
            printf("FAIL %s:%d: %s: ", __FILE__, __LINE__, #cond);        \
            printf(__VA_ARGS__);                                          \
            printf("\n");                                                 \
        }                                                                 \
    } while (0)

static void test_crc_vectors(void) {
    /* the CRC catalogue's check value, and RFC 3720 (iSCSI) appendix B.4 */
    CHECK(pl_crc32c("123456789", 9) == 0xE3069283u, "got 0x%08x", pl_crc32c("123456789", 9));
    uint8_t b[32];
    memset(b, 0, sizeof b);
    CHECK(pl_crc32c(b, 32) == 0x8A9136AAu, "32 zeros: 0x%08x", pl_crc32c(b, 32));
    memset(b, 0xFF, sizeof b);
    CHECK(pl_crc32c(b, 32) == 0x62A8AB43u, "32 x 0xFF: 0x%08x", pl_crc32c(b, 32));
    for (int i = 0; i < 32; i++) b[i] = (uint8_t)i;
    CHECK(pl_crc32c(b, 32) == 0x46DD794Eu, "0..31: 0x%08x", pl_crc32c(b, 32));
    for (int i = 0; i < 32; i++) b[i] = (uint8_t)(31 - i);
    CHECK(pl_crc32c(b, 32) == 0x113FDB5Cu, "31..0: 0x%08x", pl_crc32c(b, 32));
    CHECK(pl_crc32c(b, 0) == 0u, "empty: 0x%08x", pl_crc32c(b, 0));
}

static void test_contract_hash(void) {
    /* the hash is the CRC-32C of the canonical text, by definition */
    const char *command[] = {"u"}, *measure[] = {"p_a", "F"};
    const char text[] = "c:u\nm:p_a\nm:F\n";
    CHECK(pl_contract_hash(command, 1, measure, 2) == pl_crc32c(text, sizeof text - 1), "hash differs from its text's CRC");
    const char *swapped[] = {"F", "p_a"};
    CHECK(pl_contract_hash(command, 1, swapped, 2) != pl_contract_hash(command, 1, measure, 2), "order must matter");
    CHECK(pl_contract_hash(measure, 1, command, 1) != pl_contract_hash(command, 1, measure, 1), "roles must matter");
}

/* The example frames of PROTOCOL.md. */
static PlFrame example_command(void) {
    PlFrame f = {.header = {.type = PL_COMMAND, .session = 0x1A2B3C4Du, .sequence = 7, .timestamp_ns = 1000000123456789ull}};
    f.body.command.n = 1;
    f.body.command.values[0] = 0.25;
    return f;
}

static PlFrame example_measurement(void) {
    PlFrame f = {.header = {.type = PL_MEASUREMENT, .session = 0x1A2B3C4Du, .sequence = 8, .timestamp_ns = 1000000123520000ull}};
    PlMeasurement *m = &f.body.measurement;
    m->command_sequence = 7;
    m->command_timestamp_ns = 1000000123456789ull;
    m->receive_ns = 1000000123480000ull;
    m->sample_ns = 1000000123490000ull;
    m->valid = 0x5; /* channel 1 dropped out */
    m->commands_lost = 1;
    m->rejected = 0;
    m->n = 3;
    m->values[0] = 450000.0;
    m->values[1] = NAN;
    m->values[2] = 12.5;
    return f;
}

/* checked against an independent construction (Python struct.pack and a bitwise CRC-32C) */
static const char *example_command_hex =
    "504c5247010428004d3c2b1a07000000154d22ac7e8d0300" /* header */
    "01000000000000000000d03f"                         /* n = 1, reserved, u = 0.25 */
    "8077d3ce";                                        /* CRC-32C */

static void hex(const uint8_t *b, int n, char *out) {
    for (int i = 0; i < n; i++) sprintf(out + 2 * i, "%02x", b[i]);
}

static void test_example_layout(void) {
    uint8_t buf[PL_MAX_FRAME];
    PlFrame f = example_command();
    const int n = pl_encode(buf, sizeof buf, &f);
    CHECK(n == 40, "COMMAND with 1 channel is %d bytes", n);
    char text[2 * PL_MAX_FRAME + 1];
    hex(buf, n, text);
    CHECK(strcmp(text, example_command_hex) == 0, "COMMAND bytes\n  got      %s\n  expected %s", text, example_command_hex);
    /* fields at the offsets of PROTOCOL.md */
    CHECK(memcmp(buf, "PLRG", 4) == 0 && buf[4] == 1 && buf[5] == PL_COMMAND, "magic, version, type");
    CHECK(buf[6] == 40 && buf[7] == 0, "length at 6");
    CHECK(buf[8] == 0x4D && buf[11] == 0x1A, "session little-endian at 8");
    CHECK(buf[12] == 7, "sequence at 12");
    CHECK(buf[24] == 1, "channel count at 24");

    f = example_measurement();
    const int m = pl_encode(buf, sizeof buf, &f);
    CHECK(m == 72 + 3 * 8 + 4, "MEASUREMENT with 3 channels is %d bytes", m);
    CHECK(buf[24] == 7 && buf[56] == 5 && buf[60] == 1 && buf[68] == 3, "command_sequence, valid, lost, n offsets");
    uint64_t bits = 0;
    for (int i = 7; i >= 0; i--) bits = bits << 8 | buf[72 + i];
    double v;
    memcpy(&v, &bits, sizeof v);
    CHECK(v == 450000.0, "first value at 72 is %g", v);

    CHECK(pl_frame_size(PL_HELLO, 1) == 56, "HELLO, 1 command: %zu", pl_frame_size(PL_HELLO, 1));
    CHECK(pl_frame_size(PL_WELCOME, 0) == 72, "WELCOME: %zu", pl_frame_size(PL_WELCOME, 0));
    CHECK(pl_frame_size(PL_REJECT, 0) == 100 && pl_frame_size(PL_BYE, 0) == 100, "REJECT, BYE");
    CHECK(pl_frame_size(PL_MEASUREMENT, PL_MAX_CHANNELS) == 332, "largest frame");
    CHECK(pl_frame_size(PL_MEASUREMENT, PL_MAX_CHANNELS) <= PL_MAX_FRAME, "PL_MAX_FRAME");
    CHECK(pl_frame_size(99, 0) == 0, "unknown type");
}

static int same_bits(double a, double b) { return memcmp(&a, &b, sizeof a) == 0; }

static void round_trip(const PlFrame *f, const char *what) {
    uint8_t buf[PL_MAX_FRAME];
    const int n = pl_encode(buf, sizeof buf, f);
    CHECK(n > 0, "%s: encode returned %d", what, n);
    if (n <= 0) return;
    PlFrame g;
    const int r = pl_decode(buf, (size_t)n, &g);
    CHECK(r == PL_OK, "%s: decode returned %s", what, pl_result_text(r));
    CHECK(g.header.type == f->header.type && g.header.session == f->header.session &&
          g.header.sequence == f->header.sequence && g.header.timestamp_ns == f->header.timestamp_ns, "%s: header", what);
    /* re-encoding the decoded frame gives the same bytes: every field survived */
    uint8_t again[PL_MAX_FRAME];
    CHECK(pl_encode(again, sizeof again, &g) == n && memcmp(buf, again, (size_t)n) == 0, "%s: re-encoded bytes differ", what);
}

static void test_round_trips(void) {
    const double specials[] = {0.0, -0.0, 1.0, -1.0, 0.1, 1e-310 /* subnormal */, 1.7976931348623157e308, INFINITY,
                               -INFINITY, NAN, 6e5, -3.25e-7};
    const size_t ns = sizeof specials / sizeof specials[0];

    PlFrame f = {.header = {.type = PL_HELLO, .timestamp_ns = 0xFFFFFFFFFFFFFFFFull}};
    f.body.hello = (PlHello){.nonce = 0xDEADBEEFu, .contract_hash = 0x12345678u, .period_ns = 1000000,
                             .n_command = PL_MAX_CHANNELS, .n_measure = PL_MAX_CHANNELS};
    for (size_t i = 0; i < PL_MAX_CHANNELS; i++) f.body.hello.safe_command[i] = specials[i % ns];
    round_trip(&f, "HELLO");

    f = (PlFrame){.header = {.type = PL_WELCOME, .session = 0xFFFFFFFFu, .timestamp_ns = 42}};
    f.body.welcome = (PlWelcome){.nonce = 1, .contract_hash = 2, .hello_timestamp_ns = 3, .receive_ns = 4,
                                 .watchdog_periods = 65535, .flags = PL_RIG_EMULATED};
    memcpy(f.body.welcome.rig_name, "0123456789abcdef", PL_NAME_SIZE); /* all 16 bytes, no NUL in the frame */
    round_trip(&f, "WELCOME");
    uint8_t buf[PL_MAX_FRAME];
    PlFrame g;
    pl_decode(buf, (size_t)pl_encode(buf, sizeof buf, &f), &g);
    CHECK(strcmp(g.body.welcome.rig_name, "0123456789abcdef") == 0, "full-length name: '%s'", g.body.welcome.rig_name);

    f = (PlFrame){.header = {.type = PL_REJECT}};
    f.body.notice.nonce = 9;
    f.body.notice.reason = PL_REASON_CONTRACT;
    memset(f.body.notice.text, 'x', PL_TEXT_SIZE);
    round_trip(&f, "REJECT");
    f.header.type = PL_BYE;
    snprintf(f.body.notice.text, sizeof f.body.notice.text, "short");
    round_trip(&f, "BYE");

    f = (PlFrame){.header = {.type = PL_COMMAND, .session = 5, .sequence = 0xFFFFFFFFu}};
    for (size_t n = 0; n <= PL_MAX_CHANNELS; n++) {
        f.body.command.n = (uint8_t)n;
        for (size_t i = 0; i < n; i++) f.body.command.values[i] = specials[(i + n) % ns];
        round_trip(&f, "COMMAND");
    }

    f = example_measurement();
    f.body.measurement.n = PL_MAX_CHANNELS;
    f.body.measurement.valid = 0xFFFFFFFFu;
    f.body.measurement.flags = PL_FLAG_SAFE_STATE | PL_FLAG_DRIVER_FAULT;
    for (size_t i = 0; i < PL_MAX_CHANNELS; i++) f.body.measurement.values[i] = specials[i % ns];
    round_trip(&f, "MEASUREMENT");
    pl_decode(buf, (size_t)pl_encode(buf, sizeof buf, &f), &g);
    int bits_ok = 1;
    for (size_t i = 0; i < PL_MAX_CHANNELS; i++) bits_ok &= same_bits(g.body.measurement.values[i], f.body.measurement.values[i]);
    CHECK(bits_ok, "Real values are carried bit for bit (NaN, -0, subnormals)");
}

static void test_rejections(void) {
    uint8_t buf[PL_MAX_FRAME + 8], bad[PL_MAX_FRAME + 8];
    PlFrame f = example_measurement(), g;
    const int n = pl_encode(buf, sizeof buf, &f);

    int missed = 0;
    for (int bit = 0; bit < 8 * n; bit++) { /* every single-bit error */
        memcpy(bad, buf, (size_t)n);
        bad[bit / 8] ^= (uint8_t)(1u << (bit % 8));
        if (pl_decode(bad, (size_t)n, &g) == PL_OK) missed++;
    }
    CHECK(missed == 0, "%d single-bit errors decoded as valid", missed);

    missed = 0;
    for (int i = 0; i + 1 < n; i++) /* every two-byte burst in the body (CRC-32C detects bursts up to 32 bits) */
        for (int v = 1; v < 256; v += 37) {
            memcpy(bad, buf, (size_t)n);
            bad[i] ^= (uint8_t)v;
            bad[i + 1] ^= (uint8_t)(v * 7);
            if (pl_decode(bad, (size_t)n, &g) == PL_OK) missed++;
        }
    CHECK(missed == 0, "%d burst errors decoded as valid", missed);

    for (int len = 0; len < n; len++) CHECK(pl_decode(buf, (size_t)len, &g) != PL_OK, "truncated to %d bytes accepted", len);
    memcpy(bad, buf, (size_t)n);
    bad[n] = 0;
    CHECK(pl_decode(bad, (size_t)n + 1, &g) == PL_ERR_LENGTH, "one byte appended");

    memcpy(bad, buf, (size_t)n);
    bad[4] = 2;
    CHECK(pl_decode(bad, (size_t)n, &g) == PL_ERR_VERSION, "version 2 must be refused before the checksum");
    memcpy(bad, buf, (size_t)n);
    bad[0] = 'X';
    CHECK(pl_decode(bad, (size_t)n, &g) == PL_ERR_MAGIC, "foreign datagram");

    /* a well-formed frame (valid CRC) whose channel count disagrees with its length */
    memcpy(bad, buf, (size_t)n);
    bad[68] = 2;
    const uint32_t crc = pl_crc32c(bad, (size_t)n - 4);
    for (int i = 0; i < 4; i++) bad[n - 4 + i] = (uint8_t)(crc >> (8 * i));
    CHECK(pl_decode(bad, (size_t)n, &g) == PL_ERR_LENGTH, "count 2 in a 3-channel frame");

    PlFrame big = example_command();
    big.body.command.n = PL_MAX_CHANNELS + 1;
    CHECK(pl_encode(buf, sizeof buf, &big) == PL_ERR_CHANNELS, "33 channels encoded");
    big.body.command.n = 1;
    CHECK(pl_encode(buf, 39, &big) == PL_ERR_BUFFER, "encoded into a short buffer");
    big.header.type = 77;
    CHECK(pl_encode(buf, sizeof buf, &big) == PL_ERR_TYPE, "unknown type encoded");
}

static void test_sequence_wrap(void) {
    CHECK(pl_seq_diff(0, 0xFFFFFFFFu) == 1, "0 follows 2^32 - 1");
    CHECK(pl_seq_diff(5, 7) == -2, "5 is before 7");
    CHECK(pl_seq_diff(0, PL_SEQ_INITIAL) == 1, "command 0 follows the initial measurement");
}

static void print_examples(void) {
    uint8_t buf[PL_MAX_FRAME];
    char text[2 * PL_MAX_FRAME + 1];
    PlFrame f = example_command();
    hex(buf, pl_encode(buf, sizeof buf, &f), text);
    printf("COMMAND %s\n", text);
    f = example_measurement();
    hex(buf, pl_encode(buf, sizeof buf, &f), text);
    printf("MEASUREMENT %s\n", text);
}

int main(int argc, char **argv) {
    if (argc > 1 && strcmp(argv[1], "--examples") == 0) {
        print_examples();
        return 0;
    }
    test_crc_vectors();
    test_contract_hash();
    test_example_layout();
    test_round_trips();
    test_rejections();
    test_sequence_wrap();
    printf("%s: %d failure(s)\n", failures ? "FAILED" : "ok", failures);
    return failures ? 1 : 0;
}
