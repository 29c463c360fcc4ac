/* Integer running-sum moving average; see moving_avg.h. */
#include "moving_avg.h"

#include <stddef.h>
#include <string.h>

bool moving_avg_init_u16(moving_avg_u16_t *ma, uint16_t window)
{
    if (ma == NULL || window == 0u || window > MOVING_AVG_MAX_WINDOW) return false;
    memset(ma, 0, sizeof *ma); /* the ring too: every byte defined */
    ma->window = window;
    moving_avg_reset_u16(ma);
    return true;
}

void moving_avg_reset_u16(moving_avg_u16_t *ma)
{
    ma->sum = 0u;
    ma->count = 0u;
    ma->head = 0u;
}

float moving_avg_mean_u16(const moving_avg_u16_t *ma)
{
    return ma->count == 0u ? 0.0f : (float)ma->sum / (float)ma->count;
}

bool moving_avg_full_u16(const moving_avg_u16_t *ma)
{
    return ma->count == ma->window;
}
