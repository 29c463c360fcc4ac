/*
 * The motor controller's end of the link: turns received bytes into core
 * calls and answers, and the core's telemetry into frames. One mc_link_t per
 * physical port (bridge UART, USB serial, CAN, the sim's pty); the ESP32
 * image and the sim share it, so both speak exactly the same protocol.
 *
 * Per valid frame (lib/link checked COBS, CRC, version, MAC, sequence):
 *   FORCE_BATCH  -> link_parse_force_batch -> mc_core_submit_batch -> ACK (reason)
 *   PING         -> PONG (host time echoed, device time and tick, session, seq_top, batch_top)
 *   CONFIG_GET   -> CONFIG_VALUE (mc_core_get_config: a SET not yet applied included), or ACK UNKNOWN_PARAM
 *   CONFIG_SET   -> mc_core_get_config, change one field, mc_core_set_config -> CONFIG_VALUE
 *                   (the value in force from the next tick), or ACK (reason)
 *   SAFE_HOLD    -> mc_core_safe_hold -> ACK OK
 *   anything a controller does not take (ACK, TELEMETRY, ...) -> ACK UNKNOWN_TYPE
 * Only authenticated frames (tag verified and fresh by lib/link's sequence
 * rules, or any frame on a bench port opened allow_unauthenticated) are handled
 * as above and feed the core's link watchdog. A valid untagged frame on an
 * authenticated port changes nothing: an untagged PING gets a PONG (discovery:
 * a new host learns the session and seq_top from it), at most
 * MC_LINK_UNTAGGED_PONGS_PER_TICK per tick; anything else is refused.
 * A rejected frame changes nothing and is answered with an ACK naming the
 * reason (acked_type 0 and seq 0 when the header could not be trusted: bad
 * COBS, size or CRC) only if that ACK is no longer than the bytes of the
 * rejected frame (garbage before it included) and at most
 * MC_LINK_REJECTS_PER_TICK a tick, so no answer is larger than what provoked
 * it; the rest are counted (stats.rejects_unanswered). Answers to
 * authenticated frames are never limited.
 *
 * Context: main (link) context only, never the tick. No heap:
 * mc_link_t holds the decoder, one frame and one batch (about 6.5 kB).
 */
#ifndef MC_LINK_H
#define MC_LINK_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "link.h"
#include "mc_core.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Sink for outgoing wire bytes (one whole frame per call). Must not block:
 * drop the frame if the port cannot take it now. */
typedef void (*mc_link_write_fn)(void *ctx, const uint8_t *bytes, size_t len);

/* Answers to unauthenticated input per 10 ms tick, at most. */
#define MC_LINK_REJECTS_PER_TICK 4u
#define MC_LINK_UNTAGGED_PONGS_PER_TICK 1u

typedef struct {
    uint32_t frames_ok;                 /* authenticated frames handled (a port's proof of a host) */
    uint32_t untagged_pings;            /* valid untagged PINGs (answered within the budget) */
    uint32_t rejects_unanswered;        /* rejections not answered (too small, or over budget) */
    uint32_t frames_rejected;           /* frames answered with a rejection */
    uint32_t batches_accepted;          /* force batches the core took */
    uint32_t tx_frames;                 /* frames handed to the write function */
    uint32_t rejects[LINK_REASON_LAST + 1u]; /* rejections per link_reason_t */
} mc_link_stats_t;

typedef struct {
    mc_core_t *core;
    link_auth_t auth;
    link_decoder_t dec;
    link_tx_t tx;
    mc_link_write_fn write;
    void *write_ctx;
    uint8_t unauth_allowed;             /* bench mode: reported in every telemetry frame */
    mc_link_stats_t stats;
    size_t frame_bytes;                 /* bytes fed since the last frame ended */
    uint32_t reply_tick;                /* the tick the reply budget below counts for */
    uint8_t rejects_this_tick;
    uint8_t pongs_this_tick;
    link_frame_t frame;                 /* scratch: the frame being handled */
    link_force_batch_t batch;           /* scratch: the batch being parsed */
    uint8_t out[LINK_MAX_ENCODED];      /* scratch: one encoded answer */
} mc_link_t;

/*
 * Prepares a port. key/key_len: the pre-shared link key (LINK_KEY_MIN_BYTES..
 * LINK_KEY_MAX_BYTES bytes), or NULL/0 for none; session: this boot's session id (random, drawn
 * by the board at power-up); allow_unauthenticated: BENCH ONLY, accept command
 * frames without a tag (flagged in telemetry). With no key and no
 * allow_unauthenticated every command is rejected (MAC_REQUIRED / BAD_MAC).
 * Returns LINK_OK, or LINK_ERR_OUT_OF_RANGE for a NULL core/write or a key
 * of a wrong size (ml then unusable: every later call is a no-op).
 */
link_reason_t mc_link_init(mc_link_t *ml, mc_core_t *core, const uint8_t *key, size_t key_len, uint32_t session,
                           bool allow_unauthenticated, mc_link_write_fn write, void *write_ctx);

/* Feeds received bytes; handles and answers every frame they complete.
 * Bounded work per byte (one frame's validation on a delimiter). */
void mc_link_feed(mc_link_t *ml, const uint8_t *bytes, size_t len);

/* The PONG answering an untagged (discovery) PING frame f, e.g. from a client that
 * has not yet proved it holds the key: encoded into out; its length, or 0 when f is
 * not a valid PING or this tick's budget (MC_LINK_UNTAGGED_PONGS_PER_TICK, shared
 * with the port's own untagged PINGs) is spent. Changes nothing else. */
size_t mc_link_discovery_pong(mc_link_t *ml, const link_frame_t *f, uint8_t *out, size_t cap);

/* Ends a frame the previous peer left half-sent, without answering it: call when
 * the port's peer changes (a new TCP client), so the next one never gets a reject
 * for bytes it did not send. */
void mc_link_restart_input(mc_link_t *ml);

/* Answers input that never became a frame (e.g. a CAN transfer whose segments
 * were lost or reordered, LINK_ERR_BAD_SEGMENT / LINK_ERR_TOO_LONG from
 * link_can_rx_push): an ACK with acked_type 0 and seq 0 naming the reason, and
 * counted as a rejection, like a frame whose header cannot be trusted. So the
 * host learns why instead of timing out (within MC_LINK_REJECTS_PER_TICK). LINK_OK and
 * LINK_PENDING send nothing. */
void mc_link_reject(mc_link_t *ml, link_reason_t reason);

/* Sends one TELEMETRY frame from the core's latest snapshot, stamped
 * timestamp_us (the device time of that tick, us). Returns false if no
 * consistent snapshot could be taken (nothing sent). */
bool mc_link_send_telemetry(mc_link_t *ml, uint64_t timestamp_us);

/* Sends one TELEMETRY frame from a snapshot the caller took (so it can look
 * up the time its tick ran, e.g. from a ring the tick task fills). */
void mc_link_send_snapshot(mc_link_t *ml, const mc_telemetry_t *t, uint64_t timestamp_us);

/* The link reason that names a core rejection of a batch. */
link_reason_t mc_link_submit_reason(mc_submit_status_t s);

#ifdef __cplusplus
}
#endif
#endif /* MC_LINK_H */
