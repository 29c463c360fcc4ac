/* Winch force/current/duty model; see motor_model.h. */
#include "motor_model.h"

#include <stddef.h>

motor_model_config_t motor_model_config_default(void)
{
    motor_model_config_t c;
    c.k_tau_n_per_a = 77.0f;
    c.stall_current_a = 2.0f;
    c.k_pwm_a_per_step = 0.2606f;
    c.duty_max = 254u;
    c.max_current_a = 145.0f;
    c.max_force_n = 3000.0f;
    return c;
}

bool motor_model_config_valid(const motor_model_config_t *cfg)
{
    if (cfg == NULL) return false;
    if (!isfinite(cfg->k_tau_n_per_a) || !isfinite(cfg->stall_current_a) || !isfinite(cfg->k_pwm_a_per_step) ||
        !isfinite(cfg->max_current_a) || !isfinite(cfg->max_force_n))
        return false;
    return cfg->k_tau_n_per_a > 0.0f && cfg->stall_current_a >= 0.0f && cfg->k_pwm_a_per_step > 0.0f &&
           cfg->duty_max >= 1u && cfg->duty_max <= MOTOR_MODEL_DUTY_LIMIT && cfg->max_current_a > 0.0f &&
           cfg->max_force_n > 0.0f &&
           cfg->stall_current_a + cfg->max_force_n / cfg->k_tau_n_per_a <= cfg->max_current_a;
}
