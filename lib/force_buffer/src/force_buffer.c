/* Triple-slot force set-point buffer; see force_buffer.h. */
#include "force_buffer.h"

#include <stddef.h>
#include <string.h>

/* Orders every memory access before it against every one after it, for the
 * compiler and the CPU (dmb on ARM, memw on Xtensa, mfence on x86). */
#define FORCE_BUFFER_BARRIER() __sync_synchronize()

#define PUB_SLOT(p) ((uint8_t)((p) & 3u))

void force_buffer_init(force_buffer_t *fb)
{
    memset(fb, 0, sizeof *fb); /* slots (points included), counters, padding */
    fb->active = FORCE_BUFFER_NONE;
    fb->filling = FORCE_BUFFER_NONE;
}

force_buffer_status_t force_buffer_begin(force_buffer_t *fb, bool replace)
{
    uint32_t pub = fb->published;
    uint8_t active = fb->active;
    uint8_t pub_slot = PUB_SLOT(pub); /* 0 while nothing is published: avoiding slot 0 then costs nothing */
    uint8_t s;
    /* published == taken also while nothing is published (both 0 from init): not busy */
    if (pub != fb->taken && !replace) return FORCE_BUFFER_ERR_BUSY;
    /* A slot neither read by the consumer nor published: with three slots
     * there is always one. */
    for (s = 0; s < FORCE_BUFFER_SLOTS; s++)
        if (s != active && s != pub_slot) break;
    fb->filling = s;
    return FORCE_BUFFER_OK;
}

force_buffer_status_t force_buffer_write_point(force_buffer_t *fb, uint16_t index, const float force_n[FORCE_BUFFER_MOTORS])
{
    float *dst;
    uint32_t m;
    if (fb->filling == FORCE_BUFFER_NONE) return FORCE_BUFFER_ERR_NOT_FILLING;
    if (index >= FORCE_BUFFER_POINTS || force_n == NULL) return FORCE_BUFFER_ERR_ARG;
    dst = fb->slot[fb->filling].force_n[index];
    for (m = 0; m < FORCE_BUFFER_MOTORS; m++) dst[m] = force_n[m];
    return FORCE_BUFFER_OK;
}

force_buffer_status_t force_buffer_publish(force_buffer_t *fb, uint32_t batch_id, uint32_t start_tick, uint16_t n_points)
{
    force_buffer_batch_t *b;
    if (fb->filling == FORCE_BUFFER_NONE) return FORCE_BUFFER_ERR_NOT_FILLING;
    if (n_points == 0u || n_points > FORCE_BUFFER_POINTS) return FORCE_BUFFER_ERR_ARG;
    b = &fb->slot[fb->filling];
    b->batch_id = batch_id;
    b->start_tick = start_tick;
    b->n_points = n_points;
    /* seq in the upper 30 bits; it skips 0 on wrap so `published` never reads "nothing". */
    fb->seq = (fb->seq + 1u) & 0x3FFFFFFFu;
    if (fb->seq == 0u) fb->seq = 1u;
    FORCE_BUFFER_BARRIER(); /* the whole batch is in memory before it is named */
    fb->published = (fb->seq << 2) | fb->filling;
    fb->filling = FORCE_BUFFER_NONE;
    return FORCE_BUFFER_OK;
}

bool force_buffer_pending(const force_buffer_t *fb, uint32_t *start_tick)
{
    uint32_t pub = fb->published;
    if (pub == fb->taken) return false; /* taken, dropped, or nothing published (both 0) */
    if (start_tick != NULL) *start_tick = fb->slot[PUB_SLOT(pub)].start_tick;
    return true;
}

force_buffer_read_t force_buffer_read(force_buffer_t *fb, uint32_t tick, float force_n[FORCE_BUFFER_MOTORS], force_buffer_position_t *pos)
{
    uint32_t pub = fb->published;
    const force_buffer_batch_t *b;
    uint32_t index, m;
    bool fresh;
    pos->switched = false;
    FORCE_BUFFER_BARRIER(); /* read `published` before the slot it names */
    if (pub != fb->taken && /* a publish not yet taken (0 == 0 before the first) */
        (int32_t)(tick - fb->slot[PUB_SLOT(pub)].start_tick) >= 0) {
        fb->active = PUB_SLOT(pub);
        fb->taken = pub;
        pos->switched = true;
    }
    if (fb->active == FORCE_BUFFER_NONE) {
        pos->batch_id = 0u;
        pos->index = FORCE_BUFFER_NO_INDEX;
        return FORCE_BUFFER_EMPTY;
    }
    b = &fb->slot[fb->active];
    index = tick - b->start_tick;
    fresh = index < b->n_points;
    if (!fresh) {
        index = b->n_points - 1u;
        fb->underruns++;
    }
    for (m = 0; m < FORCE_BUFFER_MOTORS; m++) force_n[m] = b->force_n[index][m];
    pos->batch_id = b->batch_id;
    pos->index = (uint16_t)index;
    return fresh ? FORCE_BUFFER_POINT : FORCE_BUFFER_UNDERRUN;
}

void force_buffer_drop(force_buffer_t *fb)
{
    fb->taken = fb->published;
    fb->active = FORCE_BUFFER_NONE;
}

uint32_t force_buffer_underruns(const force_buffer_t *fb)
{
    return fb->underruns;
}
