/*
 * Deliberately overflowing suite, never run in place (its folder does not
 * start with test_). tools/tests/test_target_gates.py copies it into a scratch
 * project as test/test_stack_overflow/ and runs it on qemu-m4f: the MPU guard
 * below the 64 KB test stack must stop it with a reported STACK OVERFLOW and
 * an ERRORED suite, instead of the stack silently running into the heap.
 */
#include <stddef.h>
#include "unity.h"

void setUp(void) {}
void tearDown(void) {}

/* 1000 frames of at least 512 bytes, each written whole: about 8 times the
 * stack. Not a tail call (the sum is taken after the call returns), so every
 * frame stays. */
static unsigned deep(const volatile unsigned char *caller, unsigned n)
{
    volatile unsigned char frame[512];
    for (unsigned i = 0; i < sizeof frame; i++) frame[i] = (unsigned char)(n + i);
    frame[1] = caller ? caller[0] : 0u;
    return n == 0 ? frame[0] : deep(frame, n - 1) + frame[1];
}

static void overflow_the_stack(void) { TEST_ASSERT_GREATER_THAN(0, deep(NULL, 1000)); }

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(overflow_the_stack);
    UNITY_END();
    return 0;
}
