/* Wallbot link protocol; see link.h and docs/link-protocol.md. */
#include "link.h"

#include <math.h>
#include <string.h>

#include "crc32.h"
#include "link_mac.h"

/* ---- little-endian helpers ---------------------------------------------- */
static void put_u16(uint8_t *p, uint16_t v) { p[0] = (uint8_t)v; p[1] = (uint8_t)(v >> 8); }
static void put_u32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)v; p[1] = (uint8_t)(v >> 8); p[2] = (uint8_t)(v >> 16); p[3] = (uint8_t)(v >> 24);
}
static void put_u64(uint8_t *p, uint64_t v) { put_u32(p, (uint32_t)v); put_u32(p + 4, (uint32_t)(v >> 32)); }
static void put_f32(uint8_t *p, float v) { uint32_t u; memcpy(&u, &v, 4); put_u32(p, u); }
static uint16_t get_u16(const uint8_t *p) { return (uint16_t)(p[0] | (p[1] << 8)); }
static uint32_t get_u32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}
static uint64_t get_u64(const uint8_t *p) { return (uint64_t)get_u32(p) | ((uint64_t)get_u32(p + 4) << 32); }
static float get_f32(const uint8_t *p) { uint32_t u = get_u32(p); float v; memcpy(&v, &u, 4); return v; }

/* ---- message catalogue -------------------------------------------------- */
#define ACK_BYTES 10u
#define TELEMETRY_BYTES 118u
#define IMU_BYTES 31u
#define PING_BYTES 8u
#define PONG_BYTES 28u
#define CONFIG_GET_BYTES 2u
#define CONFIG_SET_BYTES 6u
#define SAFE_HOLD_BYTES 2u

static int type_known(uint8_t type) { return type >= LINK_MSG_FORCE_BATCH && type <= LINK_MSG_CLEAR_FAULTS; }

int link_type_is_command(uint8_t type)
{
    return type == LINK_MSG_FORCE_BATCH || type == LINK_MSG_CONFIG_GET || type == LINK_MSG_CONFIG_SET ||
           type == LINK_MSG_SAFE_HOLD || type == LINK_MSG_CLEAR_FAULTS;
}

int link_type_is_ordered(uint8_t type)
{
    return type == LINK_MSG_FORCE_BATCH || type == LINK_MSG_CONFIG_SET || type == LINK_MSG_SAFE_HOLD ||
           type == LINK_MSG_CLEAR_FAULTS;
}

/* link_param_range: lib/link/src/link_params.c (generated from lib/link/params.toml). */

const char *link_reason_name(link_reason_t r)
{
    switch (r) {
    case LINK_OK: return "OK";
    case LINK_ERR_BAD_CRC: return "BAD_CRC";
    case LINK_ERR_BAD_COBS: return "BAD_COBS";
    case LINK_ERR_TOO_LONG: return "TOO_LONG";
    case LINK_ERR_BAD_VERSION: return "BAD_VERSION";
    case LINK_ERR_UNKNOWN_TYPE: return "UNKNOWN_TYPE";
    case LINK_ERR_BAD_LENGTH: return "BAD_LENGTH";
    case LINK_ERR_STALE_SEQUENCE: return "STALE_SEQUENCE";
    case LINK_ERR_BAD_MAC: return "BAD_MAC";
    case LINK_ERR_MAC_REQUIRED: return "MAC_REQUIRED";
    case LINK_ERR_NON_FINITE: return "NON_FINITE";
    case LINK_ERR_OUT_OF_RANGE: return "OUT_OF_RANGE";
    case LINK_ERR_BAD_PERIOD: return "BAD_PERIOD";
    case LINK_ERR_START_TICK_PAST: return "START_TICK_PAST";
    case LINK_ERR_BUFFER_BUSY: return "BUFFER_BUSY";
    case LINK_ERR_UNKNOWN_PARAM: return "UNKNOWN_PARAM";
    case LINK_ERR_BAD_FLAGS: return "BAD_FLAGS";
    case LINK_ERR_SAFE_HOLD_ACTIVE: return "SAFE_HOLD_ACTIVE";
    case LINK_ERR_BAD_SEGMENT: return "BAD_SEGMENT";
    case LINK_ERR_FAULT_LATCHED: return "FAULT_LATCHED";
    case LINK_ERR_STALE_BATCH_ID: return "STALE_BATCH_ID";
    case LINK_ERR_START_TICK_FAR: return "START_TICK_FAR";
    case LINK_ERR_FAULT_PERSISTS: return "FAULT_PERSISTS";
    case LINK_ERR_SEQUENCE_JUMP: return "SEQUENCE_JUMP";
    case LINK_PENDING: return "PENDING";
    }
    return "?";
}

static int reason_known(uint8_t r) { return r <= (uint8_t)LINK_REASON_LAST; }

/* ---- authentication and replay window ------------------------------------ */
link_reason_t link_auth_init(link_auth_t *auth, const uint8_t *key, size_t key_len, uint32_t session)
{
    memset(auth, 0, sizeof *auth);
    if (key == NULL || key_len < LINK_KEY_MIN_BYTES || key_len > LINK_KEY_MAX_BYTES) return LINK_ERR_OUT_OF_RANGE;
    memcpy(auth->key_block, key, key_len);
    auth->session = session;
    auth->has_key = 1;
    return LINK_OK;
}

void link_auth_set_session(link_auth_t *auth, uint32_t session) { auth->session = session; }

void link_replay_init(link_replay_t *w) { memset(w, 0, sizeof *w); }

link_reason_t link_replay_check(const link_replay_t *w, uint8_t type, uint32_t seq)
{
    uint32_t top = w->started ? w->top : 0u;
    if (seq > top && seq - top > LINK_SEQ_MAX_JUMP) return LINK_ERR_SEQUENCE_JUMP;
    if (link_type_is_ordered(type) && w->cmd_started && seq <= w->cmd_top) return LINK_ERR_STALE_SEQUENCE;
    if (!w->started || seq > w->top) return LINK_OK;
    if (seq == w->top) return LINK_ERR_STALE_SEQUENCE;
    uint32_t back = w->top - seq - 1u; /* 0 = just below top */
    if (back >= 32u) return LINK_ERR_STALE_SEQUENCE;
    return (w->seen & (1ul << back)) ? LINK_ERR_STALE_SEQUENCE : LINK_OK;
}

void link_replay_accept(link_replay_t *w, uint8_t type, uint32_t seq)
{
    if (link_type_is_ordered(type)) {
        w->cmd_started = 1;
        w->cmd_top = seq;
    }
    if (!w->started) {
        w->started = 1;
        w->top = seq;
        w->seen = 0;
    } else if (seq > w->top) {
        uint32_t shift = seq - w->top;
        /* the old top becomes bit shift-1 */
        w->seen = (shift >= 32u) ? 0u : ((w->seen << shift) | (1ul << (shift - 1u)));
        if (shift == 32u) w->seen = 1ul << 31;
        w->top = seq;
    } else {
        w->seen |= 1ul << (w->top - seq - 1u);
    }
}

void link_replay_raise(link_replay_t *w, uint32_t top)
{
    if (w->started && w->top >= top) return;
    w->started = 1;
    w->top = top;
    w->seen = 0xFFFFFFFFu; /* unknown which were seen: refuse them all */
    if (!w->cmd_started || w->cmd_top < top) {
        w->cmd_started = 1;
        w->cmd_top = top;
    }
}

uint32_t link_replay_top(const link_replay_t *w) { return w->started ? w->top : 0u; }

/* ---- receiving ------------------------------------------------------- */
static void decoder_restart(link_decoder_t *d)
{
    d->raw_len = 0;
    d->code = 0;
    d->remaining = 0;
    d->overflow = 0;
}

void link_decoder_init(link_decoder_t *d, const link_rx_config_t *cfg)
{
    memset(d, 0, sizeof *d); /* the frame buffer too: every byte defined */
    d->cfg = *cfg;
    link_replay_init(&d->replay);
    decoder_restart(d);
}

static void raw_append(link_decoder_t *d, uint8_t b)
{
    if (d->raw_len < LINK_MAX_RAW) d->raw[d->raw_len++] = b;
    else d->overflow = 1;
}

/* Validates the complete raw frame in d->raw (see link_decoder_feed). */
static link_reason_t frame_check(link_decoder_t *d, link_frame_t *out)
{
    const uint8_t *r = d->raw;
    size_t n = d->raw_len;
    if (n < LINK_HEADER_BYTES + LINK_CRC_BYTES) return LINK_ERR_BAD_LENGTH;
    if (crc32_ieee(r, n - LINK_CRC_BYTES) != get_u32(r + n - LINK_CRC_BYTES)) return LINK_ERR_BAD_CRC;
    out->type = r[1];
    out->flags = r[2];
    out->seq = get_u32(r + 3);
    if (r[0] != LINK_VERSION) return LINK_ERR_BAD_VERSION;
    if (r[2] & (uint8_t)~LINK_FLAGS_KNOWN) return LINK_ERR_BAD_FLAGS;
    uint16_t len = get_u16(r + 7);
    int tagged = (r[2] & LINK_FLAG_MAC) != 0;
    size_t body = LINK_HEADER_BYTES + (size_t)len;
    if (len > LINK_MAX_PAYLOAD || n != body + (tagged ? LINK_TAG_BYTES : 0u) + LINK_CRC_BYTES)
        return LINK_ERR_BAD_LENGTH;
    if (!type_known(r[1])) return LINK_ERR_UNKNOWN_TYPE;
    const link_auth_t *auth = d->cfg.auth;
    if (tagged) {
        uint8_t tag[LINK_TAG_BYTES];
        if (auth == NULL || !auth->has_key) return LINK_ERR_BAD_MAC;
        link_mac_compute(auth, r, body, tag);
        if (!link_mac_equal(tag, r + body)) return LINK_ERR_BAD_MAC;
    } else if (link_type_is_command(r[1]) && !d->cfg.allow_unauthenticated) {
        return LINK_ERR_MAC_REQUIRED;
    }
    /* Only authenticated frames are held to the sequence rules and move the window: an
     * untagged frame (a PING, an answer) can change nothing, so its number is not checked. */
    out->authenticated = (uint8_t)(tagged || d->cfg.allow_unauthenticated);
    if (out->authenticated) {
        link_reason_t seq_ok = link_replay_check(&d->replay, r[1], out->seq);
        if (seq_ok != LINK_OK) return seq_ok;
        link_replay_accept(&d->replay, r[1], out->seq);
    }
    out->len = len;
    memcpy(out->payload, r + LINK_HEADER_BYTES, len);
    return LINK_OK;
}

link_reason_t link_decoder_feed(link_decoder_t *d, uint8_t byte, link_frame_t *out)
{
    if (byte == 0u) {
        link_reason_t r;
        if (d->code == 0u) return LINK_PENDING; /* idle delimiters between frames */
        out->type = 0;
        out->flags = 0;
        out->authenticated = 0;
        out->seq = 0;
        out->len = 0;
        if (d->overflow) r = LINK_ERR_TOO_LONG;
        else if (d->remaining != 0u) r = LINK_ERR_BAD_COBS;
        else r = frame_check(d, out);
        decoder_restart(d);
        return r;
    }
    if (d->remaining == 0u) {
        /* a code byte: the block before it ended in an implied zero unless it was full */
        if (d->code != 0u && d->code != 0xFFu) raw_append(d, 0u);
        d->code = byte;
        d->remaining = (uint8_t)(byte - 1u);
    } else {
        raw_append(d, byte);
        d->remaining--;
    }
    return LINK_PENDING;
}

size_t link_decoder_feed_buf(link_decoder_t *d, const uint8_t *data, size_t n, link_frame_t *out,
                             link_reason_t *result)
{
    size_t i = 0;
    *result = LINK_PENDING;
    while (i < n) {
        if (d->remaining != 0u && data[i] != 0u) {
            /* the data bytes of the current COBS block, up to a 0x00 or the block's end */
            size_t max = n - i < d->remaining ? n - i : d->remaining;
            size_t room = LINK_MAX_RAW - d->raw_len;
            size_t k = 0;
            if (max > room) max = room; /* the byte path below then flags the overflow */
            for (; k < max && data[i + k] != 0u; k++) d->raw[d->raw_len + k] = data[i + k];
            if (k > 0u) {
                d->raw_len = (uint16_t)(d->raw_len + k);
                d->remaining = (uint8_t)(d->remaining - k);
                i += k;
                continue;
            }
        }
        *result = link_decoder_feed(d, data[i++], out);
        if (*result != LINK_PENDING) break;
    }
    return i;
}

/* ---- payload parsing --------------------------------------------------- */
static link_reason_t expect(const link_frame_t *f, uint8_t type, uint16_t len)
{
    if (f->type != type) return LINK_ERR_UNKNOWN_TYPE;
    return f->len == len ? LINK_OK : LINK_ERR_BAD_LENGTH;
}

static link_reason_t check_finite(const float *v, unsigned n)
{
    for (unsigned i = 0; i < n; i++)
        if (!isfinite(v[i])) return LINK_ERR_NON_FINITE;
    return LINK_OK;
}

/* One force set-point (N): finite and |F| <= max_force_n. */
static link_reason_t force_check(float f, float max_force_n)
{
    if (!isfinite(f)) return LINK_ERR_NON_FINITE;
    return fabsf(f) > max_force_n ? LINK_ERR_OUT_OF_RANGE : LINK_OK;
}

/* Force batch header fields, in the order the parser checks them. */
static link_reason_t batch_header_check(uint16_t period_ms, uint16_t n_points)
{
    if (n_points < 1u || n_points > LINK_BATCH_MAX_POINTS) return LINK_ERR_OUT_OF_RANGE;
    return period_ms == LINK_BATCH_PERIOD_MS ? LINK_OK : LINK_ERR_BAD_PERIOD;
}

link_reason_t link_parse_force_batch(const link_frame_t *f, float max_force_n, link_force_batch_t *out)
{
    const uint8_t *p = f->payload;
    const uint8_t *w = p + LINK_BATCH_HEADER_BYTES;
    if (f->type != LINK_MSG_FORCE_BATCH) return LINK_ERR_UNKNOWN_TYPE;
    if (f->len < LINK_BATCH_HEADER_BYTES) return LINK_ERR_BAD_LENGTH;
    uint16_t period = get_u16(p + 8);
    uint16_t n = get_u16(p + 10);
    unsigned count = (unsigned)n * LINK_MOTORS;
    if (n < 1u || n > LINK_BATCH_MAX_POINTS) return LINK_ERR_OUT_OF_RANGE;
    if (f->len != LINK_BATCH_HEADER_BYTES + 4u * count) return LINK_ERR_BAD_LENGTH;
    link_reason_t r = batch_header_check(period, n);
    /* check every value before writing any: *out changes only for a valid batch */
    for (unsigned i = 0; r == LINK_OK && i < count; i++) r = force_check(get_f32(w + 4u * i), max_force_n);
    if (r != LINK_OK) return r;
    out->batch_id = get_u32(p);
    out->start_tick = get_u32(p + 4);
    out->period_ms = period;
    out->n_points = n;
    float *force = &out->force_n[0][0];
    for (unsigned i = 0; i < count; i++) force[i] = get_f32(w + 4u * i);
    return LINK_OK;
}

link_reason_t link_parse_ack(const link_frame_t *f, link_ack_t *out)
{
    link_reason_t r = expect(f, LINK_MSG_ACK, ACK_BYTES);
    if (r != LINK_OK) return r;
    if (!reason_known(f->payload[1])) return LINK_ERR_OUT_OF_RANGE;
    out->acked_type = f->payload[0];
    out->reason = f->payload[1];
    out->acked_seq = get_u32(f->payload + 2);
    out->batch_id = get_u32(f->payload + 6);
    return LINK_OK;
}

static link_reason_t telemetry_check(const link_telemetry_t *t)
{
    link_reason_t r = check_finite(t->current_a, LINK_MOTORS);
    if (r == LINK_OK) r = check_finite(t->target_force_n, LINK_MOTORS);
    if (r == LINK_OK) r = check_finite(t->line_speed_m_s, LINK_MOTORS);
    if (r == LINK_OK) r = check_finite(t->paid_out_m, LINK_MOTORS);
    if (r != LINK_OK) return r;
    for (unsigned m = 0; m < LINK_MOTORS; m++)
        if (t->duty[m] > 254u || t->direction[m] < -1 || t->direction[m] > 1) return LINK_ERR_OUT_OF_RANGE;
    if (t->batch_index >= LINK_BATCH_MAX_POINTS && t->batch_index != 0xFFFFu) return LINK_ERR_OUT_OF_RANGE;
    if (t->state > LINK_STATE_LAST) return LINK_ERR_OUT_OF_RANGE;
    return LINK_OK;
}

link_reason_t link_parse_telemetry(const link_frame_t *f, link_telemetry_t *out)
{
    link_telemetry_t t;
    const uint8_t *p = f->payload;
    link_reason_t r = expect(f, LINK_MSG_TELEMETRY, TELEMETRY_BYTES);
    if (r != LINK_OK) return r;
    t.tick = get_u32(p);
    t.timestamp_us = get_u64(p + 4);
    for (unsigned m = 0; m < LINK_MOTORS; m++) {
        t.current_a[m] = get_f32(p + 12 + 4 * m);
        t.duty[m] = p[32 + m];
        t.direction[m] = (int8_t)p[37 + m];
        t.target_force_n[m] = get_f32(p + 42 + 4 * m);
    }
    t.batch_id = get_u32(p + 62);
    t.batch_index = get_u16(p + 66);
    t.underruns = get_u32(p + 68);
    t.state = p[72];
    t.fault_flags = get_u32(p + 73);
    t.link_flags = p[77];
    for (unsigned m = 0; m < LINK_MOTORS; m++) {
        t.line_speed_m_s[m] = get_f32(p + 78 + 4 * m);
        t.paid_out_m[m] = get_f32(p + 98 + 4 * m);
    }
    r = telemetry_check(&t);
    if (r == LINK_OK) *out = t;
    return r;
}

static link_reason_t imu_check(const link_imu_sample_t *s)
{
    link_reason_t r = check_finite(s->v, 3);
    if (r == LINK_OK) r = check_finite(&s->magnitude_g, 1);
    if (r != LINK_OK) return r;
    if (s->node_id == 0xFFu || s->kind > LINK_IMU_KIND_TILT) return LINK_ERR_OUT_OF_RANGE;
    if (s->magnitude_g < 0.0f || s->magnitude_g > 16.0f) return LINK_ERR_OUT_OF_RANGE;
    if (s->kind == LINK_IMU_KIND_WIRE_DIRECTION) {
        float norm = sqrtf(s->v[0] * s->v[0] + s->v[1] * s->v[1] + s->v[2] * s->v[2]);
        if (fabsf(norm - 1.0f) > 0.01f) return LINK_ERR_OUT_OF_RANGE;
    } else {
        for (unsigned i = 0; i < 3u; i++)
            if (fabsf(s->v[i]) > 3.14159265f) return LINK_ERR_OUT_OF_RANGE;
    }
    return LINK_OK;
}

link_reason_t link_parse_imu_sample(const link_frame_t *f, link_imu_sample_t *out)
{
    link_imu_sample_t s;
    const uint8_t *p = f->payload;
    link_reason_t r = expect(f, LINK_MSG_IMU_SAMPLE, IMU_BYTES);
    if (r != LINK_OK) return r;
    s.node_id = p[0];
    s.sample_seq = get_u32(p + 1);
    s.timestamp_us = get_u64(p + 5);
    s.kind = p[13];
    for (unsigned i = 0; i < 3u; i++) s.v[i] = get_f32(p + 14 + 4 * i);
    s.magnitude_g = get_f32(p + 26);
    s.flags = p[30];
    r = imu_check(&s);
    if (r == LINK_OK) *out = s;
    return r;
}

link_reason_t link_parse_ping(const link_frame_t *f, link_ping_t *out)
{
    link_reason_t r = expect(f, LINK_MSG_PING, PING_BYTES);
    if (r == LINK_OK) out->host_time_us = get_u64(f->payload);
    return r;
}

link_reason_t link_parse_pong(const link_frame_t *f, link_pong_t *out)
{
    link_reason_t r = expect(f, LINK_MSG_PONG, PONG_BYTES);
    if (r != LINK_OK) return r;
    out->host_time_us = get_u64(f->payload);
    out->device_time_us = get_u64(f->payload + 8);
    out->device_tick = get_u32(f->payload + 16);
    out->session = get_u32(f->payload + 20);
    out->seq_top = get_u32(f->payload + 24);
    return LINK_OK;
}

link_reason_t link_parse_config_get(const link_frame_t *f, link_config_get_t *out)
{
    float lo, hi;
    link_reason_t r = expect(f, LINK_MSG_CONFIG_GET, CONFIG_GET_BYTES);
    if (r != LINK_OK) return r;
    uint16_t id = get_u16(f->payload);
    r = link_param_range(id, &lo, &hi);
    if (r == LINK_OK) out->param_id = id;
    return r;
}

static link_reason_t config_value_check(uint16_t id, float value)
{
    float lo, hi;
    link_reason_t r = link_param_range(id, &lo, &hi);
    if (r != LINK_OK) return r;
    if (!isfinite(value)) return LINK_ERR_NON_FINITE;
    return (value < lo || value > hi) ? LINK_ERR_OUT_OF_RANGE : LINK_OK;
}

static link_reason_t parse_config_pair(const link_frame_t *f, uint8_t type, link_config_set_t *out)
{
    link_reason_t r = expect(f, type, CONFIG_SET_BYTES);
    if (r != LINK_OK) return r;
    uint16_t id = get_u16(f->payload);
    float value = get_f32(f->payload + 2);
    r = config_value_check(id, value);
    if (r == LINK_OK) {
        out->param_id = id;
        out->value = value;
    }
    return r;
}

link_reason_t link_parse_config_set(const link_frame_t *f, link_config_set_t *out)
{
    return parse_config_pair(f, LINK_MSG_CONFIG_SET, out);
}

link_reason_t link_parse_config_value(const link_frame_t *f, link_config_set_t *out)
{
    return parse_config_pair(f, LINK_MSG_CONFIG_VALUE, out);
}

link_reason_t link_parse_safe_hold(const link_frame_t *f, link_safe_hold_t *out)
{
    link_reason_t r = expect(f, LINK_MSG_SAFE_HOLD, SAFE_HOLD_BYTES);
    if (r != LINK_OK) return r;
    if (f->payload[0] > 1u) return LINK_ERR_OUT_OF_RANGE;
    out->hold = f->payload[0];
    out->cause = f->payload[1];
    return LINK_OK;
}

link_reason_t link_parse_clear_faults(const link_frame_t *f)
{
    return expect(f, LINK_MSG_CLEAR_FAULTS, 0u);
}

link_reason_t link_parse_message(const link_frame_t *f, float max_force_n, link_message_t *out)
{
    switch (f->type) {
    case LINK_MSG_FORCE_BATCH: return link_parse_force_batch(f, max_force_n, &out->force_batch);
    case LINK_MSG_ACK: return link_parse_ack(f, &out->ack);
    case LINK_MSG_TELEMETRY: return link_parse_telemetry(f, &out->telemetry);
    case LINK_MSG_IMU_SAMPLE: return link_parse_imu_sample(f, &out->imu_sample);
    case LINK_MSG_PING: return link_parse_ping(f, &out->ping);
    case LINK_MSG_PONG: return link_parse_pong(f, &out->pong);
    case LINK_MSG_CONFIG_GET: return link_parse_config_get(f, &out->config_get);
    case LINK_MSG_CONFIG_SET: return link_parse_config_set(f, &out->config_set);
    case LINK_MSG_CONFIG_VALUE: return link_parse_config_value(f, &out->config_set);
    case LINK_MSG_SAFE_HOLD: return link_parse_safe_hold(f, &out->safe_hold);
    case LINK_MSG_CLEAR_FAULTS: return link_parse_clear_faults(f);
    default: return LINK_ERR_UNKNOWN_TYPE;
    }
}

/* ---- sending ----------------------------------------------------------- */
void link_tx_init(link_tx_t *tx, const link_auth_t *auth, uint32_t first_seq)
{
    memset(tx, 0, sizeof *tx);
    tx->next_seq = first_seq;
    tx->auth = auth;
}

/* Where the raw frame is staged inside out so that COBS can run in place:
 * the encoder never writes ahead of the byte it reads (see cobs_in_place). */
static size_t stage_offset(size_t raw_len) { return raw_len / 254u + 3u; }

/* Writes the leading delimiter to out[0], COBS-encodes raw[0..n) that sits at
 * out + off (off = stage_offset(n)) into out[1..] and appends the trailing
 * delimiter; returns the length. The leading 0x00 ends any garbage before the
 * frame, so the frame is not glued to it. Each block (a run of up to 254
 * non-zero bytes) is moved down in one memmove. Before block writes,
 * pos <= i + i/254 + 2 < off + i, so no unread input byte is overwritten. */
static size_t cobs_in_place(uint8_t *out, size_t off, size_t n)
{
    const uint8_t *src = out + off;
    size_t pos = 1, i = 0;
    out[0] = 0u;
    for (;;) {
        size_t max = n - i < 254u ? n - i : 254u;
        const uint8_t *zero = max ? (const uint8_t *)memchr(src + i, 0, max) : NULL;
        size_t run = zero ? (size_t)(zero - (src + i)) : max;
        memmove(out + pos + 1u, src + i, run);
        out[pos] = (uint8_t)(run + 1u);
        pos += run + 1u;
        i += run;
        if (zero) {
            i++; /* the zero is the block's end; data ending in a zero needs one more (empty) block */
            if (i == n) {
                out[pos++] = 1u;
                break;
            }
        } else if (run < 254u || i == n) {
            break; /* end of data (a full 0xFF block needs no trailing block) */
        }
    }
    out[pos++] = 0u;
    return pos;
}

/* Payload serialisers write into p (the payload area of the staged frame). */
typedef void (*serialise_fn)(uint8_t *p, const void *m);

static size_t encode_staged(link_tx_t *tx, uint8_t type, uint16_t len, serialise_fn ser, const void *m,
                            uint8_t *out, size_t cap)
{
    const link_auth_t *auth = tx->auth;
    int tagged = auth != NULL && auth->has_key;
    size_t body = LINK_HEADER_BYTES + (size_t)len;
    size_t raw_len = body + (tagged ? LINK_TAG_BYTES : 0u) + LINK_CRC_BYTES;
    size_t off = stage_offset(raw_len);
    if (len > LINK_MAX_PAYLOAD || !type_known(type) || out == NULL || cap < off + raw_len) return 0;
    uint8_t *r = out + off;
    r[0] = LINK_VERSION;
    r[1] = type;
    r[2] = tagged ? LINK_FLAG_MAC : 0u;
    put_u32(r + 3, tx->next_seq);
    put_u16(r + 7, len);
    ser(r + LINK_HEADER_BYTES, m);
    if (tagged) link_mac_compute(auth, r, body, r + body);
    put_u32(r + raw_len - LINK_CRC_BYTES, crc32_ieee(r, raw_len - LINK_CRC_BYTES));
    tx->next_seq++;
    return cobs_in_place(out, off, raw_len);
}

typedef struct {
    const uint8_t *bytes;
    uint16_t len;
} raw_payload_t;

static void ser_raw(uint8_t *p, const void *m)
{
    const raw_payload_t *rp = (const raw_payload_t *)m;
    if (rp->len) memmove(p, rp->bytes, rp->len);
}

size_t link_encode_frame(link_tx_t *tx, uint8_t type, const uint8_t *payload, uint16_t len, uint8_t *out, size_t cap)
{
    raw_payload_t rp;
    if (len > 0u && payload == NULL) return 0;
    rp.bytes = payload;
    rp.len = len;
    return encode_staged(tx, type, len, ser_raw, &rp, out, cap);
}

static void ser_force_batch(uint8_t *p, const void *m)
{
    const link_force_batch_t *b = (const link_force_batch_t *)m;
    put_u32(p, b->batch_id);
    put_u32(p + 4, b->start_tick);
    put_u16(p + 8, b->period_ms);
    put_u16(p + 10, b->n_points);
    const float *force = &b->force_n[0][0];
    for (unsigned i = 0; i < (unsigned)b->n_points * LINK_MOTORS; i++)
        put_f32(p + LINK_BATCH_HEADER_BYTES + 4u * i, force[i]);
}

size_t link_encode_force_batch(link_tx_t *tx, const link_force_batch_t *m, float max_force_n, uint8_t *out, size_t cap)
{
    link_reason_t r = batch_header_check(m->period_ms, m->n_points);
    unsigned count = (unsigned)m->n_points * LINK_MOTORS;
    for (unsigned i = 0; r == LINK_OK && i < count; i++) r = force_check((&m->force_n[0][0])[i], max_force_n);
    if (r != LINK_OK) return 0;
    return encode_staged(tx, LINK_MSG_FORCE_BATCH, (uint16_t)(LINK_BATCH_HEADER_BYTES + 4u * count), ser_force_batch,
                         m, out, cap);
}

static void ser_ack(uint8_t *p, const void *m)
{
    const link_ack_t *a = (const link_ack_t *)m;
    p[0] = a->acked_type;
    p[1] = a->reason;
    put_u32(p + 2, a->acked_seq);
    put_u32(p + 6, a->batch_id);
}

size_t link_encode_ack(link_tx_t *tx, const link_ack_t *m, uint8_t *out, size_t cap)
{
    if (!reason_known(m->reason)) return 0;
    return encode_staged(tx, LINK_MSG_ACK, ACK_BYTES, ser_ack, m, out, cap);
}

static void ser_telemetry(uint8_t *p, const void *m)
{
    const link_telemetry_t *t = (const link_telemetry_t *)m;
    put_u32(p, t->tick);
    put_u64(p + 4, t->timestamp_us);
    for (unsigned i = 0; i < LINK_MOTORS; i++) {
        put_f32(p + 12 + 4 * i, t->current_a[i]);
        p[32 + i] = t->duty[i];
        p[37 + i] = (uint8_t)t->direction[i];
        put_f32(p + 42 + 4 * i, t->target_force_n[i]);
    }
    put_u32(p + 62, t->batch_id);
    put_u16(p + 66, t->batch_index);
    put_u32(p + 68, t->underruns);
    p[72] = t->state;
    put_u32(p + 73, t->fault_flags);
    p[77] = t->link_flags;
    for (unsigned i = 0; i < LINK_MOTORS; i++) {
        put_f32(p + 78 + 4 * i, t->line_speed_m_s[i]);
        put_f32(p + 98 + 4 * i, t->paid_out_m[i]);
    }
}

size_t link_encode_telemetry(link_tx_t *tx, const link_telemetry_t *m, uint8_t *out, size_t cap)
{
    if (telemetry_check(m) != LINK_OK) return 0;
    return encode_staged(tx, LINK_MSG_TELEMETRY, TELEMETRY_BYTES, ser_telemetry, m, out, cap);
}

static void ser_imu(uint8_t *p, const void *m)
{
    const link_imu_sample_t *s = (const link_imu_sample_t *)m;
    p[0] = s->node_id;
    put_u32(p + 1, s->sample_seq);
    put_u64(p + 5, s->timestamp_us);
    p[13] = s->kind;
    for (unsigned i = 0; i < 3u; i++) put_f32(p + 14 + 4 * i, s->v[i]);
    put_f32(p + 26, s->magnitude_g);
    p[30] = s->flags;
}

size_t link_encode_imu_sample(link_tx_t *tx, const link_imu_sample_t *m, uint8_t *out, size_t cap)
{
    if (imu_check(m) != LINK_OK) return 0;
    return encode_staged(tx, LINK_MSG_IMU_SAMPLE, IMU_BYTES, ser_imu, m, out, cap);
}

static void ser_ping(uint8_t *p, const void *m) { put_u64(p, ((const link_ping_t *)m)->host_time_us); }

size_t link_encode_ping(link_tx_t *tx, const link_ping_t *m, uint8_t *out, size_t cap)
{
    return encode_staged(tx, LINK_MSG_PING, PING_BYTES, ser_ping, m, out, cap);
}

static void ser_pong(uint8_t *p, const void *m)
{
    const link_pong_t *g = (const link_pong_t *)m;
    put_u64(p, g->host_time_us);
    put_u64(p + 8, g->device_time_us);
    put_u32(p + 16, g->device_tick);
    put_u32(p + 20, g->session);
    put_u32(p + 24, g->seq_top);
}

size_t link_encode_pong(link_tx_t *tx, const link_pong_t *m, uint8_t *out, size_t cap)
{
    return encode_staged(tx, LINK_MSG_PONG, PONG_BYTES, ser_pong, m, out, cap);
}

static void ser_config_get(uint8_t *p, const void *m) { put_u16(p, ((const link_config_get_t *)m)->param_id); }

size_t link_encode_config_get(link_tx_t *tx, const link_config_get_t *m, uint8_t *out, size_t cap)
{
    float lo, hi;
    if (link_param_range(m->param_id, &lo, &hi) != LINK_OK) return 0;
    return encode_staged(tx, LINK_MSG_CONFIG_GET, CONFIG_GET_BYTES, ser_config_get, m, out, cap);
}

static void ser_config_pair(uint8_t *p, const void *m)
{
    const link_config_set_t *c = (const link_config_set_t *)m;
    put_u16(p, c->param_id);
    put_f32(p + 2, c->value);
}

size_t link_encode_config_set(link_tx_t *tx, const link_config_set_t *m, uint8_t *out, size_t cap)
{
    if (config_value_check(m->param_id, m->value) != LINK_OK) return 0;
    return encode_staged(tx, LINK_MSG_CONFIG_SET, CONFIG_SET_BYTES, ser_config_pair, m, out, cap);
}

size_t link_encode_config_value(link_tx_t *tx, const link_config_set_t *m, uint8_t *out, size_t cap)
{
    if (config_value_check(m->param_id, m->value) != LINK_OK) return 0;
    return encode_staged(tx, LINK_MSG_CONFIG_VALUE, CONFIG_SET_BYTES, ser_config_pair, m, out, cap);
}

static void ser_safe_hold(uint8_t *p, const void *m)
{
    const link_safe_hold_t *s = (const link_safe_hold_t *)m;
    p[0] = s->hold;
    p[1] = s->cause;
}

size_t link_encode_safe_hold(link_tx_t *tx, const link_safe_hold_t *m, uint8_t *out, size_t cap)
{
    if (m->hold > 1u) return 0;
    return encode_staged(tx, LINK_MSG_SAFE_HOLD, SAFE_HOLD_BYTES, ser_safe_hold, m, out, cap);
}

static void ser_nothing(uint8_t *p, const void *m)
{
    (void)p;
    (void)m;
}

size_t link_encode_clear_faults(link_tx_t *tx, uint8_t *out, size_t cap)
{
    return encode_staged(tx, LINK_MSG_CLEAR_FAULTS, 0u, ser_nothing, NULL, out, cap);
}
