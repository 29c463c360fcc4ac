/* Unity tests of lib/mc_link: the controller's end of the link, between lib/link and lib/mc_core. */
#include <math.h>
#include <stddef.h>
#include <string.h>

#include "link.h"
#include "mc_core.h"
#include "mc_hal.h"
#include "mc_link.h"
#include "mc_link_params.h"
#include "unity.h"

static const uint8_t KEY[16] = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16};
#define SESSION 0xC0FFEEu

static mc_core_t core;
static mc_link_t ml;
static link_auth_t host_auth;
static link_tx_t host_tx;        /* signed host frames */
static link_tx_t plain_tx;       /* unsigned host frames */
static link_decoder_t answers;   /* host side: decodes what the controller sent */
static uint8_t wire[8 * LINK_MAX_ENCODED];
static size_t wire_len;
static link_frame_t frame;
static uint8_t buf[LINK_MAX_ENCODED];
static link_force_batch_t batch;

static void capture(void *ctx, const uint8_t *bytes, size_t len)
{
    (void)ctx;
    TEST_ASSERT_TRUE(wire_len + len <= sizeof wire);
    memcpy(wire + wire_len, bytes, len);
    wire_len += len;
}

static void start(bool allow_unauth)
{
    TEST_ASSERT_EQUAL_INT(MC_CONFIG_OK, mc_core_init(&core, NULL));
    TEST_ASSERT_EQUAL_INT(LINK_OK, mc_link_init(&ml, &core, KEY, sizeof KEY, SESSION, allow_unauth, capture, NULL));
    TEST_ASSERT_EQUAL_INT(LINK_OK, link_auth_init(&host_auth, KEY, sizeof KEY, SESSION));
    link_tx_init(&host_tx, &host_auth, 1u);
    link_tx_init(&plain_tx, NULL, 1000u);
    link_rx_config_t cfg = {NULL, 0u};
    link_decoder_init(&answers, &cfg);
    wire_len = 0;
}

void setUp(void) { start(false); }
void tearDown(void) {}

/* Decodes the n-th frame the controller sent into frame; returns its type. */
static uint8_t answer(unsigned n)
{
    unsigned seen = 0;
    link_decoder_init(&answers, &(link_rx_config_t){NULL, 0u});
    for (size_t i = 0; i < wire_len; i++) {
        link_reason_t r = link_decoder_feed(&answers, wire[i], &frame);
        if (r == LINK_PENDING) continue;
        TEST_ASSERT_EQUAL_INT(LINK_OK, r);
        if (seen++ == n) return frame.type;
    }
    TEST_FAIL_MESSAGE("fewer answers than expected");
    return 0;
}

static unsigned answers_count(void)
{
    unsigned n = 0;
    link_decoder_init(&answers, &(link_rx_config_t){NULL, 0u});
    for (size_t i = 0; i < wire_len; i++)
        if (link_decoder_feed(&answers, wire[i], &frame) == LINK_OK) n++;
    return n;
}

static link_ack_t last_ack(void)
{
    link_ack_t a;
    TEST_ASSERT_EQUAL_UINT8(LINK_MSG_ACK, answer(answers_count() - 1u));
    TEST_ASSERT_EQUAL_INT(LINK_OK, link_parse_ack(&frame, &a));
    return a;
}

static void fill_batch(uint32_t id, uint32_t start_tick, float f)
{
    memset(&batch, 0, sizeof batch);
    batch.batch_id = id;
    batch.start_tick = start_tick;
    batch.period_ms = LINK_BATCH_PERIOD_MS;
    batch.n_points = LINK_BATCH_MAX_POINTS;
    for (unsigned i = 0; i < LINK_BATCH_MAX_POINTS; i++)
        for (unsigned m = 0; m < LINK_MOTORS; m++) batch.force_n[i][m] = f + (float)i;
}

static void send_batch(link_tx_t *tx)
{
    size_t n = link_encode_force_batch(tx, &batch, 3000.0f, buf, sizeof buf);
    TEST_ASSERT_TRUE(n > 0);
    mc_link_feed(&ml, buf, n);
}

static void tick(unsigned n)
{
    static const uint16_t mid[MC_NUM_MOTORS] = {2048, 2048, 2048, 2048, 2048};
    mc_outputs_t out;
    while (n--) mc_core_tick(&core, mid, &out);
}

/* Invariant: a PING is answered with a PONG that echoes the host time and names the session and tick. */
static void test_ping_answered_with_pong(void)
{
    link_ping_t p = {123456789ull};
    tick(3);
    size_t n = link_encode_ping(&plain_tx, &p, buf, sizeof buf);
    mc_link_feed(&ml, buf, n);
    TEST_ASSERT_EQUAL_UINT8(LINK_MSG_PONG, answer(0));
    link_pong_t o;
    TEST_ASSERT_EQUAL_INT(LINK_OK, link_parse_pong(&frame, &o));
    TEST_ASSERT_EQUAL_UINT64(123456789ull, o.host_time_us);
    TEST_ASSERT_EQUAL_UINT32(SESSION, o.session);
    TEST_ASSERT_EQUAL_UINT32(3u, o.device_tick);
}

/* Invariant: a signed, valid batch reaches the core (ACK OK with its id) and applies from its start tick. */
static void test_signed_batch_accepted_and_applied(void)
{
    mc_telemetry_t t;
    fill_batch(7u, 2u, 800.0f);
    send_batch(&host_tx);
    link_ack_t a = last_ack();
    TEST_ASSERT_EQUAL_UINT8(LINK_OK, a.reason);
    TEST_ASSERT_EQUAL_UINT32(7u, a.batch_id);
    TEST_ASSERT_EQUAL_UINT8(LINK_MSG_FORCE_BATCH, a.acked_type);
    TEST_ASSERT_EQUAL_UINT32(1u, ml.stats.batches_accepted);
    tick(2);
    TEST_ASSERT_TRUE(mc_core_get_telemetry(&core, &t));
    TEST_ASSERT_EQUAL_UINT16(MC_NO_INDEX, t.batch_index); /* tick 1: not yet */
    tick(2);
    TEST_ASSERT_TRUE(mc_core_get_telemetry(&core, &t));
    TEST_ASSERT_EQUAL_UINT32(7u, t.batch_id);
    TEST_ASSERT_EQUAL_UINT16(1u, t.batch_index); /* tick 3 = start + 1 */
    TEST_ASSERT_EQUAL_FLOAT(801.0f, t.target_force_n[0]);
}

/* Invariant: on an authenticated link an unsigned batch is refused (MAC_REQUIRED) and nothing is applied. */
static void test_unsigned_batch_refused(void)
{
    mc_telemetry_t t;
    fill_batch(1u, 1u, 800.0f);
    send_batch(&plain_tx);
    link_ack_t a = last_ack();
    TEST_ASSERT_EQUAL_UINT8(LINK_ERR_MAC_REQUIRED, a.reason);
    TEST_ASSERT_EQUAL_UINT32(1u, ml.stats.rejects[LINK_ERR_MAC_REQUIRED]);
    tick(5);
    TEST_ASSERT_TRUE(mc_core_get_telemetry(&core, &t));
    TEST_ASSERT_EQUAL_UINT16(MC_NO_INDEX, t.batch_index);
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_IDLE, t.state);
}

/* Invariant: the bench mode takes unsigned commands, and says so in every telemetry frame. */
static void test_unauthenticated_mode_is_visible(void)
{
    start(true);
    fill_batch(1u, 1u, 800.0f);
    send_batch(&plain_tx);
    TEST_ASSERT_EQUAL_UINT8(LINK_OK, last_ack().reason);
    tick(1);
    TEST_ASSERT_TRUE(mc_link_send_telemetry(&ml, 42u));
    link_telemetry_t t;
    TEST_ASSERT_EQUAL_UINT8(LINK_MSG_TELEMETRY, answer(answers_count() - 1u));
    TEST_ASSERT_EQUAL_INT(LINK_OK, link_parse_telemetry(&frame, &t));
    TEST_ASSERT_EQUAL_HEX8(LINK_TELEM_UNAUTH_ALLOWED, t.link_flags);
}

/* Invariant: a replayed signed frame is refused as STALE_SEQUENCE; the first copy alone counts. */
static void test_replay_refused(void)
{
    fill_batch(3u, 5u, 700.0f);
    size_t n = link_encode_force_batch(&host_tx, &batch, 3000.0f, buf, sizeof buf);
    mc_link_feed(&ml, buf, n);
    TEST_ASSERT_EQUAL_UINT8(LINK_OK, last_ack().reason);
    mc_link_feed(&ml, buf, n);
    TEST_ASSERT_EQUAL_UINT8(LINK_ERR_STALE_SEQUENCE, last_ack().reason);
    TEST_ASSERT_EQUAL_UINT32(1u, ml.stats.batches_accepted);
}

/* Invariant: a core rejection is answered with the matching link reason (start tick in the past). */
static void test_core_rejection_named(void)
{
    tick(10);
    fill_batch(1u, 3u, 800.0f);
    send_batch(&host_tx);
    link_ack_t a = last_ack();
    TEST_ASSERT_EQUAL_UINT8(LINK_ERR_START_TICK_PAST, a.reason);
    TEST_ASSERT_EQUAL_UINT32(1u, a.batch_id);
    TEST_ASSERT_EQUAL_UINT32(0u, ml.stats.batches_accepted);
}

/* Invariant: every core submit status maps to a specific link reason, each of the core's own refusals
 * (fault, commanded hold, stale id, start too far) to a code of its own; only OK maps to LINK_OK. */
static void test_submit_reason_table(void)
{
    TEST_ASSERT_EQUAL_INT(LINK_OK, mc_link_submit_reason(MC_SUBMIT_OK));
    TEST_ASSERT_EQUAL_INT(LINK_ERR_BAD_LENGTH, mc_link_submit_reason(MC_SUBMIT_ERR_LENGTH));
    TEST_ASSERT_EQUAL_INT(LINK_ERR_NON_FINITE, mc_link_submit_reason(MC_SUBMIT_ERR_NON_FINITE));
    TEST_ASSERT_EQUAL_INT(LINK_ERR_OUT_OF_RANGE, mc_link_submit_reason(MC_SUBMIT_ERR_RANGE));
    TEST_ASSERT_EQUAL_INT(LINK_ERR_START_TICK_PAST, mc_link_submit_reason(MC_SUBMIT_ERR_START_PAST));
    TEST_ASSERT_EQUAL_INT(LINK_ERR_START_TICK_FAR, mc_link_submit_reason(MC_SUBMIT_ERR_START_FAR));
    TEST_ASSERT_EQUAL_INT(LINK_ERR_STALE_BATCH_ID, mc_link_submit_reason(MC_SUBMIT_ERR_STALE_ID));
    TEST_ASSERT_EQUAL_INT(LINK_ERR_BUFFER_BUSY, mc_link_submit_reason(MC_SUBMIT_ERR_BUSY));
    TEST_ASSERT_EQUAL_INT(LINK_ERR_SAFE_HOLD_ACTIVE, mc_link_submit_reason(MC_SUBMIT_ERR_SAFE_HOLD));
    TEST_ASSERT_EQUAL_INT(LINK_ERR_FAULT_LATCHED, mc_link_submit_reason(MC_SUBMIT_ERR_FAULT));
    TEST_ASSERT_EQUAL_INT(LINK_ERR_OUT_OF_RANGE, mc_link_submit_reason(MC_SUBMIT_ERR_NULL));
}

/* Invariant: over the link, a batch refused for a latched fault, a stale batch id or a start tick too
 * far ahead is answered with that reason (FAULT_LATCHED, STALE_BATCH_ID, START_TICK_FAR), not with a
 * neighbouring code, and is not accepted. */
static void test_core_refusals_named_over_the_link(void)
{
    fill_batch(5u, 2u, 800.0f);
    send_batch(&host_tx);
    TEST_ASSERT_EQUAL_UINT8(LINK_OK, last_ack().reason);
    fill_batch(5u, 3u, 800.0f); /* same id again */
    send_batch(&host_tx);
    TEST_ASSERT_EQUAL_UINT8(LINK_ERR_STALE_BATCH_ID, last_ack().reason);
    fill_batch(6u, mc_core_next_tick(&core) + core.cfg.max_lead_ticks + 1u, 800.0f);
    send_batch(&host_tx);
    TEST_ASSERT_EQUAL_UINT8(LINK_ERR_START_TICK_FAR, last_ack().reason);
    TEST_ASSERT_EQUAL_UINT32(1u, ml.stats.batches_accepted);

    /* Latch a fault: every sensor at the low rail with no drive (stuck sensor) for stuck_ticks. */
    start(false);
    static const uint16_t rail[MC_NUM_MOTORS] = {0, 0, 0, 0, 0};
    mc_outputs_t out;
    for (unsigned i = 0; i <= core.cfg.stuck_ticks; i++) mc_core_tick(&core, rail, &out);
    mc_telemetry_t t;
    TEST_ASSERT_TRUE(mc_core_get_telemetry(&core, &t));
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_FAULT, t.state);
    fill_batch(7u, mc_core_next_tick(&core) + 1u, 800.0f);
    send_batch(&host_tx);
    TEST_ASSERT_EQUAL_UINT8(LINK_ERR_FAULT_LATCHED, last_ack().reason);
    TEST_ASSERT_EQUAL_UINT32(0u, ml.stats.batches_accepted);
}

/* Invariant: a corrupted frame is answered with BAD_CRC naming no type or seq (its header is untrusted),
 * and the next good frame is still decoded (resync at the delimiter). */
static void test_corrupt_frame_answered_and_resynced(void)
{
    link_ping_t p = {5u};
    fill_batch(1u, 1u, 800.0f);
    size_t n = link_encode_force_batch(&host_tx, &batch, 3000.0f, buf, sizeof buf);
    buf[30] ^= 0x01u;
    mc_link_feed(&ml, buf, n);
    link_ack_t a = last_ack();
    TEST_ASSERT_EQUAL_UINT8(LINK_ERR_BAD_CRC, a.reason);
    TEST_ASSERT_EQUAL_UINT8(0u, a.acked_type);
    TEST_ASSERT_EQUAL_UINT32(0u, a.acked_seq);
    n = link_encode_ping(&plain_tx, &p, buf, sizeof buf);
    mc_link_feed(&ml, buf, n);
    TEST_ASSERT_EQUAL_UINT8(LINK_MSG_PONG, answer(1));
}

/* ---- the sequence and watchdog rules (docs/link-protocol.md, "Sequence rules") ---------------- */

static void send_hold(link_tx_t *tx, uint8_t hold)
{
    link_safe_hold_t h = {hold, 0u};
    mc_link_feed(&ml, buf, link_encode_safe_hold(tx, &h, buf, sizeof buf));
}

static void send_ping(link_tx_t *tx, uint64_t t)
{
    link_ping_t p = {t};
    mc_link_feed(&ml, buf, link_encode_ping(tx, &p, buf, sizeof buf));
}

/* Drives a full batch from tick 1 with a 300 ms link timeout (30 ticks), then, for 60 ticks, sends
 * a PING every 10 ticks with tx (signed or not). Returns the state at the end. */
static uint8_t drive_with_pings(link_tx_t *tx)
{
    mc_telemetry_t t;
    link_config_set_t s = {LINK_PARAM_LINK_TIMEOUT_MS, 300.0f};
    mc_link_feed(&ml, buf, link_encode_config_set(&host_tx, &s, buf, sizeof buf));
    tick(1);
    TEST_ASSERT_EQUAL_UINT32(30u, core.cfg.link_timeout_ticks);
    fill_batch(2u, 2u, 800.0f);
    send_batch(&host_tx);
    TEST_ASSERT_EQUAL_UINT8(LINK_OK, last_ack().reason);
    for (unsigned k = 0; k < 6u; k++) {
        tick(10);
        send_ping(tx, 100u + k);
    }
    TEST_ASSERT_TRUE(mc_core_get_telemetry(&core, &t));
    TEST_ASSERT_TRUE(t.batch_index != MC_NO_INDEX || t.state != MC_STATE_RUNNING);
    return t.state;
}

/* Invariant: untagged PINGs (no key needed, the same bytes each time) do not feed the link
 * watchdog: with only those after the last signed frame the drive ends in safe-hold flagged
 * LINK_LOSS at the configured timeout, though the batch has points left. Signed PINGs, the
 * host's heartbeat, keep it running. Guards: an attacker on the path keeping the motors driving. */
static void test_only_authenticated_frames_feed_watchdog(void)
{
    mc_telemetry_t t;
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_SAFE_HOLD, drive_with_pings(&plain_tx));
    TEST_ASSERT_TRUE(mc_core_get_telemetry(&core, &t));
    TEST_ASSERT_TRUE((t.fault_flags & LINK_FAULT_LINK_LOSS) != 0u);
    TEST_ASSERT_EQUAL_UINT32(6u, ml.stats.untagged_pings);
    TEST_ASSERT_FALSE(ml.dec.replay.top > 3u);          /* nor did they move the window */

    start(false);
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_RUNNING, drive_with_pings(&host_tx));
}

/* Invariant: a SAFE_HOLD release held back by someone on the path and delivered after a newer hold
 * is refused (STALE_SEQUENCE) although inside the replay window: the hold stays. The same for a
 * batch and a CONFIG_SET delivered late; an order-insensitive signed PING delivered late is fine. */
static void test_reordered_release_refused(void)
{
    static uint8_t late[LINK_MAX_ENCODED], late_batch[LINK_MAX_ENCODED];
    link_safe_hold_t release = {0u, 0u};
    size_t n_release = link_encode_safe_hold(&host_tx, &release, late, sizeof late);   /* seq n */
    fill_batch(4u, 5u, 800.0f);
    size_t n_batch = link_encode_force_batch(&host_tx, &batch, 3000.0f, late_batch, sizeof late_batch);
    link_ping_t p = {1u};
    static uint8_t late_ping[64];
    size_t n_ping = link_encode_ping(&host_tx, &p, late_ping, sizeof late_ping);
    send_hold(&host_tx, 1u);                                                           /* seq n+3 first */
    TEST_ASSERT_EQUAL_UINT8(LINK_OK, last_ack().reason);
    mc_link_feed(&ml, late, n_release);
    TEST_ASSERT_EQUAL_UINT8(LINK_ERR_STALE_SEQUENCE, last_ack().reason);
    mc_link_feed(&ml, late_batch, n_batch);
    TEST_ASSERT_EQUAL_UINT8(LINK_ERR_STALE_SEQUENCE, last_ack().reason);
    unsigned before = answers_count();
    mc_link_feed(&ml, late_ping, n_ping);
    TEST_ASSERT_EQUAL_UINT8(LINK_MSG_PONG, answer(before));
    tick(2);
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_SAFE_HOLD, core.state);
    TEST_ASSERT_EQUAL_UINT32(0u, ml.stats.batches_accepted);
    send_hold(&host_tx, 0u);                                                           /* in order: taken */
    TEST_ASSERT_EQUAL_UINT8(LINK_OK, last_ack().reason);
}

/* Invariant: one frame signed with the real key at sequence 0xFFFFFFFF is refused (SEQUENCE_JUMP)
 * and leaves the window where it was, so the host's normal numbers go on being accepted. */
static void test_sequence_space_not_exhausted_by_one_frame(void)
{
    link_tx_t far;
    link_tx_init(&far, &host_auth, 0xFFFFFFFFu);
    send_hold(&host_tx, 1u);
    send_hold(&far, 1u);
    TEST_ASSERT_EQUAL_UINT8(LINK_ERR_SEQUENCE_JUMP, last_ack().reason);
    send_hold(&host_tx, 0u);
    TEST_ASSERT_EQUAL_UINT8(LINK_OK, last_ack().reason);
    TEST_ASSERT_EQUAL_UINT32(host_tx.next_seq - 1u, link_replay_top(&ml.dec.replay));
}

/* Invariant: an untagged PING is answered for discovery with the session and the top of the window
 * (seq_top), so a new host numbering from seq_top + 1 is accepted at once; it changes nothing else. */
static void test_pong_tells_a_new_host_where_to_start(void)
{
    link_pong_t o;
    link_tx_init(&host_tx, &host_auth, 5000u);
    send_hold(&host_tx, 1u);
    send_hold(&host_tx, 0u);                                     /* the old host got to 5001 */
    unsigned before = answers_count();
    send_ping(&plain_tx, 77u);
    TEST_ASSERT_EQUAL_UINT8(LINK_MSG_PONG, answer(before));
    TEST_ASSERT_EQUAL_INT(LINK_OK, link_parse_pong(&frame, &o));
    TEST_ASSERT_EQUAL_UINT32(SESSION, o.session);
    TEST_ASSERT_EQUAL_UINT32(5001u, o.seq_top);
    link_tx_t next_host;
    link_tx_init(&next_host, &host_auth, o.seq_top + 1u);
    send_hold(&next_host, 1u);
    TEST_ASSERT_EQUAL_UINT8(LINK_OK, last_ack().reason);
}

/* Invariant: a PONG reports the last batch id the controller accepted (0 before any), a refused batch
 * leaves it as it was, and a new host numbering its batches from batch_top + 1 is accepted at once:
 * batch ids never depend on a host's clock. */
static void test_pong_tells_a_new_host_its_next_batch_id(void)
{
    link_pong_t o;
    unsigned before = answers_count();
    send_ping(&plain_tx, 1u);
    TEST_ASSERT_EQUAL_UINT8(LINK_MSG_PONG, answer(before));
    TEST_ASSERT_EQUAL_INT(LINK_OK, link_parse_pong(&frame, &o));
    TEST_ASSERT_EQUAL_UINT32(0u, o.batch_top);
    fill_batch(0x9000u, 5u, 800.0f);
    send_batch(&host_tx);
    TEST_ASSERT_EQUAL_UINT8(LINK_OK, last_ack().reason);
    fill_batch(0x8FFFu, 50u, 800.0f);                           /* below the last: refused */
    send_batch(&host_tx);
    TEST_ASSERT_EQUAL_UINT8(LINK_ERR_STALE_BATCH_ID, last_ack().reason);
    tick(10);                                                   /* 0x9000 active: room for the next */
    before = answers_count();
    send_ping(&plain_tx, 2u);
    TEST_ASSERT_EQUAL_UINT8(LINK_MSG_PONG, answer(before));
    TEST_ASSERT_EQUAL_INT(LINK_OK, link_parse_pong(&frame, &o));
    TEST_ASSERT_EQUAL_UINT32(0x9000u, o.batch_top);
    fill_batch(o.batch_top + 1u, 150u, 800.0f);
    send_batch(&host_tx);
    TEST_ASSERT_EQUAL_UINT8(LINK_OK, last_ack().reason);
}

/* Invariant: a flood of untagged PINGs in one tick gets at most MC_LINK_UNTAGGED_PONGS_PER_TICK
 * PONGs, the next tick one more; they never move the window or count as host frames. */
static void test_untagged_pings_rate_limited(void)
{
    for (unsigned k = 0; k < 100u; k++) send_ping(&plain_tx, k);
    TEST_ASSERT_EQUAL_UINT(MC_LINK_UNTAGGED_PONGS_PER_TICK, answers_count());
    tick(1);
    send_ping(&plain_tx, 1000u);
    TEST_ASSERT_EQUAL_UINT(2u * MC_LINK_UNTAGGED_PONGS_PER_TICK, answers_count());
    TEST_ASSERT_EQUAL_UINT32(101u, ml.stats.untagged_pings);
    TEST_ASSERT_EQUAL_UINT32(0u, ml.stats.frames_ok);
    TEST_ASSERT_FALSE(ml.dec.replay.started);
}

/* Invariant: rejections are answered with no more bytes than provoked them: 20 kB of minimal invalid
 * frames get no answer at all, and 1,000 rejected 40-byte frames in one tick get at most
 * MC_LINK_REJECTS_PER_TICK ACKs, each no larger than the frame it answers. The rest are counted. */
static void test_reject_answers_bounded_by_input(void)
{
    static uint8_t flood[20000];
    for (size_t i = 0; i < sizeof flood; i += 2) {
        flood[i] = 0x01u;   /* an empty COBS block: a frame shorter than a header */
        flood[i + 1] = 0x00u;
    }
    mc_link_feed(&ml, flood, sizeof flood);
    TEST_ASSERT_EQUAL_UINT32(0u, (uint32_t)wire_len);
    TEST_ASSERT_EQUAL_UINT32(10000u, ml.stats.rejects_unanswered);
    TEST_ASSERT_EQUAL_UINT32(10000u, ml.stats.rejects[LINK_ERR_BAD_LENGTH]);
    size_t in = 0;
    for (unsigned k = 0; k < 1000u; k++) {
        uint8_t junk[40];
        memset(junk, 0x27, sizeof junk);
        junk[0] = 0x00u;
        junk[1] = 38u;      /* a COBS block claiming 37 bytes where 37 follow: decodes; bad CRC */
        junk[39] = 0x00u;
        mc_link_feed(&ml, junk, sizeof junk);
        in += sizeof junk;
    }
    TEST_ASSERT_EQUAL_UINT(MC_LINK_REJECTS_PER_TICK, answers_count());
    TEST_ASSERT_TRUE(wire_len <= (size_t)MC_LINK_REJECTS_PER_TICK * 40u);
    TEST_ASSERT_TRUE(wire_len < in);
    TEST_ASSERT_EQUAL_UINT32(1000u, ml.stats.rejects[LINK_ERR_BAD_CRC]);
}

/* Invariant: the boundary of that rule: a rejected frame of exactly an ACK's wire size (26 bytes,
 * delimiters included) is answered with an ACK of that size; one byte shorter gets no answer. */
static void test_reject_answered_only_when_no_larger(void)
{
    uint8_t junk[26];
    memset(junk, 0x31, sizeof junk);
    junk[0] = 0x00u;
    junk[1] = 23u;                       /* 22 data bytes: decodes, fails its CRC; 25 bytes in all */
    junk[24] = 0x00u;
    mc_link_feed(&ml, junk, 25u);
    TEST_ASSERT_EQUAL_UINT32(0u, (uint32_t)wire_len);
    TEST_ASSERT_EQUAL_UINT32(1u, ml.stats.rejects_unanswered);
    junk[1] = 24u;                       /* 23 data bytes: 26 bytes in all */
    junk[24] = 0x31u;
    junk[25] = 0x00u;
    mc_link_feed(&ml, junk, sizeof junk);
    TEST_ASSERT_EQUAL_UINT(1u, answers_count());
    TEST_ASSERT_EQUAL_UINT32((uint32_t)sizeof junk, (uint32_t)wire_len);
    TEST_ASSERT_EQUAL_UINT8(LINK_ERR_BAD_CRC, last_ack().reason);
}

/* Invariant: after mc_link_restart_input (a new client on the port) the half frame the previous
 * client left is dropped without an answer: the next client's first answer is its own. */
static void test_restart_input_drops_torn_frame_silently(void)
{
    fill_batch(1u, 1u, 800.0f);
    size_t n = link_encode_force_batch(&host_tx, &batch, 3000.0f, buf, sizeof buf);
    mc_link_feed(&ml, buf, n / 2u);          /* torn: the old client went away mid-frame */
    mc_link_restart_input(&ml);
    send_ping(&plain_tx, 9u);
    TEST_ASSERT_EQUAL_UINT(1u, answers_count());
    TEST_ASSERT_EQUAL_UINT8(LINK_MSG_PONG, answer(0));
    TEST_ASSERT_EQUAL_UINT32(0u, ml.stats.frames_rejected);
}

/* Invariant: input that never became a frame (a CAN transfer with a lost segment) is answered with
 * an untrusted-header ACK naming the reason and counted; LINK_OK and LINK_PENDING send nothing and
 * nothing reaches the core. Guards: a CAN host waiting out its timeout with no reason given. */
static void test_reject_names_the_reason(void)
{
    mc_link_reject(&ml, LINK_PENDING);
    mc_link_reject(&ml, LINK_OK);
    TEST_ASSERT_EQUAL_UINT32(0u, (uint32_t)wire_len);
    mc_link_reject(&ml, LINK_ERR_BAD_SEGMENT);
    link_ack_t a = last_ack();
    TEST_ASSERT_EQUAL_UINT8(LINK_ERR_BAD_SEGMENT, a.reason);
    TEST_ASSERT_EQUAL_UINT8(0u, a.acked_type);
    TEST_ASSERT_EQUAL_UINT32(0u, a.acked_seq);
    TEST_ASSERT_EQUAL_UINT32(1u, ml.stats.frames_rejected);
    TEST_ASSERT_EQUAL_UINT32(1u, ml.stats.rejects[LINK_ERR_BAD_SEGMENT]);
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_IDLE, core.state);
}

/* Invariant: CONFIG_GET reads the value in force; CONFIG_SET of a valid value answers with it and the
 * core uses it from the next tick; a value outside the link's range is refused and changes nothing. */
static void test_config_get_set(void)
{
    link_config_get_t g = {LINK_PARAM_HOLD_TIMEOUT_MS};
    link_config_set_t v;
    mc_link_feed(&ml, buf, link_encode_config_get(&host_tx, &g, buf, sizeof buf));
    TEST_ASSERT_EQUAL_UINT8(LINK_MSG_CONFIG_VALUE, answer(0));
    TEST_ASSERT_EQUAL_INT(LINK_OK, link_parse_config_value(&frame, &v));
    TEST_ASSERT_EQUAL_FLOAT((float)mc_config_default().hold_ticks * 10.0f, v.value);

    link_config_set_t s = {LINK_PARAM_KP, 0.02f};
    mc_link_feed(&ml, buf, link_encode_config_set(&host_tx, &s, buf, sizeof buf));
    TEST_ASSERT_EQUAL_UINT8(LINK_MSG_CONFIG_VALUE, answer(1));
    TEST_ASSERT_EQUAL_INT(LINK_OK, link_parse_config_value(&frame, &v));
    TEST_ASSERT_EQUAL_FLOAT(0.02f, v.value);
    tick(1);
    TEST_ASSERT_EQUAL_FLOAT(0.02f, core.cfg.kp);

    /* Out of the link's range: refused before it reaches the core. */
    uint8_t payload[6] = {LINK_PARAM_KP, 0};
    float big = 1000.0f; /* kp range is [0, 10] */
    memcpy(payload + 2, &big, 4);
    mc_link_feed(&ml, buf, link_encode_frame(&host_tx, LINK_MSG_CONFIG_SET, payload, 6, buf, sizeof buf));
    TEST_ASSERT_EQUAL_UINT8(LINK_ERR_OUT_OF_RANGE, last_ack().reason);
    tick(1);
    TEST_ASSERT_EQUAL_FLOAT(0.02f, core.cfg.kp);

    /* Unknown parameter id. */
    uint8_t get_payload[2] = {99, 0};
    mc_link_feed(&ml, buf, link_encode_frame(&host_tx, LINK_MSG_CONFIG_GET, get_payload, 2, buf, sizeof buf));
    TEST_ASSERT_EQUAL_UINT8(LINK_ERR_UNKNOWN_PARAM, last_ack().reason);
}

/* Invariant: two CONFIG_SETs before the core's next tick both take effect: each starts from the
 * change still pending (mc_core_get_config), not from the configuration in force, so the second
 * does not put back the first one's old value. */
static void test_two_config_sets_between_ticks_both_apply(void)
{
    link_config_set_t kp = {LINK_PARAM_KP, 0.02f}, ki = {LINK_PARAM_KI, 2.5f};
    mc_link_feed(&ml, buf, link_encode_config_set(&host_tx, &kp, buf, sizeof buf));
    mc_link_feed(&ml, buf, link_encode_config_set(&host_tx, &ki, buf, sizeof buf));
    TEST_ASSERT_EQUAL_UINT8(LINK_MSG_CONFIG_VALUE, answer(0));
    TEST_ASSERT_EQUAL_UINT8(LINK_MSG_CONFIG_VALUE, answer(1));
    tick(1);
    TEST_ASSERT_EQUAL_FLOAT(0.02f, core.cfg.kp);
    TEST_ASSERT_EQUAL_FLOAT(2.5f, core.cfg.ki);
}

/* Invariant: a CONFIG_GET right after a CONFIG_SET (before the tick that applies it) answers with
 * the new value, the one the core will use, not the one it is about to replace. */
static void test_config_get_after_set_reads_new_value(void)
{
    link_config_set_t s = {LINK_PARAM_SLACK_CURRENT_A, 3.25f}, v;
    link_config_get_t g = {LINK_PARAM_SLACK_CURRENT_A};
    mc_link_feed(&ml, buf, link_encode_config_set(&host_tx, &s, buf, sizeof buf));
    mc_link_feed(&ml, buf, link_encode_config_get(&host_tx, &g, buf, sizeof buf));
    TEST_ASSERT_EQUAL_UINT8(LINK_MSG_CONFIG_VALUE, answer(1));
    TEST_ASSERT_EQUAL_INT(LINK_OK, link_parse_config_value(&frame, &v));
    TEST_ASSERT_EQUAL_FLOAT(3.25f, v.value);
    TEST_ASSERT_FALSE(core.cfg.slack_current_a == 3.25f); /* not applied yet: the GET read the pending one */
    tick(1);
    TEST_ASSERT_EQUAL_FLOAT(3.25f, core.cfg.slack_current_a);
}

/* Invariant: a setting inside the link's range that the core refuses (duty_max 0: the motor model needs
 * at least 1) is answered OUT_OF_RANGE and changes nothing. */
static void test_config_refused_by_core(void)
{
    link_config_set_t s = {LINK_PARAM_DUTY_MAX, 0.0f};
    uint8_t before = core.cfg.duty_max;
    mc_link_feed(&ml, buf, link_encode_config_set(&host_tx, &s, buf, sizeof buf));
    TEST_ASSERT_EQUAL_UINT8(LINK_ERR_OUT_OF_RANGE, last_ack().reason);
    tick(1);
    TEST_ASSERT_EQUAL_UINT8(before, core.cfg.duty_max);
}

/* Sends a CONFIG_SET of (id, value) as a raw signed frame (the encoder refuses ids and values the
 * link does not take; a controller must refuse them too). */
static void send_raw_config_set(uint16_t id, float value)
{
    uint8_t payload[6] = {(uint8_t)(id & 0xFFu), (uint8_t)(id >> 8)};
    memcpy(payload + 2, &value, 4);
    mc_link_feed(&ml, buf, link_encode_frame(&host_tx, LINK_MSG_CONFIG_SET, payload, 6, buf, sizeof buf));
}

static void send_raw_config_get(uint16_t id)
{
    uint8_t payload[2] = {(uint8_t)(id & 0xFFu), (uint8_t)(id >> 8)};
    mc_link_feed(&ml, buf, link_encode_frame(&host_tx, LINK_MSG_CONFIG_GET, payload, 2, buf, sizeof buf));
}

/* Invariant: the retired ids 8 (UNREEL_CURRENT_A) and 10 (TENSION_MIN_N) are reserved: GET and SET
 * answer UNKNOWN_PARAM like any unknown id, and the configuration stays byte for byte the same.
 * Guards: a retired id coming back (an old host's SET of it changing some other figure), or
 * dropping out of the generated reserved mask. */
static void test_retired_params_refused(void)
{
    static const uint16_t retired[] = {8u, 10u};
    mc_config_t before, after;
    float lo, hi;
    unsigned k;
    mc_core_get_config(&core, &before);
    for (k = 0; k < sizeof retired / sizeof retired[0]; k++) {
        uint16_t id = retired[k];
        TEST_ASSERT_TRUE((LINK_PARAM_RESERVED_MASK >> id) & 1u);
        send_raw_config_get(id);
        TEST_ASSERT_EQUAL_UINT8(LINK_ERR_UNKNOWN_PARAM, last_ack().reason);
        send_raw_config_set(id, 8.0f);
        TEST_ASSERT_EQUAL_UINT8(LINK_ERR_UNKNOWN_PARAM, last_ack().reason);
        send_raw_config_set(id, 0.0f);
        TEST_ASSERT_EQUAL_UINT8(LINK_ERR_UNKNOWN_PARAM, last_ack().reason);
        TEST_ASSERT_EQUAL_INT(LINK_ERR_UNKNOWN_PARAM, link_param_range(id, &lo, &hi));
    }
    TEST_ASSERT_EQUAL_INT(LINK_ERR_UNKNOWN_PARAM, link_param_range(LINK_PARAM_LAST + 1u, &lo, &hi));
    tick(1);
    mc_core_get_config(&core, &after);
    TEST_ASSERT_EQUAL_MEMORY(&before, &after, sizeof before);
    TEST_ASSERT_EQUAL_UINT8(0u, core.config_pending);
}

/* Invariant: every id the link knows (FIRST..LAST outside the reserved mask) has a field behind it:
 * the generated map reads it, the default configuration lies inside the link's range (a host can
 * always write back what it read), writing the value read changes nothing (the ms <-> ticks and
 * integer roundings are each other's inverse), and a SET to the range's bounds lands in the field
 * (read back within the tick rounding). Guards: a parameter added to lib/link/params.toml without a
 * field, a wrong store kind, or a map that swaps two fields. */
static void test_every_param_maps_to_a_field(void)
{
    const mc_config_t def = mc_config_default();
    unsigned count = 0;
    uint16_t id;
    for (id = LINK_PARAM_FIRST; id <= LINK_PARAM_LAST; id++) {
        mc_config_t c = def;
        float lo, hi, v = -1.0f, back = -1.0f, other;
        uint16_t j;
        if ((LINK_PARAM_RESERVED_MASK >> id) & 1u) continue;
        count++;
        TEST_ASSERT_EQUAL_INT(LINK_OK, link_param_range(id, &lo, &hi));
        TEST_ASSERT_TRUE_MESSAGE(mc_link_param_get(&def, id, &v), "a known id without a field");
        TEST_ASSERT_TRUE(v >= lo && v <= hi);
        TEST_ASSERT_TRUE(mc_link_param_set(&c, id, v));
        TEST_ASSERT_EQUAL_MEMORY(&def, &c, sizeof c);
        TEST_ASSERT_TRUE(mc_link_param_set(&c, id, hi));
        TEST_ASSERT_TRUE(mc_link_param_get(&c, id, &back));
        TEST_ASSERT_FLOAT_WITHIN(5.0f, hi, back);
        for (j = LINK_PARAM_FIRST; j <= LINK_PARAM_LAST; j++) { /* the others untouched */
            float a, b;
            if (j == id || ((LINK_PARAM_RESERVED_MASK >> j) & 1u)) continue;
            TEST_ASSERT_TRUE(mc_link_param_get(&def, j, &a));
            TEST_ASSERT_TRUE(mc_link_param_get(&c, j, &b));
            TEST_ASSERT_EQUAL_FLOAT(a, b);
        }
        TEST_ASSERT_TRUE(mc_link_param_set(&c, id, lo));
        TEST_ASSERT_TRUE(mc_link_param_get(&c, id, &other));
        TEST_ASSERT_FLOAT_WITHIN(5.0f, lo, other);
    }
    TEST_ASSERT_EQUAL_UINT(LINK_PARAM_COUNT, count);
    {
        mc_config_t c = def;
        float v = 0.0f;
        TEST_ASSERT_FALSE(mc_link_param_get(&def, 8u, &v));   /* retired: no field */
        TEST_ASSERT_FALSE(mc_link_param_set(&c, 10u, 1.0f));
        TEST_ASSERT_EQUAL_MEMORY(&def, &c, sizeof c);
    }
}

/* Invariant: SLACK_FORCE_N (16) and SLACK_TIME_MS (17) round-trip: a SET answers with the value in
 * force, a GET reads it back, and the core uses it (slack_ticks = ms / 10, rounded) from the next
 * tick; both ends of the link ranges are taken. */
static void test_slack_params_round_trip(void)
{
    static const struct { uint16_t id; float value, back; } cases[] = {
        {LINK_PARAM_SLACK_FORCE_N, 120.0f, 120.0f},  {LINK_PARAM_SLACK_FORCE_N, 0.0f, 0.0f},
        {LINK_PARAM_SLACK_TIME_MS, 3000.0f, 3000.0f}, {LINK_PARAM_SLACK_TIME_MS, 1234.0f, 1230.0f},
        {LINK_PARAM_SLACK_TIME_MS, 10.0f, 10.0f},     {LINK_PARAM_SLACK_TIME_MS, 60000.0f, 60000.0f},
    };
    for (unsigned k = 0; k < sizeof cases / sizeof cases[0]; k++) {
        link_config_set_t s = {cases[k].id, cases[k].value}, v;
        link_config_get_t g = {cases[k].id};
        unsigned n0 = answers_count();
        mc_link_feed(&ml, buf, link_encode_config_set(&host_tx, &s, buf, sizeof buf));
        TEST_ASSERT_EQUAL_UINT8(LINK_MSG_CONFIG_VALUE, answer(n0));
        TEST_ASSERT_EQUAL_INT(LINK_OK, link_parse_config_value(&frame, &v));
        TEST_ASSERT_EQUAL_FLOAT(cases[k].back, v.value);
        tick(1);
        mc_link_feed(&ml, buf, link_encode_config_get(&host_tx, &g, buf, sizeof buf));
        TEST_ASSERT_EQUAL_UINT8(LINK_MSG_CONFIG_VALUE, answer(n0 + 1u));
        TEST_ASSERT_EQUAL_INT(LINK_OK, link_parse_config_value(&frame, &v));
        TEST_ASSERT_EQUAL_UINT16(cases[k].id, v.param_id);
        TEST_ASSERT_EQUAL_FLOAT(cases[k].back, v.value);
        if (cases[k].id == LINK_PARAM_SLACK_FORCE_N) TEST_ASSERT_EQUAL_FLOAT(cases[k].back, core.cfg.slack_force_n);
        else TEST_ASSERT_EQUAL_UINT16((uint16_t)(cases[k].back / 10.0f), core.cfg.slack_ticks);
    }
}

/* Invariant: a slack setting outside the link range (time below 10 ms or above 60 s: 6000 ticks, so
 * the uint16 tick count cannot wrap; force above 10000 N), NaN, or inside it but refused by the core
 * (force above tension_max_n: the check would never arm) is answered with its reason and changes
 * nothing. */
static void test_slack_params_out_of_range_change_nothing(void)
{
    static const struct { uint16_t id; float value; uint8_t reason; } cases[] = {
        {LINK_PARAM_SLACK_TIME_MS, 9.9f, LINK_ERR_OUT_OF_RANGE},
        {LINK_PARAM_SLACK_TIME_MS, 60010.0f, LINK_ERR_OUT_OF_RANGE},
        {LINK_PARAM_SLACK_TIME_MS, 655370.0f, LINK_ERR_OUT_OF_RANGE}, /* would wrap to 1 tick */
        {LINK_PARAM_SLACK_TIME_MS, -10.0f, LINK_ERR_OUT_OF_RANGE},
        {LINK_PARAM_SLACK_FORCE_N, 10001.0f, LINK_ERR_OUT_OF_RANGE},
        {LINK_PARAM_SLACK_FORCE_N, -1.0f, LINK_ERR_OUT_OF_RANGE},
        {LINK_PARAM_SLACK_FORCE_N, 3500.0f, LINK_ERR_OUT_OF_RANGE},   /* core: > tension_max_n 3000 */
        {LINK_PARAM_SLACK_FORCE_N, NAN, LINK_ERR_NON_FINITE},
    };
    mc_config_t before, after;
    mc_core_get_config(&core, &before);
    for (unsigned k = 0; k < sizeof cases / sizeof cases[0]; k++) {
        send_raw_config_set(cases[k].id, cases[k].value);
        TEST_ASSERT_EQUAL_UINT8(cases[k].reason, last_ack().reason);
    }
    tick(1);
    mc_core_get_config(&core, &after);
    TEST_ASSERT_EQUAL_MEMORY(&before, &after, sizeof before);
}

/* Invariant: SAFE_HOLD is acknowledged, stops the drive at the next tick and refuses later batches. */
static void test_safe_hold_command(void)
{
    mc_telemetry_t t;
    link_safe_hold_t h = {1u, 0u};
    mc_link_feed(&ml, buf, link_encode_safe_hold(&host_tx, &h, buf, sizeof buf));
    TEST_ASSERT_EQUAL_UINT8(LINK_OK, last_ack().reason);
    tick(1);
    TEST_ASSERT_TRUE(mc_core_get_telemetry(&core, &t));
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_SAFE_HOLD, t.state);
    fill_batch(1u, 5u, 800.0f);
    send_batch(&host_tx);
    TEST_ASSERT_EQUAL_UINT8(LINK_ERR_SAFE_HOLD_ACTIVE, last_ack().reason);
}

/* Invariant: CLEAR_FAULTS reaches mc_core's operator clear: refused with FAULT_PERSISTS (and
 * the core still in FAULT) while the stuck sensor still reads its rail, accepted once it
 * reads in range (IDLE at the next tick); without a MAC it is refused before it acts.
 * Guards: the message not reaching the core, or the refusal reason lost on the way. */
static void test_clear_faults_command(void)
{
    static const uint16_t rail[MC_NUM_MOTORS] = {2048, 2048, 4095, 2048, 2048};
    mc_outputs_t out;
    mc_telemetry_t t;
    for (unsigned i = 0; i <= core.cfg.stuck_ticks; i++) mc_core_tick(&core, rail, &out);
    TEST_ASSERT_TRUE(mc_core_get_telemetry(&core, &t));
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_FAULT, t.state);
    mc_link_feed(&ml, buf, link_encode_clear_faults(&host_tx, buf, sizeof buf));
    TEST_ASSERT_EQUAL_UINT8(LINK_MSG_CLEAR_FAULTS, last_ack().acked_type);
    TEST_ASSERT_EQUAL_UINT8(LINK_ERR_FAULT_PERSISTS, last_ack().reason);
    mc_core_tick(&core, rail, &out);
    TEST_ASSERT_TRUE(mc_core_get_telemetry(&core, &t));
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_FAULT, t.state);
    /* Unsigned: refused (17 bytes: too short for an answer of 26, so only counted). */
    mc_link_feed(&ml, buf, link_encode_clear_faults(&plain_tx, buf, sizeof buf));
    TEST_ASSERT_EQUAL_UINT32(1u, ml.stats.rejects[LINK_ERR_MAC_REQUIRED]);
    tick(1);                                   /* the sensor reads mid-scale again */
    mc_link_feed(&ml, buf, link_encode_clear_faults(&host_tx, buf, sizeof buf));
    TEST_ASSERT_EQUAL_UINT8(LINK_OK, last_ack().reason);
    tick(1);
    TEST_ASSERT_TRUE(mc_core_get_telemetry(&core, &t));
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_IDLE, t.state);
    TEST_ASSERT_EQUAL_UINT32(0u, t.fault_flags);
}

/* Invariant: a valid frame of a type the controller does not take is answered UNKNOWN_TYPE. */
static void test_foreign_type_refused(void)
{
    link_ack_t a = {LINK_MSG_PING, LINK_OK, 1u, 0u};
    mc_link_feed(&ml, buf, link_encode_ack(&plain_tx, &a, buf, sizeof buf));
    link_ack_t got = last_ack();
    TEST_ASSERT_EQUAL_UINT8(LINK_ERR_UNKNOWN_TYPE, got.reason);
    TEST_ASSERT_EQUAL_UINT8(LINK_MSG_ACK, got.acked_type);
}

/* Invariant: telemetry carries the core's snapshot and the caller's timestamp, field for field. */
static void test_telemetry_matches_core(void)
{
    mc_telemetry_t s;
    link_telemetry_t t;
    fill_batch(9u, 1u, 1000.0f);
    send_batch(&host_tx);
    tick(4);
    TEST_ASSERT_TRUE(mc_link_send_telemetry(&ml, 987654321ull));
    TEST_ASSERT_TRUE(mc_core_get_telemetry(&core, &s));
    TEST_ASSERT_EQUAL_UINT8(LINK_MSG_TELEMETRY, answer(answers_count() - 1u));
    TEST_ASSERT_EQUAL_INT(LINK_OK, link_parse_telemetry(&frame, &t));
    TEST_ASSERT_EQUAL_UINT32(s.tick, t.tick);
    TEST_ASSERT_EQUAL_UINT64(987654321ull, t.timestamp_us);
    TEST_ASSERT_EQUAL_UINT32(9u, t.batch_id);
    TEST_ASSERT_EQUAL_UINT16(s.batch_index, t.batch_index);
    TEST_ASSERT_EQUAL_FLOAT_ARRAY(s.target_force_n, t.target_force_n, MC_NUM_MOTORS);
    TEST_ASSERT_EQUAL_FLOAT_ARRAY(s.current_a, t.current_a, MC_NUM_MOTORS);
    TEST_ASSERT_EQUAL_UINT8_ARRAY(s.duty, t.duty, MC_NUM_MOTORS);
    TEST_ASSERT_EQUAL_UINT8(s.state, t.state);
    TEST_ASSERT_EQUAL_HEX32(s.fault_flags, t.fault_flags);
    TEST_ASSERT_EQUAL_HEX8(0u, t.link_flags);
}

/* Invariant: bad set-up arguments are refused; the port then ignores input instead of crashing. */
/* Guards: mc_link_init leaving a field (or padding) to whatever memory held. The port points
 * its decoder at its own key, so that pointer differs between two ports; it must name its own
 * port's key, and every other byte but the decoder's copied config must match (init_check.h's
 * check, by hand). */
static void test_init_sets_every_field(void)
{
    static mc_link_t a, b;
    TEST_ASSERT_EQUAL_INT(MC_CONFIG_OK, mc_core_init(&core, NULL));
    memset(&a, 0x00, sizeof a);
    memset(&b, 0xA5, sizeof b);
    TEST_ASSERT_EQUAL_INT(LINK_OK, mc_link_init(&a, &core, KEY, sizeof KEY, SESSION, false, capture, NULL));
    TEST_ASSERT_EQUAL_INT(LINK_OK, mc_link_init(&b, &core, KEY, sizeof KEY, SESSION, false, capture, NULL));
    TEST_ASSERT_TRUE(a.dec.cfg.auth == &a.auth);
    TEST_ASSERT_TRUE(b.dec.cfg.auth == &b.auth);
    TEST_ASSERT_TRUE(a.tx.auth == NULL && b.tx.auth == NULL);   /* answers go out untagged */
    TEST_ASSERT_EQUAL_UINT8(a.dec.cfg.allow_unauthenticated, b.dec.cfg.allow_unauthenticated);
    b.dec.cfg = a.dec.cfg;   /* its padding is the caller's stack copy's (link_decoder_init copies the struct) */
    TEST_ASSERT_EQUAL_MEMORY(&a, &b, sizeof a);
}

static void test_init_rejects_bad_arguments(void)
{
    uint8_t long_key[LINK_KEY_MAX_BYTES + 1] = {0};
    TEST_ASSERT_EQUAL_INT(LINK_ERR_OUT_OF_RANGE, mc_link_init(&ml, NULL, KEY, 16, 1u, false, capture, NULL));
    mc_link_feed(&ml, buf, 10); /* no core: a no-op */
    TEST_ASSERT_FALSE(mc_link_send_telemetry(&ml, 0u));
    TEST_ASSERT_EQUAL_INT(LINK_ERR_OUT_OF_RANGE, mc_link_init(&ml, &core, KEY, 16, 1u, false, NULL, NULL));
    TEST_ASSERT_EQUAL_INT(LINK_ERR_OUT_OF_RANGE,
                          mc_link_init(&ml, &core, long_key, sizeof long_key, 1u, false, capture, NULL));
    TEST_ASSERT_EQUAL_INT(LINK_ERR_OUT_OF_RANGE, mc_link_init(NULL, &core, KEY, 16, 1u, false, capture, NULL));
}

/* Invariant: with no key and no bench mode every command is refused; pings still work. */
static void test_no_key_refuses_commands(void)
{
    TEST_ASSERT_EQUAL_INT(LINK_OK, mc_link_init(&ml, &core, NULL, 0u, 1u, false, capture, NULL));
    fill_batch(1u, 1u, 800.0f);
    send_batch(&host_tx);
    TEST_ASSERT_EQUAL_UINT8(LINK_ERR_BAD_MAC, last_ack().reason);
    send_batch(&plain_tx);
    TEST_ASSERT_EQUAL_UINT8(LINK_ERR_MAC_REQUIRED, last_ack().reason);
    TEST_ASSERT_EQUAL_UINT32(0u, ml.stats.batches_accepted);
}

/* ---- boundaries, budgets and the less travelled paths ------------------------------------ */

/* Invariant: the ms parameters are kept as ticks of 10 ms and read back as exactly ticks x 10;
 * a SET rounds to the nearest tick (x.5 up), the integer fields to the nearest integer. Guards:
 * a wrong tick length or rounding in the generated map (read-back within a tick hides them). */
static void test_param_units_and_rounding_exact(void)
{
    static const struct { uint16_t id; float set, get; } cases[] = {
        {LINK_PARAM_HOLD_TIMEOUT_MS, 1234.0f, 1230.0f},  {LINK_PARAM_HOLD_TIMEOUT_MS, 1235.0f, 1240.0f},
        {LINK_PARAM_LINK_TIMEOUT_MS, 1234.0f, 1230.0f},  {LINK_PARAM_LINK_TIMEOUT_MS, 1235.0f, 1240.0f},
        {LINK_PARAM_SLACK_TIME_MS, 1234.0f, 1230.0f},    {LINK_PARAM_SLACK_TIME_MS, 1235.0f, 1240.0f},
        {LINK_PARAM_DUTY_MAX, 100.49f, 100.0f},          {LINK_PARAM_DUTY_MAX, 100.5f, 101.0f},
        {LINK_PARAM_FILTER_WINDOW, 20.49f, 20.0f},       {LINK_PARAM_FILTER_WINDOW, 20.5f, 21.0f},
    };
    const mc_config_t def = mc_config_default();
    float v;
    unsigned k;
    TEST_ASSERT_TRUE(mc_link_param_get(&def, LINK_PARAM_HOLD_TIMEOUT_MS, &v));
    TEST_ASSERT_EQUAL_FLOAT(500.0f, v);
    TEST_ASSERT_TRUE(mc_link_param_get(&def, LINK_PARAM_LINK_TIMEOUT_MS, &v));
    TEST_ASSERT_EQUAL_FLOAT(1000.0f, v);
    TEST_ASSERT_TRUE(mc_link_param_get(&def, LINK_PARAM_SLACK_TIME_MS, &v));
    TEST_ASSERT_EQUAL_FLOAT(3000.0f, v);
    for (k = 0; k < sizeof cases / sizeof cases[0]; k++) {
        mc_config_t c = def;
        TEST_ASSERT_TRUE(mc_link_param_set(&c, cases[k].id, cases[k].set));
        TEST_ASSERT_TRUE(mc_link_param_get(&c, cases[k].id, &v));
        TEST_ASSERT_EQUAL_FLOAT(cases[k].get, v);
    }
    {
        mc_config_t c = def;
        TEST_ASSERT_TRUE(mc_link_param_set(&c, LINK_PARAM_HOLD_TIMEOUT_MS, 1235.0f));
        TEST_ASSERT_EQUAL_UINT32(124u, c.hold_ticks);
        TEST_ASSERT_TRUE(mc_link_param_set(&c, LINK_PARAM_SLACK_TIME_MS, 60000.0f));
        TEST_ASSERT_EQUAL_UINT16(6000u, c.slack_ticks);
    }
}

/* Invariant: a signed frame of a type no controller takes (an ACK, a TELEMETRY) is answered
 * UNKNOWN_TYPE naming its type and seq; it is the host's (authenticated), so it counts and feeds
 * the watchdog like any. Guards: the handler's default branch answering OK or nothing. */
static void test_signed_foreign_type_refused(void)
{
    link_ack_t a = {LINK_MSG_PING, LINK_OK, 1u, 0u};
    uint32_t seq = host_tx.next_seq;
    tick(5);
    mc_link_feed(&ml, buf, link_encode_ack(&host_tx, &a, buf, sizeof buf));
    link_ack_t got = last_ack();
    TEST_ASSERT_EQUAL_UINT8(LINK_ERR_UNKNOWN_TYPE, got.reason);
    TEST_ASSERT_EQUAL_UINT8(LINK_MSG_ACK, got.acked_type);
    TEST_ASSERT_EQUAL_UINT32(seq, got.acked_seq);
    TEST_ASSERT_EQUAL_UINT32(1u, ml.stats.frames_ok);
    TEST_ASSERT_EQUAL_UINT32(5u, core.feed_tick);
    TEST_ASSERT_EQUAL_UINT32(1u, ml.stats.rejects[LINK_ERR_UNKNOWN_TYPE]);
}

/* Invariant: a rejection whose header passed its CRC names the frame (a replay: its type and seq);
 * an over-long run of bytes (TOO_LONG) names none, even right after a good frame whose header is
 * still in the scratch frame. Guards: an untrusted header echoed, or a trusted one dropped. */
static void test_rejection_names_the_frame_only_when_trusted(void)
{
    static uint8_t junk[LINK_MAX_ENCODED + 64u];
    uint32_t seq = host_tx.next_seq;
    fill_batch(3u, 5u, 700.0f);
    size_t n = link_encode_force_batch(&host_tx, &batch, 3000.0f, buf, sizeof buf);
    mc_link_feed(&ml, buf, n);
    mc_link_feed(&ml, buf, n);
    link_ack_t a = last_ack();
    TEST_ASSERT_EQUAL_UINT8(LINK_ERR_STALE_SEQUENCE, a.reason);
    TEST_ASSERT_EQUAL_UINT8(LINK_MSG_FORCE_BATCH, a.acked_type);
    TEST_ASSERT_EQUAL_UINT32(seq, a.acked_seq);
    TEST_ASSERT_EQUAL_UINT32(0u, a.batch_id);
    send_ping(&host_tx, 1u);
    memset(junk, 0x55, sizeof junk);
    junk[sizeof junk - 1u] = 0x00u;
    mc_link_feed(&ml, junk, sizeof junk);
    a = last_ack();
    TEST_ASSERT_EQUAL_UINT8(LINK_ERR_TOO_LONG, a.reason);
    TEST_ASSERT_EQUAL_UINT8(0u, a.acked_type);
    TEST_ASSERT_EQUAL_UINT32(0u, a.acked_seq);
}

/* Invariant: the answer budget for rejections is MC_LINK_REJECTS_PER_TICK per tick and starts
 * again at the next tick, whichever budget is taken first there; an accepted frame's ACK is never
 * counted as a rejection. Guards: a budget that is never refilled (a host that once flooded the
 * port never learns a reason again) or refilled for one kind only. */
static void test_reject_budget_refills_each_tick(void)
{
    unsigned k;
    fill_batch(1u, 3u, 800.0f);
    send_batch(&host_tx);
    TEST_ASSERT_EQUAL_UINT8(LINK_OK, last_ack().reason);
    TEST_ASSERT_EQUAL_UINT32(0u, ml.stats.frames_rejected);
    for (k = 0; k < MC_LINK_REJECTS_PER_TICK + 1u; k++) mc_link_reject(&ml, LINK_ERR_BAD_SEGMENT);
    TEST_ASSERT_EQUAL_UINT(1u + MC_LINK_REJECTS_PER_TICK, answers_count());
    TEST_ASSERT_EQUAL_UINT32(1u, ml.stats.rejects_unanswered);
    tick(1);
    send_ping(&plain_tx, 5u);                 /* the pong budget notices the new tick first */
    TEST_ASSERT_EQUAL_UINT(2u + MC_LINK_REJECTS_PER_TICK, answers_count());
    mc_link_reject(&ml, LINK_ERR_BAD_SEGMENT);
    TEST_ASSERT_EQUAL_UINT(3u + MC_LINK_REJECTS_PER_TICK, answers_count());
    tick(1);
    mc_link_reject(&ml, LINK_ERR_BAD_SEGMENT); /* the reject budget notices it first */
    send_ping(&plain_tx, 6u);
    TEST_ASSERT_EQUAL_UINT(5u + MC_LINK_REJECTS_PER_TICK, answers_count());
    TEST_ASSERT_EQUAL_UINT32(MC_LINK_REJECTS_PER_TICK + 3u, ml.stats.frames_rejected);
    TEST_ASSERT_EQUAL_UINT32(answers_count(), ml.stats.tx_frames);
}

/* Invariant: an untagged PING with a payload of the wrong length, longer or shorter, is refused
 * BAD_LENGTH (answered when the frame is larger than the ACK, else counted); a valid one over the tick's pong budget gets no answer and
 * counts as no rejection. Guards: a bad PING answered with a PONG, or a budget miss taken as a
 * rejection. */
static void test_untagged_ping_bad_length_and_budget(void)
{
    uint8_t payload[20] = {0};
    mc_link_feed(&ml, buf, link_encode_frame(&plain_tx, LINK_MSG_PING, payload, sizeof payload, buf, sizeof buf));
    link_ack_t a = last_ack();
    TEST_ASSERT_EQUAL_UINT8(LINK_ERR_BAD_LENGTH, a.reason);
    TEST_ASSERT_EQUAL_UINT8(LINK_MSG_PING, a.acked_type);
    TEST_ASSERT_EQUAL_UINT32(1u, ml.stats.frames_rejected);
    mc_link_feed(&ml, buf, link_encode_frame(&plain_tx, LINK_MSG_PING, payload, 4u, buf, sizeof buf));
    TEST_ASSERT_EQUAL_UINT32(2u, ml.stats.rejects[LINK_ERR_BAD_LENGTH]); /* a short one too (too small to answer) */
    TEST_ASSERT_EQUAL_UINT32(1u, ml.stats.rejects_unanswered);
    send_ping(&plain_tx, 1u);
    send_ping(&plain_tx, 2u);                  /* over the budget: silent */
    TEST_ASSERT_EQUAL_UINT(2u, answers_count());
    TEST_ASSERT_EQUAL_UINT32(2u, ml.stats.frames_rejected);
    TEST_ASSERT_EQUAL_UINT32(1u, ml.stats.rejects_unanswered);
    TEST_ASSERT_EQUAL_UINT32(0u, ml.stats.frames_ok);
}

/* Invariant: a signed PING with a payload of the wrong length is answered BAD_LENGTH, not PONG. */
static void test_signed_ping_bad_length(void)
{
    uint8_t payload[9] = {0};
    mc_link_feed(&ml, buf, link_encode_frame(&host_tx, LINK_MSG_PING, payload, sizeof payload, buf, sizeof buf));
    TEST_ASSERT_EQUAL_UINT(1u, answers_count());
    TEST_ASSERT_EQUAL_UINT8(LINK_ERR_BAD_LENGTH, last_ack().reason);
    TEST_ASSERT_EQUAL_UINT8(LINK_MSG_PING, last_ack().acked_type);
}

/* Invariant: a batch is parsed against the core's tension_max_n in force (set over the link), not
 * the encoder's: with 2000 N a point of 2000.5 N is refused OUT_OF_RANGE (the ACK then names no
 * batch id) and 2000 N is accepted. Guards: the link taking set-points the core's limit forbids. */
static void test_batch_parsed_against_core_limit(void)
{
    link_config_set_t s = {LINK_PARAM_TENSION_MAX_N, 2000.0f};
    mc_link_feed(&ml, buf, link_encode_config_set(&host_tx, &s, buf, sizeof buf));
    tick(1);
    TEST_ASSERT_EQUAL_FLOAT(2000.0f, core.cfg.tension_max_n);
    fill_batch(4u, 3u, 1500.0f);
    batch.force_n[99][4] = 2000.5f;
    send_batch(&host_tx);
    link_ack_t a = last_ack();
    TEST_ASSERT_EQUAL_UINT8(LINK_ERR_OUT_OF_RANGE, a.reason);
    TEST_ASSERT_EQUAL_UINT32(0u, a.batch_id);
    batch.force_n[99][4] = 2000.0f;
    uint32_t seq = host_tx.next_seq;
    send_batch(&host_tx);
    a = last_ack();
    TEST_ASSERT_EQUAL_UINT8(LINK_OK, a.reason);
    TEST_ASSERT_EQUAL_UINT32(4u, a.batch_id);
    TEST_ASSERT_EQUAL_UINT8(LINK_MSG_FORCE_BATCH, a.acked_type); /* the ACK names the frame it answers */
    TEST_ASSERT_EQUAL_UINT32(seq, a.acked_seq);
    TEST_ASSERT_EQUAL_UINT32(1u, ml.stats.batches_accepted);
}

/* Invariant: while the core drives, CONFIG_SET and CLEAR_FAULTS are refused BUFFER_BUSY and change
 * nothing. Guards: a configuration or a clear slipping under a running loop. */
static void test_config_and_clear_busy_while_driving(void)
{
    link_config_set_t s = {LINK_PARAM_KP, 0.02f};
    fill_batch(2u, 1u, 800.0f);
    send_batch(&host_tx);
    tick(3);
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_RUNNING, core.state);
    mc_link_feed(&ml, buf, link_encode_config_set(&host_tx, &s, buf, sizeof buf));
    TEST_ASSERT_EQUAL_UINT8(LINK_ERR_BUFFER_BUSY, last_ack().reason);
    mc_link_feed(&ml, buf, link_encode_clear_faults(&host_tx, buf, sizeof buf));
    TEST_ASSERT_EQUAL_UINT8(LINK_ERR_BUFFER_BUSY, last_ack().reason);
    TEST_ASSERT_EQUAL_UINT8(LINK_MSG_CLEAR_FAULTS, last_ack().acked_type);
    tick(1);
    TEST_ASSERT_EQUAL_FLOAT(mc_config_default().kp, core.cfg.kp);
    TEST_ASSERT_EQUAL_UINT8(0u, core.config_pending);
}

/* Invariant: SAFE_HOLD with hold 0 releases a commanded hold (IDLE at the next tick, batches
 * taken again); hold 1 enters it. Guards: the hold byte read the wrong way round. */
static void test_safe_hold_release_over_the_link(void)
{
    send_hold(&host_tx, 1u);
    tick(1);
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_SAFE_HOLD, core.state);
    send_hold(&host_tx, 0u);
    TEST_ASSERT_EQUAL_UINT8(LINK_OK, last_ack().reason);
    TEST_ASSERT_EQUAL_UINT32(0u, last_ack().batch_id); /* only a FORCE_BATCH's ACK names a batch */
    tick(1);
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_IDLE, core.state);
    fill_batch(3u, mc_core_next_tick(&core), 800.0f);
    send_batch(&host_tx);
    TEST_ASSERT_EQUAL_UINT8(LINK_OK, last_ack().reason);
}

/* Invariant: a snapshot the caller took goes out field for field (every motor's current, duty,
 * direction and set-point, tick, timestamp, batch, index, underruns, state, flags); one the
 * encoder refuses (a NaN current) sends nothing and counts no frame; NULL sends nothing. Guards:
 * a field dropped on the way to the host, or half a frame on the wire. */
static void test_snapshot_sent_field_for_field(void)
{
    mc_telemetry_t s;
    link_telemetry_t t;
    unsigned m;
    memset(&s, 0, sizeof s);
    s.tick = 0x01020304u;
    s.state = MC_STATE_HOLDING;
    s.fault_flags = MC_FLAG_UNDERRUN | MC_FAULT_SLACK_WIRE(2);
    for (m = 0; m < MC_NUM_MOTORS; m++) {
        s.current_a[m] = 1.5f + (float)m;
        s.duty[m] = (uint8_t)(10u + m);
        s.direction[m] = (int8_t)((int)(m % 3u) - 1);
        s.target_force_n[m] = -100.0f * (float)m;
        s.line_speed_m_s[m] = 0.001f * (float)(m + 1u);
        s.paid_out_m[m] = -2.5f + (float)m;
    }
    s.batch_id = 77u;
    s.batch_index = 42u;
    s.underruns = 1234u;
    mc_link_send_snapshot(&ml, &s, 555u);
    TEST_ASSERT_EQUAL_UINT8(LINK_MSG_TELEMETRY, answer(0));
    TEST_ASSERT_EQUAL_INT(LINK_OK, link_parse_telemetry(&frame, &t));
    TEST_ASSERT_EQUAL_UINT32(s.tick, t.tick);
    TEST_ASSERT_EQUAL_UINT64(555u, t.timestamp_us);
    TEST_ASSERT_EQUAL_FLOAT_ARRAY(s.current_a, t.current_a, MC_NUM_MOTORS);
    TEST_ASSERT_EQUAL_UINT8_ARRAY(s.duty, t.duty, MC_NUM_MOTORS);
    for (m = 0; m < MC_NUM_MOTORS; m++) TEST_ASSERT_EQUAL_INT8(s.direction[m], t.direction[m]);
    TEST_ASSERT_EQUAL_FLOAT_ARRAY(s.target_force_n, t.target_force_n, MC_NUM_MOTORS);
    TEST_ASSERT_EQUAL_FLOAT_ARRAY(s.line_speed_m_s, t.line_speed_m_s, MC_NUM_MOTORS);
    TEST_ASSERT_EQUAL_FLOAT_ARRAY(s.paid_out_m, t.paid_out_m, MC_NUM_MOTORS);
    TEST_ASSERT_EQUAL_UINT32(77u, t.batch_id);
    TEST_ASSERT_EQUAL_UINT16(42u, t.batch_index);
    TEST_ASSERT_EQUAL_UINT32(1234u, t.underruns);
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_HOLDING, t.state);
    TEST_ASSERT_EQUAL_HEX32(s.fault_flags, t.fault_flags);
    TEST_ASSERT_EQUAL_UINT32(1u, ml.stats.tx_frames);
    s.current_a[3] = NAN;
    mc_link_send_snapshot(&ml, &s, 556u);
    mc_link_send_snapshot(&ml, NULL, 557u);
    TEST_ASSERT_EQUAL_UINT(1u, answers_count());
    TEST_ASSERT_EQUAL_UINT32(1u, ml.stats.tx_frames);
}

/* Invariant: no telemetry while the core is writing its snapshot (odd sequence): false, nothing
 * sent. Guards: a torn snapshot on the wire. */
static void test_send_telemetry_refused_while_written(void)
{
    tick(1);
    core.telem_seq |= 1u;
    TEST_ASSERT_FALSE(mc_link_send_telemetry(&ml, 1u));
    TEST_ASSERT_EQUAL_UINT32(0u, (uint32_t)wire_len);
    core.telem_seq++;
    TEST_ASSERT_TRUE(mc_link_send_telemetry(&ml, 1u));
    TEST_ASSERT_EQUAL_UINT(1u, answers_count());
}

/* Invariant: the discovery PONG is built only for a valid PING frame and within the tick's budget,
 * counting the PINGs it is asked about; anything else (NULL, another type) gets 0 and changes
 * nothing. Guards: a discovery answer to a non-PING, or one past the budget. */
static void test_discovery_pong_direct(void)
{
    link_frame_t f;
    link_decoder_t d;
    link_ping_t p = {99u};
    link_pong_t o;
    uint8_t out[64];
    size_t n = link_encode_ping(&plain_tx, &p, buf, sizeof buf);
    link_decoder_init(&d, &(link_rx_config_t){NULL, 0u});
    for (size_t i = 0; i < n; i++) (void)link_decoder_feed(&d, buf[i], &f);
    TEST_ASSERT_EQUAL_UINT8(LINK_MSG_PING, f.type);
    TEST_ASSERT_EQUAL_UINT(0u, mc_link_discovery_pong(NULL, &f, out, sizeof out));
    TEST_ASSERT_EQUAL_UINT(0u, mc_link_discovery_pong(&ml, NULL, out, sizeof out));
    f.type = LINK_MSG_SAFE_HOLD;
    TEST_ASSERT_EQUAL_UINT(0u, mc_link_discovery_pong(&ml, &f, out, sizeof out));
    TEST_ASSERT_EQUAL_UINT32(0u, ml.stats.untagged_pings);
    f.type = LINK_MSG_PING;
    n = mc_link_discovery_pong(&ml, &f, out, sizeof out);
    TEST_ASSERT_TRUE(n > 0u);
    link_decoder_init(&answers, &(link_rx_config_t){NULL, 0u});
    for (size_t i = 0; i < n; i++) (void)link_decoder_feed(&answers, out[i], &frame);
    TEST_ASSERT_EQUAL_INT(LINK_OK, link_parse_pong(&frame, &o));
    TEST_ASSERT_EQUAL_UINT64(99u, o.host_time_us);
    TEST_ASSERT_EQUAL_UINT(0u, mc_link_discovery_pong(&ml, &f, out, sizeof out)); /* budget spent */
    TEST_ASSERT_EQUAL_UINT32(2u, ml.stats.untagged_pings);
    TEST_ASSERT_EQUAL_UINT32(0u, (uint32_t)wire_len);
}

/* Invariant: a port with no key still names its session in a PONG, and the PONG's device time is
 * the board's clock (the weak HAL's: 10 ms per reading). Guards: the session kept only with a key,
 * or a device time that is not the clock's. */
static void test_pong_session_without_key_and_device_time(void)
{
    link_pong_t o1, o2;
    TEST_ASSERT_EQUAL_INT(LINK_OK, mc_link_init(&ml, &core, NULL, 0u, 0x1234u, true, capture, NULL));
    send_ping(&plain_tx, 1u);
    send_ping(&plain_tx, 2u);
    TEST_ASSERT_EQUAL_UINT8(LINK_MSG_PONG, answer(0));
    TEST_ASSERT_EQUAL_INT(LINK_OK, link_parse_pong(&frame, &o1));
    TEST_ASSERT_EQUAL_UINT8(LINK_MSG_PONG, answer(1));
    TEST_ASSERT_EQUAL_INT(LINK_OK, link_parse_pong(&frame, &o2));
    TEST_ASSERT_EQUAL_UINT32(0x1234u, o1.session);
    TEST_ASSERT_EQUAL_UINT64(10000u, o2.device_time_us - o1.device_time_us);
}

/* Invariant: after mc_link_restart_input the bytes the old peer sent no longer count toward the
 * size of the next rejected frame: a 17-byte refused frame after 30 torn bytes gets no answer.
 * Guards: a reject answered because of bytes another client sent. */
static void test_restart_input_forgets_torn_bytes(void)
{
    uint8_t torn[30];
    memset(torn, 0x44, sizeof torn);
    mc_link_feed(&ml, torn, sizeof torn);
    mc_link_restart_input(&ml);
    size_t n = link_encode_clear_faults(&plain_tx, buf, sizeof buf);
    TEST_ASSERT_TRUE(n < 26u);
    mc_link_feed(&ml, buf, n);
    TEST_ASSERT_EQUAL_UINT32(0u, (uint32_t)wire_len);
    TEST_ASSERT_EQUAL_UINT32(1u, ml.stats.rejects_unanswered);
    TEST_ASSERT_EQUAL_UINT32(1u, ml.stats.rejects[LINK_ERR_MAC_REQUIRED]);
}

/* Invariant: a reason outside the link's codes (a caller's bug: 24, or 256, which an 8-bit ACK
 * field would carry as OK) is counted as an unanswered rejection and nothing else: no ACK, no
 * answer budget spent, no per-reason counter outside the table written. Guards: an ACK saying
 * OK for a rejection, or an out-of-bounds write in the statistics. */
static void test_reject_unknown_reason_counted_only(void)
{
    static mc_link_t before;
    memcpy(&before, &ml, sizeof ml);
    mc_link_reject(&ml, (link_reason_t)(LINK_REASON_LAST + 1u));
    mc_link_reject(&ml, (link_reason_t)256);
    TEST_ASSERT_EQUAL_UINT32(0u, (uint32_t)wire_len);
    TEST_ASSERT_EQUAL_UINT32(2u, ml.stats.frames_rejected);
    TEST_ASSERT_EQUAL_UINT32(2u, ml.stats.rejects_unanswered);
    before.stats.frames_rejected = 2u;
    before.stats.rejects_unanswered = 2u;
    TEST_ASSERT_EQUAL_MEMORY(&before, &ml, sizeof ml);
}

/* Invariant: a key pointer without a length, or a length without a key, is refused like a key of
 * the wrong size. Guards: a port that silently runs without the key it was given. */
static void test_init_key_and_length_must_agree(void)
{
    TEST_ASSERT_EQUAL_INT(LINK_ERR_OUT_OF_RANGE, mc_link_init(&ml, &core, NULL, 16u, 1u, false, capture, NULL));
    TEST_ASSERT_EQUAL_INT(LINK_ERR_OUT_OF_RANGE, mc_link_init(&ml, &core, KEY, 0u, 1u, false, capture, NULL));
    TEST_ASSERT_EQUAL_INT(LINK_ERR_OUT_OF_RANGE,
                          mc_link_init(&ml, &core, KEY, LINK_KEY_MIN_BYTES - 1u, 1u, false, capture, NULL));
}

static void *seen_ctx;
static void capture_ctx(void *ctx, const uint8_t *bytes, size_t len)
{
    seen_ctx = ctx;
    capture(NULL, bytes, len);
}

/* Invariant: the write function gets the context it was registered with. */
static void test_write_gets_its_context(void)
{
    static int port;
    TEST_ASSERT_EQUAL_INT(LINK_OK, mc_link_init(&ml, &core, KEY, sizeof KEY, SESSION, false, capture_ctx, &port));
    seen_ctx = NULL;
    send_ping(&plain_tx, 3u);
    TEST_ASSERT_EQUAL_UINT(1u, answers_count());
    TEST_ASSERT_TRUE(seen_ctx == &port);
}

/* Invariant: the controller numbers its own frames 1, 2, 3, ... in the order it sends them (they
 * are untagged, so a host uses the numbers only to see an answer lost or reordered). Guards: the
 * numbering starting anywhere else after init. */
static void test_answers_numbered_from_one(void)
{
    unsigned k;
    for (k = 0; k < 3u; k++) send_ping(&host_tx, k);
    for (k = 0; k < 3u; k++) {
        TEST_ASSERT_EQUAL_UINT8(LINK_MSG_PONG, answer(k));
        TEST_ASSERT_EQUAL_UINT32(k + 1u, frame.seq);
    }
}

/* Invariant: a SAFE_HOLD or CONFIG_GET the parser refuses (hold byte 2, a wrong length) is answered
 * with the parser's reason and changes nothing: a running drive keeps running, a hold in force
 * stays. Guards: a refused frame acted on anyway (its fields are not defined then). */
static void test_refused_hold_and_get_change_nothing(void)
{
    uint8_t bad_hold[2] = {2u, 0u};
    uint8_t bad_get[3] = {LINK_PARAM_KP, 0u, 0u};
    fill_batch(2u, 1u, 800.0f);
    send_batch(&host_tx);
    tick(3);
    mc_link_feed(&ml, buf, link_encode_frame(&host_tx, LINK_MSG_SAFE_HOLD, bad_hold, 2, buf, sizeof buf));
    TEST_ASSERT_EQUAL_UINT8(LINK_ERR_OUT_OF_RANGE, last_ack().reason);
    tick(1);
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_RUNNING, core.state);
    send_hold(&host_tx, 1u);
    tick(1);
    mc_link_feed(&ml, buf, link_encode_frame(&host_tx, LINK_MSG_SAFE_HOLD, bad_hold, 2, buf, sizeof buf));
    TEST_ASSERT_EQUAL_UINT8(LINK_ERR_OUT_OF_RANGE, last_ack().reason);
    tick(1);
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_SAFE_HOLD, core.state);
    TEST_ASSERT_EQUAL_UINT8(1u, core.hold_commanded);
    mc_link_feed(&ml, buf, link_encode_frame(&host_tx, LINK_MSG_CONFIG_GET, bad_get, 3, buf, sizeof buf));
    TEST_ASSERT_EQUAL_UINT8(LINK_ERR_BAD_LENGTH, last_ack().reason);
    TEST_ASSERT_EQUAL_UINT8(LINK_MSG_CONFIG_GET, last_ack().acked_type);
}

/* Invariant: an unusable port (init refused: no core) ignores even a complete frame that would
 * be answered, and a NULL buffer is ignored on a good port. Guards: the feed's guards dropped
 * (a NULL core or NULL bytes dereferenced). */
static void test_feed_guards(void)
{
    uint8_t junk[40];
    memset(junk, 0x27, sizeof junk);
    junk[0] = 0x00u;
    junk[1] = 38u;     /* decodes, fails its CRC: a reject that would be answered */
    junk[39] = 0x00u;
    mc_link_feed(&ml, NULL, 10u);
    TEST_ASSERT_EQUAL_UINT32(0u, ml.stats.frames_rejected);
    TEST_ASSERT_EQUAL_INT(LINK_ERR_OUT_OF_RANGE, mc_link_init(&ml, NULL, KEY, 16, 1u, false, capture, NULL));
    mc_link_feed(&ml, junk, sizeof junk);
    mc_link_reject(&ml, LINK_ERR_BAD_SEGMENT);
    mc_link_restart_input(&ml);
    {
        mc_telemetry_t snap;
        memset(&snap, 0, sizeof snap);
        snap.batch_index = MC_NO_INDEX;
        mc_link_send_snapshot(&ml, &snap, 0u); /* a valid snapshot, but no port to send it on */
    }
    TEST_ASSERT_EQUAL_UINT32(0u, ml.stats.frames_rejected);
    TEST_ASSERT_EQUAL_UINT32(0u, (uint32_t)wire_len);
    mc_link_feed(NULL, junk, sizeof junk);
    mc_link_restart_input(NULL);
    mc_link_reject(NULL, LINK_ERR_BAD_SEGMENT);
    mc_link_send_snapshot(NULL, NULL, 0u);
    TEST_ASSERT_FALSE(mc_link_send_telemetry(NULL, 0u));
    TEST_ASSERT_EQUAL_UINT32(0u, (uint32_t)wire_len);
}

/* Invariant: every frame in one chunk of bytes is handled, in order, whatever kind it is: a
 * signed PING, an untagged PING, a corrupt frame and a signed SAFE_HOLD fed in one call get a
 * PONG, a PONG, a BAD_CRC and an OK. Guards: the feed loop stopping or skipping after a frame. */
static void test_several_frames_in_one_feed(void)
{
    static uint8_t chunk[4 * 64];
    size_t n = 0;
    link_ping_t p = {1u};
    link_safe_hold_t h = {1u, 0u};
    link_ack_t a;
    n += link_encode_ping(&host_tx, &p, chunk + n, sizeof chunk - n);
    n += link_encode_ping(&plain_tx, &p, chunk + n, sizeof chunk - n);
    memset(chunk + n, 0x27, 40);
    chunk[n] = 0x00u;
    chunk[n + 1] = 38u;
    chunk[n + 39] = 0x00u;
    n += 40;
    n += link_encode_safe_hold(&host_tx, &h, chunk + n, sizeof chunk - n);
    mc_link_feed(&ml, chunk, n);
    TEST_ASSERT_EQUAL_UINT(4u, answers_count());
    TEST_ASSERT_EQUAL_UINT8(LINK_MSG_PONG, answer(0));
    TEST_ASSERT_EQUAL_UINT8(LINK_MSG_PONG, answer(1));
    TEST_ASSERT_EQUAL_UINT8(LINK_MSG_ACK, answer(2));
    TEST_ASSERT_EQUAL_INT(LINK_OK, link_parse_ack(&frame, &a));
    TEST_ASSERT_EQUAL_UINT8(LINK_ERR_BAD_CRC, a.reason);
    TEST_ASSERT_EQUAL_UINT8(LINK_MSG_ACK, answer(3));
    TEST_ASSERT_EQUAL_INT(LINK_OK, link_parse_ack(&frame, &a));
    TEST_ASSERT_EQUAL_UINT8(LINK_OK, a.reason);
    TEST_ASSERT_EQUAL_UINT8(LINK_MSG_SAFE_HOLD, a.acked_type);
}

/* A 25-byte frame on the wire (delimiters included, one byte short of an ACK): 22 data bytes
 * that decode and fail their CRC. */
static void crc_failing_frame(uint8_t junk[25])
{
    memset(junk, 0x31, 25);
    junk[0] = 0x00u;
    junk[1] = 23u;
    junk[24] = 0x00u;
}

/* Invariant: after mc_link_restart_input the next frame's size is counted from zero: a rejected
 * frame of 25 bytes (one short of an ACK) right after it gets no answer. Guards: a leftover
 * count (even of one byte) tipping a small reject into an answer. */
static void test_restart_input_counts_from_zero(void)
{
    uint8_t junk[25];
    crc_failing_frame(junk);
    mc_link_feed(&ml, junk, 10u);
    mc_link_restart_input(&ml);
    mc_link_feed(&ml, junk, sizeof junk);
    TEST_ASSERT_EQUAL_UINT32(0u, (uint32_t)wire_len);
    TEST_ASSERT_EQUAL_UINT32(1u, ml.stats.rejects_unanswered);
}

/* The board's storage, as a board overrides the weak default (this suite only: test_mc_core keeps
 * the weak "nothing stored"): stored_len bytes of stored, or nothing when stored_len is 0. */
static uint8_t stored[ADC_LUT_IMAGE_BYTES + 8u];
static size_t stored_len;
static size_t storage_cap_seen;
bool mc_hal_storage_load(uint8_t *dst, size_t cap, size_t *len)
{
    storage_cap_seen = cap;
    if (stored_len == 0u) return false;
    *len = stored_len < cap ? stored_len : cap;
    memcpy(dst, stored, *len);
    return true;
}

/* Invariant: the table stored on the board is loaded whole and installed at the next tick without
 * drive; the buffer offered to the storage is one byte longer than an image, so an over-long
 * stored image is refused (IMAGE_LENGTH), not cut to size and taken; nothing stored is
 * IMAGE_LENGTH too. Guards: a truncated or padded flash image installed as the sensor table. */
static void test_adc_table_from_storage(void)
{
    adc_lut_t lut;
    TEST_ASSERT_EQUAL_INT(ADC_LUT_OK, adc_lut_init_linear(&lut, 3.0f));
    TEST_ASSERT_EQUAL_INT(ADC_LUT_OK, adc_lut_serialise(&lut, stored, ADC_LUT_IMAGE_BYTES));
    stored_len = 0u;
    TEST_ASSERT_EQUAL_INT(ADC_LUT_ERR_IMAGE_LENGTH, mc_core_load_adc_table_from_storage(&core));
    stored_len = ADC_LUT_IMAGE_BYTES + 1u;
    TEST_ASSERT_EQUAL_INT(ADC_LUT_ERR_IMAGE_LENGTH, mc_core_load_adc_table_from_storage(&core));
    TEST_ASSERT_EQUAL_UINT(ADC_LUT_IMAGE_BYTES + 1u, storage_cap_seen);
    tick(1);
    TEST_ASSERT_FALSE(core.lut.knot[64] == lut.knot[64]);
    stored_len = ADC_LUT_IMAGE_BYTES;
    TEST_ASSERT_EQUAL_INT(ADC_LUT_OK, mc_core_load_adc_table_from_storage(&core));
    tick(1);
    TEST_ASSERT_EQUAL_UINT16(lut.knot[64], core.lut.knot[64]);
    stored_len = 0u;
}

/* Invariant: the core's states and fault bits are the link's (mc_link sends them as they are):
 * every state value, every motor's three fault bits and the three reason flags. Guards: a bit
 * moved on one side only (the host would name the wrong fault or motor). */
static void test_core_codes_are_the_links(void)
{
    unsigned m;
    TEST_ASSERT_EQUAL_INT(LINK_STATE_IDLE, MC_STATE_IDLE);
    TEST_ASSERT_EQUAL_INT(LINK_STATE_RUNNING, MC_STATE_RUNNING);
    TEST_ASSERT_EQUAL_INT(LINK_STATE_HOLDING, MC_STATE_HOLDING);
    TEST_ASSERT_EQUAL_INT(LINK_STATE_SAFE_HOLD, MC_STATE_SAFE_HOLD);
    TEST_ASSERT_EQUAL_INT(LINK_STATE_FAULT, MC_STATE_FAULT);
    for (m = 0; m < MC_NUM_MOTORS; m++) {
        TEST_ASSERT_EQUAL_HEX32(1ul << (LINK_FAULT_OVERCURRENT_BASE + m), MC_FAULT_OVERCURRENT(m));
        TEST_ASSERT_EQUAL_HEX32(1ul << (LINK_FAULT_STUCK_SENSOR_BASE + m), MC_FAULT_STUCK_SENSOR(m));
        TEST_ASSERT_EQUAL_HEX32(1ul << (LINK_FAULT_SLACK_WIRE_BASE + m), MC_FAULT_SLACK_WIRE(m));
    }
    TEST_ASSERT_EQUAL_HEX32(LINK_FAULT_LINK_LOSS, MC_FLAG_LINK_LOSS);
    TEST_ASSERT_EQUAL_HEX32(LINK_FAULT_UNDERRUN, MC_FLAG_UNDERRUN);
    TEST_ASSERT_EQUAL_HEX32(LINK_FAULT_COMMANDED_HOLD, MC_FLAG_COMMANDED_HOLD);
    TEST_ASSERT_EQUAL_HEX32(0x7FFFul, MC_FAULT_LATCHED_MASK);
}

/* Invariant: CLEAR_FAULTS with a payload is refused BAD_LENGTH and clears nothing; an untagged
 * frame of a non-command type other than PING (a PONG) is refused UNKNOWN_TYPE, not taken for a
 * malformed PING. Guards: the clear acting without its check, or the PING test made a range. */
static void test_clear_with_payload_and_untagged_pong_refused(void)
{
    static const uint16_t rail[MC_NUM_MOTORS] = {2048, 2048, 4095, 2048, 2048};
    static const uint16_t mid[MC_NUM_MOTORS] = {2048, 2048, 2048, 2048, 2048};
    uint8_t extra[1] = {0u};
    link_pong_t o = {1u, 2u, 3u, 4u, 5u, 6u};
    mc_outputs_t out;
    for (unsigned i = 0; i <= core.cfg.stuck_ticks; i++) mc_core_tick(&core, rail, &out);
    mc_core_tick(&core, mid, &out);
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_FAULT, core.state);
    mc_link_feed(&ml, buf, link_encode_frame(&host_tx, LINK_MSG_CLEAR_FAULTS, extra, 1, buf, sizeof buf));
    TEST_ASSERT_EQUAL_UINT8(LINK_ERR_BAD_LENGTH, last_ack().reason);
    mc_core_tick(&core, mid, &out);
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_FAULT, core.state);
    mc_link_feed(&ml, buf, link_encode_pong(&plain_tx, &o, buf, sizeof buf));
    TEST_ASSERT_EQUAL_UINT8(LINK_ERR_UNKNOWN_TYPE, last_ack().reason);
    TEST_ASSERT_EQUAL_UINT8(LINK_MSG_PONG, last_ack().acked_type);
}

/* Invariant: a rejected frame trusted past its CRC is answered with its own type and sequence
 * number, each in its field: a replayed batch whose sequence number (6, after five pings) is not its
 * type (FORCE_BATCH, 1). Guards: the two swapped (invisible where they are equal). */
static void test_rejection_echoes_type_and_seq_apart(void)
{
    for (int k = 0; k < 5; k++) send_ping(&host_tx, (uint64_t)k);
    uint32_t seq = host_tx.next_seq;
    fill_batch(3u, 5u, 700.0f);
    size_t n = link_encode_force_batch(&host_tx, &batch, 3000.0f, buf, sizeof buf);
    TEST_ASSERT_TRUE(seq != (uint32_t)LINK_MSG_FORCE_BATCH);
    mc_link_feed(&ml, buf, n);
    mc_link_feed(&ml, buf, n);
    link_ack_t a = last_ack();
    TEST_ASSERT_EQUAL_UINT8(LINK_ERR_STALE_SEQUENCE, a.reason);
    TEST_ASSERT_EQUAL_UINT8(LINK_MSG_FORCE_BATCH, a.acked_type);
    TEST_ASSERT_EQUAL_UINT32(seq, a.acked_seq);
}

/* Invariant: each frame's size counts its own bytes only: two 25-byte refused frames in a row (one
 * byte short of an ACK) both go unanswered, the second as the first. Guards: a count that starts
 * the next frame at 1 (the second frame's 25 bytes read as 26: answered). */
static void test_frame_size_counted_per_frame(void)
{
    uint8_t junk[25];
    crc_failing_frame(junk);
    mc_link_feed(&ml, junk, sizeof junk);
    mc_link_feed(&ml, junk, sizeof junk);
    TEST_ASSERT_EQUAL_UINT32(0u, (uint32_t)wire_len);
    TEST_ASSERT_EQUAL_UINT32(2u, ml.stats.rejects_unanswered);
    TEST_ASSERT_EQUAL_UINT32(2u, ml.stats.rejects[LINK_ERR_BAD_CRC]);
}

/* Invariant: mc_link_restart_input on a link without a core (never initialised) changes nothing.
 * Guards: the decoder fed on an unusable link. */
static void test_restart_input_without_core_changes_nothing(void)
{
    static mc_link_t idle, before;
    memset(&idle, 0x5A, sizeof idle);
    idle.core = NULL;
    before = idle;
    mc_link_restart_input(&idle);
    TEST_ASSERT_EQUAL_MEMORY(&before, &idle, sizeof idle);
    mc_link_restart_input(NULL);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_ping_answered_with_pong);
    RUN_TEST(test_signed_batch_accepted_and_applied);
    RUN_TEST(test_unsigned_batch_refused);
    RUN_TEST(test_unauthenticated_mode_is_visible);
    RUN_TEST(test_replay_refused);
    RUN_TEST(test_core_rejection_named);
    RUN_TEST(test_submit_reason_table);
    RUN_TEST(test_core_refusals_named_over_the_link);
    RUN_TEST(test_corrupt_frame_answered_and_resynced);
    RUN_TEST(test_reject_names_the_reason);
    RUN_TEST(test_only_authenticated_frames_feed_watchdog);
    RUN_TEST(test_reordered_release_refused);
    RUN_TEST(test_sequence_space_not_exhausted_by_one_frame);
    RUN_TEST(test_pong_tells_a_new_host_where_to_start);
    RUN_TEST(test_pong_tells_a_new_host_its_next_batch_id);
    RUN_TEST(test_untagged_pings_rate_limited);
    RUN_TEST(test_reject_answers_bounded_by_input);
    RUN_TEST(test_reject_answered_only_when_no_larger);
    RUN_TEST(test_restart_input_drops_torn_frame_silently);
    RUN_TEST(test_config_get_set);
    RUN_TEST(test_config_refused_by_core);
    RUN_TEST(test_two_config_sets_between_ticks_both_apply);
    RUN_TEST(test_config_get_after_set_reads_new_value);
    RUN_TEST(test_retired_params_refused);
    RUN_TEST(test_every_param_maps_to_a_field);
    RUN_TEST(test_slack_params_round_trip);
    RUN_TEST(test_slack_params_out_of_range_change_nothing);
    RUN_TEST(test_safe_hold_command);
    RUN_TEST(test_clear_faults_command);
    RUN_TEST(test_foreign_type_refused);
    RUN_TEST(test_telemetry_matches_core);
    RUN_TEST(test_init_rejects_bad_arguments);
    RUN_TEST(test_init_sets_every_field);
    RUN_TEST(test_no_key_refuses_commands);
    RUN_TEST(test_param_units_and_rounding_exact);
    RUN_TEST(test_signed_foreign_type_refused);
    RUN_TEST(test_rejection_names_the_frame_only_when_trusted);
    RUN_TEST(test_reject_budget_refills_each_tick);
    RUN_TEST(test_untagged_ping_bad_length_and_budget);
    RUN_TEST(test_signed_ping_bad_length);
    RUN_TEST(test_batch_parsed_against_core_limit);
    RUN_TEST(test_config_and_clear_busy_while_driving);
    RUN_TEST(test_safe_hold_release_over_the_link);
    RUN_TEST(test_snapshot_sent_field_for_field);
    RUN_TEST(test_send_telemetry_refused_while_written);
    RUN_TEST(test_discovery_pong_direct);
    RUN_TEST(test_pong_session_without_key_and_device_time);
    RUN_TEST(test_restart_input_forgets_torn_bytes);
    RUN_TEST(test_reject_unknown_reason_counted_only);
    RUN_TEST(test_init_key_and_length_must_agree);
    RUN_TEST(test_write_gets_its_context);
    RUN_TEST(test_answers_numbered_from_one);
    RUN_TEST(test_refused_hold_and_get_change_nothing);
    RUN_TEST(test_feed_guards);
    RUN_TEST(test_several_frames_in_one_feed);
    RUN_TEST(test_restart_input_counts_from_zero);
    RUN_TEST(test_adc_table_from_storage);
    RUN_TEST(test_core_codes_are_the_links);
    RUN_TEST(test_clear_with_payload_and_untagged_pong_refused);
    RUN_TEST(test_rejection_echoes_type_and_seq_apart);
    RUN_TEST(test_frame_size_counted_per_frame);
    RUN_TEST(test_restart_input_without_core_changes_nothing);
    UNITY_END();
    return 0;
}
