/* The rig protocol (hardware/PROTOCOL.md): UDP frames between the rig adapter (FMU) and a rig's I/O server.
 *
 * One datagram is one frame: a 24-byte header, a payload fixed by the frame type and the channel counts, and a
 * CRC-32C of everything before it. Every field is little-endian; Reals are IEEE 754 binary64. This file and
 * protocol.c are shared by both sides and by a microcontroller port: no allocation, no I/O, no stdio, no libm. */
#ifndef RIG_PROTOCOL_H
#define RIG_PROTOCOL_H

#include <stddef.h>
#include <stdint.h>

#define PL_MAGIC_0 'P' /* bytes 0..3 of every frame: "PLRG" */
#define PL_MAGIC_1 'L'
#define PL_MAGIC_2 'R'
#define PL_MAGIC_3 'G'
#define PL_VERSION 1
#define PL_HEADER_SIZE 24
#define PL_CRC_SIZE 4
#define PL_MAX_CHANNELS 32 /* per direction: the validity mask is 32 bits */
#define PL_NAME_SIZE 16    /* rig name in WELCOME */
#define PL_TEXT_SIZE 64    /* reason text in REJECT and BYE */
#define PL_MAX_FRAME 512   /* the largest frame is a MEASUREMENT with 32 channels: 332 bytes */

typedef enum {
    PL_HELLO = 1,       /* adapter -> rig: open a session */
    PL_WELCOME = 2,     /* rig -> adapter: session accepted, its id */
    PL_REJECT = 3,      /* rig -> adapter: session refused, with the reason */
    PL_COMMAND = 4,     /* adapter -> rig: the command channels of one communication step */
    PL_MEASUREMENT = 5, /* rig -> adapter: the measured channels after that command */
    PL_BYE = 6          /* either way: the session ends (the rig holds its safe command) */
} PlFrameType;

/* MEASUREMENT flags */
#define PL_FLAG_SAFE_STATE 0x1u   /* the rig holds the safe command: this session's commands are ignored */
#define PL_FLAG_DRIVER_FAULT 0x2u /* the rig's driver failed; values are the last ones it had */

/* REJECT and BYE reasons */
typedef enum {
    PL_REASON_NONE = 0,
    PL_REASON_VERSION = 1,      /* protocol version not served */
    PL_REASON_CONTRACT = 2,     /* contract hash or channel counts differ */
    PL_REASON_TIMING = 3,       /* period or step not served */
    PL_REASON_SAFE_COMMAND = 4, /* safe command outside the rig's command range */
    PL_REASON_BUSY = 5,         /* another session is live */
    PL_REASON_DRIVER = 6,       /* the rig's driver failed */
    PL_REASON_WATCHDOG = 7,     /* no command for the watchdog's periods: safe command applied */
    PL_REASON_SHUTDOWN = 8,     /* the server stops */
    PL_REASON_CLIENT = 9        /* the adapter ends the session (terminate) */
} PlReason;

typedef struct {
    uint8_t type;          /* PlFrameType */
    uint32_t session;      /* 0 in HELLO and REJECT */
    uint32_t sequence;     /* COMMAND: step index; MEASUREMENT: the rig's reply counter; else 0 */
    uint64_t timestamp_ns; /* sender's monotonic clock when sent */
} PlHeader;

typedef struct {
    uint32_t nonce;         /* chosen by the adapter, echoed in WELCOME / REJECT */
    uint32_t contract_hash; /* pl_contract_hash of the channel names */
    uint64_t period_ns;     /* the communication step: the adapter sends one command per period */
    uint8_t n_command, n_measure;
    double safe_command[PL_MAX_CHANNELS]; /* n_command values the rig applies when the session ends or stalls */
} PlHello;

typedef struct {
    uint32_t nonce;
    uint32_t contract_hash;
    uint64_t hello_timestamp_ns; /* the HELLO's header timestamp (adapter clock) */
    uint64_t receive_ns;         /* rig clock when the HELLO arrived */
    uint16_t watchdog_periods;   /* the rig applies the safe command after this many periods without a command */
    uint16_t flags;              /* PL_RIG_* */
    char rig_name[PL_NAME_SIZE + 1]; /* NUL-terminated after decoding */
} PlWelcome;

#define PL_RIG_EMULATED 0x1u /* a model, not hardware, answers (the FMU driver) */

typedef struct {
    uint32_t nonce;  /* REJECT: the HELLO's nonce; BYE: 0 */
    uint16_t reason; /* PlReason */
    char text[PL_TEXT_SIZE + 1];
} PlNotice; /* REJECT and BYE */

typedef struct {
    uint8_t n;
    double values[PL_MAX_CHANNELS];
} PlCommand;

#define PL_SEQ_INITIAL 0xFFFFFFFFu /* command_sequence of the session's first MEASUREMENT: before command 0 */

typedef struct {
    uint32_t command_sequence;     /* the command this sample follows (PL_SEQ_INITIAL: none yet) */
    uint32_t flags;                /* PL_FLAG_* */
    uint64_t command_timestamp_ns; /* that command's header timestamp (adapter clock) */
    uint64_t receive_ns;           /* rig clock when that command arrived */
    uint64_t sample_ns;            /* rig clock when the channels were sampled */
    uint32_t valid;                /* bit i: channel i holds a sample (0: sensor dropout, value NaN) */
    uint32_t commands_lost;        /* command sequence numbers the rig never saw, this session */
    uint32_t rejected;             /* frames the rig dropped (checksum, format, foreign session), since it started */
    uint8_t n;
    double values[PL_MAX_CHANNELS];
} PlMeasurement;

typedef struct {
    PlHeader header;
    union {
        PlHello hello;
        PlWelcome welcome;
        PlNotice notice;
        PlCommand command;
        PlMeasurement measurement;
    } body;
} PlFrame;

/* Decoding results */
typedef enum {
    PL_OK = 0,
    PL_ERR_SHORT = -1,    /* shorter than header + CRC */
    PL_ERR_MAGIC = -2,    /* not "PLRG" */
    PL_ERR_VERSION = -3,  /* another protocol version */
    PL_ERR_LENGTH = -4,   /* length field differs from the datagram size or from the type's layout */
    PL_ERR_CHECKSUM = -5, /* CRC-32C mismatch */
    PL_ERR_TYPE = -6,     /* unknown frame type */
    PL_ERR_CHANNELS = -7, /* channel count above PL_MAX_CHANNELS */
    PL_ERR_BUFFER = -8    /* encoding: the buffer is too small */
} PlResult;

/* CRC-32C (Castagnoli): reflected polynomial 0x82F63B78, initial value and final XOR 0xFFFFFFFF.
 * pl_crc32c("123456789", 9) == 0xE3069283. */
uint32_t pl_crc32c(const void *data, size_t size);

/* The contract hash both sides compare in the handshake: CRC-32C of "c:<name>\n" for each command channel, then
 * "m:<name>\n" for each measurement channel, in order. */
uint32_t pl_contract_hash(const char *const *command, size_t n_command, const char *const *measure, size_t n_measure);

/* Frame size of a type with n channels (HELLO: n_command; COMMAND, MEASUREMENT: n); 0 for an unknown type. */
size_t pl_frame_size(uint8_t type, size_t n);

/* Encode into buf (at least pl_frame_size bytes); returns the frame length, or PL_ERR_BUFFER / PL_ERR_CHANNELS /
 * PL_ERR_TYPE (negative). The header's type selects the body. */
int pl_encode(uint8_t *buf, size_t size, const PlFrame *frame);

/* Decode and check one datagram; PL_OK or a negative PlResult. */
int pl_decode(const uint8_t *buf, size_t size, PlFrame *frame);

const char *pl_result_text(int result);
const char *pl_reason_text(int reason);

/* Sequence numbers wrap at 2^32 (49 days at 1 kHz): a is after b when (int32_t)(a - b) > 0. */
static inline int32_t pl_seq_diff(uint32_t a, uint32_t b) { return (int32_t)(a - b); }

#endif
