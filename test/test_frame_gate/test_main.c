/* Unity tests of lib/frame_gate: only whole, valid (and, for commands, authenticated) frames pass. */
#include <string.h>

#include "frame_gate.h"
#include "link.h"
#include "unity.h"
#include "../helpers/init_check.h"

static const uint8_t KEY[16] = {9, 8, 7, 6, 5, 4, 3, 2, 1, 2, 3, 4, 5, 6, 7, 8};
static link_auth_t auth;
static frame_gate_t g;
static link_tx_t signed_tx, plain_tx;
static uint8_t buf[LINK_MAX_ENCODED];
static uint8_t out[4 * LINK_MAX_ENCODED];
static size_t out_len;
static unsigned released;

void setUp(void)
{
    TEST_ASSERT_EQUAL_INT(LINK_OK, link_auth_init(&auth, KEY, sizeof KEY, 77u));
    link_rx_config_t cfg = {&auth, 0u};
    frame_gate_init(&g, &cfg);
    link_tx_init(&signed_tx, &auth, 1u);
    link_tx_init(&plain_tx, NULL, 1u);
    out_len = 0;
    released = 0;
}
void tearDown(void) {}

/* Feeds bytes; appends whatever the gate releases to out. */
static link_reason_t feed(const uint8_t *p, size_t n)
{
    link_reason_t last = LINK_PENDING, r;
    for (size_t i = 0; i < n; i++) {
        size_t k = frame_gate_feed(&g, p[i], &r);
        if (r != LINK_PENDING) last = r;
        if (k) {
            memcpy(out + out_len, g.buf, k);
            out_len += k;
            released++;
        }
    }
    return last;
}

static size_t ping(link_tx_t *tx, uint64_t t)
{
    link_ping_t p = {t};
    return link_encode_ping(tx, &p, buf, sizeof buf);
}

static size_t safe_hold(link_tx_t *tx)
{
    link_safe_hold_t h = {1u, 0u};
    return link_encode_safe_hold(tx, &h, buf, sizeof buf);
}

/* Invariant: a valid frame comes out byte for byte as it went in, delimiter included. */
static void test_valid_frame_passes_unchanged(void)
{
    size_t n = ping(&plain_tx, 42u);
    TEST_ASSERT_EQUAL_INT(LINK_OK, feed(buf, n));
    TEST_ASSERT_EQUAL_UINT(1u, released);
    TEST_ASSERT_EQUAL_UINT(n, out_len);
    TEST_ASSERT_EQUAL_MEMORY(buf, out, n);
    TEST_ASSERT_EQUAL_UINT32(1u, g.stats.passed);
}

/* Invariant: garbage before a frame is dropped at its delimiter and counted; the frame after it passes. */
static void test_garbage_dropped_then_resync(void)
{
    const uint8_t junk[] = {0x13, 0x37, 0x42, 0x00};
    TEST_ASSERT_TRUE(feed(junk, sizeof junk) != LINK_OK);
    TEST_ASSERT_EQUAL_UINT(0u, released);
    TEST_ASSERT_EQUAL_UINT32(1u, g.stats.dropped);
    size_t n = ping(&plain_tx, 1u);
    TEST_ASSERT_EQUAL_INT(LINK_OK, feed(buf, n));
    TEST_ASSERT_EQUAL_UINT(1u, released);
    TEST_ASSERT_EQUAL_MEMORY(buf, out, n);
}

/* Invariant: a frame with one flipped bit never passes (BAD_CRC), so the UART never sees it. */
static void test_corrupt_frame_dropped(void)
{
    size_t n = ping(&plain_tx, 1u);
    buf[n / 2] ^= 0x04u;
    if (buf[n / 2] == 0u) buf[n / 2] = 0x01u;
    TEST_ASSERT_TRUE(feed(buf, n) != LINK_OK);
    TEST_ASSERT_EQUAL_UINT(0u, released);
}

/* Invariant: an unsigned command is dropped (MAC_REQUIRED); a command signed with another session is
 * dropped (BAD_MAC); the correctly signed one passes; its replay is dropped (STALE_SEQUENCE). */
static void test_commands_need_mac_and_fresh_seq(void)
{
    link_auth_t other;
    link_tx_t other_tx;
    TEST_ASSERT_EQUAL_INT(LINK_OK, link_auth_init(&other, KEY, sizeof KEY, 78u));
    link_tx_init(&other_tx, &other, 50u);
    size_t n = safe_hold(&plain_tx);
    TEST_ASSERT_EQUAL_INT(LINK_ERR_MAC_REQUIRED, feed(buf, n));
    n = safe_hold(&other_tx);
    TEST_ASSERT_EQUAL_INT(LINK_ERR_BAD_MAC, feed(buf, n));
    n = safe_hold(&signed_tx);
    TEST_ASSERT_EQUAL_INT(LINK_OK, feed(buf, n));
    TEST_ASSERT_EQUAL_INT(LINK_ERR_STALE_SEQUENCE, feed(buf, n));
    TEST_ASSERT_EQUAL_UINT(1u, released);
    TEST_ASSERT_EQUAL_UINT32(1u, g.stats.by_reason[LINK_ERR_MAC_REQUIRED]);
    TEST_ASSERT_EQUAL_UINT32(1u, g.stats.by_reason[LINK_ERR_BAD_MAC]);
    TEST_ASSERT_EQUAL_UINT32(1u, g.stats.by_reason[LINK_ERR_STALE_SEQUENCE]);
}

/* Invariant: a run of bytes longer than any frame is dropped whole (TOO_LONG), never forwarded in part. */
static void test_overlong_dropped_whole(void)
{
    static uint8_t big[LINK_MAX_ENCODED + 50];
    memset(big, 0x11, sizeof big);
    big[sizeof big - 1] = 0u;
    TEST_ASSERT_EQUAL_INT(LINK_ERR_TOO_LONG, feed(big, sizeof big));
    TEST_ASSERT_EQUAL_UINT(0u, released);
    size_t n = ping(&plain_tx, 3u);
    TEST_ASSERT_EQUAL_INT(LINK_OK, feed(buf, n));
    TEST_ASSERT_EQUAL_UINT(1u, released);
}

/* Invariant: the reason pointer is optional: a gate fed with NULL drops and passes as with one. */
static void test_null_reason_pointer_accepted(void)
{
    const uint8_t junk[] = {0x13, 0x37, 0x00};
    for (size_t i = 0; i < sizeof junk; i++) TEST_ASSERT_EQUAL_UINT(0u, frame_gate_feed(&g, junk[i], NULL));
    TEST_ASSERT_EQUAL_UINT32(1u, g.stats.dropped);
    size_t n = ping(&plain_tx, 2u), k = 0;
    for (size_t i = 0; i < n; i++) k = frame_gate_feed(&g, buf[i], NULL);
    TEST_ASSERT_EQUAL_UINT(n, k);
}

/* Invariant: idle delimiters between frames are neither forwarded nor counted as drops. */
static void test_idle_delimiters_ignored(void)
{
    const uint8_t idle[] = {0, 0, 0};
    feed(idle, sizeof idle);
    TEST_ASSERT_EQUAL_UINT(0u, released);
    TEST_ASSERT_EQUAL_UINT32(0u, g.stats.dropped);
}

/* Invariant: a PONG that announces a new session re-keys the gate's auth (once) and restarts the
 * host-to-controller gate's window; its seq_top raises that window (the gate then refuses what the
 * controller would); other frames change nothing. */
static void test_follows_pong(void)
{
    static frame_gate_t down;
    link_rx_config_t down_cfg = {NULL, 0u};
    frame_gate_init(&down, &down_cfg);
    link_tx_init(&signed_tx, &auth, 5u);
    size_t n = safe_hold(&signed_tx);                 /* the up gate has seen seq 5 in session 77 */
    TEST_ASSERT_EQUAL_INT(LINK_OK, feed(buf, n));
    link_pong_t p = {1u, 2u, 3u, 0xABCDu, 40000u, 0u};
    n = link_encode_pong(&plain_tx, &p, buf, sizeof buf);
    size_t k = 0;
    for (size_t i = 0; i < n; i++) k = frame_gate_feed(&down, buf[i], NULL);
    TEST_ASSERT_TRUE(k > 0u);
    TEST_ASSERT_TRUE(frame_gate_follow_pong(&down, &auth, &g));
    TEST_ASSERT_EQUAL_UINT32(0xABCDu, auth.session);
    TEST_ASSERT_EQUAL_UINT32(40000u, link_replay_top(&g.dec.replay));
    TEST_ASSERT_FALSE(frame_gate_follow_pong(&down, &auth, &g)); /* same session: nothing new */
    link_tx_init(&signed_tx, &auth, 40000u);
    n = safe_hold(&signed_tx);
    TEST_ASSERT_EQUAL_INT(LINK_ERR_STALE_SEQUENCE, feed(buf, n)); /* the controller has it already */
    n = safe_hold(&signed_tx);
    TEST_ASSERT_EQUAL_INT(LINK_OK, feed(buf, n));
    n = ping(&plain_tx, 9u);
    for (size_t i = 0; i < n; i++) frame_gate_feed(&down, buf[i], NULL);
    TEST_ASSERT_FALSE(frame_gate_follow_pong(&down, &auth, &g));
    TEST_ASSERT_EQUAL_UINT32(40001u, link_replay_top(&g.dec.replay));
}

/* Invariant: after a new session the replay window restarts, so a host that restarts its numbering is
 * accepted, while within a session an old number stays refused. */
static void test_new_session_restarts_replay(void)
{
    size_t n = safe_hold(&signed_tx);
    TEST_ASSERT_EQUAL_INT(LINK_OK, feed(buf, n));
    link_tx_init(&signed_tx, &auth, 1u);
    n = safe_hold(&signed_tx);
    TEST_ASSERT_EQUAL_INT(LINK_ERR_STALE_SEQUENCE, feed(buf, n));
    frame_gate_new_session(&g);
    TEST_ASSERT_EQUAL_INT(LINK_OK, feed(buf, n));
}

/* Feeds bytes into another gate (the controller-to-host direction). */
static void feed_down(frame_gate_t *down, const uint8_t *p, size_t n)
{
    for (size_t i = 0; i < n; i++) frame_gate_feed(down, p[i], NULL);
}

/* A PONG payload (32 bytes, the wire layout link_parse_pong reads). */
static void pong_payload(uint8_t *pl, uint32_t session, uint32_t seq_top)
{
    memset(pl, 0x01, 20);                        /* host time, device time, tick: any */
    for (int i = 0; i < 4; i++) pl[20 + i] = (uint8_t)(session >> (8 * i));
    for (int i = 0; i < 4; i++) pl[24 + i] = (uint8_t)(seq_top >> (8 * i));
    memset(pl + 28, 0x02, 4);                    /* batch_top: not the gate's business */
}

/* Invariant: every byte fed is counted, delimiters and dropped bytes included. */
static void test_counts_every_byte(void)
{
    const uint8_t junk[] = {0, 0x13, 0x37, 0, 0};
    feed(junk, sizeof junk);
    size_t n = ping(&plain_tx, 5u);
    feed(buf, n);
    TEST_ASSERT_EQUAL_UINT32(sizeof junk + n, g.stats.bytes_in);
    TEST_ASSERT_EQUAL_UINT32(1u, g.stats.passed);
    TEST_ASSERT_EQUAL_UINT32(1u, g.stats.dropped);
}

/* Invariant (bounded memory): however long a run without a delimiter, the gate's buffered length never
 * passes the end of its buffer; the run is then dropped as TOO_LONG, once. */
static void test_buffer_index_never_passes_its_end(void)
{
    for (size_t i = 0; i < sizeof g.buf + 10u; i++) {
        link_reason_t r;
        TEST_ASSERT_EQUAL_UINT(0u, frame_gate_feed(&g, 0x22u, &r));
        TEST_ASSERT_TRUE(g.len <= sizeof g.buf);
    }
    TEST_ASSERT_EQUAL_UINT(sizeof g.buf, g.len);
    link_reason_t r;
    TEST_ASSERT_EQUAL_UINT(0u, frame_gate_feed(&g, 0u, &r));
    TEST_ASSERT_EQUAL_INT(LINK_ERR_TOO_LONG, r);
    TEST_ASSERT_EQUAL_UINT32(1u, g.stats.by_reason[LINK_ERR_TOO_LONG]);
    TEST_ASSERT_EQUAL_UINT32(1u, g.stats.dropped);
}

/* Invariant: a released frame ends with its own 0x00 delimiter, even where a longer dropped run left
 * other bytes in the buffer. */
static void test_released_frame_ends_with_delimiter_after_longer_drop(void)
{
    static uint8_t junk[200];
    memset(junk, 0x5A, sizeof junk);
    junk[sizeof junk - 1] = 0u;
    feed(junk, sizeof junk);
    size_t n = ping(&plain_tx, 6u);
    TEST_ASSERT_TRUE(n < sizeof junk);
    TEST_ASSERT_EQUAL_INT(LINK_OK, feed(buf, n));
    TEST_ASSERT_EQUAL_UINT(n, out_len);
    TEST_ASSERT_EQUAL_UINT8(0u, out[n - 1]);
    TEST_ASSERT_EQUAL_MEMORY(buf, out, n);
}

/* Invariant: the largest frame the protocol has (a signed 100-point batch) passes whole, byte for byte. */
static void test_largest_frame_passes_whole(void)
{
    static link_force_batch_t b;
    memset(&b, 0, sizeof b);
    b.batch_id = 0x01010101u;
    b.start_tick = 0x01010101u;
    b.period_ms = LINK_BATCH_PERIOD_MS;
    b.n_points = LINK_BATCH_MAX_POINTS;
    for (unsigned i = 0; i < LINK_BATCH_MAX_POINTS; i++)
        for (unsigned m = 0; m < LINK_MOTORS; m++) b.force_n[i][m] = 1.1f; /* 0x3F8CCCCD: no zero bytes, so COBS adds the most */
    link_tx_init(&signed_tx, &auth, 0x0101u);
    size_t n = link_encode_force_batch(&signed_tx, &b, 100.0f, buf, sizeof buf);
    TEST_ASSERT_TRUE(n + 4u > LINK_MAX_ENCODED); /* within the few bytes the header's zeros save */
    TEST_ASSERT_EQUAL_INT(LINK_OK, feed(buf, n));
    TEST_ASSERT_EQUAL_UINT(n, out_len);
    TEST_ASSERT_EQUAL_MEMORY(buf, out, n);
}

/* Invariant: the last reason code (LINK_REASON_LAST, SEQUENCE_JUMP) is counted like any other. */
static void test_last_reason_counted(void)
{
    link_tx_init(&signed_tx, &auth, LINK_SEQ_MAX_JUMP + 1u); /* above 0 by more than the jump: refused */
    size_t n = safe_hold(&signed_tx);
    TEST_ASSERT_EQUAL_INT(LINK_ERR_SEQUENCE_JUMP, feed(buf, n));
    TEST_ASSERT_EQUAL_UINT32(1u, g.stats.by_reason[LINK_REASON_LAST]);
    TEST_ASSERT_EQUAL_UINT32(1u, g.stats.dropped);
}

/* Invariant: only a valid PONG is followed: a frame of another type with a PONG's payload, or a PONG of
 * the wrong length, changes neither the session nor the window. */
static void test_only_valid_pong_followed(void)
{
    static frame_gate_t down;
    link_rx_config_t down_cfg = {NULL, 0u};
    frame_gate_init(&down, &down_cfg);
    uint8_t pl[32];
    pong_payload(pl, 0x5555u, 900u);
    size_t n = link_encode_frame(&plain_tx, LINK_MSG_ACK, pl, sizeof pl, buf, sizeof buf);
    TEST_ASSERT_TRUE(n > 0u);
    feed_down(&down, buf, n);
    TEST_ASSERT_EQUAL_UINT8(LINK_MSG_ACK, down.frame.type);
    TEST_ASSERT_FALSE(frame_gate_follow_pong(&down, &auth, &g));
    n = link_encode_frame(&plain_tx, LINK_MSG_PONG, pl, sizeof pl - 1u, buf, sizeof buf);
    TEST_ASSERT_TRUE(n > 0u);
    feed_down(&down, buf, n);
    TEST_ASSERT_EQUAL_UINT8(LINK_MSG_PONG, down.frame.type);
    TEST_ASSERT_FALSE(frame_gate_follow_pong(&down, &auth, &g));
    TEST_ASSERT_EQUAL_UINT32(77u, auth.session);
    TEST_ASSERT_EQUAL_UINT32(0u, link_replay_top(&g.dec.replay));
}

/* Invariant: a session id lower than the current one is a new session too (ids are random, not rising),
 * and a new session whose controller has accepted nothing (seq_top 0) lets the host start again at 1. */
static void test_lower_session_is_new_and_restarts_window(void)
{
    static frame_gate_t down;
    link_rx_config_t down_cfg = {NULL, 0u};
    frame_gate_init(&down, &down_cfg);
    link_tx_init(&signed_tx, &auth, 5u);
    size_t n = safe_hold(&signed_tx);
    TEST_ASSERT_EQUAL_INT(LINK_OK, feed(buf, n));   /* up gate's window: top 5 in session 77 */
    link_pong_t p = {1u, 2u, 3u, 12u, 0u, 0u};
    n = link_encode_pong(&plain_tx, &p, buf, sizeof buf);
    feed_down(&down, buf, n);
    TEST_ASSERT_TRUE(frame_gate_follow_pong(&down, &auth, &g));
    TEST_ASSERT_EQUAL_UINT32(12u, auth.session);
    TEST_ASSERT_EQUAL_UINT32(0u, link_replay_top(&g.dec.replay));
    link_tx_init(&signed_tx, &auth, 1u);
    n = safe_hold(&signed_tx);
    TEST_ASSERT_EQUAL_INT(LINK_OK, feed(buf, n));
}

/* Invariant: a PONG of the session already known never reopens the window: a frame accepted after the
 * first PONG stays refused after the same PONG comes again (else the bridge would pass a replay). */
static void test_repeated_pong_keeps_window(void)
{
    static frame_gate_t down;
    link_rx_config_t down_cfg = {NULL, 0u};
    frame_gate_init(&down, &down_cfg);
    link_pong_t p = {1u, 2u, 3u, 77u, 100u, 0u};
    size_t pn = link_encode_pong(&plain_tx, &p, buf, sizeof buf);
    feed_down(&down, buf, pn);
    TEST_ASSERT_FALSE(frame_gate_follow_pong(&down, &auth, &g)); /* session 77 already */
    link_tx_init(&signed_tx, &auth, 101u);
    size_t n = safe_hold(&signed_tx);
    static uint8_t cmd[LINK_MAX_ENCODED];
    memcpy(cmd, buf, n);
    TEST_ASSERT_EQUAL_INT(LINK_OK, feed(cmd, n));
    TEST_ASSERT_FALSE(frame_gate_follow_pong(&down, &auth, &g)); /* the same PONG again */
    TEST_ASSERT_EQUAL_UINT32(101u, link_replay_top(&g.dec.replay));
    TEST_ASSERT_EQUAL_INT(LINK_ERR_STALE_SEQUENCE, feed(cmd, n));
}

/* Guards: an init leaving a field (or padding) of the gate to whatever memory held. */
static void test_init_sets_every_field(void)
{
    link_rx_config_t cfg = {&auth, 0u};
    ASSERT_INIT_DEFINES_EVERY_BYTE(frame_gate_t, frame_gate_init(x, &cfg));
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_valid_frame_passes_unchanged);
    RUN_TEST(test_garbage_dropped_then_resync);
    RUN_TEST(test_corrupt_frame_dropped);
    RUN_TEST(test_commands_need_mac_and_fresh_seq);
    RUN_TEST(test_overlong_dropped_whole);
    RUN_TEST(test_idle_delimiters_ignored);
    RUN_TEST(test_follows_pong);
    RUN_TEST(test_new_session_restarts_replay);
    RUN_TEST(test_counts_every_byte);
    RUN_TEST(test_null_reason_pointer_accepted);
    RUN_TEST(test_buffer_index_never_passes_its_end);
    RUN_TEST(test_released_frame_ends_with_delimiter_after_longer_drop);
    RUN_TEST(test_largest_frame_passes_whole);
    RUN_TEST(test_last_reason_counted);
    RUN_TEST(test_only_valid_pong_followed);
    RUN_TEST(test_lower_session_is_new_and_restarts_window);
    RUN_TEST(test_repeated_pong_keeps_window);
    RUN_TEST(test_init_sets_every_field);
    UNITY_END();
    return 0;
}
