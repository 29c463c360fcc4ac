/*
 * Step interface between the sim firmware program and the plant process
 * (docs/sim.md). Fixed-size little-endian records over a Unix-domain stream
 * socket: the plant listens, the sim connects.
 *
 *   plant -> sim  STEP  56 bytes  (ADC readings, accelerometer vectors)
 *   sim -> plant  OUTP  32 bytes  (duty, direction, state, fault flags)
 *
 * Host-only glue: never compiled into the ESP32 images.
 */
#ifndef SIM_STEP_H
#define SIM_STEP_H

#include <stddef.h>
#include <stdint.h>

#define SIM_STEP_MAGIC 0x50455453u /* "STEP" little-endian */
#define SIM_OUTP_MAGIC 0x5054554Fu /* "OUTP" little-endian */
#define SIM_STEP_BYTES 56u
#define SIM_OUTP_BYTES 32u
#define SIM_MOTORS 5u
#define SIM_IMUS 3u /* IMU 0 on wire M1, IMU 1 on wire M3, IMU 2 frame centre */

/** One plant step: what the hardware would read this tick. */
typedef struct {
    uint32_t seq;                         /**< plant step counter, echoed in OUTP */
    uint16_t adc_raw[SIM_MOTORS];         /**< current-sensor ADC counts, 0..4095 */
    uint16_t flags;                       /**< 0 (reserved) */
    float accel_g[SIM_IMUS][3];           /**< accelerometer vectors, sensor frame, g */
} sim_step_in_t;

/** One sim answer: what the firmware drives this tick. */
typedef struct {
    uint32_t seq;                         /**< seq of the STEP record this answers */
    uint32_t tick;                        /**< controller tick (10 ms counts) */
    uint8_t duty[SIM_MOTORS];             /**< PWM duty 0..254 */
    uint8_t dir[SIM_MOTORS];              /**< 1 = reel in / forward, 0 = reverse / pay out */
    uint8_t state;                        /**< controller state code (mc_core's) */
    uint32_t fault_flags;                 /**< controller fault bits (mc_core's) */
} sim_step_out_t;

/**
 * Decodes a STEP record.
 * @param buf  SIM_STEP_BYTES bytes
 * @param out  decoded record (written only on success)
 * @return 0 on success, -1 on a wrong magic, an ADC reading above 4095, a
 *         non-zero flags field or a non-finite accelerometer component
 */
int sim_step_decode(const uint8_t buf[SIM_STEP_BYTES], sim_step_in_t *out);

/** Encodes a STEP record into buf (used by the tests' plant stand-in). */
void sim_step_encode(const sim_step_in_t *in, uint8_t buf[SIM_STEP_BYTES]);

/** Encodes an OUTP record into buf (pads written as zero). */
void sim_outp_encode(const sim_step_out_t *in, uint8_t buf[SIM_OUTP_BYTES]);

/** Step socket: a connected stream socket and a partial-record buffer. */
typedef struct {
    int fd;                               /**< connected socket, -1 when closed */
    uint8_t rx[SIM_STEP_BYTES];           /**< bytes of the record being received */
    size_t rx_len;                        /**< how many of rx are filled */
} sim_step_link_t;

/**
 * Connects to the plant's listening socket at path (retrying for up to
 * timeout_ms while the plant starts).
 * @return 0 on success, -1 with errno set and a message on stderr otherwise
 */
int sim_step_connect(sim_step_link_t *s, const char *path, int timeout_ms);

/**
 * Reads what is available without blocking and decodes complete records.
 * In `latest_only` mode it keeps reading and returns the newest complete
 * record (real time); otherwise it stops after the first one (lock-step).
 * @param rec  receives the record (written only when 1 is returned)
 * @return 1 a record was decoded, 0 none complete yet, -1 the plant closed
 *         the socket (its normal way to end a run), -2 a malformed record or
 *         a socket error (message on stderr)
 */
int sim_step_poll(sim_step_link_t *s, sim_step_in_t *rec, int latest_only);

/** Sends one OUTP record (blocking until written). @return 0 or -1 */
int sim_step_send(sim_step_link_t *s, const sim_step_out_t *out);

/** Closes the socket. */
void sim_step_close(sim_step_link_t *s);

#endif
