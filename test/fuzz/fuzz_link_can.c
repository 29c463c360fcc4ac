/*
 * libFuzzer target: the CAN reassembler (link_can_rx_push) on arbitrary CAN
 * frames (tools/fuzz.sh, `make fuzz`). Byte 0 picks the receiving node
 * (bit 0); the rest is a sequence of frames, each: u16 id (11 bits used),
 * a DLC byte (0..15: DLCs above 8 are passed as they come), and 8 data bytes.
 * Checks, on top of ASan/UBSan: every result is PENDING, OK, BAD_SEGMENT or
 * TOO_LONG; a completed frame is 1..LINK_CAN_RX_CAP bytes, ends in its only
 * 0x00, and feeds the link decoder without a crash; frames of the receiver's
 * own node or outside the DBC never complete anything. The segmenter is run
 * on every completed frame and must give it back unchanged.
 * Seeds (test/fuzz/corpus/link_can/): the CAN frames of the reassembly
 * vectors (written by tools/gen_link_vectors.py).
 */
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "link.h"
#include "link_can.h"

static link_can_rx_t rx, back_rx, rx_before;
static link_can_tx_t tx;
static link_decoder_t dec;
static link_frame_t frame;
static uint8_t copy[LINK_CAN_RX_CAP];

static void check(int ok)
{
    if (!ok) abort();
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size == 0u) return 0;
    uint8_t node = data[0] & 1u;
    link_rx_config_t cfg = {NULL, 1u};
    check(link_can_rx_init(&rx, node) == LINK_OK);
    link_decoder_init(&dec, &cfg);
    for (size_t at = 1; at + 11u <= size; at += 11u) {
        uint16_t id = (uint16_t)((data[at] | (data[at + 1] << 8)) & 0x7FFu);
        uint8_t dlc = data[at + 2] & 0x0Fu, sender, type;
        const uint8_t *out = NULL;
        size_t len = 0;
        if (dlc != LINK_CAN_DATA_BYTES) memcpy(&rx_before, &rx, sizeof rx);
        link_reason_t r = link_can_rx_push(&rx, id, data + at + 3, dlc, &out, &len);
        check(r == LINK_PENDING || r == LINK_OK || r == LINK_ERR_BAD_SEGMENT || r == LINK_ERR_TOO_LONG
              || r == LINK_ERR_BAD_LENGTH);
        bool peer = link_can_decode_id(id, &sender, &type) && sender != node;
        if (!peer) check(r == LINK_PENDING);
        /* a peer's frame that is not 8 bytes is refused and changes nothing */
        if (peer && dlc != LINK_CAN_DATA_BYTES) check(r == LINK_ERR_BAD_LENGTH && memcmp(&rx_before, &rx, sizeof rx) == 0);
        if (r != LINK_OK) continue;
        check(len >= 1u && len <= LINK_CAN_RX_CAP && out[len - 1u] == 0u && memchr(out, 0, len) == out + len - 1u);
        memcpy(copy, out, len);
        link_reason_t d = LINK_PENDING;
        check(link_decoder_feed_buf(&dec, copy, len, &frame, &d) <= len);
        /* sent again by the peer's segmenter, it reassembles to the same bytes (if its type is readable) */
        check(link_can_tx_init(&tx, sender) == LINK_OK);
        if (link_can_tx_start(&tx, copy, len) != LINK_OK) continue;
        check(link_can_rx_init(&back_rx, node) == LINK_OK);
        link_can_frame_t f;
        link_reason_t rr = LINK_PENDING;
        const uint8_t *again = NULL;
        size_t again_len = 0;
        while (link_can_tx_next(&tx, &f)) {
            check(rr == LINK_PENDING);
            rr = link_can_rx_push(&back_rx, f.id, f.data, 8, &again, &again_len);
        }
        check(rr == LINK_OK && again_len == len && memcmp(again, copy, len) == 0);
    }
    return 0;
}
