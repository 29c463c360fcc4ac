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


/* Each case: one assertion that fails under Unity 2.6.1; the `unity:` comment
 * is the detail Unity prints for it (test_selfcheck.py checks the stand-in
 * prints the same). The cases marked "was loose" passed under the old
 * stand-in, which narrowed to int/unsigned before comparing. */

/* ---- floats ---- */
static void fail_float_within_just_outside(void) { TEST_ASSERT_FLOAT_WITHIN(0.5f, 1.0f, 1.5001f); } /* unity: Expected 1 Was 1.5001 */
static void fail_float_within_negative_delta_outside(void) { TEST_ASSERT_FLOAT_WITHIN(-0.5f, 1.0f, 0.4999f); } /* unity: Expected 1 Was 0.4999 */
static void fail_float_within_nan_actual(void) { TEST_ASSERT_FLOAT_WITHIN(1e30f, 1.0f, NAN); } /* unity: Expected 1 Was nan */
static void fail_float_within_inf_needs_equal_inf(void) { TEST_ASSERT_FLOAT_WITHIN(INFINITY, 1.0f, INFINITY); } /* unity: Expected 1 Was inf */
static void fail_equal_float_zero_needs_exact(void) { TEST_ASSERT_EQUAL_FLOAT(0.0f, 1e-30f); } /* unity: Expected 0 Was 1e-30 */
static void fail_equal_float_relative(void) { TEST_ASSERT_EQUAL_FLOAT(1000.0f, 1000.02f); } /* unity: Expected 1000 Was 1000.02 */
static void fail_equal_float_relative_negative(void) { TEST_ASSERT_EQUAL_FLOAT(-1000.0f, -1000.02f); } /* unity: Expected -1000 Was -1000.02 */
static void fail_nan_is_not_a_number(void) { TEST_ASSERT_EQUAL_FLOAT(1.0f, NAN); } /* unity: Expected 1 Was nan */
static void fail_opposite_infinities(void) { TEST_ASSERT_EQUAL_FLOAT(INFINITY, -INFINITY); } /* unity: Expected inf Was -inf */
static void fail_float_is_nan(void) { TEST_ASSERT_FLOAT_IS_NAN(1.0f); } /* unity: Expected NaN Was 1 */
static void fail_float_is_not_nan(void) { TEST_ASSERT_FLOAT_IS_NOT_NAN(NAN); } /* unity: Expected Not NaN Was nan */
static void fail_less_than_float_nan(void) { TEST_ASSERT_LESS_THAN_FLOAT(1.0f, NAN); } /* unity: Expected nan to be less than 1 */
static void fail_greater_than_float_equal(void) { TEST_ASSERT_GREATER_THAN_FLOAT(2.0f, 2.0f); } /* unity: Expected 2 to be greater than 2 */
static void fail_not_equal_same_float(void) { TEST_ASSERT_NOT_EQUAL(0.5f, 0.5f); } /* unity: Expected Not-Equal */
static void fail_array_last_element(void)
{
    const float e[3] = {1.0f, 2.0f, 3.0f};
    const float a[3] = {1.0f, 2.0f, 3.1f};
    TEST_ASSERT_EQUAL_FLOAT_ARRAY(e, a, 3); /* unity: Element 2 Expected 3 Was 3.1 */
}
static void fail_float_array_null_actual(void)
{
    const float e[1] = {1.0f};
    TEST_ASSERT_EQUAL_FLOAT_ARRAY(e, NULL, 1); /* unity: Actual pointer was NULL */
}

/* ---- integers ---- */
static void fail_equal_int_no_narrowing(void) { TEST_ASSERT_EQUAL_INT(-1, (uint32_t)0xFFFFFFFFu); } /* was loose. unity: Expected -1 Was 4294967295 */
static void fail_equal_int_above_32_bits(void) { TEST_ASSERT_EQUAL_INT(0x100000000LL, 0); } /* was loose. unity: Expected 4294967296 Was 0 */
static void fail_equal_no_narrowing(void) { TEST_ASSERT_EQUAL(0x7FFFFFFF00000005LL, 5); } /* was loose. unity: Expected 9223372032559808517 Was 5 */
static void fail_equal_uint_above_32_bits(void) { TEST_ASSERT_EQUAL_UINT(0x100000001ULL, 1u); } /* was loose. unity: Expected 4294967297 Was 1 */
static void fail_equal_uint_negative(void) { TEST_ASSERT_EQUAL_UINT(-1, 0xFFFFFFFFu); } /* was loose. unity: Expected 18446744073709551615 Was 4294967295 */
static void fail_int_within_above_32_bits(void) { TEST_ASSERT_INT_WITHIN(1, 0x100000000LL, 0); } /* was loose. unity: Values Not Within Delta 1 Expected 4294967296 Was 0 */
static void fail_int_within_no_narrowing(void) { TEST_ASSERT_INT_WITHIN(5, -1, (uint32_t)0xFFFFFFFFu); } /* was loose. unity: Values Not Within Delta 5 Expected -1 Was 4294967295 */
static void fail_uint8_mismatch(void) { TEST_ASSERT_EQUAL_UINT8(1, 2); } /* unity: Expected 1 Was 2 */
static void fail_int8_sign(void) { TEST_ASSERT_EQUAL_INT8(-1, 1); } /* unity: Expected -1 Was 1 */
static void fail_uint64_mismatch(void) { TEST_ASSERT_EQUAL_UINT64(UINT64_MAX, 0u); } /* unity: Expected 18446744073709551615 Was 0 */
static void fail_hex8_mismatch(void) { TEST_ASSERT_EQUAL_HEX8(0xAB, 0x1AC); } /* unity: Expected 0xAB Was 0xAC */
static void fail_hex32_mismatch(void) { TEST_ASSERT_EQUAL_HEX32(0xDEADBEEFu, 0u); } /* unity: Expected 0xDEADBEEF Was 0x00000000 */
static void fail_int_within(void) { TEST_ASSERT_INT_WITHIN(2, 10, 13); } /* unity: Values Not Within Delta 2 Expected 10 Was 13 */
static void fail_uint32_within_no_wrap(void) { TEST_ASSERT_UINT32_WITHIN(1u, 0u, 0xFFFFFFFFu); } /* unity: Values Not Within Delta 1 Expected 0 Was 4294967295 */
static void fail_greater_than(void) { TEST_ASSERT_GREATER_THAN(4, 4); } /* unity: Expected 4 to be greater than 4 */
static void fail_greater_or_equal(void) { TEST_ASSERT_GREATER_OR_EQUAL(4, 3); } /* unity: Expected 3 to be greater than or equal to 4 */
static void fail_less_or_equal_64_bit(void) { TEST_ASSERT_LESS_OR_EQUAL(0, 0x100000000LL); } /* unity: Expected 4294967296 to be less than or equal to 0 */
static void fail_uint8_array(void)
{
    const uint8_t e[2] = {1, 255}, a[2] = {1, 254};
    TEST_ASSERT_EQUAL_UINT8_ARRAY(e, a, 2); /* unity: Element 1 Expected 255 Was 254 */
}
static void fail_array_of_nothing(void)
{
    const int e[1] = {0};
    TEST_ASSERT_EQUAL_INT_ARRAY(e, e, 0); /* unity: You Asked Me To Compare Nothing, Which Was Pointless */
}

/* ---- memory, strings, booleans, control ---- */
static void fail_memory(void)
{
    const uint8_t e[2] = {1, 2}, a[2] = {1, 3};
    TEST_ASSERT_EQUAL_MEMORY(e, a, 2); /* unity: Memory Mismatch. Byte 1 Expected 0x02 Was 0x03 */
}
static void fail_string_null(void) { TEST_ASSERT_EQUAL_STRING("a", NULL); } /* unity: Expected 'a' Was NULL */
static void fail_false_is_true(void) { TEST_ASSERT_FALSE(1); } /* unity: Expected FALSE Was TRUE */
static void fail_message_replaces_default(void) { TEST_ASSERT_TRUE_MESSAGE(0, "my words only"); } /* unity: my words only */
static void fail_message_appended(void) { TEST_ASSERT_EQUAL_INT_MESSAGE(1, 2, "why"); } /* unity: Expected 1 Was 2. why */
static void fail_explicit(void) { TEST_FAIL_MESSAGE("explicit failure"); } /* unity: explicit failure */

/* Unity ignores assertions once a test has failed (RETURN_IF_FAIL_OR_IGNORE):
 * the failing tearDown() assertion below must not add a second line or a
 * second failure, and tearDown runs to its end. */
static int teardown_after_failure_ran, teardown_asserts;
static void fail_then_teardown_asserts(void)
{
    teardown_after_failure_ran = 0;
    teardown_asserts = 1;
    TEST_ASSERT_EQUAL_INT(1, 0); /* unity: Expected 1 Was 0 */
}
static void pass_after_failures(void) { TEST_ASSERT_EQUAL_INT(1, teardown_after_failure_ran); }

void setUp(void) {}
void tearDown(void)
{
    if (teardown_asserts) {
        teardown_asserts = 0;
        TEST_ASSERT_EQUAL_INT(5, 6); /* a no-op: the test already failed */
        teardown_after_failure_ran = 1;
    }
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(fail_float_within_just_outside);
    RUN_TEST(fail_float_within_negative_delta_outside);
    RUN_TEST(fail_float_within_nan_actual);
    RUN_TEST(fail_float_within_inf_needs_equal_inf);
    RUN_TEST(fail_equal_float_zero_needs_exact);
    RUN_TEST(fail_equal_float_relative);
    RUN_TEST(fail_equal_float_relative_negative);
    RUN_TEST(fail_nan_is_not_a_number);
    RUN_TEST(fail_opposite_infinities);
    RUN_TEST(fail_float_is_nan);
    RUN_TEST(fail_float_is_not_nan);
    RUN_TEST(fail_less_than_float_nan);
    RUN_TEST(fail_greater_than_float_equal);
    RUN_TEST(fail_not_equal_same_float);
    RUN_TEST(fail_array_last_element);
    RUN_TEST(fail_float_array_null_actual);
    RUN_TEST(fail_equal_int_no_narrowing);
    RUN_TEST(fail_equal_int_above_32_bits);
    RUN_TEST(fail_equal_no_narrowing);
    RUN_TEST(fail_equal_uint_above_32_bits);
    RUN_TEST(fail_equal_uint_negative);
    RUN_TEST(fail_int_within_above_32_bits);
    RUN_TEST(fail_int_within_no_narrowing);
    RUN_TEST(fail_uint8_mismatch);
    RUN_TEST(fail_int8_sign);
    RUN_TEST(fail_uint64_mismatch);
    RUN_TEST(fail_hex8_mismatch);
    RUN_TEST(fail_hex32_mismatch);
    RUN_TEST(fail_int_within);
    RUN_TEST(fail_uint32_within_no_wrap);
    RUN_TEST(fail_greater_than);
    RUN_TEST(fail_greater_or_equal);
    RUN_TEST(fail_less_or_equal_64_bit);
    RUN_TEST(fail_uint8_array);
    RUN_TEST(fail_array_of_nothing);
    RUN_TEST(fail_memory);
    RUN_TEST(fail_string_null);
    RUN_TEST(fail_false_is_true);
    RUN_TEST(fail_message_replaces_default);
    RUN_TEST(fail_message_appended);
    RUN_TEST(fail_explicit);
    RUN_TEST(fail_then_teardown_asserts);
    RUN_TEST(pass_after_failures);
    UNITY_END();
    return 0;
}
