/* The motor controller's end of the link (see mc_link.h). */
#include "mc_link.h"
#include "mc_hal.h"
#include "mc_link_params.h"

#include <math.h>
#include <string.h>

/* Wire size of an ACK: header, 10-byte payload, CRC, one COBS code byte, two delimiters. */
#define ACK_WIRE_BYTES (LINK_HEADER_BYTES + 10u + LINK_CRC_BYTES + 1u + 2u)

link_reason_t mc_link_init(mc_link_t *ml, mc_core_t *core, const uint8_t *key, size_t key_len, uint32_t session,
                           bool allow_unauthenticated, mc_link_write_fn write, void *write_ctx)
{
    if (ml == NULL) return LINK_ERR_OUT_OF_RANGE;
    memset(ml, 0, sizeof *ml);
    if (core == NULL || write == NULL) return LINK_ERR_OUT_OF_RANGE;
    if (key != NULL || key_len != 0u) {
        link_reason_t r = link_auth_init(&ml->auth, key, key_len, session);
        if (r != LINK_OK) return r;
    }
    link_rx_config_t cfg = {ml->auth.has_key ? &ml->auth : NULL, allow_unauthenticated ? 1u : 0u};
    link_decoder_init(&ml->dec, &cfg);
    /* Answers and telemetry are not commands: they go out untagged. */
    link_tx_init(&ml->tx, NULL, 1u);
    ml->auth.session = session;
    ml->unauth_allowed = cfg.allow_unauthenticated;
    ml->write = write;
    ml->write_ctx = write_ctx;
    ml->reply_tick = UINT32_MAX;
    ml->core = core;
    return LINK_OK;
}

static void emit(mc_link_t *ml, size_t n)
{
    if (n == 0u) return; /* an encoder refused the message: a bug, never half a frame */
    ml->write(ml->write_ctx, ml->out, n);
    ml->stats.tx_frames++;
}

static void count_reject(mc_link_t *ml, link_reason_t reason)
{
    ml->stats.frames_rejected++;
    if ((unsigned)reason < sizeof ml->stats.rejects / sizeof ml->stats.rejects[0]) ml->stats.rejects[reason]++;
}

static void send_ack(mc_link_t *ml, uint8_t type, uint32_t seq, uint32_t batch_id, link_reason_t reason)
{
    link_ack_t a = {type, (uint8_t)reason, seq, batch_id};
    if (reason != LINK_OK) count_reject(ml, reason);
    emit(ml, link_encode_ack(&ml->tx, &a, ml->out, sizeof ml->out));
}

/* Answers to input that proved nothing (a rejected or untagged frame) have a budget per
 * tick, so a flood cannot keep the port busy or turn the answers into a flood of their own.
 * Takes one from *used (a per-tick count) if it is below per_tick. */
static bool take_reply_budget(mc_link_t *ml, uint8_t *used, unsigned per_tick)
{
    uint32_t tick = mc_core_next_tick(ml->core);
    if (tick != ml->reply_tick) {
        ml->reply_tick = tick;
        ml->rejects_this_tick = 0u;
        ml->pongs_this_tick = 0u;
    }
    if (*used >= per_tick) return false;
    (*used)++;
    return true;
}

/* A frame that never became an authenticated one: answered only if the ACK is no larger
 * than the bytes that provoked it (frame_bytes) and the tick's budget allows; else counted. */
static void reject(mc_link_t *ml, uint8_t type, uint32_t seq, link_reason_t reason, size_t frame_bytes)
{
    if (frame_bytes < ACK_WIRE_BYTES || !take_reply_budget(ml, &ml->rejects_this_tick, MC_LINK_REJECTS_PER_TICK)) {
        count_reject(ml, reason);
        ml->stats.rejects_unanswered++;
        return;
    }
    send_ack(ml, type, seq, 0u, reason);
}

link_reason_t mc_link_submit_reason(mc_submit_status_t s)
{
    switch (s) {
    case MC_SUBMIT_OK: return LINK_OK;
    case MC_SUBMIT_ERR_LENGTH: return LINK_ERR_BAD_LENGTH;
    case MC_SUBMIT_ERR_NON_FINITE: return LINK_ERR_NON_FINITE;
    case MC_SUBMIT_ERR_START_PAST: return LINK_ERR_START_TICK_PAST;
    case MC_SUBMIT_ERR_START_FAR: return LINK_ERR_START_TICK_FAR;
    case MC_SUBMIT_ERR_STALE_ID: return LINK_ERR_STALE_BATCH_ID;
    case MC_SUBMIT_ERR_BUSY: return LINK_ERR_BUFFER_BUSY;
    case MC_SUBMIT_ERR_SAFE_HOLD: return LINK_ERR_SAFE_HOLD_ACTIVE;
    case MC_SUBMIT_ERR_FAULT: return LINK_ERR_FAULT_LATCHED;
    case MC_SUBMIT_ERR_RANGE: /* fall through */
    case MC_SUBMIT_ERR_NULL:  /* fall through */
    default: return LINK_ERR_OUT_OF_RANGE;
    }
}

/* ---- configuration parameters <-> mc_config_t fields: mc_link_params.c (generated) ---- */

/* Answers with the value in force after the next tick (a SET not yet applied
 * included, so a GET right after a SET reads the new value). */
static void send_value(mc_link_t *ml, uint16_t id)
{
    mc_config_t c;
    link_config_set_t m = {id, 0.0f};
    mc_core_get_config(ml->core, &c);
    (void)mc_link_param_get(&c, id, &m.value);
    emit(ml, link_encode_config_value(&ml->tx, &m, ml->out, sizeof ml->out));
}

static link_reason_t config_set(mc_link_t *ml, const link_config_set_t *m)
{
    mc_config_t c;
    /* Start from the pending change, if any: two SETs between ticks must not undo each other. */
    mc_core_get_config(ml->core, &c);
    if (!mc_link_param_set(&c, m->param_id, m->value)) return LINK_ERR_OUT_OF_RANGE;
    mc_config_status_t s = mc_core_set_config(ml->core, &c);
    if (s == MC_CONFIG_OK) {
        send_value(ml, m->param_id); /* the core applies it at its next tick */
        return LINK_OK;
    }
    return s == MC_CONFIG_ERR_BUSY ? LINK_ERR_BUFFER_BUSY : LINK_ERR_OUT_OF_RANGE;
}

/* ---- one valid frame ---------------------------------------------------- */
static size_t encode_pong(mc_link_t *ml, uint64_t host_time_us, uint8_t *out, size_t cap)
{
    link_pong_t o = {host_time_us, mc_hal_micros(), mc_core_next_tick(ml->core), ml->auth.session,
                     link_replay_top(&ml->dec.replay)};
    return link_encode_pong(&ml->tx, &o, out, cap);
}

size_t mc_link_discovery_pong(mc_link_t *ml, const link_frame_t *f, uint8_t *out, size_t cap)
{
    link_ping_t p;
    if (ml == NULL || ml->core == NULL || f == NULL || link_parse_ping(f, &p) != LINK_OK) return 0;
    ml->stats.untagged_pings++;
    if (!take_reply_budget(ml, &ml->pongs_this_tick, MC_LINK_UNTAGGED_PONGS_PER_TICK)) return 0;
    return encode_pong(ml, p.host_time_us, out, cap);
}

/* A valid frame that proved nothing (no tag, authenticated link): a PING is answered, for
 * discovery (session, seq_top), within its budget; anything else is refused. Neither feeds
 * the watchdog nor changes any state. */
static void handle_unauthenticated(mc_link_t *ml, const link_frame_t *f, size_t frame_bytes)
{
    if (f->type != LINK_MSG_PING) {
        reject(ml, f->type, f->seq, LINK_ERR_UNKNOWN_TYPE, frame_bytes);
        return;
    }
    size_t n = mc_link_discovery_pong(ml, f, ml->out, sizeof ml->out);
    if (n > 0u) emit(ml, n);
    else if (f->len != 8u) reject(ml, f->type, f->seq, LINK_ERR_BAD_LENGTH, frame_bytes);
}

static void handle(mc_link_t *ml, const link_frame_t *f)
{
    link_reason_t r = LINK_OK;
    uint32_t batch_id = 0u;
    /* Only here, for authenticated frames: an untagged PING must not keep a drive alive. */
    mc_core_feed_watchdog(ml->core);
    ml->stats.frames_ok++;
    switch (f->type) {
    case LINK_MSG_FORCE_BATCH:
        r = link_parse_force_batch(f, ml->core->cfg.tension_max_n, &ml->batch);
        if (r == LINK_OK) {
            batch_id = ml->batch.batch_id;
            r = mc_link_submit_reason(mc_core_submit_batch(ml->core, ml->batch.batch_id, ml->batch.start_tick,
                                                           ml->batch.n_points,
                                                           (const float(*)[MC_NUM_MOTORS])ml->batch.force_n));
            if (r == LINK_OK) ml->stats.batches_accepted++;
        }
        send_ack(ml, f->type, f->seq, batch_id, r);
        return;
    case LINK_MSG_PING: {
        link_ping_t p;
        r = link_parse_ping(f, &p);
        if (r != LINK_OK) break;
        emit(ml, encode_pong(ml, p.host_time_us, ml->out, sizeof ml->out));
        return;
    }
    case LINK_MSG_CONFIG_GET: {
        link_config_get_t g;
        float v;
        r = link_parse_config_get(f, &g);
        if (r == LINK_OK && !mc_link_param_get(&ml->core->cfg, g.param_id, &v)) r = LINK_ERR_UNKNOWN_PARAM;
        if (r != LINK_OK) break;
        send_value(ml, g.param_id);
        return;
    }
    case LINK_MSG_CONFIG_SET: {
        link_config_set_t s;
        r = link_parse_config_set(f, &s);
        if (r == LINK_OK) r = config_set(ml, &s);
        if (r != LINK_OK) break;
        return;
    }
    case LINK_MSG_SAFE_HOLD: {
        link_safe_hold_t h;
        r = link_parse_safe_hold(f, &h);
        if (r == LINK_OK) mc_core_safe_hold(ml->core, h.hold != 0u);
        break;
    }
    case LINK_MSG_CLEAR_FAULTS: {
        /* Refused while driving (BUFFER_BUSY, as a CONFIG_SET then) or while a cause persists. */
        static const link_reason_t answer[] = {LINK_OK, LINK_ERR_OUT_OF_RANGE, LINK_ERR_BUFFER_BUSY,
                                               LINK_ERR_FAULT_PERSISTS};
        r = link_parse_clear_faults(f);
        if (r == LINK_OK) r = answer[mc_core_request_clear_faults(ml->core)];
        break;
    }
    default:
        r = LINK_ERR_UNKNOWN_TYPE; /* valid frame, but nothing a controller takes */
        break;
    }
    send_ack(ml, f->type, f->seq, 0u, r);
}

void mc_link_feed(mc_link_t *ml, const uint8_t *bytes, size_t len)
{
    if (ml == NULL || ml->core == NULL || bytes == NULL) return;
    for (size_t i = 0; i < len; i++) {
        link_reason_t r = link_decoder_feed(&ml->dec, bytes[i], &ml->frame);
        ml->frame_bytes++;
        if (r == LINK_PENDING) continue;
        size_t frame_bytes = ml->frame_bytes; /* what provoked any answer: garbage and delimiters included */
        ml->frame_bytes = 0u;
        if (r == LINK_OK && ml->frame.authenticated) {
            handle(ml, &ml->frame);
        } else if (r == LINK_OK) {
            handle_unauthenticated(ml, &ml->frame, frame_bytes);
        } else {
            /* Before the CRC passed nothing in the header can be trusted. */
            bool trusted = r != LINK_ERR_BAD_COBS && r != LINK_ERR_TOO_LONG && r != LINK_ERR_BAD_CRC;
            reject(ml, trusted ? ml->frame.type : 0u, trusted ? ml->frame.seq : 0u, r, frame_bytes);
        }
    }
}

void mc_link_restart_input(mc_link_t *ml)
{
    if (ml == NULL || ml->core == NULL) return;
    (void)link_decoder_feed(&ml->dec, 0u, &ml->frame); /* ends a torn frame; its result is dropped */
    ml->frame_bytes = 0u;
}

void mc_link_reject(mc_link_t *ml, link_reason_t reason)
{
    if (ml == NULL || ml->core == NULL || reason == LINK_OK || reason == LINK_PENDING) return;
    /* The dropped transfer's size is not known here: only the tick budget applies. */
    reject(ml, 0u, 0u, reason, ACK_WIRE_BYTES);
}

bool mc_link_send_telemetry(mc_link_t *ml, uint64_t timestamp_us)
{
    mc_telemetry_t t;
    if (ml == NULL || ml->core == NULL || !mc_core_get_telemetry(ml->core, &t)) return false;
    mc_link_send_snapshot(ml, &t, timestamp_us);
    return true;
}

void mc_link_send_snapshot(mc_link_t *ml, const mc_telemetry_t *t, uint64_t timestamp_us)
{
    if (ml == NULL || ml->core == NULL || t == NULL) return;
    link_telemetry_t m;
    memset(&m, 0, sizeof m);
    m.tick = t->tick;
    m.timestamp_us = timestamp_us;
    for (unsigned k = 0; k < MC_NUM_MOTORS; k++) {
        m.current_a[k] = t->current_a[k];
        m.duty[k] = t->duty[k];
        m.direction[k] = t->direction[k];
        m.target_force_n[k] = t->target_force_n[k];
        m.line_speed_m_s[k] = t->line_speed_m_s[k];
        m.paid_out_m[k] = t->paid_out_m[k];
    }
    m.batch_id = t->batch_id;
    m.batch_index = t->batch_index;
    m.underruns = t->underruns;
    m.state = t->state;
    m.fault_flags = t->fault_flags;
    m.link_flags = ml->unauth_allowed ? LINK_TELEM_UNAUTH_ALLOWED : 0u;
    emit(ml, link_encode_telemetry(&ml->tx, &m, ml->out, sizeof ml->out));
}
