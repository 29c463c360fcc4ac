/*
 * Shared check of the Unity suites: an init function defines every byte of
 * its state (fields and padding) whatever memory held before. A field left
 * out reads garbage only on some runs (UBSan caught two such mutants).
 * Header-only, for test programs.
 */
#ifndef INIT_CHECK_H
#define INIT_CHECK_H

#include <string.h>

#include "unity.h"

/* Runs INIT (a statement using `x`, a pointer to a `type`) on a 0x00-filled
 * and on a 0xA5-filled state and asserts both come out byte-identical. */
#define ASSERT_INIT_DEFINES_EVERY_BYTE(type, INIT) \
    do { \
        static type init_a_, init_b_; \
        memset(&init_a_, 0x00, sizeof init_a_); \
        memset(&init_b_, 0xA5, sizeof init_b_); \
        { type *x = &init_a_; INIT; } \
        { type *x = &init_b_; INIT; } \
        TEST_ASSERT_EQUAL_MEMORY(&init_a_, &init_b_, sizeof init_a_); \
    } while (0)

#endif /* INIT_CHECK_H */
