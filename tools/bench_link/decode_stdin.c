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

static link_decoder_t dec;
static link_frame_t frame;
static link_message_t msg;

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
    /* Streams are read a character at a time (no line buffer) so a line of any
     * length is one case: a fixed buffer split long lines into two outputs. */
    int c;
    do {
        int printed = 0, high = -1;
        link_decoder_init(&dec, &cfg);
        while ((c = getchar()) != EOF && c != '\n') {
            int v = hexval((char)c);
            if (v < 0) continue;
            if (high < 0) { high = v; continue; }
            link_reason_t r = link_decoder_feed(&dec, (uint8_t)(high * 16 + v), &frame);
            high = -1;
            if (r == LINK_PENDING) continue;
            if (r == LINK_OK) r = link_parse_message(&frame, max_force_n, &msg);
            printf("%s%s", printed++ ? "," : "", link_reason_name(r));
        }
        if (c == '\n') printf("%s\n", printed ? "" : "-");
    } while (c != EOF);
    return 0;
}
