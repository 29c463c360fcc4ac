/*
 * Benchmark producer (run by hil/link_bench.py): encode + decode (the frame
 * arriving as one buffer, link_decoder_feed_buf) + parse of a tagged 100 x 5
 * force batch with lib/link, host build at -O2. Prints
 * `link.c_batch_roundtrip_us VALUE us` (median of 51 runs of 200 round trips),
 * then the same without a MAC (`link.c_batch_roundtrip_nomac_us`) to show
 * what the software SHA-256 costs, then lib/crc32's cost per byte over a
 * largest raw frame for each table choice (`link.crc32_slice4_ns_per_byte`,
 * the host build; `link.crc32_byte_ns_per_byte`; `link.crc32_nibble_ns_per_byte`,
 * the embedded default).
 */
#define _POSIX_C_SOURCE 199309L /* clock_gettime */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "crc32.h"
#include "link.h"

/* lib/crc32 twice more, with the byte and the nibble table, under other
 * names; the library's own host build (slicing-by-4) links as usual. */
#undef CRC32_TABLE
#define CRC32_TABLE CRC32_TABLE_BYTE
#define crc32_ieee crc32_ieee_byte
#define crc32_ieee_update crc32_ieee_update_byte
#include "crc32.c"
#undef crc32_ieee
#undef crc32_ieee_update
#undef CRC32_ROWS
#undef CRC32_TABLE
#define CRC32_TABLE CRC32_TABLE_NIBBLE
#define crc32_ieee crc32_ieee_nibble
#define crc32_ieee_update crc32_ieee_update_nibble
#include "crc32.c"
#undef crc32_ieee
#undef crc32_ieee_update

static link_force_batch_t batch, parsed;
static link_decoder_t dec;
static link_frame_t frame;
static uint8_t wire[LINK_MAX_ENCODED];

static double now_us(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec * 1e6 + (double)ts.tv_nsec / 1e3;
}

static int cmp(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* Median time of one tagged (auth != NULL) or untagged round trip, us. */
static double roundtrip_us(const link_auth_t *auth)
{
    enum { REPS = 200, RUNS = 51 };
    double per[RUNS];
    link_tx_t tx;
    link_rx_config_t cfg;
    link_tx_init(&tx, auth, 1u);
    cfg.auth = auth;
    cfg.allow_unauthenticated = auth == NULL;
    link_decoder_init(&dec, &cfg);
    for (int run = 0; run < RUNS; run++) {
        double t0 = now_us();
        for (int i = 0; i < REPS; i++) {
            batch.start_tick = (uint32_t)i;
            size_t n = link_encode_force_batch(&tx, &batch, 3000.0f, wire, sizeof wire);
            link_reason_t r = LINK_PENDING;
            size_t used = link_decoder_feed_buf(&dec, wire, n, &frame, &r);
            if (n == 0 || used != n || r != LINK_OK || link_parse_force_batch(&frame, 3000.0f, &parsed) != LINK_OK) {
                fprintf(stderr, "bench_link: round trip failed (n=%zu, %s)\n", n, link_reason_name(r));
                exit(1);
            }
        }
        per[run] = (now_us() - t0) / REPS;
    }
    qsort(per, RUNS, sizeof per[0], cmp);
    return per[RUNS / 2];
}

/* Median ns per byte of fn over one largest raw frame (LINK_MAX_RAW bytes). */
static double crc_ns_per_byte(uint32_t (*fn)(const uint8_t *, size_t), uint32_t *sink)
{
    enum { REPS = 200, RUNS = 51 };
    static uint8_t buf[LINK_MAX_RAW];
    double per[RUNS];
    for (size_t i = 0; i < sizeof buf; i++) buf[i] = (uint8_t)(i * 151u + 7u);
    for (int run = 0; run < RUNS; run++) {
        double t0 = now_us();
        for (int i = 0; i < REPS; i++) {
            buf[0] = (uint8_t)i;
            *sink ^= fn(buf, sizeof buf);
        }
        per[run] = (now_us() - t0) * 1e3 / REPS / (double)sizeof buf;
    }
    qsort(per, RUNS, sizeof per[0], cmp);
    return per[RUNS / 2];
}

int main(void)
{
    static const uint8_t key[32] = "bench key, not a real secret...";
    link_auth_t auth;
    link_auth_init(&auth, key, sizeof key, 1u);
    batch.batch_id = 1;
    batch.period_ms = LINK_BATCH_PERIOD_MS;
    batch.n_points = LINK_BATCH_MAX_POINTS;
    for (unsigned p = 0; p < LINK_BATCH_MAX_POINTS; p++)
        for (unsigned m = 0; m < LINK_MOTORS; m++) {
            /* non-integer newtons, as the planner produces them (integers would make
             * two of every four bytes zero and COBS blocks unrealistically short) */
            float frac = (float)((p * LINK_MOTORS + m) * 618u % 1000u) / 1000.0f;
            batch.force_n[p][m] = 500.0f + 2400.0f * frac + 0.1f * (float)m;
        }
    printf("link.c_batch_roundtrip_us %.2f us\n", roundtrip_us(&auth));
    printf("link.c_batch_roundtrip_nomac_us %.2f us\n", roundtrip_us(NULL));
    uint32_t sink = 0u, sink_byte = 0u, sink_nibble = 0u;
    printf("link.crc32_slice4_ns_per_byte %.3f ns\n", crc_ns_per_byte(crc32_ieee, &sink));
    printf("link.crc32_byte_ns_per_byte %.3f ns\n", crc_ns_per_byte(crc32_ieee_byte, &sink_byte));
    printf("link.crc32_nibble_ns_per_byte %.3f ns\n", crc_ns_per_byte(crc32_ieee_nibble, &sink_nibble));
    if (sink != sink_byte || sink != sink_nibble) return 1; /* the tables must agree */
    return memcmp(&parsed.force_n, &batch.force_n, sizeof batch.force_n) != 0;
}
