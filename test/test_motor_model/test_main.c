/* Unit tests of lib/motor_model: set-point convention of docs/force-setpoints.md. */
#include <float.h>
#include <math.h>
#include <string.h>
#include "../helpers/init_check.h"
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

/* Invariant: k_tau and max_current must each be strictly positive on their own, not only through the
 * current budget stall + max_force / k_tau <= max_current, which lets both edges through: with
 * k_tau = -0.0f the quotient is -inf (the budget passes whatever max_current is); with max_current = 0,
 * stall 0 and a max_force whose quotient underflows to 0 (1.4e-45 / 2), the budget is 0 <= 0. */
static void test_config_refuses_k_tau_minus_zero_and_max_current_zero(void)
{
    motor_model_config_t c = motor_model_config_default();
    c.k_tau_n_per_a = -0.0f;
    TEST_ASSERT_FALSE(motor_model_config_valid(&c));
    c = motor_model_config_default();
    c.stall_current_a = 0.0f; c.k_tau_n_per_a = 2.0f; c.max_force_n = 1.4e-45f; c.max_current_a = 1.0f;
    TEST_ASSERT_TRUE(motor_model_config_valid(&c));  /* the same config with a positive max_current */
    TEST_ASSERT_EQUAL_FLOAT(0.0f, c.max_force_n / c.k_tau_n_per_a); /* the quotient underflows */
    c.max_current_a = 0.0f;
    TEST_ASSERT_FALSE(motor_model_config_valid(&c));
    c.max_current_a = -0.0f;
    TEST_ASSERT_FALSE(motor_model_config_valid(&c));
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

/* ---- sensorless speed and paid-out length ---- */

/* The told model's coefficients, in double: a = supply / 255 / Ke x r / G, b = R / Ke x r / G. */
static const double k_r_ohm = 12.0 / (255.0 * (double)0.2606f);
static double told_a(void) { return 12.0 / 255.0 / (double)0.0128f * (double)0.0127f / 153.0; }
static double told_b(void) { return k_r_ohm / (double)0.0128f * (double)0.0127f / 153.0; }

static motor_model_speed_f32_t speed_told(void)
{
    motor_model_speed_config_t c = motor_model_speed_config_default();
    motor_model_speed_f32_t s;
    TEST_ASSERT_TRUE(motor_model_speed_init_f32(&s, &c));
    return s;
}

/* Guards: the speed model's defaults drifting from full_scale.toml [winch] (12 V, 1 in drum,
 * 153:1, Ke 0.0128) or R from the current model (supply / ((duty_max + 1) k_pwm), as
 * host_tools.config and the plant derive it). */
static void test_speed_defaults_match_rig(void)
{
    motor_model_speed_config_t c = motor_model_speed_config_default();
    TEST_ASSERT_EQUAL_FLOAT(12.0f, c.supply_v);
    TEST_ASSERT_FLOAT_WITHIN(1e-6f, (float)k_r_ohm, c.resistance_ohm);
    TEST_ASSERT_EQUAL_FLOAT(0.0128f, c.back_emf_v_s_per_rad);
    TEST_ASSERT_EQUAL_FLOAT(0.0127f, c.drum_radius_m);
    TEST_ASSERT_EQUAL_FLOAT(153.0f, c.gear_ratio);
    TEST_ASSERT_EQUAL_UINT8(254u, c.duty_max);
    TEST_ASSERT_EQUAL_FLOAT(1.0f, c.coast_current_a);
    TEST_ASSERT_TRUE(motor_model_speed_config_valid(&c));
}

/* Guards: the coefficients not being supply / (duty_max + 1) / Ke x r / G per step and
 * R / Ke x r / G per ampere (e.g. duty_max instead of duty_max + 1, r and G swapped), and the
 * feed-forward's steps_per_m_s not their inverse. */
static void test_speed_coefficients(void)
{
    motor_model_speed_f32_t s = speed_told();
    motor_model_speed_config_t c = motor_model_speed_config_default();
    TEST_ASSERT_FLOAT_WITHIN(1e-6 * told_a(), (float)told_a(), s.m_s_per_step);
    TEST_ASSERT_FLOAT_WITHIN(1e-6 * told_b(), (float)told_b(), s.m_s_per_a);
    TEST_ASSERT_FLOAT_WITHIN(1e-6 / told_a(), (float)(1.0 / told_a()), s.steps_per_m_s);
    TEST_ASSERT_EQUAL_FLOAT(0.0f, s.line_speed_m_s);
    TEST_ASSERT_EQUAL_FLOAT(1.0f, s.coast_current_a);
    /* no load at full duty: 12 x 254/255 V / 0.0128 x 0.0127 / 153 = 77.5 mm/s, the brief's ~78 */
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, 0.07750f, 254.0f * s.m_s_per_step);
    /* each figure on its own: doubling it scales a and b as the formula says */
    c.supply_v = 24.0f; TEST_ASSERT_TRUE(motor_model_speed_init_f32(&s, &c));
    TEST_ASSERT_FLOAT_WITHIN(2e-6 * told_a(), (float)(2.0 * told_a()), s.m_s_per_step);
    TEST_ASSERT_FLOAT_WITHIN(1e-6 * told_b(), (float)told_b(), s.m_s_per_a);
    c = motor_model_speed_config_default(); c.resistance_ohm *= 2.0f; TEST_ASSERT_TRUE(motor_model_speed_init_f32(&s, &c));
    TEST_ASSERT_FLOAT_WITHIN(1e-6 * told_a(), (float)told_a(), s.m_s_per_step);
    TEST_ASSERT_FLOAT_WITHIN(2e-6 * told_b(), (float)(2.0 * told_b()), s.m_s_per_a);
    c = motor_model_speed_config_default(); c.back_emf_v_s_per_rad *= 2.0f; TEST_ASSERT_TRUE(motor_model_speed_init_f32(&s, &c));
    TEST_ASSERT_FLOAT_WITHIN(1e-6 * told_a(), (float)(0.5 * told_a()), s.m_s_per_step);
    TEST_ASSERT_FLOAT_WITHIN(1e-6 * told_b(), (float)(0.5 * told_b()), s.m_s_per_a);
    c = motor_model_speed_config_default(); c.drum_radius_m *= 2.0f; TEST_ASSERT_TRUE(motor_model_speed_init_f32(&s, &c));
    TEST_ASSERT_FLOAT_WITHIN(2e-6 * told_a(), (float)(2.0 * told_a()), s.m_s_per_step);
    TEST_ASSERT_FLOAT_WITHIN(2e-6 * told_b(), (float)(2.0 * told_b()), s.m_s_per_a);
    c = motor_model_speed_config_default(); c.gear_ratio *= 2.0f; TEST_ASSERT_TRUE(motor_model_speed_init_f32(&s, &c));
    TEST_ASSERT_FLOAT_WITHIN(1e-6 * told_a(), (float)(0.5 * told_a()), s.m_s_per_step);
    TEST_ASSERT_FLOAT_WITHIN(1e-6 * told_b(), (float)(0.5 * told_b()), s.m_s_per_a);
    c = motor_model_speed_config_default(); c.duty_max = 99u; TEST_ASSERT_TRUE(motor_model_speed_init_f32(&s, &c));
    TEST_ASSERT_FLOAT_WITHIN(1e-6 * told_a(), (float)(told_a() * 255.0 / 100.0), s.m_s_per_step);
}

/* Guards: omega = (V - I R) / Ke with V = dir x duty x supply / 256... steps, in both directions:
 * a sign error, the current's sign ignored, or the drive direction not applied. */
static void test_speed_estimate_both_directions(void)
{
    motor_model_speed_f32_t s = speed_told();
    float v;
    v = motor_model_speed_step_f32(&s, 100u, MOTOR_DIR_REEL_IN, 10.0f);
    TEST_ASSERT_FLOAT_WITHIN(1e-9f, (float)(100.0 * told_a() - 10.0 * told_b()), v);
    TEST_ASSERT_EQUAL_FLOAT(v, s.line_speed_m_s);
    TEST_ASSERT_TRUE(v > 0.0f);
    v = motor_model_speed_step_f32(&s, 100u, MOTOR_DIR_PAY_OUT, -10.0f);
    TEST_ASSERT_FLOAT_WITHIN(1e-9f, (float)-(100.0 * told_a() - 10.0 * told_b()), v);
    TEST_ASSERT_EQUAL_FLOAT(v, s.line_speed_m_s);
    /* a current with the drive's sign slows the drum, one against it (regeneration) speeds it */
    v = motor_model_speed_step_f32(&s, 40u, MOTOR_DIR_PAY_OUT, 2.0f);
    TEST_ASSERT_FLOAT_WITHIN(1e-9f, (float)-(40.0 * told_a() + 2.0 * told_b()), v);
    v = motor_model_speed_step_f32(&s, 40u, MOTOR_DIR_REEL_IN, -2.0f);
    TEST_ASSERT_FLOAT_WITHIN(1e-9f, (float)(40.0 * told_a() + 2.0 * told_b()), v);
    v = motor_model_speed_step_f32(&s, 1u, MOTOR_DIR_REEL_IN, 0.0f);     /* the smallest drive */
    TEST_ASSERT_FLOAT_WITHIN(1e-12f, (float)told_a(), v);
    v = motor_model_speed_step_f32(&s, 254u, MOTOR_DIR_PAY_OUT, 0.0f);   /* the largest */
    TEST_ASSERT_FLOAT_WITHIN(1e-8f, (float)(-254.0 * told_a()), v);
}

/* Guards: a self-locking winch without drive reported moving (duty 0 or no direction) while its
 * braking current is below coast_current_a (noise and zero error: no drift while it holds), at
 * coast_current_a exactly or above it not reported coasting at -I R / Ke x r / G (V = 0: the
 * bridge brakes), in both directions. */
static void test_speed_undriven_stands_or_coasts(void)
{
    motor_model_speed_f32_t s = speed_told();
    const float c = s.coast_current_a;
    TEST_ASSERT_EQUAL_FLOAT(1.0f, c);
    s.line_speed_m_s = 1.0f;
    TEST_ASSERT_EQUAL_FLOAT(0.0f, motor_model_speed_step_f32(&s, 0u, MOTOR_DIR_REEL_IN, 0.0f));
    TEST_ASSERT_EQUAL_FLOAT(0.0f, s.line_speed_m_s);
    TEST_ASSERT_EQUAL_FLOAT(0.0f, motor_model_speed_step_f32(&s, 0u, MOTOR_DIR_PAY_OUT, nextafterf(c, 0.0f)));
    TEST_ASSERT_EQUAL_FLOAT(0.0f, motor_model_speed_step_f32(&s, 0u, MOTOR_DIR_NONE, -nextafterf(c, 0.0f)));
    s.line_speed_m_s = 1.0f;
    TEST_ASSERT_EQUAL_FLOAT(0.0f, motor_model_speed_step_f32(&s, 120u, MOTOR_DIR_NONE, 0.5f)); /* no direction: no drive */
    TEST_ASSERT_EQUAL_FLOAT(0.0f, s.line_speed_m_s);
    /* coasting: a drum paying out brakes with a positive (reel-in) current, one reeling in with a negative one */
    TEST_ASSERT_FLOAT_WITHIN(1e-9f, (float)(-1.0 * told_b()), motor_model_speed_step_f32(&s, 0u, MOTOR_DIR_NONE, c));
    TEST_ASSERT_FLOAT_WITHIN(1e-9f, (float)(1.0 * told_b()), motor_model_speed_step_f32(&s, 0u, MOTOR_DIR_PAY_OUT, -c));
    TEST_ASSERT_FLOAT_WITHIN(1e-8f, (float)(-30.0 * told_b()), motor_model_speed_step_f32(&s, 0u, MOTOR_DIR_REEL_IN, 30.0f));
    TEST_ASSERT_FLOAT_WITHIN(1e-8f, (float)(-30.0 * told_b()), s.line_speed_m_s);
    TEST_ASSERT_FLOAT_WITHIN(1e-8f, (float)(12.0 * told_b()), motor_model_speed_step_f32(&s, 0u, MOTOR_DIR_NONE, -12.0f));
    /* a threshold of 0: every undriven reading counts */
    s.coast_current_a = 0.0f;
    TEST_ASSERT_FLOAT_WITHIN(1e-10f, (float)(-0.1 * told_b()), motor_model_speed_step_f32(&s, 0u, MOTOR_DIR_NONE, 0.1f));
}

/* Guards: the estimate clamped to the drive's sign: a rotor still coasting out after a pay-out while
 * a reel-in drive starts (more current than the drive explains) must read as paying out, and a
 * stalled drum (I = duty x k_pwm exactly under the told R) as standing. */
static void test_speed_driven_may_run_against_its_drive(void)
{
    motor_model_speed_f32_t s = speed_told();
    float v;
    v = motor_model_speed_step_f32(&s, 33u, MOTOR_DIR_REEL_IN, 47.0f);
    TEST_ASSERT_FLOAT_WITHIN(1e-8f, (float)(33.0 * told_a() - 47.0 * told_b()), v);
    TEST_ASSERT_TRUE(v < -0.04f);
    v = motor_model_speed_step_f32(&s, 33u, MOTOR_DIR_PAY_OUT, -47.0f);
    TEST_ASSERT_FLOAT_WITHIN(1e-8f, (float)(-33.0 * told_a() + 47.0 * told_b()), v);
    TEST_ASSERT_TRUE(v > 0.04f);
    v = motor_model_speed_step_f32(&s, 100u, MOTOR_DIR_REEL_IN, 100.0f * 0.2606f);
    TEST_ASSERT_FLOAT_WITHIN(2e-6f, 0.0f, v);
}

/* Guards: the feed-forward duty not being the estimate's inverse (a drive of that duty with that
 * current must read back as the speed asked for). */
static void test_speed_duty_is_the_inverse(void)
{
    motor_model_speed_f32_t s = speed_told();
    float d = motor_model_speed_duty_f32(&s, 0.015f, 2.0f);
    TEST_ASSERT_FLOAT_WITHIN(1e-3f, (float)((0.015 + 2.0 * told_b()) / told_a()), d);
    TEST_ASSERT_FLOAT_WITHIN(1e-3f, (float)(0.015 / told_a()), motor_model_speed_duty_f32(&s, 0.015f, 0.0f));
    TEST_ASSERT_FLOAT_WITHIN(1e-3f, (float)(2.0 * told_b() / told_a()), motor_model_speed_duty_f32(&s, 0.0f, 2.0f));
    s.m_s_per_step = 0.001f; s.steps_per_m_s = 1000.0f; s.m_s_per_a = 0.0005f;
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, 50.0f, motor_model_speed_duty_f32(&s, 0.04f, 20.0f)); /* (0.04 + 0.01) x 1000 */
    TEST_ASSERT_FLOAT_WITHIN(1e-6f, 0.04f, 50.0f * s.m_s_per_step - 20.0f * s.m_s_per_a);
}

/* Guards: each validity rule at its edge: every float must be > 0 (0 and -0 refused, the
 * smallest normal accepted where the products stay finite) and finite (Inf, NaN refused),
 * duty_max 1..254, NULL refused, products that overflow or underflow refused; an invalid
 * config leaves the estimator untouched. */
static void test_speed_config_rules_at_their_edges(void)
{
    motor_model_speed_config_t c;
    motor_model_speed_f32_t s, before;
    float *f[5];
    unsigned i;
    for (i = 0; i < 5u; i++) {
        c = motor_model_speed_config_default();
        f[0] = &c.supply_v; f[1] = &c.resistance_ohm; f[2] = &c.back_emf_v_s_per_rad; f[3] = &c.drum_radius_m;
        f[4] = &c.gear_ratio;
        *f[i] = 0.0f;       TEST_ASSERT_FALSE_MESSAGE(motor_model_speed_config_valid(&c), "a zero field was accepted");
        *f[i] = -1e-3f;     TEST_ASSERT_FALSE_MESSAGE(motor_model_speed_config_valid(&c), "a negative field was accepted");
        *f[i] = INFINITY;   TEST_ASSERT_FALSE_MESSAGE(motor_model_speed_config_valid(&c), "an infinite field was accepted");
        *f[i] = NAN;        TEST_ASSERT_FALSE_MESSAGE(motor_model_speed_config_valid(&c), "a NaN field was accepted");
        *f[i] = FLT_MAX;    (void)motor_model_speed_config_valid(&c); /* finite: valid unless a product overflows */
        *f[i] = 1e-3f;      TEST_ASSERT_TRUE_MESSAGE(motor_model_speed_config_valid(&c), "a small positive field was refused");
    }
    c = motor_model_speed_config_default(); c.coast_current_a = 0.0f; TEST_ASSERT_TRUE(motor_model_speed_config_valid(&c));
    c.coast_current_a = -1e-30f; TEST_ASSERT_FALSE(motor_model_speed_config_valid(&c));
    c.coast_current_a = INFINITY; TEST_ASSERT_FALSE(motor_model_speed_config_valid(&c));
    c.coast_current_a = NAN; TEST_ASSERT_FALSE(motor_model_speed_config_valid(&c));
    c.coast_current_a = FLT_MAX; TEST_ASSERT_TRUE(motor_model_speed_config_valid(&c));
    c = motor_model_speed_config_default(); c.duty_max = 0u; TEST_ASSERT_FALSE(motor_model_speed_config_valid(&c));
    c.duty_max = 1u; TEST_ASSERT_TRUE(motor_model_speed_config_valid(&c));
    c.duty_max = 254u; TEST_ASSERT_TRUE(motor_model_speed_config_valid(&c));
    c.duty_max = 255u; TEST_ASSERT_FALSE(motor_model_speed_config_valid(&c));
    TEST_ASSERT_FALSE(motor_model_speed_config_valid(NULL));
    /* positive and finite, yet r / (G Ke) overflows; or supply x r / (G Ke) underflows to 0 */
    c = motor_model_speed_config_default(); c.drum_radius_m = 1e30f; c.back_emf_v_s_per_rad = 1e-20f;
    TEST_ASSERT_FALSE(motor_model_speed_config_valid(&c));
    c = motor_model_speed_config_default(); c.drum_radius_m = 1e-30f; c.gear_ratio = 1e10f;
    TEST_ASSERT_FALSE(motor_model_speed_config_valid(&c));
    c = motor_model_speed_config_default(); c.resistance_ohm = 1e-30f; c.drum_radius_m = 1e-10f;
    TEST_ASSERT_FALSE(motor_model_speed_config_valid(&c)); /* m_s_per_a underflows (a denormal) */
    c = motor_model_speed_config_default(); c.resistance_ohm = FLT_MIN;
    TEST_ASSERT_FALSE(motor_model_speed_config_valid(&c)); /* the field is normal, m_s_per_a is not */
    c = motor_model_speed_config_default(); c.resistance_ohm = FLT_MIN * 1e10f;
    TEST_ASSERT_TRUE(motor_model_speed_config_valid(&c));
    c = motor_model_speed_config_default(); c.supply_v = nextafterf(FLT_MIN, 0.0f);
    TEST_ASSERT_FALSE(motor_model_speed_config_valid(&c)); /* a denormal field */
    c = motor_model_speed_config_default(); c.supply_v = 1e-35f; c.gear_ratio = 1e3f;
    TEST_ASSERT_FALSE(motor_model_speed_config_valid(&c)); /* m_s_per_step underflows */
    c = motor_model_speed_config_default(); c.supply_v = 2.55e27f; c.drum_radius_m = 1e10f; c.back_emf_v_s_per_rad = 1e-3f;
    c.gear_ratio = 1.0f; c.resistance_ohm = 1e-20f;
    TEST_ASSERT_FALSE(motor_model_speed_config_valid(&c)); /* m_s_per_step finite, its inverse underflows */
    memset(&s, 0x5A, sizeof s);
    before = s;
    c = motor_model_speed_config_default(); c.gear_ratio = 0.0f;
    TEST_ASSERT_FALSE(motor_model_speed_init_f32(&s, &c));
    TEST_ASSERT_EQUAL_MEMORY(&before, &s, sizeof s);
    TEST_ASSERT_FALSE(motor_model_speed_init_f32(&s, NULL));
    TEST_ASSERT_EQUAL_MEMORY(&before, &s, sizeof s);
    c = motor_model_speed_config_default();
    TEST_ASSERT_FALSE(motor_model_speed_init_f32(NULL, &c));
}

/* Guards: an init that leaves a field to whatever memory held (speed and length). */
static void test_speed_and_length_init_define_every_byte(void)
{
    const motor_model_speed_config_t c = motor_model_speed_config_default();
    ASSERT_INIT_DEFINES_EVERY_BYTE(motor_model_speed_f32_t, TEST_ASSERT_TRUE(motor_model_speed_init_f32(x, &c)));
    ASSERT_INIT_DEFINES_EVERY_BYTE(motor_model_length_t, motor_model_length_init(x));
}

/* Guards: the length sum not being exact: whole micrometres carried into the integer, the
 * fraction kept with its sign, negative steps, and the metre reading. */
static void test_length_sum_exact(void)
{
    motor_model_length_t l;
    motor_model_length_init(&l);
    TEST_ASSERT_EQUAL_INT32(0, l.whole_um);
    TEST_ASSERT_EQUAL_FLOAT(0.0f, motor_model_length_m(&l));
    motor_model_length_add(&l, 0.75f);
    TEST_ASSERT_EQUAL_INT32(0, l.whole_um);
    TEST_ASSERT_EQUAL_FLOAT(0.75f, l.frac_um);
    motor_model_length_add(&l, 0.5f);                    /* 1.25: one whole micrometre carried */
    TEST_ASSERT_EQUAL_INT32(1, l.whole_um);
    TEST_ASSERT_EQUAL_FLOAT(0.25f, l.frac_um);
    motor_model_length_add(&l, 1000.0f);
    TEST_ASSERT_EQUAL_INT32(1001, l.whole_um);
    TEST_ASSERT_FLOAT_WITHIN(1e-9f, 1001.25e-6f, motor_model_length_m(&l));
    motor_model_length_add(&l, -1001.5f);                /* -0.25: the rest keeps the sign */
    TEST_ASSERT_EQUAL_INT32(0, l.whole_um);
    TEST_ASSERT_EQUAL_FLOAT(-0.25f, l.frac_um);
    motor_model_length_add(&l, -2.0f);
    TEST_ASSERT_EQUAL_INT32(-2, l.whole_um);
    TEST_ASSERT_EQUAL_FLOAT(-0.25f, l.frac_um);
    TEST_ASSERT_FLOAT_WITHIN(1e-12f, -2.25e-6f, motor_model_length_m(&l));
    motor_model_length_add(&l, 0.0f);
    TEST_ASSERT_EQUAL_INT32(-2, l.whole_um);
    TEST_ASSERT_EQUAL_FLOAT(-0.25f, l.frac_um);
}

/* Guards: precision over a long run: 10^6 steps of 7.3 um (7.3 m, ~2.8 h at 100 Hz of 0.73 mm/s)
 * sum to within 2 um of the exact total, where a float sum is ~0.1 m off; and a run out and back
 * (10^6 steps each way) returns to 0 within 2 um. */
static void test_length_long_run_precision(void)
{
    motor_model_length_t l;
    float naive = 0.0f;
    const float step = 7.3f;
    double exact = 0.0;
    long i;
    motor_model_length_init(&l);
    for (i = 0; i < 1000000L; i++) {
        motor_model_length_add(&l, step);
        naive += step * 1e-6f;
        exact += (double)step;
    }
    TEST_ASSERT_FLOAT_WITHIN(2e-6f, (float)(exact * 1e-6), motor_model_length_m(&l));
    TEST_ASSERT_TRUE(fabs((double)naive - exact * 1e-6) > 1e-3); /* what the split protects against */
    TEST_ASSERT_TRUE(fabsf(l.frac_um) < 1.0f);
    for (i = 0; i < 1000000L; i++) motor_model_length_add(&l, -step);
    TEST_ASSERT_FLOAT_WITHIN(2e-6f, 0.0f, motor_model_length_m(&l));
    TEST_ASSERT_TRUE(l.whole_um >= -2 && l.whole_um <= 2);
}

/* Guards: duty steps not rounded half up, or escaping 0..duty_max (the pay-out drive's duty). */
static void test_duty_steps_rounding_and_limits(void)
{
    motor_model_config_t c = motor_model_config_default();
    TEST_ASSERT_EQUAL_UINT8(0u, motor_model_duty_steps(&c, 0.0f));
    TEST_ASSERT_EQUAL_UINT8(0u, motor_model_duty_steps(&c, -1.0f));
    TEST_ASSERT_EQUAL_UINT8(0u, motor_model_duty_steps(&c, NAN));
    TEST_ASSERT_EQUAL_UINT8(0u, motor_model_duty_steps(&c, 0.49f));
    TEST_ASSERT_EQUAL_UINT8(1u, motor_model_duty_steps(&c, 0.5f));
    TEST_ASSERT_EQUAL_UINT8(1u, motor_model_duty_steps(&c, 1.49f));
    TEST_ASSERT_EQUAL_UINT8(253u, motor_model_duty_steps(&c, 253.49f));
    TEST_ASSERT_EQUAL_UINT8(254u, motor_model_duty_steps(&c, 253.5f));
    TEST_ASSERT_EQUAL_UINT8(254u, motor_model_duty_steps(&c, 1e9f));
    TEST_ASSERT_EQUAL_UINT8(254u, motor_model_duty_steps(&c, INFINITY));
    c.duty_max = 10u;
    TEST_ASSERT_EQUAL_UINT8(9u, motor_model_duty_steps(&c, 9.49f));
    TEST_ASSERT_EQUAL_UINT8(10u, motor_model_duty_steps(&c, 9.5f));
    TEST_ASSERT_EQUAL_UINT8(10u, motor_model_duty_steps(&c, 100.0f));
}

/* Guards: the whole micrometres overflowing into undefined behaviour past +-2147 m: they wrap
 * (defined), both ways, and the fraction is unaffected. */
static void test_length_wraps_defined(void)
{
    motor_model_length_t l;
    motor_model_length_init(&l);
    l.whole_um = INT32_MAX;
    motor_model_length_add(&l, 1.5f);
    TEST_ASSERT_EQUAL_INT32(INT32_MIN, l.whole_um);
    TEST_ASSERT_EQUAL_FLOAT(0.5f, l.frac_um);
    motor_model_length_add(&l, -1.5f);
    TEST_ASSERT_EQUAL_INT32(INT32_MAX, l.whole_um);
    TEST_ASSERT_EQUAL_FLOAT(0.0f, l.frac_um);
}

/* Guards: the positive-normal rule of the speed fields at its exact edges: FLT_MIN and FLT_MAX
 * themselves accepted, a denormal field refused even where the other fields keep every
 * coefficient normal (a field check left to the coefficients alone would pass it). */
static void test_speed_fields_normal_at_their_edges(void)
{
    const float denormal = 1e-39f;
    motor_model_speed_config_t c;
    /* R tiny with Ke tiny: m_s_per_a = R x 8.3e15 stays normal */
    c = motor_model_speed_config_default(); c.back_emf_v_s_per_rad = 1e-20f;
    c.resistance_ohm = FLT_MIN;  TEST_ASSERT_TRUE(motor_model_speed_config_valid(&c));
    c.resistance_ohm = denormal; TEST_ASSERT_FALSE(motor_model_speed_config_valid(&c));
    /* drum radius tiny with Ke tiny */
    c = motor_model_speed_config_default(); c.back_emf_v_s_per_rad = 1e-20f;
    c.drum_radius_m = FLT_MIN;  TEST_ASSERT_TRUE(motor_model_speed_config_valid(&c));
    c.drum_radius_m = denormal; TEST_ASSERT_FALSE(motor_model_speed_config_valid(&c));
    /* Ke tiny alone: line per V s ~1e34 */
    c = motor_model_speed_config_default();
    c.back_emf_v_s_per_rad = FLT_MIN;  TEST_ASSERT_TRUE(motor_model_speed_config_valid(&c));
    c.back_emf_v_s_per_rad = denormal; TEST_ASSERT_FALSE(motor_model_speed_config_valid(&c));
    /* supply tiny with a tiny gear ratio */
    c = motor_model_speed_config_default(); c.gear_ratio = 1e-10f;
    c.supply_v = FLT_MIN;  TEST_ASSERT_TRUE(motor_model_speed_config_valid(&c));
    c.supply_v = denormal; TEST_ASSERT_FALSE(motor_model_speed_config_valid(&c));
    /* gear ratio tiny with a tiny drum */
    c = motor_model_speed_config_default(); c.drum_radius_m = 1e-20f;
    c.gear_ratio = FLT_MIN;  TEST_ASSERT_TRUE(motor_model_speed_config_valid(&c));
    c.gear_ratio = denormal; TEST_ASSERT_FALSE(motor_model_speed_config_valid(&c));
    /* FLT_MAX itself: gear ratio at FLT_MAX with a huge drum keeps the coefficients normal */
    c = motor_model_speed_config_default(); c.drum_radius_m = 1e30f;
    c.gear_ratio = FLT_MAX;  TEST_ASSERT_TRUE(motor_model_speed_config_valid(&c));
    c.gear_ratio = INFINITY; TEST_ASSERT_FALSE(motor_model_speed_config_valid(&c));
}

/* Guards: the winch rules of motor_model_config_valid at small but valid figures (a rule
 * tightened to > 0.1 or > 1 would refuse them) and a negative K_tau (a rule relaxed to != 0
 * would pass it: the current budget stall + F / k_tau then looks fine). */
static void test_config_valid_small_figures(void)
{
    motor_model_config_t c;
    c = motor_model_config_default(); c.k_tau_n_per_a = -77.0f;
    TEST_ASSERT_FALSE(motor_model_config_valid(&c));
    c.k_tau_n_per_a = -0.5f;                                          /* just below 0, too */
    TEST_ASSERT_FALSE(motor_model_config_valid(&c));
    c = motor_model_config_default(); c.k_tau_n_per_a = 0.05f; c.max_force_n = 1.0f; /* 2 + 20 A */
    TEST_ASSERT_TRUE(motor_model_config_valid(&c));
    c = motor_model_config_default(); c.k_pwm_a_per_step = 0.05f;
    TEST_ASSERT_TRUE(motor_model_config_valid(&c));
    c = motor_model_config_default(); c.stall_current_a = 0.0f; c.max_force_n = 1.0f; c.max_current_a = 0.05f;
    TEST_ASSERT_TRUE(motor_model_config_valid(&c));                  /* 1 / 77 = 0.013 A of budget */
    c = motor_model_config_default(); c.max_force_n = 0.05f;
    TEST_ASSERT_TRUE(motor_model_config_valid(&c));
}

/* Guards: a small negative set-point (above -1 N) taken for a tension target. */
static void test_small_negative_is_payout(void)
{
    load();
    TEST_ASSERT_EQUAL_INT(MOTOR_MODE_PAYOUT, motor_model_target(&cfg, -0.5f).mode);
    TEST_ASSERT_EQUAL_INT8(MOTOR_DIR_PAY_OUT, motor_model_target(&cfg, -0.5f).dir);
    TEST_ASSERT_EQUAL_INT(MOTOR_MODE_PAYOUT, motor_model_target(&cfg, -1e-6f).mode);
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
    RUN_TEST(test_config_refuses_k_tau_minus_zero_and_max_current_zero);
    RUN_TEST(test_limits_at_their_edges);
    RUN_TEST(test_speed_defaults_match_rig);
    RUN_TEST(test_speed_coefficients);
    RUN_TEST(test_speed_estimate_both_directions);
    RUN_TEST(test_speed_undriven_stands_or_coasts);
    RUN_TEST(test_speed_driven_may_run_against_its_drive);
    RUN_TEST(test_speed_duty_is_the_inverse);
    RUN_TEST(test_speed_config_rules_at_their_edges);
    RUN_TEST(test_speed_and_length_init_define_every_byte);
    RUN_TEST(test_length_sum_exact);
    RUN_TEST(test_length_long_run_precision);
    RUN_TEST(test_duty_steps_rounding_and_limits);
    RUN_TEST(test_length_wraps_defined);
    RUN_TEST(test_speed_fields_normal_at_their_edges);
    RUN_TEST(test_config_valid_small_figures);
    RUN_TEST(test_small_negative_is_payout);
    UNITY_END();
    return 0;
}
