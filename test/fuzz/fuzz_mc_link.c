/*
 * libFuzzer target: the motor controller's whole input surface, lib/mc_link
 * over lib/mc_core, on arbitrary byte streams (tools/fuzz.sh, `make fuzz`).
 * Byte 0: bit 0 = link key set (the test vectors' key and session, so tagged
 * seeds verify), bit 1 = bench mode (unsigned commands accepted). The rest is
 * fed in chunks with a control tick between chunks (byte values pick the
 * chunk length and the simulated ADC reading). Checks, on top of ASan/UBSan:
 * every byte the controller sends decodes, on a host-side decoder, into valid
 * frames only (never a torn or malformed answer); outputs stay in range
 * (duty <= duty_max, direction -1/0/+1, no drive outside RUNNING/HOLDING).
 * With no key and no bench mode nothing can authenticate, so nothing may change:
 * the core stays IDLE with no batch, and the answers to a chunk (one tick) are no
 * more bytes than the chunk plus the tick's one discovery PONG.
 * Seeds (test/fuzz/corpus/mc_link/): copies of the link_decode seeds that carry
 * commands, pings and resync cases (generated from test/vectors, see there).
 */
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>

#include "link.h"
#include "mc_core.h"
#include "mc_link.h"

static mc_core_t core;
static mc_link_t ml;
static link_decoder_t host;
static link_frame_t frame;
static size_t sent_bytes;

static void check(int ok)
{
    if (!ok) abort();
}

/* What the controller writes must be whole, valid frames (non-commands: no MAC needed). */
static void host_sink(void *ctx, const uint8_t *bytes, size_t len)
{
    (void)ctx;
    sent_bytes += len;
    check(len > 0 && bytes[len - 1] == 0u);
    for (size_t i = 0; i < len; i++) {
        link_reason_t r = link_decoder_feed(&host, bytes[i], &frame);
        check(i + 1 < len ? r == LINK_PENDING : r == LINK_OK);
    }
    check(!link_type_is_command(frame.type));
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static const uint8_t key[32] = {0x40, 0x41, 0x42, 0x43, 0x44, 0x45, 0x46, 0x47, 0x48, 0x49, 0x4a,
                                    0x4b, 0x4c, 0x4d, 0x4e, 0x4f, 0x50, 0x51, 0x52, 0x53, 0x54, 0x55,
                                    0x56, 0x57, 0x58, 0x59, 0x5a, 0x5b, 0x5c, 0x5d, 0x5e, 0x5f};
    if (size == 0) return 0;
    check(mc_core_init(&core, NULL) == MC_CONFIG_OK);
    check(mc_link_init(&ml, &core, (data[0] & 1u) ? key : NULL, (data[0] & 1u) ? sizeof key : 0u, 0x5EED0001u,
                       (data[0] & 2u) != 0u, host_sink, NULL) == LINK_OK);
    link_rx_config_t cfg = {NULL, 0u};
    link_decoder_init(&host, &cfg);
    size_t i = 1;
    while (i < size) {
        size_t chunk = 1u + (size_t)(data[i] % 64u) * 8u; /* 1..505 bytes between ticks */
        if (chunk > size - i) chunk = size - i;
        sent_bytes = 0;
        mc_link_feed(&ml, data + i, chunk);
        const bool nothing_authenticates = (data[0] & 3u) == 0u;
        if (nothing_authenticates) check(sent_bytes <= chunk + MC_LINK_UNTAGGED_PONGS_PER_TICK * 64u);
        uint16_t adc[MC_NUM_MOTORS];
        for (unsigned m = 0; m < MC_NUM_MOTORS; m++) adc[m] = (uint16_t)(2048u + 16u * (data[i] & 0x0Fu) * m);
        mc_outputs_t out;
        mc_core_tick(&core, adc, &out);
        mc_telemetry_t t;
        check(mc_core_get_telemetry(&core, &t));
        if (nothing_authenticates) check(t.state == MC_STATE_IDLE && ml.stats.frames_ok == 0u && t.batch_id == 0u);
        for (unsigned m = 0; m < MC_NUM_MOTORS; m++) {
            check(out.duty[m] <= core.cfg.duty_max);
            check(out.direction[m] >= -1 && out.direction[m] <= 1);
            if (t.state != MC_STATE_RUNNING && t.state != MC_STATE_HOLDING) check(out.duty[m] == 0u);
        }
        mc_link_send_telemetry(&ml, (uint64_t)i);
        i += chunk;
    }
    return 0;
}
