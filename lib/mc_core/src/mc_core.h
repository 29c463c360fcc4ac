/*
 * Motor-controller core: five winch current loops at 100 Hz following the
 * streamed force batches, with watchdog, fault detection and telemetry.
 *
 * Per motor and tick (10 ms, MC_TICK_S):
 *   raw ADC -> saturation check (stuck sensor) -> adc_lut (V) -> current A
 *   (over-current check and the tension loop on this unfiltered value) ->
 *   moving average -> filtered current (telemetry, zero calibration) -> set-point
 *   from the force buffer -> motor_model target ->
 *   tension (F > 0): PI on (target - unfiltered current) -> duty, reel in;
 *   pay-out (F < 0): speed |F| / payout_n_per_m_s, closed on the drum's estimated
 *   speed (motor_model_speed_*: duty, supply, unfiltered current, the winch's R
 *   and Ke), reverse (docs/force-setpoints.md).
 *
 * Stages of a tick, in order (each a function in mc_core.c, state in the
 * structs below, as SimpleFOC splits CurrentSense, loopFOC and move):
 *   sense      ADC -> amperes (unfiltered and filtered), sensor rails, the drum
 *              speed under the last tick's outputs, zero calibration
 *              (mc_motor_t: sensor, filter, speed)
 *   faults     over-current and stuck sensor from the readings and the last
 *              drive; a latched fault stops the drive (mc_motor_t counters)
 *   set-point  force buffer, state machine, underrun hold, link watchdog
 *   drive      per motor: tension loop (PI), pay-out speed loop (PI) or none; the
 *              slack check, which needs the loop's own output (mc_motor_t: pi,
 *              speed_pi, mode)
 *   telemetry  one snapshot under the sequence counter, and the paid-out sums
 *              (mc_motor_t: paid_out)
 *
 * Contexts: mc_core_tick / mc_core_run_tick run in the tick context: every
 * 10 ms, run to completion, never preempted by the main context. On the ESP32
 * it is the highest-priority task a timer interrupt wakes, pinned to the
 * core that runs the link (src/motor_controller: analogRead is not ISR-safe);
 * in the sim build, the one thread between two link reads. All other functions
 * run in the main (link) context, which the tick may preempt. Requests from
 * the main context (safe-hold, config, zero calibration) are handed over
 * through volatile words and take effect at the next tick. Telemetry is
 * published with a sequence counter so a snapshot is never torn.
 *
 * States (values equal to the link's LINK_STATE_*):
 *   IDLE      no batch yet; no drive.
 *   RUNNING   following the active batch.
 *   HOLDING   underrun: the last point is held for hold_ticks, then SAFE_HOLD.
 *   SAFE_HOLD no drive (duty 0: the self-locking winches hold the wires).
 *             Entered on underrun timeout, on link silence longer than
 *             link_timeout_ticks while driving, or on command. A new batch
 *             resumes it, except a commanded hold, which only
 *             mc_core_safe_hold(mc, false) releases.
 *   FAULT     a fault latched; no drive until mc_core_clear_faults.
 * Faults (latched, per motor; evaluated every tick in every state):
 *   over-current: while driven, the unfiltered current in the drive
 *     direction >= overcurrent_a, or the sensor at the rail of the drive
 *     direction (beyond its range), for overcurrent_ticks ticks in a row;
 *   stuck sensor: raw at a rail that over-current does not explain (no
 *     drive, or the opposite rail) for stuck_ticks ticks in a row;
 *   slack or broken wire (tension mode): at least slack_force_n commanded, the
 *     loop reeling (driving at least min(slack_reel_current_ratio x the
 *     target's current, the loop's ceiling)), yet the unfiltered current below
 *     slack_current_a, for slack_ticks counted ticks (a free-spinning winch
 *     draws no current); a take-up (below) counts as tension. Only a taut
 *     wire restarts the count: a settled tension tick drawing at least the
 *     target's current, not while the drum still coasts out of a pay-out
 *     (MC_COAST_TICKS: that current is the drive fighting the drum's motion).
 *     Fresh ticks, a drum spinning up (reeling, between slack_current_a and
 *     the target), pay-out and no drive are no evidence: the count stands.
 * PI per motor, tension mode only: e = target current - unfiltered current
 * (A), output a current command in [0, duty_max * k_pwm] A; ki 50 /s closes
 * half the error per tick: the armature settles within a tick, and a loop on
 * the 1 s average lagged a reeling drum's back-EMF into a limit cycle and
 * into over-current when the drum stopped. Whenever a motor enters tension
 * mode (from no drive or from pay-out), its PI restarts bumplessly from the
 * model's current for the new target and holds its integral for
 * MC_FRESH_TICKS (the first reading still shows the previous drive). Its
 * integral is capped at the model's current + 15..30 A (more where 80 % of
 * overcurrent_a leaves room; mc_core.c reel_ceiling_a): a slack wire is
 * reeled in at a bounded speed, so the stall current when it comes taut stays
 * below the over-current threshold at low targets, below target + 15 A at
 * high ones; a wire drawing less than slack_current_a under a target above it
 * is driven at that ceiling at once; for MC_COAST_TICKS after a pay-out, no
 * more than drives the ceiling's current at the drum's (coasting) speed. Pay-out
 * is a speed, |F| / payout_n_per_m_s, closed on the estimated drum speed: the
 * model's duty for it plus a speed PI's trim, never more current than the
 * model's for |F| (a current loop would let the unresisted winch run away); it
 * never steps the tension PI; a wire whose loop was still reeling at the end of
 * the tension stretch before is taken up instead: reeled in at that stretch's
 * set-point until the loop stops reeling (taut) or MC_SLACK_HOLD_TICKS pass
 * (more pay-out would only add to its slack; a broken wire's drum keeps
 * turning, so its slack evidence goes on).
 * Units: N, A, V, duty steps 0..254, ticks of 10 ms (uint32, wrap-safe).
 * No heap; every buffer is fixed; mc_core_t is about 9 kB.
 */
#ifndef MC_CORE_H
#define MC_CORE_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "adc_lut.h"
#include "current_sensor.h"
#include "force_buffer.h"
#include "motor_model.h"
#include "moving_avg.h"
#include "pi_ctrl.h"

#ifdef __cplusplus
extern "C" {
#endif

#define MC_NUM_MOTORS   5u
#define MC_BATCH_POINTS 100u
#define MC_TICK_S       0.01f   /* control period, s */
#define MC_NO_INDEX     0xFFFFu /* telemetry batch_index when no batch is active */
/* Pay-out ticks a wire found slack is taken up (reeled in) for, at most, before it pays out
 * again (it pays out as soon as the take-up finds it taut); held longer, a wire that came
 * taut brakes the frame off its path (0.15 m measured holding whole 1.5 s stretches; 41 mm
 * at 50, 32 mm at 100 ticks of a duty-0 hold, full-scale seed 3, docs/lib-mc_core.md). */
#define MC_SLACK_HOLD_TICKS 100u

typedef enum {
    MC_STATE_IDLE = 0,
    MC_STATE_RUNNING = 1,
    MC_STATE_HOLDING = 2,
    MC_STATE_SAFE_HOLD = 3,
    MC_STATE_FAULT = 4
} mc_state_t;

/* fault_flags bits (equal to the link's LINK_FAULT_*): per motor m = 0..4 */
#define MC_FAULT_OVERCURRENT(m)  (1ul << (0u + (m)))
#define MC_FAULT_STUCK_SENSOR(m) (1ul << (5u + (m)))
#define MC_FAULT_SLACK_WIRE(m)   (1ul << (10u + (m)))
#define MC_FAULT_LATCHED_MASK    0x7FFFul       /* bits 0..14: faults (state FAULT) */
/* why the controller is (or was last) in safe-hold; cleared when a batch resumes it */
#define MC_FLAG_LINK_LOSS        (1ul << 15)
#define MC_FLAG_UNDERRUN         (1ul << 16)
#define MC_FLAG_COMMANDED_HOLD   (1ul << 17)

typedef struct {
    /* winch (full_scale.toml [winch]) */
    float k_tau_n_per_a;       /* 77 */
    float stall_current_a;     /* 2.0 */
    float k_pwm_a_per_step;    /* 0.2606 */
    uint8_t duty_max;          /* 254 */
    float max_current_a;       /* 145 */
    /* tension ([tension]) */
    float tension_max_n;       /* 3000 (the report's sensor limit; full_scale.toml's 2300 comes over
                                  the link): largest |set-point| accepted. No lower limit: the
                                  planner keeps its own, the slack check arms at slack_force_n */
    /* control ([control]) */
    float kp;                  /* 0.0065 A per A of error */
    float ki;                  /* 50 A per (A s), on the unfiltered current */
    float integral_clamp;      /* 100 (A) */
    uint16_t filter_window;    /* 100 samples (1..MOVING_AVG_MAX_WINDOW) */
    /* current sensor ([current_sensor]) */
    float sensitivity_v_per_a; /* 0.040 */
    float sensor_supply_v;     /* 3.3 */
    uint16_t adc_max;          /* 4095 (12 bits) */
    uint16_t rail_margin_counts; /* 8 */
    /* watchdog and faults (ticks of 10 ms) */
    uint32_t link_timeout_ticks;  /* 100 (1 s) without mc_core_feed_watchdog while driving */
    uint32_t hold_ticks;          /* 50 (0.5 s) of holding the last point on underrun */
    uint32_t max_lead_ticks;      /* 1000 (10 s): furthest start tick accepted ahead */
    /* faults ([faults]; the rig file sets the first four, docs/rig-config.md) */
    float overcurrent_a;          /* 41: above the largest target (3000 N -> 40.96 A), about
                                     the sensor's full scale (41.25 A); must exceed
                                     stall_current_a + tension_max_n / k_tau_n_per_a */
    uint16_t overcurrent_ticks;   /* 3 */
    uint16_t stuck_ticks;         /* 20 */
    float slack_force_n;          /* 400: the check arms at this commanded tension; 0..tension_max_n */
    float slack_current_a;        /* 6.75: above a free drum's friction current (2.5 x stall) and
                                     below the 500 N minimum's 8.49 A; must exceed stall_current_a */
    float slack_reel_current_ratio; /* 2.0: a settled loop driving at least this x its target's
                                       current (or at its ceiling) is reeling the drum in */
    uint16_t slack_ticks;         /* 300 (3 s: a slack wire reeled in is not a broken one) */
    /* sensorless speed ([winch], per winch [winch_calibration]; motor_model_speed_*) */
    float supply_v;               /* 12: the bridge supply; duty_max + 1 steps are all of it */
    float drum_radius_m;          /* 0.0127 */
    float gear_ratio;             /* 153 */
    float armature_r_ohm[MC_NUM_MOTORS];       /* R per winch; default the current model's
                                                  supply_v / ((duty_max + 1) x k_pwm) = 0.1806 */
    float back_emf_v_s_per_rad[MC_NUM_MOTORS]; /* Ke per winch, motor side; default 0.0128 */
    /* pay-out ([planner]) */
    float payout_n_per_m_s;       /* 52000: a set-point F < 0 pays out at |F| / this, m/s */
} mc_config_t;

typedef enum {
    MC_CONFIG_OK = 0,
    MC_CONFIG_ERR_NULL,
    MC_CONFIG_ERR_NON_FINITE,  /* a float field is NaN or infinite */
    MC_CONFIG_ERR_WINCH,       /* winch/tension fields fail motor_model_config_valid, a winch's speed
                                  model fails motor_model_speed_config_valid or could estimate more
                                  than 100 m/s (full duty plus the sensor's widest reading of I R),
                                  or payout_n_per_m_s is not > 0 */
    MC_CONFIG_ERR_CONTROL,     /* gains or clamp negative, or window out of 1..128 */
    MC_CONFIG_ERR_SENSOR,      /* sensor fields fail current_sensor_config_valid */
    MC_CONFIG_ERR_TIMING,      /* a tick count of 0 where >= 1 is needed */
    MC_CONFIG_ERR_FAULTS,      /* over-current not above the largest target current, slack
                                  force outside 0..tension_max_n, slack current not above the
                                  stall current, duty ratio not positive */
    MC_CONFIG_ERR_BUSY         /* refused while RUNNING or HOLDING (set it when not driving) */
} mc_config_status_t;

typedef enum {
    MC_SUBMIT_OK = 0,
    MC_SUBMIT_ERR_NULL,
    MC_SUBMIT_ERR_LENGTH,      /* n_points not in 1..MC_BATCH_POINTS */
    MC_SUBMIT_ERR_NON_FINITE,  /* a set-point is NaN or infinite */
    MC_SUBMIT_ERR_RANGE,       /* |set-point| > tension_max_n */
    MC_SUBMIT_ERR_START_PAST,  /* start_tick before the next tick */
    MC_SUBMIT_ERR_START_FAR,   /* start_tick more than max_lead_ticks ahead */
    MC_SUBMIT_ERR_STALE_ID,    /* batch_id not above the last accepted one */
    MC_SUBMIT_ERR_BUSY,        /* a batch is waiting that starts before this one */
    MC_SUBMIT_ERR_SAFE_HOLD,   /* a commanded safe-hold is active */
    MC_SUBMIT_ERR_FAULT        /* a fault is latched */
} mc_submit_status_t;

typedef enum {
    MC_CLEAR_OK = 0,
    MC_CLEAR_ERR_NULL,
    MC_CLEAR_ERR_BUSY,         /* RUNNING or HOLDING: the fault counters must keep counting */
    MC_CLEAR_ERR_PERSISTS      /* a latched fault's cause is still present (mc_core_fault_causes) */
} mc_clear_status_t;

typedef struct {
    uint8_t duty[MC_NUM_MOTORS];     /* 0..duty_max */
    int8_t direction[MC_NUM_MOTORS]; /* MOTOR_DIR_*: +1 reel in, -1 pay out, 0 no drive */
} mc_outputs_t;

typedef struct {
    uint32_t tick;                        /* tick index of this snapshot */
    uint8_t state;                        /* mc_state_t */
    uint32_t fault_flags;                 /* MC_FAULT_* | MC_FLAG_* */
    float current_a[MC_NUM_MOTORS];       /* filtered measured current, A (+ reel in) */
    float target_current_a[MC_NUM_MOTORS];/* signed target current, A (- pay out) */
    uint8_t duty[MC_NUM_MOTORS];
    int8_t direction[MC_NUM_MOTORS];
    float target_force_n[MC_NUM_MOTORS];  /* set-point, N (0 when none) */
    uint32_t batch_id;                    /* active batch, 0 if none */
    uint16_t batch_index;                 /* 0..99, MC_NO_INDEX if none */
    uint32_t underruns;                   /* ticks without a fresh point, since init */
    uint32_t rejected_batches;            /* submissions refused, since init */
    float line_speed_m_s[MC_NUM_MOTORS];  /* estimated wire speed at the drum, m/s (+ reel in), over
                                             the last tick's drive (motor_model_speed_step_f32) */
    float paid_out_m[MC_NUM_MOTORS];      /* wire paid out since init, m: the sum of -speed x tick
                                             (filled by mc_core_get_telemetry from the motors'
                                             exact sums; mc_core_t.telem leaves it 0) */
} mc_telemetry_t;

/* One winch's loop state, owned by the tick (sense: sensor, filter; faults:
 * the counters; drive: pi, mode, drive_ticks, slack_hold_ticks). */
typedef struct {
    current_sensor_t sensor;
    moving_avg_u16_t filter;
    pi_ctrl_f32_t pi;
    pi_ctrl_f32_t speed_pi;               /* drive: the pay-out speed loop's trim, m/s */
    motor_model_speed_f32_t speed;        /* sense: the drum speed estimate (its winch's R and Ke) */
    motor_model_length_t paid_out;        /* telemetry: its integral since init (kept across configs),
                                             updated inside the telemetry sequence window */
    uint16_t overcurrent_count;           /* consecutive over-current ticks, up to overcurrent_ticks */
    uint16_t stuck_count;                 /* consecutive unexplained-rail ticks, up to stuck_ticks */
    uint16_t slack_count;                 /* counted slack ticks, up to slack_ticks */
    uint16_t drive_ticks;                 /* ticks since tension mode (re)started, up to MC_FRESH_TICKS */
    uint8_t mode;                         /* motor_mode_t of the last tick */
    uint8_t payout_ticks;                 /* ticks since pay-out (re)started, up to MC_PAYOUT_SPINUP_TICKS */
    uint8_t coast_ticks;                  /* tension ticks left in which a drum still coasting out
                                             after a pay-out limits the drive (MC_COAST_TICKS) */
    uint8_t slack_hold_ticks;             /* pay-out ticks still to take up instead: MC_SLACK_HOLD_TICKS
                                             when the loop was reeling at the last settled tick of
                                             tension mode, 0 once a take-up finds the wire taut */
    float take_up_force_n;                /* the last tension set-point, N: what a take-up reels at */
} mc_motor_t;

typedef struct {
    mc_config_t cfg;
    motor_model_config_t model;
    adc_lut_t lut;
    mc_motor_t motor[MC_NUM_MOTORS];
    force_buffer_t buffer;
    /* tick-owned state */
    volatile uint32_t tick;               /* index of the next tick to run */
    volatile uint8_t state;
    uint32_t fault_flags;
    uint32_t hold_count;                  /* ticks spent HOLDING */
    uint16_t undriven_samples;            /* samples in a row taken with no motor driven (saturates) */
    /* main-context state */
    uint32_t last_batch_id;
    bool have_batch_id;
    uint32_t rejected_batches;
    /* hand-over words, main -> tick */
    volatile uint32_t feed_tick;          /* tick at the last valid frame */
    volatile uint8_t hold_request;        /* 1 enter commanded hold, 2 release, 0 none */
    volatile uint8_t hold_commanded;      /* tick: a commanded hold is in force */
    volatile uint8_t clear_request;
    volatile uint8_t zero_request;
    volatile uint8_t config_pending;
    mc_config_t pending_cfg;
    volatile uint8_t lut_pending;
    adc_lut_t pending_lut;
    /* telemetry, tick -> main */
    volatile uint32_t telem_seq;          /* odd while being written */
    mc_telemetry_t telem;
} mc_core_t;

/* The report's figures. The same as host_tools/rigs/full_scale.toml's [winch], [control],
 * [current_sensor] and [faults], except tension_max_n: the report's 3000 N (the sensor's range),
 * where the rig file says 2300 N; the host sends the file's figures over the link (configure()). */
mc_config_t mc_config_default(void);

/* Checks every field; MC_CONFIG_OK or the first reason found. */
mc_config_status_t mc_config_validate(const mc_config_t *cfg);

/* Starts the core in IDLE at tick 0 with a valid cfg (NULL: the default)
 * and the ideal ADC line. Returns the validation result; on failure mc is
 * unchanged. */
mc_config_status_t mc_core_init(mc_core_t *mc, const mc_config_t *cfg);

/* Tick context, every 10 ms: five raw readings (counts) in, five duty and
 * direction outputs out; runs the stages sense, faults, set-point, drive,
 * telemetry. Bounded time, no blocking. */
void mc_core_tick(mc_core_t *mc, const uint16_t adc_raw[MC_NUM_MOTORS], mc_outputs_t *out);

/* Tick context: mc_hal_read_adc -> mc_core_tick -> mc_hal_write_outputs. */
void mc_core_run_tick(mc_core_t *mc);

/* Validates a whole batch (n_points x 5 set-points, N; docs/force-setpoints.md)
 * and publishes it to take effect at start_tick (>= mc_core_next_tick, at
 * most max_lead_ticks ahead); a batch starting no later than a waiting one
 * replaces it, one starting later is ERR_BUSY. batch_id must increase.
 * Checks in order: NULL, fault, commanded hold, length, each set-point
 * (non-finite, range), start tick, id, busy. An accepted batch also feeds
 * the watchdog. Any rejection changes nothing but the rejection counter. */
mc_submit_status_t mc_core_submit_batch(mc_core_t *mc, uint32_t batch_id, uint32_t start_tick,
                                        uint16_t n_points, const float forces[][MC_NUM_MOTORS]);

/* Called on every valid link frame: restarts the link watchdog. */
void mc_core_feed_watchdog(mc_core_t *mc);

/* Commanded safe-hold: hold true enters it (no drive, batches refused),
 * false releases it (IDLE, batches accepted again). Effective next tick. */
void mc_core_safe_hold(mc_core_t *mc, bool hold);

/* Clears latched faults and flags; FAULT -> IDLE at the next tick, with no batch
 * (one that reached the buffer as the fault latched is dropped). */
void mc_core_clear_faults(mc_core_t *mc);

/* The latched faults (MC_FAULT_*) whose cause the sensors still show, as of the
 * last tick. Main context. Per fault:
 *   stuck sensor  its reading is still at a rail (the tick's stuck count is running);
 *   over-current  its sensor still reads a rail, or its filtered current is still at
 *                 or above overcurrent_a although nothing drives (a bridge still
 *                 conducting; the 1 s filter also makes the operator wait that long);
 *   slack wire    never: a slack or broken wire shows only while it is pulled, so a
 *                 cleared one latches again within slack_time if it is still slack. */
uint32_t mc_core_fault_causes(const mc_core_t *mc);

/* The operator's clear (CLEAR_FAULTS over the link): refused while driving
 * (MC_CLEAR_ERR_BUSY) or while mc_core_fault_causes is not 0
 * (MC_CLEAR_ERR_PERSISTS), else mc_core_clear_faults. Main context. */
mc_clear_status_t mc_core_request_clear_faults(mc_core_t *mc);

/* Validates cfg and hands it to the tick, which applies it at the next
 * tick (filters and PI states restart). Refused while RUNNING or HOLDING. */
mc_config_status_t mc_core_set_config(mc_core_t *mc, const mc_config_t *cfg);

/* The configuration in force after the next tick: a change handed over by
 * mc_core_set_config and not yet applied, else the current one. Start
 * read-modify-write changes from this, so two changes between ticks do not
 * undo each other. Main context only. */
void mc_core_get_config(const mc_core_t *mc, mc_config_t *out);

/* Zero-offset calibration: at the next tick in IDLE, SAFE_HOLD or FAULT
 * (no drive) with full filters, each sensor's filtered voltage becomes its
 * zero (those outside the tolerance keep theirs). */
void mc_core_calibrate_zero(mc_core_t *mc);

/* Validates an ADC table image (adc_lut_deserialise) and hands it to the
 * tick, which installs it at the next tick without drive (a table never
 * changes under a running loop). Returns the validation result; a rejected
 * image changes nothing. Main context only. */
adc_lut_status_t mc_core_load_adc_table(mc_core_t *mc, const uint8_t *image, size_t len);

/* Loads the image through mc_hal_storage_load and installs it as above;
 * ADC_LUT_ERR_IMAGE_LENGTH if nothing is stored. Main context only. */
adc_lut_status_t mc_core_load_adc_table_from_storage(mc_core_t *mc);

/* Consistent telemetry snapshot of the last tick. Returns false if the
 * tick kept rewriting it (after a few retries; *out then unchanged). */
bool mc_core_get_telemetry(const mc_core_t *mc, mc_telemetry_t *out);

/* Index of the next tick to run (the tick a batch submitted now could start at). */
uint32_t mc_core_next_tick(const mc_core_t *mc);
/* The last batch id accepted since init, 0 if none (a PONG reports it: a new host numbers its
 * batches from it + 1, so they are never refused as stale whatever the host's clock says). */
uint32_t mc_core_batch_top(const mc_core_t *mc);

#ifdef __cplusplus
}
#endif
#endif /* MC_CORE_H */
