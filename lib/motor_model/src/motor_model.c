/* Winch force/current/duty model; see motor_model.h. */
#include "motor_model.h"

#include <math.h>
#include <stddef.h>

motor_model_config_t motor_model_config_default(void)
{
    motor_model_config_t c;
    c.k_tau_n_per_a = 77.0f;
    c.stall_current_a = 2.0f;
    c.k_pwm_a_per_step = 0.2606f;
    c.duty_max = 254u;
    c.unreel_current_a = 8.0f;
    c.max_current_a = 145.0f;
    c.max_force_n = 3000.0f;
    return c;
}

bool motor_model_config_valid(const motor_model_config_t *cfg)
{
    if (cfg == NULL) return false;
    if (!isfinite(cfg->k_tau_n_per_a) || !isfinite(cfg->stall_current_a) || !isfinite(cfg->k_pwm_a_per_step) ||
        !isfinite(cfg->unreel_current_a) || !isfinite(cfg->max_current_a) || !isfinite(cfg->max_force_n))
        return false;
    return cfg->k_tau_n_per_a > 0.0f && cfg->stall_current_a >= 0.0f && cfg->k_pwm_a_per_step > 0.0f &&
           cfg->duty_max >= 1u && cfg->duty_max <= MOTOR_MODEL_DUTY_LIMIT && cfg->max_current_a > 0.0f &&
           cfg->unreel_current_a >= 0.0f && cfg->unreel_current_a <= cfg->max_current_a &&
           cfg->max_force_n > 0.0f &&
           cfg->stall_current_a + cfg->max_force_n / cfg->k_tau_n_per_a <= cfg->max_current_a;
}

bool motor_model_force_valid(const motor_model_config_t *cfg, float force_n)
{
    return isfinite(force_n) && fabsf(force_n) <= cfg->max_force_n;
}

motor_target_t motor_model_target(const motor_model_config_t *cfg, float force_n)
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
        t.current_a = cfg->unreel_current_a;
    }
    if (t.current_a > cfg->max_current_a) t.current_a = cfg->max_current_a;
    return t;
}

uint8_t motor_model_duty(const motor_model_config_t *cfg, float current_a)
{
    float d;
    if (!(current_a > 0.0f)) return 0u; /* negative, zero or NaN */
    d = current_a / cfg->k_pwm_a_per_step + 0.5f;
    if (!(d < (float)cfg->duty_max)) return cfg->duty_max; /* also +Inf */
    return (uint8_t)d;
}
