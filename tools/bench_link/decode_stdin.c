/*
 * C side of the differential test hil/tests/test_link_differential.py: decodes
 * byte streams with lib/link exactly as the Unity vector test does and prints
 * one line per input line: the comma-separated result of each frame (decoder
 * reason, or the payload parse reason of an accepted frame), "-" for none.
 *
 *   decode_stdin KEY_HEX SESSION MAX_FORCE_N ALLOW_UNAUTH < lines of HEX
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "link.h"

static char line[4 * LINK_MAX_ENCODED * 2 + 16];
static link_decoder_t dec;
static link_frame_t frame;

static link_reason_t parse(const link_frame_t *f, float max_force_n)
{
    static union {
        link_force_batch_t batch;
        link_ack_t ack;
        link_telemetry_t telemetry;
        link_imu_sample_t imu;
        link_ping_t ping;
        link_pong_t pong;
        link_config_get_t get;
        link_config_set_t set;
        link_safe_hold_t hold;
    } m;
    switch (f->type) {
    case LINK_MSG_FORCE_BATCH: return link_parse_force_batch(f, max_force_n, &m.batch);
    case LINK_MSG_ACK: return link_parse_ack(f, &m.ack);
    case LINK_MSG_TELEMETRY: return link_parse_telemetry(f, &m.telemetry);
    case LINK_MSG_IMU_SAMPLE: return link_parse_imu_sample(f, &m.imu);
    case LINK_MSG_PING: return link_parse_ping(f, &m.ping);
    case LINK_MSG_PONG: return link_parse_pong(f, &m.pong);
    case LINK_MSG_CONFIG_GET: return link_parse_config_get(f, &m.get);
    case LINK_MSG_CONFIG_SET: return link_parse_config_set(f, &m.set);
    case LINK_MSG_CONFIG_VALUE: return link_parse_config_value(f, &m.set);
    case LINK_MSG_SAFE_HOLD: return link_parse_safe_hold(f, &m.hold);
    default: return LINK_ERR_UNKNOWN_TYPE;
    }
}

static int hexval(char c)
{
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    return -1;
}

int main(int argc, char **argv)
{
    uint8_t key[LINK_KEY_MAX_BYTES];
    size_t key_len = 0;
    link_auth_t auth;
    if (argc != 5) {
        fprintf(stderr, "usage: decode_stdin KEY_HEX SESSION MAX_FORCE_N ALLOW_UNAUTH\n");
        return 2;
    }
    for (const char *h = argv[1]; h[0] && h[1] && key_len < sizeof key; h += 2)
        key[key_len++] = (uint8_t)(hexval(h[0]) * 16 + hexval(h[1]));
    if (link_auth_init(&auth, key, key_len, (uint32_t)strtoul(argv[2], NULL, 10)) != LINK_OK) return 2;
    float max_force_n = strtof(argv[3], NULL);
    link_rx_config_t cfg = {&auth, (uint8_t)atoi(argv[4])};
    while (fgets(line, sizeof line, stdin) != NULL) {
        int printed = 0;
        link_decoder_init(&dec, &cfg);
        for (const char *h = line; hexval(h[0]) >= 0 && hexval(h[1]) >= 0; h += 2) {
            link_reason_t r = link_decoder_feed(&dec, (uint8_t)(hexval(h[0]) * 16 + hexval(h[1])), &frame);
            if (r == LINK_PENDING) continue;
            if (r == LINK_OK) r = parse(&frame, max_force_n);
            printf("%s%s", printed++ ? "," : "", link_reason_name(r));
        }
        printf("%s\n", printed ? "" : "-");
    }
    return 0;
}
