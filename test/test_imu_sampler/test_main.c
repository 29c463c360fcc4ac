/* Unity tests of lib/imu_sampler: MPU-6050 counts -> filter -> wire_angle -> IMU-sample message. */
#include <math.h>
#include <string.h>

#include "imu_sampler.h"
#include "link.h"
#include "unity.h"
#include "../helpers/init_check.h"

static imu_sampler_t s;
static link_imu_sample_t m;

void setUp(void) { memset(&m, 0, sizeof m); }
void tearDown(void) {}

static void push_g(float x, float y, float z, unsigned n)
{
    int16_t raw[3] = {imu_sampler_counts_from_g(x), imu_sampler_counts_from_g(y), imu_sampler_counts_from_g(z)};
    while (n--) imu_sampler_push(&s, raw);
}

/* Invariant: bad node ids, kinds and windows are refused rather than producing unusable samplers. */
static void test_init_rejects_bad_arguments(void)
{
    TEST_ASSERT_FALSE(imu_sampler_init(NULL, 0, LINK_IMU_KIND_WIRE_DIRECTION, 4));
    TEST_ASSERT_FALSE(imu_sampler_init(&s, 0xFF, LINK_IMU_KIND_WIRE_DIRECTION, 4));
    TEST_ASSERT_FALSE(imu_sampler_init(&s, 0, 7, 4));
    TEST_ASSERT_FALSE(imu_sampler_init(&s, 0, LINK_IMU_KIND_TILT, 0));
    TEST_ASSERT_FALSE(imu_sampler_init(&s, 0, LINK_IMU_KIND_TILT, MOVING_AVG_MAX_WINDOW + 1));
    TEST_ASSERT_TRUE(imu_sampler_init(&s, 254, LINK_IMU_KIND_TILT, MOVING_AVG_MAX_WINDOW));
}

/* Invariant: nothing is reported before the first reading (no made-up direction). */
static void test_no_sample_before_a_reading(void)
{
    TEST_ASSERT_TRUE(imu_sampler_init(&s, 1, LINK_IMU_KIND_WIRE_DIRECTION, 4));
    TEST_ASSERT_FALSE(imu_sampler_sample(&s, 0u, &m));
    TEST_ASSERT_EQUAL_UINT32(0u, s.sample_seq);
}

/* Invariant: a wire IMU at 30 deg reports the unit direction (cos, sin, 0), magnitude ~1 g, flag OK,
 * its node id, the caller's timestamp and a sequence number that counts up. */
static void test_wire_direction(void)
{
    float th = 0.5235988f;
    TEST_ASSERT_TRUE(imu_sampler_init(&s, 3, LINK_IMU_KIND_WIRE_DIRECTION, 8));
    push_g(sinf(th), cosf(th), 0.0f, 8);
    TEST_ASSERT_TRUE(imu_sampler_sample(&s, 1234u, &m));
    TEST_ASSERT_EQUAL_UINT8(3u, m.node_id);
    TEST_ASSERT_EQUAL_UINT8(LINK_IMU_KIND_WIRE_DIRECTION, m.kind);
    TEST_ASSERT_EQUAL_UINT64(1234u, m.timestamp_us);
    TEST_ASSERT_FLOAT_WITHIN(1e-3f, cosf(th), m.v[0]);
    TEST_ASSERT_FLOAT_WITHIN(1e-3f, sinf(th), m.v[1]);
    TEST_ASSERT_EQUAL_FLOAT(0.0f, m.v[2]);
    TEST_ASSERT_FLOAT_WITHIN(1e-3f, 1.0f, m.magnitude_g);
    TEST_ASSERT_EQUAL_HEX8(LINK_IMU_MAGNITUDE_OK, m.flags);
    TEST_ASSERT_EQUAL_UINT32(0u, m.sample_seq);
    TEST_ASSERT_TRUE(imu_sampler_sample(&s, 1235u, &m));
    TEST_ASSERT_EQUAL_UINT32(1u, m.sample_seq);
}

/* Invariant: the frame IMU reports (tilt out of the wall plane, rotation about the normal, 0) in rad. */
static void test_tilt_kind(void)
{
    float rot = -0.1f, tilt = 0.05f;
    TEST_ASSERT_TRUE(imu_sampler_init(&s, 2, LINK_IMU_KIND_TILT, 4));
    push_g(sinf(rot) * cosf(tilt), cosf(rot) * cosf(tilt), sinf(tilt), 4);
    TEST_ASSERT_TRUE(imu_sampler_sample(&s, 0u, &m));
    TEST_ASSERT_EQUAL_UINT8(LINK_IMU_KIND_TILT, m.kind);
    TEST_ASSERT_FLOAT_WITHIN(1e-3f, tilt, m.v[0]);
    TEST_ASSERT_FLOAT_WITHIN(1e-3f, rot, m.v[1]);
    TEST_ASSERT_EQUAL_FLOAT(0.0f, m.v[2]);
}

/* Invariant: a reading far from 1 g is reported with MAGNITUDE_OK cleared and the last good angle kept;
 * before any good reading nothing is reported at all. */
static void test_bad_magnitude_keeps_last_good(void)
{
    TEST_ASSERT_TRUE(imu_sampler_init(&s, 0, LINK_IMU_KIND_WIRE_DIRECTION, 1));
    push_g(0.0f, 1.9f, 0.0f, 1);
    TEST_ASSERT_FALSE(imu_sampler_sample(&s, 0u, &m));
    push_g(0.0f, 1.0f, 0.0f, 1);
    TEST_ASSERT_TRUE(imu_sampler_sample(&s, 0u, &m));
    TEST_ASSERT_EQUAL_HEX8(LINK_IMU_MAGNITUDE_OK, m.flags);
    push_g(1.5f, 0.0f, 0.0f, 1);
    TEST_ASSERT_TRUE(imu_sampler_sample(&s, 0u, &m));
    TEST_ASSERT_EQUAL_HEX8(0u, m.flags);
    TEST_ASSERT_FLOAT_WITHIN(1e-3f, 1.0f, m.v[0]); /* still the 0 deg direction */
    TEST_ASSERT_FLOAT_WITHIN(1e-3f, 1.5f, m.magnitude_g);
}

/* Invariant: the filter averages the last `window` readings per axis (noise in, mean out). */
static void test_filter_averages(void)
{
    float a[3];
    TEST_ASSERT_TRUE(imu_sampler_init(&s, 0, LINK_IMU_KIND_WIRE_DIRECTION, 4));
    push_g(0.0f, 0.9f, 0.0f, 2);
    push_g(0.0f, 1.1f, 0.0f, 2);
    imu_sampler_accel_g(&s, a);
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, 1.0f, a[1]);
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, 0.0f, a[0]);
    push_g(0.0f, 1.1f, 0.0f, 4); /* the old readings leave the window */
    imu_sampler_accel_g(&s, a);
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, 1.1f, a[1]);
}

/* Invariant: g converts to MPU-6050 counts at 16384/g, rounded, saturated at the 16-bit range, NaN to 0. */
static void test_counts_from_g(void)
{
    TEST_ASSERT_EQUAL_INT16(16384, imu_sampler_counts_from_g(1.0f));
    TEST_ASSERT_EQUAL_INT16(-8192, imu_sampler_counts_from_g(-0.5f));
    TEST_ASSERT_EQUAL_INT16(32767, imu_sampler_counts_from_g(3.0f));
    TEST_ASSERT_EQUAL_INT16(-32768, imu_sampler_counts_from_g(-3.0f));
    TEST_ASSERT_EQUAL_INT16(0, imu_sampler_counts_from_g(NAN));
    TEST_ASSERT_EQUAL_INT16(2, imu_sampler_counts_from_g(1.5f / 16384.0f)); /* 1.5 counts rounds to even 2 */
}

/* Invariant: every sample the sampler builds is a valid protocol message (the encoder accepts it). */
static void test_sample_encodes(void)
{
    uint8_t out[LINK_MAX_ENCODED];
    link_tx_t tx;
    link_tx_init(&tx, NULL, 1u);
    TEST_ASSERT_TRUE(imu_sampler_init(&s, 0, LINK_IMU_KIND_WIRE_DIRECTION, 2));
    push_g(-0.7071f, 0.7071f, 0.02f, 2);
    TEST_ASSERT_TRUE(imu_sampler_sample(&s, 5u, &m));
    TEST_ASSERT_TRUE(link_encode_imu_sample(&tx, &m, out, sizeof out) > 0u);
    TEST_ASSERT_TRUE(imu_sampler_init(&s, 1, LINK_IMU_KIND_TILT, 2));
    push_g(0.3f, 0.95f, 0.1f, 2);
    TEST_ASSERT_TRUE(imu_sampler_sample(&s, 5u, &m));
    TEST_ASSERT_TRUE(link_encode_imu_sample(&tx, &m, out, sizeof out) > 0u);
}

/* Invariant: the argument rules at their edges (node 254 and window 1 and 128 are valid, either kind),
 * zeros before the first reading (not the filter's empty mean minus the offset, -2 g), and NULL
 * arguments refused without a sample (sequence unchanged). */
static void test_edges_and_empty_state(void)
{
    float a[3] = {9.0f, 9.0f, 9.0f};
    TEST_ASSERT_TRUE(imu_sampler_init(&s, 254, LINK_IMU_KIND_WIRE_DIRECTION, 1));
    TEST_ASSERT_TRUE(imu_sampler_init(&s, 0, LINK_IMU_KIND_TILT, 1));
    TEST_ASSERT_TRUE(imu_sampler_init(&s, 7, LINK_IMU_KIND_WIRE_DIRECTION, MOVING_AVG_MAX_WINDOW));
    imu_sampler_accel_g(&s, a);
    TEST_ASSERT_EQUAL_FLOAT(0.0f, a[0]);
    TEST_ASSERT_EQUAL_FLOAT(0.0f, a[1]);
    TEST_ASSERT_EQUAL_FLOAT(0.0f, a[2]);
    push_g(0.0f, 1.0f, 0.0f, 1);
    TEST_ASSERT_FALSE(imu_sampler_sample(NULL, 0u, &m));
    TEST_ASSERT_FALSE(imu_sampler_sample(&s, 0u, NULL));
    TEST_ASSERT_EQUAL_UINT32(0u, s.sample_seq);
    TEST_ASSERT_TRUE(imu_sampler_sample(&s, 0u, &m));
    TEST_ASSERT_EQUAL_UINT8(7u, m.node_id);
    TEST_ASSERT_EQUAL_UINT32(1u, s.sample_seq);
    TEST_ASSERT_EQUAL_INT16(32767, imu_sampler_counts_from_g(32767.0f / 16384.0f));
    TEST_ASSERT_EQUAL_INT16(-32768, imu_sampler_counts_from_g(-2.0f));
    TEST_ASSERT_EQUAL_INT16(32767, imu_sampler_counts_from_g(INFINITY));
    TEST_ASSERT_EQUAL_INT16(-32768, imu_sampler_counts_from_g(-INFINITY));
}

/* Invariant: the largest reading the sensor can give (every axis saturated, 2 sqrt(3) g) is reported
 * as measured and is still a valid message (inside the protocol's [0, 16] g), flagged not OK. */
static void test_saturated_reading_is_a_valid_message(void)
{
    const int16_t lo[3] = {-32768, -32768, -32768}, hi[3] = {32767, 32767, 32767};
    uint8_t out[LINK_MAX_ENCODED];
    link_tx_t tx;
    link_tx_init(&tx, NULL, 1u);
    TEST_ASSERT_TRUE(imu_sampler_init(&s, 4, LINK_IMU_KIND_WIRE_DIRECTION, 1));
    push_g(0.0f, 1.0f, 0.0f, 1);
    TEST_ASSERT_TRUE(imu_sampler_sample(&s, 0u, &m));
    float a[3];
    imu_sampler_push(&s, lo);
    imu_sampler_accel_g(&s, a);                    /* the signed range does not wrap through the offset */
    for (unsigned k = 0; k < 3u; k++) TEST_ASSERT_EQUAL_FLOAT(-2.0f, a[k]);
    TEST_ASSERT_TRUE(imu_sampler_sample(&s, 0u, &m));
    TEST_ASSERT_FLOAT_WITHIN(1e-5f, sqrtf(12.0f), m.magnitude_g);
    TEST_ASSERT_EQUAL_HEX8(0u, m.flags);
    TEST_ASSERT_TRUE(link_encode_imu_sample(&tx, &m, out, sizeof out) > 0u);
    imu_sampler_push(&s, hi);
    imu_sampler_accel_g(&s, a);
    for (unsigned k = 0; k < 3u; k++) TEST_ASSERT_EQUAL_FLOAT(32767.0f / 16384.0f, a[k]);
    TEST_ASSERT_TRUE(imu_sampler_sample(&s, 0u, &m));
    TEST_ASSERT_FLOAT_WITHIN(1e-3f, sqrtf(12.0f), m.magnitude_g);
    TEST_ASSERT_TRUE(link_encode_imu_sample(&tx, &m, out, sizeof out) > 0u);
}

/* Invariant: tilt is signed (towards the wall normal positive) and exact over the accepted range, up to
 * the steepest tilt wire_angle accepts (in-plane part 0.5 g: 1.047 rad); the magnitude counts every
 * axis; sampling again without a new reading gives the same sample. */
static void test_tilt_sign_and_range(void)
{
    const float tilts[] = {-0.6f, 0.0f, 0.3f, 1.0f};
    for (unsigned i = 0; i < sizeof tilts / sizeof tilts[0]; i++) {
        float t = tilts[i], rot = 0.2f;
        TEST_ASSERT_TRUE(imu_sampler_init(&s, 2, LINK_IMU_KIND_TILT, 1));
        push_g(sinf(rot) * cosf(t), cosf(rot) * cosf(t), sinf(t), 1);
        TEST_ASSERT_TRUE(imu_sampler_sample(&s, 0u, &m));
        TEST_ASSERT_EQUAL_HEX8(LINK_IMU_MAGNITUDE_OK, m.flags);
        TEST_ASSERT_FLOAT_WITHIN(1e-3f, t, m.v[0]);
        TEST_ASSERT_FLOAT_WITHIN(1e-3f, rot, m.v[1]);
        TEST_ASSERT_EQUAL_FLOAT(0.0f, m.v[2]);
        TEST_ASSERT_FLOAT_WITHIN(1e-3f, 1.0f, m.magnitude_g); /* |a| from all three axes */
        TEST_ASSERT_TRUE(imu_sampler_sample(&s, 0u, &m));     /* the reading stays usable */
        TEST_ASSERT_EQUAL_HEX8(LINK_IMU_MAGNITUDE_OK, m.flags);
        TEST_ASSERT_FLOAT_WITHIN(1e-3f, t, m.v[0]);
    }
}

/* Invariant: tilt is measured in the corrected (body) frame: a sensor mounted turned 90 deg about x,
 * once calibrated, reports the same tilt as an upright one (every row of the mounting matters). */
static void test_tilt_uses_the_mounting(void)
{
    const float th1 = 0.0f, th2 = 0.8f, t = 0.25f, rot = -0.3f;
    /* body b -> sensor a = (b0, -b2, b1) */
    const float a1[3] = {sinf(th1), 0.0f, cosf(th1)}, a2[3] = {sinf(th2), 0.0f, cosf(th2)};
    TEST_ASSERT_TRUE(imu_sampler_init(&s, 2, LINK_IMU_KIND_TILT, 1));
    TEST_ASSERT_EQUAL_INT(WIRE_ANGLE_OK, wire_angle_calibrate(&s.wa, a1, th1, a2, th2));
    float b0 = sinf(rot) * cosf(t), b1 = cosf(rot) * cosf(t), b2 = sinf(t);
    push_g(b0, -b2, b1, 1);
    TEST_ASSERT_TRUE(imu_sampler_sample(&s, 0u, &m));
    TEST_ASSERT_FLOAT_WITHIN(2e-3f, t, m.v[0]);
    TEST_ASSERT_FLOAT_WITHIN(2e-3f, rot, m.v[1]);
    push_g(b0, b2, b1, 1); /* tilted the other way */
    TEST_ASSERT_TRUE(imu_sampler_sample(&s, 0u, &m));
    TEST_ASSERT_FLOAT_WITHIN(2e-3f, -t, m.v[0]);
}

/* Guards: an init leaving a field (or padding) of the sampler to whatever memory held, for both kinds. */
static void test_init_sets_every_field(void)
{
    ASSERT_INIT_DEFINES_EVERY_BYTE(imu_sampler_t, TEST_ASSERT_TRUE(imu_sampler_init(x, 3, LINK_IMU_KIND_WIRE_DIRECTION, 8)));
    ASSERT_INIT_DEFINES_EVERY_BYTE(imu_sampler_t, TEST_ASSERT_TRUE(imu_sampler_init(x, 254, LINK_IMU_KIND_TILT, 1)));
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_init_rejects_bad_arguments);
    RUN_TEST(test_no_sample_before_a_reading);
    RUN_TEST(test_wire_direction);
    RUN_TEST(test_tilt_kind);
    RUN_TEST(test_bad_magnitude_keeps_last_good);
    RUN_TEST(test_filter_averages);
    RUN_TEST(test_counts_from_g);
    RUN_TEST(test_sample_encodes);
    RUN_TEST(test_edges_and_empty_state);
    RUN_TEST(test_saturated_reading_is_a_valid_message);
    RUN_TEST(test_tilt_sign_and_range);
    RUN_TEST(test_tilt_uses_the_mounting);
    RUN_TEST(test_init_sets_every_field);
    UNITY_END();
    return 0;
}
