/*
 * Discrete PI controller, fixed period, single precision.
 *
 * Form (forward Euler, as MATLAB's discrete PID with Ts):
 *     e[k]  = setpoint - measured
 *     I[k]  = clamp(I[k-1] + ki * ts_s * e[k], integral_min, integral_max)
 *     u[k]  = clamp(kp * e[k] + I[k], out_min, out_max)
 * Anti-windup: the integral is clamped (the report's +-100) and is also not
 * advanced while the output is saturated in the direction of the error
 * (conditional integration), so leaving saturation never waits for the
 * integral to unwind.
 * Units: the caller's. In mc_core e is in amperes and u is a current command
 * in amperes (duty = u / k_pwm, docs/force-setpoints.md).
 * State lives in the caller's pi_ctrl_f32_t; no heap, no blocking, O(1).
 */
#ifndef PI_CTRL_H
#define PI_CTRL_H

#include <float.h>
#include <math.h>
#include <stdbool.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
    float kp;            /* proportional gain, output units per error unit */
    float ki;            /* integral gain, output units per (error unit * s) */
    float ts_s;          /* fixed period, s (> 0) */
    float integral_min;  /* integral clamp, output units (<= 0 <= integral_max) */
    float integral_max;
    float out_min;       /* output limits, output units (out_min < out_max) */
    float out_max;
} pi_ctrl_config_f32_t;

typedef struct {
    pi_ctrl_config_f32_t cfg;
    float integral;      /* I[k-1], output units */
    float out;           /* last output u[k-1], output units */
    bool hold_integral;  /* true: steps keep the integral (see pi_ctrl_hold_integral_f32) */
} pi_ctrl_f32_t;

/* The report's controller: kp 0.0065, ki 1.3072 (discrete, ts 0.01 s),
 * integral clamped to +-100, output limited to +-100. */
pi_ctrl_config_f32_t pi_ctrl_config_default_f32(void);

/* True if every field is finite, ts_s > 0, kp >= 0, ki >= 0,
 * integral_min <= 0 <= integral_max and out_min < out_max. */
bool pi_ctrl_config_valid_f32(const pi_ctrl_config_f32_t *cfg);

/* Copies a valid cfg and zeroes the state. Returns false (pi unchanged) if
 * pi or cfg is NULL or cfg is invalid. */
bool pi_ctrl_init_f32(pi_ctrl_f32_t *pi, const pi_ctrl_config_f32_t *cfg);

/* Limits v to [lo, hi]. */
static inline float pi_ctrl_clamp_f32(float v, float lo, float hi)
{
    return v < lo ? lo : (v > hi ? hi : v);
}

/* One period: returns u[k] (output units) for setpoint and measured (error
 * units). A non-finite input changes nothing and returns the last output.
 * Inline (as CMSIS-DSP's arm_pid_f32): it runs per motor every tick. */
static inline float pi_ctrl_step_f32(pi_ctrl_f32_t *pi, float setpoint, float measured)
{
    const pi_ctrl_config_f32_t *c = &pi->cfg;
    float e = setpoint - measured;
    float p, integral, u_free;
    if (!isfinite(e)) return pi->out;
    p = c->kp * e;
    integral = pi_ctrl_clamp_f32(pi->integral + c->ki * c->ts_s * e, c->integral_min, c->integral_max);
    u_free = p + integral;
    /* Conditional integration: while held, or while the output is saturated
     * and the error pushes further into the limit, the integral keeps its
     * old value. */
    if (pi->hold_integral || (u_free > c->out_max && e > 0.0f) || (u_free < c->out_min && e < 0.0f)) {
        integral = pi->integral;
        u_free = p + integral;
    }
    pi->integral = integral;
    pi->out = pi_ctrl_clamp_f32(u_free, c->out_min, c->out_max);
    return pi->out;
}

/* Moves the integral's upper clamp (output units) between steps, e.g. a
 * ceiling that follows the set-point (mc_core caps a winch loop's integral at
 * its target current plus a headroom). integral_max must be finite and >= 0
 * (integral_min <= 0 always holds); otherwise returns false and changes nothing. The
 * integral itself is not touched: the next step that advances it clamps it to
 * the new limit (a held step keeps it as it is). Inline: called per motor
 * every tick. */
static inline bool pi_ctrl_set_integral_max_f32(pi_ctrl_f32_t *pi, float integral_max)
{
    if (!(integral_max >= 0.0f && integral_max <= FLT_MAX)) return false; /* NaN fails both */
    pi->cfg.integral_max = integral_max;
    return true;
}

/* While hold is true, steps use but do not advance the integral (P plus the
 * held integral), e.g. while the feedback is not yet representative. */
void pi_ctrl_hold_integral_f32(pi_ctrl_f32_t *pi, bool hold);

/* Zeroes the integral and the last output (a cold start); integration on. */
void pi_ctrl_reset_f32(pi_ctrl_f32_t *pi);

/* Bumpless restart: sets the integral so that the next step with error
 * error_now returns output_now (clamped to the limits), i.e. the controller
 * takes over from whatever drove the plant without a jump. Non-finite
 * arguments change nothing. */
void pi_ctrl_restart_f32(pi_ctrl_f32_t *pi, float output_now, float error_now);

#ifdef __cplusplus
}
#endif
#endif /* PI_CTRL_H */
