/*
 * Self-locking winch model: wire force set-point -> target current, and
 * current command -> duty step and direction (docs/force-setpoints.md).
 *
 *   0 < F <= max_force_n : TENSION, forward,  I = stall_current_a + F / k_tau_n_per_a
 *   F == 0               : HOLD, no drive (duty 0, the brake holds the length)
 *   -max_force_n <= F < 0: PAYOUT, reverse; the drive is a speed, |F| / payout_n_per_m_s,
 *                          which mc_core closes on motor_model_speed_* below; the target's
 *                          current is that of a tension target of |F| (stall_current_a +
 *                          |F| / k_tau_n_per_a, telemetry only)
 *   NaN, Inf, |F| > max  : invalid (motor_model_force_valid is false)
 * Target currents are limited to max_current_a. duty = round(I / k_pwm),
 * limited to 0..duty_max.
 * Units: newtons, amperes, duty steps (0..254). No heap, O(1).
 */
#ifndef MOTOR_MODEL_H
#define MOTOR_MODEL_H

#include <math.h>
#include <stdbool.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define MOTOR_MODEL_DUTY_LIMIT 254u /* the H-bridge's largest duty step */

typedef enum {
    MOTOR_MODE_HOLD = 0,    /* F == 0: no drive */
    MOTOR_MODE_TENSION = 1, /* F > 0: pull forward (reel in) */
    MOTOR_MODE_PAYOUT = 2   /* F < 0: drive backwards (pay out) */
} motor_mode_t;

/* Drive direction, as in telemetry: +1 reel in, -1 pay out, 0 no drive. */
#define MOTOR_DIR_REEL_IN   ((int8_t)1)
#define MOTOR_DIR_PAY_OUT   ((int8_t)-1)
#define MOTOR_DIR_NONE      ((int8_t)0)

typedef struct {
    float k_tau_n_per_a;     /* 77 N/A above the stall current */
    float stall_current_a;   /* 2 A */
    float k_pwm_a_per_step;  /* 0.2606 A per duty step */
    uint8_t duty_max;        /* 254 */
    float max_current_a;     /* 145 A */
    float max_force_n;       /* 3000 N: largest |F| accepted */
} motor_model_config_t;

typedef struct {
    motor_mode_t mode;
    int8_t dir;              /* MOTOR_DIR_* */
    float current_a;         /* target current magnitude, A (0 in HOLD); in PAYOUT that of a
                              * tension target of |F| (the pay-out drive is a speed: mc_core) */
} motor_target_t;

/* The report's winch (full_scale.toml [winch]) and its 3000 N sensor limit as max_force_n:
 * full_scale.toml caps tension at 2300 N, which the host sets over the link (TENSION_MAX_N). */
motor_model_config_t motor_model_config_default(void);

/* True if all fields are finite, k_tau > 0, stall >= 0, k_pwm > 0,
 * 1 <= duty_max <= 254, max_current > 0,
 * max_force > 0 and stall + max_force / k_tau <= max_current. */
bool motor_model_config_valid(const motor_model_config_t *cfg);

/* True if force_n is finite and |force_n| <= max_force_n (one comparison:
 * NaN and infinities fail it). */
static inline bool motor_model_force_valid(const motor_model_config_t *cfg, float force_n)
{
    return fabsf(force_n) <= cfg->max_force_n;
}

/* Mode, direction and target current for a set-point already accepted by
 * motor_model_force_valid (an invalid one gives HOLD). Inline, as
 * motor_model_duty: both run per motor every control tick. */
static inline motor_target_t motor_model_target(const motor_model_config_t *cfg, float force_n)
{
    motor_target_t t;
    t.mode = MOTOR_MODE_HOLD;
    t.dir = MOTOR_DIR_NONE;
    t.current_a = 0.0f;
    if (!motor_model_force_valid(cfg, force_n) || force_n == 0.0f) return t;
    if (force_n > 0.0f) {
        t.mode = MOTOR_MODE_TENSION;
        t.dir = MOTOR_DIR_REEL_IN;
        t.current_a = cfg->stall_current_a + force_n / cfg->k_tau_n_per_a;
    } else {
        t.mode = MOTOR_MODE_PAYOUT;
        t.dir = MOTOR_DIR_PAY_OUT;
        t.current_a = cfg->stall_current_a - force_n / cfg->k_tau_n_per_a;
    }
    if (t.current_a > cfg->max_current_a) t.current_a = cfg->max_current_a;
    return t;
}


/* Duty step for a duty in steps (unrounded): round half up, limited to 0..duty_max; negative,
 * zero or NaN gives 0. */
static inline uint8_t motor_model_duty_steps(const motor_model_config_t *cfg, float steps)
{
    float d;
    if (!(steps > 0.0f)) return 0u;
    d = steps + 0.5f;
    if (!(d < (float)cfg->duty_max)) return cfg->duty_max; /* also +Inf */
    return (uint8_t)d;
}

/* Duty step for a current command magnitude in A: round(I / k_pwm) limited
 * to 0..duty_max; negative or non-finite gives 0. */
static inline uint8_t motor_model_duty(const motor_model_config_t *cfg, float current_a)
{
    return motor_model_duty_steps(cfg, current_a / cfg->k_pwm_a_per_step); /* k_pwm > 0: signs kept */
}

/* ---- sensorless drum speed and paid-out length (docs/lib-motor_model.md) ----
 * The bridge applies V = dir * duty * supply_v / (duty_max + 1) (duty_max + 1 steps are the full
 * supply, as the current model's R = supply / ((duty_max + 1) * k_pwm)) and shorts the motor at
 * duty 0 (V = 0: it brakes); the armature obeys V = I * R + Ke * omega (its inductance settles
 * within a tick), so the motor speed is
 *     omega = (V - I * R) / Ke      and the wire speed at the drum   v = omega * r / G
 * (+ reel in), with r the drum radius and G the gear ratio. The rotor's inertia may carry the
 * drum against its drive for a few ticks after a reversal: v is not clamped to the drive's sign.
 * Undriven, a self-locking winch stands (speed 0), unless its braking current shows the drum
 * still coasting: |I| >= coast_current_a (below it, the sensor's noise and zero error would add
 * up to a length drift while a winch holds). The reading must be the current the drive of
 * (duty, dir) produced: in mc_core, this tick's unfiltered current and the last tick's outputs. */
typedef struct {
    float supply_v;              /* bridge supply, V (12) */
    float resistance_ohm;        /* armature resistance R, ohm (12 / (255 x 0.2606) = 0.1806) */
    float back_emf_v_s_per_rad;  /* back-EMF constant Ke, motor side, V per rad/s (0.0128) */
    float drum_radius_m;         /* r, m (0.0127) */
    float gear_ratio;            /* G, motor turns per drum turn (153) */
    float coast_current_a;       /* 1 A (~1.2 mm/s): an undriven drum drawing less stands */
    uint8_t duty_max;            /* 254: duty_max + 1 steps are the full supply */
} motor_model_speed_config_t;

typedef struct {
    float m_s_per_step;          /* v per duty step with no current: supply / (duty_max + 1) / Ke x r / G */
    float m_s_per_a;             /* v lost per ampere of current: R / Ke x r / G */
    float steps_per_m_s;         /* 1 / m_s_per_step: duty steps per m/s (feed-forward) */
    float coast_current_a;       /* from the config */
    float line_speed_m_s;        /* the last estimate, m/s (+ reel in) */
} motor_model_speed_f32_t;

/* The told model: full_scale.toml [winch] (R from the current model, as host_tools.config). */
motor_model_speed_config_t motor_model_speed_config_default(void);

/* True if every float but coast_current_a is finite, positive and normal (>= FLT_MIN),
 * coast_current_a is finite and >= 0, 1 <= duty_max <= MOTOR_MODEL_DUTY_LIMIT, and the derived
 * coefficients (m_s_per_step, m_s_per_a, steps_per_m_s) are finite, positive and normal. */
bool motor_model_speed_config_valid(const motor_model_speed_config_t *cfg);

/* Derives the coefficients of a valid cfg; the estimate starts at 0 (a locked drum). False
 * (s unchanged) for NULL or an invalid cfg. */
bool motor_model_speed_init_f32(motor_model_speed_f32_t *s, const motor_model_speed_config_t *cfg);

/* One estimate from the drive (duty 0..duty_max, dir MOTOR_DIR_*) and the current it made (A,
 * + reel in, finite): driven, dir x duty x m_s_per_step - current x m_s_per_a; undriven (duty 0
 * or no direction), -current x m_s_per_a if |current| >= coast_current_a, else 0. Stored in
 * s->line_speed_m_s and returned. Inline: it runs per motor every tick. */
static inline float motor_model_speed_step_f32(motor_model_speed_f32_t *s, uint8_t duty, int8_t dir,
                                               float current_a)
{
    const int steps = (int)dir * (int)duty; /* signed drive: one conversion, one test */
    float v = -current_a * s->m_s_per_a;    /* the I R drop; all of V = 0 undriven */
    if (steps != 0)
        v += (float)steps * s->m_s_per_step;
    else if (!(fabsf(current_a) >= s->coast_current_a))
        v = 0.0f;
    s->line_speed_m_s = v;
    return v;
}

/* Duty (steps, unrounded, not limited) that drives the drum at speed_mag_m_s (>= 0) against
 * current_mag_a (>= 0) flowing: the inverse of the estimate, (speed + current x m_s_per_a) x
 * steps_per_m_s. The pay-out loop's feed-forward. */
static inline float motor_model_speed_duty_f32(const motor_model_speed_f32_t *s, float speed_mag_m_s,
                                               float current_mag_a)
{
    return (speed_mag_m_s + current_mag_a * s->m_s_per_a) * s->steps_per_m_s;
}

/* Paid-out length: an exact running sum of per-tick length changes. Whole micrometres in an
 * int32 (+-2147 m) and the fraction in a float, so a 10 m run of 1e-5 m steps loses nothing; a
 * float sum alone would round every step to the total's ulp (1 um at 10 m: 10 % of the step). */
typedef struct {
    int32_t whole_um;            /* whole micrometres */
    float frac_um;               /* the rest, |frac_um| < 1 */
} motor_model_length_t;

/* Zero length. */
void motor_model_length_init(motor_model_length_t *l);

/* Adds delta_um (finite, |delta_um| < 2^30: mc_core's speeds are bounded far below, see
 * MC_SPEED_LIMIT_M_S): length grows by it (negative shortens). The whole micrometres wrap at
 * +-2147 m (unsigned arithmetic: defined, never undefined). Inline: per motor every tick. */
static inline void motor_model_length_add(motor_model_length_t *l, float delta_um)
{
    float x = l->frac_um + delta_um;
    int32_t w = (int32_t)x; /* toward zero: the rest keeps the sign of x, |rest| < 1 */
    l->whole_um = (int32_t)((uint32_t)l->whole_um + (uint32_t)w);
    l->frac_um = x - (float)w;
}

/* The length in metres (float: 10 m to ~1 um). */
static inline float motor_model_length_m(const motor_model_length_t *l)
{
    return ((float)l->whole_um + l->frac_um) * 1e-6f;
}

#ifdef __cplusplus
}
#endif
#endif /* MOTOR_MODEL_H */
