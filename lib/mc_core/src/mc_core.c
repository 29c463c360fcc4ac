/* Motor-controller core; see mc_core.h. */
#include "mc_core.h"

#include <math.h>
#include <string.h>

#include "mc_hal.h"

#define BARRIER() __sync_synchronize()
#define TELEMETRY_RETRIES 4
#define REQ_HOLD 1u
#define REQ_RELEASE 2u
/* Ticks after a motor enters tension mode before its PI integrates: the first
 * reading still shows the previous drive (measured before this tick's duty). */
#define MC_FRESH_TICKS 2u
/* How far a tension loop may drive above the model's current for its target,
 * A: MC_REEL_HEADROOM_A always (~2.7 V of back-EMF, ~1.8 cm/s reeling in on
 * the full-scale winch), and up to MC_REEL_HEADROOM_MAX_A (~3.6 cm/s) while
 * that stays below MC_REEL_CEILING_SHARE of the over-current threshold. At
 * 15 A alone a wire the frame shortened fell behind at low tension and went
 * slack (the virtual rig's mock-up); the share keeps the stall current when a
 * slack wire comes taut from tripping over-current. */
#define MC_REEL_HEADROOM_A 15.0f
#define MC_REEL_HEADROOM_MAX_A 30.0f
#define MC_REEL_CEILING_SHARE 0.8f
/* The pay-out speed loop (drive_payout): its PI trims the speed the model's feed-forward duty is
 * computed for, in m/s per m/s of error. The drum's speed follows the duty with the rotor's time
 * constant (~66 ms on the full-scale winch: 4.4 t of line mass against 66 kN per m/s of back-EMF
 * damping) and the reading lags a tick, so the integral waits out the spin-up
 * (MC_PAYOUT_SPINUP_TICKS) and then closes MC_PAYOUT_KI x 10 ms of the error a tick; the trim is
 * limited to +-MC_PAYOUT_TRIM_M_S (more than the +-15 % a winch may be off the model at the fastest
 * pay-out, ~30 mm/s). */
#define MC_PAYOUT_KP 0.3f
#define MC_PAYOUT_KI 10.0f
#define MC_PAYOUT_TRIM_M_S 0.01f
#define MC_PAYOUT_SPINUP_TICKS 10u
/* Tension ticks after a pay-out in which the drive is limited by the drum's coasting speed
 * (drive_tension): 0.3 s, > 4 rotor time constants. Only then: a sensor at its rail also reads
 * as a drum running out, and must still latch over-current within overcurrent_ticks. */
#define MC_COAST_TICKS 30u
/* Largest wire speed a valid configuration can estimate, m/s: full duty without load plus the
 * sensor's widest reading (sensor_supply_v / sensitivity) of I R drop. It keeps a tick's
 * paid-out step (1e6 um at 100 m/s) far inside motor_model_length_add's range; the told winch
 * stays below 0.2 m/s. */
#define MC_SPEED_LIMIT_M_S 100.0f

mc_config_t mc_config_default(void)
{
    mc_config_t c;
    motor_model_config_t w = motor_model_config_default();
    motor_model_speed_config_t v = motor_model_speed_config_default();
    pi_ctrl_config_f32_t p = pi_ctrl_config_default_f32();
    uint32_t m;
    current_sensor_config_t s = current_sensor_config_default();
    memset(&c, 0, sizeof c);
    c.k_tau_n_per_a = w.k_tau_n_per_a;
    c.stall_current_a = w.stall_current_a;
    c.k_pwm_a_per_step = w.k_pwm_a_per_step;
    c.duty_max = w.duty_max;
    c.max_current_a = w.max_current_a;
    c.tension_max_n = w.max_force_n;
    c.kp = p.kp;
    c.ki = 50.0f; /* per tick the integral closes half the error (ki * ts = 0.5) */
    c.integral_clamp = p.integral_max;
    c.filter_window = 100u;
    c.sensitivity_v_per_a = s.sensitivity_v_per_a;
    c.sensor_supply_v = s.supply_v;
    c.adc_max = s.adc_max;
    c.rail_margin_counts = s.rail_margin_counts;
    c.link_timeout_ticks = 100u;
    c.hold_ticks = 50u;
    c.max_lead_ticks = 1000u;
    c.overcurrent_a = 41.0f;
    c.overcurrent_ticks = 3u;
    c.stuck_ticks = 20u;
    c.slack_force_n = 400.0f;
    /* Above what a free-running drum draws (~3.4 A on the virtual rig, at most ~2.5 x stall) and
     * below the 500 N minimum's 8.49 A (full_scale.toml [faults]). At the stall current it never tripped. */
    c.slack_current_a = 6.75f;
    c.slack_reel_current_ratio = 2.0f;
    c.slack_ticks = 300u; /* 3 s: longer than reeling in the few cm of slack a move may leave */
    c.payout_n_per_m_s = 52000.0f; /* full_scale.toml [planner] */
    c.supply_v = v.supply_v;
    c.drum_radius_m = v.drum_radius_m;
    c.gear_ratio = v.gear_ratio;
    for (m = 0; m < MC_NUM_MOTORS; m++) {
        c.armature_r_ohm[m] = v.resistance_ohm;
        c.back_emf_v_s_per_rad[m] = v.back_emf_v_s_per_rad;
    }
    return c;
}

static motor_model_config_t model_of(const mc_config_t *c)
{
    motor_model_config_t m;
    m.k_tau_n_per_a = c->k_tau_n_per_a;
    m.stall_current_a = c->stall_current_a;
    m.k_pwm_a_per_step = c->k_pwm_a_per_step;
    m.duty_max = c->duty_max;
    m.max_current_a = c->max_current_a;
    m.max_force_n = c->tension_max_n;
    return m;
}

/* Motor m's speed model: the shared winch figures and its own R and Ke. */
static motor_model_speed_config_t speed_of(const mc_config_t *c, uint32_t m)
{
    motor_model_speed_config_t v = motor_model_speed_config_default(); /* its coast_current_a */
    v.supply_v = c->supply_v;
    v.resistance_ohm = c->armature_r_ohm[m];
    v.back_emf_v_s_per_rad = c->back_emf_v_s_per_rad[m];
    v.drum_radius_m = c->drum_radius_m;
    v.gear_ratio = c->gear_ratio;
    v.duty_max = c->duty_max;
    return v;
}

static current_sensor_config_t sensor_of(const mc_config_t *c)
{
    current_sensor_config_t s = current_sensor_config_default();
    s.sensitivity_v_per_a = c->sensitivity_v_per_a;
    s.supply_v = c->sensor_supply_v;
    s.adc_max = c->adc_max;
    s.rail_margin_counts = c->rail_margin_counts;
    return s;
}

/* The pay-out speed trim: m/s of speed command per m/s of error, within +-MC_PAYOUT_TRIM_M_S. */
static pi_ctrl_config_f32_t speed_pi_config(void)
{
    pi_ctrl_config_f32_t p;
    p.kp = MC_PAYOUT_KP;
    p.ki = MC_PAYOUT_KI;
    p.ts_s = MC_TICK_S;
    p.integral_min = -MC_PAYOUT_TRIM_M_S;
    p.integral_max = MC_PAYOUT_TRIM_M_S;
    p.out_min = -MC_PAYOUT_TRIM_M_S;
    p.out_max = MC_PAYOUT_TRIM_M_S;
    return p;
}

/* Output is a current command magnitude: 0 .. what duty_max delivers. */
static pi_ctrl_config_f32_t pi_of(const mc_config_t *c)
{
    pi_ctrl_config_f32_t p;
    p.kp = c->kp;
    p.ki = c->ki;
    p.ts_s = MC_TICK_S;
    p.integral_min = -c->integral_clamp;
    p.integral_max = c->integral_clamp;
    p.out_min = 0.0f;
    p.out_max = (float)c->duty_max * c->k_pwm_a_per_step;
    return p;
}

mc_config_status_t mc_config_validate(const mc_config_t *cfg)
{
    motor_model_config_t m;
    current_sensor_config_t s;
    pi_ctrl_config_f32_t p;
    if (cfg == NULL) return MC_CONFIG_ERR_NULL;
    {
        const float f[] = {cfg->k_tau_n_per_a, cfg->stall_current_a, cfg->k_pwm_a_per_step, cfg->max_current_a,
                           cfg->tension_max_n, cfg->kp, cfg->ki,
                           cfg->integral_clamp, cfg->sensitivity_v_per_a, cfg->sensor_supply_v,
                           cfg->overcurrent_a, cfg->slack_force_n, cfg->slack_current_a, cfg->slack_reel_current_ratio,
                           cfg->supply_v, cfg->drum_radius_m, cfg->gear_ratio, cfg->payout_n_per_m_s};
        size_t i;
        for (i = 0; i < sizeof f / sizeof f[0]; i++)
            if (!isfinite(f[i])) return MC_CONFIG_ERR_NON_FINITE;
        for (i = 0; i < MC_NUM_MOTORS; i++)
            if (!isfinite(cfg->armature_r_ohm[i]) || !isfinite(cfg->back_emf_v_s_per_rad[i])) return MC_CONFIG_ERR_NON_FINITE;
    }
    m = model_of(cfg);
    if (!motor_model_config_valid(&m) || !(cfg->payout_n_per_m_s > 0.0f)) return MC_CONFIG_ERR_WINCH;
    {
        uint32_t k;
        for (k = 0; k < MC_NUM_MOTORS; k++) {
            motor_model_speed_config_t v = speed_of(cfg, k);
            motor_model_speed_f32_t e;
            if (!motor_model_speed_init_f32(&e, &v)) return MC_CONFIG_ERR_WINCH;
            if (!((float)cfg->duty_max * e.m_s_per_step +
                      cfg->sensor_supply_v / cfg->sensitivity_v_per_a * e.m_s_per_a <=
                  MC_SPEED_LIMIT_M_S))
                return MC_CONFIG_ERR_WINCH;
        }
    }
    p = pi_of(cfg);
    if (!pi_ctrl_config_valid_f32(&p) || cfg->filter_window == 0u || cfg->filter_window > MOVING_AVG_MAX_WINDOW)
        return MC_CONFIG_ERR_CONTROL;
    s = sensor_of(cfg);
    if (!current_sensor_config_valid(&s)) return MC_CONFIG_ERR_SENSOR;
    if (cfg->link_timeout_ticks == 0u || cfg->max_lead_ticks == 0u || cfg->overcurrent_ticks == 0u ||
        cfg->stuck_ticks == 0u || cfg->slack_ticks == 0u)
        return MC_CONFIG_ERR_TIMING;
    /* A slack force above tension_max_n or a slack current at or below the stall current (a free
     * drum draws more) would leave the broken-wire check silently off. */
    if (!(cfg->overcurrent_a > cfg->stall_current_a + cfg->tension_max_n / cfg->k_tau_n_per_a) ||
        cfg->slack_force_n < 0.0f || cfg->slack_force_n > cfg->tension_max_n ||
        !(cfg->slack_current_a > cfg->stall_current_a) || !(cfg->slack_reel_current_ratio > 0.0f))
        return MC_CONFIG_ERR_FAULTS;
    return MC_CONFIG_OK;
}

/* Installs a validated configuration: model, sensors (keeping a calibrated
 * zero that is still inside the new tolerance), filters and PIs restart. */
static void apply_config(mc_core_t *mc, const mc_config_t *cfg)
{
    current_sensor_config_t s = sensor_of(cfg);
    pi_ctrl_config_f32_t p = pi_of(cfg);
    pi_ctrl_config_f32_t sp = speed_pi_config();
    uint32_t m;
    mc->cfg = *cfg;
    mc->model = model_of(cfg);
    for (m = 0; m < MC_NUM_MOTORS; m++) {
        mc_motor_t *mo = &mc->motor[m];
        float zero = mo->sensor.zero_v;
        bool had_sensor = mo->sensor.cfg.sensitivity_v_per_a > 0.0f;
        (void)current_sensor_init(&mo->sensor, &s);
        if (had_sensor) (void)current_sensor_calibrate_zero(&mo->sensor, zero);
        (void)moving_avg_init_u16(&mo->filter, cfg->filter_window);
        (void)pi_ctrl_init_f32(&mo->pi, &p);
        (void)pi_ctrl_init_f32(&mo->speed_pi, &sp);
        {
            motor_model_speed_config_t v = speed_of(cfg, m);
            (void)motor_model_speed_init_f32(&mo->speed, &v); /* valid: mc_config_validate checked it */
        }
        mo->mode = MOTOR_MODE_HOLD;
    }
}

mc_config_status_t mc_core_init(mc_core_t *mc, const mc_config_t *cfg)
{
    mc_config_t def = mc_config_default();
    mc_config_status_t st;
    if (mc == NULL) return MC_CONFIG_ERR_NULL;
    if (cfg == NULL) cfg = &def;
    st = mc_config_validate(cfg);
    if (st != MC_CONFIG_OK) return st;
    memset(mc, 0, sizeof *mc);
    apply_config(mc, cfg);
    {
        uint32_t m;
        for (m = 0; m < MC_NUM_MOTORS; m++) motor_model_length_init(&mc->motor[m].paid_out);
    }
    (void)adc_lut_init_linear(&mc->lut, cfg->sensor_supply_v);
    force_buffer_init(&mc->buffer);
    mc->state = MC_STATE_IDLE;
    mc->telem.batch_index = MC_NO_INDEX;
    return MC_CONFIG_OK;
}

static bool driving(uint8_t state)
{
    return state == MC_STATE_RUNNING || state == MC_STATE_HOLDING;
}

/* No drive from now on: forget the batches, cold PIs. */
static void stop_drive(mc_core_t *mc, uint8_t new_state, uint32_t flag)
{
    uint32_t m;
    force_buffer_drop(&mc->buffer);
    for (m = 0; m < MC_NUM_MOTORS; m++) {
        pi_ctrl_reset_f32(&mc->motor[m].pi);
        mc->motor[m].mode = MOTOR_MODE_HOLD;
        mc->motor[m].slack_hold_ticks = 0u;
    }
    mc->hold_count = 0u;
    mc->fault_flags |= flag;
    mc->state = new_state;
}

/* Requests from the main context, taken once per tick. */
static void take_requests(mc_core_t *mc)
{
    uint8_t req = mc->hold_request;
    if (req != 0u) {
        mc->hold_request = 0u;
        if (req == REQ_HOLD) {
            mc->hold_commanded = 1u;
            if (mc->state != MC_STATE_FAULT) stop_drive(mc, MC_STATE_SAFE_HOLD, MC_FLAG_COMMANDED_HOLD);
        } else {
            mc->hold_commanded = 0u;
            mc->fault_flags &= ~MC_FLAG_COMMANDED_HOLD;
            if (mc->state == MC_STATE_SAFE_HOLD) mc->state = MC_STATE_IDLE;
        }
    }
    if (mc->clear_request) {
        uint32_t m;
        mc->clear_request = 0u;
        mc->fault_flags = mc->hold_commanded ? MC_FLAG_COMMANDED_HOLD : 0u;
        for (m = 0; m < MC_NUM_MOTORS; m++) {
            mc->motor[m].overcurrent_count = 0u;
            mc->motor[m].stuck_count = 0u;
            mc->motor[m].slack_count = 0u;
        }
        if (mc->state == MC_STATE_FAULT) {
            /* A batch that reached the buffer as the fault latched (submit checks the state
             * first, and the tick may preempt it) is no plan to resume after the clear. */
            force_buffer_drop(&mc->buffer);
            mc->state = mc->hold_commanded ? MC_STATE_SAFE_HOLD : MC_STATE_IDLE;
        }
    }
    if (driving(mc->state)) return;
    /* Changes that must not happen under a running loop. */
    if (mc->config_pending) {
        apply_config(mc, &mc->pending_cfg);
        mc->config_pending = 0u;
    }
    if (mc->lut_pending) {
        mc->lut = mc->pending_lut;
        mc->lut_pending = 0u;
    }
}

/* Counts a condition's consecutive ticks; true once it reached limit. */
static bool persist(uint16_t *count, bool cond, uint16_t limit)
{
    if (!cond) {
        *count = 0u;
        return false;
    }
    if (*count < limit) (*count)++;
    return *count >= limit;
}

/* The most a tension loop drives for a target current, A (see
 * MC_REEL_HEADROOM_A): it bounds the speed a slack wire is reeled in at, and so
 * the current and tension spike when it comes taut and the drum stops. */
static float reel_ceiling_a(const mc_core_t *mc, float target_a)
{
    float room = MC_REEL_CEILING_SHARE * mc->cfg.overcurrent_a - target_a;
    if (room < MC_REEL_HEADROOM_A) room = MC_REEL_HEADROOM_A;      /* compares: fminf is a call here */
    if (room > MC_REEL_HEADROOM_MAX_A) room = MC_REEL_HEADROOM_MAX_A;
    return target_a + room;
}

/* ---- the tick's stages (mc_core.h): sense, faults, set-point, drive, telemetry ---- */

/* The sense stage's readings, one tick, per motor. */
typedef struct {
    float now_a[MC_NUM_MOTORS];      /* unfiltered current, A (+ reel in): faults and the loop */
    float filtered_a[MC_NUM_MOTORS]; /* moving average, A: telemetry */
    float speed_m_s[MC_NUM_MOTORS];  /* drum speed estimate over the last tick's drive, m/s: telemetry */
    int8_t rail[MC_NUM_MOTORS];      /* sensor at a rail: MOTOR_DIR_REEL_IN high, MOTOR_DIR_PAY_OUT low, 0 none */
} mc_sense_t;

/* The set-point stage's result. */
typedef struct {
    float force_n[MC_NUM_MOTORS];    /* this tick's point, N (0 without one) */
    force_buffer_position_t pos;     /* its batch and index (0, MC_NO_INDEX without one) */
    bool drive;                      /* RUNNING or HOLDING: the drive stage drives */
} mc_setpoint_t;

/* The drive stage's result (the outputs go to the caller's mc_outputs_t). */
typedef struct {
    float target_a[MC_NUM_MOTORS];   /* signed target current, A (- pay out, 0 without drive) */
} mc_drive_t;

/* Paid-out micrometres per m/s of reel-in speed over one tick. */
#define PAID_OUT_UM_PER_M_S (-MC_TICK_S * 1e6f)

/* Sense: raw counts -> table -> amperes, the moving average, which rail a
 * sensor sits at, the drum speed from the unfiltered current and the drive
 * that made it (the last tick's outputs, still in telem) and its integral;
 * then a requested zero calibration, once every sample in the filters was
 * taken with no motor driven (a driven one would shift the zero by amperes). */
static void stage_sense(mc_core_t *mc, const uint16_t adc_raw[MC_NUM_MOTORS], mc_sense_t *s)
{
    const uint16_t mid = (uint16_t)(mc->cfg.adc_max / 2u);
    uint32_t m;
    for (m = 0; m < MC_NUM_MOTORS; m++) {
        mc_motor_t *mo = &mc->motor[m];
        uint16_t raw = adc_raw[m];
        uint16_t units = adc_lut_apply(&mc->lut, raw);
        s->now_a[m] = current_sensor_amps(&mo->sensor, (float)units * ADC_LUT_UNIT_V);
        s->filtered_a[m] = current_sensor_amps(&mo->sensor, moving_avg_step_u16(&mo->filter, units) * ADC_LUT_UNIT_V);
        s->rail[m] = !current_sensor_saturated(&mo->sensor, raw) ? MOTOR_DIR_NONE
                     : raw > mid                                  ? MOTOR_DIR_REEL_IN
                                                                  : MOTOR_DIR_PAY_OUT;
        s->speed_m_s[m] = motor_model_speed_step_f32(&mo->speed, mc->telem.duty[m], mc->telem.direction[m], s->now_a[m]);
    }
#if MC_NUM_MOTORS != 5u
#error "the undriven check below names five motors"
#endif
    if ((mc->telem.duty[0] | mc->telem.duty[1] | mc->telem.duty[2] | mc->telem.duty[3] | mc->telem.duty[4]) != 0u)
        mc->undriven_samples = 0u;
    else if (mc->undriven_samples < UINT16_MAX)
        mc->undriven_samples++;
    if (mc->zero_request && !driving(mc->state) && moving_avg_full_u16(&mc->motor[0].filter)
        && mc->undriven_samples >= mc->motor[0].filter.window) {
        for (m = 0; m < MC_NUM_MOTORS; m++)
            (void)current_sensor_calibrate_zero(&mc->motor[m].sensor,
                                                moving_avg_mean_u16(&mc->motor[m].filter) * ADC_LUT_UNIT_V);
        mc->zero_request = 0u;
    }
}

/* Faults the readings show, in every state: over-current (in the drive
 * direction, or the sensor at that direction's rail) and a stuck sensor (a
 * rail the drive does not explain). The last outputs (still in telem) say
 * whether and which way each motor was driven. A latched fault stops the drive. */
static void stage_faults(mc_core_t *mc, const mc_sense_t *s)
{
    const mc_config_t *c = &mc->cfg;
    uint32_t m;
    for (m = 0; m < MC_NUM_MOTORS; m++) {
        mc_motor_t *mo = &mc->motor[m];
        int8_t dir = mc->telem.duty[m] > 0u ? mc->telem.direction[m] : MOTOR_DIR_NONE;
        bool rail_in_drive = s->rail[m] != MOTOR_DIR_NONE && s->rail[m] == dir;
        bool over = dir != MOTOR_DIR_NONE && ((float)dir * s->now_a[m] >= c->overcurrent_a || rail_in_drive);
        bool stuck = s->rail[m] != MOTOR_DIR_NONE && !rail_in_drive;
        if (persist(&mo->overcurrent_count, over, c->overcurrent_ticks)) mc->fault_flags |= MC_FAULT_OVERCURRENT(m);
        if (persist(&mo->stuck_count, stuck, c->stuck_ticks)) mc->fault_flags |= MC_FAULT_STUCK_SENSOR(m);
    }
    if ((mc->fault_flags & MC_FAULT_LATCHED_MASK) != 0u && mc->state != MC_STATE_FAULT)
        stop_drive(mc, MC_STATE_FAULT, 0u);
}

/* Set-point and state: the force buffer's point for this tick (a new batch
 * starts or resumes RUNNING, an underrun holds, then safe-holds), and the link
 * watchdog while driving. */
static void stage_setpoint(mc_core_t *mc, uint32_t tick, mc_setpoint_t *sp)
{
    const mc_config_t *c = &mc->cfg;
    uint32_t m;
    for (m = 0; m < MC_NUM_MOTORS; m++) sp->force_n[m] = 0.0f;
    sp->pos.batch_id = 0u;
    sp->pos.index = MC_NO_INDEX;
    if (mc->state == MC_STATE_IDLE || mc->state == MC_STATE_SAFE_HOLD || driving(mc->state)) {
        force_buffer_read_t r = force_buffer_read(&mc->buffer, tick, sp->force_n, &sp->pos);
        if (r == FORCE_BUFFER_POINT) {
            if (!driving(mc->state)) mc->fault_flags &= ~(MC_FLAG_LINK_LOSS | MC_FLAG_UNDERRUN);
            mc->state = MC_STATE_RUNNING;
            mc->hold_count = 0u;
        } else if (r == FORCE_BUFFER_UNDERRUN && driving(mc->state)) {
            mc->state = MC_STATE_HOLDING;
            if (++mc->hold_count > c->hold_ticks) stop_drive(mc, MC_STATE_SAFE_HOLD, MC_FLAG_UNDERRUN);
        }
        if (driving(mc->state) && (uint32_t)(tick - mc->feed_tick) > c->link_timeout_ticks)
            stop_drive(mc, MC_STATE_SAFE_HOLD, MC_FLAG_LINK_LOSS);
    }
    sp->drive = driving(mc->state);
}

/* Pay-out: a speed, not a torque (a torque-driven winch whose load does not
 * resist runs away to no-load speed): |F| / payout_n_per_m_s, closed on the
 * drum's estimated speed. The duty is the model's for the target plus the PI's
 * trim against a friction current of stall_current_a (the feed-forward: within
 * the winch's spread of the target before the loop acts); the trim restarts at 0
 * with every pay-out stretch and integrates after MC_PAYOUT_SPINUP_TICKS.
 * (A wire the tension stretch before found slack is not paid out but taken up:
 * stage_drive.) A pay-out leaves the slack count as it is (drive_tension). Returns
 * the duty; *dir the direction. */
static uint8_t drive_payout(mc_core_t *mc, mc_motor_t *mo, const motor_target_t *t, float force_n, float speed_m_s,
                            int8_t *dir)
{
    float target, cmd, steps, limit;
    uint8_t duty;
    if (mo->mode != (uint8_t)MOTOR_MODE_PAYOUT) {
        pi_ctrl_reset_f32(&mo->speed_pi);
        pi_ctrl_hold_integral_f32(&mo->speed_pi, true);
        mo->payout_ticks = 0u;
    }
    if (mo->payout_ticks < MC_PAYOUT_SPINUP_TICKS && ++mo->payout_ticks == MC_PAYOUT_SPINUP_TICKS)
        pi_ctrl_hold_integral_f32(&mo->speed_pi, false);
    target = -force_n / mc->cfg.payout_n_per_m_s;                 /* pay-out speed, m/s, > 0 */
    cmd = target + pi_ctrl_step_f32(&mo->speed_pi, target, -speed_m_s);
    steps = motor_model_speed_duty_f32(&mo->speed, cmd, mc->cfg.stall_current_a);
    /* Never more current than a tension target of |F| (what the open-loop drive stalled at):
     * the duty that drives the model's current for |F| at the drum's present speed. It bounds
     * the spin-up current (the speed lags the duty by the rotor's time constant). */
    limit = motor_model_speed_duty_f32(&mo->speed, -speed_m_s, t->current_a);
    duty = motor_model_duty_steps(&mc->model, steps < limit ? steps : limit);
    *dir = duty > 0u ? MOTOR_DIR_PAY_OUT : MOTOR_DIR_NONE;
    return duty;
}

/* Tension: the PI on this tick's unfiltered current (the armature settles
 * within a tick, and the back-EMF of a reeling drum changes within a few; a
 * loop on the 1 s average lags it into a limit cycle and, when the drum stops,
 * into over-current), its integral capped at the reel-in ceiling; then the
 * slack check on what the loop did. Returns the duty; *dir the direction. */
static uint8_t drive_tension(mc_core_t *mc, mc_motor_t *mo, uint32_t m, const motor_target_t *t, float meas,
                             float speed_m_s, float force_n, float cap_max, bool taking_up)
{
    const mc_config_t *c = &mc->cfg;
    float e = t->current_a - meas;
    /* The ceiling on the integral (the output adds only kp * e, < 0.5 A): a clamped
     * output would make the PI's conditional integration stop short. */
    float cap = reel_ceiling_a(mc, t->current_a);
    float drive_a;
    bool settled, pulls_nothing;
    uint8_t duty;
    if (cap > cap_max) cap = cap_max;
    (void)pi_ctrl_set_integral_max_f32(&mo->pi, cap); /* finite and > 0: a valid config's target + headroom */
    if (mo->mode != (uint8_t)MOTOR_MODE_TENSION) {
        pi_ctrl_hold_integral_f32(&mo->pi, true);
        pi_ctrl_restart_f32(&mo->pi, t->current_a, e);
        mo->coast_ticks = mo->mode == (uint8_t)MOTOR_MODE_PAYOUT ? MC_COAST_TICKS : 0u;
        mo->drive_ticks = 0u;
        mo->slack_hold_ticks = 0u;
    }
    if (mo->drive_ticks < MC_FRESH_TICKS && ++mo->drive_ticks == MC_FRESH_TICKS)
        pi_ctrl_hold_integral_f32(&mo->pi, false);
    /* A wire drawing less than the slack threshold under a target above it is not
     * pulling anything: reel it in at the ceiling now rather than after the
     * integral's ramp (~10 ticks at ki 50), or a take-up pause ends before the drum
     * is up to speed and the slack a pay-out left is never taken up. When it comes
     * taut the current rises past the threshold and the loop unwinds from the
     * ceiling, as after a ramp. Judged on the unfiltered current, as the loop: the
     * 1 s average still holds the pay-out before it, which reads as a winch drawing
     * nothing. */
    settled = mo->drive_ticks >= MC_FRESH_TICKS;
    pulls_nothing = settled && meas < c->slack_current_a && force_n >= c->slack_force_n;
    if (pulls_nothing && t->current_a > c->slack_current_a) pi_ctrl_restart_f32(&mo->pi, cap, e);
    drive_a = pi_ctrl_step_f32(&mo->pi, t->current_a, meas);
    duty = motor_model_duty(&mc->model, drive_a);
    /* A drum still paying out (its rotor coasting after a pay-out) adds its back-EMF to a forward
     * drive: no more duty than drives the ceiling's current at its present speed (none while
     * that is negative), or the current spikes past over-current as the tension stretch starts. */
    if (mo->coast_ticks != 0u) {
        mo->coast_ticks--;
        if (speed_m_s < 0.0f) {
            uint8_t limit = motor_model_duty_steps(&mc->model, motor_model_speed_duty_f32(&mo->speed, speed_m_s, cap));
            if (duty > limit) duty = limit;
        }
    }
    /* The fresh ticks show the drive before: no evidence, the count stands still.
     * Driving at slack_reel_current_ratio x the target's current (or at the ceiling,
     * if lower) means the drum is reeling in at speed against its back-EMF: the wire
     * is not holding the frame. Compared in amperes, as the duty is linear in them. */
    if (settled) {
        float reel_a = c->slack_reel_current_ratio * t->current_a;
        bool reeling = drive_a >= (reel_a < cap ? reel_a : cap);
        /* The verdict for a pay-out that follows: still reeling, take it up for at most
         * MC_SLACK_HOLD_TICKS; a take-up's own ticks only end it (taut: pay out), never extend it. */
        if (!reeling) {
            mo->slack_hold_ticks = 0u;
        } else if (!taking_up) {
            mo->slack_hold_ticks = MC_SLACK_HOLD_TICKS;
            mo->take_up_force_n = force_n;
        }
        /* Only a taut wire restarts the count: it draws its target's current (not while the
         * drum still coasts out of a pay-out: then the drive fights the drum's motion). A drum
         * spinning up (reeling, between slack_current_a and the target: a free drum's
         * accelerating current), a pay-out or no drive is no evidence: the count stands. A
         * broken wire paid out now and then, its drum spinning up anew each time, otherwise
         * reached slack_ticks only once the pay-outs stopped (mock-up seed 5: not within 6 s). */
        if (pulls_nothing && reeling) {
            if (persist(&mo->slack_count, true, c->slack_ticks)) mc->fault_flags |= MC_FAULT_SLACK_WIRE(m);
        } else if (meas >= t->current_a && mo->coast_ticks == 0u) {
            mo->slack_count = 0u;
        }
    }
    return duty;
}

/* Drive: per motor, the model's target for the set-point and the tension loop,
 * the pay-out drive or no drive. A slack wire found here stops every drive from
 * this tick on. */
static void stage_drive(mc_core_t *mc, const mc_sense_t *s, const mc_setpoint_t *sp, mc_outputs_t *out,
                        mc_drive_t *d)
{
    /* No integral above what full duty delivers or the configured clamp. */
    const float full_a = (float)mc->cfg.duty_max * mc->cfg.k_pwm_a_per_step;
    const float cap_max = full_a < mc->cfg.integral_clamp ? full_a : mc->cfg.integral_clamp;
    uint32_t m;
    for (m = 0; m < MC_NUM_MOTORS; m++) {
        mc_motor_t *mo = &mc->motor[m];
        uint8_t duty = 0u;
        int8_t dir = MOTOR_DIR_NONE;
        d->target_a[m] = 0.0f;
        if (sp->drive) {
            float force_n = sp->force_n[m];
            motor_target_t t = motor_model_target(&mc->model, force_n);
            bool taking_up = false;
            if (t.mode == MOTOR_MODE_PAYOUT && mo->slack_hold_ticks != 0u) {
                /* A wire the tension stretch before found slack (its loop still reeling at the
                 * end) is not paid out: the pose cannot show its slack, so the planner's length
                 * feedback keeps asking, and paying out would only add to it. It goes on being
                 * reeled in at that stretch's set-point until it comes taut (the loop stops
                 * reeling), for at most MC_SLACK_HOLD_TICKS: a free drum keeps turning, so a broken
                 * wire's slack count goes on. */
                mo->slack_hold_ticks--;
                force_n = mo->take_up_force_n;
                t = motor_model_target(&mc->model, force_n);
                taking_up = true;
            }
            if (t.mode == MOTOR_MODE_PAYOUT) {
                duty = drive_payout(mc, mo, &t, force_n, s->speed_m_s[m], &dir);
            } else if (t.mode == MOTOR_MODE_TENSION) {
                duty = drive_tension(mc, mo, m, &t, s->now_a[m], s->speed_m_s[m], force_n, cap_max, taking_up);
                dir = duty > 0u ? t.dir : MOTOR_DIR_NONE;
            }
            mo->mode = (uint8_t)t.mode;
            d->target_a[m] = (float)t.dir * t.current_a;
        }
        out->duty[m] = duty;
        out->direction[m] = dir;
    }
    if (sp->drive && (mc->fault_flags & MC_FAULT_LATCHED_MASK) != 0u) {
        stop_drive(mc, MC_STATE_FAULT, 0u);
        for (m = 0; m < MC_NUM_MOTORS; m++) {
            out->duty[m] = 0u;
            out->direction[m] = MOTOR_DIR_NONE;
        }
    }
}

/* Telemetry: one snapshot under the sequence counter (odd while writing). */
static void stage_telemetry(mc_core_t *mc, uint32_t tick, const mc_sense_t *s, const mc_setpoint_t *sp,
                            const mc_drive_t *d, const mc_outputs_t *out)
{
    bool drive;
    uint32_t m;
    mc->telem_seq++;
    BARRIER();
    drive = driving(mc->state); /* after the drive stage: a slack fault found there stopped it */
    mc->telem.tick = tick;
    mc->telem.state = mc->state;
    mc->telem.fault_flags = mc->fault_flags;
    for (m = 0; m < MC_NUM_MOTORS; m++) {
        mc->telem.current_a[m] = s->filtered_a[m];
        mc->telem.target_current_a[m] = d->target_a[m];
        mc->telem.duty[m] = out->duty[m];
        mc->telem.direction[m] = out->direction[m];
        mc->telem.target_force_n[m] = drive ? sp->force_n[m] : 0.0f;
        mc->telem.line_speed_m_s[m] = s->speed_m_s[m];
        /* integrated here, inside the sequence window: mc_core_get_telemetry reads it there and
         * makes metres of it (the conversion costs the reader, not the tick) */
        motor_model_length_add(&mc->motor[m].paid_out, s->speed_m_s[m] * PAID_OUT_UM_PER_M_S);
    }
    mc->telem.batch_id = drive ? sp->pos.batch_id : 0u;
    mc->telem.batch_index = drive ? sp->pos.index : MC_NO_INDEX;
    mc->telem.underruns = force_buffer_underruns(&mc->buffer);
    mc->telem.rejected_batches = mc->rejected_batches;
    BARRIER();
    mc->telem_seq++;
}

void mc_core_tick(mc_core_t *mc, const uint16_t adc_raw[MC_NUM_MOTORS], mc_outputs_t *out)
{
    const uint32_t tick = mc->tick;
    mc_sense_t sense;
    mc_setpoint_t sp;
    mc_drive_t drive;
    take_requests(mc);
    stage_sense(mc, adc_raw, &sense);
    stage_faults(mc, &sense);
    stage_setpoint(mc, tick, &sp);
    stage_drive(mc, &sense, &sp, out, &drive);
    stage_telemetry(mc, tick, &sense, &sp, &drive, out);
    mc->tick = tick + 1u;
}

void mc_core_run_tick(mc_core_t *mc)
{
    uint16_t raw[MC_NUM_MOTORS];
    mc_outputs_t out;
    mc_hal_read_adc(raw);
    mc_core_tick(mc, raw, &out);
    mc_hal_write_outputs(&out);
}

static mc_submit_status_t reject(mc_core_t *mc, mc_submit_status_t why)
{
    mc->rejected_batches++;
    return why;
}

mc_submit_status_t mc_core_submit_batch(mc_core_t *mc, uint32_t batch_id, uint32_t start_tick,
                                        uint16_t n_points, const float forces[][MC_NUM_MOTORS])
{
    uint32_t now, pending_start, i, m;
    int32_t lead;
    bool replace = false;
    if (mc == NULL) return MC_SUBMIT_ERR_NULL;
    if (forces == NULL) return reject(mc, MC_SUBMIT_ERR_NULL);
    if (mc->state == MC_STATE_FAULT) return reject(mc, MC_SUBMIT_ERR_FAULT);
    if (mc->hold_commanded || mc->hold_request == REQ_HOLD) return reject(mc, MC_SUBMIT_ERR_SAFE_HOLD);
    if (n_points == 0u || n_points > MC_BATCH_POINTS) return reject(mc, MC_SUBMIT_ERR_LENGTH);
    for (i = 0; i < n_points; i++)
        for (m = 0; m < MC_NUM_MOTORS; m++) {
            if (!isfinite(forces[i][m])) return reject(mc, MC_SUBMIT_ERR_NON_FINITE);
            if (!motor_model_force_valid(&mc->model, forces[i][m])) return reject(mc, MC_SUBMIT_ERR_RANGE);
        }
    now = mc->tick;
    lead = (int32_t)(start_tick - now);
    if (lead < 0) return reject(mc, MC_SUBMIT_ERR_START_PAST);
    if ((uint32_t)lead > mc->cfg.max_lead_ticks) return reject(mc, MC_SUBMIT_ERR_START_FAR);
    if (mc->have_batch_id && (int32_t)(batch_id - mc->last_batch_id) <= 0) return reject(mc, MC_SUBMIT_ERR_STALE_ID);
    if (force_buffer_pending(&mc->buffer, &pending_start)) {
        if ((int32_t)(start_tick - pending_start) > 0) return reject(mc, MC_SUBMIT_ERR_BUSY);
        replace = true;
    }
    if (force_buffer_begin(&mc->buffer, replace) != FORCE_BUFFER_OK) return reject(mc, MC_SUBMIT_ERR_BUSY);
    for (i = 0; i < n_points; i++) (void)force_buffer_write_point(&mc->buffer, (uint16_t)i, forces[i]);
    (void)force_buffer_publish(&mc->buffer, batch_id, start_tick, n_points);
    mc->last_batch_id = batch_id;
    mc->have_batch_id = true;
    mc_core_feed_watchdog(mc);
    return MC_SUBMIT_OK;
}

void mc_core_feed_watchdog(mc_core_t *mc)
{
    mc->feed_tick = mc->tick;
}

void mc_core_safe_hold(mc_core_t *mc, bool hold)
{
    mc->hold_request = hold ? REQ_HOLD : REQ_RELEASE;
}

void mc_core_clear_faults(mc_core_t *mc)
{
    mc->clear_request = 1u;
}

mc_config_status_t mc_core_set_config(mc_core_t *mc, const mc_config_t *cfg)
{
    mc_config_status_t st;
    if (mc == NULL) return MC_CONFIG_ERR_NULL;
    st = mc_config_validate(cfg);
    if (st != MC_CONFIG_OK) return st;
    if (driving(mc->state)) return MC_CONFIG_ERR_BUSY;
    mc->config_pending = 0u; /* the tick must not copy a half-written one */
    BARRIER();
    mc->pending_cfg = *cfg;
    BARRIER();
    mc->config_pending = 1u;
    return MC_CONFIG_OK;
}

void mc_core_get_config(const mc_core_t *mc, mc_config_t *out)
{
    /* pending_cfg is written only here in the main context; cfg only changes
     * when the tick applies a pending one, so neither read can tear. */
    *out = mc->config_pending ? mc->pending_cfg : mc->cfg;
}

void mc_core_calibrate_zero(mc_core_t *mc)
{
    mc->zero_request = 1u;
}

adc_lut_status_t mc_core_load_adc_table(mc_core_t *mc, const uint8_t *image, size_t len)
{
    adc_lut_t staged;
    adc_lut_status_t st;
    if (mc == NULL) return ADC_LUT_ERR_NULL;
    st = adc_lut_deserialise(&staged, image, len);
    if (st != ADC_LUT_OK) return st;
    mc->lut_pending = 0u;
    BARRIER();
    mc->pending_lut = staged;
    BARRIER();
    mc->lut_pending = 1u;
    return ADC_LUT_OK;
}

adc_lut_status_t mc_core_load_adc_table_from_storage(mc_core_t *mc)
{
    uint8_t buf[ADC_LUT_IMAGE_BYTES + 1u]; /* one more: an over-long image is rejected, not cut */
    size_t len = 0;
    if (mc == NULL) return ADC_LUT_ERR_NULL;
    if (!mc_hal_storage_load(buf, sizeof buf, &len)) return ADC_LUT_ERR_IMAGE_LENGTH;
    return mc_core_load_adc_table(mc, buf, len);
}

bool mc_core_get_telemetry(const mc_core_t *mc, mc_telemetry_t *out)
{
    int attempt;
    for (attempt = 0; attempt < TELEMETRY_RETRIES; attempt++) {
        uint32_t s1 = mc->telem_seq, s2, m;
        mc_telemetry_t copy;
        motor_model_length_t paid[MC_NUM_MOTORS];
        if (s1 & 1u) continue;
        BARRIER();
        copy = mc->telem;
        for (m = 0; m < MC_NUM_MOTORS; m++) paid[m] = mc->motor[m].paid_out;
        BARRIER();
        s2 = mc->telem_seq;
        if (s1 == s2) {
            for (m = 0; m < MC_NUM_MOTORS; m++) copy.paid_out_m[m] = motor_model_length_m(&paid[m]);
            *out = copy;
            return true;
        }
    }
    return false;
}

uint32_t mc_core_next_tick(const mc_core_t *mc)
{
    return mc->tick;
}

uint32_t mc_core_batch_top(const mc_core_t *mc)
{
    return mc->have_batch_id ? mc->last_batch_id : 0u;
}

uint32_t mc_core_fault_causes(const mc_core_t *mc)
{
    mc_telemetry_t t;
    uint32_t m, causes = 0u;
    if (mc == NULL || !mc_core_get_telemetry(mc, &t)) return 0u;
    for (m = 0; m < MC_NUM_MOTORS; m++) {
        bool at_rail = mc->motor[m].stuck_count != 0u;  /* counts only while the reading is saturated */
        bool current_on = t.duty[m] == 0u && fabsf(t.current_a[m]) >= mc->cfg.overcurrent_a;
        if ((t.fault_flags & MC_FAULT_STUCK_SENSOR(m)) && at_rail) causes |= MC_FAULT_STUCK_SENSOR(m);
        if ((t.fault_flags & MC_FAULT_OVERCURRENT(m)) && (at_rail || current_on)) causes |= MC_FAULT_OVERCURRENT(m);
    }
    return causes;
}

mc_clear_status_t mc_core_request_clear_faults(mc_core_t *mc)
{
    if (mc == NULL) return MC_CLEAR_ERR_NULL;
    if (driving(mc->state)) return MC_CLEAR_ERR_BUSY;
    if (mc_core_fault_causes(mc) != 0u) return MC_CLEAR_ERR_PERSISTS;
    mc_core_clear_faults(mc);
    return MC_CLEAR_OK;
}
