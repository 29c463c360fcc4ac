/*
 * Cost benchmark of the motor-controller core (not a test): run under
 * valgrind --tool=callgrind --collect-atstart=no by tools/bench_firmware.sh.
 * Collection is switched on only around the measured calls, so the
 * instruction count divided by `count` is the cost of one call:
 *   bench_core tick COUNT     one 5-motor mc_core_tick in steady RUNNING
 *                             (batches re-submitted outside the window)
 *   bench_core payout COUNT   the same with every motor paying out (-1000 N:
 *                             the speed loop's ticks)
 *   bench_core publish COUNT  one mc_core_submit_batch of 100 x 5 points
 *                             (validation, copy, atomic publish)
 * The plant is a first-order current model so the inputs are realistic.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <valgrind/callgrind.h>

#include "mc_core.h"

static mc_core_t mc;
static float batch[MC_BATCH_POINTS][MC_NUM_MOTORS];
static float plant_a[MC_NUM_MOTORS];

static void plant_raw(uint16_t raw[MC_NUM_MOTORS])
{
    unsigned m;
    for (m = 0; m < MC_NUM_MOTORS; m++) raw[m] = (uint16_t)((1.65f + 0.040f * plant_a[m]) / 3.3f * 4095.0f);
}

static void plant_step(const mc_outputs_t *o)
{
    unsigned m;
    for (m = 0; m < MC_NUM_MOTORS; m++)
        plant_a[m] += ((float)o->direction[m] * (float)o->duty[m] * 0.2606f - plant_a[m]) * 0.18f;
}

int main(int argc, char **argv)
{
    uint32_t id = 1, i, count;
    unsigned p, m;
    int publish, payout;
    if (argc != 3 || (strcmp(argv[1], "tick") != 0 && strcmp(argv[1], "publish") != 0 &&
                      strcmp(argv[1], "payout") != 0)) {
        fprintf(stderr, "usage: %s tick|payout|publish COUNT\n", argv[0]);
        return 2;
    }
    publish = strcmp(argv[1], "publish") == 0;
    payout = strcmp(argv[1], "payout") == 0;
    count = (uint32_t)strtoul(argv[2], NULL, 10);
    if (mc_core_init(&mc, NULL) != MC_CONFIG_OK) return 1;
    for (p = 0; p < MC_BATCH_POINTS; p++)
        for (m = 0; m < MC_NUM_MOTORS; m++)
            batch[p][m] = payout ? -1000.0f - 5.0f * (float)p : 600.0f + 10.0f * (float)p + 100.0f * (float)m;
    for (i = 0; i < count + 300u; i++) {
        uint16_t raw[MC_NUM_MOTORS];
        mc_outputs_t out;
        bool measure = i >= 300u; /* after the filters and PIs settled */
        if (mc_core_next_tick(&mc) % MC_BATCH_POINTS == 0u || (publish && measure)) {
            /* publish mode: one submission per tick, taking effect at that tick */
            uint32_t start = mc_core_next_tick(&mc);
            mc_submit_status_t st;
            if (publish && measure) CALLGRIND_TOGGLE_COLLECT;
            st = mc_core_submit_batch(&mc, id++, start, MC_BATCH_POINTS, (const float (*)[MC_NUM_MOTORS])batch);
            if (publish && measure) CALLGRIND_TOGGLE_COLLECT;
            if (st != MC_SUBMIT_OK) {
                fprintf(stderr, "bench_core: submit rejected (%d) at tick %u\n", (int)st, (unsigned)i);
                return 1;
            }
        }
        plant_raw(raw);
        if (!publish && measure) CALLGRIND_TOGGLE_COLLECT;
        mc_core_tick(&mc, raw, &out);
        if (!publish && measure) CALLGRIND_TOGGLE_COLLECT;
        plant_step(&out);
        if (mc.state != MC_STATE_RUNNING) {
            fprintf(stderr, "bench_core: not running (state %u) at tick %u\n", (unsigned)mc.state, (unsigned)i);
            return 1;
        }
    }
    return 0;
}
