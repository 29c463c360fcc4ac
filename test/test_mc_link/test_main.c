/* Unity tests of lib/mc_link: the controller's end of the link, between lib/link and lib/mc_core. */
#include <math.h>
#include <string.h>

#include "link.h"
#include "mc_core.h"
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
    size_t n = link_encode_ping(&plain_tx, &p, buf, sizeof buf);
    buf[3] ^= 0x01u;
    mc_link_feed(&ml, buf, n);
    link_ack_t a = last_ack();
    TEST_ASSERT_EQUAL_UINT8(LINK_ERR_BAD_CRC, a.reason);
    TEST_ASSERT_EQUAL_UINT8(0u, a.acked_type);
    TEST_ASSERT_EQUAL_UINT32(0u, a.acked_seq);
    n = link_encode_ping(&plain_tx, &p, buf, sizeof buf);
    mc_link_feed(&ml, buf, n);
    TEST_ASSERT_EQUAL_UINT8(LINK_MSG_PONG, answer(1));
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
    mc_link_feed(&ml, buf, link_encode_clear_faults(&plain_tx, buf, sizeof buf));
    TEST_ASSERT_EQUAL_UINT8(LINK_ERR_MAC_REQUIRED, last_ack().reason);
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
    RUN_TEST(test_no_key_refuses_commands);
    UNITY_END();
    return 0;
}
