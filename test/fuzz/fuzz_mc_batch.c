/*
 * libFuzzer target: force-batch submission to the motor-controller core
 * (tools/fuzz.sh, `make fuzz`), mc_core_submit_batch with arbitrary headers
 * and float bit patterns, below the link's own checks.
 * Byte 0 sets up the core: bits 0-2 ticks run first (0..7), bit 3 a valid
 * batch accepted first (so ids, start ticks and a waiting batch matter),
 * bit 4 a commanded safe-hold, bit 5 a latched fault (stuck sensor).
 * The rest is a sequence of submissions, each: u32 batch_id, u32 start tick
 * (added to the next tick when byte 0 bit 6 is set, else absolute), u16
 * n_points (any value), then n_points x 5 f32 set-points from the input
 * (padded with 0 N when the input runs out), passed in an array of exactly
 * min(n_points, 100) points so ASan catches any read beyond what the core
 * may look at. A tick runs between submissions.
 * Checks, on top of ASan/UBSan: a rejected batch changes nothing in the core
 * but its rejection counter (the whole mc_core_t compared byte for byte); an
 * accepted one had 1..100 points, only finite values with
 * |F| <= tension_max_n, an id above the last and a start tick inside
 * [next tick, next tick + max_lead_ticks]; outputs stay in range
 * (duty <= duty_max, direction -1/0/+1, no drive unless RUNNING/HOLDING).
 * Seeds (test/fuzz/corpus/mc_batch/): made once with Python's struct: a valid
 * full batch, a valid short one, one with a NaN, one too far ahead, a stale id
 * after a valid one.
 */
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "mc_core.h"

static mc_core_t core, before;

static void check(int ok)
{
    if (!ok) abort();
}

static uint32_t get_u32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

static void tick(const uint16_t adc[MC_NUM_MOTORS])
{
    mc_outputs_t out;
    mc_telemetry_t t;
    mc_core_tick(&core, adc, &out);
    check(mc_core_get_telemetry(&core, &t));
    for (unsigned m = 0; m < MC_NUM_MOTORS; m++) {
        check(out.duty[m] <= core.cfg.duty_max);
        check(out.direction[m] >= -1 && out.direction[m] <= 1);
        if (t.state != MC_STATE_RUNNING && t.state != MC_STATE_HOLDING) check(out.duty[m] == 0u);
        check(isfinite(t.target_force_n[m]) && fabsf(t.target_force_n[m]) <= core.cfg.tension_max_n);
        check(isfinite(t.line_speed_m_s[m]) && isfinite(t.paid_out_m[m])); /* else no telemetry frame */
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static const uint16_t mid[MC_NUM_MOTORS] = {2048, 2048, 2048, 2048, 2048};
    static const uint16_t rail[MC_NUM_MOTORS] = {0, 0, 0, 0, 0};
    static float first[MC_BATCH_POINTS][MC_NUM_MOTORS];
    if (size == 0u) return 0;
    const uint8_t setup = data[0];
    check(mc_core_init(&core, NULL) == MC_CONFIG_OK);
    for (unsigned i = 0; i < (setup & 7u); i++) tick(mid);
    if (setup & 8u) {
        for (unsigned p = 0; p < MC_BATCH_POINTS; p++)
            for (unsigned m = 0; m < MC_NUM_MOTORS; m++) first[p][m] = 800.0f + (float)p;
        check(mc_core_submit_batch(&core, 100u, mc_core_next_tick(&core) + 3u, MC_BATCH_POINTS,
                                   (const float(*)[MC_NUM_MOTORS])first) == MC_SUBMIT_OK);
    }
    if (setup & 16u) {
        mc_core_safe_hold(&core, true);
        tick(mid);
    }
    if (setup & 32u)
        for (unsigned i = 0; i <= core.cfg.stuck_ticks; i++) tick(rail);

    size_t at = 1;
    while (at + 10u <= size) {
        uint32_t id = get_u32(data + at), start = get_u32(data + at + 4);
        uint16_t n = (uint16_t)(data[at + 8] | (data[at + 9] << 8));
        at += 10u;
        if (setup & 64u) start += mc_core_next_tick(&core);
        size_t points = n < MC_BATCH_POINTS ? n : MC_BATCH_POINTS;
        /* exactly the points the core may read (at least one so the pointer is valid) */
        float(*forces)[MC_NUM_MOTORS] = malloc((points ? points : 1u) * sizeof *forces);
        check(forces != NULL);
        memset(forces, 0, (points ? points : 1u) * sizeof *forces);
        size_t want = points * MC_NUM_MOTORS * 4u, have = size - at < want ? size - at : want;
        memcpy(forces, data + at, have);
        at += have;

        uint32_t next = mc_core_next_tick(&core), last_id = core.last_batch_id;
        bool had_id = core.have_batch_id;
        memcpy(&before, &core, sizeof core);
        mc_submit_status_t s = mc_core_submit_batch(&core, id, start, n, (const float(*)[MC_NUM_MOTORS])forces);
        if (s != MC_SUBMIT_OK) {
            check(core.rejected_batches == before.rejected_batches + 1u);
            before.rejected_batches++;
            check(memcmp(&core, &before, sizeof core) == 0);
        } else {
            check(n >= 1u && n <= MC_BATCH_POINTS);
            for (size_t p = 0; p < points; p++)
                for (unsigned m = 0; m < MC_NUM_MOTORS; m++)
                    check(isfinite(forces[p][m]) && fabsf(forces[p][m]) <= core.cfg.tension_max_n);
            check(!had_id || (int32_t)(id - last_id) > 0);
            check(start - next <= core.cfg.max_lead_ticks);
            check(before.state != MC_STATE_FAULT);
        }
        free(forces);
        tick(mid);
    }
    return 0;
}
