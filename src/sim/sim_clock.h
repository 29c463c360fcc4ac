/*
 * Time for the sim program: CLOCK_MONOTONIC, absolute-deadline sleeps, and
 * tick-jitter statistics (how late each 100 Hz tick started, against its
 * ideal deadline) in a fixed histogram: bounded memory for any run length.
 */
#ifndef SIM_CLOCK_H
#define SIM_CLOCK_H

#include <stdint.h>

/** Histogram resolution 1 us up to 20 ms; later ticks count in the last bin. */
#define SIM_JITTER_BINS 20000u

typedef struct {
    uint32_t bins[SIM_JITTER_BINS]; /**< bins[k]: ticks started k..k+1 us late */
    uint64_t count;                 /**< ticks recorded */
    int64_t max_ns;                 /**< latest start seen, ns after its deadline */
    uint64_t overruns;              /**< ticks that started a whole period or more late */
} sim_jitter_t;

/** @return CLOCK_MONOTONIC now, ns */
int64_t sim_clock_now_ns(void);

/** Sleeps until the absolute CLOCK_MONOTONIC time deadline_ns (clock_nanosleep TIMER_ABSTIME). */
void sim_clock_sleep_until(int64_t deadline_ns);

/** Clears the statistics. */
void sim_jitter_init(sim_jitter_t *j);

/**
 * Records one tick start.
 * @param late_ns   start time minus deadline, ns (negative counts as 0)
 * @param period_ns the tick period, ns (for the overrun count)
 */
void sim_jitter_add(sim_jitter_t *j, int64_t late_ns, int64_t period_ns);

/**
 * @param q quantile 0..1 (0.5 median, 0.99 p99)
 * @return the upper edge of the bin holding that quantile, at most the largest start seen in
 *         whole us (max_ns / 1000, as the stats print it), us (0 if empty)
 */
uint32_t sim_jitter_quantile_us(const sim_jitter_t *j, float q);

#endif
