/*
 * Force set-point buffer between the link (producer, main context) and the
 * 100 Hz control tick (consumer; mc_core.h's tick context).
 *
 * Three slots of up to FORCE_BUFFER_POINTS points x FORCE_BUFFER_MOTORS
 * forces: one the consumer reads (active), one published and waiting for its
 * start tick (pending), one the producer fills. The producer never writes a
 * slot that is active or published, and a batch becomes visible through ONE
 * aligned 32-bit store of `published` (slot index + sequence number) after a
 * memory barrier, so the consumer can never see half a batch.
 * Only the producer writes `published`; only the consumer writes `taken` and
 * `active`, so neither can lose the other's update, even on two cores.
 *
 * Consumer, once per tick t: if a published batch not yet taken has
 * start_tick <= t it becomes active (exactly at its start tick; a new batch
 * may replace the rest of the active one without a gap). The point index is
 * t - start_tick. Past the last point the last point is returned, marked
 * FORCE_BUFFER_UNDERRUN, and the underrun counter counts that tick. O(1).
 * Tick comparisons are wrap-safe (uint32 ticks, signed difference).
 * Concurrency model: the consumer runs to completion with respect to the
 * producer (it preempts the producer and is never preempted by it), as on the
 * ESP32 with loop()'s link and the highest-priority tick task pinned to one core.
 */
#ifndef FORCE_BUFFER_H
#define FORCE_BUFFER_H

#include <stdbool.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define FORCE_BUFFER_MOTORS 5u
#define FORCE_BUFFER_POINTS 100u
#define FORCE_BUFFER_SLOTS  3u
#define FORCE_BUFFER_NONE   0xFFu   /* no slot */
#define FORCE_BUFFER_NO_INDEX 0xFFFFu

typedef struct {
    uint32_t batch_id;
    uint32_t start_tick;     /* tick at which point 0 applies */
    uint16_t n_points;       /* 1..FORCE_BUFFER_POINTS */
    float force_n[FORCE_BUFFER_POINTS][FORCE_BUFFER_MOTORS]; /* N */
} force_buffer_batch_t;

typedef struct {
    force_buffer_batch_t slot[FORCE_BUFFER_SLOTS];
    volatile uint32_t published; /* producer: (seq << 2) | slot; 0 = nothing yet */
    volatile uint32_t taken;     /* consumer: last `published` value made active (or dropped) */
    volatile uint8_t active;     /* consumer: slot being read, FORCE_BUFFER_NONE if none */
    uint8_t filling;             /* producer: slot being written, FORCE_BUFFER_NONE if none */
    uint32_t seq;                /* producer: sequence of the last publish */
    volatile uint32_t underruns; /* consumer: ticks past the active batch's end */
} force_buffer_t;

typedef enum {
    FORCE_BUFFER_OK = 0,
    FORCE_BUFFER_ERR_BUSY,       /* a published batch is still waiting: try after it starts */
    FORCE_BUFFER_ERR_NOT_FILLING,/* write/publish without a successful begin */
    FORCE_BUFFER_ERR_ARG         /* index, point count or pointer out of range */
} force_buffer_status_t;

typedef enum {
    FORCE_BUFFER_EMPTY = 0,      /* no batch has started: no set-point */
    FORCE_BUFFER_POINT,          /* a fresh point of the active batch */
    FORCE_BUFFER_UNDERRUN        /* past the active batch's end: its last point, held */
} force_buffer_read_t;

typedef struct {
    uint32_t batch_id;           /* active batch; 0 if EMPTY */
    uint16_t index;              /* point index, FORCE_BUFFER_NO_INDEX if EMPTY */
    bool switched;               /* this read made a new batch active */
} force_buffer_position_t;

/* Empties the buffer (all slots free, counters zero). */
void force_buffer_init(force_buffer_t *fb);

/* ---- producer (main context) ---- */

/* Picks a free slot to fill. ERR_BUSY if a published batch has not been
 * taken yet and replace is false; with replace true a waiting batch may be
 * superseded (its slot is not touched, the new publish wins). */
force_buffer_status_t force_buffer_begin(force_buffer_t *fb, bool replace);

/* Writes point `index` (5 forces, N) of the slot being filled. */
force_buffer_status_t force_buffer_write_point(force_buffer_t *fb, uint16_t index, const float force_n[FORCE_BUFFER_MOTORS]);

/* Publishes the slot being filled: header, barrier, one atomic store. */
force_buffer_status_t force_buffer_publish(force_buffer_t *fb, uint32_t batch_id, uint32_t start_tick, uint16_t n_points);

/* Start tick of a published batch not yet taken; false if none. */
bool force_buffer_pending(const force_buffer_t *fb, uint32_t *start_tick);

/* ---- consumer (tick context) ---- */

/* Point for tick t into force_n (5 forces, N) and its position; see above. */
force_buffer_read_t force_buffer_read(force_buffer_t *fb, uint32_t tick, float force_n[FORCE_BUFFER_MOTORS], force_buffer_position_t *pos);

/* Forgets the active batch and any published one (safe-hold): the next
 * read is EMPTY until a batch published after this call starts. */
void force_buffer_drop(force_buffer_t *fb);

/* Ticks that held a batch's last point (past its end) since init; ticks
 * before the first batch do not count. */
uint32_t force_buffer_underruns(const force_buffer_t *fb);

#ifdef __cplusplus
}
#endif
#endif /* FORCE_BUFFER_H */
