/* Unit tests of lib/force_buffer: producer/consumer set-point batches. */
#include <string.h>
#include "force_buffer.h"
#include "unity.h"
#include "../helpers/init_check.h"

void setUp(void) {}
void tearDown(void) {}

static force_buffer_t fb;

/* Set-point that encodes batch, point and motor, so any mix is visible. */
static float code(uint32_t batch, uint32_t index, uint32_t motor)
{
    return (float)(batch * 1000u + index) + 0.125f * (float)motor;
}

static void put_batch(uint32_t id, uint32_t start, uint16_t n, bool replace)
{
    uint16_t i;
    uint32_t m;
    TEST_ASSERT_EQUAL_INT(FORCE_BUFFER_OK, force_buffer_begin(&fb, replace));
    for (i = 0; i < n; i++) {
        float f[FORCE_BUFFER_MOTORS];
        for (m = 0; m < FORCE_BUFFER_MOTORS; m++) f[m] = code(id, i, m);
        TEST_ASSERT_EQUAL_INT(FORCE_BUFFER_OK, force_buffer_write_point(&fb, i, f));
    }
    TEST_ASSERT_EQUAL_INT(FORCE_BUFFER_OK, force_buffer_publish(&fb, id, start, n));
}

/* Reads tick t and checks the point is (id, index) for all five motors (EMPTY: no index, batch 0). */
static void expect(uint32_t t, force_buffer_read_t kind, uint32_t id, uint32_t index)
{
    float f[FORCE_BUFFER_MOTORS];
    force_buffer_position_t pos;
    uint32_t m;
    memset(&pos, 0xA5, sizeof pos); /* whatever read leaves unset shows */
    TEST_ASSERT_EQUAL_INT(kind, force_buffer_read(&fb, t, f, &pos));
    if (kind == FORCE_BUFFER_EMPTY) {
        TEST_ASSERT_EQUAL_UINT16(FORCE_BUFFER_NO_INDEX, pos.index);
        TEST_ASSERT_EQUAL_UINT32(0u, pos.batch_id);
        return;
    }
    TEST_ASSERT_EQUAL_UINT32(id, pos.batch_id);
    TEST_ASSERT_EQUAL_UINT16(index, pos.index);
    for (m = 0; m < FORCE_BUFFER_MOTORS; m++) TEST_ASSERT_EQUAL_FLOAT(code(id, index, m), f[m]);
}

/* Guards: a set-point before any batch, or before the batch's start tick. */
static void test_empty_until_start_tick(void)
{
    uint32_t t;
    force_buffer_init(&fb);
    expect(0, FORCE_BUFFER_EMPTY, 0, 0);
    put_batch(1, 10, 100, false);
    for (t = 0; t < 10; t++) expect(t, FORCE_BUFFER_EMPTY, 0, 0);
    expect(10, FORCE_BUFFER_POINT, 1, 0);
    TEST_ASSERT_EQUAL_UINT32(0, force_buffer_underruns(&fb));
}

/* Guards: point index not equal to tick - start, and the end of a batch not
 * holding its last point and counting the underrun ticks. */
static void test_index_follows_tick_then_underrun(void)
{
    uint32_t t;
    force_buffer_init(&fb);
    put_batch(7, 5, 100, false);
    for (t = 5; t < 105; t++) expect(t, FORCE_BUFFER_POINT, 7, t - 5);
    expect(105, FORCE_BUFFER_UNDERRUN, 7, 99);
    expect(106, FORCE_BUFFER_UNDERRUN, 7, 99);
    TEST_ASSERT_EQUAL_UINT32(2, force_buffer_underruns(&fb));
}

/* Guards: a new batch switched in a tick early or late (a gap or an overlap):
 * it must replace the rest of the old one exactly at its start tick. */
static void test_switch_exactly_at_start_tick(void)
{
    float f[FORCE_BUFFER_MOTORS];
    force_buffer_position_t pos;
    uint32_t t;
    force_buffer_init(&fb);
    put_batch(1, 0, 100, false);
    for (t = 0; t < 20; t++) expect(t, FORCE_BUFFER_POINT, 1, t);
    put_batch(2, 50, 100, false);
    for (t = 20; t < 50; t++) expect(t, FORCE_BUFFER_POINT, 1, t);
    TEST_ASSERT_EQUAL_INT(FORCE_BUFFER_POINT, force_buffer_read(&fb, 50, f, &pos));
    TEST_ASSERT_TRUE(pos.switched);
    TEST_ASSERT_EQUAL_UINT32(2, pos.batch_id);
    TEST_ASSERT_EQUAL_UINT16(0, pos.index);
    expect(51, FORCE_BUFFER_POINT, 2, 1);
    TEST_ASSERT_EQUAL_UINT32(0, force_buffer_underruns(&fb));
}

/* Guards: a waiting batch being overwritten without asking (busy), and a
 * superseded waiting batch ever being read. */
static void test_busy_and_replace(void)
{
    uint32_t start;
    force_buffer_init(&fb);
    put_batch(1, 0, 100, false);
    expect(0, FORCE_BUFFER_POINT, 1, 0);
    put_batch(2, 100, 100, false);
    TEST_ASSERT_TRUE(force_buffer_pending(&fb, &start));
    TEST_ASSERT_EQUAL_UINT32(100, start);
    TEST_ASSERT_EQUAL_INT(FORCE_BUFFER_ERR_BUSY, force_buffer_begin(&fb, false));
    put_batch(3, 60, 100, true);
    expect(59, FORCE_BUFFER_POINT, 1, 59);
    expect(60, FORCE_BUFFER_POINT, 3, 0);
    expect(100, FORCE_BUFFER_POINT, 3, 40); /* batch 2 never appears */
    TEST_ASSERT_FALSE(force_buffer_pending(&fb, NULL));
}

/* Guards: writing or publishing without a slot, out-of-range index or point
 * count (a write past the batch, an empty batch). */
static void test_producer_argument_checks(void)
{
    const float f[FORCE_BUFFER_MOTORS] = {1, 2, 3, 4, 5};
    force_buffer_init(&fb);
    TEST_ASSERT_EQUAL_INT(FORCE_BUFFER_ERR_NOT_FILLING, force_buffer_write_point(&fb, 0, f));
    TEST_ASSERT_EQUAL_INT(FORCE_BUFFER_ERR_NOT_FILLING, force_buffer_publish(&fb, 1, 0, 1));
    TEST_ASSERT_EQUAL_INT(FORCE_BUFFER_OK, force_buffer_begin(&fb, false));
    TEST_ASSERT_EQUAL_INT(FORCE_BUFFER_ERR_ARG, force_buffer_write_point(&fb, FORCE_BUFFER_POINTS, f));
    TEST_ASSERT_EQUAL_INT(FORCE_BUFFER_ERR_ARG, force_buffer_write_point(&fb, 0, NULL));
    TEST_ASSERT_EQUAL_INT(FORCE_BUFFER_ERR_ARG, force_buffer_publish(&fb, 1, 0, 0));
    TEST_ASSERT_EQUAL_INT(FORCE_BUFFER_ERR_ARG, force_buffer_publish(&fb, 1, 0, FORCE_BUFFER_POINTS + 1u));
    TEST_ASSERT_FALSE(force_buffer_pending(&fb, NULL)); /* nothing was published */
    expect(0, FORCE_BUFFER_EMPTY, 0, 0);
}

/* Guards: drop leaving the active or a waiting batch alive (safe-hold must
 * not resume an old plan), and the buffer not working after a drop. */
static void test_drop_forgets_everything(void)
{
    force_buffer_init(&fb);
    put_batch(1, 0, 100, false);
    expect(0, FORCE_BUFFER_POINT, 1, 0);
    put_batch(2, 100, 100, false);
    force_buffer_drop(&fb);
    expect(1, FORCE_BUFFER_EMPTY, 0, 0);
    expect(100, FORCE_BUFFER_EMPTY, 0, 0);
    put_batch(3, 120, 10, false);
    expect(120, FORCE_BUFFER_POINT, 3, 0);
}

/* Guards: a batch that becomes visible after its start tick (published
 * late) being played from point 0 instead of in time with the clock. */
static void test_late_publish_stays_time_aligned(void)
{
    force_buffer_init(&fb);
    put_batch(1, 10, 100, false);
    expect(13, FORCE_BUFFER_POINT, 1, 3);
}

/* Guards: the tick counter wrapping (after 497 days) breaking the start test. */
static void test_tick_wrap(void)
{
    const uint32_t start = 0xFFFFFFFEu;
    force_buffer_init(&fb);
    put_batch(1, start, 100, false);
    expect(0xFFFFFFFDu, FORCE_BUFFER_EMPTY, 0, 0);
    expect(0xFFFFFFFEu, FORCE_BUFFER_POINT, 1, 0);
    expect(0xFFFFFFFFu, FORCE_BUFFER_POINT, 1, 1);
    expect(0u, FORCE_BUFFER_POINT, 1, 2);
    expect(97u, FORCE_BUFFER_POINT, 1, 99);
    expect(98u, FORCE_BUFFER_UNDERRUN, 1, 99);
}

/* A producer that does one small step per call: begin, one point, ... publish. */
typedef struct {
    uint32_t next_id;
    int16_t written;     /* -1: not begun */
    uint32_t lead;
} producer_t;

static void producer_step(producer_t *p, uint32_t now)
{
    uint32_t m;
    if (p->written < 0) {
        if (force_buffer_begin(&fb, false) != FORCE_BUFFER_OK) return; /* busy: retry next step */
        p->written = 0;
        return;
    }
    /* Invariant: the producer never holds the active or a published slot. */
    TEST_ASSERT_TRUE(fb.filling != fb.active);
    TEST_ASSERT_TRUE(fb.published == 0u || fb.filling != (fb.published & 3u));
    if (p->written < (int16_t)FORCE_BUFFER_POINTS) {
        float f[FORCE_BUFFER_MOTORS];
        for (m = 0; m < FORCE_BUFFER_MOTORS; m++) f[m] = code(p->next_id, (uint32_t)p->written, m);
        TEST_ASSERT_EQUAL_INT(FORCE_BUFFER_OK, force_buffer_write_point(&fb, (uint16_t)p->written, f));
        p->written++;
        return;
    }
    TEST_ASSERT_EQUAL_INT(FORCE_BUFFER_OK, force_buffer_publish(&fb, p->next_id, now + p->lead, FORCE_BUFFER_POINTS));
    p->next_id++;
    p->written = -1;
}

/* Interleaves producer steps between every consumer tick (1 and 3 steps per
 * tick). Invariants at every tick: the five forces read belong to one batch
 * and one index (no torn read), the index is tick - start, a batch becomes
 * active exactly at its start tick, and batch ids never go backwards.
 * Guards: the consumer reading a slot the producer writes, a switch on the
 * wrong tick, or a publish visible before its data. */
static void test_interleaved_producer_and_consumer(void)
{
    int steps;
    for (steps = 1; steps <= 3; steps += 2) {
        producer_t p = {1u, -1, 5u};
        uint32_t t, last_id = 0, start_of[64], switches = 0;
        memset(start_of, 0, sizeof start_of);
        force_buffer_init(&fb);
        for (t = 0; t < 3000; t++) {
            float f[FORCE_BUFFER_MOTORS];
            force_buffer_position_t pos;
            force_buffer_read_t r;
            uint32_t pending_start, m;
            int s;
            for (s = 0; s < steps; s++) {
                bool had = force_buffer_pending(&fb, NULL);
                producer_step(&p, t);
                if (!had && force_buffer_pending(&fb, &pending_start) && p.next_id - 1u < 64u)
                    start_of[p.next_id - 1u] = pending_start;
            }
            r = force_buffer_read(&fb, t, f, &pos);
            if (r == FORCE_BUFFER_EMPTY) continue;
            TEST_ASSERT_TRUE(pos.batch_id >= last_id);
            last_id = pos.batch_id;
            if (pos.switched) {
                switches++;
                if (pos.batch_id < 64u) TEST_ASSERT_EQUAL_UINT32(start_of[pos.batch_id], t);
            }
            for (m = 0; m < FORCE_BUFFER_MOTORS; m++)
                TEST_ASSERT_EQUAL_FLOAT(code(pos.batch_id, pos.index, m), f[m]);
            if (r == FORCE_BUFFER_POINT && pos.batch_id < 64u)
                TEST_ASSERT_EQUAL_UINT32(t - start_of[pos.batch_id], pos.index);
        }
        TEST_ASSERT_GREATER_THAN(10, (int)switches);
    }
}

/* Guards: the publish sequence wrapping. It lives in 30 bits and skips 0, so
 * `published` never reads "nothing yet" (0) after 2^30 publishes: from the
 * largest sequence the next publish is sequence 1, is pending and is read. */
static void test_sequence_wrap_skips_zero(void)
{
    uint32_t start;
    force_buffer_init(&fb);
    put_batch(1, 0, 10, false);
    TEST_ASSERT_EQUAL_UINT32(1u, fb.seq);
    TEST_ASSERT_EQUAL_UINT32((1u << 2) | (fb.published & 3u), fb.published);
    expect(0, FORCE_BUFFER_POINT, 1, 0);
    fb.seq = 0x3FFFFFFEu;
    put_batch(2, 5, 10, false);
    TEST_ASSERT_EQUAL_UINT32(0x3FFFFFFFu, fb.seq);
    expect(5, FORCE_BUFFER_POINT, 2, 0);
    put_batch(3, 10, 10, false);
    TEST_ASSERT_EQUAL_UINT32(1u, fb.seq);                    /* wrapped past 0 */
    TEST_ASSERT_NOT_EQUAL(0u, fb.published);
    TEST_ASSERT_TRUE(force_buffer_pending(&fb, &start));
    TEST_ASSERT_EQUAL_UINT32(10u, start);
    TEST_ASSERT_EQUAL_INT(FORCE_BUFFER_ERR_BUSY, force_buffer_begin(&fb, false)); /* a small pub is still new */
    expect(9, FORCE_BUFFER_POINT, 2, 4);
    expect(10, FORCE_BUFFER_POINT, 3, 0);
    TEST_ASSERT_FALSE(force_buffer_pending(&fb, NULL));
}

/* Guards: the point-count and index limits at their exact edges: index
 * FORCE_BUFFER_POINTS - 1 and FORCE_BUFFER_POINTS points are accepted, one
 * more is not; a full batch reads its last point at start + POINTS - 1 and
 * underruns one tick later (a batch of one point underruns at start + 1). */
static void test_point_limits_at_their_edges(void)
{
    const float f[FORCE_BUFFER_MOTORS] = {1, 2, 3, 4, 5};
    force_buffer_init(&fb);
    TEST_ASSERT_EQUAL_INT(FORCE_BUFFER_OK, force_buffer_begin(&fb, false));
    TEST_ASSERT_EQUAL_INT(FORCE_BUFFER_OK, force_buffer_write_point(&fb, FORCE_BUFFER_POINTS - 1u, f));
    TEST_ASSERT_EQUAL_INT(FORCE_BUFFER_ERR_ARG, force_buffer_write_point(&fb, FORCE_BUFFER_POINTS, f));
    force_buffer_init(&fb);
    put_batch(4, 0, FORCE_BUFFER_POINTS, false);
    expect(FORCE_BUFFER_POINTS - 1u, FORCE_BUFFER_POINT, 4, FORCE_BUFFER_POINTS - 1u);
    expect(FORCE_BUFFER_POINTS, FORCE_BUFFER_UNDERRUN, 4, FORCE_BUFFER_POINTS - 1u);
    TEST_ASSERT_EQUAL_UINT32(1u, force_buffer_underruns(&fb));
    force_buffer_init(&fb);
    put_batch(5, 7, 1, false);
    expect(7, FORCE_BUFFER_POINT, 5, 0);
    expect(8, FORCE_BUFFER_UNDERRUN, 5, 0);
}

/* Guards: an init leaving a field (or padding) to whatever memory held. */
static void test_init_sets_every_field(void)
{
    ASSERT_INIT_DEFINES_EVERY_BYTE(force_buffer_t, force_buffer_init(x));
}

/* Invariant: begin with replace never picks the slot of the batch still waiting: until the new batch
 * is published the waiting one stays intact and is read at its start tick, then the new one wins at its. */
static void test_replace_leaves_the_waiting_slot_alone(void)
{
    uint16_t i;
    uint32_t m;
    force_buffer_init(&fb);
    put_batch(1, 0, 100, false);
    expect(0, FORCE_BUFFER_POINT, 1, 0);
    put_batch(2, 50, 100, false);
    TEST_ASSERT_EQUAL_INT(FORCE_BUFFER_OK, force_buffer_begin(&fb, true));
    TEST_ASSERT_TRUE(fb.filling != (fb.published & 3u));
    TEST_ASSERT_TRUE(fb.filling != fb.active);
    for (i = 0; i < 100; i++) {
        float f[FORCE_BUFFER_MOTORS];
        for (m = 0; m < FORCE_BUFFER_MOTORS; m++) f[m] = code(3, i, m);
        TEST_ASSERT_EQUAL_INT(FORCE_BUFFER_OK, force_buffer_write_point(&fb, i, f));
    }
    expect(50, FORCE_BUFFER_POINT, 2, 0);     /* batch 2, untouched by the filling */
    TEST_ASSERT_EQUAL_INT(FORCE_BUFFER_OK, force_buffer_publish(&fb, 3, 60, 100));
    expect(59, FORCE_BUFFER_POINT, 2, 9);
    expect(60, FORCE_BUFFER_POINT, 3, 0);
}

/* Invariant: a publish ends the filling: no write into, nor a second publish of, the slot just named
 * (the consumer may be reading it). */
static void test_publish_ends_the_filling(void)
{
    const float f[FORCE_BUFFER_MOTORS] = {1, 2, 3, 4, 5};
    force_buffer_init(&fb);
    put_batch(1, 0, 10, false);
    TEST_ASSERT_EQUAL_INT(FORCE_BUFFER_ERR_NOT_FILLING, force_buffer_write_point(&fb, 0, f));
    TEST_ASSERT_EQUAL_INT(FORCE_BUFFER_ERR_NOT_FILLING, force_buffer_publish(&fb, 2, 0, 10));
    expect(0, FORCE_BUFFER_POINT, 1, 0);
}

/* Invariant: every index at or above FORCE_BUFFER_POINTS is refused, not only the first one. */
static void test_far_index_refused(void)
{
    const float f[FORCE_BUFFER_MOTORS] = {1, 2, 3, 4, 5};
    force_buffer_init(&fb);
    TEST_ASSERT_EQUAL_INT(FORCE_BUFFER_OK, force_buffer_begin(&fb, false));
    TEST_ASSERT_EQUAL_INT(FORCE_BUFFER_ERR_ARG, force_buffer_write_point(&fb, FORCE_BUFFER_POINTS + 1u, f));
    TEST_ASSERT_EQUAL_INT(FORCE_BUFFER_ERR_ARG, force_buffer_write_point(&fb, 0xFFFFu, f));
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_empty_until_start_tick);
    RUN_TEST(test_index_follows_tick_then_underrun);
    RUN_TEST(test_switch_exactly_at_start_tick);
    RUN_TEST(test_busy_and_replace);
    RUN_TEST(test_producer_argument_checks);
    RUN_TEST(test_drop_forgets_everything);
    RUN_TEST(test_late_publish_stays_time_aligned);
    RUN_TEST(test_tick_wrap);
    RUN_TEST(test_interleaved_producer_and_consumer);
    RUN_TEST(test_init_sets_every_field);
    RUN_TEST(test_sequence_wrap_skips_zero);
    RUN_TEST(test_point_limits_at_their_edges);
    RUN_TEST(test_replace_leaves_the_waiting_slot_alone);
    RUN_TEST(test_publish_ends_the_filling);
    RUN_TEST(test_far_index_refused);
    UNITY_END();
    return 0;
}
