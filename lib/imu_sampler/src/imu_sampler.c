/* IMU node pipeline (see imu_sampler.h). */
#include "imu_sampler.h"

#include <math.h>
#include <string.h>

#define OFFSET 32768

bool imu_sampler_init(imu_sampler_t *s, uint8_t node_id, uint8_t kind, uint16_t window)
{
    if (s == NULL || node_id == 0xFFu ||
        (kind != LINK_IMU_KIND_WIRE_DIRECTION && kind != LINK_IMU_KIND_TILT))
        return false;
    memset(s, 0, sizeof *s);
    for (unsigned k = 0; k < 3u; k++)
        if (!moving_avg_init_u16(&s->filter[k], window)) return false;
    wire_angle_init(&s->wa);
    s->node_id = node_id;
    s->kind = kind;
    return true;
}

void imu_sampler_push(imu_sampler_t *s, const int16_t raw[3])
{
    for (unsigned k = 0; k < 3u; k++) (void)moving_avg_step_u16(&s->filter[k], (uint16_t)(raw[k] + OFFSET));
    s->have_reading = true;
}

void imu_sampler_accel_g(const imu_sampler_t *s, float a_g[3])
{
    for (unsigned k = 0; k < 3u; k++) {
        a_g[k] = s->have_reading ? (moving_avg_mean_u16(&s->filter[k]) - (float)OFFSET) / IMU_SAMPLER_COUNTS_PER_G
                                 : 0.0f;
    }
}

/* Tilt out of the wall plane: the angle between the corrected gravity vector and the plane, rad.
 * atan2 of the normal part over the in-plane part is in [-pi/2, pi/2] for any reading, so it needs
 * no clamp (an asin of normal / |a| can leave asin's domain by a rounding). */
static float tilt_rad(const wire_angle_t *wa, const float a[3])
{
    float b[3];
    for (unsigned i = 0; i < 3u; i++) b[i] = wa->r[i][0] * a[0] + wa->r[i][1] * a[1] + wa->r[i][2] * a[2];
    return atan2f(b[2], sqrtf(b[0] * b[0] + b[1] * b[1]));
}

bool imu_sampler_sample(imu_sampler_t *s, uint64_t timestamp_us, link_imu_sample_t *out)
{
    float a[3];
    wire_angle_result_t r;
    if (s == NULL || out == NULL) return false; /* before a reading: a = 0, refused below, have_good false */
    imu_sampler_accel_g(s, a);
    float mag = sqrtf(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
    bool ok = wire_angle_from_accel(&s->wa, a, &r) == WIRE_ANGLE_OK;
    if (ok) {
        if (s->kind == LINK_IMU_KIND_WIRE_DIRECTION) {
            memcpy(s->last_v, r.dir, sizeof s->last_v);
        } else {
            s->last_v[0] = tilt_rad(&s->wa, a);
            s->last_v[1] = r.angle_rad;
            s->last_v[2] = 0.0f;
        }
        s->have_good = true;
    }
    if (!s->have_good) return false;
    memset(out, 0, sizeof *out);
    out->node_id = s->node_id;
    out->sample_seq = s->sample_seq++;
    out->timestamp_us = timestamp_us;
    out->kind = s->kind;
    memcpy(out->v, s->last_v, sizeof out->v);
    /* The sensor saturates at +-2 g per axis, so mag <= 2 sqrt(3) g: always inside the message's
       [0, 16] g (test_saturated_reading_is_a_valid_message). */
    out->magnitude_g = mag;
    out->flags = ok ? LINK_IMU_MAGNITUDE_OK : 0u;
    return true;
}

int16_t imu_sampler_counts_from_g(float g)
{
    float c = g * IMU_SAMPLER_COUNTS_PER_G;
    if (!(c == c)) return 0;
    if (c >= 32767.0f) return 32767;
    if (c <= -32768.0f) return -32768;
    return (int16_t)lrintf(c);
}
