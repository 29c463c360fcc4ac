// imu_node: MPU-6050 over I2C -> lib/imu_sampler (filter, wire angle) -> IMU-sample
// frames over WiFi TCP to the host (Arduino-ESP32 glue; no filtering or angle maths here).
//
// The accelerometer is read at 100 Hz (+-2 g, 16384 counts/g, DLPF 44 Hz);
// a sample is sent every 1/rate_hz s. Settings (provisioning console, docs/bench.md):
// host, port (default 5001), node (0..254), kind (wire | tilt), rate_hz (1..100).
// IMU samples are not commands, so they carry no MAC; the link key is not needed here.
// Mounting: console commands `mount1 DEG` and `mount2 DEG` (the wire or frame held at two
// known angles) compute the sensor->body rotation with wire_angle_calibrate and store it in NVS.
#include <Arduino.h>
#include <Preferences.h>
#include <WiFi.h>
#include <Wire.h>
#include <esp_timer.h>

#include "imu_sampler.h"
#include "link.h"
#include "../common/provision.h"

#define PIN_SDA 21
#define PIN_SCL 22
#define PIN_CONSOLE_BUTTON 0
#define MPU_ADDR 0x68         // AD0 low
#define MPU_WHO_AM_I 0x75     // reads 0x68 on an MPU-6050
#define MPU_PWR_MGMT_1 0x6B
#define MPU_CONFIG 0x1A
#define MPU_ACCEL_CONFIG 0x1C
#define MPU_ACCEL_XOUT_H 0x3B
#define READ_PERIOD_US 10000  // 100 Hz
#define FILTER_WINDOW 10      // readings averaged: 0.1 s
#define RECONNECT_MS 2000u

static imu_sampler_t g_imu;
static link_tx_t g_tx;
static WiFiClient g_client;
static provision::Secrets g_secrets;
static String g_host;
static uint16_t g_port;
static uint32_t g_read_errors, g_sent, g_send_fail;

static bool mpu_write(uint8_t reg, uint8_t value)
{
    Wire.beginTransmission(MPU_ADDR);
    Wire.write(reg);
    Wire.write(value);
    return Wire.endTransmission() == 0;
}

static bool mpu_read(uint8_t reg, uint8_t *out, size_t n)
{
    Wire.beginTransmission(MPU_ADDR);
    Wire.write(reg);
    if (Wire.endTransmission(false) != 0) return false;
    if (Wire.requestFrom((uint8_t)MPU_ADDR, (uint8_t)n) != n) return false;
    for (size_t i = 0; i < n; i++) out[i] = (uint8_t)Wire.read();
    return true;
}

static bool mpu_init()
{
    uint8_t who = 0;
    if (!mpu_read(MPU_WHO_AM_I, &who, 1) || who != 0x68) {
        Serial.printf("ERROR: no MPU-6050 at 0x%02x (WHO_AM_I 0x%02x)\n", MPU_ADDR, who);
        return false;
    }
    return mpu_write(MPU_PWR_MGMT_1, 0x01)     // wake, PLL on the gyro X clock
           && mpu_write(MPU_CONFIG, 0x03)      // DLPF 44 Hz: below the 50 Hz Nyquist of 100 Hz reads
           && mpu_write(MPU_ACCEL_CONFIG, 0x00);  // +-2 g
}

// Mean of one second of readings, g (sensor frame).
static bool average_g(float a[3])
{
    imu_sampler_t tmp;
    if (!imu_sampler_init(&tmp, 0, LINK_IMU_KIND_WIRE_DIRECTION, 100)) return false;
    for (unsigned k = 0; k < 100; k++) {
        uint8_t b[6];
        if (!mpu_read(MPU_ACCEL_XOUT_H, b, sizeof b)) return false;
        const int16_t raw[3] = {(int16_t)(b[0] << 8 | b[1]), (int16_t)(b[2] << 8 | b[3]),
                                (int16_t)(b[4] << 8 | b[5])};
        imu_sampler_push(&tmp, raw);
        delay(10);
    }
    imu_sampler_accel_g(&tmp, a);
    return true;
}

static bool mounting_command(Stream &io, const String &line)
{
    static float a1[3], th1;
    static bool have1 = false;
    const bool first = line.startsWith("mount1 "), second = line.startsWith("mount2 ");
    if (!first && !second) return false;
    const float th = line.substring(7).toFloat() * 0.017453293f;
    float a[3];
    if (!average_g(a)) {
        io.println("mount: error: MPU-6050 read failed");
        return true;
    }
    if (first) {
        memcpy(a1, a, sizeof a1);
        th1 = th;
        have1 = true;
        io.println("mount: first position taken; move to the second and `mount2 DEG`");
        return true;
    }
    wire_angle_t wa;
    wire_angle_init(&wa);
    wire_angle_status_t st = have1 ? wire_angle_calibrate(&wa, a1, th1, a, th) : WIRE_ANGLE_ERR_CALIBRATION;
    if (st != WIRE_ANGLE_OK) {
        io.printf("mount: error: calibration rejected (wire_angle status %d); nothing stored\n", (int)st);
        return true;
    }
    Preferences p;
    p.begin("wallbot", false);
    const bool ok = p.putBytes("mount", wa.r, sizeof wa.r) == sizeof wa.r;
    p.end();
    io.println(ok ? "mount: ok: rotation stored" : "mount: error: NVS write failed");
    return true;
}

// The stored mounting rotation, if any, replaces the identity.
static void load_mounting()
{
    float r[3][3];
    Preferences p;
    p.begin("wallbot", true);
    const bool ok = p.getBytesLength("mount") == sizeof r && p.getBytes("mount", r, sizeof r) == sizeof r;
    p.end();
    if (ok) memcpy(g_imu.wa.r, r, sizeof r);
    Serial.println(ok ? "mounting rotation loaded" : "no mounting rotation stored: identity");
}

static void keep_connected()
{
    static uint32_t last_try = 0;
    if (g_client.connected() || millis() - last_try < RECONNECT_MS) return;
    last_try = millis();
    if (WiFi.status() != WL_CONNECTED) return;  // WiFi.setAutoReconnect brings the station back
    if (g_client.connect(g_host.c_str(), g_port)) g_client.setNoDelay(true);
}

void setup()
{
    Serial.begin(115200);
    Wire.begin(PIN_SDA, PIN_SCL, 400000);
    bool mpu_ok = mpu_init();  // before the console, which the mounting commands need; retried below
    provision::load(g_secrets);
    if (g_secrets.ssid.length() == 0 || provision::get("host", "").length() == 0 ||
        provision::requested(Serial, PIN_CONSOLE_BUTTON, 3000)) {
        provision::console(Serial, mounting_command, "imu_node");
        provision::load(g_secrets);
    }
    memset(g_secrets.key, 0, sizeof g_secrets.key);
    g_host = provision::get("host", "");
    g_port = (uint16_t)provision::get_long("port", 5001, 1, 65535);
    const uint8_t node = (uint8_t)provision::get_long("node", 0, 0, 254);
    const uint8_t kind = provision::get("kind", "wire") == "tilt" ? LINK_IMU_KIND_TILT : LINK_IMU_KIND_WIRE_DIRECTION;
    if (!imu_sampler_init(&g_imu, node, kind, FILTER_WINDOW)) Serial.println("imu_sampler_init failed");
    load_mounting();
    link_tx_init(&g_tx, nullptr, 1u);
    while (!mpu_ok && !(mpu_ok = mpu_init())) delay(1000);
    WiFi.mode(WIFI_STA);
    WiFi.setSleep(false);
    WiFi.setAutoReconnect(true);
    WiFi.begin(g_secrets.ssid.c_str(), g_secrets.pass.c_str());
    Serial.printf("imu_node %u (%s) -> %s:%u at %ld Hz\n", (unsigned)node, kind ? "tilt" : "wire", g_host.c_str(),
                  (unsigned)g_port, provision::get_long("rate_hz", 10, 1, 100));
}

void loop()
{
    static int64_t next_read = esp_timer_get_time();
    static unsigned reads = 0;
    static const unsigned every = 100u / (unsigned)provision::get_long("rate_hz", 10, 1, 100);
    keep_connected();
    if (esp_timer_get_time() < next_read) {
        delayMicroseconds(200);
        return;
    }
    next_read += READ_PERIOD_US;
    uint8_t b[6];
    if (!mpu_read(MPU_ACCEL_XOUT_H, b, sizeof b)) {
        g_read_errors++;
        return;
    }
    const int16_t raw[3] = {(int16_t)(b[0] << 8 | b[1]), (int16_t)(b[2] << 8 | b[3]), (int16_t)(b[4] << 8 | b[5])};
    imu_sampler_push(&g_imu, raw);
    if (++reads % every != 0) return;
    link_imu_sample_t m;
    uint8_t frame[LINK_MAX_ENCODED];
    if (!imu_sampler_sample(&g_imu, (uint64_t)esp_timer_get_time(), &m)) return;
    size_t n = link_encode_imu_sample(&g_tx, &m, frame, sizeof frame);
    if (n == 0 || !g_client.connected()) return;
    if (g_client.write(frame, n) == n) g_sent++;
    else g_send_fail++;
}
