/* ADC linearisation table; see adc_lut.h. */
#include "adc_lut.h"

#include <math.h>

#include "crc32.h"

#define UNITS_MAX 65535.0f

static const uint8_t k_magic[4] = {'A', 'L', 'U', 'T'};

/* Volts (>= 0: build checks its sweep, init_linear's knots are) -> table units, rounded and
 * limited to the uint16 range. u >= 0.5, so the conversion below is defined. */
static uint16_t to_units(float volts)
{
    float u = volts / ADC_LUT_UNIT_V + 0.5f;
    if (u >= UNITS_MAX) return (uint16_t)UNITS_MAX;
    return (uint16_t)u;
}

adc_lut_status_t adc_lut_init_linear(adc_lut_t *lut, float full_scale_v)
{
    uint32_t i;
    if (lut == NULL) return ADC_LUT_ERR_NULL;
    if (!isfinite(full_scale_v) || full_scale_v <= 0.0f || full_scale_v > UNITS_MAX * ADC_LUT_UNIT_V)
        return ADC_LUT_ERR_VOLTAGE;
    for (i = 0; i < ADC_LUT_KNOTS; i++)
        lut->knot[i] = to_units((float)(i * ADC_LUT_STEP) * full_scale_v / (float)ADC_LUT_RAW_MAX);
    return ADC_LUT_OK;
}

/* Mean raw reading of PAV block k. */
static float mean_raw(const uint32_t *raw_sum, const uint16_t *count, size_t k)
{
    return (float)raw_sum[k] / (float)count[k];
}

adc_lut_status_t adc_lut_build(adc_lut_t *lut, const float *volts, const uint16_t *raw, size_t n)
{
    /* Pool-adjacent-violators blocks: exact integer raw sums, voltage sums. */
    uint32_t raw_sum[ADC_LUT_MAX_SWEEP];
    float v_sum[ADC_LUT_MAX_SWEEP];
    uint16_t count[ADC_LUT_MAX_SWEEP];
    size_t i, nb = 0, j = 0;

    if (lut == NULL || volts == NULL || raw == NULL) return ADC_LUT_ERR_NULL;
    if (n < ADC_LUT_MIN_SWEEP || n > ADC_LUT_MAX_SWEEP) return ADC_LUT_ERR_SWEEP_LENGTH;
    for (i = 0; i < n; i++) {
        if (!isfinite(volts[i]) || volts[i] < 0.0f || volts[i] > UNITS_MAX * ADC_LUT_UNIT_V)
            return ADC_LUT_ERR_VOLTAGE;
        if (raw[i] > ADC_LUT_RAW_MAX) return ADC_LUT_ERR_RAW;
        if (i > 0 && !(volts[i] > volts[i - 1])) return ADC_LUT_ERR_NOT_SORTED;
    }
    for (i = 0; i < n; i++) {
        raw_sum[nb] = raw[i];
        v_sum[nb] = volts[i];
        count[nb] = 1u;
        nb++;
        /* Merge while the previous block's mean reading is >= this one's:
         * leaves strictly increasing means (ties merged too). Cross-multiplied
         * integers: 256 x 4095 x 256 < 2^32. */
        while (nb >= 2 && raw_sum[nb - 2] * count[nb - 1] >= raw_sum[nb - 1] * count[nb - 2]) {
            raw_sum[nb - 2] += raw_sum[nb - 1];
            v_sum[nb - 2] += v_sum[nb - 1];
            count[nb - 2] = (uint16_t)(count[nb - 2] + count[nb - 1]);
            nb--;
        }
    }
    if (nb < 2) return ADC_LUT_ERR_FLAT;
    /* Every check is done: from here on lut is written. */
    /* The fit: block i reads mean_raw(i) at voltage v_sum[i] (now a mean). */
    for (i = 0; i < nb; i++) v_sum[i] /= (float)count[i];
    for (i = 0; i < ADC_LUT_KNOTS; i++) {
        float r = (float)(i * ADC_LUT_STEP), v;
        while (j + 1 < nb && mean_raw(raw_sum, count, j + 1) < r) j++;
        if (r <= mean_raw(raw_sum, count, 0)) {
            v = v_sum[0];
        } else if (j + 1 >= nb) {
            v = v_sum[nb - 1];
        } else {
            float t = (r - mean_raw(raw_sum, count, j)) / (mean_raw(raw_sum, count, j + 1) - mean_raw(raw_sum, count, j));
            v = v_sum[j] + t * (v_sum[j + 1] - v_sum[j]);
        }
        lut->knot[i] = to_units(v);
    }
    return ADC_LUT_OK;
}

static void put_u16(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
}

static uint32_t get_u16(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8);
}

adc_lut_status_t adc_lut_serialise(const adc_lut_t *lut, uint8_t *out, size_t cap)
{
    size_t i;
    uint32_t crc;
    if (lut == NULL || out == NULL) return ADC_LUT_ERR_NULL;
    if (cap < ADC_LUT_IMAGE_BYTES) return ADC_LUT_ERR_IMAGE_LENGTH;
    for (i = 0; i < 4; i++) out[i] = k_magic[i];
    put_u16(out + 4, ADC_LUT_VERSION);
    put_u16(out + 6, ADC_LUT_KNOTS);
    for (i = 0; i < ADC_LUT_KNOTS; i++) put_u16(out + 8 + 2 * i, lut->knot[i]);
    crc = crc32_ieee(out, ADC_LUT_IMAGE_BYTES - 4u);
    put_u16(out + ADC_LUT_IMAGE_BYTES - 4u, crc & 0xFFFFu);
    put_u16(out + ADC_LUT_IMAGE_BYTES - 2u, crc >> 16);
    return ADC_LUT_OK;
}

adc_lut_status_t adc_lut_deserialise(adc_lut_t *lut, const uint8_t *in, size_t len)
{
    size_t i;
    uint32_t crc;
    if (lut == NULL || in == NULL) return ADC_LUT_ERR_NULL;
    if (len != ADC_LUT_IMAGE_BYTES) return ADC_LUT_ERR_IMAGE_LENGTH;
    for (i = 0; i < 4; i++)
        if (in[i] != k_magic[i]) return ADC_LUT_ERR_MAGIC;
    if (get_u16(in + 4) != ADC_LUT_VERSION) return ADC_LUT_ERR_VERSION;
    if (get_u16(in + 6) != ADC_LUT_KNOTS) return ADC_LUT_ERR_KNOT_COUNT;
    crc = get_u16(in + ADC_LUT_IMAGE_BYTES - 4u) | (get_u16(in + ADC_LUT_IMAGE_BYTES - 2u) << 16);
    if (crc != crc32_ieee(in, ADC_LUT_IMAGE_BYTES - 4u)) return ADC_LUT_ERR_CHECKSUM;
    for (i = 1; i < ADC_LUT_KNOTS; i++)
        if (get_u16(in + 8 + 2 * i) < get_u16(in + 8 + 2 * (i - 1))) return ADC_LUT_ERR_NOT_MONOTONIC;
    for (i = 0; i < ADC_LUT_KNOTS; i++) lut->knot[i] = (uint16_t)get_u16(in + 8 + 2 * i);
    return ADC_LUT_OK;
}
