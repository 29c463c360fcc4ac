/*
 * Frame gate: passes only whole, valid link frames from one byte stream to
 * another, byte for byte as they arrived. The force_receiver bridge runs one
 * per direction (WiFi TCP -> UART with the MAC required on commands; UART ->
 * TCP for the controller's answers), so garbage, a torn frame, a bad CRC or
 * an unauthenticated or replayed command never reaches the controller.
 *
 * Each byte goes to lib/link's decoder (COBS, size, CRC, version, flags,
 * length, type, MAC, sequence) and into a buffer of the encoded frame; on the
 * 0x00 delimiter the buffered frame is released if the decoder accepted it,
 * else dropped and counted by reason. A frame longer than LINK_MAX_ENCODED
 * is dropped whole. The gate learns the controller's session and the top of
 * its replay window from PONG frames (frame_gate_follow_pong), since the MAC
 * covers the session and the sequence rules start from that top.
 * No heap; about 4.4 kB per gate; O(1) per byte except one validation per frame.
 */
#ifndef FRAME_GATE_H
#define FRAME_GATE_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "link.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
    uint32_t passed;                               /* frames released */
    uint32_t dropped;                              /* frames refused */
    uint32_t bytes_in;                             /* bytes fed */
    uint32_t by_reason[LINK_REASON_LAST + 1u]; /* refusals per link_reason_t */
} frame_gate_stats_t;

typedef struct {
    link_decoder_t dec;
    link_frame_t frame;                            /* the last accepted frame, decoded */
    uint8_t buf[LINK_MAX_ENCODED];                 /* the encoded frame being received */
    size_t len;                                    /* bytes in buf; stops at sizeof buf */
    frame_gate_stats_t stats;
} frame_gate_t;

/* Prepares a gate; cfg as for link_decoder_init (auth kept by pointer: it
 * must outlive the gate; NULL cfg->auth with allow_unauthenticated 0 passes
 * only non-command frames). */
void frame_gate_init(frame_gate_t *g, const link_rx_config_t *cfg);

/*
 * Feeds one byte. Returns the length of a whole encoded frame now available
 * at g->buf to forward unchanged, or 0: as an encoder writes it, a leading
 * 0x00, the COBS bytes, the trailing 0x00 (idle delimiters before it are not
 * repeated). The decoded
 * frame is in g->frame until the next byte is fed. *reason (if not NULL)
 * gets LINK_OK, LINK_PENDING or the reason a frame was dropped.
 */
size_t frame_gate_feed(frame_gate_t *g, uint8_t byte, link_reason_t *reason);

/* If down->frame (just released by the controller-to-host gate) is a valid PONG:
 * takes the session it announces into auth (a new one restarts up's replay window:
 * the controller rebooted) and raises up's window to its seq_top, so the gate
 * refuses what the controller would. Returns true on a new session. */
bool frame_gate_follow_pong(const frame_gate_t *down, link_auth_t *auth, frame_gate_t *up);

/* Empties the replay window (new controller session). */
void frame_gate_new_session(frame_gate_t *g);

#ifdef __cplusplus
}
#endif
#endif /* FRAME_GATE_H */
