/* Unit tests of lib/wire_angle: gravity -> wire direction and frame rotation. */
#include <math.h>
#include "wire_angle.h"
#include <string.h>
#include "unity.h"
#include "../helpers/init_check.h"

void setUp(void) {}
void tearDown(void) {}

#define DEG (3.14159265f / 180.0f)

/* Accelerometer reading of a body whose x axis is at theta in the wall
 * plane (z = wall normal): +1 g upwards -> (sin, cos, 0) g, times mag. */
static void body_reading(float theta, float mag, float out[3])
{
    out[0] = mag * sinf(theta);
    out[1] = mag * cosf(theta);
    out[2] = 0.0f;
}

/* Sensor reading for a mounting rotation R (sensor -> body): a_s = R^T a_b. */
static void sensor_reading(const float r[3][3], float theta, float mag, float out[3])
{
    float b[3];
    int i;
    body_reading(theta, mag, b);
    for (i = 0; i < 3; i++) out[i] = r[0][i] * b[0] + r[1][i] * b[1] + r[2][i] * b[2];
}

/* A rotation from three Euler angles (z-y-x), row-major. */
static void rotation(float yaw, float pitch, float roll, float r[3][3])
{
    float cy = cosf(yaw), sy = sinf(yaw), cp = cosf(pitch), sp = sinf(pitch), cr = cosf(roll), sr = sinf(roll);
    r[0][0] = cy * cp; r[0][1] = cy * sp * sr - sy * cr; r[0][2] = cy * sp * cr + sy * sr;
    r[1][0] = sy * cp; r[1][1] = sy * sp * sr + cy * cr; r[1][2] = sy * sp * cr - cy * sr;
    r[2][0] = -sp;     r[2][1] = cp * sr;                r[2][2] = cp * cr;
}

/* Guards: the angle convention (wall +x = 0, counter-clockwise about +z)
 * or the direction's axes swapped. A wire up-left at 135 deg (the top-left
 * anchor seen from the frame) must read 135 deg and (-0.707, 0.707, 0). */
static void test_direction_convention(void)
{
    wire_angle_t wa;
    wire_angle_result_t res;
    float a[3];
    wire_angle_init(&wa);
    body_reading(135.0f * DEG, 1.0f, a);
    TEST_ASSERT_EQUAL_INT(WIRE_ANGLE_OK, wire_angle_from_accel(&wa, a, &res));
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, 135.0f * DEG, res.angle_rad);
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, -0.70711f, res.dir[0]);
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, 0.70711f, res.dir[1]);
    TEST_ASSERT_EQUAL_FLOAT(0.0f, res.dir[2]);
    body_reading(90.0f * DEG, 1.0f, a); /* straight up */
    TEST_ASSERT_EQUAL_INT(WIRE_ANGLE_OK, wire_angle_from_accel(&wa, a, &res));
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, 0.0f, res.dir[0]);
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, 1.0f, res.dir[1]);
}

/* Guards: frame rotation sign. The centre IMU of a frame turned +5 deg
 * (counter-clockwise) must read +5 deg; level must read 0. */
static void test_frame_rotation(void)
{
    wire_angle_t wa;
    wire_angle_result_t res;
    float a[3];
    wire_angle_init(&wa);
    body_reading(5.0f * DEG, 1.0f, a);
    TEST_ASSERT_EQUAL_INT(WIRE_ANGLE_OK, wire_angle_from_accel(&wa, a, &res));
    TEST_ASSERT_FLOAT_WITHIN(1e-5f, 5.0f * DEG, res.angle_rad);
    body_reading(0.0f, 1.0f, a);
    TEST_ASSERT_EQUAL_INT(WIRE_ANGLE_OK, wire_angle_from_accel(&wa, a, &res));
    TEST_ASSERT_FLOAT_WITHIN(1e-6f, 0.0f, res.angle_rad);
}

/* Guards: the result not being a unit vector when |a| is not exactly 1 g. */
static void test_unit_length(void)
{
    wire_angle_t wa;
    wire_angle_result_t res;
    float a[3];
    wire_angle_init(&wa);
    body_reading(-30.0f * DEG, 1.08f, a);
    TEST_ASSERT_EQUAL_INT(WIRE_ANGLE_OK, wire_angle_from_accel(&wa, a, &res));
    TEST_ASSERT_FLOAT_WITHIN(1e-5f, 1.0f, sqrtf(res.dir[0] * res.dir[0] + res.dir[1] * res.dir[1]));
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, 1.08f, res.magnitude_g);
}

/* Guards: samples taken while shaken (|a| far from 1 g), NaN samples, or
 * gravity along the wall normal producing an angle; and *out being
 * overwritten on rejection. */
static void test_rejections(void)
{
    wire_angle_t wa;
    wire_angle_result_t res;
    float a[3];
    const float flat[3] = {0.1f, 0.1f, 0.99f};
    const float nan_a[3] = {NAN, 1.0f, 0.0f};
    wire_angle_init(&wa);
    res.angle_rad = 42.0f;
    body_reading(0.3f, 1.2f, a);
    TEST_ASSERT_EQUAL_INT(WIRE_ANGLE_ERR_MAGNITUDE, wire_angle_from_accel(&wa, a, &res));
    body_reading(0.3f, 0.8f, a);
    TEST_ASSERT_EQUAL_INT(WIRE_ANGLE_ERR_MAGNITUDE, wire_angle_from_accel(&wa, a, &res));
    TEST_ASSERT_EQUAL_INT(WIRE_ANGLE_ERR_NON_FINITE, wire_angle_from_accel(&wa, nan_a, &res));
    TEST_ASSERT_EQUAL_INT(WIRE_ANGLE_ERR_OUT_OF_PLANE, wire_angle_from_accel(&wa, flat, &res));
    TEST_ASSERT_EQUAL_INT(WIRE_ANGLE_ERR_NULL, wire_angle_from_accel(&wa, NULL, &res));
    TEST_ASSERT_EQUAL_FLOAT(42.0f, res.angle_rad);
}

/* Guards: the mounting calibration. For an arbitrary mounting rotation,
 * two samples at known angles must recover it so that every other angle
 * reads back within 1e-3 rad. */
static void test_calibration_recovers_any_mounting(void)
{
    const float mounts[3][3] = {{0.3f, -0.4f, 1.2f}, {2.5f, 0.7f, -2.0f}, {-1.0f, 1.3f, 0.2f}};
    int k;
    for (k = 0; k < 3; k++) {
        wire_angle_t wa;
        wire_angle_result_t res;
        float r[3][3], a1[3], a2[3], a[3], th;
        rotation(mounts[k][0], mounts[k][1], mounts[k][2], r);
        wire_angle_init(&wa);
        sensor_reading(r, 120.0f * DEG, 1.0f, a1);
        sensor_reading(r, 150.0f * DEG, 1.0f, a2);
        TEST_ASSERT_EQUAL_INT(WIRE_ANGLE_OK, wire_angle_calibrate(&wa, a1, 120.0f * DEG, a2, 150.0f * DEG));
        for (th = -170.0f * DEG; th < 170.0f * DEG; th += 10.0f * DEG) {
            sensor_reading(r, th, 1.0f, a);
            TEST_ASSERT_EQUAL_INT(WIRE_ANGLE_OK, wire_angle_from_accel(&wa, a, &res));
            TEST_ASSERT_FLOAT_WITHIN(1e-3f, th, res.angle_rad);
        }
    }
}

/* Guards: calibration accepting samples that cannot define the wall normal
 * (angles too close or opposite), inconsistent samples (the second does not
 * read its claimed angle), or bad samples; each leaves wa unchanged. */
static void test_calibration_rejections(void)
{
    wire_angle_t wa;
    float a1[3], a2[3], r[3][3];
    float before00;
    rotation(0.2f, 0.1f, -0.3f, r);
    wire_angle_init(&wa);
    before00 = wa.r[0][0];
    sensor_reading(r, 100.0f * DEG, 1.0f, a1);
    sensor_reading(r, 105.0f * DEG, 1.0f, a2);
    TEST_ASSERT_EQUAL_INT(WIRE_ANGLE_ERR_CALIBRATION, wire_angle_calibrate(&wa, a1, 100.0f * DEG, a2, 105.0f * DEG));
    sensor_reading(r, 280.0f * DEG, 1.0f, a2);
    TEST_ASSERT_EQUAL_INT(WIRE_ANGLE_ERR_CALIBRATION, wire_angle_calibrate(&wa, a1, 100.0f * DEG, a2, 280.0f * DEG));
    sensor_reading(r, 160.0f * DEG, 1.0f, a2);
    TEST_ASSERT_EQUAL_INT(WIRE_ANGLE_ERR_CALIBRATION, wire_angle_calibrate(&wa, a1, 100.0f * DEG, a2, 130.0f * DEG));
    sensor_reading(r, 130.0f * DEG, 1.5f, a2);
    TEST_ASSERT_EQUAL_INT(WIRE_ANGLE_ERR_MAGNITUDE, wire_angle_calibrate(&wa, a1, 100.0f * DEG, a2, 130.0f * DEG));
    sensor_reading(r, 130.0f * DEG, 1.0f, a2);
    TEST_ASSERT_EQUAL_INT(WIRE_ANGLE_ERR_NON_FINITE, wire_angle_calibrate(&wa, a1, NAN, a2, 130.0f * DEG));
    TEST_ASSERT_EQUAL_FLOAT(before00, wa.r[0][0]);
    TEST_ASSERT_EQUAL_FLOAT(0.0f, wa.r[0][1]);
}

/* Guards: the acceptance limits not being validated or not applied. */
static void test_limits(void)
{
    wire_angle_t wa;
    wire_angle_result_t res;
    float a[3];
    wire_angle_init(&wa);
    TEST_ASSERT_FALSE(wire_angle_set_limits(&wa, 0.0f, 0.5f));
    TEST_ASSERT_FALSE(wire_angle_set_limits(&wa, 0.1f, NAN));
    TEST_ASSERT_FALSE(wire_angle_set_limits(&wa, 0.1f, -0.5f));      /* a negative minimum */
    TEST_ASSERT_FALSE(wire_angle_set_limits(&wa, NAN, 0.5f));
    TEST_ASSERT_FALSE(wire_angle_set_limits(&wa, INFINITY, 0.5f));
    TEST_ASSERT_FALSE(wire_angle_set_limits(&wa, 0.1f, INFINITY));
    TEST_ASSERT_FALSE(wire_angle_set_limits(&wa, -INFINITY, -INFINITY));
    TEST_ASSERT_FALSE(wire_angle_set_limits(&wa, 1.5f, 0.5f));
    TEST_ASSERT_TRUE(wire_angle_set_limits(&wa, 0.02f, 0.5f));
    body_reading(0.5f, 1.05f, a);
    TEST_ASSERT_EQUAL_INT(WIRE_ANGLE_ERR_MAGNITUDE, wire_angle_from_accel(&wa, a, &res));
    TEST_ASSERT_TRUE(wire_angle_set_limits(&wa, 0.1f, 0.5f));
    TEST_ASSERT_EQUAL_INT(WIRE_ANGLE_OK, wire_angle_from_accel(&wa, a, &res));
}

/* Guards: the limits' rules at their exact edges: tolerance in (0, 1), in-plane
 * minimum in (0, 1], each argument finite on its own; defaults 0.1 and 0.5. */
static void test_limit_rules_at_their_edges(void)
{
    wire_angle_t wa;
    wire_angle_init(&wa);
    TEST_ASSERT_EQUAL_FLOAT(0.1f, wa.magnitude_tol_g);
    TEST_ASSERT_EQUAL_FLOAT(0.5f, wa.min_in_plane_g);
    TEST_ASSERT_FALSE(wire_angle_set_limits(&wa, 1.0f, 0.5f));
    TEST_ASSERT_TRUE(wire_angle_set_limits(&wa, nextafterf(1.0f, 0.0f), 0.5f));
    TEST_ASSERT_TRUE(wire_angle_set_limits(&wa, 1e-30f, 0.5f));
    TEST_ASSERT_FALSE(wire_angle_set_limits(&wa, -1e-30f, 0.5f));
    TEST_ASSERT_TRUE(wire_angle_set_limits(&wa, 0.1f, 1.0f));
    TEST_ASSERT_FALSE(wire_angle_set_limits(&wa, 0.1f, nextafterf(1.0f, 2.0f)));
    TEST_ASSERT_FALSE(wire_angle_set_limits(&wa, 0.1f, 0.0f));
    TEST_ASSERT_TRUE(wire_angle_set_limits(&wa, 0.1f, 1e-30f));
    TEST_ASSERT_FALSE(wire_angle_set_limits(&wa, INFINITY, 0.5f));
    TEST_ASSERT_FALSE(wire_angle_set_limits(&wa, 0.1f, INFINITY));
    TEST_ASSERT_FALSE(wire_angle_set_limits(NULL, 0.1f, 0.5f));
    TEST_ASSERT_EQUAL_FLOAT(0.1f, wa.magnitude_tol_g);   /* refusals changed nothing */
    TEST_ASSERT_EQUAL_FLOAT(1e-30f, wa.min_in_plane_g);
}

/* Guards: the magnitude and in-plane checks at their exact limits (values
 * exact in binary): | |a| - 1 | == tol passes on both sides, a hair more is
 * refused; an in-plane part of exactly the minimum passes, a hair less not. */
static void test_sample_checks_at_their_edges(void)
{
    wire_angle_t wa;
    wire_angle_result_t res;
    float a[3] = {0.0f, 1.25f, 0.0f};
    wire_angle_init(&wa);
    TEST_ASSERT_TRUE(wire_angle_set_limits(&wa, 0.25f, 0.5f));
    TEST_ASSERT_EQUAL_INT(WIRE_ANGLE_OK, wire_angle_from_accel(&wa, a, &res));
    TEST_ASSERT_EQUAL_FLOAT(1.25f, res.magnitude_g);
    a[1] = nextafterf(1.25f, 2.0f);
    TEST_ASSERT_EQUAL_INT(WIRE_ANGLE_ERR_MAGNITUDE, wire_angle_from_accel(&wa, a, &res));
    a[1] = 0.75f;
    TEST_ASSERT_EQUAL_INT(WIRE_ANGLE_OK, wire_angle_from_accel(&wa, a, &res));
    a[1] = nextafterf(0.75f, 0.0f);
    TEST_ASSERT_EQUAL_INT(WIRE_ANGLE_ERR_MAGNITUDE, wire_angle_from_accel(&wa, a, &res));
    a[0] = 0.0f; a[1] = 0.5f; a[2] = 0.875f;                 /* |a| ~ 1.008 g, in-plane exactly 0.5 g */
    TEST_ASSERT_EQUAL_INT(WIRE_ANGLE_OK, wire_angle_from_accel(&wa, a, &res));
    TEST_ASSERT_FLOAT_WITHIN(1e-6f, 1.0f, res.dir[0]);
    a[1] = nextafterf(0.5f, 0.0f);
    TEST_ASSERT_EQUAL_INT(WIRE_ANGLE_ERR_OUT_OF_PLANE, wire_angle_from_accel(&wa, a, &res));
}

/* Guards: the calibration tolerances. The angles must differ by at least
 * asin(0.2) = 11.54 deg (11.7 passes, 11.4 not, also near 180: 168.3 passes,
 * 168.6 not); the second sample may read up to 0.05 rad off its claimed
 * angle (0.045 passes, 0.055 not); samples that are parallel although their
 * claimed angles differ are refused; the check wraps angles (claiming
 * 190 deg for a sample that reads -170 deg passes). */
static void test_calibration_tolerances(void)
{
    wire_angle_t wa;
    float a1[3], a2[3], r[3][3];
    const float base = 40.0f * DEG, edge = asinf(0.2f);
    rotation(0.4f, -0.2f, 0.3f, r);
    sensor_reading(r, base, 1.0f, a1);
    wire_angle_init(&wa);
    sensor_reading(r, base + edge + 0.003f, 1.0f, a2);
    TEST_ASSERT_EQUAL_INT(WIRE_ANGLE_OK, wire_angle_calibrate(&wa, a1, base, a2, base + edge + 0.003f));
    wire_angle_init(&wa);
    sensor_reading(r, base + edge - 0.003f, 1.0f, a2);
    TEST_ASSERT_EQUAL_INT(WIRE_ANGLE_ERR_CALIBRATION, wire_angle_calibrate(&wa, a1, base, a2, base + edge - 0.003f));
    wire_angle_init(&wa);
    sensor_reading(r, base + 3.14159265f - edge - 0.003f, 1.0f, a2);
    TEST_ASSERT_EQUAL_INT(WIRE_ANGLE_OK,
                          wire_angle_calibrate(&wa, a1, base, a2, base + 3.14159265f - edge - 0.003f));
    wire_angle_init(&wa);
    sensor_reading(r, base + 3.14159265f - edge + 0.003f, 1.0f, a2);
    TEST_ASSERT_EQUAL_INT(WIRE_ANGLE_ERR_CALIBRATION,
                          wire_angle_calibrate(&wa, a1, base, a2, base + 3.14159265f - edge + 0.003f));
    sensor_reading(r, base + 0.6f, 1.0f, a2);
    wire_angle_init(&wa);
    TEST_ASSERT_EQUAL_INT(WIRE_ANGLE_OK, wire_angle_calibrate(&wa, a1, base, a2, base + 0.6f + 0.045f));
    wire_angle_init(&wa);
    TEST_ASSERT_EQUAL_INT(WIRE_ANGLE_ERR_CALIBRATION, wire_angle_calibrate(&wa, a1, base, a2, base + 0.6f + 0.055f));
    wire_angle_init(&wa);
    TEST_ASSERT_EQUAL_INT(WIRE_ANGLE_ERR_CALIBRATION, wire_angle_calibrate(&wa, a1, base, a1, base + 0.6f));
    sensor_reading(r, 170.0f * DEG, 1.0f, a1);
    sensor_reading(r, -170.0f * DEG, 1.0f, a2);
    wire_angle_init(&wa);
    TEST_ASSERT_EQUAL_INT(WIRE_ANGLE_OK, wire_angle_calibrate(&wa, a1, 170.0f * DEG, a2, 190.0f * DEG));
    TEST_ASSERT_EQUAL_INT(WIRE_ANGLE_ERR_NULL, wire_angle_calibrate(&wa, a1, 0.0f, NULL, 1.0f));
    TEST_ASSERT_EQUAL_INT(WIRE_ANGLE_ERR_NON_FINITE, wire_angle_calibrate(&wa, a1, 0.0f, a2, INFINITY));
}

/* Guards: a NaN in any one axis (z too) refused as non-finite, and the
 * calibration check wrapping angles in both directions (claiming -190 deg
 * for a sample that reads 170 deg passes). */
static void test_each_axis_checked_and_wrap_both_ways(void)
{
    wire_angle_t wa;
    wire_angle_result_t res;
    float a1[3], a2[3], r[3][3];
    const float z_nan[3] = {0.0f, 1.0f, NAN};
    wire_angle_init(&wa);
    TEST_ASSERT_EQUAL_INT(WIRE_ANGLE_ERR_NON_FINITE, wire_angle_from_accel(&wa, z_nan, &res));
    rotation(0.4f, -0.2f, 0.3f, r);
    sensor_reading(r, -170.0f * DEG, 1.0f, a1);
    sensor_reading(r, 170.0f * DEG, 1.0f, a2);
    TEST_ASSERT_EQUAL_INT(WIRE_ANGLE_OK, wire_angle_calibrate(&wa, a1, -170.0f * DEG, a2, -190.0f * DEG));
}

/* Guards: an init leaving a field (or padding) to whatever memory held. */
static void test_init_sets_every_field(void)
{
    ASSERT_INIT_DEFINES_EVERY_BYTE(wire_angle_t, wire_angle_init(x));
}

/* Invariant: every axis of a sample is checked for NaN on its own (y here), and the calibration's
 * angle check wraps any number of turns: angles given several turns away (theta2 + 4 pi, theta2 - 2 pi)
 * name the same calibration. */
static void test_y_checked_and_wrap_many_turns(void)
{
    wire_angle_t wa;
    wire_angle_result_t res;
    float a1[3], a2[3], r[3][3];
    const float y_nan[3] = {0.0f, NAN, 1.0f};
    const float turns[3] = {4.0f * 3.14159265f, -2.0f * 3.14159265f, -4.0f * 3.14159265f};
    wire_angle_init(&wa);
    TEST_ASSERT_EQUAL_INT(WIRE_ANGLE_ERR_NON_FINITE, wire_angle_from_accel(&wa, y_nan, &res));
    rotation(0.4f, -0.2f, 0.3f, r);
    sensor_reading(r, 20.0f * DEG, 1.0f, a1);
    sensor_reading(r, 60.0f * DEG, 1.0f, a2);
    for (unsigned k = 0; k < 3u; k++) {
        wire_angle_init(&wa);
        TEST_ASSERT_EQUAL_INT(WIRE_ANGLE_OK, wire_angle_calibrate(&wa, a1, 20.0f * DEG, a2, 60.0f * DEG + turns[k]));
    }
    /* a wrong claim (0.3 rad off) a turn away stays wrong: the wrapped difference is -0.3, not 0 */
    TEST_ASSERT_EQUAL_INT(WIRE_ANGLE_ERR_CALIBRATION,
                          wire_angle_calibrate(&wa, a1, 20.0f * DEG, a2, 60.0f * DEG + 0.3f - 2.0f * 3.14159265f));
}

/* Invariant: every pointer argument is checked before use; a NULL one is ERR_NULL and changes nothing,
 * with every other argument valid (so no later check could refuse the call instead). */
static void test_each_null_argument_refused(void)
{
    wire_angle_t wa, before;
    wire_angle_result_t res;
    float a1[3], a2[3];
    wire_angle_init(&wa);
    body_reading(30.0f * DEG, 1.0f, a1);
    body_reading(80.0f * DEG, 1.0f, a2);
    before = wa;
    TEST_ASSERT_EQUAL_INT(WIRE_ANGLE_ERR_NULL, wire_angle_from_accel(&wa, a1, NULL));
    TEST_ASSERT_EQUAL_INT(WIRE_ANGLE_ERR_NULL, wire_angle_from_accel(&wa, NULL, &res));
    TEST_ASSERT_EQUAL_INT(WIRE_ANGLE_ERR_NULL, wire_angle_from_accel(NULL, a1, &res));
    TEST_ASSERT_EQUAL_INT(WIRE_ANGLE_ERR_NULL, wire_angle_calibrate(NULL, a1, 30.0f * DEG, a2, 80.0f * DEG));
    TEST_ASSERT_EQUAL_INT(WIRE_ANGLE_ERR_NULL, wire_angle_calibrate(&wa, NULL, 30.0f * DEG, a2, 80.0f * DEG));
    TEST_ASSERT_EQUAL_INT(WIRE_ANGLE_ERR_NULL, wire_angle_calibrate(&wa, a1, 30.0f * DEG, NULL, 80.0f * DEG));
    TEST_ASSERT_EQUAL_MEMORY(&before, &wa, sizeof wa);
    TEST_ASSERT_EQUAL_INT(WIRE_ANGLE_OK, wire_angle_calibrate(&wa, a1, 30.0f * DEG, a2, 80.0f * DEG));
}

/* Invariant: the FIRST calibration sample passes the same checks as the second: a shaken (1.5 g) or
 * NaN first sample is refused with its own reason, wa unchanged, although its direction is usable. */
static void test_first_calibration_sample_checked(void)
{
    wire_angle_t wa, before;
    float a1[3], a2[3];
    wire_angle_init(&wa);
    before = wa;
    body_reading(30.0f * DEG, 1.5f, a1);
    body_reading(80.0f * DEG, 1.0f, a2);
    TEST_ASSERT_EQUAL_INT(WIRE_ANGLE_ERR_MAGNITUDE, wire_angle_calibrate(&wa, a1, 30.0f * DEG, a2, 80.0f * DEG));
    body_reading(30.0f * DEG, 1.0f, a1);
    a1[2] = NAN;
    TEST_ASSERT_EQUAL_INT(WIRE_ANGLE_ERR_NON_FINITE, wire_angle_calibrate(&wa, a1, 30.0f * DEG, a2, 80.0f * DEG));
    TEST_ASSERT_EQUAL_MEMORY(&before, &wa, sizeof wa);
}

/* Invariant: the calibrated mounting is a rotation (unit, orthogonal rows) also when the samples are not
 * exactly 1 g (1.08 g and 0.93 g, inside the tolerance): no sample magnitude leaks into R. Seen through
 * the result: the in-plane part of a 1 g reading is 1 g. */
static void test_calibration_gives_a_rotation_for_off_1g_samples(void)
{
    wire_angle_t wa;
    wire_angle_result_t res;
    float a1[3], a2[3], a[3], r[3][3];
    rotation(0.4f, -0.2f, 0.3f, r);
    sensor_reading(r, 25.0f * DEG, 1.08f, a1);
    sensor_reading(r, 70.0f * DEG, 0.93f, a2);
    wire_angle_init(&wa);
    TEST_ASSERT_EQUAL_INT(WIRE_ANGLE_OK, wire_angle_calibrate(&wa, a1, 25.0f * DEG, a2, 70.0f * DEG));
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            float d = wa.r[i][0] * wa.r[j][0] + wa.r[i][1] * wa.r[j][1] + wa.r[i][2] * wa.r[j][2];
            TEST_ASSERT_FLOAT_WITHIN(1e-5f, i == j ? 1.0f : 0.0f, d);
        }
    sensor_reading(r, 50.0f * DEG, 1.0f, a);
    TEST_ASSERT_EQUAL_INT(WIRE_ANGLE_OK, wire_angle_from_accel(&wa, a, &res));
    TEST_ASSERT_FLOAT_WITHIN(1e-5f, 50.0f * DEG, res.angle_rad);
}

/* Invariant: the two calibration tolerances are inclusive at their exact float values:
 * |sin(theta1 - theta2)| == 0.2f passes (below it is refused, test_calibration_tolerances), and a second
 * sample reading exactly 0.05f rad off its claimed angle passes. The edges are found with this platform's
 * sinf and the library's own reading, so they are exact wherever the suite runs. */
static void test_calibration_tolerances_inclusive_at_exact_edges(void)
{
    wire_angle_t wa;
    wire_angle_result_t res;
    float a1[3], a2[3], d = asinf(0.2f), read2;
    int k;
    for (k = 0; k < 64 && sinf(d) != 0.2f; k++) d = sinf(d) < 0.2f ? nextafterf(d, 1.0f) : nextafterf(d, 0.0f);
    TEST_ASSERT_TRUE_MESSAGE(sinf(d) == 0.2f, "no float d with sinf(d) == 0.2f near asin(0.2)");
    body_reading(d, 1.0f, a1);
    body_reading(0.0f, 1.0f, a2);
    wire_angle_init(&wa);
    TEST_ASSERT_EQUAL_INT(WIRE_ANGLE_OK, wire_angle_calibrate(&wa, a1, d, a2, 0.0f));
    /* The check's reading of a2 depends on theta2 only through the sign of sin(theta1 - theta2):
     * calibrate once with the true angle, read a2, then claim exactly 0.05f less (exact in float:
     * the reading is in [1/16, 1/8), so reading - 0.05f and its difference are representable). */
    body_reading(0.8f, 1.0f, a1);
    body_reading(0.1f, 1.0f, a2);
    wire_angle_init(&wa);
    TEST_ASSERT_EQUAL_INT(WIRE_ANGLE_OK, wire_angle_calibrate(&wa, a1, 0.8f, a2, 0.1f));
    TEST_ASSERT_EQUAL_INT(WIRE_ANGLE_OK, wire_angle_from_accel(&wa, a2, &res));
    read2 = res.angle_rad;
    TEST_ASSERT_TRUE(read2 >= 0.0625f && read2 < 0.125f);
    TEST_ASSERT_TRUE(read2 - (read2 - 0.05f) == 0.05f);
    wire_angle_init(&wa);
    TEST_ASSERT_EQUAL_INT(WIRE_ANGLE_OK, wire_angle_calibrate(&wa, a1, 0.8f, a2, read2 - 0.05f));
    wire_angle_init(&wa);
    TEST_ASSERT_EQUAL_INT(WIRE_ANGLE_ERR_CALIBRATION,
                          wire_angle_calibrate(&wa, a1, 0.8f, a2, nextafterf(read2 - 0.05f, 0.0f)));
}

/* Invariant: the second sample must also be usable under the new mounting: with the in-plane minimum at
 * its largest (1 g), a 0.95 g second sample (within the magnitude tolerance) lies out of plane, so the
 * calibration is refused and wa unchanged, though the same direction at 1.05 g calibrates. The refused
 * call follows the accepted one directly, the angle it would read being the same. */
static void test_calibration_refuses_an_out_of_plane_second_sample(void)
{
    wire_angle_t ok_wa, wa, before;
    float a1[3], a2[3], a2_short[3];
    wire_angle_status_t st_ok, st_short;
    body_reading(20.0f * DEG, 1.05f, a1);
    body_reading(75.0f * DEG, 1.05f, a2);
    body_reading(75.0f * DEG, 0.95f, a2_short);
    wire_angle_init(&ok_wa);
    wire_angle_init(&wa);
    TEST_ASSERT_TRUE(wire_angle_set_limits(&ok_wa, 0.1f, 1.0f));
    TEST_ASSERT_TRUE(wire_angle_set_limits(&wa, 0.1f, 1.0f));
    before = wa;
    st_ok = wire_angle_calibrate(&ok_wa, a1, 20.0f * DEG, a2, 75.0f * DEG);
    st_short = wire_angle_calibrate(&wa, a1, 20.0f * DEG, a2_short, 75.0f * DEG);
    TEST_ASSERT_EQUAL_INT(WIRE_ANGLE_OK, st_ok);
    TEST_ASSERT_EQUAL_INT(WIRE_ANGLE_ERR_CALIBRATION, st_short);
    TEST_ASSERT_EQUAL_MEMORY(&before, &wa, sizeof wa);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_direction_convention);
    RUN_TEST(test_frame_rotation);
    RUN_TEST(test_unit_length);
    RUN_TEST(test_rejections);
    RUN_TEST(test_calibration_recovers_any_mounting);
    RUN_TEST(test_calibration_rejections);
    RUN_TEST(test_limits);
    RUN_TEST(test_init_sets_every_field);
    RUN_TEST(test_each_axis_checked_and_wrap_both_ways);
    RUN_TEST(test_limit_rules_at_their_edges);
    RUN_TEST(test_sample_checks_at_their_edges);
    RUN_TEST(test_calibration_tolerances);
    RUN_TEST(test_y_checked_and_wrap_many_turns);
    RUN_TEST(test_each_null_argument_refused);
    RUN_TEST(test_first_calibration_sample_checked);
    RUN_TEST(test_calibration_gives_a_rotation_for_off_1g_samples);
    RUN_TEST(test_calibration_tolerances_inclusive_at_exact_edges);
    RUN_TEST(test_calibration_refuses_an_out_of_plane_second_sample);
    UNITY_END();
    return 0;
}
