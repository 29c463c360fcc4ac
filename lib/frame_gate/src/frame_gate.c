/* Frame gate: whole valid frames only (see frame_gate.h). */
#include "frame_gate.h"

#include <string.h>

void frame_gate_init(frame_gate_t *g, const link_rx_config_t *cfg)
{
    memset(g, 0, sizeof *g);
    link_decoder_init(&g->dec, cfg);
    g->len = 1u; /* buf[0] stays 0x00: the leading delimiter of every released frame */
}

size_t frame_gate_feed(frame_gate_t *g, uint8_t byte, link_reason_t *reason)
{
    link_reason_t r = link_decoder_feed(&g->dec, byte, &g->frame);
    g->stats.bytes_in++;
    if (reason != NULL) *reason = r;
    if (byte != 0u) {
        if (g->len < sizeof g->buf) g->buf[g->len++] = byte; /* a longer frame is dropped whole below */
        return 0;
    }
    /* Delimiter: release or drop what was buffered; empty frames (idle
       delimiters) are neither. A frame that filled buf has no room for its
       trailing delimiter; the decoder refuses those already (LINK_MAX_ENCODED
       is the wire size of LINK_MAX_RAW), the n < sizeof buf here keeps buf[n]
       in bounds without relying on that. */
    size_t n = g->len;
    g->len = 1u;
    if (r == LINK_PENDING) return 0;
    if (r == LINK_OK && n < sizeof g->buf) {
        g->buf[n] = 0u;
        g->stats.passed++;
        return n + 1u;
    }
    if (r == LINK_OK) r = LINK_ERR_TOO_LONG;
    g->stats.dropped++;
    if (r <= LINK_REASON_LAST) g->stats.by_reason[r]++;
    if (reason != NULL) *reason = r;
    return 0;
}

bool frame_gate_follow_pong(const frame_gate_t *down, link_auth_t *auth, frame_gate_t *up)
{
    link_pong_t p;
    bool new_session;
    if (link_parse_pong(&down->frame, &p) != LINK_OK) return false; /* it checks the type too */
    new_session = auth->session != p.session;
    if (new_session) {
        link_auth_set_session(auth, p.session);
        frame_gate_new_session(up);
    }
    link_replay_raise(&up->dec.replay, p.seq_top);
    return new_session;
}

void frame_gate_new_session(frame_gate_t *g) { link_replay_init(&g->dec.replay); }
