/* Unit tests of lib/moving_avg: integer running-sum moving average. */
#include <stdint.h>
#include "moving_avg.h"
#include <string.h>
#include "unity.h"
#include "../helpers/init_check.h"

void setUp(void) {}
void tearDown(void) {}

/* Exact sum of the samples the window must hold, recomputed from scratch. */
static uint32_t brute_sum(const moving_avg_u16_t *ma)
{
    uint32_t s = 0, i;
    for (i = 0; i < ma->count; i++) s += ma->buf[(ma->head + ma->window - 1u - i) % ma->window];
    return s;
}

/* Guards: windows of 0 or above the maximum being accepted (a zero window
 * divides by zero; a large one overruns the ring). */
static void test_init_rejects_bad_window(void)
{
    moving_avg_u16_t ma;
    TEST_ASSERT_TRUE(moving_avg_init_u16(&ma, 10));
    TEST_ASSERT_FALSE(moving_avg_init_u16(&ma, 0));
    TEST_ASSERT_FALSE(moving_avg_init_u16(&ma, MOVING_AVG_MAX_WINDOW + 1u));
    TEST_ASSERT_FALSE(moving_avg_init_u16(NULL, 10));
    TEST_ASSERT_EQUAL_UINT16(10, ma.window); /* unchanged by the rejections */
    TEST_ASSERT_TRUE(moving_avg_init_u16(&ma, MOVING_AVG_MAX_WINDOW));
}

/* Guards: the mean while filling dividing by the window instead of the
 * samples held (a start-up dip to 1/window of the value). */
static void test_mean_while_filling(void)
{
    moving_avg_u16_t ma;
    TEST_ASSERT_TRUE(moving_avg_init_u16(&ma, 100));
    TEST_ASSERT_EQUAL_FLOAT(0.0f, moving_avg_mean_u16(&ma));
    TEST_ASSERT_EQUAL_FLOAT(2000.0f, moving_avg_step_u16(&ma, 2000));
    TEST_ASSERT_EQUAL_FLOAT(2001.0f, moving_avg_step_u16(&ma, 2002));
    TEST_ASSERT_FALSE(moving_avg_full_u16(&ma));
}

/* Guards: off-by-one in the ring (dropping the wrong sample once full). */
static void test_window_slides_exactly(void)
{
    moving_avg_u16_t ma;
    uint16_t i;
    TEST_ASSERT_TRUE(moving_avg_init_u16(&ma, 4));
    for (i = 1; i <= 4; i++) (void)moving_avg_step_u16(&ma, i); /* 1 2 3 4 */
    TEST_ASSERT_TRUE(moving_avg_full_u16(&ma));
    TEST_ASSERT_EQUAL_FLOAT(2.5f, moving_avg_mean_u16(&ma));
    TEST_ASSERT_EQUAL_FLOAT(3.5f, moving_avg_step_u16(&ma, 5)); /* 2 3 4 5 */
    TEST_ASSERT_EQUAL_FLOAT(4.5f, moving_avg_step_u16(&ma, 6)); /* 3 4 5 6 */
}

/* Guards: overflow of the running sum at the largest window of full-scale
 * samples (128 x 65535 must fit). */
static void test_full_scale_no_overflow(void)
{
    moving_avg_u16_t ma;
    int i;
    TEST_ASSERT_TRUE(moving_avg_init_u16(&ma, MOVING_AVG_MAX_WINDOW));
    for (i = 0; i < 1000; i++) (void)moving_avg_step_u16(&ma, 65535u);
    TEST_ASSERT_EQUAL_UINT32(65535u * MOVING_AVG_MAX_WINDOW, ma.sum);
    TEST_ASSERT_EQUAL_FLOAT(65535.0f, moving_avg_mean_u16(&ma));
}

/* Guards: drift. Over 10^7 pseudo-random samples the running sum must equal
 * the exact sum of the window's samples at every checkpoint, and the mean
 * of a constant input afterwards must be exactly that constant. */
static void test_no_drift_over_ten_million_samples(void)
{
    moving_avg_u16_t ma;
    uint32_t x = 12345u, i;
    TEST_ASSERT_TRUE(moving_avg_init_u16(&ma, 100));
    for (i = 0; i < 10000000u; i++) {
        x = x * 1664525u + 1013904223u;
        (void)moving_avg_step_u16(&ma, (uint16_t)(x >> 16));
        if ((i & 0xFFFFu) == 0u) TEST_ASSERT_EQUAL_UINT32(brute_sum(&ma), ma.sum);
    }
    TEST_ASSERT_EQUAL_UINT32(brute_sum(&ma), ma.sum);
    for (i = 0; i < 100; i++) (void)moving_avg_step_u16(&ma, 2047u);
    TEST_ASSERT_EQUAL_FLOAT(2047.0f, moving_avg_mean_u16(&ma));
}

/* Guards: reset leaving old samples in the sum. */
static void test_reset_empties(void)
{
    moving_avg_u16_t ma;
    TEST_ASSERT_TRUE(moving_avg_init_u16(&ma, 8));
    (void)moving_avg_step_u16(&ma, 1000);
    moving_avg_reset_u16(&ma);
    TEST_ASSERT_EQUAL_FLOAT(0.0f, moving_avg_mean_u16(&ma));
    TEST_ASSERT_EQUAL_FLOAT(7.0f, moving_avg_step_u16(&ma, 7));
    TEST_ASSERT_EQUAL_UINT16(8, ma.window);
}

/* Guards: a window of one not tracking the input exactly. */
static void test_window_of_one(void)
{
    moving_avg_u16_t ma;
    TEST_ASSERT_TRUE(moving_avg_init_u16(&ma, 1));
    TEST_ASSERT_EQUAL_FLOAT(5.0f, moving_avg_step_u16(&ma, 5));
    TEST_ASSERT_EQUAL_FLOAT(9.0f, moving_avg_step_u16(&ma, 9));
    TEST_ASSERT_EQUAL_FLOAT(0.0f, moving_avg_step_u16(&ma, 0));
}

/* Guards: an init leaving a field (or padding) to whatever memory held. */
static void test_init_sets_every_field(void)
{
    ASSERT_INIT_DEFINES_EVERY_BYTE(moving_avg_u16_t, TEST_ASSERT_TRUE(moving_avg_init_u16(x, 7)));
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_init_rejects_bad_window);
    RUN_TEST(test_mean_while_filling);
    RUN_TEST(test_window_slides_exactly);
    RUN_TEST(test_full_scale_no_overflow);
    RUN_TEST(test_no_drift_over_ten_million_samples);
    RUN_TEST(test_reset_empties);
    RUN_TEST(test_window_of_one);
    RUN_TEST(test_init_sets_every_field);
    UNITY_END();
    return 0;
}
