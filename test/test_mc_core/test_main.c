/* Unit tests of lib/mc_core: the 100 Hz motor-controller core, driven
 * against a small first-order winch/sensor model. */
#include <math.h>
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

/* Invariant: a wire still reeling (slack) at the end of a tension stretch is held (no drive)
 * through the pay-out stretch after it, while a taut wire pays out at its open-loop duty; once a tension
 * stretch finds it taut again it pays out again. Guards: a slack lengthening wire being paid
 * out on and on (the pose cannot show its slack, so the planner keeps asking): 42 cm of slack
 * and a broken-wire fault on the virtual rig (full-scale, seed 2). */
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
        TEST_ASSERT_EQUAL_UINT8(0, out.duty[0]);
        TEST_ASSERT_EQUAL_INT8(MOTOR_DIR_NONE, out.direction[0]);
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

/* Invariant: a wire found slack is held for MC_SLACK_HOLD_TICKS pay-out ticks, not longer,
 * then pays out at its duty (the next take-up pause decides again). Guards: a hold through
 * a whole long pay-out stretch, in which a wire that came taut again brakes the frame. */
static void test_slack_hold_is_bounded(void)
{
    int i, m, k;
    start(NULL);
    for (i = 0; i < (int)MC_BATCH_POINTS; i++)
        for (m = 0; m < (int)MC_NUM_MOTORS; m++) batch[i][m] = i < 15 ? 800.0f : -1000.0f;
    plant.broken[1] = true;
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    ticks(15);
    plant.broken[1] = false;
    fill(-1000.0f);
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(100, 100));
    for (k = 0; k < (int)MC_SLACK_HOLD_TICKS; k++) {
        tick();
        TEST_ASSERT_EQUAL_INT8(MOTOR_DIR_NONE, out.direction[1]);
        TEST_ASSERT_EQUAL_INT8(MOTOR_DIR_PAY_OUT, out.direction[0]);
    }
    tick();
    TEST_ASSERT_EQUAL_INT8(MOTOR_DIR_PAY_OUT, out.direction[1]);
    TEST_ASSERT_UINT32_WITHIN(1, 58, out.duty[1]);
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

/* Invariant: a wire that breaks while the frame moves is still found: its slack count carries
 * across the held pay-out stretches (14 + 14 counted tension ticks pass a 25-tick limit). Guards: the
 * pay-out path resetting the count, so that a break during a move is never flagged. */
static void test_slack_count_carries_across_held_payout(void)
{
    mc_config_t c = mc_config_default();
    c.slack_ticks = 25u;
    start(&c);
    fill_take_up_pattern();
    plant.broken[3] = true;
    TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(0, 100));
    ticks(50);
    TEST_ASSERT_EQUAL_UINT32(0, telem().fault_flags);
    ticks(50);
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
 * Timeout 30 ticks: fed every 10 ticks it keeps running; silent, it is in
 * safe-hold (flag LINK_LOSS, no drive) 31 ticks after the last frame. */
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
    ticks(30);                                                 /* ticks 60..89: 29 ticks old */
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_RUNNING, telem().state);
    ticks(2);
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
    TEST_ASSERT_TRUE((mc_core_fault_causes(&mc) & MC_FAULT_OVERCURRENT(1)) != 0u);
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
 * (zero-current, no storage) board; run_tick must advance the core. */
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

/* Guards: the length losing precision or wrapping over a long run: 12 h of pay-out at a few
 * mm/s across the uint32 tick wrap (4.32 million ticks) equals the sum of the reported speeds
 * to 0.1 mm, where a float sum would be off by metres. */
static void test_paid_out_long_run_across_tick_wrap(void)
{
    double sum[MC_NUM_MOTORS] = {0};
    uint32_t k;
    mc_telemetry_t t;
    start(NULL);
    mc.tick = 0xFFFFFFFFu - 2160000u; /* the wrap half-way */
    mc.feed_tick = mc.tick;
    plant.bemf_a[1] = -0.25f; /* ~0.3 mm/s: 12 h pays out ~12.6 m */
    fill(-500.0f);
    for (k = 0; k < 43200u; k++) {
        TEST_ASSERT_EQUAL_INT(MC_SUBMIT_OK, submit(mc_core_next_tick(&mc), 100));
        mc_core_feed_watchdog(&mc);
        ticks_summing_speed(100, sum);
    }
    t = telem();
    TEST_ASSERT_EQUAL_UINT8(MC_STATE_RUNNING, t.state);
    TEST_ASSERT_TRUE(t.tick < 2200000u); /* it did wrap */
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, (float)(-sum[1] * 0.01), t.paid_out_m[1]);
    TEST_ASSERT_TRUE(t.paid_out_m[1] > 5.0f);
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
    RUN_TEST(test_slack_hold_is_bounded);
    RUN_TEST(test_brief_reel_in_still_pays_out);
    RUN_TEST(test_slack_count_carries_across_held_payout);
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
    UNITY_END();
    return 0;
}
