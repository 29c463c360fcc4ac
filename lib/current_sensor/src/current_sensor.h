/*
 * Bidirectional Hall current sensor read through the linearised ESP32 ADC.
 *
 * I = (V - V_zero) / sensitivity      (report eq. 5.9, in volts)
 * V_zero starts at half the supply and is re-measured by zero-offset
 * calibration (motor off). A raw reading within rail_margin_counts of 0 or
 * of adc_max is "saturated": the true current may be anything beyond the
 * sensor's range, so mc_core treats a lasting saturation as a stuck sensor.
 * Units: volts, amperes, raw ADC counts. No heap, O(1).
 */
#ifndef CURRENT_SENSOR_H
#define CURRENT_SENSOR_H

#include <stdbool.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
    float sensitivity_v_per_a;   /* 0.040 V/A */
    float supply_v;              /* 3.3 V: zero current reads supply_v / 2 */
    uint16_t adc_max;            /* largest raw reading, 4095 for 12 bits */
    uint16_t rail_margin_counts; /* saturated if raw <= margin or raw >= adc_max - margin */
    float zero_tolerance_v;      /* calibration accepts V_zero within this of supply_v / 2 */
} current_sensor_config_t;

typedef struct {
    current_sensor_config_t cfg;
    float zero_v;                /* output voltage at zero current, V */
} current_sensor_t;

/* 40 mV/A, 3.3 V, 12 bits, margin 8 counts, zero tolerance 0.15 V. */
current_sensor_config_t current_sensor_config_default(void);

/* True if fields are finite, sensitivity > 0, 0 < supply <= 6.5 V,
 * adc_max >= 255, 2 * margin < adc_max, 0 <= zero tolerance < supply / 2. */
bool current_sensor_config_valid(const current_sensor_config_t *cfg);

/* Copies a valid cfg; V_zero = supply / 2. False (cs unchanged) otherwise. */
bool current_sensor_init(current_sensor_t *cs, const current_sensor_config_t *cfg);

/* Current in A (positive: the forward, reel-in direction) for a linearised
 * sensor voltage in V. Inline, as the saturation test: per tick and motor. */
static inline float current_sensor_amps(const current_sensor_t *cs, float volts)
{
    return (volts - cs->zero_v) / cs->cfg.sensitivity_v_per_a;
}

/* Zero-offset calibration: takes volts (V, averaged with the motor off) as
 * V_zero. Rejects (false, unchanged) non-finite values or values further
 * than zero_tolerance_v from supply / 2 (a live motor or a broken sensor). */
bool current_sensor_calibrate_zero(current_sensor_t *cs, float volts);

/* True if raw is within the rail margin of either end of the ADC range. */
static inline bool current_sensor_saturated(const current_sensor_t *cs, uint16_t raw)
{
    return raw <= cs->cfg.rail_margin_counts || raw >= cs->cfg.adc_max - cs->cfg.rail_margin_counts;
}

#ifdef __cplusplus
}
#endif
#endif /* CURRENT_SENSOR_H */
