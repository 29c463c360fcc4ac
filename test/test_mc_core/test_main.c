/* Unit tests of lib/mc_core: the 100 Hz motor-controller core, driven
 * against a small first-order winch/sensor model. */
#if defined(__x86_64__) && defined(__linux__)
#define _GNU_SOURCE /* ucontext's REG_EFL: the telemetry preemption test single-steps the reader */
#define MC_TEST_PREEMPT 1
#include <signal.h>
#include <sys/mman.h>
#include <ucontext.h>
#include <unistd.h>
#endif
#include <float.h>
#include <math.h>
#include <stddef.h>
#include <string.h>
#include "mc_core.h"
#include "mc_hal.h"
#include "unity.h"
#include "../helpers/init_check.h"

void setUp(void) {}
void tearDown(void) {}

static mc_core_t mc;
static mc_outputs_t out;
static float batch[MC_BATCH_POINTS][MC_NUM_MOTORS];

/* Plant: current follows dir * duty * k_pwm * ratio minus the back-EMF of a
 * reeling drum (bemf_a, in amperes of the stall current it cancels) with the
 * armature's tau (0.5 ms: settled within a tick); a broken wire spins free
 * (0.05 A); a forced reading overrides the sensor. */
typedef struct {
    float i_a[MC_NUM_MOTORS];
    float ratio;
    float bemf_a[MC_NUM_MOTORS];
    bool broken[MC_NUM_MOTORS];
    int forced_raw[MC_NUM_MOTORS]; /* -1: none */
    float zero_v;
    /* drum motors: a first-order drum (tau 66 ms) with its own speed model (the truth) and a
     * load current opposing motion; the current is (dir duty a - v) / b of that truth */
    bool drum[MC_NUM_MOTORS];
    motor_model_speed_f32_t truth[MC_NUM_MOTORS];
    float load_a[MC_NUM_MOTORS];
    float v_m_s[MC_NUM_MOTORS];
} plant_t;

static plant_t plant;

static void plant_init(void)
{
    int m;
    memset(&plant, 0, sizeof plant);
    plant.ratio = 1.0f;
    plant.zero_v = 1.65f;
    for (m = 0; m < (int)MC_NUM_MOTORS; m++) plant.forced_raw[m] = -1;
}

static uint16_t raw_of_amps(float amps, float zero_v)
{
    float r = (zero_v + 0.040f * amps) / 3.3f * 4095.0f + 0.5f;
    if (r < 0.0f) r = 0.0f;
    if (r > 4095.0f) r = 4095.0f;
    return (uint16_t)r;
}

static void plant_read(uint16_t raw[MC_NUM_MOTORS])
{
    int m;
    for (m = 0; m < (int)MC_NUM_MOTORS; m++)
        raw[m] = plant.forced_raw[m] >= 0 ? (uint16_t)plant.forced_raw[m] : raw_of_amps(plant.i_a[m], plant.zero_v);
}

static void plant_step(const mc_outputs_t *o)
{
    const float alpha = 1.0f - expf(-0.01f / 0.0005f);
    int m;
    for (m = 0; m < (int)MC_NUM_MOTORS; m++) {
        float target = (float)o->direction[m] * (float)o->duty[m] * 0.2606f * plant.ratio - plant.bemf_a[m];
        if (plant.drum[m]) {
            const motor_model_speed_f32_t *t = &plant.truth[m];
            float u = (float)o->direction[m] * (float)o->duty[m] * t->m_s_per_step; /* no-load speed */
            float ss = 0.0f, room = plant.load_a[m] * t->m_s_per_a;
            if (u > room) ss = u - room;
            if (u < -room) ss = u + room;
            plant.v_m_s[m] += (ss - plant.v_m_s[m]) * (1.0f - expf(-0.01f / 0.066f));
            plant.i_a[m] = (u - plant.v_m_s[m]) / t->m_s_per_a;
            continue;
        }
        if (plant.broken[m]) target = 0.05f * (float)o->direction[m];
        plant.i_a[m] += (target - plant.i_a[m]) * alpha;
    }
}

/* One closed-loop tick. */
static void tick(void)
{
    uint16_t raw[MC_NUM_MOTORS];
    plant_read(raw);
    mc_core_tick(&mc, raw, &out);
    plant_step(&out);
}

static void ticks(int n)
{
    while (n-- > 0) tick();
}

static void fill(float f)
{
    int i, m;
    for (i = 0; i < (int)MC_BATCH_POINTS; i++)
        for (m = 0; m < (int)MC_NUM_MOTORS; m++) batch[i][m] = f;
}

static void start(const mc_config_t *cfg)
{
    plant_init();
    TEST_ASSERT_EQUAL_INT(MC_CONFIG_OK, mc_core_init(&mc, cfg));
}

static mc_telemetry_t telem(void)
{
    mc_telemetry_t t;
    TEST_ASSERT_TRUE(mc_core_get_telemetry(&mc, &t));
    return t;
}

static uint32_t next_id = 1;

static mc_submit_status_t submit(uint32_t start_tick, uint16_t n)
{
    return mc_core_submit_batch(&mc, next_id++, start_tick, n, (const float (*)[MC_NUM_MOTORS])batch);
}

/* ---------------------------------------------------------------- config */

/* Guards: firmware defaults drifting from host_tools/rigs/full_scale.toml ([winch], [control],
 * [current_sensor], [faults]) and from the report's 3000 N tension limit (the file's is 2300 N). */
static void test_config_default_matches_rig(void)
{
    mc_config_t c = mc_config_default();
    TEST_ASSERT_EQUAL_FLOAT(77.0f, c.k_tau_n_per_a);
    TEST_ASSERT_EQUAL_FLOAT(2.0f, c.stall_current_a);
    TEST_ASSERT_EQUAL_FLOAT(0.2606f, c.k_pwm_a_per_step);
    TEST_ASSERT_EQUAL_UINT8(254, c.duty_max);
    TEST_ASSERT_EQUAL_FLOAT(145.0f, c.max_current_a);
    TEST_ASSERT_EQUAL_FLOAT(3000.0f, c.tension_max_n);
    TEST_ASSERT_EQUAL_FLOAT(0.0065f, c.kp);
    TEST_ASSERT_EQUAL_FLOAT(50.0f, c.ki);
    TEST_ASSERT_EQUAL_FLOAT(100.0f, c.integral_clamp);
    TEST_ASSERT_EQUAL_UINT16(100, c.filter_window);
    TEST_ASSERT_EQUAL_FLOAT(0.040f, c.sensitivity_v_per_a);
    TEST_ASSERT_EQUAL_FLOAT(3.3f, c.sensor_supply_v);
    TEST_ASSERT_EQUAL_UINT16(4095, c.adc_max);
    TEST_ASSERT_EQUAL_FLOAT(41.0f, c.overcurrent_a);
    TEST_ASSERT_EQUAL_FLOAT(6.75f, c.slack_current_a);
    TEST_ASSERT_EQUAL_FLOAT(400.0f, c.slack_force_n);
    TEST_ASSERT_EQUAL_UINT16(300, c.slack_ticks); /* slack_time_s 3.0 */
    TEST_ASSERT_EQUAL_UINT16(8, c.rail_margin_counts);
    TEST_ASSERT_EQUAL_FLOAT(2.0f, c.slack_reel_current_ratio);
    TEST_ASSERT_EQUAL_UINT32(100, c.link_timeout_ticks);
    TEST_ASSERT_EQUAL_UINT32(50, c.hold_ticks);
    TEST_ASSERT_EQUAL_UINT32(1000, c.max_lead_ticks);
    TEST_ASSERT_EQUAL_UINT16(3, c.overcurrent_ticks);
    TEST_ASSERT_EQUAL_UINT16(20, c.stuck_ticks);
    TEST_ASSERT_EQUAL_INT(MC_CONFIG_OK, mc_config_validate(&c));
}

/* Guards: each class of bad configuration passing validation or naming the
 * wrong reason. */
static void test_config_validation_reasons(void)
{
    mc_config_t c;
    c = mc_config_default(); c.ki = NAN;
    TEST_ASSERT_EQUAL_INT(MC_CONFIG_ERR_NON_FINITE, mc_config_validate(&c));
    c = mc_config_default(); c.k_tau_n_per_a = 0.0f;
    TEST_ASSERT_EQUAL_INT(MC_CONFIG_ERR_WINCH, mc_config_validate(&c));
    c = mc_config_default(); c.tension_max_n = -1.0f;
    TEST_ASSERT_EQUAL_INT(MC_CONFIG_ERR_WINCH, mc_config_validate(&c));
    c = mc_config_default(); c.filter_window = 0;
    TEST_ASSERT_EQUAL_INT(MC_CONFIG_ERR_CONTROL, mc_config_validate(&c));
    c = mc_config_default(); c.filter_window = MOVING_AVG_MAX_WINDOW + 1u;
    TEST_ASSERT_EQUAL_INT(MC_CONFIG_ERR_CONTROL, mc_config_validate(&c));
    c = mc_config_default(); c.kp = -1.0f;
    TEST_ASSERT_EQUAL_INT(MC_CONFIG_ERR_CONTROL, mc_config_validate(&c));
    c = mc_config_default(); c.sensitivity_v_per_a = -0.04f;
    TEST_ASSERT_EQUAL_INT(MC_CONFIG_ERR_SENSOR, mc_config_validate(&c));
    c = mc_config_default(); c.link_timeout_ticks = 0;
    TEST_ASSERT_EQUAL_INT(MC_CONFIG_ERR_TIMING, mc_config_validate(&c));
    c = mc_config_default(); c.overcurrent_a = 40.0f; /* below the 40.96 A a 3000 N set-point needs */
    TEST_ASSERT_EQUAL_INT(MC_CONFIG_ERR_FAULTS, mc_config_validate(&c));
    c = mc_config_default(); c.slack_reel_current_ratio = 0.0f;
    TEST_ASSERT_EQUAL_INT(MC_CONFIG_ERR_FAULTS, mc_config_validate(&c));
    /* Slack thresholds that would switch the broken-wire check off unnoticed. */
    c = mc_config_default(); c.slack_force_n = 3001.0f; /* above tension_max_n: never armed */
    TEST_ASSERT_EQUAL_INT(MC_CONFIG_ERR_FAULTS, mc_config_validate(&c));
    c = mc_config_default(); c.slack_force_n = -1.0f;
    TEST_ASSERT_EQUAL_INT(MC_CONFIG_ERR_FAULTS, mc_config_validate(&c));
    c = mc_config_default(); c.slack_current_a = c.stall_current_a; /* a free drum draws more */
    TEST_ASSERT_EQUAL_INT(MC_CONFIG_ERR_FAULTS, mc_config_validate(&c));
    c = mc_config_default(); c.slack_force_n = NAN;
    TEST_ASSERT_EQUAL_INT(MC_CONFIG_ERR_NON_FINITE, mc_config_validate(&c));
    c = mc_config_default(); c.slack_ticks = 0;
    TEST_ASSERT_EQUAL_INT(MC_CONFIG_ERR_TIMING, mc_config_validate(&c));
    c = mc_config_default(); c.slack_force_n = 3000.0f; c.slack_current_a = 2.01f; /* the edges are valid */
    TEST_ASSERT_EQUAL_INT(MC_CONFIG_OK, mc_config_validate(&c));
    TEST_ASSERT_EQUAL_INT(MC_CONFIG_ERR_NULL, mc_config_validate(NULL));
}

/* Guards: init with a bad configuration touching the core. */
static void test_init_rejects_bad_config(void)
{
    mc_config_t c = mc_config_default();
    start(NULL);
    ticks(5);
    c.duty_max = 0;
    TEST_ASSERT_EQUAL_INT(MC_CONFIG_ERR_WINCH, mc_core_init(&mc, &c));
    TEST_ASSERT_EQUAL_UINT32(5, mc_core_next_tick(&mc));
    TEST_ASSERT_EQUAL_INT(MC_CONFIG_ERR_NULL, mc_core_init(NULL, NULL));
}

/* Guards: a configuration applied mid-run (it would restart the loops under
 * load), applied without validation, or not applied at all. */
static void test_set_config(void)
{
    mc_config_t c = mc_config_default();
    start(NULL);
    c.filter_window = 10;
    TEST_ASSERT_EQUAL_INT(MC_CONFIG_OK, mc_core_set_config(&mc, &c));
    tick();
    TEST_ASSERT_EQUAL_UINT16(10, mc.cfg.filter_window);
    TEST_ASSERT_EQUAL_UINT16(10, mc.motor[4].filter.window);
    c.kp = INFINITY;
    TEST_ASSERT_EQUAL_INT(MC_CONFIG_ERR_NON_FINITE, mc_core_set_config(&mc, &c));
    tick();
    TEST_ASSERT_EQUAL_FLOAT(0.0065f, mc.cfg.kp);
    fill(800.0f);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(mc_core_next_tick(&mc), 100));
    tick();
    c = mc_config_default();
    TEST_ASSERT_EQUAL_INT(MC_CONFIG_ERR_BUSY, mc_core_set_config(&mc, &c));
    TEST_ASSERT_EQUAL_INT(MC_CONFIG_ERR_NULL, mc_core_set_config(NULL, &c));
}

/* Guards: two configuration changes between ticks undoing each other (the
 * second must start from the first, not from the config still in force). */
static void test_get_config_sees_pending_change(void)
{
    mc_config_t c;
    start(NULL);
    mc_core_get_config(&mc, &c);
    c.kp = 0.01f;
    TEST_ASSERT_EQUAL_INT(MC_CONFIG_OK, mc_core_set_config(&mc, &c));
    mc_core_get_config(&mc, &c);
    TEST_ASSERT_EQUAL_FLOAT(0.01f, c.kp);
    c.ki = 2.0f;
    TEST_ASSERT_EQUAL_INT(MC_CONFIG_OK, mc_core_set_config(&mc, &c));
    tick();
    TEST_ASSERT_EQUAL_FLOAT(0.01f, mc.cfg.kp);
    TEST_ASSERT_EQUAL_FLOAT(2.0f, mc.cfg.ki);
    mc_core_get_config(&mc, &c);
    TEST_ASSERT_EQUAL_FLOAT(2.0f, c.ki);
}

/* ------------------------------------------------------------- batches */

/* Guards: drive without a batch, or telemetry claiming a batch in IDLE. */
static void test_idle_no_drive(void)
{
    mc_telemetry_t t;
    int m;
    start(NULL);
    ticks(10);
    for (m = 0; m < (int)MC_NUM_MOTORS; m++) {
        TEST_ASSERT_EQUAL_UINT8(0, out.duty[m]);
        TEST_ASSERT_EQUAL_INT8(0, out.direction[m]);
    }
    t = telem();
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_IDLE, t.state);
    TEST_ASSERT_EQUAL_UINT16(MC_NO_INDEX, t.batch_index);
    TEST_ASSERT_EQUAL_UINT32(9, t.tick);
    TEST_ASSERT_FLOAT_WITHIN(0.05f, 0.0f, t.current_a[0]);
}

/* Guards: an invalid batch (any single bad value, length, timing, id or
 * state) being accepted, the wrong reason being named, or a rejection
 * changing anything but the rejection counter. */
static void test_submit_rejections_change_nothing(void)
{
    mc_config_t c = mc_config_default();
    start(NULL);
    ticks(10);
    fill(600.0f);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_ERR_NULL, mc_core_submit_batch(&mc, 1, 10, 100, NULL));
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_ERR_LENGTH, submit(10, 0));
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_ERR_LENGTH, submit(10, MC_BATCH_POINTS + 1u));
    batch[37][2] = NAN;
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_ERR_NON_FINITE, submit(10, 100));
    batch[37][2] = -INFINITY;
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_ERR_NON_FINITE, submit(10, 100));
    batch[37][2] = 3000.5f;
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_ERR_RANGE, submit(10, 100));
    batch[37][2] = -3000.5f;
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_ERR_RANGE, submit(10, 100));
    batch[99][4] = NAN; /* beyond n_points: not part of a 50-point batch */
    batch[37][2] = 600.0f;
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_ERR_START_PAST, submit(9, 50));
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_ERR_START_FAR, submit(10 + c.max_lead_ticks + 1u, 50));
    TEST_ASSERT_EQUAL_UINT32(9, mc.rejected_batches);
    TEST_ASSERT_FALSE(force_buffer_pending(&mc.buffer, NULL));
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, mc_core_submit_batch(&mc, 100, 10, 50, (const float (*)[MC_NUM_MOTORS])batch));
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_ERR_STALE_ID, mc_core_submit_batch(&mc, 100, 10, 50, (const float (*)[MC_NUM_MOTORS])batch));
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_ERR_BUSY, mc_core_submit_batch(&mc, 101, 11, 50, (const float (*)[MC_NUM_MOTORS])batch));
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_ERR_NULL, mc_core_submit_batch(NULL, 1, 10, 100, NULL));
    tick();
    TEST_ASSERT_EQUAL_UINT32(100, telem().batch_id);
    TEST_ASSERT_EQUAL_FLOAT(600.0f, telem().target_force_n[2]);
    TEST_ASSERT_EQUAL_UINT32(11, telem().rejected_batches); /* a NULL core counts nothing */
}

/* Guards: the batch starting a tick early or late, the index not following
 * the tick, and the docs/force-setpoints.md actions per motor: F > 0 pulls
 * forward, F == 0 no drive, F < 0 reverse at the duty of stall + |F| / K_tau. */
static void test_batch_starts_on_its_tick_with_setpoint_actions(void)
{
    mc_telemetry_t t;
    int i;
    start(NULL);
    for (i = 0; i < (int)MC_BATCH_POINTS; i++) {
        batch[i][0] = 500.0f;
        batch[i][1] = 0.0f;
        batch[i][2] = -200.0f;
        batch[i][3] = 3000.0f;
        batch[i][4] = 1000.0f;
    }
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(3, 100));
    ticks(3);
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_IDLE, telem().state);
    TEST_ASSERT_EQUAL_UINT8(0, out.duty[0]);
    tick(); /* tick 3 */
    t = telem();
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_RUNNING, t.state);
    TEST_ASSERT_EQUAL_UINT16(0, t.batch_index);
    TEST_ASSERT_EQUAL_UINT8(33, out.duty[0]); /* warm start at the model: 8.49 A / 0.2606 */
    TEST_ASSERT_EQUAL_INT8(MOTOR_DIR_REEL_IN, out.direction[0]);
    TEST_ASSERT_EQUAL_UINT8(0, out.duty[1]);
    TEST_ASSERT_EQUAL_INT8(MOTOR_DIR_NONE, out.direction[1]);
    TEST_ASSERT_UINT32_WITHIN(1, 18, out.duty[2]); /* a standing drum: at most the model's current for |F|, (2 + 200 / 77) A / 0.2606 = 17.6 */
    TEST_ASSERT_EQUAL_INT8(MOTOR_DIR_PAY_OUT, out.direction[2]);
    TEST_ASSERT_EQUAL_UINT8(157, out.duty[3]); /* 40.96 A */
    TEST_ASSERT_FLOAT_WITHIN(1e-3f, -(2.0f + 200.0f / 77.0f), t.target_current_a[2]);
    TEST_ASSERT_FLOAT_WITHIN(1e-3f, 2.0f + 1000.0f / 77.0f, t.target_current_a[4]);
    ticks(40);
    TEST_ASSERT_EQUAL_UINT16(40, telem().batch_index);
}

/* Guards: a new batch not replacing the rest of the running one exactly at
 * its start tick (a gap or a stale point). */
static void test_batch_replaces_rest_at_start_tick(void)
{
    start(NULL);
    fill(500.0f);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    ticks(20);
    fill(1500.0f);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(50, 100));
    ticks(30); /* ticks 20..49 */
    TEST_ASSERT_EQUAL_FLOAT(500.0f, telem().target_force_n[0]);
    TEST_ASSERT_EQUAL_UINT16(49, telem().batch_index);
    tick(); /* tick 50 */
    TEST_ASSERT_EQUAL_FLOAT(1500.0f, telem().target_force_n[0]);
    TEST_ASSERT_EQUAL_UINT16(0, telem().batch_index);
    TEST_ASSERT_EQUAL_UINT32(next_id - 1u, telem().batch_id);
    TEST_ASSERT_EQUAL_UINT32(0, telem().underruns);
}

/* Closed loop against the plant: 500 N for 3 s, plant k_pwm exact, 30 %
 * above and 20 % below the model. Invariant: the warm start applies the
 * model's duty (so the plant's error shows for the first ticks only, never
 * more than that error plus one duty step), then the current is within one
 * duty step (0.26 A x ratio: the output is quantised) of 8.49 A after 10
 * ticks and stays there; the 1 s average is within 3 % at the end. Guards: the loop diverging, oscillating, lagging (a loop on the 1 s
 * average takes seconds), or a sign error. */
static void test_closed_loop_tracks_tension(void)
{
    const float ratios[3] = {1.0f, 1.3f, 0.8f};
    const float target = 2.0f + 500.0f / 77.0f;
    int r, k;
    for (r = 0; r < 3; r++) {
        float peak = 0.0f, bound = (ratios[r] > 1.0f ? ratios[r] : 1.0f) * target + 0.2606f * ratios[r];
        start(NULL);
        plant.ratio = ratios[r];
        fill(500.0f);
        for (k = 0; k < 3; k++) {
            int j;
            TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(mc_core_next_tick(&mc), 100));
            for (j = 0; j < 100; j++) {
                tick();
                if (plant.i_a[0] > peak) peak = plant.i_a[0];
                if (k > 0 || j >= 10) TEST_ASSERT_FLOAT_WITHIN(0.2606f * ratios[r], target, plant.i_a[0]);
            }
        }
        TEST_ASSERT_FLOAT_WITHIN(0.03f * target, target, telem().current_a[0]);
        TEST_ASSERT_LESS_OR_EQUAL_MESSAGE(0, (int)(1000.0f * (peak - bound)), "overshoot");
        TEST_ASSERT_EQUAL_UINT32(0, telem().fault_flags);
    }
}

/* A reeling drum's back-EMF cancels 10 A of the stall current, then the
 * drum stops at once (the wire went taut) at 2500 N (34.5 A). Invariant: the
 * loop restores the target within 10 ticks while reeling, and after the stop
 * the excess current (at most the 10 A it had compensated) halves every tick
 * or so, so it is within 2 % after 10 ticks and never trips the over-current
 * (41 A for 3 ticks). Guards: a loop on the 1 s average, which keeps the
 * compensation for seconds after the stop and faults (the virtual rig's
 * over-current on M4 at a 1650 N target). */
static void test_reel_in_back_emf_and_stop(void)
{
    const float target = 2.0f + 2500.0f / 77.0f;
    int j;
    start(NULL);
    fill(2500.0f);
    plant.bemf_a[0] = 10.0f;
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    for (j = 0; j < 50; j++) {
        tick();
        if (j >= 10) TEST_ASSERT_FLOAT_WITHIN(0.02f * target, target, plant.i_a[0]);
    }
    plant.bemf_a[0] = 0.0f;
    for (j = 0; j < 40; j++) {
        tick();
        TEST_ASSERT_TRUE(plant.i_a[0] < target + 10.5f);
        if (j >= 10) TEST_ASSERT_FLOAT_WITHIN(0.02f * target, target, plant.i_a[0]);
    }
    TEST_ASSERT_EQUAL_UINT32(0, telem().fault_flags);
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_RUNNING, telem().state);
}

/* A slack wire at 500 N (8.49 A): the drum spins free (the plant draws
 * 0.05 A), then the wire comes taut and the drum stops. Invariant: the loop
 * drives at most 80 % of the 41 A over-current threshold (32.8 A: duty 126;
 * the headroom over the model is 24.3 A here, between MC_REEL_HEADROOM_A and
 * MC_REEL_HEADROOM_MAX_A), so a slack wire is reeled in at a bounded speed
 * and the current when it stops stays below the threshold, and the slack
 * test still counts the ceiling as "driving hard". Guards: the loop winding
 * up to full duty (12 V, the drum's no-load speed: a 66 A stall and a tension
 * shock when the wire comes taut, as on the virtual rig). */
static void test_reel_in_headroom_bounds_slack_take_up(void)
{
    int j;
    float peak = 0.0f;
    start(NULL);
    fill(500.0f);
    plant.broken[0] = true;
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    for (j = 0; j < 60; j++) {
        tick();
        TEST_ASSERT_TRUE(out.duty[0] <= 126u); /* 0.8 x 41 A / 0.2606 = 125.9 */
    }
    TEST_ASSERT_EQUAL_UINT8(126, out.duty[0]);
    plant.broken[0] = false;
    for (j = 0; j < 30; j++) {
        tick();
        if (plant.i_a[0] > peak) peak = plant.i_a[0];
    }
    TEST_ASSERT_TRUE(peak < 0.8f * 41.0f + 0.5f);
    TEST_ASSERT_FLOAT_WITHIN(0.2606f, 2.0f + 500.0f / 77.0f, plant.i_a[0]);
    TEST_ASSERT_EQUAL_UINT32(0, telem().fault_flags);
}

/* Slack wires at 20 N (2.26 A) and 1500 N (21.5 A). Invariant: the headroom
 * over the model is at most 30 A (duty 124 at 20 N) and at least 15 A even
 * where that passes 80 % of the over-current threshold (duty 140 at 1500 N):
 * a loop at a high target keeps the room it needs against a reeling drum's
 * back-EMF. Guards: an uncapped headroom at low tension (reeling in at full
 * speed) and a cap that starves high targets. */
static void test_reel_in_headroom_between_its_bounds(void)
{
    int j;
    start(NULL);
    fill(20.0f);
    plant.broken[0] = true;
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    for (j = 0; j < 60; j++) tick();
    TEST_ASSERT_EQUAL_UINT8(124, out.duty[0]);  /* (2 + 20/77 + 30) A / 0.2606 = 123.8 */
    start(NULL);
    fill(1500.0f);
    plant.broken[0] = true;
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    for (j = 0; j < 60; j++) tick();
    /* (2 + 1500/77 + 15) A / 0.2606 = 140.0, plus kp * e (< 0.5 A, 2 steps) */
    TEST_ASSERT_TRUE(out.duty[0] >= 140u && out.duty[0] <= 142u);
}

/* A slack wire at 500 N (the drum spins free). Invariant: once the first
 * readings after the mode change are in (MC_FRESH_TICKS), the loop drives at
 * its ceiling at once, not after the integral's ramp; a taut wire at the same
 * target is not boosted (its duty stays the model's). Guards: a take-up pause
 * ending before the drum is up to speed, so the slack a pay-out left is never
 * taken up (full-scale seed 3 on the virtual rig: 45 cm, a broken-wire fault). */
static void test_slack_wire_reeled_at_once(void)
{
    start(NULL);
    fill(500.0f);
    plant.broken[0] = true;
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    ticks(4);
    TEST_ASSERT_EQUAL_UINT8(126, out.duty[0]);   /* 0.8 x 41 A / 0.2606 */
    TEST_ASSERT_TRUE(out.duty[1] <= 34u);        /* taut: (2 + 500 / 77) A / 0.2606 = 32.6, plus kp * e */
}

/* The planner's pay-out pattern: every 50 points, 15 of tension (800 N) then 35 of pay-out
 * (1000 N of effort). */
static void fill_take_up_pattern(void)
{
    int i, m;
    for (i = 0; i < (int)MC_BATCH_POINTS; i++)
        for (m = 0; m < (int)MC_NUM_MOTORS; m++) batch[i][m] = (i % 50) < 15 ? 800.0f : -1000.0f;
}

/* Invariant: a wire still reeling (slack) at the end of a tension stretch is not paid out but
 * taken up (reeled in at its ceiling) through the pay-out stretch after it, while a taut wire
 * pays out at its duty; once the take-up finds it taut it pays out again. Guards: a slack
 * lengthening wire being paid out on and on (the pose cannot show its slack, so the planner
 * keeps asking): 42 cm of slack and a broken-wire fault on the virtual rig (full-scale, seed 2). */
static void test_slack_wire_not_paid_out(void)
{
    int k;
    start(NULL);
    fill_take_up_pattern();
    plant.broken[0] = true;
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    ticks(15);
    TEST_ASSERT_EQUAL_INT8(MOTOR_DIR_REEL_IN, out.direction[0]);
    for (k = 15; k < 50; k++) {
        tick();
        TEST_ASSERT_EQUAL_UINT8(126, out.duty[0]);   /* its ceiling for 800 N: 0.8 x 41 A / 0.2606 */
        TEST_ASSERT_EQUAL_INT8(MOTOR_DIR_REEL_IN, out.direction[0]);
        TEST_ASSERT_EQUAL_INT8(MOTOR_DIR_PAY_OUT, out.direction[1]);
        TEST_ASSERT_UINT32_WITHIN(1, 58, out.duty[1]); /* standing: the current limit, (2 + 1000 / 77) A / 0.2606 = 57.5 */
    }
    plant.broken[0] = false; /* the frame's motion took the slack up */
    ticks(15);
    tick();
    TEST_ASSERT_EQUAL_INT8(MOTOR_DIR_PAY_OUT, out.direction[0]);
    TEST_ASSERT_UINT32_WITHIN(1, 58, out.duty[0]);
    TEST_ASSERT_EQUAL_UINT32(0, telem().fault_flags);
}

/* The batch the slack take-up tests drive: 15 points of 800 N tension on every wire, then pay-out
 * (-1000 N: a pay-out effort) to the end. */
static void fill_tension_then_payout(void)
{
    int i, m;
    for (i = 0; i < (int)MC_BATCH_POINTS; i++)
        for (m = 0; m < (int)MC_NUM_MOTORS; m++) batch[i][m] = i < 15 ? 800.0f : -1000.0f;
}

/* Invariant: a wire found slack is taken up for MC_SLACK_HOLD_TICKS pay-out ticks, not longer,
 * even while it stays slack, then pays out (the next take-up pause decides again). Guards: a
 * take-up through a whole long pay-out stretch, in which a wire that came taut brakes the frame. */
static void test_slack_take_up_is_bounded(void)
{
    int k;
    start(NULL);
    fill_tension_then_payout();
    plant.broken[1] = true;
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    ticks(15);
    fill(-1000.0f);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(100, 100));
    for (k = 0; k < (int)MC_SLACK_HOLD_TICKS; k++) {
        tick();
        TEST_ASSERT_EQUAL_INT8(MOTOR_DIR_REEL_IN, out.direction[1]);
        TEST_ASSERT_EQUAL_INT8(MOTOR_DIR_PAY_OUT, out.direction[0]);
    }
    for (k = 0; k < 20; k++) { /* the pay-out's (the test plant's free drum reads as racing: its duty may be 0) */
        tick();
        TEST_ASSERT_NOT_EQUAL(MOTOR_DIR_REEL_IN, out.direction[1]);
    }
    TEST_ASSERT_EQUAL_UINT32(0, telem().fault_flags & MC_FAULT_LATCHED_MASK); /* 13 + 100 counted ticks, below slack_ticks */
}

/* Invariant: a take-up ends at the first settled tick that finds the wire taut (its loop no
 * longer reeling): the wire pays out well before MC_SLACK_HOLD_TICKS. Guards: a take-up that
 * runs its whole bound on a taut wire, locking it while the frame moves (the frame braked
 * off its path). */
static void test_slack_take_up_ends_when_taut(void)
{
    int k;
    start(NULL);
    fill_tension_then_payout();
    plant.broken[1] = true;
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    ticks(16);
    TEST_ASSERT_EQUAL_INT8(MOTOR_DIR_REEL_IN, out.direction[1]); /* taking up */
    plant.broken[1] = false;                                      /* taut again */
    for (k = 0; k < 20 && out.direction[1] != MOTOR_DIR_PAY_OUT; k++) tick();
    TEST_ASSERT_EQUAL_INT8(MOTOR_DIR_PAY_OUT, out.direction[1]);
    TEST_ASSERT_TRUE(out.duty[1] > 0u);
}

/* Invariant: a taut wire that reels in only at the start of a tension stretch (a little below
 * its target, it comes up to it and the drum stalls) is paid out after it, not held: only a
 * wire still reeling at the stretch's end is slack. Guards: holds on a brief reel-in, which
 * bent the frame's path by up to 0.15 m where three wires lengthen at once (virtual rig). */
static void test_brief_reel_in_still_pays_out(void)
{
    start(NULL);
    fill_take_up_pattern();
    plant.broken[2] = true;
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    ticks(6);
    TEST_ASSERT_TRUE(out.duty[2] >= 2u * 48u); /* reeling: twice the model's duty for 800 N */
    plant.broken[2] = false;                   /* taut again */
    ticks(9);
    tick();
    TEST_ASSERT_EQUAL_INT8(MOTOR_DIR_PAY_OUT, out.direction[2]);
    TEST_ASSERT_UINT32_WITHIN(1, 58, out.duty[2]);
}

/* Invariant: a wire that breaks while the frame moves is still found: its slack count goes on
 * through the take-up of the pay-out stretch after the tension one (13 counted tension ticks
 * then take-up ticks pass a 25-tick limit before the pay-out stretch ends). Guards: the pay-out
 * path resetting the count, or stopping the drum (it spins up again at its target current,
 * which reads as a load), so that a break during a move is never flagged. */
static void test_slack_count_carries_through_take_up(void)
{
    mc_config_t c = mc_config_default();
    c.slack_ticks = 25u;
    start(&c);
    fill_take_up_pattern();
    plant.broken[3] = true;
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    ticks(20);
    TEST_ASSERT_EQUAL_UINT32(0, telem().fault_flags);
    ticks(20);
    TEST_ASSERT_EQUAL_HEX32(MC_FAULT_SLACK_WIRE(3), telem().fault_flags);
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_FAULT, telem().state);
}

/* Guards: a one-point pay-out point between tension points not driving at
 * once at its feed-forward duty, or the tension point after it not taking
 * over at the model's duty (a cold PI would give ~0 for a tick). */
static void test_payout_pulse_drives_at_once(void)
{
    start(NULL);
    fill(800.0f);
    batch[50][1] = -1.0f;
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    ticks(50);
    TEST_ASSERT_EQUAL_INT8(MOTOR_DIR_REEL_IN, out.direction[1]);
    tick(); /* point 50 */
    TEST_ASSERT_EQUAL_INT8(MOTOR_DIR_PAY_OUT, out.direction[1]);
    TEST_ASSERT_UINT32_WITHIN(1, 8, out.duty[1]); /* standing drum: the current limit (2 + 1 / 77) A / 0.2606 = 7.7 */
    TEST_ASSERT_EQUAL_INT8(MOTOR_DIR_REEL_IN, out.direction[0]);
    tick();
    TEST_ASSERT_EQUAL_INT8(MOTOR_DIR_REEL_IN, out.direction[1]);
    TEST_ASSERT_EQUAL_UINT8(48, out.duty[1]); /* warm start: (2 + 800 / 77) A / 0.2606 = 47.5 */
}

/* Drum plant on motor m: truth Ke and R off the told model by ke_ratio and r_ratio; the
 * controller told the truth (calibrated) if calibrated. */
static void drum_start(int m, float ke_ratio, float r_ratio, float load_a, bool calibrated, float n_per_m_s)
{
    mc_config_t c = mc_config_default();
    motor_model_speed_config_t v = motor_model_speed_config_default();
    v.back_emf_v_s_per_rad *= ke_ratio;
    v.resistance_ohm *= r_ratio;
    if (calibrated) {
        c.back_emf_v_s_per_rad[m] = v.back_emf_v_s_per_rad;
        c.armature_r_ohm[m] = v.resistance_ohm;
    }
    c.payout_n_per_m_s = n_per_m_s;
    start(&c);
    plant.drum[m] = true;
    TEST_ASSERT_TRUE(motor_model_speed_init_f32(&plant.truth[m], &v));
    plant.load_a[m] = load_a;
}

/* Runs n ticks of one pay-out set-point on every motor (fresh batches); returns the mean true
 * speed of motor m over the last `last` ticks. */
static float pay_out_for(int m, float force_n, int n, int last)
{
    double sum = 0.0;
    int k;
    fill(force_n);
    for (k = 0; k < n; k++) {
        if (k % 100 == 0) TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(mc_core_next_tick(&mc), 100));
        tick();
        if (k >= n - last) sum += (double)plant.v_m_s[m];
    }
    return (float)(sum / last);
}

/* Invariant: pay-out runs at |F| / payout_n_per_m_s (the firmware closes it on the estimated
 * speed), whatever the load (1 or 6 A of friction current) and however far the winch is off the
 * told model once calibrated (Ke -15 %, R +15 %), within 1 %; a larger payout_n_per_m_s pays out
 * slower in proportion. Guards: the open-loop duty of before (its speed falls with the load and
 * follows the winch's true Ke), a sign error, the trim not integrating. */
static void test_payout_follows_speed_target(void)
{
    const float loads[2] = {1.0f, 6.0f};
    const float efforts[2] = {520.0f, 1560.0f}; /* 10 and 30 mm/s */
    uint8_t duty_at_load[2];
    int l, e;
    for (e = 0; e < 2; e++)
        for (l = 0; l < 2; l++) {
            drum_start(2, 0.85f, 1.15f, loads[l], true, 52000.0f);
            TEST_ASSERT_FLOAT_WITHIN(0.01f * efforts[e] / 52000.0f, -efforts[e] / 52000.0f, pay_out_for(2, -efforts[e], 300, 100));
            TEST_ASSERT_FLOAT_WITHIN(0.0003f, -efforts[e] / 52000.0f, telem().line_speed_m_s[2]); /* the estimate: ADC steps */
            TEST_ASSERT_EQUAL_INT8(MOTOR_DIR_PAY_OUT, out.direction[2]);
            TEST_ASSERT_EQUAL_UINT32(0, telem().fault_flags);
            duty_at_load[l] = out.duty[2];
        }
    TEST_ASSERT_TRUE(duty_at_load[1] > duty_at_load[0] + 3u); /* more load, more duty: not open loop */
    drum_start(0, 1.0f, 1.0f, 2.0f, true, 104000.0f);
    TEST_ASSERT_FLOAT_WITHIN(0.0001f, -0.005f, pay_out_for(0, -520.0f, 300, 100));
}

/* Invariant: a pay-out drive never draws more current than a tension target of |F| (stall +
 * |F| / k_tau): the spin-up from a standing drum stays below it (0.3 A of ADC and lag margin),
 * where the duty for the target speed alone (~170 steps at 38 mm/s) would draw ~44 A and trip
 * over-current (41 A, the virtual rig at 2000 N). And the trim is clamped at +-10 mm/s under a
 * load that stalls the drum. */
static void test_payout_current_limited_and_trim_clamped(void)
{
    const float limit_a = 2.0f + 2000.0f / 77.0f;
    int k;
    drum_start(1, 1.0f, 1.0f, 2.0f, true, 52000.0f);
    fill(-2000.0f);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    for (k = 0; k < 60; k++) {
        tick();
        TEST_ASSERT_TRUE_MESSAGE(-plant.i_a[1] <= limit_a + 0.3f, "pay-out current above the model's for |F|");
    }
    TEST_ASSERT_TRUE(plant.v_m_s[1] < -0.030f); /* it still got up to speed */
    TEST_ASSERT_EQUAL_UINT32(0, telem().fault_flags);
    drum_start(1, 1.0f, 1.0f, 40.0f, true, 52000.0f); /* 40 A of load: it cannot move at 28 A */
    (void)pay_out_for(1, -1000.0f, 200, 1);
    /* the trim integrated up to the clamp (conditional integration stops it one step short) */
    TEST_ASSERT_TRUE(mc.motor[1].speed_pi.out >= 0.0095f && mc.motor[1].speed_pi.out <= 0.01f);
    TEST_ASSERT_TRUE(mc.motor[1].speed_pi.integral > 0.003f && mc.motor[1].speed_pi.integral < 0.01f);
    TEST_ASSERT_TRUE(-plant.i_a[1] <= 2.0f + 1000.0f / 77.0f + 0.3f);
}

/* Invariant: a tension stretch that starts while the drum still coasts out after a fast pay-out
 * drives no more than its reel ceiling's current at the drum's speed: no over-current fault (the
 * virtual rig tripped at 47 A: full-scale seed 1, a 2000 N pay-out then an 800 N take-up), and
 * it reels in once the drum has stopped. Guards: the limit missing, or applied with the wrong sign. */
static void test_tension_after_fast_payout_limits_current(void)
{
    int k;
    float peak = 0.0f;
    drum_start(3, 1.0f, 1.0f, 2.0f, true, 52000.0f);
    (void)pay_out_for(3, -2000.0f, 150, 1);
    TEST_ASSERT_TRUE(plant.v_m_s[3] < -0.035f);
    fill(800.0f);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(mc_core_next_tick(&mc), 100));
    for (k = 0; k < 60; k++) {
        tick();
        if (plant.i_a[3] > peak) peak = plant.i_a[3];
    }
    TEST_ASSERT_EQUAL_UINT32(0, telem().fault_flags);
    TEST_ASSERT_TRUE(peak < 0.8f * 41.0f + 1.0f);      /* the ceiling's share of over-current */
    TEST_ASSERT_EQUAL_INT8(MOTOR_DIR_REEL_IN, out.direction[3]);
    TEST_ASSERT_TRUE(out.duty[3] > 0u);
    TEST_ASSERT_TRUE(plant.v_m_s[3] > -0.001f);
}

/* Invariant: the current a drum draws as a tension stretch starts while it still coasts out
 * after a pay-out (above the target's: the drive fights the drum's motion) is no sign of a taut
 * wire: a free drum (2 A of friction: a broken wire) counted before the pay-out goes on from that
 * count after it, latching fewer than slack_ticks ticks after tension starts again. 60 tension
 * ticks at 800 N, 150 pay-out ticks at 2000 N (100 taken up, 50 driven: the drum runs out at
 * ~38 mm/s), tension from tick 210. Guards: the coasting drum's current restarting the count (a
 * broken wire paid out by turns never latched). */
static void test_slack_count_not_restarted_by_coasting_drum(void)
{
    int k, i, m, trip = -1;
    float coast_peak = 0.0f;
    drum_start(3, 1.0f, 1.0f, 2.0f, true, 52000.0f);
    mc.cfg.slack_ticks = 300u;
    for (k = 0; k < 800 && trip < 0; k++) {
        if (k % 100 == 0) {
            for (i = 0; i < (int)MC_BATCH_POINTS; i++)
                for (m = 0; m < (int)MC_NUM_MOTORS; m++)
                    batch[i][m] = k + i >= 60 && k + i < 210 ? -2000.0f : 800.0f;
            TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(mc_core_next_tick(&mc), 100));
        }
        tick();
        mc_core_feed_watchdog(&mc);
        if (k >= 210 && k < 240 && plant.i_a[3] > coast_peak) coast_peak = plant.i_a[3];
        if (telem().fault_flags != 0u) trip = k;
    }
    TEST_ASSERT_TRUE(coast_peak > 2.0f + 800.0f / 77.0f); /* the premise: above the target's current */
    TEST_ASSERT_EQUAL_HEX32(MC_FAULT_SLACK_WIRE(3), telem().fault_flags);
    TEST_ASSERT_TRUE(trip > 210 && trip - 210 < 300);
}

/* Invariant: a drum that draws more than slack_current_a but less than its target's current
 * while its loop reels (a free drum accelerating under the loop: 4.4-4.8 A against 4.3 A and a
 * 5.25 A target for ~1 s on the mock-up, seed 5) is no evidence: the count stands through it and
 * goes on after. A free drum (2 A of friction) at 800 N counts from tick ~1, drags 9 A (between
 * 6.75 and 12.4 A) for ticks 100-149, then 2 A again: it latches 300 counted ticks on, at tick
 * ~350, not 300 ticks after the drag. Guards: a reset on any current above slack_current_a. */
static void test_slack_count_stands_while_a_drum_drags_below_its_target(void)
{
    int k, trip = -1;
    drum_start(3, 1.0f, 1.0f, 2.0f, true, 52000.0f);
    mc.cfg.slack_ticks = 300u;
    fill(800.0f);
    for (k = 0; k < 600 && trip < 0; k++) {
        if (k % 100 == 0) TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(mc_core_next_tick(&mc), 100));
        plant.load_a[3] = k >= 100 && k < 150 ? 9.0f : 2.0f;
        tick();
        mc_core_feed_watchdog(&mc);
        if (k == 140) { /* the premise: reeling at its ceiling, the current between the two */
            TEST_ASSERT_TRUE(plant.i_a[3] > 6.75f && plant.i_a[3] < 2.0f + 800.0f / 77.0f);
            TEST_ASSERT_EQUAL_UINT8(126, out.duty[3]);
        }
        if (telem().fault_flags != 0u) trip = k;
    }
    TEST_ASSERT_EQUAL_HEX32(MC_FAULT_SLACK_WIRE(3), telem().fault_flags);
    TEST_ASSERT_TRUE(trip > 300 && trip < 150 + 300);
}

/* ------------------------------------------------------------ watchdog */

/* Guards: underrun not holding the last point, holding forever, or not
 * being flagged; and a new batch not resuming from that safe-hold. */
static void test_underrun_holds_then_safe_hold_then_resumes(void)
{
    mc_config_t c = mc_config_default();
    mc_telemetry_t t;
    uint8_t last_duty;
    int m;
    start(NULL);
    fill(700.0f);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    ticks(100);
    last_duty = out.duty[0];
    tick(); /* tick 100: past the end */
    t = telem();
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_HOLDING, t.state);
    TEST_ASSERT_EQUAL_FLOAT(700.0f, t.target_force_n[0]);
    TEST_ASSERT_UINT32_WITHIN(2, last_duty, out.duty[0]);
    mc_core_feed_watchdog(&mc);
    ticks((int)c.hold_ticks - 1);
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_HOLDING, telem().state);
    tick();
    t = telem();
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_SAFE_HOLD, t.state);
    TEST_ASSERT_TRUE((t.fault_flags & MC_FLAG_UNDERRUN) != 0u);
    TEST_ASSERT_EQUAL_UINT32(c.hold_ticks + 1u, t.underruns);
    for (m = 0; m < (int)MC_NUM_MOTORS; m++) TEST_ASSERT_EQUAL_UINT8(0, out.duty[m]);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(mc_core_next_tick(&mc) + 2u, 100));
    ticks(3);
    t = telem();
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_RUNNING, t.state);
    TEST_ASSERT_EQUAL_UINT32(0, t.fault_flags);
    TEST_ASSERT_GREATER_THAN(0, out.duty[0]);
}

/* Guards: link silence not ending the drive, or a fed link being dropped.
 * Timeout 30 ticks: fed every 10 ticks it keeps running; silent, it still runs
 * 30 ticks after the last frame and is in safe-hold (flag LINK_LOSS, no drive)
 * at 31, not a tick sooner or later. */
static void test_link_watchdog(void)
{
    mc_config_t c = mc_config_default();
    mc_telemetry_t t;
    int i;
    c.link_timeout_ticks = 30;
    start(&c);
    fill(900.0f);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100)); /* feeds at tick 0 */
    for (i = 0; i < 6; i++) {
        ticks(10);
        mc_core_feed_watchdog(&mc);
    }
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_RUNNING, telem().state); /* tick 59, last fed at 60 */
    ticks(31);                                                 /* ticks 60..90: tick 90 is 30 old */
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_RUNNING, telem().state);
    tick();                                                    /* tick 91: 31 old */
    t = telem();
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_SAFE_HOLD, t.state);
    TEST_ASSERT_TRUE((t.fault_flags & MC_FLAG_LINK_LOSS) != 0u);
    TEST_ASSERT_EQUAL_UINT8(0, out.duty[0]);
}

/* Guards: a commanded safe-hold not stopping the drive at the next tick, a
 * batch sneaking in while it holds, or release not re-enabling batches. */
static void test_commanded_safe_hold(void)
{
    mc_telemetry_t t;
    start(NULL);
    fill(900.0f);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    ticks(10);
    TEST_ASSERT_GREATER_THAN(0, out.duty[0]);
    mc_core_safe_hold(&mc, true);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_ERR_SAFE_HOLD, submit(mc_core_next_tick(&mc) + 1u, 100));
    tick();
    t = telem();
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_SAFE_HOLD, t.state);
    TEST_ASSERT_TRUE((t.fault_flags & MC_FLAG_COMMANDED_HOLD) != 0u);
    TEST_ASSERT_EQUAL_UINT8(0, out.duty[0]);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_ERR_SAFE_HOLD, submit(mc_core_next_tick(&mc) + 1u, 100));
    ticks(200);
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_SAFE_HOLD, telem().state);
    mc_core_safe_hold(&mc, false);
    tick();
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_IDLE, telem().state);
    TEST_ASSERT_EQUAL_UINT32(0, telem().fault_flags);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(mc_core_next_tick(&mc), 100));
    tick();
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_RUNNING, telem().state);
}

/* -------------------------------------------------------------- faults */

/* Guards: a current beyond the sensor's range in the drive direction not
 * latching over-current within overcurrent_ticks, or the drive continuing. */
static void test_overcurrent_at_drive_rail(void)
{
    mc_telemetry_t t;
    start(NULL);
    fill(900.0f);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    ticks(20);
    plant.forced_raw[3] = 4095;
    ticks(3);
    t = telem();
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_FAULT, t.state);
    TEST_ASSERT_EQUAL_HEX32(MC_FAULT_OVERCURRENT(3), t.fault_flags);
    TEST_ASSERT_EQUAL_UINT8(0, out.duty[0]);
    TEST_ASSERT_EQUAL_UINT8(0, out.duty[3]);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_ERR_FAULT, submit(mc_core_next_tick(&mc), 100));
}

/* Guards: a measured over-current inside the sensor range (threshold set
 * below full scale) not latching, or a short spike latching. */
static void test_overcurrent_threshold_and_persistence(void)
{
    mc_config_t c = mc_config_default();
    c.tension_max_n = 1000.0f; /* largest target 15 A */
    c.overcurrent_a = 20.0f;
    start(&c);
    fill(900.0f);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    ticks(20);
    plant.forced_raw[1] = raw_of_amps(25.0f, 1.65f);
    ticks(2);
    plant.forced_raw[1] = -1;
    ticks(5);
    TEST_ASSERT_EQUAL_UINT32(0, telem().fault_flags); /* a 2-tick spike is not a fault */
    plant.forced_raw[1] = raw_of_amps(25.0f, 1.65f);
    ticks(3);
    TEST_ASSERT_EQUAL_HEX32(MC_FAULT_OVERCURRENT(1), telem().fault_flags);
}

/* Guards: a sensor stuck at a rail while not driven (disconnected: reads
 * 0 V) not being reported as a stuck sensor after stuck_ticks. */
static void test_stuck_sensor_when_idle(void)
{
    mc_config_t c = mc_config_default();
    start(NULL);
    plant.forced_raw[2] = 0;
    ticks((int)c.stuck_ticks - 1);
    TEST_ASSERT_EQUAL_UINT32(0, telem().fault_flags);
    tick();
    TEST_ASSERT_EQUAL_HEX32(MC_FAULT_STUCK_SENSOR(2), telem().fault_flags);
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_FAULT, telem().state);
}

/* Guards: the rail opposite to the drive direction being taken as
 * over-current (it cannot be) instead of a stuck sensor. */
static void test_stuck_at_opposite_rail_while_driving(void)
{
    mc_config_t c = mc_config_default();
    start(NULL);
    fill(900.0f);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    ticks(10);
    plant.forced_raw[0] = 0; /* reads -41 A while pulling forward */
    ticks((int)c.stuck_ticks);
    TEST_ASSERT_EQUAL_HEX32(MC_FAULT_STUCK_SENSOR(0), telem().fault_flags);
}

/* Guards: a broken wire (free-spinning winch, no current at high duty) not
 * being detected, or a healthy loop being flagged slack. */
static void test_slack_wire_detected_and_not_false(void)
{
    mc_telemetry_t t;
    int k;
    start(NULL);
    fill(1000.0f);
    plant.broken[4] = true;
    for (k = 0; k < 10 && telem().state != MC_STATE_FAULT; k++) {
        TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(mc_core_next_tick(&mc), 100));
        ticks(100);
    }
    t = telem();
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_FAULT, t.state);
    TEST_ASSERT_EQUAL_HEX32(MC_FAULT_SLACK_WIRE(4), t.fault_flags);
    TEST_ASSERT_LESS_OR_EQUAL(6, k); /* found within 6 s */
    TEST_ASSERT_EQUAL_UINT8(0, out.duty[4]);
}

/* Runs every motor at force_n with motor 4's wire broken from the start, slack_force_n and
 * slack_ticks as given, resubmitting each second; returns the tick count after which the
 * slack bit of motor 4 first shows (-1: not within max_ticks). Fails on any other fault. */
static int slack_trip_ticks(float force_n, float slack_force_n, uint16_t slack_ticks, int max_ticks)
{
    mc_config_t c = mc_config_default();
    int n;
    c.slack_force_n = slack_force_n;
    c.slack_ticks = slack_ticks;
    start(&c);
    fill(force_n);
    plant.broken[4] = true;
    for (n = 0; n < max_ticks; n++) {
        uint32_t f;
        if (n % 100 == 0) TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(mc_core_next_tick(&mc), 100));
        tick();
        f = telem().fault_flags;
        if (f != 0u) {
            TEST_ASSERT_EQUAL_HEX32(MC_FAULT_SLACK_WIRE(4), f); /* the healthy four: duty below 2x */
            return n + 1;
        }
    }
    return -1;
}

/* Invariant: the slack check arms at the configured slack_force_n, not a fixed figure: a break
 * at 150 N commanded (the mock-up's range) is found with slack_force_n 120 and never with 400.
 * Guards: the 400 N arming threshold coming back as a constant (the mock-up's break unseen). */
static void test_slack_check_arms_at_configured_force(void)
{
    TEST_ASSERT_TRUE(slack_trip_ticks(150.0f, 120.0f, 300u, 1000) > 0);
    TEST_ASSERT_EQUAL_INT(-1, slack_trip_ticks(150.0f, 400.0f, 300u, 1000));
    TEST_ASSERT_EQUAL_INT(-1, slack_trip_ticks(150.0f, 150.5f, 300u, 1000)); /* at >=, not > */
    TEST_ASSERT_TRUE(slack_trip_ticks(150.0f, 150.0f, 300u, 1000) > 0);
}

/* Invariant: the slack fault latches exactly slack_ticks after its condition starts, never
 * sooner: the trip moves by exactly the change in slack_ticks, and comes no earlier than
 * slack_ticks after the batch started. Guards: the persistence count ignoring the
 * configuration (a fixed 300) or being off by more than a tick. */
static void test_slack_check_trips_after_configured_time(void)
{
    int short_trip = slack_trip_ticks(150.0f, 120.0f, 50u, 1000);
    int long_trip = slack_trip_ticks(150.0f, 120.0f, 250u, 1000);
    TEST_ASSERT_TRUE(short_trip >= 50 && short_trip <= 50 + 10); /* arms within 10 ticks of the break */
    TEST_ASSERT_EQUAL_INT(200, long_trip - short_trip);
    TEST_ASSERT_EQUAL_INT(short_trip + 5949, slack_trip_ticks(150.0f, 120.0f, 5999u, 7000));
}

/* Guards: clear_faults not returning to IDLE, or hiding a fault that is
 * still present (it must latch again). */
static void test_clear_faults(void)
{
    mc_config_t c = mc_config_default();
    start(NULL);
    plant.forced_raw[2] = 4095;
    ticks((int)c.stuck_ticks);
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_FAULT, telem().state);
    plant.forced_raw[2] = -1;
    mc_core_clear_faults(&mc);
    tick();
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_IDLE, telem().state);
    TEST_ASSERT_EQUAL_UINT32(0, telem().fault_flags);
    plant.forced_raw[2] = 4095;
    mc_core_clear_faults(&mc);
    ticks((int)c.stuck_ticks);
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_FAULT, telem().state);
}

/* Invariant: the operator's clear is refused while a stuck sensor still reads its rail
 * (nothing cleared, still FAULT), and accepted once the reading is back in range.
 * Guards: a clear that hides a fault whose cause is present (the core would leave FAULT
 * for at least stuck_ticks with a dead sensor), or one that is never accepted. */
static void test_request_clear_refused_while_sensor_at_rail(void)
{
    mc_config_t c = mc_config_default();
    start(NULL);
    plant.forced_raw[2] = 4095;
    ticks((int)c.stuck_ticks);
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_FAULT, telem().state);
    TEST_ASSERT_EQUAL_HEX32(MC_FAULT_STUCK_SENSOR(2), mc_core_fault_causes(&mc));
    TEST_ASSERT_EQUAL_INT(MC_CLEAR_ERR_PERSISTS, mc_core_request_clear_faults(&mc));
    tick();
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_FAULT, telem().state);
    TEST_ASSERT_EQUAL_HEX32(MC_FAULT_STUCK_SENSOR(2), telem().fault_flags);
    plant.forced_raw[2] = -1;
    tick();
    TEST_ASSERT_EQUAL_HEX32(0, mc_core_fault_causes(&mc));
    TEST_ASSERT_EQUAL_INT(MC_CLEAR_OK, mc_core_request_clear_faults(&mc));
    tick();
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_IDLE, telem().state);
    TEST_ASSERT_EQUAL_UINT32(0, telem().fault_flags);
}

/* Invariant: an over-current's cause persists while current still flows with nothing
 * driving (a bridge still conducting: the filtered current at or above overcurrent_a) or
 * its sensor reads a rail; once the current is gone the clear is accepted. Guards: the
 * over-current check looking at the wrong motor, or at the drive (zero in FAULT). */
static void test_request_clear_refused_while_overcurrent_flows(void)
{
    mc_config_t c = mc_config_default();
    c.tension_max_n = 1000.0f;
    c.overcurrent_a = 20.0f;
    start(&c);
    fill(900.0f);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    ticks(20);
    plant.forced_raw[1] = raw_of_amps(25.0f, 1.65f);   /* 25 A with the bridge off from here */
    ticks(150);                                        /* the 1 s filter settles at 25 A */
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_FAULT, telem().state);
    TEST_ASSERT_EQUAL_UINT8(0, telem().duty[1]);
    TEST_ASSERT_EQUAL_HEX32(MC_FAULT_OVERCURRENT(1), mc_core_fault_causes(&mc));
    TEST_ASSERT_EQUAL_INT(MC_CLEAR_ERR_PERSISTS, mc_core_request_clear_faults(&mc));
    plant.forced_raw[1] = 4095;                        /* the sensor at a rail: still persists */
    ticks(2);
    TEST_ASSERT_EQUAL_HEX32(MC_FAULT_OVERCURRENT(1), mc_core_fault_causes(&mc)); /* not a stuck sensor: none latched */
    plant.forced_raw[1] = -1;                          /* no current any more */
    ticks(150);
    TEST_ASSERT_EQUAL_HEX32(0, mc_core_fault_causes(&mc));
    TEST_ASSERT_EQUAL_INT(MC_CLEAR_OK, mc_core_request_clear_faults(&mc));
    tick();
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_IDLE, telem().state);
}

/* Invariant: a slack wire never counts as persisting (it shows only while pulled), so its
 * clear is accepted; and no clear is taken while driving (the fault counters keep counting).
 * Guards: a slack fault that can never be cleared without a reboot, or a clear mid-run
 * resetting a slack or over-current count that is about to latch. */
static void test_request_clear_slack_accepted_busy_while_driving(void)
{
    start(NULL);
    fill(900.0f);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    ticks(5);
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_RUNNING, telem().state);
    TEST_ASSERT_EQUAL_INT(MC_CLEAR_ERR_BUSY, mc_core_request_clear_faults(&mc));
    TEST_ASSERT_EQUAL_INT(MC_CLEAR_ERR_NULL, mc_core_request_clear_faults(NULL));
    TEST_ASSERT_TRUE(slack_trip_ticks(150.0f, 120.0f, 50u, 1000) > 0);  /* wire 5 broken, latched */
    tick();
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_FAULT, telem().state);
    TEST_ASSERT_EQUAL_HEX32(0, mc_core_fault_causes(&mc));
    TEST_ASSERT_EQUAL_INT(MC_CLEAR_OK, mc_core_request_clear_faults(&mc));
    tick();
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_IDLE, telem().state);
    TEST_ASSERT_EQUAL_UINT32(0, telem().fault_flags);
}

/* ------------------------------------------------- sensors and storage */

/* Guards: zero calibration ignored, applied while driving, or from an
 * unfilled filter; a sensor offset of 50 mV (1.25 A) must read 0 after it. */
static void test_zero_calibration(void)
{
    start(NULL);
    plant.zero_v = 1.70f;
    ticks(100);
    TEST_ASSERT_FLOAT_WITHIN(0.05f, 1.25f, telem().current_a[0]);
    mc_core_calibrate_zero(&mc);
    ticks(2);
    TEST_ASSERT_FLOAT_WITHIN(0.05f, 0.0f, telem().current_a[0]);
    TEST_ASSERT_FLOAT_WITHIN(0.05f, 0.0f, telem().current_a[4]);
}

/* Guards: a corrupt table image being installed, or a good one installed
 * under a running loop (it must wait for a tick without drive). */
static void test_adc_table_load(void)
{
    adc_lut_t lut;
    uint8_t img[ADC_LUT_IMAGE_BYTES];
    uint16_t knot_before;
    start(NULL);
    knot_before = mc.lut.knot[64];
    TEST_ASSERT_EQUAL_INT(ADC_LUT_OK, adc_lut_init_linear(&lut, 3.0f));
    TEST_ASSERT_EQUAL_INT(ADC_LUT_OK, adc_lut_serialise(&lut, img, sizeof img));
    img[20] ^= 1u;
    TEST_ASSERT_EQUAL_INT(ADC_LUT_ERR_CHECKSUM, mc_core_load_adc_table(&mc, img, sizeof img));
    tick();
    TEST_ASSERT_EQUAL_UINT16(knot_before, mc.lut.knot[64]);
    img[20] ^= 1u;
    fill(600.0f);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(mc_core_next_tick(&mc), 10));
    tick();
    TEST_ASSERT_EQUAL_INT(ADC_LUT_OK, mc_core_load_adc_table(&mc, img, sizeof img));
    tick();
    TEST_ASSERT_EQUAL_UINT16(knot_before, mc.lut.knot[64]); /* still running */
    mc_core_safe_hold(&mc, true);
    ticks(2);
    TEST_ASSERT_EQUAL_UINT16(lut.knot[64], mc.lut.knot[64]);
}

/* Guards: the weak HAL defaults not linking or not giving a quiet
 * (zero-current, no storage) board; run_tick must advance the core. (The output
 * stage is this suite's own: mc_hal_write_outputs below, as a board's.) */
static void test_run_tick_with_default_hal(void)
{
    uint8_t buf[4];
    size_t len = 0;
    start(NULL);
    mc_core_run_tick(&mc);
    mc_core_run_tick(&mc);
    TEST_ASSERT_EQUAL_UINT32(2, mc_core_next_tick(&mc));
    TEST_ASSERT_FLOAT_WITHIN(0.05f, 0.0f, telem().current_a[0]);
    TEST_ASSERT_FALSE(mc_hal_storage_load(buf, sizeof buf, &len));
    TEST_ASSERT_EQUAL_INT(ADC_LUT_ERR_IMAGE_LENGTH, mc_core_load_adc_table_from_storage(&mc));
    TEST_ASSERT_TRUE(mc_hal_micros() < mc_hal_micros());
}

/* Guards: telemetry disagreeing with the outputs of the tick it reports. */
static void test_telemetry_matches_outputs(void)
{
    mc_telemetry_t t;
    int m;
    start(NULL);
    fill(1200.0f);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    ticks(37);
    t = telem();
    TEST_ASSERT_EQUAL_UINT32(36, t.tick);
    TEST_ASSERT_EQUAL_UINT16(36, t.batch_index);
    TEST_ASSERT_TRUE((mc.telem_seq & 1u) == 0u);
    for (m = 0; m < (int)MC_NUM_MOTORS; m++) {
        TEST_ASSERT_EQUAL_UINT8(out.duty[m], t.duty[m]);
        TEST_ASSERT_EQUAL_INT8(out.direction[m], t.direction[m]);
        TEST_ASSERT_EQUAL_FLOAT(1200.0f, t.target_force_n[m]);
    }
}

/* Guards: the uint32 tick counter wrapping (after 497 days) breaking start
 * tick validation, batch switching or the watchdog. */
static void test_tick_wrap(void)
{
    start(NULL);
    mc.tick = 0xFFFFFFF0u;
    mc.feed_tick = mc.tick;
    fill(700.0f);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_ERR_START_PAST, submit(0xFFFFFFEFu, 100));
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0xFFFFFFF8u, 100));
    ticks(8);
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_IDLE, telem().state);
    tick();
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_RUNNING, telem().state);
    TEST_ASSERT_EQUAL_UINT16(0, telem().batch_index);
    ticks(50); /* across the wrap */
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_RUNNING, telem().state);
    TEST_ASSERT_EQUAL_UINT16(50, telem().batch_index);
    TEST_ASSERT_EQUAL_UINT32(0x2Au, telem().tick);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(60u, 100));
    ticks(18); /* ticks 43..60 */
    TEST_ASSERT_EQUAL_UINT16(0, telem().batch_index); /* the new batch took over at tick 60 */
    TEST_ASSERT_EQUAL_UINT32(60u, telem().tick);
}

/* Guards: a waiting batch not being superseded by a later plan that starts
 * no later, or being superseded by one that starts later (a gap). */
static void test_waiting_batch_replaced_only_by_earlier_start(void)
{
    start(NULL);
    fill(500.0f);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    tick();
    fill(900.0f);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(80, 100));
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_ERR_BUSY, submit(81, 100));
    fill(1300.0f);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(40, 100));
    ticks(39); /* ticks 1..39 */
    TEST_ASSERT_EQUAL_FLOAT(500.0f, telem().target_force_n[0]);
    tick();
    TEST_ASSERT_EQUAL_FLOAT(1300.0f, telem().target_force_n[0]);
    ticks(60);
    TEST_ASSERT_EQUAL_FLOAT(1300.0f, telem().target_force_n[0]); /* the 900 N plan never ran */
}

/* Guards: a batch arriving while HOLDING after an underrun not resuming
 * the drive (or counting as a safe-hold exit). */
static void test_resume_from_holding(void)
{
    start(NULL);
    fill(700.0f);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    ticks(60);
    mc_core_feed_watchdog(&mc); /* a heartbeat: only the batch stream stops */
    ticks(50);
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_HOLDING, telem().state);
    fill(750.0f);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(mc_core_next_tick(&mc), 100));
    tick();
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_RUNNING, telem().state);
    TEST_ASSERT_EQUAL_FLOAT(750.0f, telem().target_force_n[3]);
    TEST_ASSERT_EQUAL_UINT32(10, telem().underruns);
    TEST_ASSERT_EQUAL_UINT32(0, telem().fault_flags);
}

/* ------------------------------------------- sensorless speed and length */

/* The told model's wire speed per ampere of back-EMF current (R / Ke x r / G): in the test
 * plant the drum's speed is bemf_a of it (I = dir x duty x k_pwm - bemf_a, and the model's
 * V / R is duty x k_pwm). */
static float told_m_s_per_a(void)
{
    const mc_config_t c = mc_config_default();
    return c.armature_r_ohm[0] / c.back_emf_v_s_per_rad[0] * c.drum_radius_m / c.gear_ratio;
}

/* Runs n ticks, summing each tick's telemetry speed of every motor (m/s x ticks) into sum. */
static void ticks_summing_speed(int n, double sum[MC_NUM_MOTORS])
{
    int m;
    while (n-- > 0) {
        mc_telemetry_t t;
        tick();
        t = telem();
        for (m = 0; m < (int)MC_NUM_MOTORS; m++) sum[m] += (double)t.line_speed_m_s[m];
    }
}

/* Guards: the speed estimate not being (V - I R) / Ke x r / G of its own winch's R and Ke
 * (a shared R or Ke, the filtered current, r and G swapped), not reeling-in positive, or
 * clamped to the drive's sign. */
static void test_speed_estimate_per_winch_in_telemetry(void)
{
    mc_config_t c = mc_config_default();
    const float b = told_m_s_per_a();
    mc_telemetry_t t;
    c.back_emf_v_s_per_rad[3] *= 2.0f; /* half the speed for the same back-EMF current */
    c.armature_r_ohm[4] *= 1.1f;       /* 10 % of the 17.6 A target counted as IR drop, not speed */
    start(&c);
    plant.bemf_a[0] = 3.0f;
    plant.bemf_a[2] = 1.5f;
    plant.bemf_a[3] = 3.0f;
    plant.bemf_a[4] = 3.0f;
    fill(1200.0f); /* 2 + 1200 / 77 = 17.58 A */
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    ticks(60);
    t = telem();
    TEST_ASSERT_FLOAT_WITHIN(0.03e-3f, 3.0f * b, t.line_speed_m_s[0]);     /* ADC step: 0.02 A */
    TEST_ASSERT_FLOAT_WITHIN(0.03e-3f, 0.0f, t.line_speed_m_s[1]);
    TEST_ASSERT_FLOAT_WITHIN(0.03e-3f, 1.5f * b, t.line_speed_m_s[2]);
    TEST_ASSERT_FLOAT_WITHIN(0.02e-3f, 1.5f * b, t.line_speed_m_s[3]);
    TEST_ASSERT_FLOAT_WITHIN(0.04e-3f, (3.0f - 0.1f * 17.58f) * b, t.line_speed_m_s[4]);
    /* more current than the drive explains: the drum runs against it (a rotor coasting out) */
    plant.bemf_a[0] = -4.0f;
    ticks(5);
    TEST_ASSERT_FLOAT_WITHIN(0.03e-3f, -4.0f * b, telem().line_speed_m_s[0]);
}

/* Guards: a pay-out speed not negative, or not independent of the drive: the estimate follows
 * the drum (its back-EMF current) whatever duty drives it. */
static void test_speed_estimate_pay_out(void)
{
    const float b = told_m_s_per_a();
    mc_telemetry_t t;
    start(NULL);
    plant.bemf_a[1] = -5.0f; /* the back-EMF of a drum paying out reduces the reverse current */
    plant.bemf_a[2] = -2.0f;
    fill(-770.0f);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    ticks(60);
    t = telem();
    TEST_ASSERT_EQUAL_INT8(MOTOR_DIR_PAY_OUT, t.direction[1]);
    TEST_ASSERT_FLOAT_WITHIN(0.03e-3f, -5.0f * b, t.line_speed_m_s[1]);
    TEST_ASSERT_FLOAT_WITHIN(0.03e-3f, -2.0f * b, t.line_speed_m_s[2]);
    TEST_ASSERT_FLOAT_WITHIN(0.03e-3f, 0.0f, t.line_speed_m_s[0]);
}

/* Guards: a self-locking winch without drive reported moving: at F = 0, in safe-hold and idle
 * the speed is exactly 0 and the length does not change while the sensor shows less than the
 * coast threshold (1 A: its noise and zero error);
 * and the first driven tick still reports the drive before it (none: 0). */
static void test_speed_zero_without_drive(void)
{
    mc_telemetry_t t;
    float paid;
    int m;
    start(NULL);
    for (m = 0; m < (int)MC_NUM_MOTORS; m++) plant.bemf_a[m] = -0.9f; /* reads +0.9 A undriven: below the coast threshold */
    ticks(20);                                                           /* idle */
    t = telem();
    for (m = 0; m < (int)MC_NUM_MOTORS; m++) {
        TEST_ASSERT_EQUAL_FLOAT(0.0f, t.line_speed_m_s[m]);
        TEST_ASSERT_EQUAL_FLOAT(0.0f, t.paid_out_m[m]);
    }
    fill(-770.0f);
    batch[0][0] = 0.0f; /* motor 0 holds for the whole batch */
    for (m = 1; m < (int)MC_BATCH_POINTS; m++) batch[m][0] = 0.0f;
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(mc_core_next_tick(&mc), 100));
    tick();
    t = telem();
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_RUNNING, t.state);
    TEST_ASSERT_EQUAL_FLOAT(0.0f, t.line_speed_m_s[1]); /* measured under the idle tick's no drive */
    tick();
    TEST_ASSERT_TRUE(telem().line_speed_m_s[1] < 0.0f);  /* now under this batch's pay-out */
    ticks(30);
    t = telem();
    TEST_ASSERT_EQUAL_FLOAT(0.0f, t.line_speed_m_s[0]);
    TEST_ASSERT_EQUAL_FLOAT(0.0f, t.paid_out_m[0]);
    paid = t.paid_out_m[1];
    TEST_ASSERT_TRUE(paid > 0.0f);
    mc_core_safe_hold(&mc, true);
    ticks(2); /* the hold's tick still reads the pay-out before it */
    paid = telem().paid_out_m[1];
    ticks(50);
    t = telem();
    TEST_ASSERT_EQUAL_FLOAT(0.0f, t.line_speed_m_s[1]);
    TEST_ASSERT_EQUAL_FLOAT(paid, t.paid_out_m[1]);
}

/* Guards: the paid-out length not being the running sum of -speed x 10 ms of the speeds
 * telemetry reported (a sign error, another tick length, a tick left out or counted twice),
 * or being reset by a configuration change (it counts since the controller's start). */
static void test_paid_out_integrates_reported_speed(void)
{
    double sum[MC_NUM_MOTORS] = {0};
    mc_config_t c;
    mc_telemetry_t t;
    int m;
    start(NULL);
    plant.bemf_a[0] = 3.0f;
    plant.bemf_a[1] = -5.0f;
    plant.bemf_a[2] = -1.0f;
    fill(900.0f);
    for (m = 0; m < (int)MC_BATCH_POINTS; m++) {
        batch[m][1] = -900.0f;
        batch[m][2] = m % 2 ? -600.0f : 600.0f; /* alternating: out, then in-or-locked */
    }
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    ticks_summing_speed(100, sum);
    t = telem();
    for (m = 0; m < 3; m++)
        TEST_ASSERT_FLOAT_WITHIN(1e-7f, (float)(-sum[m] * 0.01), t.paid_out_m[m]);
    TEST_ASSERT_TRUE(t.paid_out_m[0] < -1e-4f); /* reeled in: the wire got shorter */
    TEST_ASSERT_TRUE(t.paid_out_m[1] > 4e-4f);  /* ~5.9 mm/s x 1 s out */
    /* a new configuration (after the batch, no drive) keeps the lengths */
    for (m = 0; m < (int)MC_NUM_MOTORS; m++) plant.bemf_a[m] = 0.0f; /* the drums stop */
    ticks_summing_speed(60, sum); /* underrun hold, then safe-hold */
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_SAFE_HOLD, telem().state);
    t = telem();
    mc_core_get_config(&mc, &c);
    c.back_emf_v_s_per_rad[1] = 0.02f;
    TEST_ASSERT_EQUAL_INT(MC_CONFIG_OK, mc_core_set_config(&mc, &c));
    ticks_summing_speed(3, sum);
    TEST_ASSERT_EQUAL_FLOAT(0.02f, mc.cfg.back_emf_v_s_per_rad[1]);
    for (m = 0; m < 3; m++) TEST_ASSERT_EQUAL_FLOAT(t.paid_out_m[m], telem().paid_out_m[m]);
}

/* Guards: the length losing precision or wrapping over a long run: 2 h of slow pay-out across
 * the uint32 tick wrap (720000 ticks of ~3 um) equals the sum of the reported speeds to 0.1 mm,
 * where a float sum of the steps could be up to 0.09 m off (2 m carries an ulp of 0.24 um: 8 % of a
 * step). Kept to 2 h so the QEMU runs stay short (the 10^6-step sum is in test_motor_model). */
static void test_paid_out_long_run_across_tick_wrap(void)
{
    double sum[MC_NUM_MOTORS] = {0};
    uint32_t k;
    mc_telemetry_t t;
    start(NULL);
    mc.tick = 0xFFFFFFFFu - 360000u; /* the wrap half-way */
    mc.feed_tick = mc.tick;
    plant.bemf_a[1] = -0.25f; /* ~0.3 mm/s: 2 h pays out ~2.1 m */
    fill(-500.0f);
    for (k = 0; k < 7200u; k++) {
        TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(mc_core_next_tick(&mc), 100));
        mc_core_feed_watchdog(&mc);
        ticks_summing_speed(100, sum);
    }
    t = telem();
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_RUNNING, t.state);
    TEST_ASSERT_TRUE(t.tick < 400000u); /* it did wrap */
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, (float)(-sum[1] * 0.01), t.paid_out_m[1]);
    TEST_ASSERT_TRUE(t.paid_out_m[1] > 1.5f);
}

/* Guards: mc_core_init leaving a byte of the core (a new speed or length field) to chance. */
static void test_init_defines_every_byte(void)
{
    ASSERT_INIT_DEFINES_EVERY_BYTE(mc_core_t, TEST_ASSERT_EQUAL_INT(MC_CONFIG_OK, mc_core_init(x, NULL)));
}

/* Guards: the speed figures not validated: each winch's R and Ke finite (NON_FINITE), positive
 * (WINCH), the shared supply, drum radius and gear ratio likewise, payout_n_per_m_s > 0, and the
 * largest speed a winch could estimate (full duty plus the sensor's widest reading of I R) at most
 * 100 m/s on both sides of the edge; each winch checked, not only the first. */
static void test_config_speed_fields_validated(void)
{
    const mc_config_t d = mc_config_default();
    mc_config_t c;
    int m;
    for (m = 0; m < (int)MC_NUM_MOTORS; m++) {
        c = d; c.armature_r_ohm[m] = NAN;          TEST_ASSERT_EQUAL_INT(MC_CONFIG_ERR_NON_FINITE, mc_config_validate(&c));
        c = d; c.back_emf_v_s_per_rad[m] = INFINITY; TEST_ASSERT_EQUAL_INT(MC_CONFIG_ERR_NON_FINITE, mc_config_validate(&c));
        c = d; c.armature_r_ohm[m] = 0.0f;         TEST_ASSERT_EQUAL_INT(MC_CONFIG_ERR_WINCH, mc_config_validate(&c));
        c = d; c.back_emf_v_s_per_rad[m] = -0.01f; TEST_ASSERT_EQUAL_INT(MC_CONFIG_ERR_WINCH, mc_config_validate(&c));
        c = d; c.back_emf_v_s_per_rad[m] = 2.3e-5f; TEST_ASSERT_EQUAL_INT(MC_CONFIG_OK, mc_config_validate(&c));    /* ~97 m/s */
        c = d; c.back_emf_v_s_per_rad[m] = 2.2e-5f; TEST_ASSERT_EQUAL_INT(MC_CONFIG_ERR_WINCH, mc_config_validate(&c)); /* ~101 m/s */
    }
    c = d; c.supply_v = NAN;          TEST_ASSERT_EQUAL_INT(MC_CONFIG_ERR_NON_FINITE, mc_config_validate(&c));
    c = d; c.drum_radius_m = INFINITY; TEST_ASSERT_EQUAL_INT(MC_CONFIG_ERR_NON_FINITE, mc_config_validate(&c));
    c = d; c.gear_ratio = NAN;        TEST_ASSERT_EQUAL_INT(MC_CONFIG_ERR_NON_FINITE, mc_config_validate(&c));
    c = d; c.payout_n_per_m_s = NAN;  TEST_ASSERT_EQUAL_INT(MC_CONFIG_ERR_NON_FINITE, mc_config_validate(&c));
    c = d; c.supply_v = 0.0f;         TEST_ASSERT_EQUAL_INT(MC_CONFIG_ERR_WINCH, mc_config_validate(&c));
    c = d; c.drum_radius_m = -1.0f;   TEST_ASSERT_EQUAL_INT(MC_CONFIG_ERR_WINCH, mc_config_validate(&c));
    c = d; c.gear_ratio = 0.0f;       TEST_ASSERT_EQUAL_INT(MC_CONFIG_ERR_WINCH, mc_config_validate(&c));
    c = d; c.payout_n_per_m_s = 0.0f; TEST_ASSERT_EQUAL_INT(MC_CONFIG_ERR_WINCH, mc_config_validate(&c));
    c = d; c.payout_n_per_m_s = -1.0f; TEST_ASSERT_EQUAL_INT(MC_CONFIG_ERR_WINCH, mc_config_validate(&c));
    c = d; c.payout_n_per_m_s = 1e-30f; TEST_ASSERT_EQUAL_INT(MC_CONFIG_OK, mc_config_validate(&c));
    /* the sensor's reach counts: a less sensitive sensor reads more amperes of I R drop */
    c = d; c.back_emf_v_s_per_rad[0] = 3.0e-5f; TEST_ASSERT_EQUAL_INT(MC_CONFIG_OK, mc_config_validate(&c));
    c.sensitivity_v_per_a = 0.02f;             TEST_ASSERT_EQUAL_INT(MC_CONFIG_ERR_WINCH, mc_config_validate(&c));
}

/* Guards: the speed defaults drifting from full_scale.toml ([winch] and the told R) and
 * [planner] payout_n_per_m_s. */
static void test_config_speed_defaults_match_rig(void)
{
    const mc_config_t c = mc_config_default();
    int m;
    TEST_ASSERT_EQUAL_FLOAT(12.0f, c.supply_v);
    TEST_ASSERT_EQUAL_FLOAT(0.0127f, c.drum_radius_m);
    TEST_ASSERT_EQUAL_FLOAT(153.0f, c.gear_ratio);
    TEST_ASSERT_EQUAL_FLOAT(52000.0f, c.payout_n_per_m_s);
    for (m = 0; m < (int)MC_NUM_MOTORS; m++) {
        TEST_ASSERT_FLOAT_WITHIN(1e-6f, 12.0f / (255.0f * 0.2606f), c.armature_r_ohm[m]);
        TEST_ASSERT_EQUAL_FLOAT(0.0128f, c.back_emf_v_s_per_rad[m]);
    }
}

/* ------------------------------------------ each rule at its exact limit, on both sides */

/* The current the core reads from raw count `raw` on motor m: the sense stage's own table and
 * sensor arithmetic, so a threshold set to it is met exactly (not within a rounding). */
static float amps_at_raw(int m, uint16_t raw)
{
    return current_sensor_amps(&mc.motor[m].sensor, (float)adc_lut_apply(&mc.lut, raw) * ADC_LUT_UNIT_V);
}

/* Invariant: a reading of exactly the target's current is a taut wire: it restarts the count.
 * A broken wire under the set-point whose target current is exactly what raw 3040 (~20 A) reads
 * counts 29 ticks, reads exactly that for one tick, then nothing again: it latches 40 counted
 * ticks later, not 11. Guards: > for >= (equal is taut too). */
static void test_slack_count_restarted_by_exactly_the_target_current(void)
{
    const uint16_t r = 3040u;
    mc_config_t c = mc_config_default();
    float meas, f;
    int k;
    start(NULL);
    meas = amps_at_raw(4, r);
    f = (meas - c.stall_current_a) * c.k_tau_n_per_a;
    for (k = 0; k < 64 && motor_model_target(&mc.model, f).current_a != meas; k++)
        f = nextafterf(f, motor_model_target(&mc.model, f).current_a < meas ? INFINITY : -INFINITY);
    TEST_ASSERT_TRUE(motor_model_target(&mc.model, f).current_a == meas); /* the premise, exactly */
    c.slack_ticks = 40u;
    start(&c);
    fill(f);
    plant.broken[4] = true;
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    ticks(30);
    plant.forced_raw[4] = (int)r;
    tick();
    plant.forced_raw[4] = -1;
    ticks(39);
    TEST_ASSERT_EQUAL_UINT32(0, telem().fault_flags);
    tick();
    TEST_ASSERT_EQUAL_HEX32(MC_FAULT_SLACK_WIRE(4), telem().fault_flags);
}

/* Invariant: every float field of the configuration is checked for NaN and both infinities
 * first, whatever later check it would also fail (MC_CONFIG_ERR_NON_FINITE names it).
 * Guards: a field dropped from the finite check (then NaN passes the range checks that NaN
 * fails silently, e.g. a NaN ratio or slack current read as a valid threshold). */
static void test_config_every_float_field_checked_finite(void)
{
    static const size_t fields[] = {
        offsetof(mc_config_t, k_tau_n_per_a), offsetof(mc_config_t, stall_current_a),
        offsetof(mc_config_t, k_pwm_a_per_step), offsetof(mc_config_t, max_current_a),
        offsetof(mc_config_t, tension_max_n), offsetof(mc_config_t, kp), offsetof(mc_config_t, ki),
        offsetof(mc_config_t, integral_clamp), offsetof(mc_config_t, sensitivity_v_per_a),
        offsetof(mc_config_t, sensor_supply_v), offsetof(mc_config_t, overcurrent_a),
        offsetof(mc_config_t, slack_force_n), offsetof(mc_config_t, slack_current_a),
        offsetof(mc_config_t, slack_reel_current_ratio)};
    const float bad[3] = {NAN, INFINITY, -INFINITY};
    size_t k, b;
    for (k = 0; k < sizeof fields / sizeof fields[0]; k++)
        for (b = 0; b < 3; b++) {
            mc_config_t c = mc_config_default();
            float v = bad[b];
            memcpy((char *)&c + fields[k], &v, sizeof v);
            TEST_ASSERT_EQUAL_INT_MESSAGE(MC_CONFIG_ERR_NON_FINITE, mc_config_validate(&c), "a float field");
        }
}

/* Invariant: each range the validation names holds at its bound and fails one step past it
 * (the next float, or the next integer): windows 1..MOVING_AVG_MAX_WINDOW, tick counts from 1
 * (hold_ticks from 0), over-current strictly above the largest target current, slack force
 * 0..tension_max_n, slack current strictly above the stall current, ratio > 0, gains and clamp
 * >= 0, the rail margin below half the ADC range. Guards: a bound moved by one (> for >=), or
 * a field the core hands its sub-models (model_of, sensor_of, pi_of) lost on the way. */
static void test_config_bounds_on_both_sides(void)
{
    const mc_config_t d = mc_config_default();
    const float largest_a = d.stall_current_a + d.tension_max_n / d.k_tau_n_per_a;
    mc_config_t c;
    c = d; c.filter_window = 1u;                    TEST_ASSERT_EQUAL_INT(MC_CONFIG_OK, mc_config_validate(&c));
    c = d; c.filter_window = MOVING_AVG_MAX_WINDOW; TEST_ASSERT_EQUAL_INT(MC_CONFIG_OK, mc_config_validate(&c));
    c = d; c.link_timeout_ticks = 1u;               TEST_ASSERT_EQUAL_INT(MC_CONFIG_OK, mc_config_validate(&c));
    c = d; c.max_lead_ticks = 1u;                   TEST_ASSERT_EQUAL_INT(MC_CONFIG_OK, mc_config_validate(&c));
    c = d; c.max_lead_ticks = 0u;                   TEST_ASSERT_EQUAL_INT(MC_CONFIG_ERR_TIMING, mc_config_validate(&c));
    c = d; c.overcurrent_ticks = 1u;                TEST_ASSERT_EQUAL_INT(MC_CONFIG_OK, mc_config_validate(&c));
    c = d; c.overcurrent_ticks = 0u;                TEST_ASSERT_EQUAL_INT(MC_CONFIG_ERR_TIMING, mc_config_validate(&c));
    c = d; c.stuck_ticks = 1u;                      TEST_ASSERT_EQUAL_INT(MC_CONFIG_OK, mc_config_validate(&c));
    c = d; c.stuck_ticks = 0u;                      TEST_ASSERT_EQUAL_INT(MC_CONFIG_ERR_TIMING, mc_config_validate(&c));
    c = d; c.slack_ticks = 1u;                      TEST_ASSERT_EQUAL_INT(MC_CONFIG_OK, mc_config_validate(&c));
    c = d; c.hold_ticks = 0u;                       TEST_ASSERT_EQUAL_INT(MC_CONFIG_OK, mc_config_validate(&c));
    c = d; c.overcurrent_a = largest_a;             TEST_ASSERT_EQUAL_INT(MC_CONFIG_ERR_FAULTS, mc_config_validate(&c));
    c = d; c.overcurrent_a = nextafterf(largest_a, INFINITY);
    TEST_ASSERT_EQUAL_INT(MC_CONFIG_OK, mc_config_validate(&c));
    c = d; c.slack_force_n = 0.0f;                  TEST_ASSERT_EQUAL_INT(MC_CONFIG_OK, mc_config_validate(&c));
    c = d; c.slack_force_n = -FLT_MIN;              TEST_ASSERT_EQUAL_INT(MC_CONFIG_ERR_FAULTS, mc_config_validate(&c));
    c = d; c.slack_force_n = nextafterf(d.tension_max_n, INFINITY);
    TEST_ASSERT_EQUAL_INT(MC_CONFIG_ERR_FAULTS, mc_config_validate(&c));
    c = d; c.slack_current_a = nextafterf(d.stall_current_a, INFINITY);
    TEST_ASSERT_EQUAL_INT(MC_CONFIG_OK, mc_config_validate(&c));
    c = d; c.slack_current_a = 1.0f;                TEST_ASSERT_EQUAL_INT(MC_CONFIG_ERR_FAULTS, mc_config_validate(&c));
    c = d; c.slack_reel_current_ratio = FLT_MIN;    TEST_ASSERT_EQUAL_INT(MC_CONFIG_OK, mc_config_validate(&c));
    c = d; c.slack_reel_current_ratio = -1.0f;      TEST_ASSERT_EQUAL_INT(MC_CONFIG_ERR_FAULTS, mc_config_validate(&c));
    c = d; c.kp = 0.0f; c.ki = 0.0f; c.integral_clamp = 0.0f;
    TEST_ASSERT_EQUAL_INT(MC_CONFIG_OK, mc_config_validate(&c));
    c = d; c.ki = -FLT_MIN;                         TEST_ASSERT_EQUAL_INT(MC_CONFIG_ERR_CONTROL, mc_config_validate(&c));
    c = d; c.integral_clamp = -FLT_MIN;             TEST_ASSERT_EQUAL_INT(MC_CONFIG_ERR_CONTROL, mc_config_validate(&c));
    /* The winch: duty_max 1 works; a table whose largest force needs more than max_current_a does not. */
    c = d; c.duty_max = 1u;                         TEST_ASSERT_EQUAL_INT(MC_CONFIG_OK, mc_config_validate(&c));
    c = d; c.max_current_a = nextafterf(largest_a, 0.0f);
    TEST_ASSERT_EQUAL_INT(MC_CONFIG_ERR_WINCH, mc_config_validate(&c));
    c = d; c.stall_current_a = -FLT_MIN;            TEST_ASSERT_EQUAL_INT(MC_CONFIG_ERR_WINCH, mc_config_validate(&c));
    c = d; c.k_pwm_a_per_step = 0.0f;               TEST_ASSERT_EQUAL_INT(MC_CONFIG_ERR_WINCH, mc_config_validate(&c));
    /* The sensor: a margin of (adc_max - 1) / 2 still leaves a reading between the rails. */
    c = d; c.rail_margin_counts = 2047u;            TEST_ASSERT_EQUAL_INT(MC_CONFIG_OK, mc_config_validate(&c));
    c = d; c.rail_margin_counts = 2048u;            TEST_ASSERT_EQUAL_INT(MC_CONFIG_ERR_SENSOR, mc_config_validate(&c));
    c = d; c.adc_max = 254u;                        TEST_ASSERT_EQUAL_INT(MC_CONFIG_ERR_SENSOR, mc_config_validate(&c));
    c = d; c.sensor_supply_v = 6.6f;                TEST_ASSERT_EQUAL_INT(MC_CONFIG_ERR_SENSOR, mc_config_validate(&c));
    /* The first reason found: a NaN before a zero window, a zero window before a zero timeout. */
    c = d; c.filter_window = 0u; c.kp = NAN;        TEST_ASSERT_EQUAL_INT(MC_CONFIG_ERR_NON_FINITE, mc_config_validate(&c));
    c = d; c.filter_window = 0u; c.link_timeout_ticks = 0u;
    TEST_ASSERT_EQUAL_INT(MC_CONFIG_ERR_CONTROL, mc_config_validate(&c));
}

/* Invariant: a fresh core (NULL: the default configuration) reads as IDLE at tick 0 with no
 * batch (batch_index MC_NO_INDEX) and no fault before its first tick, and drives nothing at
 * its first. Guards: init leaving the telemetry's "no batch" marker at index 0. */
static void test_init_state_before_first_tick(void)
{
    mc_config_t def = mc_config_default(), got;
    mc_telemetry_t t;
    start(NULL);
    t = telem();
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_IDLE, t.state);
    TEST_ASSERT_EQUAL_UINT16(MC_NO_INDEX, t.batch_index);
    TEST_ASSERT_EQUAL_UINT32(0, t.batch_id);
    TEST_ASSERT_EQUAL_UINT32(0, t.fault_flags);
    TEST_ASSERT_EQUAL_UINT32(0, mc_core_next_tick(&mc));
    mc_core_get_config(&mc, &got);
    TEST_ASSERT_EQUAL_MEMORY(&def, &got, sizeof def);
}

/* Invariant: paying out (open-loop duty, so the reading does not change the drive), a current of
 * exactly overcurrent_a in the drive direction (negative) latches over-current after exactly
 * overcurrent_ticks ticks; overcurrent_ticks - 1 ticks of it do not, nor does the next count
 * inside the threshold for 50 ticks. Guards: >= becoming >, the count off by one, or the sign
 * of the drive direction lost (a pay-out reads negative). */
static void test_overcurrent_at_exact_threshold_paying_out(void)
{
    const uint16_t r = 1055u; /* about -20 A */
    mc_config_t c = mc_config_default();
    int m;
    start(NULL);
    c.tension_max_n = 1000.0f; /* largest target 15 A */
    c.overcurrent_a = -amps_at_raw(2, r);
    start(&c);
    fill(-900.0f);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    ticks(10);
    plant.forced_raw[2] = r;
    ticks((int)c.overcurrent_ticks - 1);
    plant.forced_raw[2] = -1;
    tick();
    TEST_ASSERT_EQUAL_UINT32(0, telem().fault_flags);
    plant.forced_raw[2] = r;
    ticks((int)c.overcurrent_ticks - 1);
    TEST_ASSERT_EQUAL_UINT32(0, telem().fault_flags);
    tick();
    TEST_ASSERT_EQUAL_HEX32(MC_FAULT_OVERCURRENT(2), telem().fault_flags);
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_FAULT, telem().state);
    for (m = 0; m < (int)MC_NUM_MOTORS; m++) TEST_ASSERT_EQUAL_UINT8(0, out.duty[m]);
    /* just under the threshold never latches (as long as the count: longer, the pay-out speed
     * loop, reading the current as a fast drum, winds its duty down, and an undriven wire
     * cannot latch) */
    start(&c);
    fill(-900.0f);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    ticks(10);
    plant.forced_raw[2] = r + 1;
    ticks((int)c.overcurrent_ticks + 1);
    TEST_ASSERT_EQUAL_UINT32(0, telem().fault_flags);
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_RUNNING, telem().state);
    plant.forced_raw[2] = -1;
}

/* Invariant: reeling in, exactly overcurrent_a latches after overcurrent_ticks ticks, one count
 * below it for as long never does. Guards: the threshold exclusive, or compared on the wrong side. */
static void test_overcurrent_at_exact_threshold_reeling_in(void)
{
    const uint16_t r = 3040u; /* about +20 A */
    mc_config_t c = mc_config_default();
    start(NULL);
    c.tension_max_n = 1000.0f;
    c.overcurrent_a = amps_at_raw(1, r);
    start(&c);
    fill(900.0f);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    ticks(20);
    plant.forced_raw[1] = r - 1;
    ticks((int)c.overcurrent_ticks);
    plant.forced_raw[1] = -1;
    ticks(20);
    TEST_ASSERT_EQUAL_UINT32(0, telem().fault_flags);
    plant.forced_raw[1] = r;
    ticks((int)c.overcurrent_ticks);
    TEST_ASSERT_EQUAL_HEX32(MC_FAULT_OVERCURRENT(1), telem().fault_flags);
}

/* Invariant: without drive, a reading at the rail margin (raw <= margin, raw >= adc_max - margin)
 * is a stuck sensor after stuck_ticks; one count inside either margin never is; and an
 * interrupted stretch starts its count again. Guards: the margin test off by one count, or the
 * persistence count not reset by a good reading. */
static void test_stuck_sensor_at_rail_margin(void)
{
    const mc_config_t c = mc_config_default();
    const uint16_t low = c.rail_margin_counts, high = (uint16_t)(c.adc_max - c.rail_margin_counts);
    start(NULL);
    plant.forced_raw[0] = low + 1;
    plant.forced_raw[4] = high - 1;
    ticks(3 * (int)c.stuck_ticks);
    TEST_ASSERT_EQUAL_UINT32(0, telem().fault_flags);
    plant.forced_raw[0] = low;
    plant.forced_raw[4] = high;
    ticks((int)c.stuck_ticks - 1);
    plant.forced_raw[0] = -1;
    plant.forced_raw[4] = -1;
    tick();
    plant.forced_raw[0] = low;
    plant.forced_raw[4] = high;
    ticks((int)c.stuck_ticks - 1);
    TEST_ASSERT_EQUAL_UINT32(0, telem().fault_flags);
    tick();
    TEST_ASSERT_EQUAL_HEX32(MC_FAULT_STUCK_SENSOR(0) | MC_FAULT_STUCK_SENSOR(4), telem().fault_flags);
}

/* Paying out, the sensor at the pay-out rail (beyond the range: a short, or a drum running away):
 * the speed loop, which reads that current as a fast drum, takes the drive off within
 * overcurrent_ticks, and the rail, no longer explained by a drive, latches as a stuck sensor
 * within stuck_ticks; nothing drives afterwards. (Before the closed pay-out the open-loop duty
 * stayed on and over-current latched instead: either way the motor ends latched and undriven.) */
static void payout_rail_stops_and_latches(int m, const mc_config_t *c)
{
    int i;
    ticks((int)c->overcurrent_ticks);
    TEST_ASSERT_EQUAL_UINT8(0, out.duty[m]);
    for (i = 0; i < (int)c->stuck_ticks && !(telem().fault_flags & MC_FAULT_LATCHED_MASK); i++) tick();
    TEST_ASSERT_EQUAL_HEX32(0, telem().fault_flags & ~(MC_FAULT_OVERCURRENT(m) | MC_FAULT_STUCK_SENSOR(m)));
    TEST_ASSERT_NOT_EQUAL(0, telem().fault_flags & (MC_FAULT_OVERCURRENT(m) | MC_FAULT_STUCK_SENSOR(m)));
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_FAULT, telem().state);
    for (i = 0; i < (int)MC_NUM_MOTORS; i++) TEST_ASSERT_EQUAL_UINT8(0, out.duty[i]);
}

/* Invariant: paying out, the low rail (the drive direction's) is over-current after
 * overcurrent_ticks and the high rail a stuck sensor after stuck_ticks (never over-current).
 * Guards: the rail compared with the wrong direction (the reel-in tests alone cannot tell). */
static void test_payout_rails_overcurrent_and_stuck(void)
{
    const mc_config_t c = mc_config_default();
    start(NULL);
    fill(-900.0f);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    ticks(10);
    plant.forced_raw[3] = 0;
    payout_rail_stops_and_latches(3, &c);
    start(NULL);
    fill(-900.0f);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    ticks(10);
    plant.forced_raw[3] = 4095;
    ticks((int)c.stuck_ticks - 1);
    TEST_ASSERT_EQUAL_UINT32(0, telem().fault_flags);
    tick();
    TEST_ASSERT_EQUAL_HEX32(MC_FAULT_STUCK_SENSOR(3), telem().fault_flags);
}

/* Invariant: a saturated reading sits at the rail it is near: raw <= rail_margin_counts is the
 * low (pay-out) rail even when the margin reaches mid-scale ((adc_max - 1) / 2, the largest
 * valid), raw >= adc_max - margin the high one. Paying out, a reading of 2047 (adc_max / 2, inside
 * the low margin) is over-current; 2048 (inside the high margin) counts as a stuck sensor.
 * Guards: raw == adc_max / 2 classed as the high rail (it was: >= instead of >). */
static void test_rail_of_a_reading_at_mid_scale(void)
{
    mc_config_t c = mc_config_default();
    int i;
    c.rail_margin_counts = 2047u; /* every reading is at one rail or the other */
    c.stuck_ticks = 1000u;
    c.tension_max_n = 1000.0f;
    c.overcurrent_a = 20.0f;
    start(&c);
    for (i = 0; i < (int)MC_BATCH_POINTS; i++) {
        int m;
        for (m = 0; m < (int)MC_NUM_MOTORS; m++) batch[i][m] = m == 2 ? -900.0f : 0.0f;
    }
    plant.forced_raw[2] = 2047;
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    ticks(1 + (int)c.overcurrent_ticks);
    TEST_ASSERT_EQUAL_HEX32(MC_FAULT_OVERCURRENT(2), telem().fault_flags);
    start(&c);
    plant.forced_raw[2] = 2048;
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    ticks(50);
    TEST_ASSERT_EQUAL_UINT32(0, telem().fault_flags);
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_RUNNING, telem().state);
    TEST_ASSERT_EQUAL_UINT16(50, mc.motor[2].stuck_count);
}

/* Invariant: the link watchdog never ends a state without drive: IDLE stays IDLE through any
 * silence, with no LINK_LOSS flag. Guards: the watchdog running outside RUNNING/HOLDING. */
static void test_watchdog_only_while_driving(void)
{
    mc_config_t c = mc_config_default();
    start(NULL);
    ticks(3 * (int)c.link_timeout_ticks);
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_IDLE, telem().state);
    TEST_ASSERT_EQUAL_UINT32(0, telem().fault_flags);
}

/* Invariant: the inclusive ends of a batch's limits are accepted: 1 point, MC_BATCH_POINTS points,
 * |F| == tension_max_n in both directions (checked up to the last point's last motor), a start
 * exactly max_lead_ticks ahead; a batch starting at the same tick as the waiting one replaces it.
 * Guards: an inclusive limit made exclusive, a check that stops before the last value, or an
 * equal start taken as a later one (BUSY). */
static void test_submit_accepts_inclusive_bounds(void)
{
    const mc_config_t c = mc_config_default();
    start(NULL);
    ticks(10);
    fill(600.0f);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(10u + c.max_lead_ticks, 100));
    start(NULL);
    ticks(10);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(10, 1));
    batch[99][4] = nextafterf(-c.tension_max_n, -INFINITY);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_ERR_RANGE, submit(10, 100));
    batch[99][4] = NAN;
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_ERR_NON_FINITE, submit(10, 100));
    batch[99][4] = -c.tension_max_n;
    batch[98][3] = c.tension_max_n;
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(10, MC_BATCH_POINTS));
    tick();
    TEST_ASSERT_EQUAL_UINT32(next_id - 1u, telem().batch_id); /* the equal-start one replaced the first */
    TEST_ASSERT_EQUAL_UINT32(2, telem().rejected_batches);
}

static mc_submit_status_t submit_id(uint32_t id)
{
    return mc_core_submit_batch(&mc, id, mc_core_next_tick(&mc) + 5u, 100, (const float (*)[MC_NUM_MOTORS])batch);
}

/* Invariant: batch ids are compared wrap-safe (serial-number order over 2^32): the first batch
 * may carry any id, 0 included; after id L, L + 1 .. L + 2^31 - 1 are newer and L, L - 1 and
 * L + 2^31 are stale; 0xFFFFFFFF -> 0 is newer. Guards: an id check that is plain unsigned
 * (a batch after the wrap refused for ever) or that refuses a first batch numbered 0. */
static void test_batch_id_wrap_and_stale(void)
{
    start(NULL);
    fill(600.0f);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit_id(0u));
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_ERR_STALE_ID, submit_id(0u));
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_ERR_STALE_ID, submit_id(0xFFFFFFFFu));
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_ERR_STALE_ID, submit_id(0x80000000u));
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit_id(0x7FFFFFFFu));
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_ERR_STALE_ID, submit_id(0x7FFFFFFEu));
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit_id(0xC0000000u));
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit_id(0xFFFFFFFFu));
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit_id(0u)); /* across the wrap */
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit_id(1u));
    TEST_ASSERT_EQUAL_UINT32(4, mc.rejected_batches);
    start(NULL);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit_id(0x80000000u)); /* any first id */
}

/* Invariant: an accepted batch feeds the link watchdog (its frame is the host's), a rejected one
 * does not: with a 30-tick timeout, the drive outlives 30 silent ticks only with the accepted one.
 * Guards: a refused frame keeping a drive alive, or an accepted one not counting. */
static void test_only_accepted_batches_feed_watchdog(void)
{
    mc_config_t c = mc_config_default();
    c.link_timeout_ticks = 30u;
    start(&c);
    fill(900.0f);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, mc_core_submit_batch(&mc, 10u, 0u, 100, (const float (*)[MC_NUM_MOTORS])batch));
    ticks(20);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_ERR_STALE_ID, mc_core_submit_batch(&mc, 10u, 90u, 100, (const float (*)[MC_NUM_MOTORS])batch));
    ticks(11); /* tick 30: 30 ticks after the last feed */
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_RUNNING, telem().state);
    tick();
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_SAFE_HOLD, telem().state);
    start(&c);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, mc_core_submit_batch(&mc, 10u, 0u, 100, (const float (*)[MC_NUM_MOTORS])batch));
    ticks(20);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, mc_core_submit_batch(&mc, 11u, 90u, 100, (const float (*)[MC_NUM_MOTORS])batch));
    ticks(31); /* tick 50: 30 ticks after the accepted batch fed it */
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_RUNNING, telem().state);
    tick();
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_SAFE_HOLD, telem().state);
    TEST_ASSERT_EQUAL_HEX32(MC_FLAG_LINK_LOSS, telem().fault_flags);
}

/* Invariant: only a commanded hold (in force or requested) refuses batches; a pending release
 * with no hold in force does not. Guards: any pending request read as a hold. */
static void test_pending_release_does_not_refuse_batches(void)
{
    start(NULL);
    fill(600.0f);
    mc_core_safe_hold(&mc, false);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    tick();
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_RUNNING, telem().state);
}

/* Invariant: a batch waiting to start when the drive stops (commanded hold, link loss) is
 * forgotten: after the release its start tick passes with no drive. Guards: a plan submitted
 * before a safe-hold driving the motors after it, unasked. */
static void test_waiting_batch_forgotten_when_drive_stops(void)
{
    mc_config_t c = mc_config_default();
    int m;
    start(NULL);
    fill(900.0f);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    tick();
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(60, 100));
    ticks(29);
    mc_core_safe_hold(&mc, true);
    ticks(5);
    mc_core_safe_hold(&mc, false);
    ticks(60);
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_IDLE, telem().state);
    for (m = 0; m < (int)MC_NUM_MOTORS; m++) TEST_ASSERT_EQUAL_UINT8(0, out.duty[m]);
    c.link_timeout_ticks = 20u;
    start(&c);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    tick();
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(60, 100));
    ticks(99);
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_SAFE_HOLD, telem().state);
    TEST_ASSERT_EQUAL_UINT16(MC_NO_INDEX, telem().batch_index);
    TEST_ASSERT_EQUAL_UINT8(0, out.duty[0]);
}

/* Invariant: a commanded hold requested in FAULT keeps FAULT (the fault bits stay; no drive);
 * clearing the faults then leaves it in SAFE_HOLD flagged COMMANDED_HOLD (batches still
 * refused), and the release returns it to IDLE. Guards: a hold hiding a latched fault, or a
 * clear dropping a hold the operator asked for. */
static void test_hold_commanded_during_fault(void)
{
    const mc_config_t c = mc_config_default();
    start(NULL);
    plant.forced_raw[1] = 0;
    ticks((int)c.stuck_ticks);
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_FAULT, telem().state);
    mc_core_safe_hold(&mc, true);
    tick();
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_FAULT, telem().state);
    TEST_ASSERT_EQUAL_HEX32(MC_FAULT_STUCK_SENSOR(1), telem().fault_flags);
    plant.forced_raw[1] = -1;
    mc_core_clear_faults(&mc);
    tick();
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_SAFE_HOLD, telem().state);
    TEST_ASSERT_EQUAL_HEX32(MC_FLAG_COMMANDED_HOLD, telem().fault_flags);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_ERR_SAFE_HOLD, submit(mc_core_next_tick(&mc), 100));
    mc_core_safe_hold(&mc, false);
    tick();
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_IDLE, telem().state);
    TEST_ASSERT_EQUAL_UINT32(0, telem().fault_flags);
}

/* Invariant: a release in FAULT drops the commanded hold but not the fault; the clear then goes
 * to IDLE, not SAFE_HOLD. Guards: the release not reaching a faulted core. */
static void test_release_during_fault_then_clear_goes_idle(void)
{
    const mc_config_t c = mc_config_default();
    start(NULL);
    mc_core_safe_hold(&mc, true);
    tick();
    plant.forced_raw[1] = 4095;
    ticks((int)c.stuck_ticks);
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_FAULT, telem().state);
    TEST_ASSERT_EQUAL_HEX32(MC_FAULT_STUCK_SENSOR(1) | MC_FLAG_COMMANDED_HOLD, telem().fault_flags);
    mc_core_safe_hold(&mc, false);
    tick();
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_FAULT, telem().state);
    TEST_ASSERT_EQUAL_HEX32(MC_FAULT_STUCK_SENSOR(1), telem().fault_flags);
    plant.forced_raw[1] = -1;
    mc_core_clear_faults(&mc);
    tick();
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_IDLE, telem().state);
}

/* Invariant: a clear restarts every fault count: a stuck reading counted for stuck_ticks - 1
 * ticks before the clear needs stuck_ticks full ticks after it; the clear also drops the
 * safe-hold reasons (LINK_LOSS) without leaving SAFE_HOLD. Guards: a count surviving the clear
 * (a fault latched early), or a stale reason flag. */
static void test_clear_restarts_fault_counts(void)
{
    mc_config_t c = mc_config_default();
    start(NULL);
    plant.forced_raw[0] = 0;
    ticks((int)c.stuck_ticks - 1);
    mc_core_clear_faults(&mc);
    ticks((int)c.stuck_ticks - 1);
    TEST_ASSERT_EQUAL_UINT32(0, telem().fault_flags);
    tick();
    TEST_ASSERT_EQUAL_HEX32(MC_FAULT_STUCK_SENSOR(0), telem().fault_flags);
    /* over-current: two ticks at the rail while reeling in, a clear, two more: no fault */
    start(NULL);
    fill(900.0f);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    ticks(20);
    plant.forced_raw[3] = 4095;
    ticks((int)c.overcurrent_ticks - 1);
    mc_core_clear_faults(&mc);
    ticks((int)c.overcurrent_ticks - 1);
    TEST_ASSERT_EQUAL_UINT32(0, telem().fault_flags);
    /* a link loss's flag goes with the clear; the state stays SAFE_HOLD */
    c.link_timeout_ticks = 10u;
    start(&c);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    ticks(20);
    TEST_ASSERT_EQUAL_HEX32(MC_FLAG_LINK_LOSS, telem().fault_flags);
    mc_core_clear_faults(&mc);
    tick();
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_SAFE_HOLD, telem().state);
    TEST_ASSERT_EQUAL_UINT32(0, telem().fault_flags);
}

/* Invariant: a limit lowered below a count already running takes effect at once: a stuck reading
 * counted for 15 ticks latches at the first tick after stuck_ticks becomes 10. Guards: the
 * persistence test for "count reached limit" made an equality (never true past it). */
static void test_lowered_limit_trips_a_running_count(void)
{
    mc_config_t c = mc_config_default();
    start(NULL);
    plant.forced_raw[2] = 4095;
    ticks(15);
    TEST_ASSERT_EQUAL_UINT32(0, telem().fault_flags);
    c.stuck_ticks = 10u;
    TEST_ASSERT_EQUAL_INT(MC_CONFIG_OK, mc_core_set_config(&mc, &c));
    tick();
    TEST_ASSERT_EQUAL_HEX32(MC_FAULT_STUCK_SENSOR(2), telem().fault_flags);
}

/* Invariant: a zero calibration waits for a full filter (window samples since init) and for no
 * drive, is done once, and then stands: asked at tick 0 it is not done by tick 98, is done at
 * tick 99 (the 100th sample), and a later offset change is read, not calibrated away; asked
 * while driving it is not done while the drive lasts. Guards: a zero from a partial or driven average,
 * or a request that never clears. */
static void test_zero_calibration_waits_and_runs_once(void)
{
    const mc_config_t c = mc_config_default();
    int m;
    start(NULL);
    plant.zero_v = 1.70f;
    mc_core_calibrate_zero(&mc);
    ticks((int)c.filter_window - 1);
    TEST_ASSERT_EQUAL_FLOAT(1.65f, mc.motor[0].sensor.zero_v);
    tick();
    for (m = 0; m < (int)MC_NUM_MOTORS; m++) TEST_ASSERT_FLOAT_WITHIN(0.001f, 1.70f, mc.motor[m].sensor.zero_v);
    plant.zero_v = 1.65f;
    ticks(2 * (int)c.filter_window);
    TEST_ASSERT_FLOAT_WITHIN(0.001f, 1.70f, mc.motor[0].sensor.zero_v);
    TEST_ASSERT_FLOAT_WITHIN(0.05f, -1.25f, telem().current_a[0]);
    /* while driving: not before the drive ends */
    start(NULL);
    plant.zero_v = 1.70f;
    ticks((int)c.filter_window);
    fill(-1.0f); /* pay-out at the stall current: the plant draws it, the filter moves */
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(mc_core_next_tick(&mc), 100));
    tick();
    mc_core_calibrate_zero(&mc);
    ticks(50);
    TEST_ASSERT_EQUAL_FLOAT(1.65f, mc.motor[0].sensor.zero_v);
}

/* Invariant: a zero calibration asked right after a drive stopped waits until every sample in the
 * filters was taken with no motor driven (filter_window samples after the last driven one; the
 * sample a tick takes shows the drive of the tick before), then takes the undriven zero. Guards: a
 * zero from a full filter that still holds driven samples (amperes off for every later reading). */
static void test_zero_calibration_after_a_drive_waits_for_undriven_samples(void)
{
    const mc_config_t c = mc_config_default();
    int k;
    start(NULL);
    plant.zero_v = 1.70f;
    ticks((int)c.filter_window);                        /* full, undriven */
    fill(900.0f);                                       /* reel in: the plant draws amperes */
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(mc_core_next_tick(&mc), 100));
    ticks(30);
    TEST_ASSERT_GREATER_THAN(0, out.duty[0]);
    mc_core_safe_hold(&mc, true);
    tick();                                             /* outputs off from this tick on */
    TEST_ASSERT_EQUAL_UINT8(0, out.duty[0]);
    mc_core_calibrate_zero(&mc);
    for (k = 0; k < (int)c.filter_window - 1; k++) {
        tick();
        TEST_ASSERT_EQUAL_FLOAT(1.65f, mc.motor[0].sensor.zero_v);
    }
    tick();                                             /* the window-th undriven sample */
    for (k = 0; k < (int)MC_NUM_MOTORS; k++) TEST_ASSERT_FLOAT_WITHIN(0.001f, 1.70f, mc.motor[k].sensor.zero_v);
}

/* Invariant: the count of undriven samples saturates rather than wraps: after more than 65535 idle
 * ticks a requested zero is taken at the next tick. Guards: a wrap to 0 that would hold a zero
 * calibration back for another filter_window ticks after a long idle. */
static void test_zero_calibration_after_a_long_idle_is_immediate(void)
{
    long k;
    start(NULL);
    plant.zero_v = 1.70f;
    for (k = 0; k < 65536L; k++) tick();
    mc_core_calibrate_zero(&mc);
    tick();
    TEST_ASSERT_FLOAT_WITHIN(0.001f, 1.70f, mc.motor[0].sensor.zero_v);
}

/* Invariant: a calibrated zero survives a configuration change (filters and loops restart,
 * the sensor's zero stays while inside the tolerance). Guards: set_config undoing a zero. */
static void test_calibrated_zero_survives_config_change(void)
{
    mc_config_t c = mc_config_default();
    start(NULL);
    plant.zero_v = 1.70f;
    ticks((int)c.filter_window);
    mc_core_calibrate_zero(&mc);
    tick();
    TEST_ASSERT_FLOAT_WITHIN(0.001f, 1.70f, mc.motor[3].sensor.zero_v);
    c.filter_window = 20u;
    TEST_ASSERT_EQUAL_INT(MC_CONFIG_OK, mc_core_set_config(&mc, &c));
    ticks(25);
    TEST_ASSERT_FLOAT_WITHIN(0.001f, 1.70f, mc.motor[3].sensor.zero_v);
    TEST_ASSERT_FLOAT_WITHIN(0.05f, 0.0f, telem().current_a[3]);
}

/* Invariant: a drive stop forgets a slack take-up: a wire being taken up (slack) when a commanded
 * hold stops the drive pays out at the first tick of the next pay-out batch. Guards: a take-up
 * carried over a safe-hold into an unrelated later move. */
static void test_drive_stop_forgets_slack_hold(void)
{
    start(NULL);
    fill_tension_then_payout();
    plant.broken[1] = true;
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    ticks(20);
    TEST_ASSERT_EQUAL_INT8(MOTOR_DIR_REEL_IN, out.direction[1]); /* taken up */
    mc_core_safe_hold(&mc, true);
    tick();
    mc_core_safe_hold(&mc, false);
    tick();
    plant.broken[1] = false;
    fill(-1000.0f);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(mc_core_next_tick(&mc), 100));
    tick();
    TEST_ASSERT_EQUAL_INT8(MOTOR_DIR_PAY_OUT, out.direction[1]);
    TEST_ASSERT_EQUAL_UINT8(58, out.duty[1]);
}

/* Invariant: only a taut wire restarts the slack count (its loop draws the target's current): a
 * zero set-point (no drive) or a driven pay-out between two slack stretches leaves it standing, so
 * a broken wire latches once its counted ticks add up to the limit (14 + 11 counted tension ticks
 * with 5 zero points between them against a 25-tick limit; 14 + 100 take-up and 6 ticks with 5
 * driven pay-out ticks between against 120), while 20 taut ticks between two stretches restart
 * it (14, taut, then 24 counted: no fault against 25, the fault at the 25th). (A take-up carries
 * the count too: test_slack_count_carries_through_take_up.) Guards: a pay-out or a zero point
 * restarting the count (a broken wire paid out and reeled in by turns, its drum spinning up anew
 * each time, was never flagged: mock-up seed 5 on the virtual rig), and a taut wire not
 * restarting it (a healthy wire slack twice flagged). */
static void test_slack_count_stands_through_payout_and_zero_point(void)
{
    mc_config_t c = mc_config_default();
    int i, m;
    c.slack_ticks = 25u;
    start(&c);
    for (i = 0; i < (int)MC_BATCH_POINTS; i++)
        for (m = 0; m < (int)MC_NUM_MOTORS; m++) batch[i][m] = i < 15 || i >= 20 ? 800.0f : 0.0f;
    plant.broken[3] = true;
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 35));
    ticks(31);
    TEST_ASSERT_EQUAL_UINT32(0, telem().fault_flags);
    tick();
    TEST_ASSERT_EQUAL_HEX32(MC_FAULT_SLACK_WIRE(3), telem().fault_flags);
    c.slack_ticks = 120u;
    start(&c);
    fill_tension_then_payout();
    plant.broken[3] = true;
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100)); /* 15 tension, 85 pay-out (taken up) */
    tick();
    for (i = 0; i < (int)MC_BATCH_POINTS; i++)
        for (m = 0; m < (int)MC_NUM_MOTORS; m++) batch[i][m] = i < 20 ? -1000.0f : 800.0f;
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(100, 35)); /* 20 pay-out (the first 15 taken up, the last 5 driven), 15 tension */
    for (i = 0; i < 134; i++) { /* a host's heartbeat: the whole run drives */
        tick();
        mc_core_feed_watchdog(&mc);
        if (telem().fault_flags != 0u) break;
    }
    TEST_ASSERT_EQUAL_INT(125, i); /* tick 126: 14 counted, 100 taken up (15-114), 5 driven (115-119), fresh 120, 6 counted */
    TEST_ASSERT_EQUAL_HEX32(MC_FAULT_SLACK_WIRE(3), telem().fault_flags);
    c.slack_ticks = 25u;
    start(&c);
    fill(800.0f);
    plant.broken[3] = true;
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    ticks(15);
    plant.broken[3] = false;
    ticks(20);
    plant.broken[3] = true;
    ticks(25); /* the first reads the taut current still: 24 counted */
    TEST_ASSERT_EQUAL_UINT32(0, telem().fault_flags);
    tick();
    TEST_ASSERT_EQUAL_HEX32(MC_FAULT_SLACK_WIRE(3), telem().fault_flags);
}

/* Invariant: the tension loop's ceiling stays within the configured integral_clamp: a slack wire
 * at 500 N with integral_clamp 10 A is driven at 10 A (duty 38), not at the 32.8 A reel-in
 * ceiling (duty 126). Guards: the ceiling ignoring the clamp. */
static void test_integral_ceiling_within_clamp(void)
{
    mc_config_t c = mc_config_default();
    c.integral_clamp = 10.0f;
    start(&c);
    fill(500.0f);
    plant.broken[0] = true;
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    ticks(30);
    TEST_ASSERT_EQUAL_UINT8(38, out.duty[0]); /* 10 A / 0.2606 = 38.4 */
}

/* Invariant: a winch that needs 1.67 x its target's current to hold it (a weak drive: the plant
 * delivers 60 % of the model) is not reeling and never slack at the default ratio 2, but is at a
 * configured ratio of 1.5; at 45 % (2.2 x) it is slack at ratio 2. Guards: the ratio ignored, or
 * "reeling" judged against the ceiling alone. */
static void test_slack_reel_ratio_is_the_configured_one(void)
{
    mc_config_t c = mc_config_default();
    int n;
    c.slack_force_n = 120.0f;
    c.slack_ticks = 50u;
    start(&c);
    plant.ratio = 0.6f;
    fill(150.0f);
    for (n = 0; n < 3; n++) {
        TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(mc_core_next_tick(&mc), 100));
        ticks(100);
    }
    TEST_ASSERT_EQUAL_UINT32(0, telem().fault_flags);
    c.slack_reel_current_ratio = 1.5f;
    start(&c);
    plant.ratio = 0.6f;
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    ticks(100);
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_FAULT, telem().state);
    c.slack_reel_current_ratio = 2.0f;
    start(&c);
    plant.ratio = 0.45f;
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    ticks(100);
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_FAULT, telem().state);
}

/* Invariant: "pulls nothing" is a reading strictly below slack_current_a: a wire reading exactly
 * slack_current_a under a 1000 N target is never slack however hard the loop drives; one count
 * lower it is, after exactly slack_ticks settled ticks (the first MC_FRESH_TICKS - 1 ticks of a
 * tension stretch do not count). Guards: < made <=, or the fresh ticks counted. */
static void test_slack_current_threshold_exact(void)
{
    const uint16_t r = 2395u; /* about 7 A, below the 15 A target */
    mc_config_t c = mc_config_default();
    start(NULL);
    c.slack_current_a = amps_at_raw(4, r);
    c.slack_ticks = 20u;
    start(&c);
    fill(1000.0f);
    plant.forced_raw[4] = r;
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    ticks(90);
    TEST_ASSERT_EQUAL_UINT32(0, telem().fault_flags);
    start(&c);
    plant.forced_raw[4] = r - 1;
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    ticks((int)c.slack_ticks);
    TEST_ASSERT_EQUAL_UINT32(0, telem().fault_flags);
    tick();
    TEST_ASSERT_EQUAL_HEX32(MC_FAULT_SLACK_WIRE(4), telem().fault_flags);
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_FAULT, telem().state);
    TEST_ASSERT_EQUAL_UINT8(0, out.duty[4]);     /* stopped in the tick that found it */
    TEST_ASSERT_EQUAL_UINT8(0, out.duty[0]);
    TEST_ASSERT_EQUAL_INT8(MOTOR_DIR_NONE, out.direction[4]);
    TEST_ASSERT_EQUAL_INT8(MOTOR_DIR_NONE, out.direction[0]);
    TEST_ASSERT_EQUAL_FLOAT(0.0f, telem().target_force_n[0]);
    TEST_ASSERT_EQUAL_UINT32(0, telem().batch_id);
    TEST_ASSERT_EQUAL_UINT16(MC_NO_INDEX, telem().batch_index);
}

/* Invariant: the immediate reel-in (restart at the ceiling) is only for a target above
 * slack_current_a: a wire pulling nothing under a target exactly at it ramps on the integral
 * instead (its duty after the fresh ticks is below the ceiling's). Guards: > made >=. */
static void test_reel_at_once_only_above_slack_current(void)
{
    mc_config_t c = mc_config_default();
    const float f = 400.0f;
    c.slack_current_a = c.stall_current_a + f / c.k_tau_n_per_a; /* the target's current exactly */
    start(&c);
    fill(f);
    plant.broken[0] = true;
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    ticks(3);
    TEST_ASSERT_TRUE(out.duty[0] < 100u); /* the ceiling: 0.8 x 41 A -> duty 126 */
    c.slack_current_a = nextafterf(c.slack_current_a, 0.0f);
    start(&c);
    fill(f);
    plant.broken[0] = true;
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    ticks(3);
    TEST_ASSERT_EQUAL_UINT8(126, out.duty[0]);
}

/* Invariant: after an underrun's safe-hold the telemetry shows no set-point, no batch and no
 * index; a core fed nothing since init reports underruns 0. Guards: telemetry claiming a
 * set-point the controller no longer follows. */
static void test_telemetry_without_drive_shows_no_setpoint(void)
{
    const mc_config_t c = mc_config_default();
    mc_telemetry_t t;
    int m;
    start(NULL);
    fill(700.0f);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 10));
    ticks(10 + (int)c.hold_ticks + 1);
    t = telem();
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_SAFE_HOLD, t.state);
    for (m = 0; m < (int)MC_NUM_MOTORS; m++) {
        TEST_ASSERT_EQUAL_FLOAT(0.0f, t.target_force_n[m]);
        TEST_ASSERT_EQUAL_FLOAT(0.0f, t.target_current_a[m]);
        TEST_ASSERT_EQUAL_UINT8(0, t.duty[m]);
    }
    TEST_ASSERT_EQUAL_UINT32(0, t.batch_id);
    TEST_ASSERT_EQUAL_UINT16(MC_NO_INDEX, t.batch_index);
    TEST_ASSERT_EQUAL_UINT32(c.hold_ticks + 1u, t.underruns);
    ticks(20);
    TEST_ASSERT_EQUAL_UINT32(c.hold_ticks + 1u, telem().underruns); /* no batch: no more underruns */
}

/* Invariant: a snapshot being written (odd sequence) is never returned: get_telemetry says false
 * and leaves *out alone; fault_causes then reports none, and NULL arguments are refused.
 * Guards: a torn snapshot handed to the link. */
static void test_telemetry_refused_while_written(void)
{
    mc_telemetry_t t;
    start(NULL);
    tick();
    memset(&t, 0xA5, sizeof t);
    mc.telem_seq |= 1u;
    TEST_ASSERT_FALSE(mc_core_get_telemetry(&mc, &t));
    TEST_ASSERT_EQUAL_HEX8(0xA5, ((uint8_t *)&t)[0]);
    TEST_ASSERT_EQUAL_HEX32(0, mc_core_fault_causes(&mc));
    mc.telem_seq++;
    TEST_ASSERT_TRUE(mc_core_get_telemetry(&mc, &t));
    TEST_ASSERT_EQUAL_UINT32(0, t.tick);
    TEST_ASSERT_EQUAL_HEX32(0, mc_core_fault_causes(NULL));
    TEST_ASSERT_EQUAL_INT(ADC_LUT_ERR_NULL, mc_core_load_adc_table(NULL, NULL, 0));
    TEST_ASSERT_EQUAL_INT(ADC_LUT_ERR_NULL, mc_core_load_adc_table_from_storage(NULL));
}

/* Invariant: an over-current's cause, after a pay-out fault with the bridge still conducting, is
 * judged on the current's magnitude: a filtered -oc exactly persists, one count less does not.
 * Guards: the sign dropped (a reverse current never persisting) or >= made >. */
static void test_overcurrent_cause_on_magnitude_at_threshold(void)
{
    const uint16_t r = 1055u;
    mc_config_t c = mc_config_default();
    start(NULL);
    c.tension_max_n = 1000.0f;
    c.overcurrent_a = -amps_at_raw(2, r);
    start(&c);
    fill(-900.0f);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    ticks(10);
    plant.forced_raw[2] = r;
    ticks((int)c.overcurrent_ticks + (int)c.filter_window);
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_FAULT, telem().state);
    TEST_ASSERT_EQUAL_FLOAT(-c.overcurrent_a, telem().current_a[2]);
    TEST_ASSERT_EQUAL_HEX32(MC_FAULT_OVERCURRENT(2), mc_core_fault_causes(&mc));
    plant.forced_raw[2] = r + 1;
    ticks((int)c.filter_window);
    TEST_ASSERT_EQUAL_HEX32(0, mc_core_fault_causes(&mc));
    TEST_ASSERT_EQUAL_INT(MC_CLEAR_OK, mc_core_request_clear_faults(&mc));
}

/* Invariant: the weak HAL gives a quiet board: every reading mid-scale (no current, no rail, so
 * no fault however long), a clock advancing exactly 10 ms per call, no storage either way.
 * Guards: a default that faults a board without sensors, or a clock that stalls. */
static void test_default_hal_is_quiet(void)
{
    const mc_config_t c = mc_config_default();
    uint8_t img[4] = {0};
    uint16_t raw[MC_NUM_MOTORS];
    uint64_t t0, t1;
    int i, m;
    start(NULL);
    for (i = 0; i < 2 * (int)c.stuck_ticks; i++) mc_core_run_tick(&mc);
    TEST_ASSERT_EQUAL_UINT32(0, telem().fault_flags);
    mc_hal_read_adc(raw);
    for (m = 0; m < (int)MC_NUM_MOTORS; m++) {
        TEST_ASSERT_EQUAL_UINT16(2048, raw[m]);
        TEST_ASSERT_FLOAT_WITHIN(0.05f, 0.0f, telem().current_a[m]);
    }
    t0 = mc_hal_micros();
    t1 = mc_hal_micros();
    TEST_ASSERT_EQUAL_UINT64(10000u, t1 - t0);
    TEST_ASSERT_FALSE(mc_hal_storage_save(img, sizeof img));
}

/* Invariant: the default configuration has every byte defined (padding zero), so two
 * configurations compare equal with memcmp exactly when their fields do (the link tests and
 * mc_core_get_config's users compare them so). Guards: padding left as stack garbage. */
static void test_config_default_padding_is_zero(void)
{
    const mc_config_t d = mc_config_default();
    mc_config_t z;
    memset(&z, 0, sizeof z);
    z.k_tau_n_per_a = d.k_tau_n_per_a;
    z.stall_current_a = d.stall_current_a;
    z.k_pwm_a_per_step = d.k_pwm_a_per_step;
    z.duty_max = d.duty_max;
    z.max_current_a = d.max_current_a;
    z.tension_max_n = d.tension_max_n;
    z.kp = d.kp;
    z.ki = d.ki;
    z.integral_clamp = d.integral_clamp;
    z.filter_window = d.filter_window;
    z.sensitivity_v_per_a = d.sensitivity_v_per_a;
    z.sensor_supply_v = d.sensor_supply_v;
    z.adc_max = d.adc_max;
    z.rail_margin_counts = d.rail_margin_counts;
    z.link_timeout_ticks = d.link_timeout_ticks;
    z.hold_ticks = d.hold_ticks;
    z.max_lead_ticks = d.max_lead_ticks;
    z.overcurrent_a = d.overcurrent_a;
    z.overcurrent_ticks = d.overcurrent_ticks;
    z.stuck_ticks = d.stuck_ticks;
    z.slack_force_n = d.slack_force_n;
    z.slack_current_a = d.slack_current_a;
    z.slack_reel_current_ratio = d.slack_reel_current_ratio;
    z.slack_ticks = d.slack_ticks;
    z.supply_v = d.supply_v;
    z.drum_radius_m = d.drum_radius_m;
    z.gear_ratio = d.gear_ratio;
    memcpy(z.armature_r_ohm, d.armature_r_ohm, sizeof z.armature_r_ohm);
    memcpy(z.back_emf_v_s_per_rad, d.back_emf_v_s_per_rad, sizeof z.back_emf_v_s_per_rad);
    z.payout_n_per_m_s = d.payout_n_per_m_s;
    TEST_ASSERT_EQUAL_MEMORY(&z, &d, sizeof d);
}

/* Invariant: a slack wire's loop commands exactly the reel-in ceiling: the model's current + 30 A
 * at 20 N (MC_REEL_HEADROOM_MAX_A), 80 % of overcurrent_a at 500 N (MC_REEL_CEILING_SHARE), the
 * model's current + 15 A at 1500 N (MC_REEL_HEADROOM_A), to 20 mA, not to a duty step. Guards: a headroom constant drifting by less than a duty step (0.26 A). */
static void test_reel_ceiling_exact(void)
{
    static const struct { float f, room; } cases[] = {{20.0f, 30.0f}, {500.0f, -1.0f}, {1500.0f, 15.0f}};
    unsigned k;
    for (k = 0; k < 3; k++) {
        const mc_config_t c = mc_config_default();
        const float target = c.stall_current_a + cases[k].f / c.k_tau_n_per_a;
        const float ceiling = cases[k].room > 0.0f ? target + cases[k].room : 0.8f * c.overcurrent_a;
        start(NULL);
        fill(cases[k].f);
        plant.broken[0] = true;
        TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
        ticks(60);
        TEST_ASSERT_FLOAT_WITHIN(0.02f, ceiling, mc.motor[0].pi.out); /* plus kp x e < 0.015 A at 20 N */
    }
}

/* Invariant: each loop's PI gets the configuration's gains, the 10 ms period, the integral clamp
 * on both sides (-integral_clamp .. integral_clamp) and an output of 0 .. duty_max x k_pwm, at
 * init and after a change. Guards: a PI field left unset (the lower clamp is not reached in
 * normal use, so only its hand-over shows it). */
static void test_pi_gets_the_configuration(void)
{
    mc_config_t c = mc_config_default();
    int m;
    c.integral_clamp = 10.0f;
    c.kp = 0.01f;
    c.ki = 20.0f;
    c.duty_max = 200u;
    start(&c);
    for (m = 0; m < (int)MC_NUM_MOTORS; m++) {
        const pi_ctrl_config_f32_t *p = &mc.motor[m].pi.cfg;
        TEST_ASSERT_EQUAL_FLOAT(-10.0f, p->integral_min);
        TEST_ASSERT_EQUAL_FLOAT(10.0f, p->integral_max);
        TEST_ASSERT_EQUAL_FLOAT(0.01f, p->kp);
        TEST_ASSERT_EQUAL_FLOAT(20.0f, p->ki);
        TEST_ASSERT_EQUAL_FLOAT(MC_TICK_S, p->ts_s);
        TEST_ASSERT_EQUAL_FLOAT(0.0f, p->out_min);
        TEST_ASSERT_EQUAL_FLOAT(200.0f * c.k_pwm_a_per_step, p->out_max);
    }
    c.integral_clamp = 20.0f;
    TEST_ASSERT_EQUAL_INT(MC_CONFIG_OK, mc_core_set_config(&mc, &c));
    tick();
    TEST_ASSERT_EQUAL_FLOAT(-20.0f, mc.motor[4].pi.cfg.integral_min);
    TEST_ASSERT_EQUAL_FLOAT(20.0f, mc.motor[4].pi.cfg.integral_max);
}

/* Invariant: a take-up is the verdict of the tension stretch just before the pay-out: a
 * one-point tension stretch after a driven pay-out (its only tick is a fresh one: no evidence)
 * leaves no take-up behind, so the pay-out after it drives at once. Guards: a take-up carried
 * across a driven pay-out and a tension stretch into a later pay-out (the wire, taut by then,
 * locked while the frame moves). */
static void test_fresh_tension_stretch_leaves_no_take_up(void)
{
    int i, m;
    start(NULL);
    for (i = 0; i < (int)MC_BATCH_POINTS; i++)
        for (m = 0; m < (int)MC_NUM_MOTORS; m++) batch[i][m] = i < 15 || i == 40 ? 800.0f : -1000.0f;
    plant.broken[2] = true;
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    ticks(25);
    TEST_ASSERT_EQUAL_INT8(MOTOR_DIR_REEL_IN, out.direction[2]); /* taken up after the slack stretch */
    plant.broken[2] = false;                                      /* taut: the take-up ends */
    ticks(15);
    TEST_ASSERT_EQUAL_INT8(MOTOR_DIR_PAY_OUT, out.direction[2]);
    tick();                                                   /* point 40: one fresh tension tick */
    TEST_ASSERT_EQUAL_INT8(MOTOR_DIR_REEL_IN, out.direction[2]);
    tick();
    TEST_ASSERT_EQUAL_INT8(MOTOR_DIR_PAY_OUT, out.direction[2]);
    TEST_ASSERT_TRUE(out.duty[2] > 0u);                       /* drives at once, no take-up */
}

/* Invariant: fault_causes looks at every motor, the first and the last included: stuck sensors on
 * motors 0 and 4 both persist while they read their rails, and each clears on its own. Guards: a
 * cause check that skips an end motor (its fault cleared while its sensor is dead). */
static void test_fault_causes_cover_every_motor(void)
{
    const mc_config_t c = mc_config_default();
    start(NULL);
    plant.forced_raw[0] = 0;
    plant.forced_raw[4] = 4095;
    ticks((int)c.stuck_ticks);
    TEST_ASSERT_EQUAL_HEX32(MC_FAULT_STUCK_SENSOR(0) | MC_FAULT_STUCK_SENSOR(4), mc_core_fault_causes(&mc));
    plant.forced_raw[0] = -1;
    tick();
    TEST_ASSERT_EQUAL_HEX32(MC_FAULT_STUCK_SENSOR(4), mc_core_fault_causes(&mc));
    plant.forced_raw[4] = -1;
    plant.forced_raw[0] = 4095;
    tick();
    TEST_ASSERT_EQUAL_HEX32(MC_FAULT_STUCK_SENSOR(0), mc_core_fault_causes(&mc));
}

/* Invariant: a clear, even while driving (mc_core_clear_faults takes it at the next tick), restarts
 * the slack count too: 15 counted ticks, a clear, and the fault needs slack_ticks counted ticks
 * after it - not one fewer. Guards: a slack count the clear leaves standing. */
static void test_clear_restarts_slack_count(void)
{
    mc_config_t c = mc_config_default();
    const uint16_t r = 2000u; /* about -1.2 A: pulls nothing */
    c.slack_ticks = 20u;
    start(&c);
    fill(1000.0f);
    plant.forced_raw[4] = r;
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    ticks(16); /* the fresh tick and 15 counted */
    mc_core_clear_faults(&mc);
    ticks((int)c.slack_ticks - 1);
    TEST_ASSERT_EQUAL_UINT32(0, telem().fault_flags);
    tick();
    TEST_ASSERT_EQUAL_HEX32(MC_FAULT_SLACK_WIRE(4), telem().fault_flags);
}

/* Invariant: a configuration change is applied once: the filters it restarts then fill, so a zero
 * calibration asked after it is done once window samples are in. Guards: a pending change applied
 * again at every tick (the filters restarting for ever, the calibration never done). */
static void test_config_applied_once(void)
{
    mc_config_t c = mc_config_default();
    start(NULL);
    plant.zero_v = 1.70f;
    c.filter_window = 10u;
    TEST_ASSERT_EQUAL_INT(MC_CONFIG_OK, mc_core_set_config(&mc, &c));
    mc_core_calibrate_zero(&mc);
    ticks(10);
    TEST_ASSERT_FLOAT_WITHIN(0.001f, 1.70f, mc.motor[1].sensor.zero_v);
}

/* Invariant: a persistence count never wraps: a stuck sensor latched under a limit lowered below
 * its running count still shows as a cause 70,000 ticks later (past a uint16 count's range).
 * Guards: a count that keeps counting past its limit and wraps to 0. */
static void test_fault_count_never_wraps(void)
{
    mc_config_t c = mc_config_default();
    long k;
    start(NULL);
    plant.forced_raw[3] = 4095;
    ticks(15);
    c.stuck_ticks = 10u;
    TEST_ASSERT_EQUAL_INT(MC_CONFIG_OK, mc_core_set_config(&mc, &c));
    for (k = 0; k < 70000L; k++) {
        uint16_t raw[MC_NUM_MOTORS] = {2048, 2048, 2048, 4095, 2048};
        mc_core_tick(&mc, raw, &out);
        if (mc_core_fault_causes(&mc) != MC_FAULT_STUCK_SENSOR(3)) break;
    }
    TEST_ASSERT_EQUAL_INT32(70000, (int32_t)k);
}

/* Invariant: over-current is checked at every duty above 0, the smallest included: paying out at
 * duty 1 (k_pwm 2 A/step: 2.01 A rounds to one step) with the sensor at the pay-out rail latches
 * over-current after overcurrent_ticks. Guards: a drive threshold above duty 0. */
static void test_overcurrent_checked_at_duty_one(void)
{
    mc_config_t c = mc_config_default();
    c.k_pwm_a_per_step = 2.0f;
    start(&c);
    fill(-1.0f);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    tick();
    TEST_ASSERT_TRUE(out.duty[0] >= 1u); /* the closed pay-out's smallest drive (no longer duty 1 exactly) */
    plant.forced_raw[0] = 0;
    payout_rail_stops_and_latches(0, &c);
}

/* Invariant: the sensor at the rail of the drive direction is over-current even where the rail's
 * reading (about 41 A) is below overcurrent_a (60 A here): the true current is beyond the sensor's
 * range. Reeling in and paying out alike. Guards: the rail test reduced to the current comparison
 * (then a saturated sensor under a high threshold is only a stuck sensor, after stuck_ticks). */
static void test_drive_rail_is_overcurrent_below_threshold(void)
{
    mc_config_t c = mc_config_default();
    c.overcurrent_a = 60.0f;
    start(&c);
    fill(900.0f);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    ticks(10);
    plant.forced_raw[1] = 4095;
    ticks((int)c.overcurrent_ticks);
    TEST_ASSERT_EQUAL_HEX32(MC_FAULT_OVERCURRENT(1), telem().fault_flags);
    /* its cause persists while the rail does, though the filtered ~41 A is below the 60 A */
    tick();
    TEST_ASSERT_EQUAL_HEX32(MC_FAULT_OVERCURRENT(1), mc_core_fault_causes(&mc));
    TEST_ASSERT_EQUAL_INT(MC_CLEAR_ERR_PERSISTS, mc_core_request_clear_faults(&mc));
    start(&c);
    fill(-900.0f);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    ticks(10);
    plant.forced_raw[1] = 0;
    payout_rail_stops_and_latches(1, &c);
}

/* Invariant: every resumption restarts the underrun hold: after 30 ticks of HOLDING, a batch that
 * resumes the drive and runs out again is held for the full hold_ticks before the safe-hold.
 * Guards: the hold count carried across a resumption (a later underrun cut short). */
static void test_resume_restarts_hold_count(void)
{
    const mc_config_t c = mc_config_default();
    int i;
    start(NULL);
    fill(700.0f);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 10));
    for (i = 0; i < 40; i++) { tick(); mc_core_feed_watchdog(&mc); } /* 10 points, 30 held */
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_HOLDING, telem().state);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(mc_core_next_tick(&mc), 10));
    for (i = 0; i < 10 + (int)c.hold_ticks; i++) { tick(); mc_core_feed_watchdog(&mc); }
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_HOLDING, telem().state);
    tick();
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_SAFE_HOLD, telem().state);
}

/* Publishes n points of batch straight into the force buffer, as submit does after its checks:
 * how a batch arrives when the tick latched a fault between submit's state check and its
 * publish (the tick preempts the main context). */
static void publish_raw(uint32_t id, uint32_t start_tick, uint16_t n)
{
    uint16_t i;
    TEST_ASSERT_EQUAL_INT(FORCE_BUFFER_OK, force_buffer_begin(&mc.buffer, true));
    for (i = 0; i < n; i++) TEST_ASSERT_EQUAL_INT(FORCE_BUFFER_OK, force_buffer_write_point(&mc.buffer, i, batch[i]));
    TEST_ASSERT_EQUAL_INT(FORCE_BUFFER_OK, force_buffer_publish(&mc.buffer, id, start_tick, n));
}

/* Started with M4's sensor stuck at its rail until the stuck-sensor fault latches (FAULT). */
static void start_latched_stuck_sensor(const mc_config_t *c)
{
    start(NULL);
    plant.forced_raw[3] = 0;
    ticks((int)c->stuck_ticks);
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_FAULT, telem().state);
}

/* Invariant: a latched fault ignores the force buffer, and the clear that ends it starts from no
 * batch: one that reached the buffer as the fault latched never drives, neither during the fault
 * (even after a silence longer than the link timeout: FAULT every tick, no duty) nor after the
 * clear (IDLE through its start tick). Guards: FAULT read like IDLE, and a stale plan resuming
 * the moment the operator clears the fault (it did: the clear did not drop the buffer). */
static void test_fault_ignores_batch_published_after_latch(void)
{
    const mc_config_t c = mc_config_default();
    int i, m;
    start_latched_stuck_sensor(&c);
    ticks((int)c.link_timeout_ticks + 50);
    fill(900.0f);
    publish_raw(99u, mc_core_next_tick(&mc), 10);
    for (i = 0; i < 20; i++) {
        tick();
        TEST_ASSERT_EQUAL_UINT8(MC_STATE_FAULT, telem().state);
        TEST_ASSERT_EQUAL_HEX32(MC_FAULT_STUCK_SENSOR(3), telem().fault_flags);
        for (m = 0; m < (int)MC_NUM_MOTORS; m++) TEST_ASSERT_EQUAL_UINT8(0, out.duty[m]);
    }
    TEST_ASSERT_EQUAL_UINT32(0, telem().underruns);
    publish_raw(100u, mc_core_next_tick(&mc) + 3u, 50);
    plant.forced_raw[3] = -1;
    tick();
    TEST_ASSERT_EQUAL_INT(MC_CLEAR_OK, mc_core_request_clear_faults(&mc));
    ticks(10);
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_IDLE, telem().state);
    for (m = 0; m < (int)MC_NUM_MOTORS; m++) TEST_ASSERT_EQUAL_UINT8(0, out.duty[m]);
}

/* Invariant: a release (mc_core_safe_hold false) arriving in the same tick as the clear of a latched
 * fault does not end the fault on its own: only the clear does, and it drops a batch that reached the
 * buffer as the fault latched (a submit preempted by the tick between its state check and its
 * publish). Released first, the clear would find IDLE, keep the stale batch, and the tick would start
 * it RUNNING. Guards: the release treating FAULT like SAFE_HOLD. */
static void test_release_with_clear_keeps_no_stale_batch(void)
{
    const mc_config_t c = mc_config_default();
    int i, m;
    start_latched_stuck_sensor(&c);
    fill(900.0f);
    publish_raw(99u, mc_core_next_tick(&mc) + 3u, 50);
    plant.forced_raw[3] = -1;
    tick();
    mc_core_safe_hold(&mc, false);
    TEST_ASSERT_EQUAL_INT(MC_CLEAR_OK, mc_core_request_clear_faults(&mc));
    for (i = 0; i < 10; i++) {
        mc_core_feed_watchdog(&mc);
        tick();
        TEST_ASSERT_EQUAL_UINT8(MC_STATE_IDLE, telem().state);
        for (m = 0; m < (int)MC_NUM_MOTORS; m++) TEST_ASSERT_EQUAL_UINT8(0, out.duty[m]);
    }
}

/* Invariant: a tension loop's integral ceiling never passes what full duty delivers: with duty_max
 * 100 (26.06 A) a slack wire at 1500 N (reel-in ceiling 36.5 A) has its ceiling at 26.06 A.
 * Guards: a ceiling above the output range (a wound-up integral that holds full duty). */
static void test_integral_ceiling_within_full_duty(void)
{
    mc_config_t c = mc_config_default();
    c.duty_max = 100u;
    start(&c);
    fill(1500.0f);
    plant.broken[0] = true;
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    ticks(10);
    TEST_ASSERT_EQUAL_FLOAT(100.0f * c.k_pwm_a_per_step, mc.motor[0].pi.cfg.integral_max);
    TEST_ASSERT_EQUAL_UINT8(100, out.duty[0]);
}

/* The board's output stage, as a board overrides the weak default: records the last outputs. */
static mc_outputs_t hal_written;
static unsigned hal_writes;
void mc_hal_write_outputs(const mc_outputs_t *o)
{
    hal_written = *o;
    hal_writes++;
}

/* Invariant: mc_core_run_tick hands the tick's outputs to the board once per tick, the same the
 * telemetry reports (a batch driving motor 0 at 800 N). Guards: outputs computed but never
 * written to the bridge. */
static void test_run_tick_writes_its_outputs(void)
{
    unsigned before;
    int m;
    start(NULL);
    fill(800.0f);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    before = hal_writes;
    mc_core_run_tick(&mc);
    mc_core_run_tick(&mc);
    TEST_ASSERT_EQUAL_UINT(before + 2u, hal_writes);
    for (m = 0; m < (int)MC_NUM_MOTORS; m++) {
        TEST_ASSERT_EQUAL_UINT8(telem().duty[m], hal_written.duty[m]);
        TEST_ASSERT_EQUAL_INT8(telem().direction[m], hal_written.direction[m]);
    }
    TEST_ASSERT_EQUAL_INT8(MOTOR_DIR_REEL_IN, hal_written.direction[0]);
    TEST_ASSERT_TRUE(hal_written.duty[0] > 0u);
}

/* Invariant: every tick publishes its snapshot under a new even sequence number (2 per tick), so a
 * reader that sees the same even number before and after its copy knows no tick wrote between.
 * Guards: a sequence that returns to where it was (a torn copy would pass as whole). */
static void test_telemetry_sequence_advances(void)
{
    start(NULL);
    ticks(7);
    TEST_ASSERT_EQUAL_UINT32(14u, mc.telem_seq);
}

/* Invariant: a batch whose points all lie in the past when the tick first reads it (published late:
 * the main context was preempted between submit's checks and its publish) never drives: an IDLE
 * core stays IDLE, it only counts underruns. Guards: an underrun read outside a drive taken as
 * HOLDING (the stale last point driven). */
static void test_stale_batch_never_drives(void)
{
    int m;
    start(NULL);
    ticks(20);
    fill(900.0f);
    publish_raw(5u, 10u, 3); /* points for ticks 10..12, first read at tick 20 */
    tick();
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_IDLE, telem().state);
    for (m = 0; m < (int)MC_NUM_MOTORS; m++) TEST_ASSERT_EQUAL_UINT8(0, out.duty[m]);
}

/* ------------------------------------- named constants and loop state at their edges */

/* Invariant: the pay-out speed trim restarts at 0 with every pay-out stretch and holds its
 * integral through the spin-up: in ticks 1..9 of a stretch it is proportional only, 0.3 m/s per
 * m/s of speed error (mc_core.c MC_PAYOUT_KP); from tick 10 (MC_PAYOUT_SPINUP_TICKS) it integrates
 * 10 /s x 10 ms of the error a tick (MC_PAYOUT_KI). Checked on two stretches with zero points
 * between (the second must not carry the first's trim or its spin-up count). Guards: the spin-up's
 * length or edge, a trim carried into the next stretch, the gains. */
static void test_payout_trim_spin_up_and_gains(void)
{
    const float target = 1040.0f / 52000.0f; /* 20 mm/s */
    const pi_ctrl_f32_t *pi = &mc.motor[2].speed_pi;
    int i, m, k, stretch;
    drum_start(2, 1.0f, 1.0f, 2.0f, true, 52000.0f);
    for (i = 0; i < (int)MC_BATCH_POINTS; i++)
        for (m = 0; m < (int)MC_NUM_MOTORS; m++) batch[i][m] = i < 30 || i >= 50 ? -1040.0f : 0.0f;
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    for (stretch = 0; stretch < 2; stretch++) {
        float integral = 0.0f;
        for (k = 1; k <= 30; k++) {
            float e;
            tick();
            e = target + telem().line_speed_m_s[2]; /* target - measured pay-out speed */
            TEST_ASSERT_EQUAL_INT8(MOTOR_DIR_PAY_OUT, out.direction[2]);
            if (k < 10) {
                TEST_ASSERT_EQUAL_FLOAT(0.0f, pi->integral);
                TEST_ASSERT_EQUAL_FLOAT(0.3f * e, pi->out);
            } else {
                integral += 10.0f * 0.01f * e;
                TEST_ASSERT_TRUE(fabsf(0.3f * e + integral) < 0.01f); /* inside the trim's clamp: it integrates */
                TEST_ASSERT_EQUAL_FLOAT(integral, pi->integral);
            }
        }
        TEST_ASSERT_TRUE(integral != 0.0f);
        if (stretch == 0) {
            ticks(20); /* points 30..49: no drive */
            TEST_ASSERT_EQUAL_UINT8(0, out.duty[2]);
        }
    }
}

/* Invariant: the speed estimate uses the configured PWM resolution (duty_max + 1 steps are the
 * whole supply): a 127-step bridge's duty d applies d x 12 / 128 V, so a broken wire (the drum
 * spins free) reels in at d x 12 / 128 V / Ke x r / G, less its I R drop. Guards: the speed model
 * left at the default 254 steps (half the speed reported, twice the pay-out duty). */
static void test_speed_estimate_uses_configured_duty_max(void)
{
    mc_config_t c = mc_config_default();
    const float line_per_v_s = 0.0127f / (153.0f * 0.0128f);
    uint8_t duty;
    c.duty_max = 127u;
    c.k_pwm_a_per_step *= 2.0f; /* the same winch: R = 12 / (128 x k_pwm) */
    start(&c);
    plant.ratio = 2.0f;
    plant.broken[1] = true;
    fill(800.0f);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    ticks(20);
    duty = out.duty[1];
    TEST_ASSERT_TRUE(duty > 40u);
    tick();
    TEST_ASSERT_FLOAT_WITHIN(0.002f, (float)duty * 12.0f / 128.0f * line_per_v_s, telem().line_speed_m_s[1]);
}

/* The widest speed the configuration's winch 0 could estimate (mc_config_validate's bound): full
 * duty with no current plus the sensor's widest reading of I R drop. */
static float widest_speed_m_s(const mc_config_t *c)
{
    motor_model_speed_config_t v = motor_model_speed_config_default();
    motor_model_speed_f32_t e;
    v.supply_v = c->supply_v;
    v.resistance_ohm = c->armature_r_ohm[0];
    v.back_emf_v_s_per_rad = c->back_emf_v_s_per_rad[0];
    v.drum_radius_m = c->drum_radius_m;
    v.gear_ratio = c->gear_ratio;
    v.duty_max = c->duty_max;
    TEST_ASSERT_TRUE(motor_model_speed_init_f32(&e, &v));
    return (float)c->duty_max * e.m_s_per_step + c->sensor_supply_v / c->sensitivity_v_per_a * e.m_s_per_a;
}

/* Invariant: the speed bound is 100 m/s inclusive (MC_SPEED_LIMIT_M_S): the drum radius whose
 * widest estimate is the last float at or below 100 m/s is accepted (on x86-64 it is exactly 100
 * m/s), the next float radius (a widest estimate a float step above) refused. Guards: the bound
 * moved or made exclusive. */
static void test_config_speed_bound_exact(void)
{
    mc_config_t c = mc_config_default();
    float r = c.drum_radius_m * 100.0f / widest_speed_m_s(&c);
    int k;
    for (k = 0; k < 4096 && (c.drum_radius_m = r, widest_speed_m_s(&c)) > 100.0f; k++) r = nextafterf(r, 0.0f);
    for (k = 0; k < 4096; k++) {
        c.drum_radius_m = nextafterf(r, INFINITY);
        if (widest_speed_m_s(&c) > 100.0f) break;
        r = c.drum_radius_m;
    }
    c.drum_radius_m = r;
    TEST_ASSERT_TRUE(widest_speed_m_s(&c) <= 100.0f);
    TEST_ASSERT_EQUAL_INT(MC_CONFIG_OK, mc_config_validate(&c));
    c.drum_radius_m = nextafterf(r, INFINITY);
    TEST_ASSERT_TRUE(widest_speed_m_s(&c) > 100.0f && widest_speed_m_s(&c) < 100.001f);
    TEST_ASSERT_EQUAL_INT(MC_CONFIG_ERR_WINCH, mc_config_validate(&c));
}

/* Invariant: a hold request is taken once, and a release only ends a SAFE_HOLD: a release with no
 * hold in force, sent while HOLDING after an underrun, leaves the hold of the last point running;
 * the underrun's SAFE_HOLD that follows stays SAFE_HOLD (the release is not applied again).
 * Guards: the request word left set (every later safe-hold undone at the next tick), a release
 * that stops a drive. */
static void test_hold_requests_taken_once(void)
{
    const mc_config_t c = mc_config_default();
    start(NULL);
    fill(800.0f);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 10));
    ticks(12); /* 10 points, then 2 underrun ticks */
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_HOLDING, telem().state);
    mc_core_safe_hold(&mc, false);
    tick();
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_HOLDING, telem().state);
    TEST_ASSERT_TRUE(out.duty[0] > 0u);
    ticks((int)c.hold_ticks - 3); /* the hold_ticks-th underrun tick: still holding */
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_HOLDING, telem().state);
    tick();
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_SAFE_HOLD, telem().state);
    TEST_ASSERT_EQUAL_HEX32(MC_FLAG_UNDERRUN, telem().fault_flags);
    ticks(5);
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_SAFE_HOLD, telem().state);
    TEST_ASSERT_EQUAL_HEX32(MC_FLAG_UNDERRUN, telem().fault_flags);
}

/* Invariant: a requested zero is taken only without drive and from full filters of undriven
 * samples: after a drive of motor m alone (whichever m), it waits filter_window undriven ticks;
 * while RUNNING it waits even with every set-point 0 (nothing driven), and is taken at the tick
 * the drive stops; after a config change (the filters restart) it waits until they are full
 * again. Guards: a motor's duty left out of the undriven count, the state or the fill check
 * dropped. */
static void test_zero_calibration_waits_for_every_motor_and_no_drive(void)
{
    mc_config_t c = mc_config_default();
    int m, mm, i, k;
    for (m = 0; m < (int)MC_NUM_MOTORS; m++) {
        start(NULL);
        plant.zero_v = 1.70f;
        ticks((int)c.filter_window);
        for (i = 0; i < (int)MC_BATCH_POINTS; i++)
            for (mm = 0; mm < (int)MC_NUM_MOTORS; mm++) batch[i][mm] = mm == m ? 900.0f : 0.0f;
        TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(mc_core_next_tick(&mc), 100));
        ticks(30);
        TEST_ASSERT_TRUE(out.duty[m] > 0u);
        mc_core_safe_hold(&mc, true);
        tick();
        mc_core_calibrate_zero(&mc);
        for (k = 0; k < (int)c.filter_window - 1; k++) {
            tick();
            for (mm = 0; mm < (int)MC_NUM_MOTORS; mm++) TEST_ASSERT_EQUAL_FLOAT(1.65f, mc.motor[mm].sensor.zero_v);
        }
        tick();
        for (mm = 0; mm < (int)MC_NUM_MOTORS; mm++) TEST_ASSERT_FLOAT_WITHIN(0.001f, 1.70f, mc.motor[mm].sensor.zero_v);
    }
    start(NULL);
    plant.zero_v = 1.70f;
    ticks((int)c.filter_window);
    fill(0.0f);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(mc_core_next_tick(&mc), 100));
    tick();
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_RUNNING, telem().state);
    mc_core_calibrate_zero(&mc);
    ticks(20);
    TEST_ASSERT_EQUAL_FLOAT(1.65f, mc.motor[0].sensor.zero_v);
    mc_core_safe_hold(&mc, true);
    tick();
    TEST_ASSERT_FLOAT_WITHIN(0.001f, 1.70f, mc.motor[0].sensor.zero_v);
    start(NULL);
    plant.zero_v = 1.70f;
    ticks(3 * (int)c.filter_window);
    c.filter_window = 50u;
    TEST_ASSERT_EQUAL_INT(MC_CONFIG_OK, mc_core_set_config(&mc, &c));
    mc_core_calibrate_zero(&mc);
    for (k = 0; k < (int)c.filter_window - 1; k++) {
        tick();
        TEST_ASSERT_EQUAL_FLOAT(1.65f, mc.motor[0].sensor.zero_v);
    }
    tick(); /* the restarted filter's window-th sample */
    TEST_ASSERT_FLOAT_WITHIN(0.001f, 1.70f, mc.motor[0].sensor.zero_v);
}

/* Invariant: a drive stop restarts every motor's tension loop: resumed after a commanded hold
 * with a new set-point, each motor starts from the model's current for it (800 N: 47.5 steps ->
 * 48), not from the integral it had at 2000 N. Guards: a motor skipped by the stop, or its mode
 * left TENSION (no bumpless restart). */
static void test_every_motor_restarts_after_a_stop(void)
{
    int m;
    start(NULL);
    fill(2000.0f);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    ticks(30);
    for (m = 0; m < (int)MC_NUM_MOTORS; m++) TEST_ASSERT_UINT32_WITHIN(2, 107, out.duty[m]); /* 28 A */
    mc_core_safe_hold(&mc, true);
    tick();
    mc_core_safe_hold(&mc, false);
    tick();
    fill(800.0f);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(mc_core_next_tick(&mc), 100));
    tick();
    for (m = 0; m < (int)MC_NUM_MOTORS; m++) TEST_ASSERT_EQUAL_UINT8(48, out.duty[m]);
}

/* Invariant: a fault count saturates at its limit even at the largest one (65535 ticks): a
 * sensor stuck for longer still shows its cause. Guards: a count that steps past its limit (at
 * 65535 it wraps to 0 and the cause vanishes while the sensor is still dead). */
static void test_fault_count_saturates_at_the_largest_limit(void)
{
    mc_config_t c = mc_config_default();
    long k;
    c.stuck_ticks = 65535u;
    start(&c);
    plant.forced_raw[2] = 4095;
    for (k = 0; k < 65534L; k++) tick();
    TEST_ASSERT_EQUAL_HEX32(0, telem().fault_flags);
    tick();
    TEST_ASSERT_EQUAL_HEX32(MC_FAULT_STUCK_SENSOR(2), telem().fault_flags);
    for (k = 0; k < 3; k++) {
        tick();
        TEST_ASSERT_EQUAL_HEX32(MC_FAULT_STUCK_SENSOR(2), mc_core_fault_causes(&mc));
    }
}

/* Ticks until motor 4's broken wire (800 N) latches slack with slack_ticks 150, the set-points
 * of ticks 10 .. first_tension - 1 being `before` (first_tension 0: tension throughout). */
static int slack_trip_after(float before, int first_tension)
{
    mc_config_t c = mc_config_default();
    int i, m, n;
    c.slack_ticks = 150u;
    start(&c);
    plant.broken[4] = true;
    for (n = 0; n < 1000; n++) {
        if (n % 100 == 0) {
            for (i = 0; i < (int)MC_BATCH_POINTS; i++)
                for (m = 0; m < (int)MC_NUM_MOTORS; m++)
                    batch[i][m] = n + i >= 10 && n + i < first_tension ? before : 800.0f;
            TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(mc_core_next_tick(&mc), 100));
        }
        tick();
        if (telem().fault_flags != 0u) {
            TEST_ASSERT_EQUAL_HEX32(MC_FAULT_SLACK_WIRE(4), telem().fault_flags);
            return n + 1;
        }
    }
    return -1;
}

/* Invariant: a zero point and a driven pay-out stand the slack count still: a broken wire latches
 * after as many counted tension ticks as from a fresh start (150), later only by the ticks it was
 * not in tension and the first one back (MC_FRESH_TICKS - 1: it still shows the drive before).
 * 10 tension ticks, then one zero point (tension again from tick 11: 1 + 1 ticks later) or 110
 * pay-out points (100 taken up: the count goes on, MC_SLACK_HOLD_TICKS; 10 driven; tension from
 * tick 120: 10 + 1 later). Guards: a restart (the fault 9 ticks later still) and a count that
 * goes on through the zero point or the driven pay-out (a tick or 10 early). */
static void test_slack_count_stands_still_off_tension(void)
{
    int fresh = slack_trip_after(0.0f, 0);
    TEST_ASSERT_TRUE(fresh > 150 && fresh < 160);
    TEST_ASSERT_EQUAL_INT(fresh + 1 + 1, slack_trip_after(0.0f, 11));
    TEST_ASSERT_EQUAL_INT(fresh + 10 + 1, slack_trip_after(-1000.0f, 120));
}

/* Invariant: every point and motor of a batch is validated, the first ones included: a NaN or
 * an out-of-range set-point at point 0, motor 0 refuses the batch. Guards: a check loop that
 * starts at point 1 or motor 1. */
static void test_submit_validates_the_first_point_and_motor(void)
{
    start(NULL);
    fill(600.0f);
    batch[0][0] = NAN;
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_ERR_NON_FINITE, submit(0, 100));
    batch[0][0] = 3000.5f;
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_ERR_RANGE, submit(0, 1));
    TEST_ASSERT_FALSE(force_buffer_pending(&mc.buffer, NULL));
    batch[0][0] = 3000.0f;
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 1));
}

/* Motor 1 pulled out by the frame (5 A of current on top of what its drive makes: its drum turns
 * outward), 5 pay-out ticks, then tension at 462 N (8 A); at tension tick `at` its reading drops
 * to 6 A, below slack_current_a, and the loop restarts at its 32.8 A ceiling (126 steps). Returns
 * that tick's duty. */
static uint8_t coast_restart_duty(int at)
{
    int i, m, k;
    start(NULL);
    plant.bemf_a[1] = -5.0f;
    for (i = 0; i < (int)MC_BATCH_POINTS; i++)
        for (m = 0; m < (int)MC_NUM_MOTORS; m++) batch[i][m] = i < 5 ? -500.0f : 462.0f;
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    ticks(5);
    for (k = 1; k < at; k++) {
        tick();
        if (k >= 5) TEST_ASSERT_TRUE(out.duty[1] < 20u); /* the loop's own ~12 steps: the limit only caps */
    }
    plant.forced_raw[1] = raw_of_amps(6.0f, plant.zero_v);
    tick();
    TEST_ASSERT_EQUAL_HEX32(0, telem().fault_flags);
    return out.duty[1];
}

/* Invariant: after a pay-out the drive is limited by the drum's outward speed for exactly 30
 * tension ticks (MC_COAST_TICKS), and the limit only caps the loop's duty: a restart at the
 * ceiling on the 30th tick drives what the ceiling's current needs at that speed (115 steps: the
 * drum's back-EMF adds the rest), on the 31st the ceiling's own 126 steps. Guards: the coast
 * window's length, a countdown that never ends, a limit that sets the duty instead of capping it. */
static void test_coast_limit_lasts_coast_ticks(void)
{
    TEST_ASSERT_UINT32_WITHIN(2, 115, coast_restart_duty(30)); /* the reading in ADC steps */
    TEST_ASSERT_EQUAL_UINT8(126, coast_restart_duty(31));
}

#ifdef MC_TEST_PREEMPT
/* A tick preempting mc_core_get_telemetry between its two reads of the sequence counter, as the
 * tick context preempts the main one. The core lives in pages of its own (mmap), and the one
 * holding telem_seq is made inaccessible: each access to it faults and is let through for one
 * instruction (the trap flag); after a read of the counter that starts an attempt (the odd-numbered
 * reads: s1) a whole tick runs, up to preempt_left times. */
static struct {
    mc_core_t *core;
    char *page;
    size_t len;
    int seq_reads;
    bool seq_read_now; /* the faulting access was a read of telem_seq */
    bool every_access;  /* a tick after every access to the page, not only after s1 */
    int accesses;       /* accesses to the page so far */
    int at_access;      /* a tick after this access only (and not after s1): 0 none */
    int preempt_left;
} pre;

static void on_fault(int sig, siginfo_t *si, void *ctx)
{
    ucontext_t *uc = (ucontext_t *)ctx;
    (void)sig;
    pre.seq_read_now = (char *)si->si_addr == (char *)&pre.core->telem_seq;
    if (pre.seq_read_now && pre.at_access == 0) pre.seq_reads++;
    (void)mprotect(pre.page, pre.len, PROT_READ | PROT_WRITE);
    uc->uc_mcontext.gregs[REG_EFL] |= 0x100; /* trap after the faulting instruction */
}

static void on_trap(int sig, siginfo_t *si, void *ctx)
{
    ucontext_t *uc = (ucontext_t *)ctx;
    (void)sig;
    (void)si;
    uc->uc_mcontext.gregs[REG_EFL] &= ~0x100;
    pre.accesses++;
    if ((pre.every_access || pre.accesses == pre.at_access || (pre.seq_read_now && (pre.seq_reads & 1) != 0))
        && pre.preempt_left > 0) {
        const uint16_t raw[MC_NUM_MOTORS] = {2048, 2048, 2048, 2048, 2048};
        mc_outputs_t o;
        pre.preempt_left--;
        mc_core_tick(pre.core, raw, &o);
    }
    (void)mprotect(pre.page, pre.len, PROT_NONE);
}

static void preempt_handlers(bool install)
{
    static struct sigaction old_segv, old_trap;
    struct sigaction segv, trap;
    if (!install) {
        TEST_ASSERT_EQUAL_INT(0, sigaction(SIGSEGV, &old_segv, NULL));
        TEST_ASSERT_EQUAL_INT(0, sigaction(SIGTRAP, &old_trap, NULL));
        return;
    }
    memset(&segv, 0, sizeof segv);
    memset(&trap, 0, sizeof trap);
    segv.sa_sigaction = on_fault;
    segv.sa_flags = SA_SIGINFO;
    trap.sa_sigaction = on_trap;
    trap.sa_flags = SA_SIGINFO;
    sigemptyset(&segv.sa_mask);
    sigemptyset(&trap.sa_mask);
    TEST_ASSERT_EQUAL_INT(0, sigaction(SIGSEGV, &segv, &old_segv));
    TEST_ASSERT_EQUAL_INT(0, sigaction(SIGTRAP, &trap, &old_trap));
}

/* A core in pages of its own (mmap), laid out so that byte `split` of its field at `field_off`
 * (up to 15 bytes more: the core's alignment) lies at the start of a page; pre.page is that page.
 * Returns the mapping (len bytes). */
static void *preempt_core(size_t field_off, size_t split, size_t *len)
{
    const size_t page = (size_t)sysconf(_SC_PAGESIZE);
    char *mem, *boundary;
    *len = sizeof(mc_core_t) + 3u * page;
    mem = (char *)mmap(NULL, *len, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    TEST_ASSERT_TRUE(mem != (char *)MAP_FAILED);
    boundary = mem + ((field_off + split) / page + 1u) * page;
    pre.core = (mc_core_t *)(void *)(((uintptr_t)(boundary - field_off - split) + 15u) & ~(uintptr_t)15u);
    pre.page = (char *)((uintptr_t)((char *)pre.core + field_off + split) & ~(uintptr_t)(page - 1u));
    pre.len = page;
    TEST_ASSERT_TRUE((char *)pre.core >= mem && (char *)(pre.core + 1) <= mem + *len);
    TEST_ASSERT_EQUAL_INT(MC_CONFIG_OK, mc_core_init(pre.core, NULL));
    return mem;
}

/* mc_core_get_telemetry of pre.core with `preemptions` ticks, one after each of its first reads. */
static bool telemetry_preempted(int preemptions, mc_telemetry_t *t)
{
    bool ok;
    preempt_handlers(true);
    pre.seq_reads = 0;
    pre.every_access = false;
    pre.accesses = 0;
    pre.preempt_left = preemptions;
    (void)mprotect(pre.page, pre.len, PROT_NONE);
    ok = mc_core_get_telemetry(pre.core, t);
    (void)mprotect(pre.page, pre.len, PROT_READ | PROT_WRITE);
    preempt_handlers(false);
    return ok;
}
#endif

/* Invariant: a telemetry read retries a preempted copy: with a tick between its two reads of the
 * sequence counter on each of its first 3 attempts it still returns the snapshot of the last of
 * those ticks, whole (4 attempts, mc_core.c TELEMETRY_RETRIES); preempted on all 4 it gives up and
 * leaves *out unchanged. Guards: the retry count, a torn or stale snapshot returned. */
static void test_telemetry_retries_preempted_reads(void)
{
#ifdef MC_TEST_PREEMPT
    const uint16_t raw[MC_NUM_MOTORS] = {2048, 2048, 2048, 2048, 2048};
    mc_telemetry_t t;
    int k;
    size_t len;
    void *mem = preempt_core(offsetof(mc_core_t, telem_seq), 0u, &len);
    for (k = 0; k < 5; k++) mc_core_tick(pre.core, raw, &out);
    memset(&t, 0, sizeof t);
    TEST_ASSERT_TRUE(telemetry_preempted(3, &t));
    TEST_ASSERT_EQUAL_UINT32(7, t.tick); /* ticks 5, 6 and 7 ran during the read */
    TEST_ASSERT_EQUAL_UINT32(8, mc_core_next_tick(pre.core));
    TEST_ASSERT_EQUAL_UINT32(16, pre.core->telem_seq);
    memset(&t, 0xA5, sizeof t);
    TEST_ASSERT_FALSE(telemetry_preempted(4, &t));
    TEST_ASSERT_EQUAL_UINT32(0xA5A5A5A5u, t.tick);
    TEST_ASSERT_EQUAL_UINT32(12, mc_core_next_tick(pre.core));
    TEST_ASSERT_TRUE(telemetry_preempted(0, &t));
    TEST_ASSERT_EQUAL_UINT32(11, t.tick);
    TEST_ASSERT_EQUAL_INT(0, munmap(mem, len));
#else
    TEST_IGNORE_MESSAGE("needs x86-64 Linux (single-stepping the reader)");
#endif
}

/* Invariant: a broken wire is found at any target, the high ones included: at 2000 N the loop's
 * reel-in ceiling (28 + 15 = 43 A) is below slack_reel_current_ratio x the target's current
 * (2 x 28 = 56 A), and a drive at the ceiling counts as reeling: the fault latches within
 * slack_ticks + a few. Guards: the reeling threshold not capped at the ceiling (or the drive at it
 * not counted: >= made >), which leaves a broken wire at a high target unseen. */
static void test_slack_wire_found_at_a_high_target(void)
{
    const int trip = slack_trip_ticks(2000.0f, 400.0f, 50u, 1000);
    TEST_ASSERT_TRUE(trip >= 50 && trip <= 60);
}

/* Invariant: the fresh ticks of a tension stretch give no slack verdict, whatever the ratio: one
 * tension tick between pay-outs, with slack_reel_current_ratio 0.5 (the warm start's 12.4 A is
 * above 0.5 x 12.4), leaves the pay-out after it driven, not taken up. Guards: the verdict taken
 * on a fresh tick (the reading still shows the pay-out). */
static void test_fresh_tick_gives_no_reeling_verdict(void)
{
    mc_config_t c = mc_config_default();
    int i, m;
    c.slack_reel_current_ratio = 0.5f;
    start(&c);
    for (i = 0; i < (int)MC_BATCH_POINTS; i++)
        for (m = 0; m < (int)MC_NUM_MOTORS; m++) batch[i][m] = i == 10 ? 800.0f : -1000.0f;
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    ticks(11);
    TEST_ASSERT_EQUAL_INT8(MOTOR_DIR_REEL_IN, out.direction[0]); /* point 10 */
    tick();
    for (m = 0; m < (int)MC_NUM_MOTORS; m++) {
        TEST_ASSERT_EQUAL_INT8(MOTOR_DIR_PAY_OUT, out.direction[m]);
        TEST_ASSERT_TRUE(out.duty[m] > 0u);
    }
}

/* Invariant: a tension stretch stays settled however long it lasts: a broken wire with the largest
 * slack_ticks (65535) latches exactly 65535 - 50 ticks after one with 50 (the count never stops
 * on the way). Guards: a fresh-tick count that wraps (the stretch read as fresh again after 65536
 * ticks: the count stands still for two ticks). */
static void test_long_tension_stretch_stays_settled(void)
{
    const int short_trip = slack_trip_ticks(150.0f, 120.0f, 50u, 1000);
    TEST_ASSERT_EQUAL_INT(short_trip + 65535 - 50, slack_trip_ticks(150.0f, 120.0f, 65535u, 70000));
}

/* Invariant: a drive of one duty step is a drive, in both directions: a tension target whose model
 * current rounds to one step (k_pwm 2 A/step, no stall current: 154 N -> 2 A) reels in at duty 1
 * with its direction set, and its telemetry says so; a pay-out from a standing drum limited to one
 * step (no stall current: 20 N -> 0.26 A x R 0.18 ohm = 1.0 step of 47 mV) pays out at duty 1.
 * Guards: the direction dropped below a larger duty. */
static void test_drive_at_duty_one(void)
{
    mc_config_t c = mc_config_default();
    c.k_pwm_a_per_step = 2.0f;
    c.stall_current_a = 0.0f;
    c.slack_current_a = 1.0f;
    start(&c);
    fill(154.0f);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    tick();
    TEST_ASSERT_EQUAL_UINT8(1, out.duty[0]);
    TEST_ASSERT_EQUAL_INT8(MOTOR_DIR_REEL_IN, out.direction[0]);
    TEST_ASSERT_EQUAL_INT8(MOTOR_DIR_REEL_IN, telem().direction[0]);
    c = mc_config_default();
    c.stall_current_a = 0.0f;
    start(&c);
    fill(-20.0f);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    tick();
    TEST_ASSERT_EQUAL_UINT8(1, out.duty[0]);
    TEST_ASSERT_EQUAL_INT8(MOTOR_DIR_PAY_OUT, out.direction[0]);
}

/* Invariant: a take-up is decided by the last settled tick of the tension stretch just before the
 * pay-out: a slack wire's stretch arms 100 ticks (1 s, MC_SLACK_HOLD_TICKS: docs/lib-mc_core.md's
 * measured choice) of take-up, but a zero point and then a tension stretch too short to settle
 * (one tick) leave nothing to take up, and the pay-out after it is driven. Guards: a new tension
 * stretch keeping the take-up of one before it; the take-up's length. */
static void test_new_tension_stretch_forgets_an_older_take_up(void)
{
    int i, m;
    start(NULL);
    for (i = 0; i < (int)MC_BATCH_POINTS; i++)
        for (m = 0; m < (int)MC_NUM_MOTORS; m++) batch[i][m] = i < 15 || i == 16 ? 800.0f : i == 15 ? 0.0f : -1000.0f;
    plant.broken[1] = true;
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    ticks(15);
    TEST_ASSERT_EQUAL_UINT8(100, mc.motor[1].slack_hold_ticks); /* reeling at the end: 1 s of take-up */
    ticks(2); /* the zero point, one fresh tension tick */
    tick();
    TEST_ASSERT_EQUAL_INT8(MOTOR_DIR_PAY_OUT, out.direction[1]);
    TEST_ASSERT_TRUE(out.duty[1] > 0u);
}

/* Invariant: a tension stretch starts bumplessly at the model's current for its target whatever
 * the reading and the integral clamp: with integral_clamp 10 A and the wire pulled out (16 A flowing
 * before the drive starts), 462 N starts at 8 A (duty 31), not lower. Guards: the integral not held
 * for the fresh start (the restart's pre-subtracted step then hits the 10 A clamp). */
static void test_tension_start_bumpless_under_a_low_clamp(void)
{
    mc_config_t c = mc_config_default();
    c.integral_clamp = 10.0f;
    start(&c);
    plant.bemf_a[0] = -16.0f;
    ticks(3);
    fill(462.0f);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(mc_core_next_tick(&mc), 100));
    tick();
    TEST_ASSERT_EQUAL_UINT8(31, out.duty[0]);
    TEST_ASSERT_EQUAL_INT8(MOTOR_DIR_REEL_IN, out.direction[0]);
}

/* Invariant: the coast limit after a pay-out binds only while the drum still turns outward (speed
 * < 0): a broken wire (the drum spins free) reeled in at the ceiling right after a pay-out, on a
 * winch of low armature resistance (0.09 ohm: the limit's duty for the ceiling's current at a
 * small inward speed, ~111 steps, or standing, 63, is below the ceiling's 126), drives the
 * ceiling's duty once its drum turns inward or stands. Guards: the limit applied at an inward or
 * zero speed. */
static void test_coast_limit_only_while_paying_out(void)
{
    mc_config_t c = mc_config_default();
    int i, m;
    c.armature_r_ohm[2] = 0.09f;
    start(&c);
    for (i = 0; i < (int)MC_BATCH_POINTS; i++)
        for (m = 0; m < (int)MC_NUM_MOTORS; m++) batch[i][m] = i == 0 ? -1000.0f : 800.0f;
    plant.broken[2] = true;
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    ticks(2); /* the pay-out, the fresh tension tick (warm start) */
    TEST_ASSERT_TRUE(telem().line_speed_m_s[2] < 0.0f);
    tick(); /* settled: the loop restarts at its ceiling */
    TEST_ASSERT_TRUE(telem().line_speed_m_s[2] > 0.0f); /* reeling in: the warm start's drive */
    TEST_ASSERT_EQUAL_UINT8(126, out.duty[2]);            /* 32.8 A / 0.2606 */
    /* A fast pay-out (29 mm/s): the first tension tick's limit is no drive at all; at the next the
     * drum reads as standing (speed exactly 0: undriven, no current), and the restart at the
     * ceiling is not limited. */
    start(&c);
    for (i = 0; i < (int)MC_BATCH_POINTS; i++)
        for (m = 0; m < (int)MC_NUM_MOTORS; m++) batch[i][m] = i < 40 ? -1500.0f : 800.0f;
    plant.broken[2] = true;
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    ticks(41);
    TEST_ASSERT_EQUAL_INT8(MOTOR_DIR_NONE, out.direction[2]);
    TEST_ASSERT_EQUAL_UINT8(0, out.duty[2]);
    tick();
    TEST_ASSERT_EQUAL_FLOAT(0.0f, telem().line_speed_m_s[2]);
    TEST_ASSERT_EQUAL_UINT8(126, out.duty[2]);
}

/* Invariant: a zero point is no drive and no slack evidence: between a taut wire's tension stretch
 * and a pay-out, one zero point leaves the pay-out driven at once (nothing to take up). Guards: a
 * zero set-point run through the tension loop (its 0 A "drive" reads as reeling, and the pay-out
 * after it is held back as a take-up at 0 N). */
static void test_zero_point_leaves_no_take_up(void)
{
    int i, m;
    start(NULL);
    for (i = 0; i < (int)MC_BATCH_POINTS; i++)
        for (m = 0; m < (int)MC_NUM_MOTORS; m++) batch[i][m] = i < 15 ? 800.0f : i == 15 ? 0.0f : -1000.0f;
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    ticks(16);
    TEST_ASSERT_EQUAL_UINT8(0, out.duty[3]);
    tick();
    for (m = 0; m < (int)MC_NUM_MOTORS; m++) {
        TEST_ASSERT_EQUAL_INT8(MOTOR_DIR_PAY_OUT, out.direction[m]);
        TEST_ASSERT_TRUE(out.duty[m] > 0u);
    }
}

/* Invariant: a table load preempted by ticks never installs a half-written table: with a tick after
 * every store into the second half of the pending table while mc_core_load_adc_table copies a new
 * one in (table a installed before it, table c handed over and still pending), the table in force
 * is still a, whole, when the load returns, and the new one, whole, after the next tick. Guards:
 * the pending flag not cleared before the copy (a tick then installs a mix of c and the new one). */
static void test_adc_table_load_preempted(void)
{
#ifdef MC_TEST_PREEMPT
    const uint16_t raw[MC_NUM_MOTORS] = {2048, 2048, 2048, 2048, 2048};
    adc_lut_t a, b, c;
    uint8_t img_a[ADC_LUT_IMAGE_BYTES], img_b[ADC_LUT_IMAGE_BYTES], img_c[ADC_LUT_IMAGE_BYTES];
    size_t len;
    void *mem = preempt_core(offsetof(mc_core_t, pending_lut), sizeof(adc_lut_t) / 2u, &len);
    TEST_ASSERT_EQUAL_INT(ADC_LUT_OK, adc_lut_init_linear(&a, 3.0f));
    TEST_ASSERT_EQUAL_INT(ADC_LUT_OK, adc_lut_init_linear(&b, 3.2f));
    TEST_ASSERT_EQUAL_INT(ADC_LUT_OK, adc_lut_init_linear(&c, 3.1f));
    TEST_ASSERT_EQUAL_INT(ADC_LUT_OK, adc_lut_serialise(&a, img_a, sizeof img_a));
    TEST_ASSERT_EQUAL_INT(ADC_LUT_OK, adc_lut_serialise(&b, img_b, sizeof img_b));
    TEST_ASSERT_EQUAL_INT(ADC_LUT_OK, adc_lut_serialise(&c, img_c, sizeof img_c));
    TEST_ASSERT_EQUAL_INT(ADC_LUT_OK, mc_core_load_adc_table(pre.core, img_a, sizeof img_a));
    mc_core_tick(pre.core, raw, &out);
    TEST_ASSERT_EQUAL_MEMORY(&a, &pre.core->lut, sizeof a);
    /* a table handed over and not yet installed: the next load replaces it */
    TEST_ASSERT_EQUAL_INT(ADC_LUT_OK, mc_core_load_adc_table(pre.core, img_c, sizeof img_c));
    preempt_handlers(true);
    pre.every_access = true;
    pre.at_access = 0;
    pre.preempt_left = 1000;
    (void)mprotect(pre.page, pre.len, PROT_NONE);
    TEST_ASSERT_EQUAL_INT(ADC_LUT_OK, mc_core_load_adc_table(pre.core, img_b, sizeof img_b));
    (void)mprotect(pre.page, pre.len, PROT_READ | PROT_WRITE);
    preempt_handlers(false);
    TEST_ASSERT_TRUE(pre.preempt_left < 1000); /* ticks ran during the copy */
    TEST_ASSERT_EQUAL_MEMORY(&a, &pre.core->lut, sizeof a);
    mc_core_tick(pre.core, raw, &out);
    TEST_ASSERT_EQUAL_MEMORY(&b, &pre.core->lut, sizeof b);
    TEST_ASSERT_EQUAL_INT(0, munmap(mem, len));
#else
    TEST_IGNORE_MESSAGE("needs x86-64 Linux (single-stepping the main context)");
#endif
}

/* Invariant: the table loads refuse a NULL core (ADC_LUT_ERR_NULL) before reading anything, with
 * a valid image too. Guards: a load that dereferences NULL. */
static void test_adc_table_load_null_core(void)
{
    adc_lut_t lut;
    uint8_t img[ADC_LUT_IMAGE_BYTES];
    TEST_ASSERT_EQUAL_INT(ADC_LUT_OK, adc_lut_init_linear(&lut, 3.3f));
    TEST_ASSERT_EQUAL_INT(ADC_LUT_OK, adc_lut_serialise(&lut, img, sizeof img));
    TEST_ASSERT_EQUAL_INT(ADC_LUT_ERR_NULL, mc_core_load_adc_table(NULL, img, sizeof img));
    TEST_ASSERT_EQUAL_INT(ADC_LUT_ERR_NULL, mc_core_load_adc_table_from_storage(NULL));
}

/* Invariant: the telemetry sequence check is wrap-safe: with the counter about to wrap (0xFFFFFFFE)
 * and a tick preempting the read in the middle of its copy (the counter goes on to 0), the torn
 * copy is refused and the next attempt returns the new tick's snapshot, whole. Guards: a sequence
 * compared by order (s1 >= s2 takes the torn copy across the wrap). */
static void test_telemetry_torn_copy_refused_across_the_wrap(void)
{
#ifdef MC_TEST_PREEMPT
    const uint16_t raw[MC_NUM_MOTORS] = {2048, 2048, 2048, 2048, 2048};
    mc_telemetry_t t;
    int k;
    size_t len;
    void *mem = preempt_core(offsetof(mc_core_t, telem_seq), 0u, &len);
    for (k = 0; k < 5; k++) mc_core_tick(pre.core, raw, &out);
    pre.core->telem_seq = 0xFFFFFFFEu;
    pre.at_access = 2; /* after the counter's read, the copy's first access */
    TEST_ASSERT_TRUE(telemetry_preempted(1, &t));
    pre.at_access = 0;
    TEST_ASSERT_EQUAL_INT(0, pre.preempt_left);
    TEST_ASSERT_EQUAL_UINT32(0u, pre.core->telem_seq);
    TEST_ASSERT_EQUAL_UINT32(5, t.tick); /* the preempting tick's snapshot */
    TEST_ASSERT_EQUAL_MEMORY(&pre.core->telem, &t, offsetof(mc_telemetry_t, paid_out_m));
    TEST_ASSERT_EQUAL_INT(0, munmap(mem, len));
#else
    TEST_IGNORE_MESSAGE("needs x86-64 Linux (single-stepping the reader)");
#endif
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_config_default_matches_rig);
    RUN_TEST(test_config_validation_reasons);
    RUN_TEST(test_init_rejects_bad_config);
    RUN_TEST(test_set_config);
    RUN_TEST(test_get_config_sees_pending_change);
    RUN_TEST(test_idle_no_drive);
    RUN_TEST(test_submit_rejections_change_nothing);
    RUN_TEST(test_batch_starts_on_its_tick_with_setpoint_actions);
    RUN_TEST(test_batch_replaces_rest_at_start_tick);
    RUN_TEST(test_closed_loop_tracks_tension);
    RUN_TEST(test_reel_in_back_emf_and_stop);
    RUN_TEST(test_reel_in_headroom_bounds_slack_take_up);
    RUN_TEST(test_reel_in_headroom_between_its_bounds);
    RUN_TEST(test_slack_wire_reeled_at_once);
    RUN_TEST(test_slack_wire_not_paid_out);
    RUN_TEST(test_slack_take_up_is_bounded);
    RUN_TEST(test_slack_take_up_ends_when_taut);
    RUN_TEST(test_brief_reel_in_still_pays_out);
    RUN_TEST(test_slack_count_carries_through_take_up);
    RUN_TEST(test_payout_pulse_drives_at_once);
    RUN_TEST(test_payout_follows_speed_target);
    RUN_TEST(test_payout_current_limited_and_trim_clamped);
    RUN_TEST(test_tension_after_fast_payout_limits_current);
    RUN_TEST(test_underrun_holds_then_safe_hold_then_resumes);
    RUN_TEST(test_link_watchdog);
    RUN_TEST(test_commanded_safe_hold);
    RUN_TEST(test_overcurrent_at_drive_rail);
    RUN_TEST(test_overcurrent_threshold_and_persistence);
    RUN_TEST(test_stuck_sensor_when_idle);
    RUN_TEST(test_stuck_at_opposite_rail_while_driving);
    RUN_TEST(test_slack_wire_detected_and_not_false);
    RUN_TEST(test_slack_check_arms_at_configured_force);
    RUN_TEST(test_slack_check_trips_after_configured_time);
    RUN_TEST(test_clear_faults);
    RUN_TEST(test_request_clear_refused_while_sensor_at_rail);
    RUN_TEST(test_request_clear_refused_while_overcurrent_flows);
    RUN_TEST(test_request_clear_slack_accepted_busy_while_driving);
    RUN_TEST(test_zero_calibration);
    RUN_TEST(test_adc_table_load);
    RUN_TEST(test_run_tick_with_default_hal);
    RUN_TEST(test_telemetry_matches_outputs);
    RUN_TEST(test_tick_wrap);
    RUN_TEST(test_waiting_batch_replaced_only_by_earlier_start);
    RUN_TEST(test_resume_from_holding);
    RUN_TEST(test_speed_estimate_per_winch_in_telemetry);
    RUN_TEST(test_speed_estimate_pay_out);
    RUN_TEST(test_speed_zero_without_drive);
    RUN_TEST(test_paid_out_integrates_reported_speed);
    RUN_TEST(test_paid_out_long_run_across_tick_wrap);
    RUN_TEST(test_init_defines_every_byte);
    RUN_TEST(test_config_speed_fields_validated);
    RUN_TEST(test_config_speed_defaults_match_rig);
    RUN_TEST(test_config_every_float_field_checked_finite);
    RUN_TEST(test_config_bounds_on_both_sides);
    RUN_TEST(test_init_state_before_first_tick);
    RUN_TEST(test_overcurrent_at_exact_threshold_paying_out);
    RUN_TEST(test_overcurrent_at_exact_threshold_reeling_in);
    RUN_TEST(test_stuck_sensor_at_rail_margin);
    RUN_TEST(test_payout_rails_overcurrent_and_stuck);
    RUN_TEST(test_rail_of_a_reading_at_mid_scale);
    RUN_TEST(test_watchdog_only_while_driving);
    RUN_TEST(test_submit_accepts_inclusive_bounds);
    RUN_TEST(test_batch_id_wrap_and_stale);
    RUN_TEST(test_only_accepted_batches_feed_watchdog);
    RUN_TEST(test_pending_release_does_not_refuse_batches);
    RUN_TEST(test_waiting_batch_forgotten_when_drive_stops);
    RUN_TEST(test_hold_commanded_during_fault);
    RUN_TEST(test_release_during_fault_then_clear_goes_idle);
    RUN_TEST(test_clear_restarts_fault_counts);
    RUN_TEST(test_lowered_limit_trips_a_running_count);
    RUN_TEST(test_zero_calibration_waits_and_runs_once);
    RUN_TEST(test_zero_calibration_after_a_drive_waits_for_undriven_samples);
    RUN_TEST(test_zero_calibration_after_a_long_idle_is_immediate);
    RUN_TEST(test_calibrated_zero_survives_config_change);
    RUN_TEST(test_drive_stop_forgets_slack_hold);
    RUN_TEST(test_slack_count_stands_through_payout_and_zero_point);
    RUN_TEST(test_integral_ceiling_within_clamp);
    RUN_TEST(test_slack_reel_ratio_is_the_configured_one);
    RUN_TEST(test_slack_current_threshold_exact);
    RUN_TEST(test_reel_at_once_only_above_slack_current);
    RUN_TEST(test_telemetry_without_drive_shows_no_setpoint);
    RUN_TEST(test_telemetry_refused_while_written);
    RUN_TEST(test_overcurrent_cause_on_magnitude_at_threshold);
    RUN_TEST(test_default_hal_is_quiet);
    RUN_TEST(test_config_default_padding_is_zero);
    RUN_TEST(test_reel_ceiling_exact);
    RUN_TEST(test_pi_gets_the_configuration);
    RUN_TEST(test_fresh_tension_stretch_leaves_no_take_up);
    RUN_TEST(test_fault_causes_cover_every_motor);
    RUN_TEST(test_clear_restarts_slack_count);
    RUN_TEST(test_config_applied_once);
    RUN_TEST(test_fault_count_never_wraps);
    RUN_TEST(test_overcurrent_checked_at_duty_one);
    RUN_TEST(test_drive_rail_is_overcurrent_below_threshold);
    RUN_TEST(test_resume_restarts_hold_count);
    RUN_TEST(test_fault_ignores_batch_published_after_latch);
    RUN_TEST(test_release_with_clear_keeps_no_stale_batch);
    RUN_TEST(test_integral_ceiling_within_full_duty);
    RUN_TEST(test_run_tick_writes_its_outputs);
    RUN_TEST(test_telemetry_sequence_advances);
    RUN_TEST(test_stale_batch_never_drives);
    RUN_TEST(test_payout_trim_spin_up_and_gains);
    RUN_TEST(test_speed_estimate_uses_configured_duty_max);
    RUN_TEST(test_config_speed_bound_exact);
    RUN_TEST(test_hold_requests_taken_once);
    RUN_TEST(test_zero_calibration_waits_for_every_motor_and_no_drive);
    RUN_TEST(test_every_motor_restarts_after_a_stop);
    RUN_TEST(test_fault_count_saturates_at_the_largest_limit);
    RUN_TEST(test_slack_count_stands_still_off_tension);
    RUN_TEST(test_slack_count_not_restarted_by_coasting_drum);
    RUN_TEST(test_slack_count_stands_while_a_drum_drags_below_its_target);
    RUN_TEST(test_slack_count_restarted_by_exactly_the_target_current);
    RUN_TEST(test_submit_validates_the_first_point_and_motor);
    RUN_TEST(test_coast_limit_lasts_coast_ticks);
    RUN_TEST(test_telemetry_retries_preempted_reads);
    RUN_TEST(test_slack_wire_found_at_a_high_target);
    RUN_TEST(test_fresh_tick_gives_no_reeling_verdict);
    RUN_TEST(test_long_tension_stretch_stays_settled);
    RUN_TEST(test_drive_at_duty_one);
    RUN_TEST(test_new_tension_stretch_forgets_an_older_take_up);
    RUN_TEST(test_tension_start_bumpless_under_a_low_clamp);
    RUN_TEST(test_coast_limit_only_while_paying_out);
    RUN_TEST(test_zero_point_leaves_no_take_up);
    RUN_TEST(test_adc_table_load_preempted);
    RUN_TEST(test_adc_table_load_null_core);
    RUN_TEST(test_telemetry_torn_copy_refused_across_the_wrap);
    UNITY_END();
    return 0;
}
