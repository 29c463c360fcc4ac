/* Unit tests of lib/current_sensor: Hall sensor volts -> amperes, zero
 * calibration, rail saturation. */
#include <math.h>
#include "current_sensor.h"
#include <string.h>
#include "unity.h"
#include "../helpers/init_check.h"

void setUp(void) {}
void tearDown(void) {}

static current_sensor_t make(void)
{
    current_sensor_t cs;
    current_sensor_config_t c = current_sensor_config_default();
    TEST_ASSERT_TRUE(current_sensor_init(&cs, &c));
    return cs;
}

/* Guards: defaults drifting from full_scale.toml [current_sensor]. */
static void test_defaults(void)
{
    current_sensor_config_t c = current_sensor_config_default();
    TEST_ASSERT_EQUAL_FLOAT(0.040f, c.sensitivity_v_per_a);
    TEST_ASSERT_EQUAL_FLOAT(3.3f, c.supply_v);
    TEST_ASSERT_EQUAL_UINT16(4095, c.adc_max);
    TEST_ASSERT_EQUAL_UINT16(8, c.rail_margin_counts);
    TEST_ASSERT_EQUAL_FLOAT(0.15f, c.zero_tolerance_v);
    TEST_ASSERT_TRUE(current_sensor_config_valid(&c));
}

/* Guards: the report's eq. 5.9 (zero at half supply, 40 mV/A, sign). */
static void test_volts_to_amps(void)
{
    current_sensor_t cs = make();
    TEST_ASSERT_FLOAT_WITHIN(1e-5f, 0.0f, current_sensor_amps(&cs, 1.65f));
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, 10.0f, current_sensor_amps(&cs, 1.65f + 0.4f));
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, -8.0f, current_sensor_amps(&cs, 1.65f - 0.32f));
    TEST_ASSERT_FLOAT_WITHIN(1e-3f, 41.25f, current_sensor_amps(&cs, 3.3f));
}

/* Guards: zero calibration not shifting the zero, or accepting a value
 * that is clearly not a zero-current reading. */
static void test_zero_calibration(void)
{
    current_sensor_t cs = make();
    TEST_ASSERT_TRUE(current_sensor_calibrate_zero(&cs, 1.70f));
    TEST_ASSERT_FLOAT_WITHIN(1e-5f, 0.0f, current_sensor_amps(&cs, 1.70f));
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, 5.0f, current_sensor_amps(&cs, 1.90f));
    TEST_ASSERT_FALSE(current_sensor_calibrate_zero(&cs, 1.65f + 0.16f)); /* 4 A: a live motor */
    TEST_ASSERT_FALSE(current_sensor_calibrate_zero(&cs, NAN));
    TEST_ASSERT_FALSE(current_sensor_calibrate_zero(&cs, 0.0f));
    TEST_ASSERT_FLOAT_WITHIN(1e-6f, 1.70f, cs.zero_v); /* rejections changed nothing */
}

/* Guards: saturation flagged only exactly at 0/4095 (the ESP32 clips over a
 * band), or flagged inside the usable range. */
static void test_saturation_band(void)
{
    current_sensor_t cs = make();
    TEST_ASSERT_TRUE(current_sensor_saturated(&cs, 0));
    TEST_ASSERT_TRUE(current_sensor_saturated(&cs, 8));
    TEST_ASSERT_FALSE(current_sensor_saturated(&cs, 9));
    TEST_ASSERT_FALSE(current_sensor_saturated(&cs, 2048));
    TEST_ASSERT_FALSE(current_sensor_saturated(&cs, 4086));
    TEST_ASSERT_TRUE(current_sensor_saturated(&cs, 4087));
    TEST_ASSERT_TRUE(current_sensor_saturated(&cs, 4095));
    TEST_ASSERT_TRUE(current_sensor_saturated(&cs, 65535));
}

/* Guards: invalid sensor configurations (zero sensitivity divides by zero,
 * a margin wider than half the range flags everything) being accepted, and
 * a rejected init overwriting a working sensor. */
static void test_config_validation(void)
{
    current_sensor_t cs = make();
    current_sensor_config_t c;
    (void)current_sensor_calibrate_zero(&cs, 1.6f);
    c = current_sensor_config_default(); c.sensitivity_v_per_a = 0.0f;
    TEST_ASSERT_FALSE(current_sensor_init(&cs, &c));
    c = current_sensor_config_default(); c.supply_v = NAN;
    TEST_ASSERT_FALSE(current_sensor_init(&cs, &c));
    c = current_sensor_config_default(); c.rail_margin_counts = 2048;
    TEST_ASSERT_FALSE(current_sensor_init(&cs, &c));
    c = current_sensor_config_default(); c.adc_max = 100;
    TEST_ASSERT_FALSE(current_sensor_init(&cs, &c));
    c = current_sensor_config_default(); c.zero_tolerance_v = 2.0f;
    TEST_ASSERT_FALSE(current_sensor_init(&cs, &c));
    TEST_ASSERT_FALSE(current_sensor_init(&cs, NULL));
    TEST_ASSERT_FLOAT_WITHIN(1e-6f, 1.6f, cs.zero_v);
}

/* Guards: every validity rule at its exact edge: supply up to 6.5 V, adc_max
 * from 255, 2 * margin strictly below adc_max, zero tolerance in [0,
 * supply / 2), every float finite on its own. */
static void test_config_rules_at_their_edges(void)
{
    current_sensor_config_t c;
    float *f[3];
    unsigned i;
    c = current_sensor_config_default(); c.supply_v = 6.5f;
    TEST_ASSERT_TRUE(current_sensor_config_valid(&c));
    c.supply_v = nextafterf(6.5f, 7.0f);
    TEST_ASSERT_FALSE(current_sensor_config_valid(&c));
    c = current_sensor_config_default(); c.supply_v = 0.0f;
    TEST_ASSERT_FALSE(current_sensor_config_valid(&c));
    c = current_sensor_config_default(); c.sensitivity_v_per_a = 0.0f;
    TEST_ASSERT_FALSE(current_sensor_config_valid(&c));
    c = current_sensor_config_default(); c.adc_max = 255u; c.rail_margin_counts = 127u;
    TEST_ASSERT_TRUE(current_sensor_config_valid(&c));               /* 254 < 255 */
    c.rail_margin_counts = 128u;
    TEST_ASSERT_FALSE(current_sensor_config_valid(&c));
    c.adc_max = 254u; c.rail_margin_counts = 0u;
    TEST_ASSERT_FALSE(current_sensor_config_valid(&c));
    c = current_sensor_config_default(); c.adc_max = 256u; c.rail_margin_counts = 128u;
    TEST_ASSERT_FALSE(current_sensor_config_valid(&c));              /* 2 * 128 == 256 */
    c = current_sensor_config_default(); c.zero_tolerance_v = 0.0f;
    TEST_ASSERT_TRUE(current_sensor_config_valid(&c));
    c.zero_tolerance_v = -1e-30f;
    TEST_ASSERT_FALSE(current_sensor_config_valid(&c));
    c.supply_v = 3.0f; c.zero_tolerance_v = nextafterf(1.5f, 0.0f);
    TEST_ASSERT_TRUE(current_sensor_config_valid(&c));
    c.zero_tolerance_v = 1.5f;
    TEST_ASSERT_FALSE(current_sensor_config_valid(&c));
    TEST_ASSERT_FALSE(current_sensor_config_valid(NULL));
    for (i = 0; i < 3u; i++) {
        const float bad[3] = {NAN, INFINITY, -INFINITY};
        for (unsigned k = 0; k < 3u; k++) {
            c = current_sensor_config_default();
            f[0] = &c.sensitivity_v_per_a; f[1] = &c.supply_v; f[2] = &c.zero_tolerance_v;
            *f[i] = bad[k];
            TEST_ASSERT_FALSE_MESSAGE(current_sensor_config_valid(&c), "a non-finite field was accepted");
        }
    }
    /* a small supply is valid (nothing but tolerance < supply / 2 bounds it from below) */
    c = current_sensor_config_default(); c.supply_v = 0.01f; c.zero_tolerance_v = 0.0f;
    TEST_ASSERT_TRUE(current_sensor_config_valid(&c));
    c.supply_v = -0.01f;
    TEST_ASSERT_FALSE(current_sensor_config_valid(&c));
}

/* Guards: the zero calibration's tolerance inclusive on both sides (values
 * exact in binary: supply 3 V, tolerance 0.25 V around 1.5 V), and the rail
 * band inclusive at margin and adc_max - margin. */
static void test_calibration_and_rails_at_their_edges(void)
{
    current_sensor_t cs;
    current_sensor_config_t c = current_sensor_config_default();
    c.supply_v = 3.0f; c.zero_tolerance_v = 0.25f; c.adc_max = 4095u; c.rail_margin_counts = 8u;
    c.sensitivity_v_per_a = 0.5f;
    TEST_ASSERT_TRUE(current_sensor_init(&cs, &c));
    TEST_ASSERT_EQUAL_FLOAT(1.5f, cs.zero_v);
    TEST_ASSERT_TRUE(current_sensor_calibrate_zero(&cs, 1.75f));
    TEST_ASSERT_EQUAL_FLOAT(1.75f, cs.zero_v);
    TEST_ASSERT_TRUE(current_sensor_calibrate_zero(&cs, 1.25f));
    TEST_ASSERT_FALSE(current_sensor_calibrate_zero(&cs, nextafterf(1.75f, 2.0f)));
    TEST_ASSERT_FALSE(current_sensor_calibrate_zero(&cs, nextafterf(1.25f, 0.0f)));
    TEST_ASSERT_FALSE(current_sensor_calibrate_zero(&cs, NAN));
    TEST_ASSERT_EQUAL_FLOAT(1.25f, cs.zero_v);
    TEST_ASSERT_EQUAL_FLOAT(1.5f, current_sensor_amps(&cs, 2.0f));   /* (2 - 1.25) / 0.5 */
    TEST_ASSERT_EQUAL_FLOAT(-0.5f, current_sensor_amps(&cs, 1.0f));
    TEST_ASSERT_TRUE(current_sensor_saturated(&cs, 8u));
    TEST_ASSERT_FALSE(current_sensor_saturated(&cs, 9u));
    TEST_ASSERT_TRUE(current_sensor_saturated(&cs, 4087u));
    TEST_ASSERT_FALSE(current_sensor_saturated(&cs, 4086u));
    TEST_ASSERT_FALSE(current_sensor_init(&cs, NULL));
    TEST_ASSERT_FALSE(current_sensor_init(NULL, &c));
}

/* Guards: an init leaving a field (or padding) to whatever memory held. */
static void test_init_sets_every_field(void)
{
    current_sensor_config_t cfg = current_sensor_config_default();
    ASSERT_INIT_DEFINES_EVERY_BYTE(current_sensor_t, TEST_ASSERT_TRUE(current_sensor_init(x, &cfg)));
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_defaults);
    RUN_TEST(test_volts_to_amps);
    RUN_TEST(test_zero_calibration);
    RUN_TEST(test_saturation_band);
    RUN_TEST(test_config_validation);
    RUN_TEST(test_init_sets_every_field);
    RUN_TEST(test_config_rules_at_their_edges);
    RUN_TEST(test_calibration_and_rails_at_their_edges);
    UNITY_END();
    return 0;
}
