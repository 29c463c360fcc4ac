/*
 * Moving average of unsigned 16-bit samples over a fixed window.
 *
 * Keeps an exact integer running sum of the samples in the window
 * (uint32: 128 x 65535 fits), so the mean never drifts however many samples
 * pass: sum == the sum of the window's samples is an invariant of every
 * step, not an approximation. O(1) per sample, no heap.
 * Units: the samples' (mc_core feeds linearised ADC readings in 100 uV).
 */
#ifndef MOVING_AVG_H
#define MOVING_AVG_H

#include <stdbool.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define MOVING_AVG_MAX_WINDOW 128u

typedef struct {
    uint16_t buf[MOVING_AVG_MAX_WINDOW]; /* ring of the last `count` samples */
    uint32_t sum;                        /* exact sum of those samples */
    uint16_t window;                     /* 1..MOVING_AVG_MAX_WINDOW */
    uint16_t count;                      /* samples held, 0..window */
    uint16_t head;                       /* next slot to write */
} moving_avg_u16_t;

/* Sets the window (1..MOVING_AVG_MAX_WINDOW samples) and empties it.
 * Returns false (ma unchanged) for NULL or a window out of range. */
bool moving_avg_init_u16(moving_avg_u16_t *ma, uint16_t window);

/* Empties the window, keeping its length. */
void moving_avg_reset_u16(moving_avg_u16_t *ma);

/* Adds one sample (dropping the oldest once full) and returns the new mean,
 * in sample units. Inline: it runs five times per control tick. */
static inline float moving_avg_step_u16(moving_avg_u16_t *ma, uint16_t sample)
{
    if (ma->count == ma->window) {
        ma->sum -= ma->buf[ma->head]; /* exact: this sample was added before */
    } else {
        ma->count++;
    }
    ma->buf[ma->head] = sample;
    ma->sum += sample;
    ma->head = (uint16_t)(ma->head + 1u == ma->window ? 0u : ma->head + 1u);
    return (float)ma->sum / (float)ma->count;
}

/* Mean of the samples held (fewer than `window` while filling), in sample
 * units; 0 when empty. */
float moving_avg_mean_u16(const moving_avg_u16_t *ma);

/* True once `window` samples have been taken since init/reset. */
bool moving_avg_full_u16(const moving_avg_u16_t *ma);

#ifdef __cplusplus
}
#endif
#endif /* MOVING_AVG_H */
