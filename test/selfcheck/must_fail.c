/*
 * Deliberately failing suite, never run in place (its folder does not start
 * with test_). tools/tests/test_selfcheck.py copies it into a scratch project
 * as test/test_must_fail/ and expects every `fail_*` test to be reported FAILED
 * and `pass_after_failures` PASSED: proof that a failing assertion turns
 * `pio test -e native` and `make test` red, and that one failure does not
 * swallow the tests after it.
 */
#include <math.h>
#include <stdint.h>
#include "unity.h"

void setUp(void) {}
void tearDown(void) {}

static void fail_float_within_just_outside(void) { TEST_ASSERT_FLOAT_WITHIN(0.5f, 1.0f, 1.5001f); }
static void fail_equal_float_zero_needs_exact(void) { TEST_ASSERT_EQUAL_FLOAT(0.0f, 1e-30f); }
static void fail_equal_float_relative(void) { TEST_ASSERT_EQUAL_FLOAT(1000.0f, 1000.02f); }
static void fail_nan_is_not_a_number(void) { TEST_ASSERT_EQUAL_FLOAT(1.0f, NAN); }
static void fail_opposite_infinities(void) { TEST_ASSERT_EQUAL_FLOAT(INFINITY, -INFINITY); }
static void fail_uint8_mismatch(void) { TEST_ASSERT_EQUAL_UINT8(1, 2); }
static void fail_int_within(void) { TEST_ASSERT_INT_WITHIN(2, 10, 13); }
static void fail_greater_than(void) { TEST_ASSERT_GREATER_THAN(4, 4); }
static void fail_array_last_element(void)
{
    const float e[3] = {1.0f, 2.0f, 3.0f};
    const float a[3] = {1.0f, 2.0f, 3.1f};
    TEST_ASSERT_EQUAL_FLOAT_ARRAY(e, a, 3);
}
static void fail_memory(void)
{
    const uint8_t e[2] = {1, 2}, a[2] = {1, 3};
    TEST_ASSERT_EQUAL_MEMORY(e, a, 2);
}
static void fail_false_is_true(void) { TEST_ASSERT_FALSE(1); }
static void fail_explicit(void) { TEST_FAIL_MESSAGE("explicit failure"); }
static void pass_after_failures(void) { TEST_ASSERT_EQUAL_INT(3, 3); }

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(fail_float_within_just_outside);
    RUN_TEST(fail_equal_float_zero_needs_exact);
    RUN_TEST(fail_equal_float_relative);
    RUN_TEST(fail_nan_is_not_a_number);
    RUN_TEST(fail_opposite_infinities);
    RUN_TEST(fail_uint8_mismatch);
    RUN_TEST(fail_int_within);
    RUN_TEST(fail_greater_than);
    RUN_TEST(fail_array_last_element);
    RUN_TEST(fail_memory);
    RUN_TEST(fail_false_is_true);
    RUN_TEST(fail_explicit);
    RUN_TEST(pass_after_failures);
    UNITY_END();
    return 0;
}
