/*
 * Link frames over classic CAN (the motor controller's TWAI port): the C twin
 * of host_tools/link/can_map.py, mapped by host_tools/link/wallbot.dbc, checked against
 * test/vectors/can_vectors.txt (generated from the Python implementation).
 *
 * A frame's wire bytes (link_encode_*: 0x00 + COBS + 0x00) go out without the
 * leading 0x00 (segment 0 marks the start), cut into 6-byte segments, one
 * 8-byte CAN frame each (11-bit id, DLC 8):
 *   bytes 0-1  u16 LE: SegIndex (bits 0-10), Transfer (bits 11-14, per id,
 *              counts frames modulo 16), Last (bit 15)
 *   bytes 2-7  data; the last segment is padded with 0x00 (never inside COBS
 *              data, so the frame ends at its first 0x00)
 * CAN ids: LINK_CAN_ID_HOST_BASE / LINK_CAN_ID_CONTROLLER_BASE + rank, ranked
 * by priority (lowest id wins arbitration): SAFE_HOLD, FORCE_BATCH, ACK,
 * CONFIG_SET, CONFIG_GET, CONFIG_VALUE, PING, PONG, TELEMETRY, IMU_SAMPLE.
 * The receiver reassembles one transfer per id and reports a lost, repeated
 * or reordered segment as LINK_ERR_BAD_SEGMENT (the rest of that transfer is
 * skipped); the frame's CRC-32 and MAC, checked by the link decoder, cover
 * the contents. No heap; link_can_rx_t holds one frame buffer per id of the
 * peer (about 20.6 kB), link_can_tx_t a pointer to the frame being sent.
 */
#ifndef LINK_CAN_H
#define LINK_CAN_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "link.h"

#ifdef __cplusplus
extern "C" {
#endif

#define LINK_CAN_NODE_HOST          0u
#define LINK_CAN_NODE_CONTROLLER    1u
#define LINK_CAN_ID_HOST_BASE       0x100u
#define LINK_CAN_ID_CONTROLLER_BASE 0x140u
#define LINK_CAN_TYPES              11u  /* message types 1..11, one id each per node */
#define LINK_CAN_DATA_BYTES         8u   /* every segment frame has DLC 8 */
#define LINK_CAN_SEGMENT_BYTES      6u   /* frame bytes per segment */
/* A transfer longer than this is LINK_ERR_TOO_LONG (as can_map.py). */
#define LINK_CAN_RX_CAP             (LINK_MAX_ENCODED + LINK_CAN_SEGMENT_BYTES)

typedef struct {
    uint16_t id;                         /* 11-bit CAN id */
    uint8_t data[LINK_CAN_DATA_BYTES];
} link_can_frame_t;

/* CAN id of message type `type` sent by `node`, or 0 for an unknown node or type. */
uint16_t link_can_id(uint8_t node, uint8_t type);

/* Sender and type of a CAN id; false for an id that is not in the DBC. */
bool link_can_decode_id(uint16_t id, uint8_t *node, uint8_t *type);

/* ---- sending ---------------------------------------------------------- */
typedef struct {
    uint8_t node;                        /* LINK_CAN_NODE_* of this end */
    uint8_t transfer[LINK_CAN_TYPES];    /* next transfer number per type (mod 16) */
    const uint8_t *wire;                 /* frame being sent (without its leading 0x00) */
    size_t len;                          /* its length, bytes */
    size_t pos;                          /* bytes already segmented */
    uint16_t id;                         /* its CAN id */
    uint16_t index;                      /* next SegIndex */
    uint8_t cur_transfer;                /* its transfer number */
} link_can_tx_t;

/* Prepares a sender for node (LINK_CAN_NODE_*). Returns LINK_OK or
 * LINK_ERR_OUT_OF_RANGE for an unknown node (tx then sends nothing). */
link_reason_t link_can_tx_init(link_can_tx_t *tx, uint8_t node);

/* Starts sending one frame's wire bytes (wire[0..len), as an encoder wrote
 * them; leading 0x00 bytes are skipped). wire is kept by pointer and must
 * stay unchanged until link_can_tx_next returns false. Takes the type from
 * the frame's header and the next transfer number of that type. Returns
 * LINK_OK, LINK_ERR_UNKNOWN_TYPE (no readable known type), LINK_ERR_TOO_LONG
 * (more than LINK_MAX_ENCODED bytes or 2048 segments) or LINK_ERR_BAD_LENGTH
 * (nothing but delimiters); on an error nothing is sent and no transfer
 * number is used. Abandons a frame not yet fully sent. */
link_reason_t link_can_tx_start(link_can_tx_t *tx, const uint8_t *wire, size_t len);

/* Writes the next CAN frame of the started frame into *out and returns
 * true, or returns false when all its segments were given out. O(1). */
bool link_can_tx_next(link_can_tx_t *tx, link_can_frame_t *out);

/* CAN frames link_can_tx_next will still give out for the started frame
 * (0 when none is started), so a caller can check its transmit queue has
 * room for all of them before sending any. O(1). */
size_t link_can_tx_remaining(const link_can_tx_t *tx);

/* ---- receiving -------------------------------------------------------- */
typedef struct {
    uint8_t open;                        /* a transfer is in progress */
    uint8_t discard;                     /* skip to the next segment 0 (a broken transfer) */
    uint8_t transfer;
    uint16_t next_index;
    uint16_t len;
    uint8_t data[LINK_CAN_RX_CAP];
} link_can_partial_t;

typedef struct {
    uint8_t node;                        /* this end: the peer's ids are reassembled */
    link_can_partial_t part[LINK_CAN_TYPES];
} link_can_rx_t;

/* Prepares a receiver for node (this end; it takes the other node's ids).
 * Returns LINK_OK or LINK_ERR_OUT_OF_RANGE for an unknown node. */
link_reason_t link_can_rx_init(link_can_rx_t *rx, uint8_t node);

/*
 * Adds one received CAN frame (dlc data bytes). Returns LINK_PENDING (frame
 * taken, or ignored: not a peer id of the DBC), LINK_OK with *wire / *len set
 * to the completed frame (COBS + 0x00, for link_decoder_feed_buf; valid until
 * the next push), or the rejection: LINK_ERR_BAD_LENGTH (a peer id's frame
 * whose dlc is not 8: no segment, and it changes nothing, so a transfer in
 * progress goes on), LINK_ERR_BAD_SEGMENT (segment lost, repeated, out of
 * order, of another transfer, or a last segment without the delimiter) or
 * LINK_ERR_TOO_LONG. Same results as host_tools/link/can_map.Reassembler.push.
 */
link_reason_t link_can_rx_push(link_can_rx_t *rx, uint16_t id, const uint8_t *data, uint8_t dlc,
                               const uint8_t **wire, size_t *len);

#ifdef __cplusplus
}
#endif
#endif /* LINK_CAN_H */
