/*
 * Pins the pass side of the Unity-API stand-in at its boundaries, so that it
 * never accepts less than Unity accepts (tools/tests/test_selfcheck.py pins the
 * fail side in a scratch copy). Every assertion here also passes under real
 * Unity in the `native-unity` env.
 */
#include <math.h>
#include <stdint.h>
#include "unity.h"

void setUp(void) {}
void tearDown(void) {}

/* Guards: a tolerance check that is off by one ulp or uses < instead of <=. */
static void test_float_within_is_inclusive(void)
{
    TEST_ASSERT_FLOAT_WITHIN(0.5f, 1.0f, 1.5f);
    TEST_ASSERT_FLOAT_WITHIN(0.5f, 1.0f, 0.5f);
    TEST_ASSERT_FLOAT_WITHIN(-0.5f, 1.0f, 1.5f); /* Unity takes |delta| */
}

/* Guards: EQUAL_FLOAT must use a relative tolerance of 1e-5 of expected. */
static void test_equal_float_relative_precision(void)
{
    TEST_ASSERT_EQUAL_FLOAT(1000.0f, 1000.009f);
    TEST_ASSERT_EQUAL_FLOAT(0.0f, 0.0f);
    TEST_ASSERT_EQUAL_FLOAT(-2.0f, -2.00001f);
}

/* Guards: Unity treats NaN==NaN and same-signed infinities as equal. */
static void test_float_special_values(void)
{
    TEST_ASSERT_EQUAL_FLOAT(NAN, NAN);
    TEST_ASSERT_EQUAL_FLOAT(INFINITY, INFINITY);
    TEST_ASSERT_FLOAT_IS_NAN(NAN);
    TEST_ASSERT_FLOAT_IS_NOT_NAN(1.0f);
}

/* Guards: integer asserts compare at the named width, as Unity casts. */
static void test_integer_widths(void)
{
    TEST_ASSERT_EQUAL_UINT8(0x1FF, 0xFF);
    TEST_ASSERT_EQUAL_INT16(-1, 0xFFFF);
    TEST_ASSERT_EQUAL_UINT32(4000000000u, 4000000000u);
    TEST_ASSERT_EQUAL_INT(-7, -7);
    TEST_ASSERT_INT_WITHIN(2, 10, 12);
    TEST_ASSERT_GREATER_THAN(3, 4);
    TEST_ASSERT_LESS_THAN(3, 2);
    TEST_ASSERT_GREATER_OR_EQUAL(3, 3);
    TEST_ASSERT_LESS_OR_EQUAL(3, 3);
}

/* Guards: arrays compare every element, not only the first. */
static void test_arrays(void)
{
    const float fe[3] = {1.0f, 2.0f, 3.0f};
    const float fa[3] = {1.0f, 2.0f, 3.00002f};
    const uint8_t be[4] = {0, 1, 254, 255};
    const int ie[2] = {-1, 5};
    TEST_ASSERT_EQUAL_FLOAT_ARRAY(fe, fa, 3);
    TEST_ASSERT_EQUAL_UINT8_ARRAY(be, be, 4);
    TEST_ASSERT_EQUAL_INT_ARRAY(ie, ie, 2);
    TEST_ASSERT_EQUAL_MEMORY(be, be, sizeof be);
}

static void test_booleans(void)
{
    TEST_ASSERT_TRUE(1);
    TEST_ASSERT_FALSE(0);
    TEST_ASSERT(2 > 1);
    TEST_ASSERT_NOT_NULL(&Unity);
}

/* Guards: an ignored test is reported IGNORE, not PASS or FAIL. */
static void test_ignore_is_reported(void)
{
    TEST_IGNORE_MESSAGE("ignored on purpose: proves IGNORE is parsed");
}

/* Guards: the 64-bit integer rules of Unity 2.6.1 (UNITY_INT is 64 bits, the
 * sized forms cast to their width, HEX8..32 compare as signed of that width). */
static void test_integers_are_64_bit(void)
{
    TEST_ASSERT_EQUAL_INT64(INT64_MIN, INT64_MIN);
    TEST_ASSERT_EQUAL_UINT64(UINT64_MAX, UINT64_MAX);
    TEST_ASSERT_EQUAL_INT(0x100000000LL, 0x100000000LL);
    TEST_ASSERT_EQUAL_UINT(0xFFFFFFFFu, 0xFFFFFFFFu);
    TEST_ASSERT_EQUAL_INT32(-1, 0xFFFFFFFFu);          /* cast to int32 first */
    TEST_ASSERT_EQUAL_UINT32(0x1FFFFFFFFULL, 0xFFFFFFFFu); /* cast to uint32 first */
    TEST_ASSERT_EQUAL_HEX8(0x1FF, 0xFF);
    TEST_ASSERT_EQUAL_HEX32(0xFFFFFFFFu, -1);
    TEST_ASSERT_INT_WITHIN(1, 0x100000000LL, 0x100000001LL);
    TEST_ASSERT_INT_WITHIN(3, -2, 1);
    TEST_ASSERT_UINT32_WITHIN(1u, 0xFFFFFFFFu, 0xFFFFFFFEu);
    TEST_ASSERT_GREATER_THAN(0, 0x100000000LL);
    TEST_ASSERT_LESS_THAN(0, -0x100000000LL);
    TEST_ASSERT_LESS_OR_EQUAL(-1, -1);
}

/* Guards: TEST_ASSERT_NOT_EQUAL is C's != on the arguments' own types (Unity's
 * UNITY_TEST_ASSERT): floats that differ below 1 are not equal. */
static void test_not_equal_uses_the_arguments_types(void)
{
    TEST_ASSERT_NOT_EQUAL(0.5f, 0.7f);
    TEST_ASSERT_NOT_EQUAL(0x100000000LL, 0);
    TEST_ASSERT_NOT_EQUAL(-1, 1);
}

/* Guards: Unity's float edge rules: a NaN delta compares false (passes), an
 * infinite delta passes finite values, arrays use |e| * 1e-5 per element, the
 * same array pointer (NULL too) passes, NaN == NaN in arrays, GREATER/LESS on
 * ordinary values. */
static void test_float_edge_rules(void)
{
    const float e[2] = {-1000.0f, NAN};
    const float a[2] = {-1000.009f, NAN};
    TEST_ASSERT_FLOAT_WITHIN(NAN, 1.0f, 2.0f);
    TEST_ASSERT_FLOAT_WITHIN(INFINITY, 1.0f, 1e30f);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, -INFINITY, -INFINITY);
    TEST_ASSERT_EQUAL_FLOAT(-1000.0f, -1000.009f);
    TEST_ASSERT_EQUAL_FLOAT_ARRAY(e, a, 2);
    TEST_ASSERT_EQUAL_FLOAT_ARRAY((const float *)NULL, (const float *)NULL, 1);
    TEST_ASSERT_GREATER_THAN_FLOAT(1.0f, 1.0001f);
    TEST_ASSERT_LESS_THAN_FLOAT(1.0f, 0.9999f);
    TEST_ASSERT_EQUAL_STRING(NULL, NULL);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_float_within_is_inclusive);
    RUN_TEST(test_equal_float_relative_precision);
    RUN_TEST(test_float_special_values);
    RUN_TEST(test_integer_widths);
    RUN_TEST(test_arrays);
    RUN_TEST(test_booleans);
    RUN_TEST(test_ignore_is_reported);
    RUN_TEST(test_integers_are_64_bit);
    RUN_TEST(test_not_equal_uses_the_arguments_types);
    RUN_TEST(test_float_edge_rules);
    UNITY_END();
    return 0; /* failures are read from the output: PlatformIO reports FAILED, not a signal */
}
