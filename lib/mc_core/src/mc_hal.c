/* Weak generic HAL defaults (no hardware); a board overrides them. See mc_hal.h. */
#include "mc_hal.h"

#define MC_HAL_WEAK __attribute__((weak))

/* Mid-scale: what a 12-bit ADC reads from the Hall sensor at zero current. */
MC_HAL_WEAK void mc_hal_read_adc(uint16_t raw[MC_NUM_MOTORS])
{
    uint32_t m;
    for (m = 0; m < MC_NUM_MOTORS; m++) raw[m] = 2048u;
}

MC_HAL_WEAK void mc_hal_write_outputs(const mc_outputs_t *out)
{
    (void)out;
}

/* Counts 10 ms per call: monotonic, as the contract asks, without a clock. */
MC_HAL_WEAK uint64_t mc_hal_micros(void)
{
    static uint64_t us;
    us += 10000u;
    return us;
}

MC_HAL_WEAK bool mc_hal_storage_load(uint8_t *buf, size_t cap, size_t *len)
{
    (void)buf;
    (void)cap;
    (void)len;
    return false;
}

MC_HAL_WEAK bool mc_hal_storage_save(const uint8_t *buf, size_t len)
{
    (void)buf;
    (void)len;
    return false;
}
