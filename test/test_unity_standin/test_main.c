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
    UNITY_END();
    return 0; /* failures are read from the output: PlatformIO reports FAILED, not a signal */
}
