/* Hall current sensor conversion; see current_sensor.h. */
#include "current_sensor.h"

#include <math.h>
#include <stddef.h>
#include <string.h>

current_sensor_config_t current_sensor_config_default(void)
{
    current_sensor_config_t c;
    c.sensitivity_v_per_a = 0.040f;
    c.supply_v = 3.3f;
    c.adc_max = 4095u;
    c.rail_margin_counts = 8u;
    c.zero_tolerance_v = 0.15f;
    return c;
}

bool current_sensor_config_valid(const current_sensor_config_t *cfg)
{
    if (cfg == NULL) return false;
    /* Every float finite: the sensitivity's own test; NaN and infinities of the other two fail their
       ranges (supply <= 6.5 V, 0 <= tolerance < supply / 2, which also makes supply > 0). */
    return isfinite(cfg->sensitivity_v_per_a) && cfg->sensitivity_v_per_a > 0.0f && cfg->supply_v <= 6.5f &&
           cfg->adc_max >= 255u && 2u * (uint32_t)cfg->rail_margin_counts < cfg->adc_max &&
           cfg->zero_tolerance_v >= 0.0f && cfg->zero_tolerance_v < 0.5f * cfg->supply_v;
}

bool current_sensor_init(current_sensor_t *cs, const current_sensor_config_t *cfg)
{
    if (cs == NULL || !current_sensor_config_valid(cfg)) return false;
    memset(cs, 0, sizeof *cs);
    cs->cfg = *cfg;
    cs->zero_v = 0.5f * cfg->supply_v;
    return true;
}

bool current_sensor_calibrate_zero(current_sensor_t *cs, float volts)
{
    if (!isfinite(volts) || fabsf(volts - 0.5f * cs->cfg.supply_v) > cs->cfg.zero_tolerance_v) return false;
    cs->zero_v = volts;
    return true;
}
