/*
 * IMU node pipeline, shared by the imu_node image and the sim's IMU role:
 * raw accelerometer counts -> moving average per axis -> g -> wire_angle ->
 * one link IMU-sample message.
 *
 * Raw counts are the MPU-6050's (+-2 g range, 16384 counts per g, signed
 * 16 bit); the average runs on them offset to unsigned (moving_avg_u16,
 * integer sum, no drift). A wire IMU (kind LINK_IMU_KIND_WIRE_DIRECTION)
 * reports the unit wire direction in the wall frame; the frame-centre IMU
 * (kind LINK_IMU_KIND_TILT) reports v = (tilt out of the wall plane, rotation
 * about the wall normal, 0) in rad. A sample wire_angle rejects (|a| off 1 g,
 * gravity along the wall normal) is still reported, with the last good
 * angle and LINK_IMU_MAGNITUDE_OK cleared, so the host sees a shaken or
 * broken IMU instead of silence.
 * No heap; about 800 bytes per node.
 */
#ifndef IMU_SAMPLER_H
#define IMU_SAMPLER_H

#include <stdbool.h>
#include <stdint.h>

#include "link.h"
#include "moving_avg.h"
#include "wire_angle.h"

#ifdef __cplusplus
extern "C" {
#endif

#define IMU_SAMPLER_COUNTS_PER_G 16384.0f /* MPU-6050 ACCEL_CONFIG AFS_SEL = 0 (+-2 g) */

typedef struct {
    wire_angle_t wa;                 /* mounting correction and acceptance limits */
    moving_avg_u16_t filter[3];      /* per axis, counts + 32768 */
    uint8_t node_id;                 /* 0..254 */
    uint8_t kind;                    /* LINK_IMU_KIND_* */
    uint32_t sample_seq;             /* next sample's sequence number */
    bool have_reading;               /* imu_sampler_push was called since init */
    bool have_good;                  /* a sample passed wire_angle since init */
    float last_v[3];                 /* last good v */
} imu_sampler_t;

/* Prepares a node: id 0..254, kind LINK_IMU_KIND_WIRE_DIRECTION or
 * LINK_IMU_KIND_TILT, filter window 1..MOVING_AVG_MAX_WINDOW readings.
 * Identity mounting (wire_angle_init); returns false (s unusable) on a bad argument. */
bool imu_sampler_init(imu_sampler_t *s, uint8_t node_id, uint8_t kind, uint16_t window);

/* Adds one accelerometer reading (raw counts x, y, z, sensor frame). O(1). */
void imu_sampler_push(imu_sampler_t *s, const int16_t raw[3]);

/* Filtered acceleration, sensor frame, g (zeros before the first reading). */
void imu_sampler_accel_g(const imu_sampler_t *s, float a_g[3]);

/* Builds the IMU-sample message for the current filtered reading, stamped
 * timestamp_us (node clock, us), and advances sample_seq. Returns false
 * (nothing built) before the first reading or while no sample has passed
 * the wire_angle checks yet. */
bool imu_sampler_sample(imu_sampler_t *s, uint64_t timestamp_us, link_imu_sample_t *out);

/* Converts g to raw counts as the MPU-6050 reports them (rounded, saturated
 * at the 16-bit range; NaN reads 0). For the sim, which gets g from its plant. */
int16_t imu_sampler_counts_from_g(float g);

#ifdef __cplusplus
}
#endif
#endif /* IMU_SAMPLER_H */
