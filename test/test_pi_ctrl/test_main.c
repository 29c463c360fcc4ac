/* Unit tests of lib/pi_ctrl: the discrete PI current controller. */
#include <math.h>
#include "pi_ctrl.h"
#include <string.h>
#include "unity.h"
#include "../helpers/init_check.h"

void setUp(void) {}
void tearDown(void) {}

static pi_ctrl_f32_t make(float out_min, float out_max)
{
    pi_ctrl_f32_t pi;
    pi_ctrl_config_f32_t c = pi_ctrl_config_default_f32();
    c.out_min = out_min;
    c.out_max = out_max;
    TEST_ASSERT_TRUE(pi_ctrl_init_f32(&pi, &c));
    return pi;
}

/* Guards: defaults drifting from the report's tuned controller (Kp 0.0065,
 * Ki 1.3072 at 100 Hz, integral clamp +-100). */
static void test_default_config_is_the_reports(void)
{
    pi_ctrl_config_f32_t c = pi_ctrl_config_default_f32();
    TEST_ASSERT_EQUAL_FLOAT(0.0065f, c.kp);
    TEST_ASSERT_EQUAL_FLOAT(1.3072f, c.ki);
    TEST_ASSERT_EQUAL_FLOAT(0.01f, c.ts_s);
    TEST_ASSERT_EQUAL_FLOAT(-100.0f, c.integral_min);
    TEST_ASSERT_EQUAL_FLOAT(100.0f, c.integral_max);
    TEST_ASSERT_TRUE(pi_ctrl_config_valid_f32(&c));
}

/* Guards: an invalid configuration being accepted, or a rejected one
 * overwriting a working controller. */
static void test_init_rejects_bad_config_and_keeps_state(void)
{
    pi_ctrl_f32_t pi = make(-100.0f, 100.0f);
    pi_ctrl_config_f32_t bad;
    (void)pi_ctrl_step_f32(&pi, 10.0f, 0.0f);
    float integral = pi.integral;
    bad = pi_ctrl_config_default_f32(); bad.kp = NAN;
    TEST_ASSERT_FALSE(pi_ctrl_init_f32(&pi, &bad));
    bad = pi_ctrl_config_default_f32(); bad.ts_s = 0.0f;
    TEST_ASSERT_FALSE(pi_ctrl_init_f32(&pi, &bad));
    bad = pi_ctrl_config_default_f32(); bad.ki = -1.0f;
    TEST_ASSERT_FALSE(pi_ctrl_init_f32(&pi, &bad));
    bad = pi_ctrl_config_default_f32(); bad.out_min = bad.out_max;
    TEST_ASSERT_FALSE(pi_ctrl_init_f32(&pi, &bad));
    bad = pi_ctrl_config_default_f32(); bad.integral_min = 1.0f;
    TEST_ASSERT_FALSE(pi_ctrl_init_f32(&pi, &bad));
    bad = pi_ctrl_config_default_f32(); bad.integral_max = INFINITY;
    TEST_ASSERT_FALSE(pi_ctrl_init_f32(&pi, &bad));
    TEST_ASSERT_FALSE(pi_ctrl_init_f32(&pi, NULL));
    TEST_ASSERT_FALSE(pi_ctrl_init_f32(NULL, &bad));
    bad = pi_ctrl_config_default_f32();
    TEST_ASSERT_FALSE(pi_ctrl_init_f32(NULL, &bad)); /* a NULL controller with a valid config */
    TEST_ASSERT_EQUAL_FLOAT(integral, pi.integral);
    TEST_ASSERT_EQUAL_FLOAT(0.0065f, pi.cfg.kp);
}

/* Guards: a wrong discrete form (e.g. Ki used per step instead of per
 * second, or P term missing). u = kp e + ki ts e on the first step. */
static void test_first_step_value(void)
{
    pi_ctrl_f32_t pi = make(-100.0f, 100.0f);
    float u = pi_ctrl_step_f32(&pi, 10.0f, 2.0f); /* e = 8 */
    TEST_ASSERT_FLOAT_WITHIN(1e-6f, 0.0065f * 8.0f + 1.3072f * 0.01f * 8.0f, u);
    u = pi_ctrl_step_f32(&pi, 10.0f, 2.0f);
    TEST_ASSERT_FLOAT_WITHIN(1e-6f, 0.0065f * 8.0f + 2.0f * 1.3072f * 0.01f * 8.0f, u);
}

/* Guards: the integral escaping its +-100 clamp under a lasting error. */
static void test_integral_clamped(void)
{
    pi_ctrl_f32_t pi = make(-1000.0f, 1000.0f);
    int i;
    for (i = 0; i < 100000; i++) (void)pi_ctrl_step_f32(&pi, 1000.0f, 0.0f);
    TEST_ASSERT_EQUAL_FLOAT(100.0f, pi.integral);
    for (i = 0; i < 100000; i++) (void)pi_ctrl_step_f32(&pi, -1000.0f, 0.0f);
    TEST_ASSERT_EQUAL_FLOAT(-100.0f, pi.integral);
}

/* Guards: an output beyond the limits reaching the actuator. */
static void test_output_limited(void)
{
    pi_ctrl_f32_t pi = make(0.0f, 5.0f);
    int i;
    for (i = 0; i < 1000; i++) TEST_ASSERT_LESS_OR_EQUAL(5, (int)ceilf(pi_ctrl_step_f32(&pi, 1e4f, 0.0f)));
    TEST_ASSERT_EQUAL_FLOAT(5.0f, pi.out);
    for (i = 0; i < 1000; i++) (void)pi_ctrl_step_f32(&pi, -1e4f, 0.0f);
    TEST_ASSERT_EQUAL_FLOAT(0.0f, pi.out);
}

/* Guards: windup while saturated. After a long saturation the output must
 * leave the limit on the first step the error reverses; with the clamp
 * alone the integral would sit at 100 and the output would stay at 5 for
 * hundreds of steps. */
static void test_anti_windup_leaves_saturation_at_once(void)
{
    pi_ctrl_f32_t pi = make(0.0f, 5.0f);
    int i;
    for (i = 0; i < 5000; i++) (void)pi_ctrl_step_f32(&pi, 100.0f, 0.0f);
    TEST_ASSERT_LESS_OR_EQUAL(6, (int)pi.integral);
    TEST_ASSERT_LESS_THAN_FLOAT(5.0f, pi_ctrl_step_f32(&pi, 0.0f, 1.0f));
}

/* Guards: reset leaving integral or output behind (a warm "cold start"). */
static void test_reset_zeroes(void)
{
    pi_ctrl_f32_t pi = make(-100.0f, 100.0f);
    (void)pi_ctrl_step_f32(&pi, 50.0f, 0.0f);
    pi_ctrl_hold_integral_f32(&pi, true);
    pi_ctrl_reset_f32(&pi);
    TEST_ASSERT_EQUAL_FLOAT(0.0f, pi.integral);
    TEST_ASSERT_EQUAL_FLOAT(0.0f, pi.out);
    TEST_ASSERT_FALSE(pi.hold_integral);
    TEST_ASSERT_FLOAT_WITHIN(1e-6f, (0.0065f + 0.013072f) * 1.0f, pi_ctrl_step_f32(&pi, 1.0f, 0.0f));
}

/* Guards: a jump at restart. The first step after restart(u0, e0) with the
 * same error must return exactly u0, held integral or not. */
static void test_restart_is_bumpless(void)
{
    pi_ctrl_f32_t pi = make(0.0f, 66.0f);
    pi_ctrl_restart_f32(&pi, 8.49f, 8.49f);
    TEST_ASSERT_FLOAT_WITHIN(1e-5f, 8.49f, pi_ctrl_step_f32(&pi, 8.49f, 0.0f));
    pi_ctrl_hold_integral_f32(&pi, true);
    pi_ctrl_restart_f32(&pi, 20.0f, -3.0f);
    TEST_ASSERT_FLOAT_WITHIN(1e-5f, 20.0f, pi_ctrl_step_f32(&pi, 0.0f, 3.0f));
    TEST_ASSERT_FLOAT_WITHIN(1e-5f, 20.0f, pi_ctrl_step_f32(&pi, 0.0f, 3.0f)); /* held: no drift */
}

/* Guards: restart to a value outside the limits, or with NaN, corrupting state. */
static void test_restart_limits_and_bad_input(void)
{
    pi_ctrl_f32_t pi = make(0.0f, 10.0f);
    pi_ctrl_restart_f32(&pi, 50.0f, 0.0f);
    TEST_ASSERT_EQUAL_FLOAT(10.0f, pi.out);
    TEST_ASSERT_EQUAL_FLOAT(10.0f, pi.integral);
    pi_ctrl_restart_f32(&pi, NAN, 0.0f);
    pi_ctrl_restart_f32(&pi, 1.0f, INFINITY);
    TEST_ASSERT_EQUAL_FLOAT(10.0f, pi.integral);
}

/* Guards: a NaN measurement (broken sensor path) entering the integral and
 * poisoning every later output. */
static void test_non_finite_input_changes_nothing(void)
{
    pi_ctrl_f32_t pi = make(-100.0f, 100.0f);
    float u = pi_ctrl_step_f32(&pi, 5.0f, 1.0f), integral = pi.integral;
    TEST_ASSERT_EQUAL_FLOAT(u, pi_ctrl_step_f32(&pi, 5.0f, NAN));
    TEST_ASSERT_EQUAL_FLOAT(u, pi_ctrl_step_f32(&pi, INFINITY, 1.0f));
    TEST_ASSERT_EQUAL_FLOAT(integral, pi.integral);
    TEST_ASSERT_FLOAT_IS_NOT_NAN(pi_ctrl_step_f32(&pi, 5.0f, 1.0f));
}

/* Guards: hold_integral not holding (integral creeping) or not releasing. */
static void test_hold_integral(void)
{
    pi_ctrl_f32_t pi = make(-100.0f, 100.0f);
    int i;
    pi_ctrl_hold_integral_f32(&pi, true);
    for (i = 0; i < 100; i++) TEST_ASSERT_FLOAT_WITHIN(1e-6f, 0.0065f * 4.0f, pi_ctrl_step_f32(&pi, 4.0f, 0.0f));
    TEST_ASSERT_EQUAL_FLOAT(0.0f, pi.integral);
    pi_ctrl_hold_integral_f32(&pi, false);
    (void)pi_ctrl_step_f32(&pi, 4.0f, 0.0f);
    TEST_ASSERT_FLOAT_WITHIN(1e-6f, 1.3072f * 0.01f * 4.0f, pi.integral);
}

/* Step response of the default PI against a first-order current model of
 * winch and H-bridge (I' = (k_pwm * duty - I) / tau, tau 50 ms, duty =
 * round(u / 0.2606) limited to 254), for 500 N (8.49 A) from a cold start.
 * Invariant: settles within 2 % of the target within 5 s and overshoots by
 * at most 2 % (measured: 0.9 %), also with the plant's k_pwm 30 % off.
 * Guards: a sign error, a wrong discrete form or gains that ring. */
static void test_step_response_first_order_motor(void)
{
    const float ratios[3] = {1.0f, 1.3f, 0.7f};
    int r;
    for (r = 0; r < 3; r++) {
        pi_ctrl_f32_t pi = make(0.0f, 254.0f * 0.2606f);
        const float target = 2.0f + 500.0f / 77.0f, alpha = 1.0f - expf(-0.01f / 0.05f);
        float i_a = 0.0f, peak = 0.0f;
        int k, last_out = -1;
        for (k = 0; k < 1000; k++) {
            float u = pi_ctrl_step_f32(&pi, target, i_a);
            float duty = floorf(u / 0.2606f + 0.5f);
            if (duty > 254.0f) duty = 254.0f;
            i_a += (duty * 0.2606f * ratios[r] - i_a) * alpha;
            if (i_a > peak) peak = i_a;
            if (fabsf(i_a - target) > 0.02f * target) last_out = k;
        }
        TEST_ASSERT_LESS_OR_EQUAL(500, last_out);
        TEST_ASSERT_LESS_OR_EQUAL_MESSAGE(0, (int)(1000.0f * (peak - 1.02f * target)), "overshoot above 2 %");
    }
}

/* Guards: the integral ceiling setter (mc_core moves it every tick). A new
 * limit must bind from the next advancing step on (a step below the old clamp
 * stopping at the new one), a raised one must let the integral grow again, a
 * held step must keep the integral as it is, and a NaN, infinite or negative
 * limit must be refused without touching the controller. */
static void test_set_integral_max(void)
{
    pi_ctrl_f32_t pi = make(-1000.0f, 1000.0f); /* the output never saturates: only the clamp binds */
    pi_ctrl_f32_t before;
    int k;
    for (k = 0; k < 1000; k++) (void)pi_ctrl_step_f32(&pi, 10.0f, 0.0f); /* wound up to the +100 clamp */
    TEST_ASSERT_EQUAL_FLOAT(100.0f, pi.integral);
    TEST_ASSERT_TRUE(pi_ctrl_set_integral_max_f32(&pi, 20.0f));
    TEST_ASSERT_EQUAL_FLOAT(100.0f, pi.integral);          /* not touched until a step */
    pi_ctrl_hold_integral_f32(&pi, true);
    (void)pi_ctrl_step_f32(&pi, 10.0f, 0.0f);
    TEST_ASSERT_EQUAL_FLOAT(100.0f, pi.integral);          /* a held step keeps it */
    pi_ctrl_hold_integral_f32(&pi, false);
    TEST_ASSERT_FLOAT_WITHIN(1e-5f, 20.0f + 0.0065f * 10.0f, pi_ctrl_step_f32(&pi, 10.0f, 0.0f));
    TEST_ASSERT_EQUAL_FLOAT(20.0f, pi.integral);           /* clamped to the new limit */
    TEST_ASSERT_TRUE(pi_ctrl_set_integral_max_f32(&pi, 30.0f));
    (void)pi_ctrl_step_f32(&pi, 10.0f, 0.0f);
    TEST_ASSERT_FLOAT_WITHIN(1e-5f, 20.0f + 1.3072f * 0.01f * 10.0f, pi.integral); /* grows again */
    TEST_ASSERT_TRUE(pi_ctrl_set_integral_max_f32(&pi, 0.0f)); /* the edge: still valid */
    TEST_ASSERT_TRUE(pi_ctrl_set_integral_max_f32(&pi, 30.0f));
    before = pi;
    TEST_ASSERT_FALSE(pi_ctrl_set_integral_max_f32(&pi, NAN));
    TEST_ASSERT_FALSE(pi_ctrl_set_integral_max_f32(&pi, INFINITY));
    TEST_ASSERT_FALSE(pi_ctrl_set_integral_max_f32(&pi, -1.0f));
    TEST_ASSERT_EQUAL_FLOAT(before.cfg.integral_max, pi.cfg.integral_max);
    TEST_ASSERT_EQUAL_FLOAT(before.integral, pi.integral);
    TEST_ASSERT_EQUAL_FLOAT(before.out, pi.out);
    TEST_ASSERT_TRUE(pi_ctrl_config_valid_f32(&pi.cfg));
}

/* Guards: each validity rule at its exact edge: kp, ki, integral_min and
 * integral_max may be 0 (inclusive), out_min must be strictly below out_max,
 * ts_s strictly positive; every field must be finite on its own; the
 * default output limits are +-100. */
static void test_config_rules_at_their_edges(void)
{
    pi_ctrl_config_f32_t c;
    float *fields[7];
    unsigned i;
    c = pi_ctrl_config_default_f32();
    TEST_ASSERT_EQUAL_FLOAT(-100.0f, c.out_min);
    TEST_ASSERT_EQUAL_FLOAT(100.0f, c.out_max);
    c.kp = 0.0f; c.ki = 0.0f; c.integral_min = 0.0f; c.integral_max = 0.0f;
    TEST_ASSERT_TRUE(pi_ctrl_config_valid_f32(&c));
    c.out_min = nextafterf(c.out_max, -INFINITY);
    TEST_ASSERT_TRUE(pi_ctrl_config_valid_f32(&c));
    c.ts_s = 1e-30f;
    TEST_ASSERT_TRUE(pi_ctrl_config_valid_f32(&c));
    c = pi_ctrl_config_default_f32(); c.kp = -1e-30f;
    TEST_ASSERT_FALSE(pi_ctrl_config_valid_f32(&c));
    c = pi_ctrl_config_default_f32(); c.ki = -1e-30f;
    TEST_ASSERT_FALSE(pi_ctrl_config_valid_f32(&c));
    c = pi_ctrl_config_default_f32(); c.ts_s = -1e-30f;
    TEST_ASSERT_FALSE(pi_ctrl_config_valid_f32(&c));
    c = pi_ctrl_config_default_f32(); c.integral_min = 1e-30f;
    TEST_ASSERT_FALSE(pi_ctrl_config_valid_f32(&c));
    c = pi_ctrl_config_default_f32(); c.integral_max = -1e-30f;
    TEST_ASSERT_FALSE(pi_ctrl_config_valid_f32(&c));
    c = pi_ctrl_config_default_f32(); c.out_min = nextafterf(c.out_max, INFINITY);
    TEST_ASSERT_FALSE(pi_ctrl_config_valid_f32(&c));
    TEST_ASSERT_FALSE(pi_ctrl_config_valid_f32(NULL));
    for (i = 0; i < 7u; i++) {
        const float bad[3] = {NAN, INFINITY, -INFINITY}; /* each one: -inf passes "<= 0", +inf ">= 0" */
        for (unsigned k = 0; k < 3u; k++) {
            c = pi_ctrl_config_default_f32();
            fields[0] = &c.kp; fields[1] = &c.ki; fields[2] = &c.ts_s; fields[3] = &c.integral_min;
            fields[4] = &c.integral_max; fields[5] = &c.out_min; fields[6] = &c.out_max;
            *fields[i] = bad[k];
            TEST_ASSERT_FALSE_MESSAGE(pi_ctrl_config_valid_f32(&c), "a non-finite field was accepted");
        }
    }
}

/* Guards: the clamp at and beyond both limits. */
static void test_clamp_edges(void)
{
    TEST_ASSERT_EQUAL_FLOAT(-2.0f, pi_ctrl_clamp_f32(-2.0f, -2.0f, 3.0f));
    TEST_ASSERT_EQUAL_FLOAT(3.0f, pi_ctrl_clamp_f32(3.0f, -2.0f, 3.0f));
    TEST_ASSERT_EQUAL_FLOAT(-2.0f, pi_ctrl_clamp_f32(-2.5f, -2.0f, 3.0f));
    TEST_ASSERT_EQUAL_FLOAT(3.0f, pi_ctrl_clamp_f32(3.5f, -2.0f, 3.0f));
    TEST_ASSERT_EQUAL_FLOAT(0.5f, pi_ctrl_clamp_f32(0.5f, -2.0f, 3.0f));
}

/* Guards: conditional integration at its edge. With kp 0 and ki*ts = 1
 * (exact in float) the output walks 1, 2, 3 under e = +1 towards out_max = 3:
 * reaching the limit exactly is not saturation (the integral still advances
 * to 3); only a step that would pass it holds the integral. The same on the
 * lower side with e = -1 towards out_min = -3; integral limits +-10. */
static void test_conditional_integration_edges(void)
{
    pi_ctrl_f32_t pi;
    pi_ctrl_config_f32_t c = pi_ctrl_config_default_f32();
    int i;
    c.kp = 0.0f; c.ki = 2.0f; c.ts_s = 0.5f;
    c.integral_min = -10.0f; c.integral_max = 10.0f; c.out_min = -3.0f; c.out_max = 3.0f;
    TEST_ASSERT_TRUE(pi_ctrl_init_f32(&pi, &c));
    for (i = 1; i <= 3; i++) TEST_ASSERT_EQUAL_FLOAT((float)i, pi_ctrl_step_f32(&pi, 1.0f, 0.0f));
    TEST_ASSERT_EQUAL_FLOAT(3.0f, pi.integral);
    TEST_ASSERT_EQUAL_FLOAT(3.0f, pi_ctrl_step_f32(&pi, 1.0f, 0.0f));
    TEST_ASSERT_EQUAL_FLOAT(3.0f, pi.integral);                  /* held: not 4 */
    TEST_ASSERT_EQUAL_FLOAT(2.0f, pi_ctrl_step_f32(&pi, 0.0f, 1.0f)); /* leaves the limit at once */
    pi_ctrl_reset_f32(&pi);
    for (i = 1; i <= 3; i++) TEST_ASSERT_EQUAL_FLOAT(-(float)i, pi_ctrl_step_f32(&pi, 0.0f, 1.0f));
    TEST_ASSERT_EQUAL_FLOAT(-3.0f, pi.integral);
    TEST_ASSERT_EQUAL_FLOAT(-3.0f, pi_ctrl_step_f32(&pi, 0.0f, 1.0f));
    TEST_ASSERT_EQUAL_FLOAT(-3.0f, pi.integral);
    TEST_ASSERT_EQUAL_FLOAT(-2.0f, pi_ctrl_step_f32(&pi, 1.0f, 0.0f));
    /* the integral clamp alone: out limits wide, integral limits +-10 */
    c.out_min = -100.0f; c.out_max = 100.0f;
    TEST_ASSERT_TRUE(pi_ctrl_init_f32(&pi, &c));
    for (i = 0; i < 12; i++) (void)pi_ctrl_step_f32(&pi, 1.0f, 0.0f);
    TEST_ASSERT_EQUAL_FLOAT(10.0f, pi.integral);
    TEST_ASSERT_EQUAL_FLOAT(10.0f, pi.out);
    for (i = 0; i < 25; i++) (void)pi_ctrl_step_f32(&pi, 0.0f, 1.0f);
    TEST_ASSERT_EQUAL_FLOAT(-10.0f, pi.integral);
}

/* Guards: a held restart pre-subtracting the integral step it will not take
 * (and an unheld one not pre-subtracting it), and the restart's integral
 * escaping the integral limits. kp 0.5, ki*ts 1. */
static void test_restart_terms(void)
{
    pi_ctrl_f32_t pi;
    pi_ctrl_config_f32_t c = pi_ctrl_config_default_f32();
    c.kp = 0.5f; c.ki = 2.0f; c.ts_s = 0.5f;
    c.integral_min = -4.0f; c.integral_max = 4.0f; c.out_min = -50.0f; c.out_max = 50.0f;
    TEST_ASSERT_TRUE(pi_ctrl_init_f32(&pi, &c));
    pi_ctrl_restart_f32(&pi, 3.0f, 2.0f);
    TEST_ASSERT_EQUAL_FLOAT(3.0f - 1.0f - 2.0f, pi.integral);  /* u - kp e - ki ts e */
    TEST_ASSERT_EQUAL_FLOAT(3.0f, pi.out);
    pi_ctrl_hold_integral_f32(&pi, true);
    pi_ctrl_restart_f32(&pi, 3.0f, 2.0f);
    TEST_ASSERT_EQUAL_FLOAT(3.0f - 1.0f, pi.integral);         /* held: u - kp e */
    TEST_ASSERT_EQUAL_FLOAT(3.0f, pi_ctrl_step_f32(&pi, 2.0f, 0.0f));
    pi_ctrl_restart_f32(&pi, 20.0f, 0.0f);
    TEST_ASSERT_EQUAL_FLOAT(4.0f, pi.integral);                /* clamped to integral_max */
    TEST_ASSERT_EQUAL_FLOAT(20.0f, pi.out);
    pi_ctrl_restart_f32(&pi, -20.0f, 0.0f);
    TEST_ASSERT_EQUAL_FLOAT(-4.0f, pi.integral);
    pi_ctrl_restart_f32(&pi, -70.0f, 0.0f);
    TEST_ASSERT_EQUAL_FLOAT(-50.0f, pi.out);                   /* clamped to out_min */
}

/* Guards: an init leaving a field (or padding) to whatever memory held. */
static void test_init_sets_every_field(void)
{
    pi_ctrl_config_f32_t cfg = pi_ctrl_config_default_f32();
    ASSERT_INIT_DEFINES_EVERY_BYTE(pi_ctrl_f32_t, TEST_ASSERT_TRUE(pi_ctrl_init_f32(x, &cfg)));
}

/* Invariant (conditional integration): while the output is saturated, an error of the sign that leads
 * out of the limit, however small, advances the integral at once (only an error pushing further into
 * the limit holds it, however small too), at both limits. */
static void test_small_error_out_of_saturation_integrates(void)
{
    pi_ctrl_f32_t pi = make(-1.0f, 1.0f);
    const float step = pi.cfg.ki * pi.cfg.ts_s * 0.5f;
    pi.integral = 50.0f;                                  /* far above out_max: saturated high */
    TEST_ASSERT_EQUAL_FLOAT(1.0f, pi_ctrl_step_f32(&pi, 0.0f, 0.5f)); /* e = -0.5 */
    TEST_ASSERT_EQUAL_FLOAT(50.0f - step, pi.integral);
    pi.integral = -50.0f;                                 /* saturated low */
    TEST_ASSERT_EQUAL_FLOAT(-1.0f, pi_ctrl_step_f32(&pi, 0.5f, 0.0f)); /* e = +0.5 */
    TEST_ASSERT_EQUAL_FLOAT(-50.0f + step, pi.integral);
    pi.integral = -50.0f;
    (void)pi_ctrl_step_f32(&pi, 0.05f, 0.0f);             /* e = +0.05: still integrates */
    TEST_ASSERT_EQUAL_FLOAT(-50.0f + step / 10.0f, pi.integral);
    pi.integral = 50.0f;
    (void)pi_ctrl_step_f32(&pi, 0.05f, 0.0f);             /* e = +0.05 further into the high limit: held */
    TEST_ASSERT_EQUAL_FLOAT(50.0f, pi.integral);
    pi.integral = -50.0f;
    (void)pi_ctrl_step_f32(&pi, 0.0f, 0.05f);             /* e = -0.05 further into the low limit: held */
    TEST_ASSERT_EQUAL_FLOAT(-50.0f, pi.integral);
}

/* Invariant (conditional integration at e == 0): a zero error pushes neither further into nor out of a
 * saturated output, so the step advances the integral (by 0): the integral is brought inside its
 * current limits, never held outside them. It is outside them after pi_ctrl_set_integral_max_f32
 * lowered the ceiling below it (mc_core does so every tick). Upper side: out +-10 saturated high by an
 * integral of 60.5 (restart(10, -50): 10 + kp*50 + ki*ts*50), the ceiling lowered to 30; lower side:
 * out 5..10 saturated low by an integral of 4 (restart(5, 1): 5 - kp*1), the ceiling lowered to 2. */
static void test_zero_error_clamps_an_integral_outside_a_lowered_limit(void)
{
    pi_ctrl_f32_t pi;
    pi_ctrl_config_f32_t c = pi_ctrl_config_default_f32();
    c.kp = 1.0f; c.ki = 1.0f; c.ts_s = 0.01f;
    c.integral_min = -200.0f; c.integral_max = 200.0f; c.out_min = -10.0f; c.out_max = 10.0f;
    TEST_ASSERT_TRUE(pi_ctrl_init_f32(&pi, &c));
    pi_ctrl_restart_f32(&pi, 10.0f, -50.0f);
    TEST_ASSERT_EQUAL_FLOAT(60.5f, pi.integral);
    TEST_ASSERT_TRUE(pi_ctrl_set_integral_max_f32(&pi, 30.0f));
    TEST_ASSERT_EQUAL_FLOAT(10.0f, pi_ctrl_step_f32(&pi, 0.0f, 0.0f)); /* u_free = 30 > out_max, e = 0 */
    TEST_ASSERT_EQUAL_FLOAT(30.0f, pi.integral);                      /* clamped, not held at 60.5 */
    TEST_ASSERT_TRUE(pi_ctrl_set_integral_max_f32(&pi, 200.0f));
    /* what the clamp changes downstream: 30 - 45 - 0.45 saturates low (60.5 would give +15.05) */
    TEST_ASSERT_EQUAL_FLOAT(-10.0f, pi_ctrl_step_f32(&pi, 0.0f, 45.0f));

    c.kp = 1.0f; c.ki = 0.0f; c.out_min = 5.0f; c.out_max = 10.0f;
    TEST_ASSERT_TRUE(pi_ctrl_init_f32(&pi, &c));
    pi_ctrl_restart_f32(&pi, 5.0f, 1.0f);
    TEST_ASSERT_EQUAL_FLOAT(4.0f, pi.integral);
    TEST_ASSERT_TRUE(pi_ctrl_set_integral_max_f32(&pi, 2.0f));
    TEST_ASSERT_EQUAL_FLOAT(5.0f, pi_ctrl_step_f32(&pi, 0.0f, 0.0f)); /* u_free = 2 < out_min, e = 0 */
    TEST_ASSERT_EQUAL_FLOAT(2.0f, pi.integral);                     /* clamped, not held at 4 */
    TEST_ASSERT_TRUE(pi_ctrl_set_integral_max_f32(&pi, 200.0f));
    /* 2 + 2.5 saturates low (4 would give 6.5) */
    TEST_ASSERT_EQUAL_FLOAT(5.0f, pi_ctrl_step_f32(&pi, 2.5f, 0.0f));
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_default_config_is_the_reports);
    RUN_TEST(test_init_rejects_bad_config_and_keeps_state);
    RUN_TEST(test_first_step_value);
    RUN_TEST(test_integral_clamped);
    RUN_TEST(test_output_limited);
    RUN_TEST(test_anti_windup_leaves_saturation_at_once);
    RUN_TEST(test_reset_zeroes);
    RUN_TEST(test_restart_is_bumpless);
    RUN_TEST(test_restart_limits_and_bad_input);
    RUN_TEST(test_non_finite_input_changes_nothing);
    RUN_TEST(test_hold_integral);
    RUN_TEST(test_step_response_first_order_motor);
    RUN_TEST(test_set_integral_max);
    RUN_TEST(test_init_sets_every_field);
    RUN_TEST(test_config_rules_at_their_edges);
    RUN_TEST(test_clamp_edges);
    RUN_TEST(test_conditional_integration_edges);
    RUN_TEST(test_restart_terms);
    RUN_TEST(test_small_error_out_of_saturation_integrates);
    RUN_TEST(test_zero_error_clamps_an_integral_outside_a_lowered_limit);
    UNITY_END();
    return 0;
}
