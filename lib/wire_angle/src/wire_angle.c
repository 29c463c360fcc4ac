/* Gravity -> wire direction / frame rotation; see wire_angle.h. */
#include "wire_angle.h"

#include <math.h>
#include <stddef.h>
#include <string.h>

#define CAL_MIN_SIN 0.2f       /* |sin(theta2 - theta1)| needed to find the normal */
#define CAL_CHECK_RAD 0.05f    /* second sample must read theta2 within this */
#define PI_F 3.14159265f

static float dot3(const float a[3], const float b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static void cross3(const float a[3], const float b[3], float out[3])
{
    out[0] = a[1] * b[2] - a[2] * b[1];
    out[1] = a[2] * b[0] - a[0] * b[2];
    out[2] = a[0] * b[1] - a[1] * b[0];
}

static bool finite3(const float a[3])
{
    return isfinite(a[0]) && isfinite(a[1]) && isfinite(a[2]);
}

/* Wraps an angle to (-pi, pi]. */
static float wrap_pi(float a)
{
    while (a > PI_F) a -= 2.0f * PI_F;
    while (a <= -PI_F) a += 2.0f * PI_F;
    return a;
}

void wire_angle_init(wire_angle_t *wa)
{
    int i, j;
    memset(wa, 0, sizeof *wa);
    for (i = 0; i < 3; i++)
        for (j = 0; j < 3; j++) wa->r[i][j] = (i == j) ? 1.0f : 0.0f;
    wa->magnitude_tol_g = 0.1f;
    wa->min_in_plane_g = 0.5f;
}

bool wire_angle_set_limits(wire_angle_t *wa, float magnitude_tol_g, float min_in_plane_g)
{
    if (wa == NULL) return false;
    /* the ranges refuse NaN and both infinities too */
    if (!(magnitude_tol_g > 0.0f && magnitude_tol_g < 1.0f && min_in_plane_g > 0.0f && min_in_plane_g <= 1.0f))
        return false;
    wa->magnitude_tol_g = magnitude_tol_g;
    wa->min_in_plane_g = min_in_plane_g;
    return true;
}

/* Common checks of one sample: finite and |a| within 1 g +- tolerance. */
static wire_angle_status_t check_sample(const wire_angle_t *wa, const float a[3], float *mag)
{
    if (!finite3(a)) return WIRE_ANGLE_ERR_NON_FINITE;
    *mag = sqrtf(dot3(a, a));
    if (fabsf(*mag - 1.0f) > wa->magnitude_tol_g) return WIRE_ANGLE_ERR_MAGNITUDE;
    return WIRE_ANGLE_OK;
}

wire_angle_status_t wire_angle_from_accel(const wire_angle_t *wa, const float a[3], wire_angle_result_t *out)
{
    float mag, bx, by, in_plane;
    wire_angle_status_t st;
    if (wa == NULL || a == NULL || out == NULL) return WIRE_ANGLE_ERR_NULL;
    st = check_sample(wa, a, &mag);
    if (st != WIRE_ANGLE_OK) return st;
    bx = dot3(wa->r[0], a);
    by = dot3(wa->r[1], a);
    in_plane = sqrtf(bx * bx + by * by);
    if (in_plane < wa->min_in_plane_g) return WIRE_ANGLE_ERR_OUT_OF_PLANE;
    /* a_body = (sin theta, cos theta, .): dir = (cos theta, sin theta, 0) */
    out->dir[0] = by / in_plane;
    out->dir[1] = bx / in_plane;
    out->dir[2] = 0.0f;
    out->angle_rad = atan2f(bx, by);
    out->magnitude_g = mag;
    return WIRE_ANGLE_OK;
}

wire_angle_status_t wire_angle_calibrate(wire_angle_t *wa, const float a1[3], float theta1_rad,
                                         const float a2[3], float theta2_rad)
{
    float mag, n[3], ez[3], p1[3], q1[3], ex[3], ey[3], len, d, s1, c1, s;
    wire_angle_t trial;
    wire_angle_result_t res;
    wire_angle_status_t st;
    int i;
    if (wa == NULL || a1 == NULL || a2 == NULL) return WIRE_ANGLE_ERR_NULL;
    if (!isfinite(theta1_rad) || !isfinite(theta2_rad)) return WIRE_ANGLE_ERR_NON_FINITE;
    if ((st = check_sample(wa, a1, &mag)) != WIRE_ANGLE_OK) return st;
    if ((st = check_sample(wa, a2, &mag)) != WIRE_ANGLE_OK) return st;
    s = sinf(theta1_rad - theta2_rad);
    if (fabsf(s) < CAL_MIN_SIN) return WIRE_ANGLE_ERR_CALIBRATION;
    /* In body axes a1 x a2 = sin(theta1 - theta2) e_z. */
    cross3(a1, a2, n);
    len = sqrtf(dot3(n, n));
    if (!(len > 0.5f * CAL_MIN_SIN)) return WIRE_ANGLE_ERR_CALIBRATION; /* samples nearly parallel */
    for (i = 0; i < 3; i++) ez[i] = (s > 0.0f ? n[i] : -n[i]) / len;
    /* p1: a1 in the wall plane, = sin(theta1) e_x + cos(theta1) e_y;
     * q1 = e_z x p1 = sin(theta1) e_y - cos(theta1) e_x. */
    d = dot3(a1, ez);
    for (i = 0; i < 3; i++) p1[i] = a1[i] - d * ez[i];
    len = sqrtf(dot3(p1, p1));
    for (i = 0; i < 3; i++) p1[i] /= len;
    cross3(ez, p1, q1);
    s1 = sinf(theta1_rad);
    c1 = cosf(theta1_rad);
    for (i = 0; i < 3; i++) ex[i] = s1 * p1[i] - c1 * q1[i];
    cross3(ez, ex, ey);
    trial = *wa;
    for (i = 0; i < 3; i++) {
        trial.r[0][i] = ex[i];
        trial.r[1][i] = ey[i];
        trial.r[2][i] = ez[i];
    }
    st = wire_angle_from_accel(&trial, a2, &res);
    if (st != WIRE_ANGLE_OK || fabsf(wrap_pi(res.angle_rad - theta2_rad)) > CAL_CHECK_RAD)
        return WIRE_ANGLE_ERR_CALIBRATION;
    *wa = trial;
    return WIRE_ANGLE_OK;
}
