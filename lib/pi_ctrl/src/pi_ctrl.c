/* Discrete PI controller; see pi_ctrl.h. */
#include "pi_ctrl.h"

#include <stddef.h>
#include <string.h>

pi_ctrl_config_f32_t pi_ctrl_config_default_f32(void)
{
    pi_ctrl_config_f32_t c;
    c.kp = 0.0065f;
    c.ki = 1.3072f;
    c.ts_s = 0.01f;
    c.integral_min = -100.0f;
    c.integral_max = 100.0f;
    c.out_min = -100.0f;
    c.out_max = 100.0f;
    return c;
}

bool pi_ctrl_config_valid_f32(const pi_ctrl_config_f32_t *cfg)
{
    if (cfg == NULL) return false;
    if (!isfinite(cfg->kp) || !isfinite(cfg->ki) || !isfinite(cfg->ts_s) ||
        !isfinite(cfg->integral_min) || !isfinite(cfg->integral_max) ||
        !isfinite(cfg->out_min) || !isfinite(cfg->out_max)) return false;
    return cfg->ts_s > 0.0f && cfg->kp >= 0.0f && cfg->ki >= 0.0f &&
           cfg->integral_min <= 0.0f && cfg->integral_max >= 0.0f &&
           cfg->out_min < cfg->out_max;
}

bool pi_ctrl_init_f32(pi_ctrl_f32_t *pi, const pi_ctrl_config_f32_t *cfg)
{
    if (pi == NULL || !pi_ctrl_config_valid_f32(cfg)) return false;
    memset(pi, 0, sizeof *pi); /* every byte defined, padding included */
    pi->cfg = *cfg;
    pi_ctrl_reset_f32(pi);
    return true;
}

void pi_ctrl_hold_integral_f32(pi_ctrl_f32_t *pi, bool hold)
{
    pi->hold_integral = hold;
}

void pi_ctrl_reset_f32(pi_ctrl_f32_t *pi)
{
    pi->integral = 0.0f;
    pi->out = 0.0f;
    pi->hold_integral = false;
}

void pi_ctrl_restart_f32(pi_ctrl_f32_t *pi, float output_now, float error_now)
{
    const pi_ctrl_config_f32_t *c = &pi->cfg;
    float u, integral;
    if (!isfinite(output_now) || !isfinite(error_now)) return;
    u = pi_ctrl_clamp_f32(output_now, c->out_min, c->out_max);
    /* The next step adds kp*e (and ki*ts*e unless held) to this integral:
     * pre-subtract what it will add. */
    integral = u - c->kp * error_now - (pi->hold_integral ? 0.0f : c->ki * c->ts_s * error_now);
    pi->integral = pi_ctrl_clamp_f32(integral, c->integral_min, c->integral_max);
    pi->out = u;
}
