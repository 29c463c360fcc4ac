/*
 * Unity-API stand-in for the offline `native` environment.
 *
 * Why it exists: the PlatformIO registry (where Unity comes from) cannot be
 * reached on our build machines, so `pio test -e native` compiles the tests
 * against this header instead. It is a strict SUBSET of Unity 2.6: every macro
 * here behaves as Unity's does (pass/fail decision, float tolerance rules,
 * output lines `FILE:LINE:name:PASS|FAIL|IGNORE[: msg]` and the
 * `N Tests N Failures N Ignored` summary), so the `native-unity` env, which
 * builds the same test sources against the real Unity, gives the same verdicts.
 * A macro Unity lacks must never be added here. Only `native` puts this folder
 * on the include path.
 *
 * Semantics copied from Unity:
 *  - a failing assertion ends the current test (longjmp), later ones still run;
 *  - TEST_ASSERT_FLOAT_WITHIN(d, e, a): passes iff |a - e| <= |d|; NaN==NaN and
 *    equal-signed infinities pass; any other NaN/Inf difference fails;
 *  - TEST_ASSERT_EQUAL_FLOAT(e, a): the same with d = e * 1e-5
 *    (UNITY_FLOAT_PRECISION), so e == 0 needs an exact 0;
 *  - integer asserts compare after casting to the named width;
 *  - setUp()/tearDown() are called around every test; the suite defines both.
 * Functions are weak so a suite may span several .c files.
 */
#ifndef UNITY_STANDIN_H
#define UNITY_STANDIN_H

#include <math.h>
#include <setjmp.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#define UNITY_FLOAT_PRECISION (0.00001f)
#define UNITY_WEAK __attribute__((weak))

typedef long long UNITY_INT;
typedef unsigned long long UNITY_UINT;

struct UnityStandinState {
    const char *file;
    const char *test_name;
    long test_line;
    unsigned tests, failures, ignored;
    int current_failed, current_ignored;
    jmp_buf abort_frame;
};

void setUp(void);
void tearDown(void);

UNITY_WEAK struct UnityStandinState Unity;

UNITY_WEAK void UnityBegin(const char *file)
{
    memset(&Unity, 0, sizeof Unity);
    Unity.file = file;
}

UNITY_WEAK void UnityFailLine(long line, const char *detail, const char *msg)
{
    printf("%s:%ld:%s:FAIL", Unity.file, line, Unity.test_name);
    if (detail && detail[0]) printf(": %s", detail);
    if (msg) printf("%s%s", (detail && detail[0]) ? ". " : ": ", msg);
    printf("\n");
    Unity.current_failed = 1;
    longjmp(Unity.abort_frame, 1);
}

UNITY_WEAK void UnityFail(const char *msg, long line)
{
    UnityFailLine(line, "", msg);
}

UNITY_WEAK void UnityIgnore(const char *msg, long line)
{
    printf("%s:%ld:%s:IGNORE", Unity.file, line, Unity.test_name);
    if (msg) printf(": %s", msg);
    printf("\n");
    Unity.current_ignored = 1;
    longjmp(Unity.abort_frame, 1);
}

UNITY_WEAK void UnityMessage(const char *msg, long line)
{
    printf("%s:%ld:%s:INFO: %s\n", Unity.file, line, Unity.test_name, msg);
}

UNITY_WEAK void UnityDefaultTestRun(void (*func)(void), const char *name, long line)
{
    Unity.test_name = name;
    Unity.test_line = line;
    Unity.tests++;
    Unity.current_failed = 0;
    Unity.current_ignored = 0;
    if (setjmp(Unity.abort_frame) == 0) {
        setUp();
        func();
    }
    if (setjmp(Unity.abort_frame) == 0) tearDown();
    if (Unity.current_failed) {
        Unity.failures++;
    } else if (Unity.current_ignored) {
        Unity.ignored++;
    } else {
        printf("%s:%ld:%s:PASS\n", Unity.file, line, name);
    }
    fflush(stdout);
}

UNITY_WEAK int UnityEnd(void)
{
    printf("\n-----------------------\n%u Tests %u Failures %u Ignored \n%s\n",
           Unity.tests, Unity.failures, Unity.ignored, Unity.failures ? "FAIL" : "OK");
    fflush(stdout);
    return (int)Unity.failures;
}

UNITY_WEAK void UnityAssertTrue(int cond, const char *detail, const char *msg, long line)
{
    if (!cond) UnityFailLine(line, detail, msg);
}

UNITY_WEAK void UnityAssertEqualNumber(UNITY_INT expected, UNITY_INT actual, const char *msg, long line)
{
    if (expected != actual) {
        char buf[96];
        snprintf(buf, sizeof buf, "Expected %lld Was %lld", expected, actual);
        UnityFailLine(line, buf, msg);
    }
}

UNITY_WEAK void UnityAssertEqualUnsigned(UNITY_UINT expected, UNITY_UINT actual, const char *msg, long line)
{
    if (expected != actual) {
        char buf[96];
        snprintf(buf, sizeof buf, "Expected %llu Was %llu", expected, actual);
        UnityFailLine(line, buf, msg);
    }
}

UNITY_WEAK void UnityAssertNotEqualNumber(UNITY_INT expected, UNITY_INT actual, const char *msg, long line)
{
    if (expected == actual) {
        char buf[96];
        snprintf(buf, sizeof buf, "Expected Not-Equal %lld", expected);
        UnityFailLine(line, buf, msg);
    }
}

UNITY_WEAK void UnityAssertNumbersWithin(UNITY_UINT delta, UNITY_INT expected, UNITY_INT actual, const char *msg, long line)
{
    UNITY_UINT diff = expected > actual ? (UNITY_UINT)(expected - actual) : (UNITY_UINT)(actual - expected);
    if (diff > delta) {
        char buf[128];
        snprintf(buf, sizeof buf, "Values Not Within Delta %llu Expected %lld Was %lld", delta, expected, actual);
        UnityFailLine(line, buf, msg);
    }
}

/* threshold comparison, as Unity's UnityAssertGreaterOrLessOrEqualNumber:
 * op 1: actual > threshold, 2: actual < threshold, 3: >=, 4: <= */
UNITY_WEAK void UnityAssertCompare(UNITY_INT threshold, UNITY_INT actual, int op, const char *msg, long line)
{
    int ok = (op == 1) ? actual > threshold : (op == 2) ? actual < threshold
           : (op == 3) ? actual >= threshold : actual <= threshold;
    if (!ok) {
        static const char *names[] = {"", "greater than", "less than", "greater or equal to", "less or equal to"};
        char buf[128];
        snprintf(buf, sizeof buf, "Expected %s %lld Was %lld", names[op], threshold, actual);
        UnityFailLine(line, buf, msg);
    }
}

UNITY_WEAK int UnityFloatsWithin(float delta, float expected, float actual)
{
    float diff;
    if (isinf(expected) && isinf(actual) && ((expected < 0) == (actual < 0))) return 1;
    if (isnan(expected) && isnan(actual)) return 1;
    diff = actual - expected;
    if (diff < 0) diff = -diff;
    if (delta < 0) delta = -delta;
    return !(isnan(diff) || isinf(diff) || (diff > delta));
}

UNITY_WEAK void UnityAssertFloatsWithin(float delta, float expected, float actual, const char *msg, long line)
{
    if (!UnityFloatsWithin(delta, expected, actual)) {
        char buf[128];
        snprintf(buf, sizeof buf, "Expected %.9g Was %.9g", (double)expected, (double)actual);
        UnityFailLine(line, buf, msg);
    }
}

UNITY_WEAK void UnityAssertFloatCompare(float threshold, float actual, int less, const char *msg, long line)
{
    if (less ? !(actual < threshold) : !(actual > threshold)) {
        char buf[128];
        snprintf(buf, sizeof buf, "Expected %s %.9g Was %.9g", less ? "less than" : "greater than",
                 (double)threshold, (double)actual);
        UnityFailLine(line, buf, msg);
    }
}

UNITY_WEAK void UnityAssertEqualFloatArray(const float *expected, const float *actual, unsigned n, const char *msg, long line)
{
    unsigned i;
    if (n == 0) UnityFailLine(line, "You Asked Me To Compare Nothing, Which Was Pointless", msg);
    for (i = 0; i < n; i++) {
        if (!UnityFloatsWithin(expected[i] * UNITY_FLOAT_PRECISION, expected[i], actual[i])) {
            char buf[128];
            snprintf(buf, sizeof buf, "Element %u Expected %.9g Was %.9g", i, (double)expected[i], (double)actual[i]);
            UnityFailLine(line, buf, msg);
        }
    }
}

/* element-wise integer arrays; `size` is the element width in bytes, values
 * compared as signed or unsigned of that width, like Unity's styles */
UNITY_WEAK void UnityAssertEqualIntArray(const void *expected, const void *actual, unsigned n, unsigned size, int is_signed, const char *msg, long line)
{
    unsigned i;
    if (n == 0) UnityFailLine(line, "You Asked Me To Compare Nothing, Which Was Pointless", msg);
    for (i = 0; i < n; i++) {
        UNITY_INT e = 0, a = 0;
        const unsigned char *pe = (const unsigned char *)expected + (size_t)i * size;
        const unsigned char *pa = (const unsigned char *)actual + (size_t)i * size;
        switch (size) {
        case 1: e = is_signed ? *(const int8_t *)pe : *(const uint8_t *)pe; a = is_signed ? *(const int8_t *)pa : *(const uint8_t *)pa; break;
        case 2: e = is_signed ? *(const int16_t *)pe : *(const uint16_t *)pe; a = is_signed ? *(const int16_t *)pa : *(const uint16_t *)pa; break;
        case 4: e = is_signed ? *(const int32_t *)pe : (UNITY_INT)*(const uint32_t *)pe; a = is_signed ? *(const int32_t *)pa : (UNITY_INT)*(const uint32_t *)pa; break;
        default: e = *(const int64_t *)pe; a = *(const int64_t *)pa; break;
        }
        if (e != a) {
            char buf[128];
            snprintf(buf, sizeof buf, "Element %u Expected %lld Was %lld", i, e, a);
            UnityFailLine(line, buf, msg);
        }
    }
}

UNITY_WEAK void UnityAssertEqualMemory(const void *expected, const void *actual, unsigned len, const char *msg, long line)
{
    unsigned i;
    if (len == 0) UnityFailLine(line, "You Asked Me To Compare Nothing, Which Was Pointless", msg);
    for (i = 0; i < len; i++) {
        unsigned e = ((const unsigned char *)expected)[i], a = ((const unsigned char *)actual)[i];
        if (e != a) {
            char buf[96];
            snprintf(buf, sizeof buf, "Memory Mismatch. Byte %u Expected 0x%02X Was 0x%02X", i, e, a);
            UnityFailLine(line, buf, msg);
        }
    }
}

UNITY_WEAK void UnityAssertEqualString(const char *expected, const char *actual, const char *msg, long line)
{
    if (expected != actual && (!expected || !actual || strcmp(expected, actual) != 0)) {
        char buf[256];
        snprintf(buf, sizeof buf, "Expected '%s' Was '%s'", expected ? expected : "NULL", actual ? actual : "NULL");
        UnityFailLine(line, buf, msg);
    }
}

/* ---- running ---- */
#define UNITY_BEGIN() UnityBegin(__FILE__)
#define UNITY_END() UnityEnd()
#define RUN_TEST(func) UnityDefaultTestRun(func, #func, __LINE__)

/* ---- control ---- */
#define TEST_FAIL() UnityFail(NULL, __LINE__)
#define TEST_FAIL_MESSAGE(m) UnityFail((m), __LINE__)
#define TEST_IGNORE() UnityIgnore(NULL, __LINE__)
#define TEST_IGNORE_MESSAGE(m) UnityIgnore((m), __LINE__)
#define TEST_MESSAGE(m) UnityMessage((m), __LINE__)

/* ---- booleans and pointers ---- */
#define TEST_ASSERT_MESSAGE(c, m) UnityAssertTrue((c) ? 1 : 0, "Expression Evaluated To FALSE", (m), __LINE__)
#define TEST_ASSERT(c) TEST_ASSERT_MESSAGE(c, NULL)
#define TEST_ASSERT_TRUE(c) UnityAssertTrue((c) ? 1 : 0, "Expected TRUE Was FALSE", NULL, __LINE__)
#define TEST_ASSERT_TRUE_MESSAGE(c, m) UnityAssertTrue((c) ? 1 : 0, "Expected TRUE Was FALSE", (m), __LINE__)
#define TEST_ASSERT_FALSE(c) UnityAssertTrue((c) ? 0 : 1, "Expected FALSE Was TRUE", NULL, __LINE__)
#define TEST_ASSERT_FALSE_MESSAGE(c, m) UnityAssertTrue((c) ? 0 : 1, "Expected FALSE Was TRUE", (m), __LINE__)
#define TEST_ASSERT_NULL(p) UnityAssertTrue((p) == NULL, "Expected NULL", NULL, __LINE__)
#define TEST_ASSERT_NOT_NULL(p) UnityAssertTrue((p) != NULL, "Expected Non-NULL", NULL, __LINE__)

/* ---- integers ---- */
#define UNITY_EQ_S(T, e, a, m) UnityAssertEqualNumber((UNITY_INT)(T)(e), (UNITY_INT)(T)(a), (m), __LINE__)
#define UNITY_EQ_U(T, e, a, m) UnityAssertEqualUnsigned((UNITY_UINT)(T)(e), (UNITY_UINT)(T)(a), (m), __LINE__)
#define TEST_ASSERT_EQUAL(e, a) UNITY_EQ_S(int, e, a, NULL)
#define TEST_ASSERT_EQUAL_MESSAGE(e, a, m) UNITY_EQ_S(int, e, a, m)
#define TEST_ASSERT_EQUAL_INT(e, a) UNITY_EQ_S(int, e, a, NULL)
#define TEST_ASSERT_EQUAL_INT_MESSAGE(e, a, m) UNITY_EQ_S(int, e, a, m)
#define TEST_ASSERT_EQUAL_INT8(e, a) UNITY_EQ_S(int8_t, e, a, NULL)
#define TEST_ASSERT_EQUAL_INT16(e, a) UNITY_EQ_S(int16_t, e, a, NULL)
#define TEST_ASSERT_EQUAL_INT32(e, a) UNITY_EQ_S(int32_t, e, a, NULL)
#define TEST_ASSERT_EQUAL_INT32_MESSAGE(e, a, m) UNITY_EQ_S(int32_t, e, a, m)
#define TEST_ASSERT_EQUAL_INT64(e, a) UNITY_EQ_S(int64_t, e, a, NULL)
#define TEST_ASSERT_EQUAL_UINT(e, a) UNITY_EQ_U(unsigned, e, a, NULL)
#define TEST_ASSERT_EQUAL_UINT_MESSAGE(e, a, m) UNITY_EQ_U(unsigned, e, a, m)
#define TEST_ASSERT_EQUAL_UINT8(e, a) UNITY_EQ_U(uint8_t, e, a, NULL)
#define TEST_ASSERT_EQUAL_UINT8_MESSAGE(e, a, m) UNITY_EQ_U(uint8_t, e, a, m)
#define TEST_ASSERT_EQUAL_UINT16(e, a) UNITY_EQ_U(uint16_t, e, a, NULL)
#define TEST_ASSERT_EQUAL_UINT16_MESSAGE(e, a, m) UNITY_EQ_U(uint16_t, e, a, m)
#define TEST_ASSERT_EQUAL_UINT32(e, a) UNITY_EQ_U(uint32_t, e, a, NULL)
#define TEST_ASSERT_EQUAL_UINT32_MESSAGE(e, a, m) UNITY_EQ_U(uint32_t, e, a, m)
#define TEST_ASSERT_EQUAL_UINT64(e, a) UNITY_EQ_U(uint64_t, e, a, NULL)
#define TEST_ASSERT_EQUAL_HEX8(e, a) UNITY_EQ_U(uint8_t, e, a, NULL)
#define TEST_ASSERT_EQUAL_HEX16(e, a) UNITY_EQ_U(uint16_t, e, a, NULL)
#define TEST_ASSERT_EQUAL_HEX32(e, a) UNITY_EQ_U(uint32_t, e, a, NULL)
#define TEST_ASSERT_EQUAL_HEX32_MESSAGE(e, a, m) UNITY_EQ_U(uint32_t, e, a, m)
#define TEST_ASSERT_NOT_EQUAL(e, a) UnityAssertNotEqualNumber((UNITY_INT)(e), (UNITY_INT)(a), NULL, __LINE__)
#define TEST_ASSERT_INT_WITHIN(d, e, a) UnityAssertNumbersWithin((UNITY_UINT)(d), (UNITY_INT)(int)(e), (UNITY_INT)(int)(a), NULL, __LINE__)
#define TEST_ASSERT_INT_WITHIN_MESSAGE(d, e, a, m) UnityAssertNumbersWithin((UNITY_UINT)(d), (UNITY_INT)(int)(e), (UNITY_INT)(int)(a), (m), __LINE__)
#define TEST_ASSERT_UINT32_WITHIN(d, e, a) UnityAssertNumbersWithin((UNITY_UINT)(d), (UNITY_INT)(uint32_t)(e), (UNITY_INT)(uint32_t)(a), NULL, __LINE__)
#define TEST_ASSERT_GREATER_THAN(t, a) UnityAssertCompare((UNITY_INT)(t), (UNITY_INT)(a), 1, NULL, __LINE__)
#define TEST_ASSERT_GREATER_THAN_MESSAGE(t, a, m) UnityAssertCompare((UNITY_INT)(t), (UNITY_INT)(a), 1, (m), __LINE__)
#define TEST_ASSERT_LESS_THAN(t, a) UnityAssertCompare((UNITY_INT)(t), (UNITY_INT)(a), 2, NULL, __LINE__)
#define TEST_ASSERT_LESS_THAN_MESSAGE(t, a, m) UnityAssertCompare((UNITY_INT)(t), (UNITY_INT)(a), 2, (m), __LINE__)
#define TEST_ASSERT_GREATER_OR_EQUAL(t, a) UnityAssertCompare((UNITY_INT)(t), (UNITY_INT)(a), 3, NULL, __LINE__)
#define TEST_ASSERT_LESS_OR_EQUAL(t, a) UnityAssertCompare((UNITY_INT)(t), (UNITY_INT)(a), 4, NULL, __LINE__)
#define TEST_ASSERT_LESS_OR_EQUAL_MESSAGE(t, a, m) UnityAssertCompare((UNITY_INT)(t), (UNITY_INT)(a), 4, (m), __LINE__)

/* ---- floats ---- */
#define TEST_ASSERT_FLOAT_WITHIN(d, e, a) UnityAssertFloatsWithin((float)(d), (float)(e), (float)(a), NULL, __LINE__)
#define TEST_ASSERT_FLOAT_WITHIN_MESSAGE(d, e, a, m) UnityAssertFloatsWithin((float)(d), (float)(e), (float)(a), (m), __LINE__)
#define TEST_ASSERT_EQUAL_FLOAT(e, a) UnityAssertFloatsWithin((float)(e) * UNITY_FLOAT_PRECISION, (float)(e), (float)(a), NULL, __LINE__)
#define TEST_ASSERT_EQUAL_FLOAT_MESSAGE(e, a, m) UnityAssertFloatsWithin((float)(e) * UNITY_FLOAT_PRECISION, (float)(e), (float)(a), (m), __LINE__)
#define TEST_ASSERT_EQUAL_FLOAT_ARRAY(e, a, n) UnityAssertEqualFloatArray((e), (a), (unsigned)(n), NULL, __LINE__)
#define TEST_ASSERT_GREATER_THAN_FLOAT(t, a) UnityAssertFloatCompare((float)(t), (float)(a), 0, NULL, __LINE__)
#define TEST_ASSERT_LESS_THAN_FLOAT(t, a) UnityAssertFloatCompare((float)(t), (float)(a), 1, NULL, __LINE__)
#define TEST_ASSERT_FLOAT_IS_NAN(a) UnityAssertTrue(isnan((float)(a)) ? 1 : 0, "Expected NaN", NULL, __LINE__)
#define TEST_ASSERT_FLOAT_IS_NOT_NAN(a) UnityAssertTrue(isnan((float)(a)) ? 0 : 1, "Expected Not NaN", NULL, __LINE__)

/* ---- arrays, memory, strings ---- */
#define TEST_ASSERT_EQUAL_INT_ARRAY(e, a, n) UnityAssertEqualIntArray((e), (a), (unsigned)(n), sizeof(int), 1, NULL, __LINE__)
#define TEST_ASSERT_EQUAL_INT16_ARRAY(e, a, n) UnityAssertEqualIntArray((e), (a), (unsigned)(n), 2, 1, NULL, __LINE__)
#define TEST_ASSERT_EQUAL_INT32_ARRAY(e, a, n) UnityAssertEqualIntArray((e), (a), (unsigned)(n), 4, 1, NULL, __LINE__)
#define TEST_ASSERT_EQUAL_UINT8_ARRAY(e, a, n) UnityAssertEqualIntArray((e), (a), (unsigned)(n), 1, 0, NULL, __LINE__)
#define TEST_ASSERT_EQUAL_UINT16_ARRAY(e, a, n) UnityAssertEqualIntArray((e), (a), (unsigned)(n), 2, 0, NULL, __LINE__)
#define TEST_ASSERT_EQUAL_UINT32_ARRAY(e, a, n) UnityAssertEqualIntArray((e), (a), (unsigned)(n), 4, 0, NULL, __LINE__)
#define TEST_ASSERT_EQUAL_HEX8_ARRAY(e, a, n) UnityAssertEqualIntArray((e), (a), (unsigned)(n), 1, 0, NULL, __LINE__)
#define TEST_ASSERT_EQUAL_MEMORY(e, a, n) UnityAssertEqualMemory((e), (a), (unsigned)(n), NULL, __LINE__)
#define TEST_ASSERT_EQUAL_MEMORY_MESSAGE(e, a, n, m) UnityAssertEqualMemory((e), (a), (unsigned)(n), (m), __LINE__)
#define TEST_ASSERT_EQUAL_STRING(e, a) UnityAssertEqualString((e), (a), NULL, __LINE__)
#define TEST_ASSERT_EQUAL_STRING_MESSAGE(e, a, m) UnityAssertEqualString((e), (a), (m), __LINE__)

#endif /* UNITY_STANDIN_H */
