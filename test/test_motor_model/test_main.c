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

/* Guards: every validity rule at its exact edge: stall current may be 0,
 * duty_max 1..254, the current budget stall + max_force / k_tau may equal
 * max_current (not exceed it), every positive field must be > 0 and every
 * float finite on its own. */
static void test_config_rules_at_their_edges(void)
{
    motor_model_config_t c;
    float *f[5];
    unsigned i;
    c = motor_model_config_default();
    c.stall_current_a = 2.0f; c.k_tau_n_per_a = 80.0f; c.max_force_n = 800.0f; c.max_current_a = 12.0f;
    TEST_ASSERT_TRUE(motor_model_config_valid(&c));              /* 2 + 800/80 == 12 */
    c.max_current_a = nextafterf(12.0f, 0.0f);
    TEST_ASSERT_FALSE(motor_model_config_valid(&c));
    c = motor_model_config_default(); c.stall_current_a = 0.0f;
    TEST_ASSERT_TRUE(motor_model_config_valid(&c));
    c.stall_current_a = -1e-30f;
    TEST_ASSERT_FALSE(motor_model_config_valid(&c));
    c = motor_model_config_default(); c.duty_max = 1u;
    TEST_ASSERT_TRUE(motor_model_config_valid(&c));
    c.duty_max = 0u;
    TEST_ASSERT_FALSE(motor_model_config_valid(&c));
    c.duty_max = 254u;
    TEST_ASSERT_TRUE(motor_model_config_valid(&c));
    c.duty_max = 255u;
    TEST_ASSERT_FALSE(motor_model_config_valid(&c));
    c = motor_model_config_default(); c.k_tau_n_per_a = 0.0f;
    TEST_ASSERT_FALSE(motor_model_config_valid(&c));
    c = motor_model_config_default(); c.k_pwm_a_per_step = 0.0f;
    TEST_ASSERT_FALSE(motor_model_config_valid(&c));
    c = motor_model_config_default(); c.max_current_a = 0.0f;
    TEST_ASSERT_FALSE(motor_model_config_valid(&c));
    c = motor_model_config_default(); c.max_force_n = 0.0f;
    TEST_ASSERT_FALSE(motor_model_config_valid(&c));
    TEST_ASSERT_FALSE(motor_model_config_valid(NULL));
    for (i = 0; i < 5u; i++) {
        c = motor_model_config_default();
        f[0] = &c.k_tau_n_per_a; f[1] = &c.stall_current_a; f[2] = &c.k_pwm_a_per_step;
        f[3] = &c.max_current_a; f[4] = &c.max_force_n;
        *f[i] = INFINITY;
        TEST_ASSERT_FALSE_MESSAGE(motor_model_config_valid(&c), "a non-finite field was accepted");
    }
}

/* Guards: the force limit inclusive at +-max_force, the current clamp at
 * max_current exactly, duty rounding half up, duty_max reached exactly. */
static void test_limits_at_their_edges(void)
{
    motor_model_config_t c = motor_model_config_default();
    motor_target_t t;
    c.max_current_a = 20.0f; c.stall_current_a = 2.0f; c.k_tau_n_per_a = 80.0f; c.max_force_n = 3000.0f;
    c.k_pwm_a_per_step = 0.5f; c.duty_max = 10u;
    TEST_ASSERT_TRUE(motor_model_force_valid(&c, 3000.0f));
    TEST_ASSERT_TRUE(motor_model_force_valid(&c, -3000.0f));
    TEST_ASSERT_FALSE(motor_model_force_valid(&c, nextafterf(3000.0f, 4000.0f)));
    TEST_ASSERT_FALSE(motor_model_force_valid(&c, nextafterf(-3000.0f, -4000.0f)));
    t = motor_model_target(&c, 1440.0f);                            /* 2 + 1440/80 = 20: at the limit */
    TEST_ASSERT_EQUAL_FLOAT(20.0f, t.current_a);
    t = motor_model_target(&c, 1600.0f);                            /* 22: clamped */
    TEST_ASSERT_EQUAL_FLOAT(20.0f, t.current_a);
    TEST_ASSERT_EQUAL_INT(MOTOR_MODE_TENSION, t.mode);
    t = motor_model_target(&c, -1600.0f);
    TEST_ASSERT_EQUAL_FLOAT(20.0f, t.current_a);
    TEST_ASSERT_EQUAL_INT(MOTOR_MODE_PAYOUT, t.mode);
    TEST_ASSERT_EQUAL_INT(MOTOR_DIR_PAY_OUT, t.dir);
    t = motor_model_target(&c, -80.0f);
    TEST_ASSERT_EQUAL_FLOAT(3.0f, t.current_a);                     /* stall + |F| / k_tau */
    TEST_ASSERT_EQUAL_UINT8(3u, motor_model_duty(&c, 1.25f));       /* 2.5 steps rounds up */
    TEST_ASSERT_EQUAL_UINT8(2u, motor_model_duty(&c, 1.24f));
    TEST_ASSERT_EQUAL_UINT8(0u, motor_model_duty(&c, 0.2f));        /* 0.4 steps rounds down */
    TEST_ASSERT_EQUAL_UINT8(1u, motor_model_duty(&c, 0.25f));
    TEST_ASSERT_EQUAL_UINT8(9u, motor_model_duty(&c, 4.74f));
    TEST_ASSERT_EQUAL_UINT8(10u, motor_model_duty(&c, 4.75f));      /* reaches duty_max */
    TEST_ASSERT_EQUAL_UINT8(10u, motor_model_duty(&c, 1000.0f));
    TEST_ASSERT_EQUAL_UINT8(10u, motor_model_duty(&c, INFINITY));
    TEST_ASSERT_EQUAL_UINT8(0u, motor_model_duty(&c, NAN));
    TEST_ASSERT_EQUAL_UINT8(0u, motor_model_duty(&c, -1.0f));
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
    RUN_TEST(test_config_rules_at_their_edges);
    RUN_TEST(test_limits_at_their_edges);
    UNITY_END();
    return 0;
}
