/* Monotonic time and tick-jitter statistics (see sim_clock.h). */
#define _POSIX_C_SOURCE 200809L
#include "sim_clock.h"

#include <errno.h>
#include <string.h>
#include <time.h>

int64_t sim_clock_now_ns(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (int64_t)t.tv_sec * 1000000000 + t.tv_nsec;
}

void sim_clock_sleep_until(int64_t deadline_ns)
{
    struct timespec t = {(time_t)(deadline_ns / 1000000000), (long)(deadline_ns % 1000000000)};
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &t, NULL) == EINTR) {
    }
}

void sim_jitter_init(sim_jitter_t *j) { memset(j, 0, sizeof *j); }

void sim_jitter_add(sim_jitter_t *j, int64_t late_ns, int64_t period_ns)
{
    if (late_ns < 0) late_ns = 0;
    int64_t us = late_ns / 1000;
    j->bins[us < (int64_t)SIM_JITTER_BINS ? us : (int64_t)SIM_JITTER_BINS - 1]++;
    j->count++;
    if (late_ns > j->max_ns) j->max_ns = late_ns;
    if (late_ns >= period_ns) j->overruns++;
}

uint32_t sim_jitter_quantile_us(const sim_jitter_t *j, float q)
{
    if (j->count == 0) return 0;
    /* Smallest bin edge with at least ceil(q * count) ticks at or below it. */
    uint64_t need = (uint64_t)((float)j->count * q);
    if ((float)need < (float)j->count * q) need++;
    if (need == 0) need = 1;
    /* Never above the largest start seen (as printed, whole us): the bin's upper edge is, for
     * the latest tick (p99 45 us against a 44.9 us maximum printed as 44). */
    uint32_t top = (uint32_t)(j->max_ns / 1000);
    uint64_t seen = 0;
    for (uint32_t k = 0; k < SIM_JITTER_BINS; k++) {
        seen += j->bins[k];
        if (seen >= need) return k + 1 < top ? k + 1 : top;
    }
    return SIM_JITTER_BINS < top ? SIM_JITTER_BINS : top;
}
