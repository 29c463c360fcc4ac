/* Winch force/current/duty model; see motor_model.h. */
#include "motor_model.h"

#include <float.h>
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

/* x positive, normal and finite (NaN fails both comparisons): a denormal coefficient is a
 * product that underflowed. */
static bool positive_finite(float x)
{
    return x >= FLT_MIN && x <= FLT_MAX;
}

motor_model_speed_config_t motor_model_speed_config_default(void)
{
    motor_model_config_t w = motor_model_config_default();
    motor_model_speed_config_t c;
    c.supply_v = 12.0f;
    c.resistance_ohm = c.supply_v / ((float)(w.duty_max + 1u) * w.k_pwm_a_per_step); /* full duty stalls at k_pwm x 255 */
    c.back_emf_v_s_per_rad = 0.0128f;
    c.drum_radius_m = 0.0127f;
    c.gear_ratio = 153.0f;
    c.coast_current_a = 1.0f; /* ~1.2 mm/s; a locked drum reads 0 +- 0.08 A (4 counts rms) and its zero error */
    c.duty_max = w.duty_max;
    return c;
}

/* The coefficients of cfg; false if a field or a coefficient is not a finite positive normal float. */
static bool speed_coefficients(const motor_model_speed_config_t *cfg, motor_model_speed_f32_t *out)
{
    float line_per_v_s;
    if (cfg == NULL || cfg->duty_max < 1u || cfg->duty_max > MOTOR_MODEL_DUTY_LIMIT) return false;
    if (!(cfg->coast_current_a >= 0.0f && cfg->coast_current_a <= FLT_MAX)) return false;
    if (!(positive_finite(cfg->supply_v) && positive_finite(cfg->resistance_ohm) &&
          positive_finite(cfg->back_emf_v_s_per_rad) && positive_finite(cfg->drum_radius_m) &&
          positive_finite(cfg->gear_ratio)))
        return false;
    line_per_v_s = cfg->drum_radius_m / (cfg->gear_ratio * cfg->back_emf_v_s_per_rad); /* m of wire per V s */
    out->m_s_per_step = cfg->supply_v / (float)(cfg->duty_max + 1u) * line_per_v_s;
    out->m_s_per_a = cfg->resistance_ohm * line_per_v_s;
    out->steps_per_m_s = 1.0f / out->m_s_per_step;
    out->coast_current_a = cfg->coast_current_a;
    out->line_speed_m_s = 0.0f;
    /* extreme but positive fields can still overflow or underflow a product */
    return positive_finite(out->m_s_per_step) && positive_finite(out->m_s_per_a) && positive_finite(out->steps_per_m_s);
}

bool motor_model_speed_config_valid(const motor_model_speed_config_t *cfg)
{
    motor_model_speed_f32_t scratch;
    return speed_coefficients(cfg, &scratch);
}

bool motor_model_speed_init_f32(motor_model_speed_f32_t *s, const motor_model_speed_config_t *cfg)
{
    motor_model_speed_f32_t c;
    if (s == NULL || !speed_coefficients(cfg, &c)) return false;
    *s = c;
    return true;
}

void motor_model_length_init(motor_model_length_t *l)
{
    l->whole_um = 0;
    l->frac_um = 0.0f;
}
