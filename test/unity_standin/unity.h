/*
 * Unity-API stand-in for the offline `native` environment.
 *
 * Why it exists: the PlatformIO registry (where Unity comes from) cannot be
 * reached on our build machines, so `pio test -e native` compiles the tests
 * against this header instead. It is a strict SUBSET of Unity 2.6.1: every
 * macro here decides pass/fail as Unity's does and prints Unity's line
 * (`FILE:LINE:name:PASS|FAIL|IGNORE[: detail][. msg]`, the `N Tests N Failures
 * N Ignored` summary), so the `native-unity` env, which builds the same test
 * sources against the real Unity, gives the same verdicts. A macro Unity lacks
 * must never be added here. Only `native` puts this folder on the include path.
 *
 * Semantics copied from Unity 2.6.1 (unity.c / unity_internals.h, 64-bit host):
 *  - UNITY_INT / UNITY_UINT are 64 bits. EQUAL_INT, EQUAL_UINT, EQUAL,
 *    INT_WITHIN, GREATER/LESS_* cast only to UNITY_INT: no narrowing to int,
 *    so EQUAL_INT(-1, (uint32_t)0xFFFFFFFF) fails. The sized forms (INT8..32,
 *    UINT8..32, HEX8..32) cast to that width first (HEX as signed, as Unity).
 *    Numbers print by style: signed decimal, unsigned decimal, 0x + 2*size
 *    upper-case hex digits.
 *  - TEST_ASSERT_NOT_EQUAL(e, a) is Unity's UNITY_TEST_ASSERT((e) != (a)):
 *    C's != on the arguments' own types (0.5f vs 0.7f are not equal).
 *  - TEST_ASSERT_MESSAGE / _TRUE_MESSAGE / _FALSE_MESSAGE print the message
 *    instead of the default text (UNITY_TEST_ASSERT takes one message).
 *  - floats: FLOAT_WITHIN(d, e, a) passes iff |a - e| <= |d|; NaN == NaN and
 *    equal-signed infinities pass; any other NaN/Inf difference fails.
 *    EQUAL_FLOAT(e, a) is the same with d = e * 1e-5 (UNITY_FLOAT_PRECISION),
 *    so e == 0 needs an exact 0. EQUAL_FLOAT_ARRAY: per element
 *    d = |e[i]| * 1e-5; the same pointer passes, one NULL fails.
 *    GREATER/LESS_THAN_FLOAT fail on NaN. Floats print as Unity's
 *    UnityPrintFloat (7 significant digits, "nan", "inf", no "-0").
 *  - after a test has failed or been ignored every further assertion is a
 *    no-op (Unity's RETURN_IF_FAIL_OR_IGNORE), e.g. in tearDown();
 *  - a failing assertion ends the current test (longjmp), later ones still run;
 *  - setUp()/tearDown() are called around every test; the suite defines both.
 * Functions are weak so a suite may span several .c files.
 *
 * -DUNITY_STANDIN_REVERSE (not a Unity option; the order check of
 * tools/csuite.py --reverse): RUN_TEST only records its test and UNITY_END()
 * runs them last-first, so a test that leans on state an earlier test left
 * behind fails.
 *
 * -DUNITY_STANDIN_FAILFAST (not a Unity option; tools/mutate.py): the first
 * failing test ends the run (summary printed, exit status 1), so a mutant's
 * verdict, "some test fails", costs only the tests up to the first failure.
 */
#ifndef UNITY_STANDIN_H
#define UNITY_STANDIN_H

#include <math.h>
#include <setjmp.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#ifdef UNITY_STANDIN_FAILFAST
#include <stdlib.h> /* exit */
#endif

#define UNITY_FLOAT_PRECISION (0.00001f)
#define UNITY_WEAK __attribute__((weak))
#define UNITY_STANDIN_MAX_TESTS 512

typedef int64_t UNITY_INT;
typedef uint64_t UNITY_UINT;

/* Unity's display styles: size in bytes | range */
#define UNITY_RANGE_INT 0x10
#define UNITY_RANGE_UINT 0x20
#define UNITY_RANGE_HEX 0x40
#define UNITY_STYLE_INT ((int)sizeof(int) | UNITY_RANGE_INT)
#define UNITY_STYLE_UINT ((int)sizeof(unsigned) | UNITY_RANGE_UINT)

/* Unity's comparison flags */
#define UNITY_GREATER_THAN 0x1
#define UNITY_SMALLER_THAN 0x2
#define UNITY_EQUAL_TO 0x4

struct UnityStandinTest {
    void (*func)(void);
    const char *name;
    long line;
};

struct UnityStandinState {
    const char *file;
    const char *test_name;
    long test_line;
    unsigned tests, failures, ignored;
    int current_failed, current_ignored;
    jmp_buf abort_frame;
    unsigned queued;
    struct UnityStandinTest queue[UNITY_STANDIN_MAX_TESTS];
};

void setUp(void);
void tearDown(void);

UNITY_WEAK struct UnityStandinState Unity;

#define UNITY_RETURN_IF_DONE() \
    do { \
        if (Unity.current_failed || Unity.current_ignored) return; \
    } while (0)

UNITY_WEAK void UnityBegin(const char *file)
{
    memset(&Unity, 0, sizeof Unity);
    Unity.file = file;
}

/* The failure line: "FILE:LINE:name:FAIL" [":" detail] [". " msg], then bail. */
UNITY_WEAK void UnityFailLine(long line, const char *detail, const char *msg)
{
    printf("%s:%ld:%s:FAIL:", Unity.file, line, Unity.test_name);
    if (detail && detail[0]) printf(" %s", detail);
    if (msg) printf(". %s", msg);
    printf("\n");
    Unity.current_failed = 1;
    longjmp(Unity.abort_frame, 1);
}

/* Unity's UnityFail: "FILE:LINE:name:FAIL" [": " msg] */
UNITY_WEAK void UnityFail(const char *msg, long line)
{
    UNITY_RETURN_IF_DONE();
    printf("%s:%ld:%s:FAIL", Unity.file, line, Unity.test_name);
    if (msg) printf(":%s%s", msg[0] == ' ' ? "" : " ", msg);
    printf("\n");
    Unity.current_failed = 1;
    longjmp(Unity.abort_frame, 1);
}

UNITY_WEAK void UnityIgnore(const char *msg, long line)
{
    UNITY_RETURN_IF_DONE();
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

UNITY_WEAK void UnityRunOne(void (*func)(void), const char *name, long line)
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
    if (Unity.current_ignored) {
        Unity.ignored++;
    } else if (Unity.current_failed) {
        Unity.failures++;
#ifdef UNITY_STANDIN_FAILFAST
        printf("\n-----------------------\n%u Tests %u Failures %u Ignored \nFAIL (fail-fast)\n", Unity.tests,
               Unity.failures, Unity.ignored);
        fflush(stdout);
        exit(1);
#endif
    } else {
        printf("%s:%ld:%s:PASS\n", Unity.file, line, name);
    }
    Unity.current_failed = 0;
    Unity.current_ignored = 0;
    fflush(stdout);
}

UNITY_WEAK void UnityDefaultTestRun(void (*func)(void), const char *name, long line)
{
#ifdef UNITY_STANDIN_REVERSE
    if (Unity.queued < UNITY_STANDIN_MAX_TESTS) {
        struct UnityStandinTest t = {func, name, line};
        Unity.queue[Unity.queued++] = t;
        return;
    }
    printf("%s:%ld:%s:FAIL: more than %d tests: raise UNITY_STANDIN_MAX_TESTS\n", Unity.file, line, name,
           UNITY_STANDIN_MAX_TESTS);
    Unity.tests++;
    Unity.failures++;
#else
    UnityRunOne(func, name, line);
#endif
}

UNITY_WEAK int UnityEnd(void)
{
    while (Unity.queued > 0u) {
        const struct UnityStandinTest *t = &Unity.queue[--Unity.queued];
        UnityRunOne(t->func, t->name, t->line);
    }
    printf("\n-----------------------\n%u Tests %u Failures %u Ignored \n%s\n",
           Unity.tests, Unity.failures, Unity.ignored, Unity.failures ? "FAIL" : "OK");
    fflush(stdout);
    return (int)Unity.failures;
}

/* Unity's UnityPrintNumberByStyle into buf. */
UNITY_WEAK const char *UnityNumberText(char *buf, size_t cap, UNITY_INT n, int style)
{
    if ((style & UNITY_RANGE_INT) == UNITY_RANGE_INT) {
        snprintf(buf, cap, "%lld", (long long)n);
    } else if ((style & UNITY_RANGE_UINT) == UNITY_RANGE_UINT) {
        snprintf(buf, cap, "%llu", (unsigned long long)(UNITY_UINT)n);
    } else {
        int digits = (style & 0xF) * 2;
        UNITY_UINT v = (UNITY_UINT)n;
        if (digits < 16) v &= ((UNITY_UINT)1 << (4 * digits)) - 1u;
        snprintf(buf, cap, "0x%0*llX", digits, (unsigned long long)v);
    }
    return buf;
}

/* Unity's UnityPrintFloat: 7 significant digits; no sign on NaN or zero. */
UNITY_WEAK const char *UnityFloatText(char *buf, size_t cap, float f)
{
    const char *sign = f < 0.0f ? "-" : "";
    float m = f < 0.0f ? -f : f;
    if (m == 0.0f) snprintf(buf, cap, "0");
    else if (isnan(m)) snprintf(buf, cap, "nan");
    else if (isinf(m)) snprintf(buf, cap, "%sinf", sign);
    else snprintf(buf, cap, "%s%.7g", sign, (double)m);
    return buf;
}

/* UNITY_TEST_ASSERT(cond, line, message): the message is the whole detail. */
UNITY_WEAK void UnityAssertTrue(int cond, const char *text, long line)
{
    if (!cond) UnityFail(text, line);
}

UNITY_WEAK void UnityAssertEqualNumber(UNITY_INT expected, UNITY_INT actual, const char *msg, long line, int style)
{
    UNITY_RETURN_IF_DONE();
    if (expected != actual) {
        char e[40], a[40], buf[128];
        snprintf(buf, sizeof buf, "Expected %s Was %s", UnityNumberText(e, sizeof e, expected, style),
                 UnityNumberText(a, sizeof a, actual, style));
        UnityFailLine(line, buf, msg);
    }
}

UNITY_WEAK void UnityAssertNumbersWithin(UNITY_UINT delta, UNITY_INT expected, UNITY_INT actual, const char *msg,
                                         long line, int style)
{
    int failed;
    UNITY_RETURN_IF_DONE();
    if ((style & UNITY_RANGE_INT) == UNITY_RANGE_INT)
        failed = actual > expected ? ((UNITY_UINT)actual - (UNITY_UINT)expected) > delta
                                   : ((UNITY_UINT)expected - (UNITY_UINT)actual) > delta;
    else
        failed = (UNITY_UINT)actual > (UNITY_UINT)expected ? ((UNITY_UINT)actual - (UNITY_UINT)expected) > delta
                                                           : ((UNITY_UINT)expected - (UNITY_UINT)actual) > delta;
    if (failed) {
        char d[40], e[40], a[40], buf[160];
        snprintf(buf, sizeof buf, "Values Not Within Delta %s Expected %s Was %s",
                 UnityNumberText(d, sizeof d, (UNITY_INT)delta, style), UnityNumberText(e, sizeof e, expected, style),
                 UnityNumberText(a, sizeof a, actual, style));
        UnityFailLine(line, buf, msg);
    }
}

/* Unity's UnityAssertGreaterOrLessOrEqualNumber (compare: UNITY_* flags). */
UNITY_WEAK void UnityAssertCompare(UNITY_INT threshold, UNITY_INT actual, int compare, const char *msg, long line,
                                   int style)
{
    int failed = 0;
    UNITY_RETURN_IF_DONE();
    if (threshold == actual && !(compare & UNITY_EQUAL_TO)) failed = 1;
    if ((style & UNITY_RANGE_INT) == UNITY_RANGE_INT) {
        if (actual > threshold && (compare & UNITY_SMALLER_THAN)) failed = 1;
        if (actual < threshold && (compare & UNITY_GREATER_THAN)) failed = 1;
    } else {
        if ((UNITY_UINT)actual > (UNITY_UINT)threshold && (compare & UNITY_SMALLER_THAN)) failed = 1;
        if ((UNITY_UINT)actual < (UNITY_UINT)threshold && (compare & UNITY_GREATER_THAN)) failed = 1;
    }
    if (failed) {
        char t[40], a[40], buf[160];
        snprintf(buf, sizeof buf, "Expected %s%s%s%s", UnityNumberText(a, sizeof a, actual, style),
                 (compare & UNITY_GREATER_THAN) ? " to be greater than " : " to be less than ",
                 (compare & UNITY_EQUAL_TO) ? "or equal to " : "", UnityNumberText(t, sizeof t, threshold, style));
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
    UNITY_RETURN_IF_DONE();
    if (!UnityFloatsWithin(delta, expected, actual)) {
        char e[40], a[40], buf[128];
        snprintf(buf, sizeof buf, "Expected %s Was %s", UnityFloatText(e, sizeof e, expected),
                 UnityFloatText(a, sizeof a, actual));
        UnityFailLine(line, buf, msg);
    }
}

/* Unity's UnityAssertGreaterOrLessFloat: "not success" fails, so NaN fails. */
UNITY_WEAK void UnityAssertFloatCompare(float threshold, float actual, int compare, const char *msg, long line)
{
    int failed = 0;
    UNITY_RETURN_IF_DONE();
    if (!(actual < threshold) && (compare & UNITY_SMALLER_THAN)) failed = 1;
    if (!(actual > threshold) && (compare & UNITY_GREATER_THAN)) failed = 1;
    if ((compare & UNITY_EQUAL_TO) && UnityFloatsWithin(threshold * UNITY_FLOAT_PRECISION, threshold, actual))
        failed = 0;
    if (failed) {
        char t[40], a[40], buf[160];
        snprintf(buf, sizeof buf, "Expected %s%s%s%s", UnityFloatText(a, sizeof a, actual),
                 (compare & UNITY_GREATER_THAN) ? " to be greater than " : " to be less than ",
                 (compare & UNITY_EQUAL_TO) ? "or equal to " : "", UnityFloatText(t, sizeof t, threshold));
        UnityFailLine(line, buf, msg);
    }
}

/* Unity's UnityAssertFloatSpecial for the NaN trait. */
UNITY_WEAK void UnityAssertFloatIsNan(float actual, int should_be_nan, const char *msg, long line)
{
    UNITY_RETURN_IF_DONE();
    if ((isnan(actual) ? 1 : 0) != should_be_nan) {
        char a[40], buf[96];
        snprintf(buf, sizeof buf, "Expected %sNaN Was %s", should_be_nan ? "" : "Not ",
                 UnityFloatText(a, sizeof a, actual));
        UnityFailLine(line, buf, msg);
    }
}

/* Unity's checks before comparing arrays: nothing to compare fails, the same
 * pointer (NULL included) passes (returns 1), one NULL fails. */
UNITY_WEAK int UnityArraysTrivial(const void *expected, const void *actual, unsigned n, const char *msg, long line)
{
    if (n == 0) UnityFailLine(line, "You Asked Me To Compare Nothing, Which Was Pointless", msg);
    if (expected == actual) return 1;
    if (expected == NULL) UnityFailLine(line, "Expected pointer to be NULL", msg);
    if (actual == NULL) UnityFailLine(line, "Actual pointer was NULL", msg);
    return 0;
}

UNITY_WEAK void UnityAssertEqualFloatArray(const float *expected, const float *actual, unsigned n, const char *msg, long line)
{
    unsigned i;
    UNITY_RETURN_IF_DONE();
    if (UnityArraysTrivial(expected, actual, n, msg, line)) return;
    for (i = 0; i < n; i++) {
        float d = expected[i] * UNITY_FLOAT_PRECISION;
        if (d < 0) d = -d;
        if (!UnityFloatsWithin(d, expected[i], actual[i])) {
            char e[40], a[40], buf[128];
            snprintf(buf, sizeof buf, "Element %u Expected %s Was %s", i, UnityFloatText(e, sizeof e, expected[i]),
                     UnityFloatText(a, sizeof a, actual[i]));
            UnityFailLine(line, buf, msg);
        }
    }
}

/* Unity's UnityAssertEqualIntArray: elements of `size` bytes read as signed
 * and masked to that width for unsigned and hex styles. */
UNITY_WEAK void UnityAssertEqualIntArray(const void *expected, const void *actual, unsigned n, unsigned size, int style,
                                         const char *msg, long line)
{
    unsigned i;
    UNITY_RETURN_IF_DONE();
    if (UnityArraysTrivial(expected, actual, n, msg, line)) return;
    for (i = 0; i < n; i++) {
        UNITY_INT e, a;
        const unsigned char *pe = (const unsigned char *)expected + (size_t)i * size;
        const unsigned char *pa = (const unsigned char *)actual + (size_t)i * size;
        switch (size) {
        case 1: e = *(const int8_t *)pe; a = *(const int8_t *)pa; break;
        case 2: e = *(const int16_t *)pe; a = *(const int16_t *)pa; break;
        case 8: e = *(const int64_t *)pe; a = *(const int64_t *)pa; break;
        default: e = *(const int32_t *)pe; a = *(const int32_t *)pa; break;
        }
        if (!((style & UNITY_RANGE_INT) == UNITY_RANGE_INT) && size < 8u) {
            UNITY_INT mask = (UNITY_INT)(((UNITY_UINT)1 << (8u * size)) - 1u);
            e &= mask;
            a &= mask;
        }
        if (e != a) {
            char et[40], at[40], buf[128];
            snprintf(buf, sizeof buf, "Element %u Expected %s Was %s", i, UnityNumberText(et, sizeof et, e, style),
                     UnityNumberText(at, sizeof at, a, style));
            UnityFailLine(line, buf, msg);
        }
    }
}

UNITY_WEAK void UnityAssertEqualMemory(const void *expected, const void *actual, unsigned len, const char *msg, long line)
{
    unsigned i;
    UNITY_RETURN_IF_DONE();
    if (UnityArraysTrivial(expected, actual, len, msg, line)) return;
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
    UNITY_RETURN_IF_DONE();
    if (expected != actual && (!expected || !actual || strcmp(expected, actual) != 0)) {
        char buf[256];
        snprintf(buf, sizeof buf, "Expected %s%s%s Was %s%s%s", expected ? "'" : "", expected ? expected : "NULL",
                 expected ? "'" : "", actual ? "'" : "", actual ? actual : "NULL", actual ? "'" : "");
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

/* ---- booleans and pointers (UNITY_TEST_ASSERT: one message) ---- */
#define TEST_ASSERT_MESSAGE(c, m) UnityAssertTrue((c) ? 1 : 0, (m), __LINE__)
#define TEST_ASSERT(c) UnityAssertTrue((c) ? 1 : 0, " Expression Evaluated To FALSE", __LINE__)
#define TEST_ASSERT_TRUE(c) UnityAssertTrue((c) ? 1 : 0, " Expected TRUE Was FALSE", __LINE__)
#define TEST_ASSERT_TRUE_MESSAGE(c, m) UnityAssertTrue((c) ? 1 : 0, (m), __LINE__)
#define TEST_ASSERT_FALSE(c) UnityAssertTrue((c) ? 0 : 1, " Expected FALSE Was TRUE", __LINE__)
#define TEST_ASSERT_FALSE_MESSAGE(c, m) UnityAssertTrue((c) ? 0 : 1, (m), __LINE__)
#define TEST_ASSERT_NULL(p) UnityAssertTrue((p) == NULL, " Expected NULL", __LINE__)
#define TEST_ASSERT_NOT_NULL(p) UnityAssertTrue((p) != NULL, " Expected Non-NULL", __LINE__)
#define TEST_ASSERT_NOT_EQUAL(e, a) UnityAssertTrue(((e) != (a)) ? 1 : 0, " Expected Not-Equal", __LINE__)

/* ---- integers: as Unity, the sized forms cast to their width, the others only to UNITY_INT ---- */
#define UNITY_EQ(T, e, a, m, style) UnityAssertEqualNumber((UNITY_INT)(T)(e), (UNITY_INT)(T)(a), (m), __LINE__, (style))
#define TEST_ASSERT_EQUAL(e, a) UNITY_EQ(UNITY_INT, e, a, NULL, UNITY_STYLE_INT)
#define TEST_ASSERT_EQUAL_MESSAGE(e, a, m) UNITY_EQ(UNITY_INT, e, a, m, UNITY_STYLE_INT)
#define TEST_ASSERT_EQUAL_INT(e, a) UNITY_EQ(UNITY_INT, e, a, NULL, UNITY_STYLE_INT)
#define TEST_ASSERT_EQUAL_INT_MESSAGE(e, a, m) UNITY_EQ(UNITY_INT, e, a, m, UNITY_STYLE_INT)
#define TEST_ASSERT_EQUAL_INT8(e, a) UNITY_EQ(int8_t, e, a, NULL, 1 | UNITY_RANGE_INT)
#define TEST_ASSERT_EQUAL_INT16(e, a) UNITY_EQ(int16_t, e, a, NULL, 2 | UNITY_RANGE_INT)
#define TEST_ASSERT_EQUAL_INT32(e, a) UNITY_EQ(int32_t, e, a, NULL, 4 | UNITY_RANGE_INT)
#define TEST_ASSERT_EQUAL_INT32_MESSAGE(e, a, m) UNITY_EQ(int32_t, e, a, m, 4 | UNITY_RANGE_INT)
#define TEST_ASSERT_EQUAL_INT64(e, a) UNITY_EQ(UNITY_INT, e, a, NULL, 8 | UNITY_RANGE_INT)
#define TEST_ASSERT_EQUAL_UINT(e, a) UNITY_EQ(UNITY_INT, e, a, NULL, UNITY_STYLE_UINT)
#define TEST_ASSERT_EQUAL_UINT_MESSAGE(e, a, m) UNITY_EQ(UNITY_INT, e, a, m, UNITY_STYLE_UINT)
#define TEST_ASSERT_EQUAL_UINT8(e, a) UNITY_EQ(uint8_t, e, a, NULL, 1 | UNITY_RANGE_UINT)
#define TEST_ASSERT_EQUAL_UINT8_MESSAGE(e, a, m) UNITY_EQ(uint8_t, e, a, m, 1 | UNITY_RANGE_UINT)
#define TEST_ASSERT_EQUAL_UINT16(e, a) UNITY_EQ(uint16_t, e, a, NULL, 2 | UNITY_RANGE_UINT)
#define TEST_ASSERT_EQUAL_UINT16_MESSAGE(e, a, m) UNITY_EQ(uint16_t, e, a, m, 2 | UNITY_RANGE_UINT)
#define TEST_ASSERT_EQUAL_UINT32(e, a) UNITY_EQ(uint32_t, e, a, NULL, 4 | UNITY_RANGE_UINT)
#define TEST_ASSERT_EQUAL_UINT32_MESSAGE(e, a, m) UNITY_EQ(uint32_t, e, a, m, 4 | UNITY_RANGE_UINT)
#define TEST_ASSERT_EQUAL_UINT64(e, a) UNITY_EQ(UNITY_INT, e, a, NULL, 8 | UNITY_RANGE_UINT)
#define TEST_ASSERT_EQUAL_HEX8(e, a) UNITY_EQ(int8_t, e, a, NULL, 1 | UNITY_RANGE_HEX)
#define TEST_ASSERT_EQUAL_HEX16(e, a) UNITY_EQ(int16_t, e, a, NULL, 2 | UNITY_RANGE_HEX)
#define TEST_ASSERT_EQUAL_HEX32(e, a) UNITY_EQ(int32_t, e, a, NULL, 4 | UNITY_RANGE_HEX)
#define TEST_ASSERT_EQUAL_HEX32_MESSAGE(e, a, m) UNITY_EQ(int32_t, e, a, m, 4 | UNITY_RANGE_HEX)
#define TEST_ASSERT_INT_WITHIN(d, e, a) UnityAssertNumbersWithin((UNITY_UINT)(d), (UNITY_INT)(e), (UNITY_INT)(a), NULL, __LINE__, UNITY_STYLE_INT)
#define TEST_ASSERT_INT_WITHIN_MESSAGE(d, e, a, m) UnityAssertNumbersWithin((UNITY_UINT)(d), (UNITY_INT)(e), (UNITY_INT)(a), (m), __LINE__, UNITY_STYLE_INT)
#define TEST_ASSERT_UINT32_WITHIN(d, e, a) UnityAssertNumbersWithin((UNITY_UINT)(uint32_t)(d), (UNITY_INT)(uint32_t)(e), (UNITY_INT)(uint32_t)(a), NULL, __LINE__, 4 | UNITY_RANGE_UINT)
#define UNITY_CMP(t, a, c, m) UnityAssertCompare((UNITY_INT)(t), (UNITY_INT)(a), (c), (m), __LINE__, UNITY_STYLE_INT)
#define TEST_ASSERT_GREATER_THAN(t, a) UNITY_CMP(t, a, UNITY_GREATER_THAN, NULL)
#define TEST_ASSERT_GREATER_THAN_MESSAGE(t, a, m) UNITY_CMP(t, a, UNITY_GREATER_THAN, m)
#define TEST_ASSERT_LESS_THAN(t, a) UNITY_CMP(t, a, UNITY_SMALLER_THAN, NULL)
#define TEST_ASSERT_LESS_THAN_MESSAGE(t, a, m) UNITY_CMP(t, a, UNITY_SMALLER_THAN, m)
#define TEST_ASSERT_GREATER_OR_EQUAL(t, a) UNITY_CMP(t, a, UNITY_GREATER_THAN | UNITY_EQUAL_TO, NULL)
#define TEST_ASSERT_LESS_OR_EQUAL(t, a) UNITY_CMP(t, a, UNITY_SMALLER_THAN | UNITY_EQUAL_TO, NULL)
#define TEST_ASSERT_LESS_OR_EQUAL_MESSAGE(t, a, m) UNITY_CMP(t, a, UNITY_SMALLER_THAN | UNITY_EQUAL_TO, m)

/* ---- floats ---- */
#define TEST_ASSERT_FLOAT_WITHIN(d, e, a) UnityAssertFloatsWithin((float)(d), (float)(e), (float)(a), NULL, __LINE__)
#define TEST_ASSERT_FLOAT_WITHIN_MESSAGE(d, e, a, m) UnityAssertFloatsWithin((float)(d), (float)(e), (float)(a), (m), __LINE__)
#define TEST_ASSERT_EQUAL_FLOAT(e, a) UnityAssertFloatsWithin((float)(e) * UNITY_FLOAT_PRECISION, (float)(e), (float)(a), NULL, __LINE__)
#define TEST_ASSERT_EQUAL_FLOAT_MESSAGE(e, a, m) UnityAssertFloatsWithin((float)(e) * UNITY_FLOAT_PRECISION, (float)(e), (float)(a), (m), __LINE__)
#define TEST_ASSERT_EQUAL_FLOAT_ARRAY(e, a, n) UnityAssertEqualFloatArray((e), (a), (unsigned)(n), NULL, __LINE__)
#define TEST_ASSERT_GREATER_THAN_FLOAT(t, a) UnityAssertFloatCompare((float)(t), (float)(a), UNITY_GREATER_THAN, NULL, __LINE__)
#define TEST_ASSERT_LESS_THAN_FLOAT(t, a) UnityAssertFloatCompare((float)(t), (float)(a), UNITY_SMALLER_THAN, NULL, __LINE__)
#define TEST_ASSERT_FLOAT_IS_NAN(a) UnityAssertFloatIsNan((float)(a), 1, NULL, __LINE__)
#define TEST_ASSERT_FLOAT_IS_NOT_NAN(a) UnityAssertFloatIsNan((float)(a), 0, NULL, __LINE__)

/* ---- arrays, memory, strings ---- */
#define TEST_ASSERT_EQUAL_INT_ARRAY(e, a, n) UnityAssertEqualIntArray((e), (a), (unsigned)(n), sizeof(int), UNITY_STYLE_INT, NULL, __LINE__)
#define TEST_ASSERT_EQUAL_INT16_ARRAY(e, a, n) UnityAssertEqualIntArray((e), (a), (unsigned)(n), 2, 2 | UNITY_RANGE_INT, NULL, __LINE__)
#define TEST_ASSERT_EQUAL_INT32_ARRAY(e, a, n) UnityAssertEqualIntArray((e), (a), (unsigned)(n), 4, 4 | UNITY_RANGE_INT, NULL, __LINE__)
#define TEST_ASSERT_EQUAL_UINT8_ARRAY(e, a, n) UnityAssertEqualIntArray((e), (a), (unsigned)(n), 1, 1 | UNITY_RANGE_UINT, NULL, __LINE__)
#define TEST_ASSERT_EQUAL_UINT16_ARRAY(e, a, n) UnityAssertEqualIntArray((e), (a), (unsigned)(n), 2, 2 | UNITY_RANGE_UINT, NULL, __LINE__)
#define TEST_ASSERT_EQUAL_UINT32_ARRAY(e, a, n) UnityAssertEqualIntArray((e), (a), (unsigned)(n), 4, 4 | UNITY_RANGE_UINT, NULL, __LINE__)
#define TEST_ASSERT_EQUAL_HEX8_ARRAY(e, a, n) UnityAssertEqualIntArray((e), (a), (unsigned)(n), 1, 1 | UNITY_RANGE_HEX, NULL, __LINE__)
#define TEST_ASSERT_EQUAL_MEMORY(e, a, n) UnityAssertEqualMemory((e), (a), (unsigned)(n), NULL, __LINE__)
#define TEST_ASSERT_EQUAL_MEMORY_MESSAGE(e, a, n, m) UnityAssertEqualMemory((e), (a), (unsigned)(n), (m), __LINE__)
#define TEST_ASSERT_EQUAL_STRING(e, a) UnityAssertEqualString((e), (a), NULL, __LINE__)
#define TEST_ASSERT_EQUAL_STRING_MESSAGE(e, a, m) UnityAssertEqualString((e), (a), (m), __LINE__)

#endif /* UNITY_STANDIN_H */
