/*
 * Gravity -> wire direction (wire IMUs) and frame rotation (centre IMU).
 *
 * Frames: wall frame x right, y up, z out of the wall. An IMU's body frame
 * (after the mounting correction) has x along the wire (pointing from the
 * frame to the anchor) or along the frame's x axis, and z along the wall
 * normal. An accelerometer at rest reads +1 g upwards, so in the body frame
 * it reads a = (sin theta, cos theta, 0) g, where theta is the angle of the
 * body x axis from the wall's +x axis, about +z:
 *     theta = atan2(a_x, a_y),   wire direction = (cos theta, sin theta, 0).
 * The same angle of the centre IMU is the frame's rotation about the wall
 * normal. Gravity cannot observe rotation about the vertical, so the out-of-
 * plane component of a wire direction is not measured (dir[2] = 0); the
 * planner gets it from geometry.
 *
 * Mounting: the sensor may sit in any orientation; a rotation matrix R
 * (sensor -> body) corrects it. wire_angle_calibrate finds R from two
 * samples taken at two known angles (e.g. the wire at two known positions):
 * the wall normal is the axis gravity turned about between them.
 * Samples whose magnitude is outside 1 g +- tolerance (the IMU is being
 * shaken, or is broken) or whose in-plane part is too small are rejected.
 * Units: g (accelerometer), radians. No heap, O(1).
 */
#ifndef WIRE_ANGLE_H
#define WIRE_ANGLE_H

#include <stdbool.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef enum {
    WIRE_ANGLE_OK = 0,
    WIRE_ANGLE_ERR_NULL,        /* a NULL pointer */
    WIRE_ANGLE_ERR_NON_FINITE,  /* NaN or infinity in the sample or an argument */
    WIRE_ANGLE_ERR_MAGNITUDE,   /* | |a| - 1 g | > tolerance */
    WIRE_ANGLE_ERR_OUT_OF_PLANE,/* gravity mostly along the wall normal: no angle */
    WIRE_ANGLE_ERR_CALIBRATION  /* calibration samples too close in angle, or inconsistent */
} wire_angle_status_t;

typedef struct {
    float r[3][3];              /* sensor -> body rotation (row-major) */
    float magnitude_tol_g;      /* accepted | |a| - 1 |, g */
    float min_in_plane_g;       /* smallest accepted in-plane magnitude, g */
} wire_angle_t;

typedef struct {
    float dir[3];               /* unit direction in the wall frame, dir[2] = 0 */
    float angle_rad;            /* theta, (-pi, pi] */
    float magnitude_g;          /* |a|, g */
} wire_angle_result_t;

/* Identity mounting, tolerance 0.1 g, in-plane minimum 0.5 g. */
void wire_angle_init(wire_angle_t *wa);

/* Sets the two acceptance limits (finite, tolerance in (0, 1), minimum in
 * (0, 1]); false (unchanged) otherwise. */
bool wire_angle_set_limits(wire_angle_t *wa, float magnitude_tol_g, float min_in_plane_g);

/* Computes the mounting rotation from samples a1, a2 (sensor frame, g) taken
 * at known angles theta1_rad, theta2_rad. |sin(theta2 - theta1)| must be at
 * least 0.2 (the angles differ by about 11.5 deg or more, and are not near
 * opposite) and the samples must pass the magnitude check;
 * then the wall normal is normalise(a2 x a1) oriented so theta rises from
 * theta1 to theta2 and the body x axis is placed so a1 reads theta1.
 * A second sample that then reads more than 0.05 rad off theta2 (gravity did
 * not turn about the wall normal) is ERR_CALIBRATION. On rejection wa is
 * unchanged. */
wire_angle_status_t wire_angle_calibrate(wire_angle_t *wa, const float a1[3], float theta1_rad, const float a2[3], float theta2_rad);

/* Direction and angle for one accelerometer sample (sensor frame, g). On
 * rejection *out is unchanged. */
wire_angle_status_t wire_angle_from_accel(const wire_angle_t *wa, const float a[3], wire_angle_result_t *out);

#ifdef __cplusplus
}
#endif
#endif /* WIRE_ANGLE_H */
