/*
 * libFuzzer target: the link decoder on arbitrary byte streams (tools/fuzz.sh,
 * `make fuzz`). Byte 0 chooses the receive policy; the rest is fed one byte at
 * a time, and every accepted frame goes through its payload parser. Checks, on
 * top of ASan/UBSan: results are PENDING or a known reason, an accepted frame's
 * length fits its buffer, a parsed batch holds only finite in-range forces, and
 * link_decoder_feed_buf (in chunks chosen by byte 0) gives exactly the results
 * of the byte-at-a-time decoder.
 */
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>

#include "crc32.h"
#include "link.h"

static link_decoder_t dec;
static link_frame_t frame;
static link_message_t msg;

static void check(int ok)
{
    if (!ok) abort();
}

static void parse(const link_frame_t *f)
{
    link_reason_t r = link_parse_message(f, 3000.0f, &msg);
    check(r <= LINK_REASON_LAST && r != LINK_ERR_UNKNOWN_TYPE); /* the decoder passes known types only */
    if (r == LINK_OK && f->type == LINK_MSG_FORCE_BATCH) {
        const link_force_batch_t *b = &msg.force_batch;
        check(b->n_points >= 1u && b->n_points <= LINK_BATCH_MAX_POINTS && b->period_ms == 10u);
        for (unsigned i = 0; i < b->n_points * LINK_MOTORS; i++) {
            float v = (&b->force_n[0][0])[i];
            check(isfinite(v) && fabsf(v) <= 3000.0f);
        }
    }
}

/* What a frame result leaves behind, for comparing the two decoders. */
typedef struct {
    link_reason_t r;
    uint8_t type;
    uint32_t seq, len, crc;
} result_t;

enum { MAX_RESULTS = 64 };
static result_t by_byte[MAX_RESULTS];
static link_decoder_t dec_buf;

static result_t result_of(link_reason_t r, const link_frame_t *f)
{
    result_t x = {r, f->type, f->seq, f->len, crc32_ieee(f->payload, f->len)};
    return x;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    /* the test key and session of test/vectors/link_vectors.txt, so tagged seeds verify */
    static const uint8_t key[32] = {0x40, 0x41, 0x42, 0x43, 0x44, 0x45, 0x46, 0x47, 0x48, 0x49, 0x4a,
                                    0x4b, 0x4c, 0x4d, 0x4e, 0x4f, 0x50, 0x51, 0x52, 0x53, 0x54, 0x55,
                                    0x56, 0x57, 0x58, 0x59, 0x5a, 0x5b, 0x5c, 0x5d, 0x5e, 0x5f};
    static link_auth_t auth;
    if (size == 0) return 0;
    link_auth_init(&auth, key, sizeof key, 0x5EED0001u);
    link_rx_config_t cfg = {(data[0] & 1u) ? &auth : NULL, (uint8_t)((data[0] >> 1) & 1u)};
    link_decoder_init(&dec, &cfg);
    unsigned count = 0;
    for (size_t i = 1; i < size; i++) {
        link_reason_t r = link_decoder_feed(&dec, data[i], &frame);
        if (r == LINK_PENDING) continue;
        check(r <= LINK_REASON_LAST);
        if (r == LINK_OK) {
            check(frame.len <= LINK_MAX_PAYLOAD && frame.type >= 1u && frame.type <= LINK_MSG_CLEAR_FAULTS);
            parse(&frame);
        }
        if (count < MAX_RESULTS) by_byte[count] = result_of(r, &frame);
        count++;
    }
    /* the bulk decoder, in chunks chosen by byte 0, must give the same results */
    size_t chunk = 1u + (size_t)(data[0] >> 2) * 37u;
    unsigned k = 0;
    link_decoder_init(&dec_buf, &cfg);
    for (size_t at = 1; at < size;) {
        size_t len = size - at < chunk ? size - at : chunk;
        link_reason_t r;
        size_t used = link_decoder_feed_buf(&dec_buf, data + at, len, &frame, &r);
        check(used >= 1u && used <= len);
        at += used;
        if (r == LINK_PENDING) continue;
        if (k < MAX_RESULTS) {
            result_t x = result_of(r, &frame);
            check(x.r == by_byte[k].r && x.type == by_byte[k].type && x.seq == by_byte[k].seq &&
                  x.len == by_byte[k].len && x.crc == by_byte[k].crc);
        }
        k++;
    }
    check(k == count);
    return 0;
}
