/*
 * nseca_link.h — the board's side of the nseca device link (docs/protocol.md).
 *
 * Portable C99 for the actuator's embedded controller: no heap, no stdio, fixed-size
 * buffers, little-endian byte packing by shifts (runs on big- and little-endian MCUs).
 *
 *   - nl_crc32, nl_cobs_encode, nl_cobs_decode      framing primitives
 *   - nl_encode_frame, nl_decoder_*                 frames: COBS(type payload crc32) 0x00
 *   - nl_pack_* / nl_unpack_*                       message payloads
 *   - nl_device_*                                   the board's protocol state machine:
 *       handshake, configuration, motor commands, the 20 ms watchdog, latched faults
 *       and the 1 kHz SAMPLE stream.
 *
 * The host's Python codec (nseca.link) is checked against this file byte for byte.
 */
#ifndef NSECA_LINK_H
#define NSECA_LINK_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define NL_PROTOCOL_MAJOR 1
#define NL_PROTOCOL_MINOR 1
/* MOTOR_COMMAND.sample_seq of a 1.0 host (the field is absent) */
#define NL_NO_SAMPLE_SEQ 0xFFFFFFFFu

#define NL_MAX_BODY 64                  /* type + payload + crc */
#define NL_MAX_PAYLOAD (NL_MAX_BODY - 5)
#define NL_MAX_ENCODED (NL_MAX_BODY + 1) /* one COBS overhead byte per 254 */
#define NL_MAX_FRAME (NL_MAX_ENCODED + 1) /* with the 0x00 delimiter */

/* message types (the high bit: device -> host) */
enum {
    NL_HELLO_REQUEST = 0x01,
    NL_CONFIG = 0x02,
    NL_MOTOR_COMMAND = 0x03,
    NL_HEARTBEAT = 0x04,
    NL_CLEAR_FAULT = 0x05,
    NL_HELLO = 0x81,
    NL_CONFIG_ACK = 0x82,
    NL_DEVICE_HEARTBEAT = 0x84,
    NL_SAMPLE = 0x85,
    NL_FAULT = 0x86
};

/* payload sizes of protocol 1.0 */
enum {
    NL_HELLO_REQUEST_SIZE = 2,
    NL_HELLO_SIZE = 30,
    NL_CONFIG_SIZE = 12,
    NL_CONFIG_ACK_SIZE = 9,
    NL_MOTOR_COMMAND_SIZE = 13,
    NL_MOTOR_COMMAND_SIZE_1_0 = 9, /* a protocol 1.0 MOTOR_COMMAND: no sample_seq */
    NL_HEARTBEAT_SIZE = 4,
    NL_CLEAR_FAULT_SIZE = 1,
    NL_SAMPLE_SIZE = 34,
    NL_SAMPLE_SIZE_1_0 = 30, /* a protocol 1.0 SAMPLE: no end_m */
    NL_FAULT_SIZE = 9
};

/* FAULT.code */
enum {
    NL_FAULT_NONE = 0,
    NL_FAULT_WATCHDOG = 1,
    NL_FAULT_SPRING_SENSOR_STUCK = 2,
    NL_FAULT_SPRING_SENSOR_UNPLUGGED = 3,
    NL_FAULT_MOTOR_SEIZED = 4,
    NL_FAULT_OVER_CURRENT = 5,
    NL_FAULT_BAD_FRAMES = 6
};

/* SAMPLE.status bits */
enum {
    NL_STATUS_MOTOR_ENABLED = 1u << 0,
    NL_STATUS_SPRING_VALID = 1u << 1,
    NL_STATUS_TENSION_VALID = 1u << 2,
    NL_STATUS_FAULT_LATCHED = 1u << 3,
    NL_STATUS_CONFIGURED = 1u << 4,
    NL_STATUS_END_VALID = 1u << 5 /* protocol 1.1 */
};

/* ---- framing ---------------------------------------------------------------------- */

/* CRC-32/ISO-HDLC (zlib's crc32): poly 0x04C11DB7 reflected, init and xorout 0xFFFFFFFF. */
uint32_t nl_crc32(const uint8_t *data, size_t n);

/* COBS-encode n bytes into out (room for n + n/254 + 1 bytes); returns the length. */
size_t nl_cobs_encode(const uint8_t *in, size_t n, uint8_t *out);

/* Decode n COBS bytes (no delimiter) into out (capacity cap); returns the length, or -1
 * for a zero byte or a run past the end, -2 when the result would pass cap. */
int nl_cobs_decode(const uint8_t *in, size_t n, uint8_t *out, size_t cap);

/* The frame COBS(type payload crc32) 0x00 of one message into out (capacity cap); returns
 * its length, 0 when the payload is too long or out too small. */
size_t nl_encode_frame(uint8_t type, const uint8_t *payload, size_t n, uint8_t *out,
                       size_t cap);

/* A frame accepted by the decoder: its type and payload. */
typedef struct {
    uint8_t type;
    uint8_t len;
    uint8_t payload[NL_MAX_PAYLOAD];
} nl_frame_t;

/* The streaming decoder: bytes in, valid frames out; bad frames are counted. */
typedef struct {
    uint8_t buf[NL_MAX_ENCODED];
    size_t len;
    int overflow;
    uint32_t frames, cobs_errors, crc_errors, short_frames, overflows;
} nl_decoder_t;

void nl_decoder_init(nl_decoder_t *d);

/* Push one byte; returns 1 when it completed a valid frame (written to *out), else 0. */
int nl_decoder_push(nl_decoder_t *d, uint8_t byte, nl_frame_t *out);

/* ---- payloads --------------------------------------------------------------------- */

typedef struct {
    uint8_t major, minor;
    uint32_t firmware_id, encoder_cpr;
    uint16_t sample_rate_hz, watchdog_ms;
    char name[16]; /* NUL-padded, not necessarily NUL-terminated */
} nl_hello_t;

typedef struct {
    uint8_t profile_hash[8];
    float current_limit_a;
} nl_config_t;

typedef struct {
    uint32_t seq;
    uint8_t mode; /* 0 release, 1 current */
    float current_a;
    uint32_t sample_seq; /* 1.1: the SAMPLE.seq it answers; NL_NO_SAMPLE_SEQ: not given */
} nl_motor_command_t;

typedef struct {
    uint32_t seq, time_us;
    float spring_m;
    int32_t encoder;
    float current_a, tension_n;
    uint32_t command_seq;
    uint16_t status;
    float end_m; /* protocol 1.1: the cable end's position (load-side sensor); NaN: none */
} nl_sample_t;

typedef struct {
    uint32_t time_us;
    uint8_t code;
    uint32_t detail;
} nl_fault_t;

size_t nl_pack_hello(const nl_hello_t *m, uint8_t *p);
size_t nl_pack_config_ack(const uint8_t hash[8], uint8_t status, uint8_t *p);
size_t nl_pack_sample(const nl_sample_t *m, uint8_t *p);
size_t nl_pack_fault(const nl_fault_t *m, uint8_t *p);
size_t nl_pack_heartbeat(uint32_t time_us, uint8_t *p);
size_t nl_pack_motor_command(const nl_motor_command_t *m, uint8_t *p);
size_t nl_pack_config(const nl_config_t *m, uint8_t *p);

/* Unpack: return 0 on success, -1 when the payload is shorter than the layout (a longer
 * one is accepted: a newer minor version's extra fields are ignored). A SAMPLE or a
 * MOTOR_COMMAND at least as long as protocol 1.0's (30, 9 bytes) is accepted, the
 * fields 1.1 appended absent (end_m NaN, sample_seq NL_NO_SAMPLE_SEQ). */
int nl_unpack_sample(const uint8_t *p, size_t n, nl_sample_t *m);
int nl_unpack_motor_command(const uint8_t *p, size_t n, nl_motor_command_t *m);
int nl_unpack_config(const uint8_t *p, size_t n, nl_config_t *m);
int nl_unpack_hello(const uint8_t *p, size_t n, nl_hello_t *m);
int nl_unpack_fault(const uint8_t *p, size_t n, nl_fault_t *m);

/* ---- the board's state machine ---------------------------------------------------- *
 *
 * Call nl_device_receive and nl_device_tick from one context (the main loop), or guard
 * them with one critical section: they share the motor state and the watchdog's time.
 * The board's own drivers add the checks this file cannot make — a stuck ADC, a seized
 * rotor (nseca emulate's emulated board shows two: docs/emulator.md) — and report them
 * through nl_device_fault. float must be IEEE 754 binary32 (the payloads' f32).
 * CONFIG's profile hash is stored and echoed: a firmware that knows the hash of its own
 * parts compares it before acknowledging. */

typedef struct {
    /* identity, set by nl_device_init */
    nl_hello_t hello;
    float hardware_current_limit_a; /* the driver's own limit; CONFIG may only lower it */
    /* link */
    nl_decoder_t rx;
    uint32_t unknown_types, malformed;
    uint32_t hello_requests; /* HELLO_REQUESTs received: a host (re)connected */
    uint32_t bad_frames_seen; /* rx errors already reported in a BAD_FRAMES fault */
    /* configuration */
    int configured;
    uint8_t profile_hash[8];
    float current_limit_a;
    /* motor */
    int motor_enabled;
    float current_a;
    uint32_t command_seq;
    uint32_t command_sample_seq; /* the SAMPLE the last command answers (1.1) */
    uint32_t last_command_us;
    /* faults */
    uint8_t fault; /* latched fault code, 0 none */
    uint32_t sample_seq;
} nl_device_t;

void nl_device_init(nl_device_t *dev, const nl_hello_t *hello, float hardware_limit_a);

/* Feed received bytes at device time now_us; replies (HELLO, CONFIG_ACK, HEARTBEAT) are
 * framed into tx (capacity cap). Returns the number of tx bytes written. */
size_t nl_device_receive(nl_device_t *dev, const uint8_t *bytes, size_t n,
                         uint32_t now_us, uint8_t *tx, size_t cap);

/* Latch a fault (releases the motor) and frame its FAULT message into tx; returns the tx
 * bytes written (0 when a fault is already latched: the first one is kept). */
size_t nl_device_fault(nl_device_t *dev, uint8_t code, uint32_t detail, uint32_t now_us,
                       uint8_t *tx, size_t cap);

/* The sensor readings of one sample period, as the board's drivers give them. */
typedef struct {
    float spring_m;   /* NaN: no valid reading (sensor unplugged) */
    int32_t encoder;
    float current_a;
    float tension_n;  /* NaN: absent */
    float end_m;      /* the cable end's position [m] (the rig's load-side sensor). Set it
                       * to NAN when the rig has none: 0 is a valid position (status bit 5
                       * is set for any non-NaN value) */
} nl_sensors_t;

/* One sample period at now_us: the watchdog, the sensor checks (an unplugged spring
 * sensor, over-current), then the SAMPLE frame; FAULT frames before it when a fault
 * latched. Returns the tx bytes written. */
size_t nl_device_tick(nl_device_t *dev, uint32_t now_us, const nl_sensors_t *s,
                      uint8_t *tx, size_t cap);

/* The current the motor driver must apply now (0 when released). */
float nl_device_motor_current(const nl_device_t *dev);

/* The SAMPLE.status bits of the device's present state (sensor bits left 0) and its
 * latched fault code (0 none). */
uint16_t nl_device_status(const nl_device_t *dev);
uint8_t nl_device_fault_code(const nl_device_t *dev);
/* The seq of the last MOTOR_COMMAND received, and the SAMPLE.seq it answers
 * (NL_NO_SAMPLE_SEQ: a 1.0 host's). */
uint32_t nl_device_command_seq(const nl_device_t *dev);
uint32_t nl_device_command_sample_seq(const nl_device_t *dev);
/* HELLO_REQUESTs received so far (a host that (re)connects sends one). */
uint32_t nl_device_hello_requests(const nl_device_t *dev);

/* For bindings that treat the structs as opaque (the host's ctypes tests). */
size_t nl_device_sizeof(void);
size_t nl_decoder_sizeof(void);
/* The decoder's counters: frames, cobs_errors, crc_errors, short_frames, overflows. */
void nl_decoder_stats(const nl_decoder_t *d, uint32_t out[5]);
/* The device's receiver counters: its decoder's five (as nl_decoder_stats), then the
 * frames of an unknown type and the malformed (short) payloads it dropped. */
void nl_device_rx_stats(const nl_device_t *dev, uint32_t out[7]);

#ifdef __cplusplus
}
#endif
#endif /* NSECA_LINK_H */
