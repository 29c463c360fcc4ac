/*
 * Unity tests of lib/link's CAN mapping (link_can.h) against
 * test/vectors/can_vectors.txt, which tools/gen_link_vectors.py writes from
 * host_tools/link/can_map.py: the C segmenter writes exactly the CAN frames the
 * Python one writes, and the C reassembler gives the Python one's results.
 */
#include <string.h>

#include "link.h"
#include "link_can.h"
#include "unity.h"
#include "../vectors/vector_text.h"
#include "../helpers/init_check.h"

void setUp(void) {}
void tearDown(void) {}

static char text[512 * 1024];
static char *lines[64];
static unsigned nlines;
static link_can_tx_t tx;
static link_can_rx_t rx;
static uint8_t wire[LINK_MAX_ENCODED];
static link_can_frame_t frames[1024];

static void load(void)
{
    if (nlines > 0u) return;
    TEST_ASSERT_TRUE_MESSAGE(vector_file_load("can_vectors.txt", "CAN_VECTORS", text, sizeof text) > 0u,
                             "cannot read test/vectors/can_vectors.txt (set CAN_VECTORS)");
    nlines = vector_split_lines(text, lines, sizeof lines / sizeof lines[0]);
    TEST_ASSERT_TRUE(nlines > 10u);
}

static uint8_t node_of(const char *name)
{
    TEST_ASSERT_TRUE(strcmp(name, "HOST") == 0 || strcmp(name, "CONTROLLER") == 0);
    return strcmp(name, "HOST") == 0 ? LINK_CAN_NODE_HOST : LINK_CAN_NODE_CONTROLLER;
}

/* Parses "id:hex;id:hex;..." (destroys the field) into frames; returns the count. */
static unsigned parse_frames(char *field)
{
    unsigned n = 0;
    char *f;
    while ((f = vector_next_token_sep(&field, ';')) != NULL) {
        TEST_ASSERT_TRUE(n < sizeof frames / sizeof frames[0]);
        char *c = f;
        frames[n].id = (uint16_t)strtoul(vector_next_token_sep(&c, ':'), NULL, 16);
        TEST_ASSERT_EQUAL_UINT(8u, vector_parse_hex(vector_next_token_sep(&c, ':'), frames[n].data, 8));
        n++;
    }
    return n;
}

/* A copy of line i to tokenize (the vector lines stay intact). */
static char *line_copy(unsigned i)
{
    static char buf[200 * 1024];
    TEST_ASSERT_TRUE(strlen(lines[i]) < sizeof buf);
    strcpy(buf, lines[i]);
    return buf;
}

/* Invariant: for every segment vector, link_can_tx sends exactly the CAN frames (ids, segment
 * headers with index, transfer and last flag, data and padding) that can_map.segment writes, after
 * the stated number of earlier frames of that type (so the per-type transfer counter, mod 16, agrees). */
static void test_segments_equal_python(void)
{
    unsigned cases = 0;
    load();
    for (unsigned i = 0; i < nlines; i++) {
        char *c = line_copy(i);
        if (strcmp(vector_next_token(&c), "segment") != 0) continue;
        const char *name = vector_next_token(&c);
        uint8_t node = node_of(vector_next_token(&c));
        unsigned nth = (unsigned)strtoul(vector_next_token(&c), NULL, 10);
        size_t n = vector_parse_hex(vector_next_token(&c), wire, sizeof wire);
        unsigned want = parse_frames(vector_next_token(&c));
        TEST_ASSERT_EQUAL_INT(LINK_OK, link_can_tx_init(&tx, node));
        for (unsigned k = 0; k < nth; k++) TEST_ASSERT_EQUAL_INT(LINK_OK, link_can_tx_start(&tx, wire, n));
        TEST_ASSERT_EQUAL_INT_MESSAGE(LINK_OK, link_can_tx_start(&tx, wire, n), name);
        link_can_frame_t got;
        unsigned k = 0;
        while (link_can_tx_next(&tx, &got)) {
            TEST_ASSERT_TRUE_MESSAGE(k < want, name);
            TEST_ASSERT_EQUAL_UINT16_MESSAGE(frames[k].id, got.id, name);
            TEST_ASSERT_EQUAL_MEMORY_MESSAGE(frames[k].data, got.data, 8, name);
            k++;
        }
        TEST_ASSERT_EQUAL_UINT_MESSAGE(want, k, name);
        cases++;
    }
    TEST_ASSERT_TRUE(cases >= 5u);
}

/* Invariant: for every reassembly vector (whole frames, interleaved ids, a lost, repeated, swapped
 * or foreign-transfer segment, a transfer cut by a new one, a last segment without the delimiter,
 * an endless transfer, own and unknown ids), link_can_rx_push gives exactly the Python results in
 * order: each completed frame byte for byte, each refusal by its reason. */
static void test_reassembly_equals_python(void)
{
    unsigned cases = 0;
    load();
    for (unsigned i = 0; i < nlines; i++) {
        char *c = line_copy(i);
        if (strcmp(vector_next_token(&c), "reassemble") != 0) continue;
        const char *name = vector_next_token(&c);
        uint8_t node = node_of(vector_next_token(&c));
        unsigned n = parse_frames(vector_next_token(&c));
        char *events = vector_next_token(&c);
        if (strcmp(events, "-") == 0) events[0] = '\0'; /* no results expected */
        TEST_ASSERT_EQUAL_INT(LINK_OK, link_can_rx_init(&rx, node));
        for (unsigned k = 0; k < n; k++) {
            const uint8_t *out = NULL;
            size_t len = 0;
            link_reason_t r = link_can_rx_push(&rx, frames[k].id, frames[k].data, 8, &out, &len);
            if (r == LINK_PENDING) continue;
            char *ev = vector_next_token_sep(&events, ',');
            TEST_ASSERT_TRUE_MESSAGE(ev != NULL, name); /* more results than Python gave */
            if (r == LINK_OK) {
                TEST_ASSERT_TRUE_MESSAGE(strncmp(ev, "OK:", 3) == 0, name);
                size_t m = vector_parse_hex(ev + 3, wire, sizeof wire);
                TEST_ASSERT_EQUAL_UINT_MESSAGE(m, len, name);
                TEST_ASSERT_EQUAL_MEMORY_MESSAGE(wire, out, m, name);
            } else {
                TEST_ASSERT_EQUAL_STRING_MESSAGE(ev, link_reason_name(r), name);
            }
        }
        TEST_ASSERT_TRUE_MESSAGE(vector_next_token_sep(&events, ',') == NULL, name); /* fewer than Python */
        cases++;
    }
    TEST_ASSERT_TRUE(cases >= 10u);
}

/* Invariant: a tagged full batch encoded by lib/link, sent as CAN frames and reassembled, decodes
 * and parses to the same batch (the whole C path the motor controller's TWAI port runs), the
 * sender's remaining-frame count is exact (the firmware checks its TX queue against it), and
 * the host's own frames on the bus are ignored by the host's receiver. */
static void test_batch_round_trip_over_can(void)
{
    static link_force_batch_t b, back;
    static const uint8_t key[16] = {9, 8, 7, 6, 5, 4, 3, 2, 1, 0, 1, 2, 3, 4, 5, 6};
    static link_decoder_t dec;
    static link_frame_t frame;
    link_auth_t auth;
    link_tx_t ltx;
    TEST_ASSERT_EQUAL_INT(LINK_OK, link_auth_init(&auth, key, sizeof key, 7u));
    link_tx_init(&ltx, &auth, 1u);
    b.batch_id = 3;
    b.start_tick = 99;
    b.period_ms = LINK_BATCH_PERIOD_MS;
    b.n_points = LINK_BATCH_MAX_POINTS;
    for (unsigned p = 0; p < LINK_BATCH_MAX_POINTS; p++)
        for (unsigned m = 0; m < LINK_MOTORS; m++) b.force_n[p][m] = 500.0f + 4.75f * (float)(p * 5u + m);
    size_t n = link_encode_force_batch(&ltx, &b, 3000.0f, wire, sizeof wire);
    TEST_ASSERT_TRUE(n > 2000u);
    TEST_ASSERT_EQUAL_INT(LINK_OK, link_can_tx_init(&tx, LINK_CAN_NODE_HOST));
    TEST_ASSERT_EQUAL_INT(LINK_OK, link_can_rx_init(&rx, LINK_CAN_NODE_CONTROLLER));
    link_can_rx_t host_rx;
    TEST_ASSERT_EQUAL_INT(LINK_OK, link_can_rx_init(&host_rx, LINK_CAN_NODE_HOST));
    link_rx_config_t cfg = {&auth, 0u};
    link_decoder_init(&dec, &cfg);
    TEST_ASSERT_EQUAL_INT(LINK_OK, link_can_tx_start(&tx, wire, n));
    const size_t segments = link_can_tx_remaining(&tx);
    link_can_frame_t f;
    unsigned count = 0, done = 0;
    while (link_can_tx_next(&tx, &f)) {
        const uint8_t *out;
        size_t len;
        count++;
        TEST_ASSERT_EQUAL_UINT(segments - count, link_can_tx_remaining(&tx)); /* counts down to 0 */
        TEST_ASSERT_EQUAL_HEX16(link_can_id(LINK_CAN_NODE_HOST, LINK_MSG_FORCE_BATCH), f.id);
        TEST_ASSERT_EQUAL_INT(LINK_PENDING, link_can_rx_push(&host_rx, f.id, f.data, 8, &out, &len));
        link_reason_t r = link_can_rx_push(&rx, f.id, f.data, 8, &out, &len);
        if (r == LINK_PENDING) continue;
        TEST_ASSERT_EQUAL_INT(LINK_OK, r);
        link_reason_t d = LINK_PENDING;
        TEST_ASSERT_EQUAL_UINT(len, link_decoder_feed_buf(&dec, out, len, &frame, &d));
        TEST_ASSERT_EQUAL_INT(LINK_OK, d);
        TEST_ASSERT_EQUAL_INT(LINK_OK, link_parse_force_batch(&frame, 3000.0f, &back));
        done++;
    }
    TEST_ASSERT_EQUAL_UINT(1u, done);
    TEST_ASSERT_EQUAL_UINT((unsigned)((n - 1u + 5u) / 6u), count); /* the leading 0x00 is not sent */
    TEST_ASSERT_EQUAL_UINT(count, segments);
    TEST_ASSERT_EQUAL_MEMORY(&b.force_n, &back.force_n, sizeof b.force_n);
}

/* Invariant: ids follow the DBC (HOST 0x100.., CONTROLLER 0x140.., ranked by priority, SAFE_HOLD
 * first), decode back to their node and type, and anything else is refused: an unknown node or
 * type gets id 0, a frame with no readable type or nothing but delimiters is not started (and
 * has no frames remaining), an id outside the DBC is not decoded. */
static void test_ids_and_bad_input(void)
{
    uint8_t node, type;
    TEST_ASSERT_EQUAL_HEX16(0x100u, link_can_id(LINK_CAN_NODE_HOST, LINK_MSG_SAFE_HOLD));
    TEST_ASSERT_EQUAL_HEX16(0x101u, link_can_id(LINK_CAN_NODE_HOST, LINK_MSG_FORCE_BATCH));
    TEST_ASSERT_EQUAL_HEX16(0x149u, link_can_id(LINK_CAN_NODE_CONTROLLER, LINK_MSG_IMU_SAMPLE));
    TEST_ASSERT_EQUAL_HEX16(0x148u, link_can_id(LINK_CAN_NODE_CONTROLLER, LINK_MSG_TELEMETRY));
    TEST_ASSERT_EQUAL_HEX16(0u, link_can_id(2u, LINK_MSG_PING));
    TEST_ASSERT_EQUAL_HEX16(0u, link_can_id(LINK_CAN_NODE_HOST, 0u));
    TEST_ASSERT_EQUAL_HEX16(0x10Au, link_can_id(LINK_CAN_NODE_HOST, LINK_MSG_CLEAR_FAULTS));
    TEST_ASSERT_EQUAL_HEX16(0u, link_can_id(LINK_CAN_NODE_HOST, 12u));
    for (uint8_t n = 0; n <= LINK_CAN_NODE_CONTROLLER; n++)
        for (uint8_t t = 1; t <= LINK_CAN_TYPES; t++) {
            TEST_ASSERT_TRUE(link_can_decode_id(link_can_id(n, t), &node, &type));
            TEST_ASSERT_EQUAL_UINT8(n, node);
            TEST_ASSERT_EQUAL_UINT8(t, type);
        }
    TEST_ASSERT_FALSE(link_can_decode_id(0x10Bu, &node, &type));
    TEST_ASSERT_FALSE(link_can_decode_id(0x7FFu, &node, &type));
    TEST_ASSERT_EQUAL_INT(LINK_ERR_OUT_OF_RANGE, link_can_tx_init(&tx, 5u));
    TEST_ASSERT_EQUAL_INT(LINK_ERR_OUT_OF_RANGE, link_can_rx_init(&rx, 5u));
    TEST_ASSERT_EQUAL_INT(LINK_OK, link_can_tx_init(&tx, LINK_CAN_NODE_HOST));
    static const uint8_t delims[3] = {0, 0, 0}, no_type[4] = {0, 2, 1, 0}, bad_type[5] = {0, 4, 1, 0x42, 0};
    TEST_ASSERT_EQUAL_INT(LINK_ERR_BAD_LENGTH, link_can_tx_start(&tx, delims, sizeof delims));
    TEST_ASSERT_EQUAL_INT(LINK_ERR_UNKNOWN_TYPE, link_can_tx_start(&tx, no_type, sizeof no_type));
    TEST_ASSERT_EQUAL_INT(LINK_ERR_UNKNOWN_TYPE, link_can_tx_start(&tx, bad_type, sizeof bad_type));
    link_can_frame_t f;
    TEST_ASSERT_FALSE(link_can_tx_next(&tx, &f)); /* nothing was started */
    TEST_ASSERT_EQUAL_UINT(0u, link_can_tx_remaining(&tx));
    for (unsigned t = 0; t < LINK_CAN_TYPES; t++) TEST_ASSERT_EQUAL_UINT8(0u, tx.transfer[t]);
}

/* Guards: the id ranges at their edges: of all 2048 standard ids exactly
 * base .. base + LINK_CAN_TYPES - 1 of each node (0x100..0x10A and
 * 0x140..0x14A with CLEAR_FAULTS at rank 10) decode (each to the node and
 * type that encode to it); node ids 0 and 1 are valid, 2 is not. */
static void test_id_ranges_at_their_edges(void)
{
    uint8_t node = 9u, type = 99u;
    unsigned decoded = 0;
    for (uint16_t id = 0; id < 0x800u; id++) {
        bool in = (id >= 0x100u && id < 0x100u + LINK_CAN_TYPES) || (id >= 0x140u && id < 0x140u + LINK_CAN_TYPES);
        bool got = link_can_decode_id(id, &node, &type);
        TEST_ASSERT_EQUAL_INT(in, got);
        if (got) {
            decoded++;
            TEST_ASSERT_EQUAL_HEX16(id, link_can_id(node, type));
        }
    }
    TEST_ASSERT_EQUAL_UINT(2u * LINK_CAN_TYPES, decoded);
    TEST_ASSERT_EQUAL_UINT(11u, LINK_CAN_TYPES);          /* ten messages and CLEAR_FAULTS */
    TEST_ASSERT_EQUAL_HEX16(0u, link_can_id(LINK_CAN_NODE_CONTROLLER + 1u, LINK_MSG_PING));
    TEST_ASSERT_EQUAL_HEX16(0x14Au - 1u, link_can_id(LINK_CAN_NODE_CONTROLLER, LINK_MSG_IMU_SAMPLE));
    TEST_ASSERT_EQUAL_HEX16(0x140u, link_can_id(LINK_CAN_NODE_CONTROLLER, LINK_MSG_SAFE_HOLD));
    TEST_ASSERT_NOT_EQUAL(0u, link_can_id(LINK_CAN_NODE_HOST, LINK_CAN_TYPES));
    TEST_ASSERT_EQUAL_INT(LINK_OK, link_can_tx_init(&tx, LINK_CAN_NODE_CONTROLLER));
    TEST_ASSERT_EQUAL_INT(LINK_OK, link_can_rx_init(&rx, LINK_CAN_NODE_CONTROLLER));
    TEST_ASSERT_EQUAL_INT(LINK_ERR_OUT_OF_RANGE, link_can_tx_init(&tx, LINK_CAN_NODE_CONTROLLER + 1u));
    TEST_ASSERT_EQUAL_INT(LINK_ERR_OUT_OF_RANGE, link_can_rx_init(&rx, LINK_CAN_NODE_CONTROLLER + 1u));
}

/* Guards: a stream longer than the largest encoded frame refused (TOO_LONG),
 * not segmented. */
static void test_overlong_stream_refused(void)
{
    static uint8_t longer[LINK_MAX_ENCODED + 2u];
    memset(longer, 0x11, sizeof longer);
    longer[0] = 0u;
    TEST_ASSERT_EQUAL_INT(LINK_OK, link_can_tx_init(&tx, LINK_CAN_NODE_HOST));
    TEST_ASSERT_EQUAL_INT(LINK_ERR_TOO_LONG, link_can_tx_start(&tx, longer, sizeof longer));
    TEST_ASSERT_EQUAL_UINT(0u, link_can_tx_remaining(&tx));
}

/* Invariant: the longest stream link_can takes is LINK_MAX_ENCODED bytes (after its leading
 * delimiters): exactly that many is started and sent to its last byte, one more is TOO_LONG. */
static void test_stream_length_at_its_edge(void)
{
    static uint8_t s[LINK_MAX_ENCODED + 1u];
    link_can_frame_t f;
    unsigned count = 0;
    memset(s, 0x11, sizeof s);
    s[0] = 0xFFu; /* a first COBS block of 254 data bytes: raw[1], the type, is s[2] */
    s[2] = LINK_MSG_PING;
    TEST_ASSERT_EQUAL_INT(LINK_OK, link_can_tx_init(&tx, LINK_CAN_NODE_HOST));
    TEST_ASSERT_EQUAL_INT(LINK_ERR_TOO_LONG, link_can_tx_start(&tx, s, LINK_MAX_ENCODED + 1u));
    TEST_ASSERT_EQUAL_INT(LINK_OK, link_can_tx_start(&tx, s, LINK_MAX_ENCODED));
    TEST_ASSERT_EQUAL_UINT((LINK_MAX_ENCODED + 5u) / 6u, link_can_tx_remaining(&tx));
    while (link_can_tx_next(&tx, &f)) count++;
    TEST_ASSERT_EQUAL_UINT((LINK_MAX_ENCODED + 5u) / 6u, count);
    TEST_ASSERT_EQUAL_UINT8(0x11u, f.data[2 + (LINK_MAX_ENCODED - 1u) % 6u]); /* the last byte sent */
}

/* Invariant: a start abandons the frame before it, wherever that one stood: a refused start
 * leaves nothing to send, and the next frame is sent from its own first byte, segment 0. */
static void test_start_abandons_previous_frame(void)
{
    static uint8_t a[40], b[20];
    static const uint8_t delims[2] = {0, 0};
    link_can_frame_t f;
    memset(a, 0x22, sizeof a);
    a[0] = 0xFFu;
    a[2] = LINK_MSG_PING;
    memset(b, 0x33, sizeof b);
    b[0] = 0xFFu;
    b[2] = LINK_MSG_PONG;
    TEST_ASSERT_EQUAL_INT(LINK_OK, link_can_tx_init(&tx, LINK_CAN_NODE_HOST));
    TEST_ASSERT_EQUAL_INT(LINK_OK, link_can_tx_start(&tx, a, sizeof a));
    TEST_ASSERT_TRUE(link_can_tx_next(&tx, &f));
    TEST_ASSERT_TRUE(link_can_tx_next(&tx, &f));
    TEST_ASSERT_EQUAL_INT(LINK_ERR_BAD_LENGTH, link_can_tx_start(&tx, delims, sizeof delims));
    TEST_ASSERT_EQUAL_UINT(0u, link_can_tx_remaining(&tx));
    TEST_ASSERT_FALSE(link_can_tx_next(&tx, &f));
    TEST_ASSERT_EQUAL_INT(LINK_OK, link_can_tx_start(&tx, a, sizeof a));
    TEST_ASSERT_TRUE(link_can_tx_next(&tx, &f));
    TEST_ASSERT_EQUAL_INT(LINK_OK, link_can_tx_start(&tx, b, sizeof b));
    TEST_ASSERT_EQUAL_UINT((sizeof b + 5u) / 6u, link_can_tx_remaining(&tx));
    TEST_ASSERT_TRUE(link_can_tx_next(&tx, &f));
    TEST_ASSERT_EQUAL_HEX16(link_can_id(LINK_CAN_NODE_HOST, LINK_MSG_PONG), f.id);
    TEST_ASSERT_EQUAL_HEX8(0u, f.data[0]);           /* segment index 0 (low byte) */
    TEST_ASSERT_EQUAL_HEX8(0u, f.data[1] & 0x07u);   /* segment index 0 (high bits) */
    TEST_ASSERT_EQUAL_MEMORY(b, f.data + 2, 6);
}

/* Invariant: the type is read as raw[1], wire[2], only when the first COBS block holds it (code
 * byte wire[0] >= 3) and the stream has three bytes: {3, x, PING} (three bytes, the shortest
 * stream with a type) starts and goes as one segment; {2, x, PING} (wire[2] is the next block's
 * code, not the type) and {3, PING} (two bytes; the byte after them is not read) are UNKNOWN_TYPE. */
static void test_type_read_only_from_the_first_block(void)
{
    static const uint8_t shortest[3] = {3u, 0x01u, LINK_MSG_PING}, one_byte_block[3] = {2u, 0x01u, LINK_MSG_PING};
    static const uint8_t two_bytes[3] = {3u, 0x01u, LINK_MSG_PING}; /* only 2 of them passed */
    link_can_frame_t f;
    TEST_ASSERT_EQUAL_INT(LINK_OK, link_can_tx_init(&tx, LINK_CAN_NODE_HOST));
    TEST_ASSERT_EQUAL_INT(LINK_OK, link_can_tx_start(&tx, shortest, sizeof shortest));
    TEST_ASSERT_EQUAL_UINT(1u, link_can_tx_remaining(&tx));
    TEST_ASSERT_TRUE(link_can_tx_next(&tx, &f));
    TEST_ASSERT_EQUAL_HEX16(link_can_id(LINK_CAN_NODE_HOST, LINK_MSG_PING), f.id);
    TEST_ASSERT_EQUAL_HEX8(0x80u, f.data[1] & 0x80u); /* the last (only) segment */
    TEST_ASSERT_EQUAL_MEMORY(shortest, f.data + 2, 3);
    TEST_ASSERT_EQUAL_HEX8(0u, f.data[5]);            /* padding */
    TEST_ASSERT_FALSE(link_can_tx_next(&tx, &f));
    TEST_ASSERT_EQUAL_INT(LINK_ERR_UNKNOWN_TYPE, link_can_tx_start(&tx, one_byte_block, sizeof one_byte_block));
    TEST_ASSERT_EQUAL_INT(LINK_ERR_UNKNOWN_TYPE, link_can_tx_start(&tx, two_bytes, 2u));
    TEST_ASSERT_EQUAL_UINT(0u, link_can_tx_remaining(&tx));
}

/* One hand-made segment from the host (as link_can_tx_next lays it out) into rx. */
static link_reason_t push_segment(uint16_t idx, uint8_t transfer, bool last, uint8_t fill, uint8_t dlc)
{
    uint8_t d[16];
    const uint8_t *out;
    size_t len;
    uint16_t head = (uint16_t)((idx & 0x7FFu) | ((uint16_t)transfer << 11) | (last ? 0x8000u : 0u));
    memset(d, fill, sizeof d);
    d[0] = (uint8_t)head;
    d[1] = (uint8_t)(head >> 8);
    return link_can_rx_push(&rx, link_can_id(LINK_CAN_NODE_HOST, LINK_MSG_FORCE_BATCH), d, dlc, &out, &len);
}

/* Invariant: both inits define every byte of their state whatever it held (a reused rx or tx
 * starts as a fresh one). */
static void test_inits_define_every_byte(void)
{
    ASSERT_INIT_DEFINES_EVERY_BYTE(link_can_rx_t, (void)link_can_rx_init(x, LINK_CAN_NODE_CONTROLLER));
    ASSERT_INIT_DEFINES_EVERY_BYTE(link_can_tx_t, (void)link_can_tx_init(x, LINK_CAN_NODE_HOST));
}

/* Invariant: the segment header's fields are read at their bits: the 11-bit index (a segment
 * numbered 512 or 1024 is not segment 0), the 4-bit transfer (transfer 8 is not transfer 0,
 * and a lower transfer is as foreign as a higher one), the last flag in bit 15 only (transfer
 * 8's bit 14 is not it). */
static void test_segment_header_fields_at_their_bits(void)
{
    TEST_ASSERT_EQUAL_INT(LINK_OK, link_can_rx_init(&rx, LINK_CAN_NODE_CONTROLLER));
    TEST_ASSERT_EQUAL_INT(LINK_ERR_BAD_SEGMENT, push_segment(512u, 0u, false, 0x11u, 8u)); /* nothing open */
    TEST_ASSERT_EQUAL_INT(LINK_OK, link_can_rx_init(&rx, LINK_CAN_NODE_CONTROLLER));
    TEST_ASSERT_EQUAL_INT(LINK_ERR_BAD_SEGMENT, push_segment(1024u, 0u, false, 0x11u, 8u));
    TEST_ASSERT_EQUAL_INT(LINK_OK, link_can_rx_init(&rx, LINK_CAN_NODE_CONTROLLER));
    TEST_ASSERT_EQUAL_INT(LINK_PENDING, push_segment(0u, 0u, false, 0x11u, 8u));
    TEST_ASSERT_EQUAL_INT(LINK_ERR_BAD_SEGMENT, push_segment(1u, 8u, false, 0x11u, 8u)); /* another transfer */
    TEST_ASSERT_EQUAL_INT(LINK_OK, link_can_rx_init(&rx, LINK_CAN_NODE_CONTROLLER));
    TEST_ASSERT_EQUAL_INT(LINK_PENDING, push_segment(0u, 5u, false, 0x11u, 8u));
    TEST_ASSERT_EQUAL_INT(LINK_ERR_BAD_SEGMENT, push_segment(1u, 4u, false, 0x11u, 8u)); /* a lower transfer */
    TEST_ASSERT_EQUAL_INT(LINK_OK, link_can_rx_init(&rx, LINK_CAN_NODE_CONTROLLER));
    TEST_ASSERT_EQUAL_INT(LINK_PENDING, push_segment(0u, 8u, false, 0x11u, 8u)); /* not last: no delimiter sought */
    TEST_ASSERT_EQUAL_INT(LINK_PENDING, push_segment(1u, 8u, false, 0x11u, 8u));
}

/* Invariant: a peer's CAN frame whose dlc is not 8 is no segment: refused as BAD_LENGTH, and it
 * changes nothing, so the transfer in progress completes with its next segment. Guards: a short
 * frame read as a zero-padded segment 0 (dlc < 2: header 0), which abandoned the open transfer. */
static void test_wrong_dlc_refused_and_changes_nothing(void)
{
    static const uint8_t dlcs[] = {0u, 1u, 2u, 7u, 9u, 64u};
    TEST_ASSERT_EQUAL_INT(LINK_OK, link_can_rx_init(&rx, LINK_CAN_NODE_CONTROLLER));
    TEST_ASSERT_EQUAL_INT(LINK_PENDING, push_segment(0u, 3u, false, 0x11u, 8u));
    for (unsigned k = 0; k < sizeof dlcs; k++) {
        TEST_ASSERT_EQUAL_INT(LINK_ERR_BAD_LENGTH, push_segment(0u, 0u, true, 0x00u, dlcs[k]));
        TEST_ASSERT_EQUAL_INT(LINK_ERR_BAD_LENGTH, push_segment(1u, 3u, true, 0x00u, dlcs[k]));
    }
    TEST_ASSERT_EQUAL_INT(LINK_OK, push_segment(1u, 3u, true, 0x00u, 8u)); /* the open one completes */
}

/* Invariant: a transfer is taken up to LINK_CAN_RX_CAP bytes (LINK_MAX_ENCODED and one segment):
 * its 343rd segment still fits, the 344th is TOO_LONG. */
static void test_reassembly_cap_at_its_edge(void)
{
    unsigned i, fits = LINK_CAN_RX_CAP / LINK_CAN_SEGMENT_BYTES;
    TEST_ASSERT_EQUAL_UINT(343u, fits);
    TEST_ASSERT_EQUAL_INT(LINK_OK, link_can_rx_init(&rx, LINK_CAN_NODE_CONTROLLER));
    for (i = 0; i < fits; i++) TEST_ASSERT_EQUAL_INT(LINK_PENDING, push_segment((uint16_t)i, 3u, false, 0x11u, 8u));
    TEST_ASSERT_EQUAL_INT(LINK_ERR_TOO_LONG, push_segment((uint16_t)fits, 3u, false, 0x11u, 8u));
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_segments_equal_python);
    RUN_TEST(test_reassembly_equals_python);
    RUN_TEST(test_batch_round_trip_over_can);
    RUN_TEST(test_ids_and_bad_input);
    RUN_TEST(test_id_ranges_at_their_edges);
    RUN_TEST(test_overlong_stream_refused);
    RUN_TEST(test_stream_length_at_its_edge);
    RUN_TEST(test_start_abandons_previous_frame);
    RUN_TEST(test_type_read_only_from_the_first_block);
    RUN_TEST(test_inits_define_every_byte);
    RUN_TEST(test_segment_header_fields_at_their_bits);
    RUN_TEST(test_wrong_dlc_refused_and_changes_nothing);
    RUN_TEST(test_reassembly_cap_at_its_edge);
    UNITY_END();
    return 0;
}
