/* Link frames over classic CAN; see link_can.h and host_tools/link/can_map.py. */
#include "link_can.h"

#include <string.h>

/* Priority rank (id offset) of each message type 1..11, as in wallbot.dbc. */
static const uint8_t k_rank[LINK_CAN_TYPES + 1u] = {
    0xFFu, /* 0: none */
    1u,    /* FORCE_BATCH */
    2u,    /* ACK */
    8u,    /* TELEMETRY */
    9u,    /* IMU_SAMPLE */
    6u,    /* PING */
    7u,    /* PONG */
    4u,    /* CONFIG_GET */
    3u,    /* CONFIG_SET */
    5u,    /* CONFIG_VALUE */
    0u,    /* SAFE_HOLD */
    10u,   /* CLEAR_FAULTS */
};

static uint16_t id_base(uint8_t node)
{
    return node == LINK_CAN_NODE_HOST ? LINK_CAN_ID_HOST_BASE : LINK_CAN_ID_CONTROLLER_BASE;
}

uint16_t link_can_id(uint8_t node, uint8_t type)
{
    if (node > LINK_CAN_NODE_CONTROLLER || type < 1u || type > LINK_CAN_TYPES) return 0u;
    return (uint16_t)(id_base(node) + k_rank[type]);
}

bool link_can_decode_id(uint16_t id, uint8_t *node, uint8_t *type)
{
    for (uint8_t n = 0; n <= LINK_CAN_NODE_CONTROLLER; n++) {
        if (id < id_base(n) || id >= id_base(n) + LINK_CAN_TYPES) continue;
        for (uint8_t t = 1; t <= LINK_CAN_TYPES; t++) {
            if (id_base(n) + k_rank[t] == id) {
                *node = n;
                *type = t;
                return true;
            }
        }
    }
    return false;
}

/* ---- sending ---------------------------------------------------------- */
link_reason_t link_can_tx_init(link_can_tx_t *tx, uint8_t node)
{
    memset(tx, 0, sizeof *tx);
    tx->node = node;
    return node <= LINK_CAN_NODE_CONTROLLER ? LINK_OK : LINK_ERR_OUT_OF_RANGE;
}

link_reason_t link_can_tx_start(link_can_tx_t *tx, const uint8_t *wire, size_t len)
{
    while (len > 0u && wire[0] == 0u) { /* the stream's leading delimiter(s) */
        wire++;
        len--;
    }
    tx->len = 0u; /* abandon a previous frame */
    tx->pos = 0u;
    if (len == 0u) return LINK_ERR_BAD_LENGTH;
    if (len > LINK_MAX_ENCODED) return LINK_ERR_TOO_LONG;
    /* raw[1], the type, is wire[2] when the first COBS block holds two bytes or more */
    uint8_t type = (wire[0] >= 3u && len >= 3u) ? wire[2] : 0u;
    uint16_t id = link_can_id(tx->node, type);
    if (id == 0u) return LINK_ERR_UNKNOWN_TYPE;
    tx->wire = wire;
    tx->len = len;
    tx->id = id;
    tx->index = 0u;
    tx->cur_transfer = tx->transfer[type - 1u];
    tx->transfer[type - 1u] = (uint8_t)((tx->cur_transfer + 1u) & 0xFu);
    return LINK_OK;
}

bool link_can_tx_next(link_can_tx_t *tx, link_can_frame_t *out)
{
    if (tx->pos >= tx->len) return false;
    size_t n = tx->len - tx->pos < LINK_CAN_SEGMENT_BYTES ? tx->len - tx->pos : LINK_CAN_SEGMENT_BYTES;
    bool last = tx->pos + n == tx->len;
    uint16_t head = (uint16_t)((tx->index & 0x7FFu) | ((uint16_t)tx->cur_transfer << 11) | (last ? 0x8000u : 0u));
    out->id = tx->id;
    out->data[0] = (uint8_t)head;
    out->data[1] = (uint8_t)(head >> 8);
    memset(out->data + 2, 0, LINK_CAN_SEGMENT_BYTES);
    memcpy(out->data + 2, tx->wire + tx->pos, n);
    tx->pos += n;
    tx->index++;
    return true;
}

size_t link_can_tx_remaining(const link_can_tx_t *tx)
{
    return (tx->len - tx->pos + LINK_CAN_SEGMENT_BYTES - 1u) / LINK_CAN_SEGMENT_BYTES;
}

/* ---- receiving -------------------------------------------------------- */
link_reason_t link_can_rx_init(link_can_rx_t *rx, uint8_t node)
{
    memset(rx, 0, sizeof *rx);
    rx->node = node;
    return node <= LINK_CAN_NODE_CONTROLLER ? LINK_OK : LINK_ERR_OUT_OF_RANGE;
}

static void append(link_can_partial_t *p, const uint8_t *chunk)
{
    memcpy(p->data + p->len, chunk, LINK_CAN_SEGMENT_BYTES);
    p->len = (uint16_t)(p->len + LINK_CAN_SEGMENT_BYTES);
    p->next_index++;
}

link_reason_t link_can_rx_push(link_can_rx_t *rx, uint16_t id, const uint8_t *data, uint8_t dlc,
                               const uint8_t **wire, size_t *len)
{
    uint8_t node, type, d[LINK_CAN_DATA_BYTES];
    if (!link_can_decode_id(id, &node, &type) || node == rx->node) return LINK_PENDING;
    if (dlc != LINK_CAN_DATA_BYTES) return LINK_ERR_BAD_LENGTH; /* not a segment: changes nothing */
    memcpy(d, data, LINK_CAN_DATA_BYTES);
    uint16_t head = (uint16_t)(d[0] | (d[1] << 8));
    uint16_t idx = head & 0x7FFu;
    uint8_t transfer = (uint8_t)((head >> 11) & 0xFu), last = (uint8_t)(head >> 15);
    link_can_partial_t *p = &rx->part[k_rank[type]];
    if (idx != 0u && p->discard) return LINK_PENDING; /* the rest of a transfer already reported */
    p->discard = 0u;
    if (idx == 0u) {
        bool lost_tail = p->open;
        p->open = 1u;
        p->transfer = transfer;
        p->next_index = 0u;
        p->len = 0u;
        append(p, d + 2);
        if (lost_tail) { /* a new transfer; the open one lost its tail */
            if (last) p->open = 0u;
            return LINK_ERR_BAD_SEGMENT;
        }
    } else if (!p->open || idx != p->next_index || transfer != p->transfer) {
        p->open = 0u;
        p->discard = 1u;
        return LINK_ERR_BAD_SEGMENT;
    } else if (p->len + LINK_CAN_SEGMENT_BYTES > LINK_CAN_RX_CAP) {
        p->open = 0u;
        p->discard = 1u;
        return LINK_ERR_TOO_LONG; /* segments beyond the largest frame */
    } else {
        append(p, d + 2);
    }
    if (!last) return LINK_PENDING;
    p->open = 0u;
    const uint8_t *end = memchr(p->data, 0, p->len);
    if (end == NULL) return LINK_ERR_BAD_SEGMENT; /* last segment without the delimiter */
    *wire = p->data;
    *len = (size_t)(end - p->data) + 1u;
    return LINK_OK;
}
