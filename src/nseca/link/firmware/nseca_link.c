/*
 * nseca_link.c — the board's side of the nseca device link (docs/protocol.md).
 * See nseca_link.h for the interface. Portable C99, no heap, no stdio.
 */
#include "nseca_link.h"

#include <string.h>

/* Consecutive bad frames (CRC or COBS errors, overflows) that latch fault BAD_FRAMES. */
#define NL_BAD_FRAME_BURST 10u
/* Over-current: a measured |current| beyond this factor of the limit, plus a margin for
 * the current sensor's noise. */
#define NL_OVER_CURRENT_FACTOR 1.25f
#define NL_OVER_CURRENT_MARGIN_A 0.1f

/* ---- little-endian packing -------------------------------------------------------- */

static void put_u16(uint8_t *p, uint16_t v) {
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
}

static void put_u32(uint8_t *p, uint32_t v) {
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
    p[2] = (uint8_t)(v >> 16);
    p[3] = (uint8_t)(v >> 24);
}

static void put_f32(uint8_t *p, float f) {
    uint32_t v;
    memcpy(&v, &f, sizeof v);
    put_u32(p, v);
}

static uint16_t get_u16(const uint8_t *p) {
    return (uint16_t)(p[0] | ((uint16_t)p[1] << 8));
}

static uint32_t get_u32(const uint8_t *p) {
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) |
           ((uint32_t)p[3] << 24);
}

static float get_f32(const uint8_t *p) {
    uint32_t v = get_u32(p);
    float f;
    memcpy(&f, &v, sizeof f);
    return f;
}

/* ---- framing ---------------------------------------------------------------------- */

uint32_t nl_crc32(const uint8_t *data, size_t n) {
    uint32_t crc = 0xFFFFFFFFu;
    size_t i;
    int k;
    for (i = 0; i < n; ++i) {
        crc ^= data[i];
        for (k = 0; k < 8; ++k) {
            crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
        }
    }
    return crc ^ 0xFFFFFFFFu;
}

size_t nl_cobs_encode(const uint8_t *in, size_t n, uint8_t *out) {
    size_t code_at = 0, o = 1, i;
    uint8_t code = 1;
    for (i = 0; i < n; ++i) {
        if (in[i] == 0) {
            out[code_at] = code;
            code_at = o++;
            code = 1;
        } else {
            out[o++] = in[i];
            if (++code == 0xFF) {
                out[code_at] = code;
                code_at = o++;
                code = 1;
                if (i + 1 == n) { /* a full run at the very end: no empty run after it */
                    return o - 1;
                }
            }
        }
    }
    out[code_at] = code;
    return o;
}

int nl_cobs_decode(const uint8_t *in, size_t n, uint8_t *out, size_t cap) {
    size_t i = 0, o = 0, j;
    while (i < n) {
        uint8_t code = in[i];
        if (code == 0 || i + code > n) {
            return -1;
        }
        for (j = i + 1; j < i + code; ++j) {
            if (in[j] == 0) {
                return -1;
            }
            if (o >= cap) {
                return -2;
            }
            out[o++] = in[j];
        }
        i += code;
        if (code != 0xFF && i < n) {
            if (o >= cap) {
                return -2;
            }
            out[o++] = 0;
        }
    }
    return (int)o;
}

size_t nl_encode_frame(uint8_t type, const uint8_t *payload, size_t n, uint8_t *out,
                       size_t cap) {
    uint8_t body[NL_MAX_BODY];
    size_t len;
    if (n > NL_MAX_PAYLOAD || cap < NL_MAX_FRAME) {
        return 0;
    }
    body[0] = type;
    if (n) {
        memcpy(body + 1, payload, n);
    }
    put_u32(body + 1 + n, nl_crc32(body, 1 + n));
    len = nl_cobs_encode(body, n + 5, out);
    out[len] = 0;
    return len + 1;
}

void nl_decoder_init(nl_decoder_t *d) {
    memset(d, 0, sizeof *d);
}

static int decoder_finish(nl_decoder_t *d, nl_frame_t *out) {
    uint8_t body[NL_MAX_BODY];
    int n;
    size_t len = d->len;
    int overflow = d->overflow;
    d->len = 0;
    d->overflow = 0;
    if (overflow) {
        d->overflows++;
        return 0;
    }
    if (len == 0) {
        return 0;
    }
    n = nl_cobs_decode(d->buf, len, body, sizeof body);
    if (n < 0) {
        d->cobs_errors++;
        return 0;
    }
    if (n < 5) {
        d->short_frames++;
        return 0;
    }
    if (nl_crc32(body, (size_t)n - 4) != get_u32(body + n - 4)) {
        d->crc_errors++;
        return 0;
    }
    d->frames++;
    out->type = body[0];
    out->len = (uint8_t)(n - 5);
    memcpy(out->payload, body + 1, (size_t)n - 5);
    return 1;
}

int nl_decoder_push(nl_decoder_t *d, uint8_t byte, nl_frame_t *out) {
    if (byte == 0) {
        return decoder_finish(d, out);
    }
    if (d->overflow) {
        return 0;
    }
    if (d->len >= sizeof d->buf) {
        d->overflow = 1;
        d->len = 0;
        return 0;
    }
    d->buf[d->len++] = byte;
    return 0;
}

/* ---- payloads --------------------------------------------------------------------- */

size_t nl_pack_hello(const nl_hello_t *m, uint8_t *p) {
    p[0] = m->major;
    p[1] = m->minor;
    put_u32(p + 2, m->firmware_id);
    put_u32(p + 6, m->encoder_cpr);
    put_u16(p + 10, m->sample_rate_hz);
    put_u16(p + 12, m->watchdog_ms);
    memcpy(p + 14, m->name, 16);
    return NL_HELLO_SIZE;
}

size_t nl_pack_config_ack(const uint8_t hash[8], uint8_t status, uint8_t *p) {
    memcpy(p, hash, 8);
    p[8] = status;
    return NL_CONFIG_ACK_SIZE;
}

size_t nl_pack_sample(const nl_sample_t *m, uint8_t *p) {
    put_u32(p, m->seq);
    put_u32(p + 4, m->time_us);
    put_f32(p + 8, m->spring_m);
    put_u32(p + 12, (uint32_t)m->encoder);
    put_f32(p + 16, m->current_a);
    put_f32(p + 20, m->tension_n);
    put_u32(p + 24, m->command_seq);
    put_u16(p + 28, m->status);
    put_f32(p + 30, m->end_m);
    return NL_SAMPLE_SIZE;
}

size_t nl_pack_fault(const nl_fault_t *m, uint8_t *p) {
    put_u32(p, m->time_us);
    p[4] = m->code;
    put_u32(p + 5, m->detail);
    return NL_FAULT_SIZE;
}

size_t nl_pack_heartbeat(uint32_t time_us, uint8_t *p) {
    put_u32(p, time_us);
    return NL_HEARTBEAT_SIZE;
}

size_t nl_pack_motor_command(const nl_motor_command_t *m, uint8_t *p) {
    put_u32(p, m->seq);
    p[4] = m->mode;
    put_f32(p + 5, m->current_a);
    put_u32(p + 9, m->sample_seq);
    return NL_MOTOR_COMMAND_SIZE;
}

size_t nl_pack_config(const nl_config_t *m, uint8_t *p) {
    memcpy(p, m->profile_hash, 8);
    put_f32(p + 8, m->current_limit_a);
    return NL_CONFIG_SIZE;
}

int nl_unpack_sample(const uint8_t *p, size_t n, nl_sample_t *m) {
    if (n < NL_SAMPLE_SIZE_1_0) {
        return -1;
    }
    m->seq = get_u32(p);
    m->time_us = get_u32(p + 4);
    m->spring_m = get_f32(p + 8);
    m->encoder = (int32_t)get_u32(p + 12);
    m->current_a = get_f32(p + 16);
    m->tension_n = get_f32(p + 20);
    m->command_seq = get_u32(p + 24);
    m->status = get_u16(p + 28);
    if (n >= NL_SAMPLE_SIZE) {
        m->end_m = get_f32(p + 30);
    } else { /* protocol 1.0: no end position */
        uint32_t nan_bits = 0x7FC00000u;
        memcpy(&m->end_m, &nan_bits, 4);
    }
    return 0;
}

int nl_unpack_motor_command(const uint8_t *p, size_t n, nl_motor_command_t *m) {
    if (n < NL_MOTOR_COMMAND_SIZE_1_0) {
        return -1;
    }
    m->seq = get_u32(p);
    m->mode = p[4];
    m->current_a = get_f32(p + 5);
    m->sample_seq = n >= NL_MOTOR_COMMAND_SIZE ? get_u32(p + 9) : NL_NO_SAMPLE_SEQ;
    return 0;
}

int nl_unpack_config(const uint8_t *p, size_t n, nl_config_t *m) {
    if (n < NL_CONFIG_SIZE) {
        return -1;
    }
    memcpy(m->profile_hash, p, 8);
    m->current_limit_a = get_f32(p + 8);
    return 0;
}

int nl_unpack_hello(const uint8_t *p, size_t n, nl_hello_t *m) {
    if (n < NL_HELLO_SIZE) {
        return -1;
    }
    m->major = p[0];
    m->minor = p[1];
    m->firmware_id = get_u32(p + 2);
    m->encoder_cpr = get_u32(p + 6);
    m->sample_rate_hz = get_u16(p + 10);
    m->watchdog_ms = get_u16(p + 12);
    memcpy(m->name, p + 14, 16);
    return 0;
}

int nl_unpack_fault(const uint8_t *p, size_t n, nl_fault_t *m) {
    if (n < NL_FAULT_SIZE) {
        return -1;
    }
    m->time_us = get_u32(p);
    m->code = p[4];
    m->detail = get_u32(p + 5);
    return 0;
}

/* ---- the board's state machine ---------------------------------------------------- */

void nl_device_init(nl_device_t *dev, const nl_hello_t *hello, float hardware_limit_a) {
    memset(dev, 0, sizeof *dev);
    dev->command_sample_seq = NL_NO_SAMPLE_SEQ;
    dev->hello = *hello;
    dev->hardware_current_limit_a = hardware_limit_a;
    dev->current_limit_a = hardware_limit_a;
    nl_decoder_init(&dev->rx);
}

static size_t emit(uint8_t type, const uint8_t *payload, size_t n, uint8_t *tx,
                   size_t cap, size_t used) {
    if (cap < used || cap - used < NL_MAX_FRAME) {
        return 0; /* no room: the reply is dropped, never half-written */
    }
    return nl_encode_frame(type, payload, n, tx + used, cap - used);
}

static void release(nl_device_t *dev) {
    dev->motor_enabled = 0;
    dev->current_a = 0.0f;
}

size_t nl_device_fault(nl_device_t *dev, uint8_t code, uint32_t detail, uint32_t now_us,
                       uint8_t *tx, size_t cap) {
    nl_fault_t f;
    uint8_t p[NL_FAULT_SIZE];
    release(dev);
    if (dev->fault != NL_FAULT_NONE) {
        return 0;
    }
    dev->fault = code;
    f.time_us = now_us;
    f.code = code;
    f.detail = detail;
    return emit(NL_FAULT, p, nl_pack_fault(&f, p), tx, cap, 0);
}

static float clampf(float v, float lim) {
    if (v != v) { /* NaN commands nothing */
        return 0.0f;
    }
    return v > lim ? lim : (v < -lim ? -lim : v);
}

static size_t handle(nl_device_t *dev, const nl_frame_t *fr, uint32_t now_us, uint8_t *tx,
                     size_t cap, size_t used) {
    uint8_t p[NL_MAX_PAYLOAD];
    switch (fr->type) {
    case NL_HELLO_REQUEST:
        if (fr->len < NL_HELLO_REQUEST_SIZE) {
            dev->malformed++;
            return 0;
        }
        dev->hello_requests++;
        return emit(NL_HELLO, p, nl_pack_hello(&dev->hello, p), tx, cap, used);
    case NL_CONFIG: {
        nl_config_t c;
        uint8_t status;
        if (nl_unpack_config(fr->payload, fr->len, &c) != 0) {
            dev->malformed++;
            return 0;
        }
        status = (c.current_limit_a > 0.0f &&
                  c.current_limit_a <= dev->hardware_current_limit_a) ? 0 : 1;
        if (status == 0) {
            memcpy(dev->profile_hash, c.profile_hash, 8);
            dev->current_limit_a = c.current_limit_a;
            dev->configured = 1;
        }
        return emit(NL_CONFIG_ACK, p, nl_pack_config_ack(c.profile_hash, status, p), tx,
                    cap, used);
    }
    case NL_MOTOR_COMMAND: {
        nl_motor_command_t m;
        if (nl_unpack_motor_command(fr->payload, fr->len, &m) != 0) {
            dev->malformed++;
            return 0;
        }
        dev->command_seq = m.seq;
        dev->command_sample_seq = m.sample_seq;
        dev->last_command_us = now_us;
        if (m.mode == 1 && dev->configured && dev->fault == NL_FAULT_NONE) {
            dev->motor_enabled = 1;
            dev->current_a = clampf(m.current_a, dev->current_limit_a);
        } else {
            release(dev);
        }
        return 0;
    }
    case NL_HEARTBEAT:
        return emit(NL_DEVICE_HEARTBEAT, p, nl_pack_heartbeat(now_us, p), tx, cap, used);
    case NL_CLEAR_FAULT:
        if (fr->len < NL_CLEAR_FAULT_SIZE) {
            dev->malformed++;
            return 0;
        }
        if (fr->payload[0] == dev->fault) {
            dev->fault = NL_FAULT_NONE;
        }
        return 0;
    default:
        dev->unknown_types++;
        return 0;
    }
}

static uint32_t rx_errors(const nl_decoder_t *d) {
    return d->cobs_errors + d->crc_errors + d->short_frames + d->overflows;
}

size_t nl_device_receive(nl_device_t *dev, const uint8_t *bytes, size_t n,
                         uint32_t now_us, uint8_t *tx, size_t cap) {
    size_t i, used = 0;
    nl_frame_t fr;
    for (i = 0; i < n; ++i) {
        if (nl_decoder_push(&dev->rx, bytes[i], &fr)) {
            dev->bad_frames_seen = rx_errors(&dev->rx);
            used += handle(dev, &fr, now_us, tx, cap, used);
        } else if (rx_errors(&dev->rx) - dev->bad_frames_seen >= NL_BAD_FRAME_BURST) {
            uint32_t burst = rx_errors(&dev->rx) - dev->bad_frames_seen;
            dev->bad_frames_seen = rx_errors(&dev->rx);
            if (cap >= used) {
                used += nl_device_fault(dev, NL_FAULT_BAD_FRAMES, burst, now_us, tx + used,
                                        cap - used);
            }
        }
    }
    return used;
}

size_t nl_device_tick(nl_device_t *dev, uint32_t now_us, const nl_sensors_t *s,
                      uint8_t *tx, size_t cap) {
    size_t used = 0;
    uint8_t p[NL_SAMPLE_SIZE];
    nl_sample_t m;
    /* modular and signed: survives the u32 wrap, and a command stamped after this tick
     * began (a receive in an interrupt) reads as "just now", not as 71 minutes ago */
    int32_t since = (int32_t)(now_us - dev->last_command_us);
    float limit = NL_OVER_CURRENT_FACTOR * dev->current_limit_a + NL_OVER_CURRENT_MARGIN_A;
    if (dev->motor_enabled && since >= (int32_t)dev->hello.watchdog_ms * 1000) {
        used += nl_device_fault(dev, NL_FAULT_WATCHDOG, (uint32_t)since, now_us, tx + used,
                                cap - used);
    }
    if (dev->motor_enabled && s->spring_m != s->spring_m) {
        used += nl_device_fault(dev, NL_FAULT_SPRING_SENSOR_UNPLUGGED, 0, now_us, tx + used,
                                cap - used);
    }
    if (s->current_a > limit || s->current_a < -limit) {
        float ma = 1000.0f * (s->current_a < 0 ? -s->current_a : s->current_a);
        if (!(ma < 4.0e9f)) { /* inf (an ADC glitch): the detail saturates, no UB */
            ma = 4.0e9f;
        }
        used += nl_device_fault(dev, NL_FAULT_OVER_CURRENT, (uint32_t)ma, now_us,
                                tx + used, cap - used);
    }
    m.seq = dev->sample_seq++;
    m.time_us = now_us;
    m.spring_m = s->spring_m;
    m.encoder = s->encoder;
    m.current_a = s->current_a;
    m.tension_n = s->tension_n;
    m.end_m = s->end_m;
    m.command_seq = dev->command_seq;
    m.status = (uint16_t)(nl_device_status(dev) |
                          (s->spring_m == s->spring_m ? NL_STATUS_SPRING_VALID : 0) |
                          (s->tension_n == s->tension_n ? NL_STATUS_TENSION_VALID : 0) |
                          (s->end_m == s->end_m ? NL_STATUS_END_VALID : 0));
    used += emit(NL_SAMPLE, p, nl_pack_sample(&m, p), tx, cap, used);
    return used;
}

float nl_device_motor_current(const nl_device_t *dev) {
    return dev->motor_enabled ? dev->current_a : 0.0f;
}

uint16_t nl_device_status(const nl_device_t *dev) {
    return (uint16_t)((dev->motor_enabled ? NL_STATUS_MOTOR_ENABLED : 0) |
                      (dev->fault ? NL_STATUS_FAULT_LATCHED : 0) |
                      (dev->configured ? NL_STATUS_CONFIGURED : 0));
}

uint8_t nl_device_fault_code(const nl_device_t *dev) {
    return dev->fault;
}

uint32_t nl_device_command_seq(const nl_device_t *dev) {
    return dev->command_seq;
}

uint32_t nl_device_command_sample_seq(const nl_device_t *dev) {
    return dev->command_sample_seq;
}

uint32_t nl_device_hello_requests(const nl_device_t *dev) {
    return dev->hello_requests;
}

size_t nl_device_sizeof(void) {
    return sizeof(nl_device_t);
}

size_t nl_decoder_sizeof(void) {
    return sizeof(nl_decoder_t);
}

void nl_decoder_stats(const nl_decoder_t *d, uint32_t out[5]) {
    out[0] = d->frames;
    out[1] = d->cobs_errors;
    out[2] = d->crc_errors;
    out[3] = d->short_frames;
    out[4] = d->overflows;
}

void nl_device_rx_stats(const nl_device_t *dev, uint32_t out[7]) {
    nl_decoder_stats(&dev->rx, out);
    out[5] = dev->unknown_types;
    out[6] = dev->malformed;
}
