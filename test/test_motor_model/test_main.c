/* Unit tests of lib/motor_model: set-point convention of docs/force-setpoints.md. */
#include <math.h>
#include "motor_model.h"
#include "unity.h"

void setUp(void) {}
void tearDown(void) {}

static motor_model_config_t cfg;

static void load(void)
{
    cfg = motor_model_config_default();
}

/* Guards: defaults drifting from full_scale.toml [winch] and the report's 3000 N limit. */
static void test_defaults_match_rig(void)
{
    load();
    TEST_ASSERT_EQUAL_FLOAT(77.0f, cfg.k_tau_n_per_a);
    TEST_ASSERT_EQUAL_FLOAT(2.0f, cfg.stall_current_a);
    TEST_ASSERT_EQUAL_FLOAT(0.2606f, cfg.k_pwm_a_per_step);
    TEST_ASSERT_EQUAL_UINT8(254, cfg.duty_max);
    TEST_ASSERT_EQUAL_FLOAT(145.0f, cfg.max_current_a);
    TEST_ASSERT_EQUAL_FLOAT(3000.0f, cfg.max_force_n);
    TEST_ASSERT_TRUE(motor_model_config_valid(&cfg));
}

/* Guards: F > 0 not mapping to I = stall + F / K_tau forward. */
static void test_tension_target(void)
{
    motor_target_t t;
    load();
    t = motor_model_target(&cfg, 500.0f);
    TEST_ASSERT_EQUAL_INT(MOTOR_MODE_TENSION, t.mode);
    TEST_ASSERT_EQUAL_INT8(MOTOR_DIR_REEL_IN, t.dir);
    TEST_ASSERT_FLOAT_WITHIN(1e-5f, 2.0f + 500.0f / 77.0f, t.current_a);
    t = motor_model_target(&cfg, 3000.0f);
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, 2.0f + 3000.0f / 77.0f, t.current_a);
    t = motor_model_target(&cfg, 1e-3f); /* tiny but positive: still a tension target */
    TEST_ASSERT_EQUAL_INT(MOTOR_MODE_TENSION, t.mode);
}

/* Guards: F == 0 driving the motor (it must be no drive: the brake holds). */
static void test_zero_is_hold(void)
{
    motor_target_t t;
    load();
    t = motor_model_target(&cfg, 0.0f);
    TEST_ASSERT_EQUAL_INT(MOTOR_MODE_HOLD, t.mode);
    TEST_ASSERT_EQUAL_INT8(MOTOR_DIR_NONE, t.dir);
    TEST_ASSERT_EQUAL_FLOAT(0.0f, t.current_a);
    t = motor_model_target(&cfg, -0.0f);
    TEST_ASSERT_EQUAL_INT(MOTOR_MODE_HOLD, t.mode);
}

/* Guards: F < 0 not driving backwards at the feed-forward current of |F|
 * (stall + |F| / K_tau, the duty that would stall at |F|), e.g. the old
 * fixed unreel current, a sign error, or the max_current_a clamp missing. */
static void test_negative_is_scaled_payout(void)
{
    motor_target_t t;
    load();
    t = motor_model_target(&cfg, -1.0f);
    TEST_ASSERT_EQUAL_INT(MOTOR_MODE_PAYOUT, t.mode);
    TEST_ASSERT_EQUAL_INT8(MOTOR_DIR_PAY_OUT, t.dir);
    TEST_ASSERT_FLOAT_WITHIN(1e-5f, 2.0f + 1.0f / 77.0f, t.current_a);
    t = motor_model_target(&cfg, -770.0f);
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, 12.0f, t.current_a);
    TEST_ASSERT_EQUAL_UINT8(46, motor_model_duty(&cfg, t.current_a)); /* 12 / 0.2606 = 46.05 */
    t = motor_model_target(&cfg, -3000.0f);
    TEST_ASSERT_FLOAT_WITHIN(1e-3f, 2.0f + 3000.0f / 77.0f, t.current_a);
    cfg.max_current_a = 30.0f;
    TEST_ASSERT_EQUAL_FLOAT(30.0f, motor_model_target(&cfg, -3000.0f).current_a);
}

/* Guards: NaN, infinities or |F| > max being accepted as set-points. */
static void test_force_validity(void)
{
    load();
    TEST_ASSERT_TRUE(motor_model_force_valid(&cfg, 3000.0f));
    TEST_ASSERT_TRUE(motor_model_force_valid(&cfg, -3000.0f));
    TEST_ASSERT_FALSE(motor_model_force_valid(&cfg, 3000.5f));
    TEST_ASSERT_FALSE(motor_model_force_valid(&cfg, -3000.5f));
    TEST_ASSERT_FALSE(motor_model_force_valid(&cfg, NAN));
    TEST_ASSERT_FALSE(motor_model_force_valid(&cfg, INFINITY));
    TEST_ASSERT_FALSE(motor_model_force_valid(&cfg, -INFINITY));
    TEST_ASSERT_EQUAL_INT(MOTOR_MODE_HOLD, motor_model_target(&cfg, NAN).mode);
    TEST_ASSERT_EQUAL_INT(MOTOR_MODE_HOLD, motor_model_target(&cfg, 1e9f).mode);
}

/* Guards: duty not round(I / K_PWM), or escaping 0..duty_max. */
static void test_duty_mapping_and_limits(void)
{
    load();
    TEST_ASSERT_EQUAL_UINT8(33, motor_model_duty(&cfg, 2.0f + 500.0f / 77.0f)); /* 8.49 / 0.2606 = 32.6 */
    TEST_ASSERT_EQUAL_UINT8(1, motor_model_duty(&cfg, 0.2606f));
    TEST_ASSERT_EQUAL_UINT8(0, motor_model_duty(&cfg, 0.1f));
    TEST_ASSERT_EQUAL_UINT8(254, motor_model_duty(&cfg, 66.19f));
    TEST_ASSERT_EQUAL_UINT8(254, motor_model_duty(&cfg, 1000.0f));
    TEST_ASSERT_EQUAL_UINT8(254, motor_model_duty(&cfg, INFINITY));
    TEST_ASSERT_EQUAL_UINT8(0, motor_model_duty(&cfg, -5.0f));
    TEST_ASSERT_EQUAL_UINT8(0, motor_model_duty(&cfg, NAN));
    cfg.duty_max = 100;
    TEST_ASSERT_EQUAL_UINT8(100, motor_model_duty(&cfg, 60.0f));
}

/* Guards: a configuration whose largest set-point needs more than the
 * winch's maximum current being accepted, and targets above that maximum. */
static void test_target_limited_to_max_current(void)
{
    motor_target_t t;
    load();
    cfg.max_current_a = 50.0f;
    cfg.max_force_n = 3700.0f;
    TEST_ASSERT_FALSE(motor_model_config_valid(&cfg)); /* 2 + 3700/77 = 50.05 > 50 */
    cfg.max_force_n = 3696.0f;                         /* 2 + 48 = 50: fits */
    TEST_ASSERT_TRUE(motor_model_config_valid(&cfg));
    t = motor_model_target(&cfg, 3696.0f);
    TEST_ASSERT_LESS_OR_EQUAL(50, (int)t.current_a);
}

/* Guards: configurations that would divide by zero, exceed the H-bridge or
 * make the largest set-point unreachable being accepted. */
static void test_config_validation(void)
{
    motor_model_config_t c;
    load();
    c = cfg; c.k_tau_n_per_a = 0.0f; TEST_ASSERT_FALSE(motor_model_config_valid(&c));
    c = cfg; c.k_pwm_a_per_step = -0.1f; TEST_ASSERT_FALSE(motor_model_config_valid(&c));
    c = cfg; c.duty_max = 255; TEST_ASSERT_FALSE(motor_model_config_valid(&c));
    c = cfg; c.duty_max = 0; TEST_ASSERT_FALSE(motor_model_config_valid(&c));
    c = cfg; c.max_current_a = 0.0f; TEST_ASSERT_FALSE(motor_model_config_valid(&c));
    c = cfg; c.stall_current_a = NAN; TEST_ASSERT_FALSE(motor_model_config_valid(&c));
    c = cfg; c.max_force_n = 20000.0f; TEST_ASSERT_FALSE(motor_model_config_valid(&c));
    TEST_ASSERT_FALSE(motor_model_config_valid(NULL));
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_defaults_match_rig);
    RUN_TEST(test_tension_target);
    RUN_TEST(test_zero_is_hold);
    RUN_TEST(test_negative_is_scaled_payout);
    RUN_TEST(test_force_validity);
    RUN_TEST(test_duty_mapping_and_limits);
    RUN_TEST(test_target_limited_to_max_current);
    RUN_TEST(test_config_validation);
    UNITY_END();
    return 0;
}
