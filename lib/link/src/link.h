/*
 * Wallbot link protocol: framing, messages, validation, authentication.
 *
 * The one binary protocol between the host (planner, HIL harness) and the
 * controllers. Byte-identical twin of host_tools/link (Python); both are checked
 * against test/vectors/link_vectors.txt. Specification: docs/link-protocol.md.
 *
 * Raw frame (little-endian), before COBS:
 *   off 0  u8   version (LINK_VERSION)
 *   off 1  u8   message type (link_type_t)
 *   off 2  u8   flags (LINK_FLAG_*)
 *   off 3  u32  sequence number (per sender and session, rising; rules: link_replay_t)
 *   off 7  u16  payload length n (bytes)
 *   off 9  n    payload
 *          16   HMAC-SHA-256 tag truncated to 16 bytes (only if LINK_FLAG_MAC)
 *          u32  CRC-32 (lib/crc32: IEEE 802.3, as zlib.crc32) over all bytes before it
 * On the wire: 0x00, COBS of the raw frame, 0x00. The leading delimiter ends
 * any garbage before the frame (resync); decoders skip empty frames.
 *
 * No heap; every buffer is bounded by the LINK_MAX_* constants; all state lives
 * in caller-owned structs. Nothing here blocks: the decoder takes one byte per
 * call and does at most one frame's validation (CRC, HMAC) on the delimiter.
 */
#ifndef LINK_H
#define LINK_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* ---- sizes (bytes) ------------------------------------------------------ */
#define LINK_VERSION            2u   /* 2: PONG carries seq_top; ordered commands, bounded jump */
#define LINK_MOTORS             5u
#define LINK_BATCH_MAX_POINTS   100u
#define LINK_BATCH_PERIOD_MS    10u
#define LINK_HEADER_BYTES       9u
#define LINK_TAG_BYTES          16u
#define LINK_CRC_BYTES          4u
#define LINK_KEY_MAX_BYTES      64u   /* one SHA-256 block; longer keys are not accepted */
#define LINK_KEY_MIN_BYTES      16u   /* 128 bits: a shorter key is refused (guessable over the link) */
/* Largest step of an authenticated sequence number above the highest one accepted (or
 * above 0 in an empty window): one frame cannot use up the u32 space (LINK_ERR_SEQUENCE_JUMP). */
#define LINK_SEQ_MAX_JUMP       65536u
#define LINK_BATCH_HEADER_BYTES 12u   /* batch id, start tick, period, n_points */
/* Largest payload: a full force batch, 12 + 100 x 5 x 4 = 2012 bytes. */
#define LINK_MAX_PAYLOAD (LINK_BATCH_HEADER_BYTES + LINK_BATCH_MAX_POINTS * LINK_MOTORS * 4u)
/* Largest raw frame: 9 + 2012 + 16 + 4 = 2041 bytes. */
#define LINK_MAX_RAW (LINK_HEADER_BYTES + LINK_MAX_PAYLOAD + LINK_TAG_BYTES + LINK_CRC_BYTES)
/* Largest frame on the wire: COBS adds one byte per started 254, plus the leading
 * and trailing 0x00 delimiters (2052). */
#define LINK_MAX_ENCODED (LINK_MAX_RAW + LINK_MAX_RAW / 254u + 1u + 2u)

/* ---- flags -------------------------------------------------------------- */
#define LINK_FLAG_MAC      0x01u  /* a 16-byte tag follows the payload */
#define LINK_FLAGS_KNOWN   0x01u  /* any other bit set: LINK_ERR_BAD_FLAGS */

/* ---- message types ------------------------------------------------------- */
typedef enum {
    LINK_MSG_FORCE_BATCH  = 0x01, /* host -> controller, command */
    LINK_MSG_ACK          = 0x02, /* controller -> host */
    LINK_MSG_TELEMETRY    = 0x03, /* controller -> host */
    LINK_MSG_IMU_SAMPLE   = 0x04, /* IMU node -> host */
    LINK_MSG_PING         = 0x05, /* host -> device */
    LINK_MSG_PONG         = 0x06, /* device -> host */
    LINK_MSG_CONFIG_GET   = 0x07, /* host -> controller, command */
    LINK_MSG_CONFIG_SET   = 0x08, /* host -> controller, command */
    LINK_MSG_CONFIG_VALUE = 0x09, /* controller -> host, answer to GET and SET */
    LINK_MSG_SAFE_HOLD    = 0x0A, /* host -> controller, command */
    LINK_MSG_CLEAR_FAULTS = 0x0B  /* host -> controller, command; no payload */
} link_type_t;

/* ---- reason codes: one enum for both languages (host_tools/link.Reason) ---------- */
typedef enum {
    LINK_OK                   = 0,  /* frame or message accepted */
    LINK_ERR_BAD_CRC          = 1,  /* CRC-32 mismatch */
    LINK_ERR_BAD_COBS         = 2,  /* a COBS block runs past the delimiter */
    LINK_ERR_TOO_LONG         = 3,  /* more than LINK_MAX_RAW bytes before a delimiter */
    LINK_ERR_BAD_VERSION      = 4,  /* version byte is not LINK_VERSION */
    LINK_ERR_UNKNOWN_TYPE     = 5,  /* message type not in link_type_t */
    LINK_ERR_BAD_LENGTH       = 6,  /* frame shorter than a header, length field or payload size wrong */
    LINK_ERR_STALE_SEQUENCE   = 7,  /* duplicate, replayed or too old sequence number */
    LINK_ERR_BAD_MAC          = 8,  /* tag does not verify (or no key to verify it) */
    LINK_ERR_MAC_REQUIRED     = 9,  /* command frame without a tag on an authenticated link */
    LINK_ERR_NON_FINITE       = 10, /* NaN or infinity in a float field */
    LINK_ERR_OUT_OF_RANGE     = 11, /* a field outside its documented range */
    LINK_ERR_BAD_PERIOD       = 12, /* force batch period is not LINK_BATCH_PERIOD_MS */
    LINK_ERR_START_TICK_PAST  = 13, /* force batch would start before the current tick (firmware) */
    LINK_ERR_BUFFER_BUSY      = 14, /* force buffer cannot take a batch now (firmware) */
    LINK_ERR_UNKNOWN_PARAM    = 15, /* configuration parameter id not in link_param_t */
    LINK_ERR_BAD_FLAGS        = 16, /* reserved flag bit set */
    LINK_ERR_SAFE_HOLD_ACTIVE = 17, /* batch refused while in safe-hold (firmware) */
    LINK_ERR_BAD_SEGMENT      = 18, /* CAN segment lost, repeated or out of order (transport) */
    LINK_ERR_FAULT_LATCHED    = 19, /* batch refused while a fault is latched (firmware) */
    LINK_ERR_STALE_BATCH_ID   = 20, /* batch id not above the last accepted one (firmware) */
    LINK_ERR_START_TICK_FAR   = 21, /* batch would start too far ahead of the current tick (firmware) */
    LINK_ERR_FAULT_PERSISTS   = 22, /* CLEAR_FAULTS refused: a latched fault's cause is still present (firmware) */
    LINK_ERR_SEQUENCE_JUMP    = 23, /* sequence more than LINK_SEQ_MAX_JUMP above the highest accepted */
    LINK_PENDING              = 255 /* decoder only: no complete frame yet; never on the wire */
} link_reason_t;
/* Reason codes on the wire are 0..LINK_REASON_LAST (arrays per reason: LINK_REASON_LAST + 1). */
#define LINK_REASON_LAST LINK_ERR_SEQUENCE_JUMP

/* ---- configuration parameters (CONFIG_GET / CONFIG_SET) ------------------ */
/* link_param_t, LINK_PARAM_FIRST/LAST/COUNT, LINK_PARAM_RESERVED_MASK: generated from
 * lib/link/params.toml (tools/gen_link_params.py), as is link_param_range's table. */
#include "link_params.h"

/* ---- telemetry state and fault bits ---------------------------------------- */
typedef enum {
    LINK_STATE_IDLE      = 0, /* no batch yet, no drive */
    LINK_STATE_RUNNING   = 1, /* following a batch */
    LINK_STATE_HOLDING   = 2, /* underrun: holding the last set-points briefly */
    LINK_STATE_SAFE_HOLD = 3, /* no drive, brakes hold the wires */
    LINK_STATE_FAULT     = 4  /* a fault latched; no drive */
} link_state_t;
#define LINK_STATE_LAST 4u

/* fault_flags: bit (base + motor index 0..4) per motor, then global bits */
#define LINK_FAULT_OVERCURRENT_BASE  0u   /* bits 0..4 */
#define LINK_FAULT_STUCK_SENSOR_BASE 5u   /* bits 5..9: sensor reads a rail */
#define LINK_FAULT_SLACK_WIRE_BASE   10u  /* bits 10..14: no load while pulling */
#define LINK_FAULT_LINK_LOSS         (1ul << 15)
#define LINK_FAULT_UNDERRUN          (1ul << 16)
#define LINK_FAULT_COMMANDED_HOLD    (1ul << 17) /* SAFE_HOLD received */

/* telemetry link_flags */
#define LINK_TELEM_UNAUTH_ALLOWED 0x01u /* this controller accepts unauthenticated commands */

/* IMU sample kinds and flags */
#define LINK_IMU_KIND_WIRE_DIRECTION 0u /* v = unit vector along the wire, frame axes */
#define LINK_IMU_KIND_TILT           1u /* v = tilt (rad), rotation (rad), 0 */
#define LINK_IMU_MAGNITUDE_OK        0x01u /* |g| within the node's tolerance */

/* ---- messages (decoded payloads; units in field names) --------------------- */
typedef struct {
    uint32_t batch_id;      /* chosen by the host, echoed in ACK and telemetry */
    uint32_t start_tick;    /* controller tick (10 ms, from power-up) at which point 0 applies */
    uint16_t period_ms;     /* must be LINK_BATCH_PERIOD_MS */
    uint16_t n_points;      /* 1..LINK_BATCH_MAX_POINTS */
    float force_n[LINK_BATCH_MAX_POINTS][LINK_MOTORS]; /* set-points, N; < 0 pays out (docs/force-setpoints.md) */
} link_force_batch_t;

typedef struct {
    uint8_t acked_type;     /* link_type_t of the frame answered (0 if its header was unreadable) */
    uint8_t reason;         /* link_reason_t; LINK_OK = accepted */
    uint32_t acked_seq;     /* its sequence number */
    uint32_t batch_id;      /* its batch id for FORCE_BATCH, else 0 */
} link_ack_t;

typedef struct {
    uint32_t tick;                       /* controller tick (10 ms) */
    uint64_t timestamp_us;               /* device clock, us since power-up */
    float current_a[LINK_MOTORS];        /* filtered measured current, A (signed) */
    uint8_t duty[LINK_MOTORS];           /* 0..254 */
    int8_t direction[LINK_MOTORS];       /* +1 reel in, -1 pay out, 0 no drive */
    float target_force_n[LINK_MOTORS];   /* set-point in force, N */
    uint32_t batch_id;                   /* active batch */
    uint16_t batch_index;                /* point index in it, 0..99; 0xFFFF none */
    uint32_t underruns;                  /* ticks with no set-point, since power-up */
    uint8_t state;                       /* link_state_t */
    uint32_t fault_flags;                /* LINK_FAULT_* */
    uint8_t link_flags;                  /* LINK_TELEM_* */
    float line_speed_m_s[LINK_MOTORS];   /* estimated wire speed at the drum, m/s: + reel in, - pay out */
    float paid_out_m[LINK_MOTORS];       /* wire paid out since the controller's start, m (+ longer) */
} link_telemetry_t;

typedef struct {
    uint8_t node_id;        /* IMU node, 0..254 */
    uint32_t sample_seq;    /* the node's sample counter */
    uint64_t timestamp_us;  /* node clock, us */
    uint8_t kind;           /* LINK_IMU_KIND_* */
    float v[3];             /* unit vector (kind 0, |v| = 1 +- 0.01) or tilt, rotation in rad (kind 1, [-pi, pi]) */
    float magnitude_g;      /* measured |acceleration| / g: [0, 16] */
    uint8_t flags;          /* LINK_IMU_* */
} link_imu_sample_t;

typedef struct {
    uint64_t host_time_us;  /* host clock when sent, us */
} link_ping_t;

typedef struct {
    uint64_t host_time_us;    /* echoed from the PING */
    uint64_t device_time_us;  /* device clock when answered, us */
    uint32_t device_tick;     /* controller tick when answered */
    uint32_t session;         /* the device's session id (mixed into every MAC) */
    uint32_t seq_top;         /* highest sequence number accepted from the host this session, 0 if none:
                                 a new host numbers its frames from seq_top + 1 */
} link_pong_t;

typedef struct {
    uint16_t param_id;      /* link_param_t */
} link_config_get_t;

typedef struct {
    uint16_t param_id;      /* link_param_t */
    float value;            /* in the parameter's unit, inside its range */
} link_config_set_t;         /* also the payload of CONFIG_VALUE */

typedef struct {
    uint8_t hold;           /* 1 enter safe-hold, 0 leave it (batches accepted again) */
    uint8_t cause;          /* free code for the log: 0 operator, 1 planner, 2 harness */
} link_safe_hold_t;

/* ---- authentication ------------------------------------------------------ */
/*
 * Pre-shared key and session for HMAC-SHA-256 (mbedTLS SHA-256 primitive).
 * tag = HMAC(key, session as u32 LE || raw frame bytes before the tag)[0:16].
 * The session id is drawn by the controller at boot and announced in PONG,
 * so frames recorded before a reboot do not verify after it.
 * Keep keys out of the repository: they are provisioned at flash time.
 */
typedef struct {
    uint8_t key_block[64];    /* key, zero-padded to one SHA-256 block */
    uint32_t session;
    uint8_t has_key;          /* 0 until link_auth_init succeeded */
} link_auth_t;

/* Sets the key (LINK_KEY_MIN_BYTES..LINK_KEY_MAX_BYTES bytes) and session. Returns LINK_OK,
 * or LINK_ERR_OUT_OF_RANGE for a NULL, too short or too long key (then has_key = 0). */
link_reason_t link_auth_init(link_auth_t *auth, const uint8_t *key, size_t key_len, uint32_t session);

/* Changes the session id (e.g. after the controller announced a new one). */
void link_auth_set_session(link_auth_t *auth, uint32_t session);

/* ---- replay window and ordering ------------------------------------------ */
/* Sequence rules for authenticated frames (docs/link-protocol.md, "Sequence rules"):
 * - every frame: accepted once, at most 32 behind the highest accepted (a 32-frame
 *   bitmap), and at most LINK_SEQ_MAX_JUMP above it (above 0 while the window is empty);
 * - ordered frames (link_type_is_ordered: the commands that change state) in addition
 *   strictly above the last ordered frame accepted, so none can be delivered late. */
typedef struct {
    uint32_t top;      /* highest accepted sequence */
    uint32_t seen;     /* bit i: top - 1 - i was accepted */
    uint32_t cmd_top;  /* highest accepted sequence of an ordered frame */
    uint8_t started;   /* 0 until the first frame */
    uint8_t cmd_started; /* 0 until the first ordered frame */
} link_replay_t;

/* Empties the window (new session). */
void link_replay_init(link_replay_t *w);
/* LINK_OK if a frame of this type and seq would be accepted, else LINK_ERR_STALE_SEQUENCE
 * (seen, too old, or an ordered type not above cmd_top) or LINK_ERR_SEQUENCE_JUMP; no change. */
link_reason_t link_replay_check(const link_replay_t *w, uint8_t type, uint32_t seq);
/* Records seq as accepted (call only after link_replay_check said LINK_OK). */
void link_replay_accept(link_replay_t *w, uint8_t type, uint32_t seq);
/* Treats every sequence up to and including top as seen (e.g. a bridge learning the
 * controller's seq_top from a PONG); never lowers the window. */
void link_replay_raise(link_replay_t *w, uint32_t top);
/* The seq_top a PONG reports: the highest sequence accepted, 0 while empty. */
uint32_t link_replay_top(const link_replay_t *w);

/* ---- receiving ------------------------------------------------------- */
typedef struct {
    const link_auth_t *auth;      /* NULL: no key (tagged frames fail with BAD_MAC) */
    uint8_t allow_unauthenticated;/* BENCH ONLY: accept command frames without a tag.
                                     Reported in telemetry (LINK_TELEM_UNAUTH_ALLOWED). */
} link_rx_config_t;

/* A validated frame. On a rejection after the CRC passed, type and seq hold
 * the header values (so the answer can name them) and len is 0. */
typedef struct {
    uint8_t type;
    uint8_t flags;
    uint8_t authenticated;  /* 1: tag verified, or taken under allow_unauthenticated (bench);
                               only such frames advance the window or may change anything */
    uint32_t seq;
    uint16_t len;
    uint8_t payload[LINK_MAX_PAYLOAD];
} link_frame_t;

typedef struct {
    link_rx_config_t cfg;
    link_replay_t replay;
    uint16_t raw_len;       /* bytes decoded so far in this frame */
    uint8_t code;           /* current COBS code byte */
    uint8_t remaining;      /* data bytes left in the current COBS block */
    uint8_t overflow;       /* frame exceeded LINK_MAX_RAW: discard to the delimiter */
    uint8_t raw[LINK_MAX_RAW];
} link_decoder_t;

/* Prepares a decoder; cfg is copied (auth is kept by pointer and must outlive it). */
void link_decoder_init(link_decoder_t *d, const link_rx_config_t *cfg);

/*
 * Feeds one received byte. Returns LINK_PENDING until a 0x00 delimiter ends a
 * non-empty frame; then LINK_OK with the frame in *out, or the reason it was
 * rejected. Checks, in order: size, COBS, CRC, version, flags, length, type,
 * MAC (required for command types unless allow_unauthenticated), sequence
 * (link_replay_t's rules). The replay window advances only for frames that are
 * authenticated or come over a link configured unauthenticated. Payload contents are checked by
 * link_parse_*. Any garbage is dropped at the next delimiter (resync).
 */
link_reason_t link_decoder_feed(link_decoder_t *d, uint8_t byte, link_frame_t *out);

/*
 * Feeds up to n received bytes (e.g. a UART DMA chunk): exactly the same
 * results as link_decoder_feed byte by byte, but copies COBS data runs in
 * bulk. Stops after the byte that completes a frame: returns the number of
 * bytes consumed and stores LINK_PENDING (all consumed, no frame) or the
 * frame's result in *result; call again with the rest.
 */
size_t link_decoder_feed_buf(link_decoder_t *d, const uint8_t *data, size_t n, link_frame_t *out,
                             link_reason_t *result);

/* 1 for the types that command the controller (need a MAC), else 0. */
int link_type_is_command(uint8_t type);
/* 1 for the commands that change state (FORCE_BATCH, CONFIG_SET, SAFE_HOLD, CLEAR_FAULTS): accepted
 * only in strictly increasing sequence order; else 0. */
int link_type_is_ordered(uint8_t type);

/* ---- payload parsing (validates every field) ------------------------------ */
/* Force batch: exact length for n_points, period, 1..100 points, every force
 * finite and |F| <= max_force_n. Returns LINK_OK or the reason; *out is
 * written only on LINK_OK. */
link_reason_t link_parse_force_batch(const link_frame_t *f, float max_force_n, link_force_batch_t *out);
link_reason_t link_parse_ack(const link_frame_t *f, link_ack_t *out);
link_reason_t link_parse_telemetry(const link_frame_t *f, link_telemetry_t *out);
link_reason_t link_parse_imu_sample(const link_frame_t *f, link_imu_sample_t *out);
link_reason_t link_parse_ping(const link_frame_t *f, link_ping_t *out);
link_reason_t link_parse_pong(const link_frame_t *f, link_pong_t *out);
link_reason_t link_parse_config_get(const link_frame_t *f, link_config_get_t *out);
/* CONFIG_SET and CONFIG_VALUE: known id, finite value inside the parameter's range. */
link_reason_t link_parse_config_set(const link_frame_t *f, link_config_set_t *out);
link_reason_t link_parse_config_value(const link_frame_t *f, link_config_set_t *out);
link_reason_t link_parse_safe_hold(const link_frame_t *f, link_safe_hold_t *out);
/* CLEAR_FAULTS carries no payload: LINK_OK for an empty one, else the reason. */
link_reason_t link_parse_clear_faults(const link_frame_t *f);

/* Any decoded payload; which member holds it is the frame's type. */
typedef union {
    link_force_batch_t force_batch;
    link_ack_t ack;
    link_telemetry_t telemetry;
    link_imu_sample_t imu_sample;
    link_ping_t ping;
    link_pong_t pong;
    link_config_get_t config_get;
    link_config_set_t config_set;   /* CONFIG_SET and CONFIG_VALUE */
    link_safe_hold_t safe_hold;
} link_message_t;

/* Parses f's payload with the link_parse_* of its type (max_force_n: the
 * force batch limit, N). Returns that parser's result, or
 * LINK_ERR_UNKNOWN_TYPE for a type outside the table; *out is written only
 * on LINK_OK. */
link_reason_t link_parse_message(const link_frame_t *f, float max_force_n, link_message_t *out);

/* Range of a configuration parameter in its unit. Returns LINK_OK or
 * LINK_ERR_UNKNOWN_PARAM (an id outside FIRST..LAST or a reserved one). */
link_reason_t link_param_range(uint16_t param_id, float *min_out, float *max_out);

/* ---- sending ----------------------------------------------------------- */
typedef struct {
    uint32_t next_seq;         /* sequence number of the next frame */
    const link_auth_t *auth;   /* NULL: frames go out untagged */
} link_tx_t;

/* Starts a sender at sequence first_seq (must be above anything the peer saw). */
void link_tx_init(link_tx_t *tx, const link_auth_t *auth, uint32_t first_seq);

/*
 * Encoders: write one complete wire frame (0x00 + COBS + 0x00) into out and return
 * its length in bytes, or 0 if the message is invalid (the same checks as the
 * parser, with max_force_n for batches) or cap is too small. tx->next_seq
 * advances only on success. cap >= LINK_MAX_ENCODED always suffices.
 */
size_t link_encode_force_batch(link_tx_t *tx, const link_force_batch_t *m, float max_force_n, uint8_t *out, size_t cap);
size_t link_encode_ack(link_tx_t *tx, const link_ack_t *m, uint8_t *out, size_t cap);
size_t link_encode_telemetry(link_tx_t *tx, const link_telemetry_t *m, uint8_t *out, size_t cap);
size_t link_encode_imu_sample(link_tx_t *tx, const link_imu_sample_t *m, uint8_t *out, size_t cap);
size_t link_encode_ping(link_tx_t *tx, const link_ping_t *m, uint8_t *out, size_t cap);
size_t link_encode_pong(link_tx_t *tx, const link_pong_t *m, uint8_t *out, size_t cap);
size_t link_encode_config_get(link_tx_t *tx, const link_config_get_t *m, uint8_t *out, size_t cap);
size_t link_encode_config_set(link_tx_t *tx, const link_config_set_t *m, uint8_t *out, size_t cap);
size_t link_encode_config_value(link_tx_t *tx, const link_config_set_t *m, uint8_t *out, size_t cap);
size_t link_encode_safe_hold(link_tx_t *tx, const link_safe_hold_t *m, uint8_t *out, size_t cap);
size_t link_encode_clear_faults(link_tx_t *tx, uint8_t *out, size_t cap);

/* Lower level: frames an already serialised payload (len <= LINK_MAX_PAYLOAD,
 * known type). Used by the encoders above and by tests that build malformed
 * payloads on purpose. Returns the wire length or 0. */
size_t link_encode_frame(link_tx_t *tx, uint8_t type, const uint8_t *payload, uint16_t len, uint8_t *out, size_t cap);

/* Name of a reason code for logs ("BAD_CRC", ...), "?" if unknown. */
const char *link_reason_name(link_reason_t r);

#ifdef __cplusplus
}
#endif

#endif /* LINK_H */
