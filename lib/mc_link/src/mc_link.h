/*
 * The motor controller's end of the link: turns received bytes into core
 * calls and answers, and the core's telemetry into frames. One mc_link_t per
 * physical port (bridge UART, USB serial, CAN, the sim's pty); the ESP32
 * image and the sim share it, so both speak exactly the same protocol.
 *
 * Per valid frame (lib/link checked COBS, CRC, version, MAC, sequence):
 *   FORCE_BATCH  -> link_parse_force_batch -> mc_core_submit_batch -> ACK (reason)
 *   PING         -> PONG (host time echoed, device time and tick, session)
 *   CONFIG_GET   -> CONFIG_VALUE (mc_core_get_config: a SET not yet applied included), or ACK UNKNOWN_PARAM
 *   CONFIG_SET   -> mc_core_get_config, change one field, mc_core_set_config -> CONFIG_VALUE
 *                   (the value in force from the next tick), or ACK (reason)
 *   SAFE_HOLD    -> mc_core_safe_hold -> ACK OK
 *   anything a controller does not take (ACK, TELEMETRY, ...) -> ACK UNKNOWN_TYPE
 * Every valid frame feeds the core's link watchdog. A rejected frame is
 * answered with an ACK naming the reason (acked_type 0 and seq 0 when the
 * header could not be trusted: bad COBS, size or CRC) and changes nothing.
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

typedef struct {
    uint32_t frames_ok;                 /* valid frames received */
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
    link_frame_t frame;                 /* scratch: the frame being handled */
    link_force_batch_t batch;           /* scratch: the batch being parsed */
    uint8_t out[LINK_MAX_ENCODED];      /* scratch: one encoded answer */
} mc_link_t;

/*
 * Prepares a port. key/key_len: the pre-shared link key (1..LINK_KEY_MAX_BYTES
 * bytes), or NULL/0 for none; session: this boot's session id (random, drawn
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

/* Answers input that never became a frame (e.g. a CAN transfer whose segments
 * were lost or reordered, LINK_ERR_BAD_SEGMENT / LINK_ERR_TOO_LONG from
 * link_can_rx_push): an ACK with acked_type 0 and seq 0 naming the reason, and
 * counted as a rejection, like a frame whose header cannot be trusted. So the
 * host learns why instead of timing out. LINK_OK and LINK_PENDING send nothing. */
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
