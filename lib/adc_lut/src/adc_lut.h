/*
 * ESP32 ADC linearisation table built from a DAC-to-ADC loop-back sweep.
 *
 * The table maps a raw 12-bit reading to the true input voltage, in units of
 * 100 uV (ADC_LUT_UNIT_V), as a piecewise-linear curve with knots every
 * ADC_LUT_STEP raw counts (raw 0, 32, ..., 4096). Applying it is O(1): one
 * shift, one mask, one integer interpolation.
 *
 * Building: the sweep is a list of (known voltage, raw reading) pairs with
 * strictly increasing voltage (as a DAC ramp produces). Raw readings are
 * noisy and may go backwards; they are made monotonic by isotonic regression
 * (pool-adjacent-violators: the least-squares non-decreasing fit), equal
 * fitted readings are merged, and each knot's voltage is interpolated from
 * that fit. Below the first and above the last reading the voltage is held
 * at the end value (the ADC's flat rail regions cannot be inverted anyway).
 * The knots are non-decreasing, so the applied curve is monotonic.
 *
 * Storage: adc_lut_serialise writes a self-checking image for flash:
 *   off 0  4 bytes  magic "ALUT"
 *   off 4  u16 LE   format version (ADC_LUT_VERSION)
 *   off 6  u16 LE   knot count (ADC_LUT_KNOTS)
 *   off 8  u16 LE x ADC_LUT_KNOTS  knot voltages, 100 uV
 *   end-4  u32 LE   CRC-32 (IEEE, as zlib.crc32) of all bytes before it
 * adc_lut_deserialise accepts only a complete, intact, current-version,
 * monotonic image; on any rejection the destination table is unchanged.
 */
#ifndef ADC_LUT_H
#define ADC_LUT_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define ADC_LUT_RAW_MAX     4095u   /* 12-bit ADC */
#define ADC_LUT_STEP_LOG2   5u
#define ADC_LUT_STEP        (1u << ADC_LUT_STEP_LOG2)        /* raw counts per segment */
#define ADC_LUT_KNOTS       ((ADC_LUT_RAW_MAX + 1u) / ADC_LUT_STEP + 1u) /* 129 */
#define ADC_LUT_UNIT_V      0.0001f /* one table unit, V (100 uV) */
#define ADC_LUT_MAX_SWEEP   256u    /* the ESP32 DAC has 8 bits: 256 levels */
#define ADC_LUT_MIN_SWEEP   8u
#define ADC_LUT_VERSION     1u
#define ADC_LUT_IMAGE_BYTES (8u + 2u * ADC_LUT_KNOTS + 4u) /* 270 */

typedef enum {
    ADC_LUT_OK = 0,
    ADC_LUT_ERR_NULL,          /* a NULL pointer */
    ADC_LUT_ERR_SWEEP_LENGTH,  /* fewer than ADC_LUT_MIN_SWEEP or more than ADC_LUT_MAX_SWEEP pairs */
    ADC_LUT_ERR_VOLTAGE,       /* a voltage non-finite, negative or above 6.5535 V */
    ADC_LUT_ERR_RAW,           /* a raw reading above ADC_LUT_RAW_MAX */
    ADC_LUT_ERR_NOT_SORTED,    /* voltages not strictly increasing */
    ADC_LUT_ERR_FLAT,          /* the fitted readings do not rise: no usable sweep */
    ADC_LUT_ERR_IMAGE_LENGTH,  /* image shorter or longer than ADC_LUT_IMAGE_BYTES / buffer too small */
    ADC_LUT_ERR_MAGIC,         /* not an ADC table image */
    ADC_LUT_ERR_VERSION,       /* another format version */
    ADC_LUT_ERR_KNOT_COUNT,    /* another knot count */
    ADC_LUT_ERR_CHECKSUM,      /* CRC-32 mismatch: corrupt image */
    ADC_LUT_ERR_NOT_MONOTONIC  /* knots decrease (intact CRC but bad content) */
} adc_lut_status_t;

typedef struct {
    uint16_t knot[ADC_LUT_KNOTS]; /* voltage at raw = i * ADC_LUT_STEP, 100 uV */
} adc_lut_t;

/* The ideal straight line: raw 0 -> 0 V, raw 4095 -> full_scale_v (e.g. the
 * 3.3 V supply). full_scale_v must be finite and in (0, 6.5535] V. */
adc_lut_status_t adc_lut_init_linear(adc_lut_t *lut, float full_scale_v);

/* Builds lut from n sweep pairs (volts[i] V, raw[i] counts); see above.
 * Uses about 3 kB of stack (no heap); not for interrupt context.
 * On any rejection lut is unchanged. */
adc_lut_status_t adc_lut_build(adc_lut_t *lut, const float *volts, const uint16_t *raw, size_t n);

/* Linearised voltage of a raw reading, 100 uV units; raw above
 * ADC_LUT_RAW_MAX is treated as ADC_LUT_RAW_MAX. O(1), ISR-safe; inline:
 * it runs five times per control tick. */
static inline uint16_t adc_lut_apply(const adc_lut_t *lut, uint16_t raw)
{
    uint32_t r = raw > ADC_LUT_RAW_MAX ? ADC_LUT_RAW_MAX : raw;
    uint32_t idx = r >> ADC_LUT_STEP_LOG2;
    uint32_t frac = r & (ADC_LUT_STEP - 1u);
    uint32_t k0 = lut->knot[idx], k1 = lut->knot[idx + 1u];
    /* knots are non-decreasing (built so, or checked on load): k1 >= k0 */
    return (uint16_t)(k0 + (((k1 - k0) * frac + ADC_LUT_STEP / 2u) >> ADC_LUT_STEP_LOG2));
}

/* Writes the image (ADC_LUT_IMAGE_BYTES) into out. Returns ADC_LUT_OK or
 * ADC_LUT_ERR_IMAGE_LENGTH if cap is too small (out unchanged). */
adc_lut_status_t adc_lut_serialise(const adc_lut_t *lut, uint8_t *out, size_t cap);

/* Reads an image of len bytes into lut after checking length, magic,
 * version, knot count, CRC and monotonicity, in that order. */
adc_lut_status_t adc_lut_deserialise(adc_lut_t *lut, const uint8_t *in, size_t len);

#ifdef __cplusplus
}
#endif
#endif /* ADC_LUT_H */
