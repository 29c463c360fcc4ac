/*
 * libFuzzer target: the ADC linearisation table's two inputs (tools/fuzz.sh,
 * `make fuzz`), lib/adc_lut on arbitrary bytes.
 * Byte 0 picks the path:
 *   bit 0 clear: adc_lut_deserialise on the rest as a flash image; with bit 1
 *     set the harness first writes a correct CRC-32 over it (so the fuzzer
 *     reaches the checks after the checksum: knot order, content);
 *   bit 0 set: adc_lut_build on the rest read as sweep pairs (f32 volts from
 *     arbitrary bit patterns, u16 raw).
 * Checks, on top of ASan/UBSan: a rejected input leaves the destination table
 * byte for byte unchanged; an accepted table applies monotonic (never
 * decreasing in raw, 0..ADC_LUT_RAW_MAX and beyond) results that stay within
 * its first and last knots and equal the knots at their raw values (the last
 * knot, raw 4096, lies beyond the 12-bit range and is only approached); an
 * accepted image serialises back to exactly the same bytes.
 * Seeds (test/fuzz/corpus/adc_lut/, made once with Python's struct and
 * zlib.crc32 in the documented image format): images of the ideal 3.3 V line
 * and of a bowed, clipped curve, one with a decreasing knot (mode 2: CRC
 * fixed by the harness), and sweeps of 16 and 256 pairs.
 */
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "adc_lut.h"
#include "crc32.h"

static adc_lut_t lut, before;
static uint8_t image[ADC_LUT_IMAGE_BYTES];

static void check(int ok)
{
    if (!ok) abort();
}

static void check_table(const adc_lut_t *t)
{
    uint16_t prev = adc_lut_apply(t, 0u);
    check(prev == t->knot[0]);
    for (uint32_t raw = 1u; raw <= ADC_LUT_RAW_MAX + 64u; raw++) {
        uint16_t v = adc_lut_apply(t, (uint16_t)raw);
        check(v >= prev);
        check(v >= t->knot[0] && v <= t->knot[ADC_LUT_KNOTS - 1u]);
        if (raw % ADC_LUT_STEP == 0u && raw <= ADC_LUT_RAW_MAX) check(v == t->knot[raw / ADC_LUT_STEP]);
        prev = v;
    }
    check(adc_lut_apply(t, 0xFFFFu) == adc_lut_apply(t, ADC_LUT_RAW_MAX));
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size == 0u) return 0;
    const uint8_t mode = data[0];
    const uint8_t *in = data + 1;
    size_t n = size - 1u;
    /* a recognisable table that must survive any rejection */
    for (unsigned i = 0; i < ADC_LUT_KNOTS; i++) lut.knot[i] = (uint16_t)(i * 251u);
    memcpy(&before, &lut, sizeof lut);

    if ((mode & 1u) == 0u) {
        static uint8_t buf[ADC_LUT_IMAGE_BYTES + 16u];
        if (n > sizeof buf) n = sizeof buf;
        memcpy(buf, in, n);
        if ((mode & 2u) && n >= 4u) {
            uint32_t c = crc32_ieee(buf, n - 4u);
            for (unsigned k = 0; k < 4u; k++) buf[n - 4u + k] = (uint8_t)(c >> (8u * k));
        }
        adc_lut_status_t s = adc_lut_deserialise(&lut, buf, n);
        if (s != ADC_LUT_OK) {
            check(memcmp(&lut, &before, sizeof lut) == 0);
            return 0;
        }
        check(n == ADC_LUT_IMAGE_BYTES);
        check_table(&lut);
        check(adc_lut_serialise(&lut, image, sizeof image) == ADC_LUT_OK);
        check(memcmp(image, buf, ADC_LUT_IMAGE_BYTES) == 0);
        return 0;
    }

    static float volts[ADC_LUT_MAX_SWEEP + 1u];
    static uint16_t raw[ADC_LUT_MAX_SWEEP + 1u];
    size_t pairs = n / 6u;
    if (pairs > ADC_LUT_MAX_SWEEP + 1u) pairs = ADC_LUT_MAX_SWEEP + 1u; /* one too many is a case too */
    for (size_t i = 0; i < pairs; i++) {
        memcpy(&volts[i], in + 6u * i, 4);
        raw[i] = (uint16_t)(in[6u * i + 4u] | (in[6u * i + 5u] << 8));
    }
    adc_lut_status_t s = adc_lut_build(&lut, volts, raw, pairs);
    if (s != ADC_LUT_OK) {
        check(memcmp(&lut, &before, sizeof lut) == 0);
        return 0;
    }
    check(pairs >= ADC_LUT_MIN_SWEEP && pairs <= ADC_LUT_MAX_SWEEP);
    check_table(&lut);
    /* what was built also passes the loader's checks */
    check(adc_lut_serialise(&lut, image, sizeof image) == ADC_LUT_OK);
    memcpy(&before, &lut, sizeof lut);
    check(adc_lut_deserialise(&lut, image, sizeof image) == ADC_LUT_OK);
    check(memcmp(&lut, &before, sizeof lut) == 0);
    return 0;
}
