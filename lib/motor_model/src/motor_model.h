/*
 * Self-locking winch model: wire force set-point -> target current, and
 * current command -> duty step and direction (docs/force-setpoints.md).
 *
 *   0 < F <= max_force_n : TENSION, forward,  I = stall_current_a + F / k_tau_n_per_a
 *   F == 0               : HOLD, no drive (duty 0, the brake holds the length)
 *   -max_force_n <= F < 0: PAYOUT, reverse, open-loop voltage drive at the
 *                          feed-forward current I = stall_current_a + |F| / k_tau_n_per_a
 *                          (the duty that would stall at |F|: the pay-out speed grows
 *                          with |F| and hardly depends on the wire's load)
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
    float current_a;         /* target current magnitude, A (0 in HOLD); in PAYOUT the
                              * feed-forward current the duty is computed from */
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

/* Duty step for a current command magnitude in A: round(I / k_pwm) limited
 * to 0..duty_max; negative or non-finite gives 0. */
static inline uint8_t motor_model_duty(const motor_model_config_t *cfg, float current_a)
{
    float d;
    if (!(current_a > 0.0f)) return 0u; /* negative, zero or NaN */
    d = current_a / cfg->k_pwm_a_per_step + 0.5f;
    if (!(d < (float)cfg->duty_max)) return cfg->duty_max; /* also +Inf */
    return (uint8_t)d;
}

#ifdef __cplusplus
}
#endif
#endif /* MOTOR_MODEL_H */
