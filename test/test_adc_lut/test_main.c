/* Unit tests of lib/adc_lut: ADC linearisation table from a loop-back sweep. */
#include <math.h>
#include <string.h>
#include "adc_lut.h"
#include "unity.h"
#include "../helpers/init_check.h"

void setUp(void) {}
void tearDown(void) {}

#define N_SWEEP 256

static float volts[N_SWEEP];
static uint16_t raws[N_SWEEP];

/* A plausible ESP32 ADC (11 dB): dead below 0.1 V, bowed in the middle,
 * clipped at 4095 above about 3.1 V. Returns raw counts for v volts. */
static float esp32_curve(float v)
{
    float x = (v - 0.1f) / 3.0f;
    float r;
    if (x < 0.0f) return 0.0f;
    r = 4095.0f * (x + 0.06f * x * (1.0f - x)); /* concave bow, up to ~60 counts */
    return r > 4095.0f ? 4095.0f : r;
}

/* Deterministic noise in [-amp, amp]. */
static float noise(unsigned *state, float amp)
{
    *state = *state * 1103515245u + 12345u;
    return amp * (((float)((*state >> 16) & 0x7FFFu) / 16383.5f) - 1.0f);
}

/* The 8-bit DAC sweep 0..3.3 V through the curve above, with +-amp counts of noise. */
static void make_sweep(float amp)
{
    unsigned st = 7u;
    int i;
    for (i = 0; i < N_SWEEP; i++) {
        float r;
        volts[i] = 3.3f * (float)i / 255.0f;
        r = esp32_curve(volts[i]) + noise(&st, amp);
        if (r < 0.0f) r = 0.0f;
        if (r > 4095.0f) r = 4095.0f;
        raws[i] = (uint16_t)(r + 0.5f);
    }
}

static void assert_monotonic(const adc_lut_t *lut)
{
    uint32_t r;
    uint16_t prev = 0;
    for (r = 0; r < ADC_LUT_KNOTS - 1u; r++) TEST_ASSERT_TRUE(lut->knot[r + 1] >= lut->knot[r]);
    for (r = 0; r <= ADC_LUT_RAW_MAX; r++) {
        uint16_t v = adc_lut_apply(lut, (uint16_t)r);
        TEST_ASSERT_TRUE(v >= prev);
        prev = v;
    }
}

/* Guards: the ideal line off by more than rounding at its ends and middle. */
static void test_linear_table(void)
{
    adc_lut_t lut;
    TEST_ASSERT_EQUAL_INT(ADC_LUT_OK, adc_lut_init_linear(&lut, 3.3f));
    TEST_ASSERT_EQUAL_UINT16(0, adc_lut_apply(&lut, 0));
    TEST_ASSERT_UINT32_WITHIN(1, 33000, adc_lut_apply(&lut, 4095));
    TEST_ASSERT_UINT32_WITHIN(1, 16496, adc_lut_apply(&lut, 2047)); /* 2047 * 3.3 / 4095 = 1.64960 V */
    TEST_ASSERT_EQUAL_INT(ADC_LUT_ERR_VOLTAGE, adc_lut_init_linear(&lut, 0.0f));
    TEST_ASSERT_EQUAL_INT(ADC_LUT_ERR_VOLTAGE, adc_lut_init_linear(&lut, -1.0f));
    TEST_ASSERT_EQUAL_INT(ADC_LUT_ERR_VOLTAGE, adc_lut_init_linear(&lut, NAN));
    TEST_ASSERT_EQUAL_INT(ADC_LUT_ERR_VOLTAGE, adc_lut_init_linear(&lut, 7.0f));
    TEST_ASSERT_EQUAL_INT(ADC_LUT_ERR_NULL, adc_lut_init_linear(NULL, 3.3f));
}

/* Guards: raw readings above 12 bits indexing past the table. */
static void test_apply_clamps_raw(void)
{
    adc_lut_t lut;
    TEST_ASSERT_EQUAL_INT(ADC_LUT_OK, adc_lut_init_linear(&lut, 3.3f));
    TEST_ASSERT_EQUAL_UINT16(adc_lut_apply(&lut, 4095), adc_lut_apply(&lut, 4096));
    TEST_ASSERT_EQUAL_UINT16(adc_lut_apply(&lut, 4095), adc_lut_apply(&lut, 65535));
}

/* Guards: a noise-free linear sweep not reproducing the line (bad fit or
 * interpolation): error at most 1 mV (1.25 counts; the sweep's readings are
 * rounded to whole counts) everywhere. */
static void test_build_from_clean_linear_sweep(void)
{
    adc_lut_t lut;
    int i;
    for (i = 0; i < N_SWEEP; i++) {
        volts[i] = 3.3f * (float)i / 255.0f;
        raws[i] = (uint16_t)(volts[i] / 3.3f * 4095.0f + 0.5f);
    }
    TEST_ASSERT_EQUAL_INT(ADC_LUT_OK, adc_lut_build(&lut, volts, raws, N_SWEEP));
    for (i = 0; i <= 4095; i += 5)
        TEST_ASSERT_FLOAT_WITHIN(0.001f, (float)i * 3.3f / 4095.0f, (float)adc_lut_apply(&lut, (uint16_t)i) * ADC_LUT_UNIT_V);
}

/* Guards: the ESP32's bow not being corrected, or noise making the table
 * non-monotonic. With +-20 counts of noise the linearised voltage must be
 * within 15 mV of the truth over 0.2..3.0 V (uncorrected the bow is ~45 mV)
 * and non-decreasing over every raw value. */
static void test_build_from_noisy_esp32_sweep(void)
{
    adc_lut_t lut;
    float v;
    make_sweep(20.0f);
    TEST_ASSERT_EQUAL_INT(ADC_LUT_OK, adc_lut_build(&lut, volts, raws, N_SWEEP));
    assert_monotonic(&lut);
    for (v = 0.2f; v <= 3.0f; v += 0.01f) {
        uint16_t raw = (uint16_t)(esp32_curve(v) + 0.5f);
        TEST_ASSERT_FLOAT_WITHIN(0.015f, v, (float)adc_lut_apply(&lut, raw) * ADC_LUT_UNIT_V);
    }
}

/* Guards: the monotonic fix-up. A reading that goes backwards is pooled with
 * its neighbour (isotonic least squares): raws 100, 300, 200, 400 ... give
 * the middle two one block at their mean reading 250 and mean voltage. */
static void test_backwards_reading_is_pooled(void)
{
    adc_lut_t lut;
    const float v[8] = {0.0f, 0.1f, 0.2f, 0.3f, 0.4f, 0.5f, 0.6f, 0.7f};
    const uint16_t r[8] = {0, 256, 768, 512, 1024, 1280, 1536, 1792};
    TEST_ASSERT_EQUAL_INT(ADC_LUT_OK, adc_lut_build(&lut, v, r, 8));
    assert_monotonic(&lut);
    /* pooled block: raw 640 at 0.25 V; knot 20 is raw 640 */
    TEST_ASSERT_UINT32_WITHIN(1, 2500, lut.knot[20]);
    TEST_ASSERT_UINT32_WITHIN(1, 1000, lut.knot[8]);  /* raw 256 -> 0.1 V, untouched */
    TEST_ASSERT_UINT32_WITHIN(1, 7000, lut.knot[56]); /* raw 1792 -> 0.7 V: last point */
    TEST_ASSERT_EQUAL_UINT16(7000, lut.knot[128]);    /* held beyond the sweep */
}

/* Guards: bad sweeps accepted, or a rejected sweep overwriting a good table. */
static void test_build_rejects_bad_sweeps_and_keeps_table(void)
{
    adc_lut_t lut, before;
    uint16_t flat[N_SWEEP];
    TEST_ASSERT_EQUAL_INT(ADC_LUT_OK, adc_lut_init_linear(&lut, 3.3f));
    before = lut;
    make_sweep(0.0f);
    TEST_ASSERT_EQUAL_INT(ADC_LUT_ERR_SWEEP_LENGTH, adc_lut_build(&lut, volts, raws, ADC_LUT_MIN_SWEEP - 1u));
    TEST_ASSERT_EQUAL_INT(ADC_LUT_ERR_SWEEP_LENGTH, adc_lut_build(&lut, volts, raws, ADC_LUT_MAX_SWEEP + 1u));
    TEST_ASSERT_EQUAL_INT(ADC_LUT_ERR_NULL, adc_lut_build(&lut, NULL, raws, N_SWEEP));
    volts[10] = NAN;
    TEST_ASSERT_EQUAL_INT(ADC_LUT_ERR_VOLTAGE, adc_lut_build(&lut, volts, raws, N_SWEEP));
    make_sweep(0.0f);
    volts[0] = -0.1f;
    TEST_ASSERT_EQUAL_INT(ADC_LUT_ERR_VOLTAGE, adc_lut_build(&lut, volts, raws, N_SWEEP));
    make_sweep(0.0f);
    raws[5] = 4096;
    TEST_ASSERT_EQUAL_INT(ADC_LUT_ERR_RAW, adc_lut_build(&lut, volts, raws, N_SWEEP));
    make_sweep(0.0f);
    volts[100] = volts[99];
    TEST_ASSERT_EQUAL_INT(ADC_LUT_ERR_NOT_SORTED, adc_lut_build(&lut, volts, raws, N_SWEEP));
    make_sweep(0.0f);
    memset(flat, 0, sizeof flat);
    TEST_ASSERT_EQUAL_INT(ADC_LUT_ERR_FLAT, adc_lut_build(&lut, volts, flat, N_SWEEP));
    TEST_ASSERT_EQUAL_MEMORY(&before, &lut, sizeof lut);
}

/* Guards: a flash image that the Python side (zlib.crc32) cannot check, or a
 * changed layout. Vector: the ideal 3.3 V table; CRC computed with zlib. */
static void test_serialise_layout_and_crc_vector(void)
{
    adc_lut_t lut;
    uint8_t img[ADC_LUT_IMAGE_BYTES];
    const uint8_t head[8] = {'A', 'L', 'U', 'T', 1, 0, 129, 0};
    const uint8_t crc[4] = {0x86, 0x98, 0xC7, 0x77}; /* 0x77c79886 LE */
    TEST_ASSERT_EQUAL_UINT(270, ADC_LUT_IMAGE_BYTES);
    TEST_ASSERT_EQUAL_INT(ADC_LUT_OK, adc_lut_init_linear(&lut, 3.3f));
    TEST_ASSERT_EQUAL_INT(ADC_LUT_OK, adc_lut_serialise(&lut, img, sizeof img));
    TEST_ASSERT_EQUAL_MEMORY(head, img, 8);
    TEST_ASSERT_EQUAL_MEMORY(crc, img + ADC_LUT_IMAGE_BYTES - 4, 4);
}

/* Guards: round trip losing or reordering knots. */
static void test_round_trip(void)
{
    adc_lut_t a, b;
    uint8_t img[ADC_LUT_IMAGE_BYTES];
    make_sweep(20.0f);
    TEST_ASSERT_EQUAL_INT(ADC_LUT_OK, adc_lut_build(&a, volts, raws, N_SWEEP));
    TEST_ASSERT_EQUAL_INT(ADC_LUT_OK, adc_lut_serialise(&a, img, sizeof img));
    memset(&b, 0, sizeof b);
    TEST_ASSERT_EQUAL_INT(ADC_LUT_OK, adc_lut_deserialise(&b, img, sizeof img));
    TEST_ASSERT_EQUAL_UINT16_ARRAY(a.knot, b.knot, ADC_LUT_KNOTS);
}

/* Guards: a corrupt flash image being installed. Every single-bit flip of
 * every byte must be rejected and leave the table untouched. */
static void test_every_bit_flip_rejected(void)
{
    adc_lut_t lut, before;
    uint8_t img[ADC_LUT_IMAGE_BYTES];
    unsigned i, bit;
    TEST_ASSERT_EQUAL_INT(ADC_LUT_OK, adc_lut_init_linear(&lut, 3.3f));
    TEST_ASSERT_EQUAL_INT(ADC_LUT_OK, adc_lut_serialise(&lut, img, sizeof img));
    lut.knot[3] = 1234; /* make the destination distinguishable */
    before = lut;
    for (i = 0; i < ADC_LUT_IMAGE_BYTES; i++) {
        for (bit = 0; bit < 8; bit++) {
            img[i] ^= (uint8_t)(1u << bit);
            TEST_ASSERT_NOT_EQUAL(ADC_LUT_OK, adc_lut_deserialise(&lut, img, sizeof img));
            img[i] ^= (uint8_t)(1u << bit);
        }
    }
    TEST_ASSERT_EQUAL_MEMORY(&before, &lut, sizeof lut);
}

/* Guards: each header check naming the wrong reason (the ack must say why). */
static void test_specific_rejection_reasons(void)
{
    adc_lut_t lut;
    uint8_t img[ADC_LUT_IMAGE_BYTES + 1];
    TEST_ASSERT_EQUAL_INT(ADC_LUT_OK, adc_lut_init_linear(&lut, 3.3f));
    TEST_ASSERT_EQUAL_INT(ADC_LUT_OK, adc_lut_serialise(&lut, img, sizeof img));
    TEST_ASSERT_EQUAL_INT(ADC_LUT_ERR_IMAGE_LENGTH, adc_lut_deserialise(&lut, img, ADC_LUT_IMAGE_BYTES - 1));
    TEST_ASSERT_EQUAL_INT(ADC_LUT_ERR_IMAGE_LENGTH, adc_lut_deserialise(&lut, img, ADC_LUT_IMAGE_BYTES + 1));
    img[0] = 'X';
    TEST_ASSERT_EQUAL_INT(ADC_LUT_ERR_MAGIC, adc_lut_deserialise(&lut, img, ADC_LUT_IMAGE_BYTES));
    img[0] = 'A';
    img[4] = 2;
    TEST_ASSERT_EQUAL_INT(ADC_LUT_ERR_VERSION, adc_lut_deserialise(&lut, img, ADC_LUT_IMAGE_BYTES));
    img[4] = 1;
    img[6] = 65;
    TEST_ASSERT_EQUAL_INT(ADC_LUT_ERR_KNOT_COUNT, adc_lut_deserialise(&lut, img, ADC_LUT_IMAGE_BYTES));
    img[6] = 129;
    img[100] ^= 0x10;
    TEST_ASSERT_EQUAL_INT(ADC_LUT_ERR_CHECKSUM, adc_lut_deserialise(&lut, img, ADC_LUT_IMAGE_BYTES));
    TEST_ASSERT_EQUAL_INT(ADC_LUT_ERR_NULL, adc_lut_deserialise(&lut, NULL, ADC_LUT_IMAGE_BYTES));
}

/* Guards: an intact-CRC image with decreasing knots (written by a buggy
 * tool) being installed: apply would then underflow. */
static void test_non_monotonic_image_rejected(void)
{
    adc_lut_t bad, lut;
    uint8_t img[ADC_LUT_IMAGE_BYTES];
    TEST_ASSERT_EQUAL_INT(ADC_LUT_OK, adc_lut_init_linear(&bad, 3.3f));
    bad.knot[50] = (uint16_t)(bad.knot[49] - 1u);
    TEST_ASSERT_EQUAL_INT(ADC_LUT_OK, adc_lut_serialise(&bad, img, sizeof img));
    TEST_ASSERT_EQUAL_INT(ADC_LUT_OK, adc_lut_init_linear(&lut, 3.3f));
    TEST_ASSERT_EQUAL_INT(ADC_LUT_ERR_NOT_MONOTONIC, adc_lut_deserialise(&lut, img, sizeof img));
    TEST_ASSERT_TRUE(lut.knot[50] > lut.knot[49]);
}

/* Guards: serialise writing past a short buffer. */
static void test_serialise_short_buffer(void)
{
    adc_lut_t lut;
    uint8_t img[ADC_LUT_IMAGE_BYTES];
    memset(img, 0xAA, sizeof img);
    TEST_ASSERT_EQUAL_INT(ADC_LUT_OK, adc_lut_init_linear(&lut, 3.3f));
    TEST_ASSERT_EQUAL_INT(ADC_LUT_ERR_IMAGE_LENGTH, adc_lut_serialise(&lut, img, sizeof img - 1));
    TEST_ASSERT_EQUAL_HEX8(0xAA, img[0]);
}

/* Guards: every build and init limit at its exact edge: 8 and 256 pairs,
 * 0 V and 6.5535 V, raw 4095 are accepted, one step beyond is not; the
 * table saturates at 65535 units; full scale in (0, 6.5535] V. */
static void test_limits_at_their_edges(void)
{
    adc_lut_t lut;
    const float vmax = 65535.0f * ADC_LUT_UNIT_V;
    make_sweep(0.0f);
    TEST_ASSERT_EQUAL_INT(ADC_LUT_OK, adc_lut_build(&lut, volts, raws, ADC_LUT_MAX_SWEEP));
    TEST_ASSERT_EQUAL_INT(ADC_LUT_OK, adc_lut_build(&lut, volts + 100, raws + 100, ADC_LUT_MIN_SWEEP));
    volts[0] = 0.0f;
    raws[N_SWEEP - 1] = 4095u;
    TEST_ASSERT_EQUAL_INT(ADC_LUT_OK, adc_lut_build(&lut, volts, raws, N_SWEEP));
    volts[N_SWEEP - 1] = vmax;
    TEST_ASSERT_EQUAL_INT(ADC_LUT_OK, adc_lut_build(&lut, volts, raws, N_SWEEP));
    volts[N_SWEEP - 1] = nextafterf(vmax, 10.0f);
    TEST_ASSERT_EQUAL_INT(ADC_LUT_ERR_VOLTAGE, adc_lut_build(&lut, volts, raws, N_SWEEP));
    volts[N_SWEEP - 1] = INFINITY;
    TEST_ASSERT_EQUAL_INT(ADC_LUT_ERR_VOLTAGE, adc_lut_build(&lut, volts, raws, N_SWEEP));
    TEST_ASSERT_EQUAL_INT(ADC_LUT_ERR_NULL, adc_lut_build(NULL, volts, raws, N_SWEEP));
    TEST_ASSERT_EQUAL_INT(ADC_LUT_ERR_NULL, adc_lut_build(&lut, volts, NULL, N_SWEEP));
    TEST_ASSERT_EQUAL_INT(ADC_LUT_OK, adc_lut_init_linear(&lut, vmax));
    TEST_ASSERT_EQUAL_UINT16(65535u, lut.knot[ADC_LUT_KNOTS - 1u]); /* 4096/4095 of full scale: saturated */
    TEST_ASSERT_EQUAL_UINT16(0u, lut.knot[0]);
    TEST_ASSERT_EQUAL_UINT16(65039u, lut.knot[ADC_LUT_KNOTS - 2u]); /* 4064/4095 x 6.5535 V, rounded */
    TEST_ASSERT_EQUAL_INT(ADC_LUT_ERR_VOLTAGE, adc_lut_init_linear(&lut, nextafterf(vmax, 10.0f)));
    TEST_ASSERT_EQUAL_INT(ADC_LUT_ERR_VOLTAGE, adc_lut_init_linear(&lut, 0.0f));
    TEST_ASSERT_EQUAL_INT(ADC_LUT_ERR_VOLTAGE, adc_lut_init_linear(&lut, NAN));
    TEST_ASSERT_EQUAL_INT(ADC_LUT_OK, adc_lut_init_linear(&lut, 1e-30f));
    TEST_ASSERT_EQUAL_UINT16(0u, lut.knot[ADC_LUT_KNOTS - 1u]);
    TEST_ASSERT_EQUAL_INT(ADC_LUT_ERR_NULL, adc_lut_init_linear(NULL, 3.3f));
}

/* Guards: interpolation rounding. With knots rising one unit per segment,
 * the half-way reading (frac 16 of 32) rounds up and frac 15 down; the last
 * segment and raw above 4095 use knot 128. */
static void test_apply_rounds_half_up(void)
{
    adc_lut_t lut;
    uint32_t i;
    for (i = 0; i < ADC_LUT_KNOTS; i++) lut.knot[i] = (uint16_t)(10u * i);
    TEST_ASSERT_EQUAL_UINT16(0u, adc_lut_apply(&lut, 0));
    TEST_ASSERT_EQUAL_UINT16(5u, adc_lut_apply(&lut, 16));   /* 10 * 16/32 = 5 exactly */
    TEST_ASSERT_EQUAL_UINT16(10u, adc_lut_apply(&lut, 32));
    for (i = 0; i < ADC_LUT_KNOTS; i++) lut.knot[i] = (uint16_t)i;
    TEST_ASSERT_EQUAL_UINT16(3u, adc_lut_apply(&lut, 2u * 32u + 16u));
    TEST_ASSERT_EQUAL_UINT16(2u, adc_lut_apply(&lut, 2u * 32u + 15u));
    TEST_ASSERT_EQUAL_UINT16(128u, adc_lut_apply(&lut, 4095u));   /* 127 + (31 + 16) >> 5 */
    TEST_ASSERT_EQUAL_UINT16(128u, adc_lut_apply(&lut, 65535u));
}

/* Guards: the pooling rule on ties. Equal readings are pooled into one block
 * at their mean voltage (two blocks with equal means would put the knot at
 * one of them), and two blocks are enough for a table (one is FLAT). Sweep
 * (V, raw): (0, 0) (0.1, 32) (0.2, 64) (0.3, 64) (0.4, 128) (0.5, 160) (0.6,
 * 192) (0.7, 224): knot 2 (raw 64) is 0.25 V, knot 3 (raw 96) 0.325 V. */
static void test_ties_are_pooled(void)
{
    adc_lut_t lut;
    float v[8] = {0.0f, 0.1f, 0.2f, 0.3f, 0.4f, 0.5f, 0.6f, 0.7f};
    uint16_t r[8] = {0, 32, 64, 64, 128, 160, 192, 224};
    uint16_t two[8] = {5, 5, 5, 5, 9, 9, 9, 9};
    uint16_t one[8] = {7, 7, 7, 7, 7, 7, 7, 7};
    TEST_ASSERT_EQUAL_INT(ADC_LUT_OK, adc_lut_build(&lut, v, r, 8));
    TEST_ASSERT_EQUAL_UINT16(0u, lut.knot[0]);
    TEST_ASSERT_EQUAL_UINT16(1000u, lut.knot[1]);
    TEST_ASSERT_EQUAL_UINT16(2500u, lut.knot[2]);
    TEST_ASSERT_EQUAL_UINT16(3250u, lut.knot[3]);
    TEST_ASSERT_EQUAL_UINT16(4000u, lut.knot[4]);
    TEST_ASSERT_EQUAL_UINT16(7000u, lut.knot[7]);
    TEST_ASSERT_EQUAL_UINT16(7000u, lut.knot[ADC_LUT_KNOTS - 1u]);  /* beyond the last reading: held */
    TEST_ASSERT_EQUAL_INT(ADC_LUT_OK, adc_lut_build(&lut, v, two, 8));
    TEST_ASSERT_EQUAL_UINT16(1500u, lut.knot[0]);                   /* below the first block: its voltage */
    TEST_ASSERT_EQUAL_INT(ADC_LUT_ERR_FLAT, adc_lut_build(&lut, v, one, 8));
}

/* Guards: the monotonicity check refusing flat stretches: equal neighbouring
 * knots are a valid image. */
static void test_flat_image_accepted(void)
{
    adc_lut_t lut, back;
    uint8_t img[ADC_LUT_IMAGE_BYTES];
    uint32_t i;
    for (i = 0; i < ADC_LUT_KNOTS; i++) lut.knot[i] = (uint16_t)(i < 10u ? 0u : 100u * i);
    TEST_ASSERT_EQUAL_INT(ADC_LUT_OK, adc_lut_serialise(&lut, img, sizeof img));
    TEST_ASSERT_EQUAL_INT(ADC_LUT_OK, adc_lut_deserialise(&back, img, sizeof img));
    TEST_ASSERT_EQUAL_MEMORY(&lut, &back, sizeof lut);
}

/* Guards: an init leaving a field (or padding) to whatever memory held. */
static void test_init_sets_every_field(void)
{
    ASSERT_INIT_DEFINES_EVERY_BYTE(adc_lut_t, TEST_ASSERT_EQUAL_INT(ADC_LUT_OK, adc_lut_init_linear(x, 3.3f)));
}

/* Invariant: a knot between the first two fitted readings is interpolated on that first segment
 * (not extrapolated from the next, steeper one): raw 32 lies 12/40 of the way from raw 20 (0 V) to
 * raw 60 (0.1 V); raw 64 lies 4/40 along the next segment (0.1 V -> 0.4 V). */
static void test_first_segment_interpolated(void)
{
    static const uint16_t raw[8] = {20, 60, 100, 140, 180, 220, 260, 300};
    static const float v[8] = {0.0f, 0.1f, 0.4f, 0.5f, 0.6f, 0.7f, 0.8f, 0.9f};
    adc_lut_t lut;
    TEST_ASSERT_EQUAL_INT(ADC_LUT_OK, adc_lut_build(&lut, v, raw, 8));
    TEST_ASSERT_EQUAL_UINT16(0u, lut.knot[0]);                    /* below the first reading: held */
    TEST_ASSERT_UINT32_WITHIN(1u, 300u, lut.knot[1]);             /* 0.03 V */
    TEST_ASSERT_UINT32_WITHIN(1u, 1300u, lut.knot[2]);            /* 0.13 V */
}

/* Invariant: a sweep's voltages must rise strictly at every pair, the first pair
 * included: a fall (not only a repeat) and a fall or repeat between points 0 and 1
 * are NOT_SORTED; the smallest rise a float can make is accepted. */
static void test_sweep_order_checked_at_every_pair(void)
{
    adc_lut_t lut;
    make_sweep(0.0f);
    volts[100] = volts[99] - 0.001f; /* falls */
    TEST_ASSERT_EQUAL_INT(ADC_LUT_ERR_NOT_SORTED, adc_lut_build(&lut, volts, raws, N_SWEEP));
    make_sweep(0.0f);
    volts[1] = volts[0]; /* the first pair repeats */
    TEST_ASSERT_EQUAL_INT(ADC_LUT_ERR_NOT_SORTED, adc_lut_build(&lut, volts, raws, N_SWEEP));
    make_sweep(0.0f);
    volts[0] = 0.02f; /* the first pair falls: 0.02 V, then 3.3 / 255 V = 0.0129 V */
    TEST_ASSERT_EQUAL_INT(ADC_LUT_ERR_NOT_SORTED, adc_lut_build(&lut, volts, raws, N_SWEEP));
    make_sweep(0.0f);
    volts[100] = nextafterf(volts[99], 4.0f); /* the smallest rise */
    TEST_ASSERT_EQUAL_INT(ADC_LUT_OK, adc_lut_build(&lut, volts, raws, N_SWEEP));
}

/* Invariant: pooling cascades. A reading far below the ones before it pools with its
 * neighbour, and the pooled block keeps pooling backwards while the block before has a
 * mean reading >= its own (compared as exact cross-multiplied integers, blocks of unequal
 * size): raws 0, 512, 600, 700, 100 at 0 .. 0.4 V end as one block of four, mean raw
 * (512 + 600 + 700 + 100) / 4 = 478 at 0.25 V, then 1500, 1600, 1700 at 0.5 .. 0.7 V. One
 * merge per reading, or a sum instead of a product, leaves a block of mean 400 after one
 * of 600: the table would not be the isotonic fit. */
static void test_pooling_cascades_backwards(void)
{
    adc_lut_t lut;
    const float v[8] = {0.0f, 0.1f, 0.2f, 0.3f, 0.4f, 0.5f, 0.6f, 0.7f};
    const uint16_t r[8] = {0, 512, 600, 700, 100, 1500, 1600, 1700};
    TEST_ASSERT_EQUAL_INT(ADC_LUT_OK, adc_lut_build(&lut, v, r, 8));
    assert_monotonic(&lut);
    TEST_ASSERT_UINT32_WITHIN(1, 1339, lut.knot[8]);  /* raw 256: 0.25 V x 256 / 478 */
    TEST_ASSERT_UINT32_WITHIN(1, 2343, lut.knot[14]); /* raw 448: 0.25 V x 448 / 478 */
    TEST_ASSERT_UINT32_WITHIN(1, 3679, lut.knot[30]); /* raw 960: 0.25 V + 0.25 V x 482 / 1022 */
}

/* Invariant: every entry point refuses each NULL pointer it takes (ERR_NULL), and a refused
 * call writes nothing: serialise with no table or no image, deserialise with no table. */
static void test_every_null_refused(void)
{
    adc_lut_t lut;
    uint8_t image[ADC_LUT_IMAGE_BYTES], before[ADC_LUT_IMAGE_BYTES];
    TEST_ASSERT_EQUAL_INT(ADC_LUT_OK, adc_lut_init_linear(&lut, 3.3f));
    memset(image, 0xA5, sizeof image);
    memcpy(before, image, sizeof image);
    TEST_ASSERT_EQUAL_INT(ADC_LUT_ERR_NULL, adc_lut_serialise(NULL, image, sizeof image));
    TEST_ASSERT_EQUAL_MEMORY(before, image, sizeof image);
    TEST_ASSERT_EQUAL_INT(ADC_LUT_ERR_NULL, adc_lut_serialise(&lut, NULL, sizeof image));
    TEST_ASSERT_EQUAL_INT(ADC_LUT_OK, adc_lut_serialise(&lut, image, sizeof image));
    TEST_ASSERT_EQUAL_INT(ADC_LUT_ERR_NULL, adc_lut_deserialise(NULL, image, sizeof image));
    TEST_ASSERT_EQUAL_INT(ADC_LUT_ERR_NULL, adc_lut_deserialise(&lut, NULL, sizeof image));
}

/* Invariant: each header field is checked for its exact value, off by one either way: every
 * magic byte (all four positions) is ERR_MAGIC, version 0 and 2 ERR_VERSION, 128 and 130 knots
 * ERR_KNOT_COUNT; and the monotonic check starts at the first pair (knot 1 below knot 0). */
static void test_image_header_checked_on_both_sides(void)
{
    static const uint8_t magic[4] = {'A', 'L', 'U', 'T'};
    adc_lut_t lut;
    uint8_t img[ADC_LUT_IMAGE_BYTES];
    TEST_ASSERT_EQUAL_INT(ADC_LUT_OK, adc_lut_init_linear(&lut, 3.3f));
    for (unsigned k = 0; k < 4u; k++) {
        for (int d = -1; d <= 1; d += 2) {
            TEST_ASSERT_EQUAL_INT(ADC_LUT_OK, adc_lut_serialise(&lut, img, sizeof img));
            img[k] = (uint8_t)(magic[k] + d);
            TEST_ASSERT_EQUAL_INT(ADC_LUT_ERR_MAGIC, adc_lut_deserialise(&lut, img, sizeof img));
        }
    }
    for (int d = -1; d <= 1; d += 2) {
        TEST_ASSERT_EQUAL_INT(ADC_LUT_OK, adc_lut_serialise(&lut, img, sizeof img));
        img[4] = (uint8_t)(ADC_LUT_VERSION + d);
        TEST_ASSERT_EQUAL_INT(ADC_LUT_ERR_VERSION, adc_lut_deserialise(&lut, img, sizeof img));
        TEST_ASSERT_EQUAL_INT(ADC_LUT_OK, adc_lut_serialise(&lut, img, sizeof img));
        img[6] = (uint8_t)(ADC_LUT_KNOTS + d);
        TEST_ASSERT_EQUAL_INT(ADC_LUT_ERR_KNOT_COUNT, adc_lut_deserialise(&lut, img, sizeof img));
    }
    lut.knot[0] = (uint16_t)(lut.knot[1] + 1u);
    TEST_ASSERT_EQUAL_INT(ADC_LUT_OK, adc_lut_serialise(&lut, img, sizeof img));
    TEST_ASSERT_EQUAL_INT(ADC_LUT_ERR_NOT_MONOTONIC, adc_lut_deserialise(&lut, img, sizeof img));
}

/* Invariant: a knot between the last two fitted readings is interpolated on that last segment (not
 * held at the last reading's voltage, which applies only beyond it): raw 192 (0.06 V) to raw 1216
 * (1.06 V) is 1 V per 1024 counts, so knot 20 (raw 640) reads 0.06 + 448 / 1024 V. */
static void test_last_segment_interpolated(void)
{
    static const uint16_t raw[8] = {0, 32, 64, 96, 128, 160, 192, 1216};
    static const float v[8] = {0.0f, 0.01f, 0.02f, 0.03f, 0.04f, 0.05f, 0.06f, 1.06f};
    adc_lut_t lut;
    TEST_ASSERT_EQUAL_INT(ADC_LUT_OK, adc_lut_build(&lut, v, raw, 8));
    TEST_ASSERT_UINT32_WITHIN(1u, 600u, lut.knot[6]);    /* raw 192: the seventh reading */
    TEST_ASSERT_UINT32_WITHIN(1u, 913u, lut.knot[7]);    /* raw 224: 0.06 + 32 / 1024 V */
    TEST_ASSERT_UINT32_WITHIN(1u, 4975u, lut.knot[20]);  /* raw 640 */
    TEST_ASSERT_UINT32_WITHIN(1u, 10600u, lut.knot[38]); /* raw 1216: the last reading */
    TEST_ASSERT_EQUAL_UINT16(lut.knot[38], lut.knot[39]); /* held beyond it */
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_linear_table);
    RUN_TEST(test_apply_clamps_raw);
    RUN_TEST(test_build_from_clean_linear_sweep);
    RUN_TEST(test_build_from_noisy_esp32_sweep);
    RUN_TEST(test_backwards_reading_is_pooled);
    RUN_TEST(test_build_rejects_bad_sweeps_and_keeps_table);
    RUN_TEST(test_serialise_layout_and_crc_vector);
    RUN_TEST(test_round_trip);
    RUN_TEST(test_every_bit_flip_rejected);
    RUN_TEST(test_specific_rejection_reasons);
    RUN_TEST(test_non_monotonic_image_rejected);
    RUN_TEST(test_serialise_short_buffer);
    RUN_TEST(test_init_sets_every_field);
    RUN_TEST(test_first_segment_interpolated);
    RUN_TEST(test_sweep_order_checked_at_every_pair);
    RUN_TEST(test_pooling_cascades_backwards);
    RUN_TEST(test_every_null_refused);
    RUN_TEST(test_image_header_checked_on_both_sides);
    RUN_TEST(test_limits_at_their_edges);
    RUN_TEST(test_apply_rounds_half_up);
    RUN_TEST(test_ties_are_pooled);
    RUN_TEST(test_flat_image_accepted);
    RUN_TEST(test_last_segment_interpolated);
    UNITY_END();
    return 0;
}
