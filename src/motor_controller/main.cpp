// motor_controller: ESP32 board glue for lib/mc_core (Arduino-ESP32). No control logic here.
//
// Tick: a hardware timer fires every 10 ms; its ISR wakes the control task,
// which runs mc_core_run_tick (HAL read of five ADC channels -> tick -> HAL
// write of five PWM duties and direction pins). analogRead is not ISR-safe,
// hence the task; it has the highest priority and is pinned to the core that
// runs loop(), so loop() (the link, the main context of mc_core.h) never
// preempts a tick.
// Link: UART2 to the force_receiver bridge (authenticated); optionally the
// USB serial port (setting usb_link = 1; bench). Telemetry every tick.
// Calibration: the console command `cal` sweeps the DAC (GPIO25) looped to
// GPIO33 and stores the lib/adc_lut table in NVS. See docs/bench.md.
#include <Arduino.h>
#include <Preferences.h>
#include <esp_system.h>
#include <esp_timer.h>

#include "adc_lut.h"
#include "mc_core.h"
#include "mc_hal.h"
#include "mc_link.h"
#include "pins.h"
#include "../common/provision.h"

static mc_core_t g_core;
static mc_link_t g_bridge;
static mc_link_t g_usb;
static bool g_usb_link;
static TaskHandle_t g_tick_task;
static hw_timer_t *g_timer;
// Start time of the last ticks, by tick & 3: loop() stamps each telemetry frame with its own tick's time.
static volatile uint64_t g_tick_us[4];
static uint32_t g_dropped_tx;

// ---- PWM (LEDC): Arduino-ESP32 3.x addresses a pin, 2.x a channel ----------------------------------
static void pwm_init(unsigned m)
{
#if ESP_ARDUINO_VERSION_MAJOR >= 3
    ledcAttach(PIN_PWM[m], PWM_FREQ_HZ, PWM_RES_BITS);
#else
    ledcSetup(m, PWM_FREQ_HZ, PWM_RES_BITS);
    ledcAttachPin(PIN_PWM[m], m);
#endif
}

static void pwm_write(unsigned m, uint8_t duty)
{
#if ESP_ARDUINO_VERSION_MAJOR >= 3
    ledcWrite(PIN_PWM[m], duty);
#else
    ledcWrite(m, duty);
#endif
}

// ---- HAL (mc_hal.h) -----------------------------------------------------------------------------
void mc_hal_read_adc(uint16_t raw[MC_NUM_MOTORS])
{
    for (unsigned m = 0; m < MC_NUM_MOTORS; m++) raw[m] = (uint16_t)analogRead(PIN_CURRENT_SENSE[m]);
}

void mc_hal_write_outputs(const mc_outputs_t *out)
{
    static int8_t last_dir[MC_NUM_MOTORS];
    for (unsigned m = 0; m < MC_NUM_MOTORS; m++) {
        if (out->direction[m] != last_dir[m]) {
            pwm_write(m, 0);  // never reverse a bridge under drive
            digitalWrite(PIN_DIR[m], out->direction[m] < 0 ? LOW : HIGH);
            last_dir[m] = out->direction[m];
        }
        pwm_write(m, out->duty[m]);
    }
}

uint64_t mc_hal_micros(void) { return (uint64_t)esp_timer_get_time(); }

bool mc_hal_storage_load(uint8_t *buf, size_t cap, size_t *len)
{
    Preferences p;
    p.begin("wallbot", true);
    size_t n = p.getBytesLength("adc_lut");
    bool ok = n > 0 && n <= cap && p.getBytes("adc_lut", buf, n) == n;
    p.end();
    if (ok) *len = n;
    return ok;
}

bool mc_hal_storage_save(const uint8_t *buf, size_t len)
{
    Preferences p;
    p.begin("wallbot", false);
    bool ok = p.putBytes("adc_lut", buf, len) == len;
    p.end();
    return ok;
}

// ---- tick ---------------------------------------------------------------------------------------
static void IRAM_ATTR on_timer()
{
    BaseType_t woken = pdFALSE;
    vTaskNotifyGiveFromISR(g_tick_task, &woken);
    if (woken) portYIELD_FROM_ISR();
}

static void tick_task(void *)
{
    for (;;) {
        ulTaskNotifyTake(pdTRUE, portMAX_DELAY);
        g_tick_us[mc_core_next_tick(&g_core) & 3u] = (uint64_t)esp_timer_get_time();
        mc_core_run_tick(&g_core);
    }
}

static void timer_start()
{
#if ESP_ARDUINO_VERSION_MAJOR >= 3
    g_timer = timerBegin(1000000);  // 1 MHz
    timerAttachInterrupt(g_timer, &on_timer);
    timerAlarm(g_timer, 10000, true, 0);  // every 10 000 us, auto-reload
#else
    g_timer = timerBegin(0, 80, true);  // 80 MHz APB / 80 = 1 MHz
    timerAttachInterrupt(g_timer, &on_timer, true);
    timerAlarmWrite(g_timer, 10000, true);
    timerAlarmEnable(g_timer);
#endif
}

// ---- calibration: DAC -> ADC loop-back sweep into NVS ---------------------------------------------
static bool calibrate(Stream &io, const String &line)
{
    if (line != "cal") return false;
    static float volts[ADC_LUT_MAX_SWEEP];
    static uint16_t raw[ADC_LUT_MAX_SWEEP];
    // The DAC's reference is its supply: measure VDD3P3 on the bench and `set dac_vdd_mv`.
    const float vdd = (float)provision::get_long("dac_vdd_mv", 3300, 3000, 3600) / 1000.0f;
    io.printf("cal: sweeping DAC GPIO%d -> ADC GPIO%d, 256 levels x 16 readings, VDD %.3f V\n", PIN_CAL_DAC,
              PIN_CAL_ADC, (double)vdd);
    for (unsigned v = 0; v < ADC_LUT_MAX_SWEEP; v++) {
        dacWrite(PIN_CAL_DAC, (uint8_t)v);
        delay(3);  // settle
        uint32_t sum = 0;
        for (unsigned k = 0; k < 16; k++) sum += (uint32_t)analogRead(PIN_CAL_ADC);
        raw[v] = (uint16_t)((sum + 8u) / 16u);
        volts[v] = vdd * (float)v / 255.0f;
    }
    dacWrite(PIN_CAL_DAC, 0);
    adc_lut_t lut;
    adc_lut_status_t st = adc_lut_build(&lut, volts, raw, ADC_LUT_MAX_SWEEP);
    if (st != ADC_LUT_OK) {
        io.printf("cal: error: sweep rejected (adc_lut status %d): is the jumper GPIO%d-GPIO%d in place? "
                  "Stored table unchanged.\n", (int)st, PIN_CAL_DAC, PIN_CAL_ADC);
        return true;
    }
    uint8_t image[ADC_LUT_IMAGE_BYTES];
    adc_lut_serialise(&lut, image, sizeof image);
    if (mc_hal_storage_save(image, sizeof image))
        io.printf("cal: ok: table stored (raw %u..%u over the sweep), in use after `done`\n", (unsigned)raw[0],
                  (unsigned)raw[ADC_LUT_MAX_SWEEP - 1]);
    else
        io.println("cal: error: NVS write failed");
    return true;
}

// ---- link ports ----------------------------------------------------------------------------------
static void uart_write(void *ctx, const uint8_t *bytes, size_t len)
{
    HardwareSerial *s = static_cast<HardwareSerial *>(ctx);
    if ((size_t)s->availableForWrite() >= len) s->write(bytes, len);
    else g_dropped_tx++;  // a frame that does not fit is dropped whole, never sent in part
}

static void pump(HardwareSerial &port, mc_link_t &link)
{
    uint8_t buf[256];
    int n;
    while ((n = port.available()) > 0) {
        size_t got = port.readBytes(buf, n < (int)sizeof buf ? (size_t)n : sizeof buf);
        mc_link_feed(&link, buf, got);
    }
}

void setup()
{
    Serial.begin(USB_BAUD);
    for (unsigned m = 0; m < MC_NUM_MOTORS; m++) {
        pinMode(PIN_DIR[m], OUTPUT);
        digitalWrite(PIN_DIR[m], HIGH);
        pwm_init(m);
        pwm_write(m, 0);
    }
    analogReadResolution(12);
    analogSetAttenuation(ADC_11db);  // 0..~3.1 V: the Hall sensor's range; the table fixes the curve

    provision::Secrets secrets;
    bool have_key = provision::load(secrets);
    if (!have_key || provision::requested(Serial, PIN_CONSOLE_BUTTON, 3000)) {
        if (!have_key) Serial.println("no link key provisioned");
        provision::console(Serial, calibrate, "motor_controller");
        have_key = provision::load(secrets);
    }

    if (mc_core_init(&g_core, nullptr) != MC_CONFIG_OK) Serial.println("mc_core_init failed");
    adc_lut_status_t st = mc_core_load_adc_table_from_storage(&g_core);
    if (st == ADC_LUT_OK) Serial.println("ADC table loaded from NVS");
    else Serial.printf("WARNING: no valid ADC table in NVS (status %d): ideal line; run `cal`\n", (int)st);

    const uint32_t session = esp_random();
    Serial2.setRxBufferSize(4096);  // a whole 2 kB batch frame fits
    Serial2.begin(BRIDGE_BAUD, SERIAL_8N1, PIN_BRIDGE_RX, PIN_BRIDGE_TX);
    mc_link_init(&g_bridge, &g_core, have_key ? secrets.key : nullptr, have_key ? secrets.key_len : 0, session,
                 false, uart_write, &Serial2);
    g_usb_link = provision::get_long("usb_link", 0, 0, 1) == 1;
    if (g_usb_link) {
        const bool unauth = provision::get_long("usb_unauth", 0, 0, 1) == 1;
        if (unauth) Serial.println("WARNING: USB link accepts UNAUTHENTICATED commands (bench mode)");
        Serial.println("USB serial is now a link port (binary frames from here on)");
        Serial.flush();
        mc_link_init(&g_usb, &g_core, have_key ? secrets.key : nullptr, have_key ? secrets.key_len : 0, session,
                     unauth, uart_write, &Serial);
    }
    memset(secrets.key, 0, sizeof secrets.key);
    // TWAI (CAN) link: not built yet, lib/link has no C segmentation of frames into CAN segments
    // (docs/firmware-images.md).

    xTaskCreatePinnedToCore(tick_task, "mc_tick", 4096, nullptr, configMAX_PRIORITIES - 1, &g_tick_task,
                            ARDUINO_RUNNING_CORE);
    timer_start();
}

void loop()
{
    static uint32_t last_sent = UINT32_MAX;
    static bool zeroed = false;
    pump(Serial2, g_bridge);
    if (g_usb_link) pump(Serial, g_usb);

    mc_telemetry_t t;
    if (!mc_core_get_telemetry(&g_core, &t)) return;
    if (t.tick != last_sent) {
        const uint64_t us = g_tick_us[t.tick & 3u];
        mc_link_send_snapshot(&g_bridge, &t, us);
        if (g_usb_link) mc_link_send_snapshot(&g_usb, &t, us);
        last_sent = t.tick;
    }
    // Once the filters are full (1 s) with no drive, take each sensor's zero-current offset.
    if (!zeroed && t.tick > 150 && t.state == MC_STATE_IDLE) {
        mc_core_calibrate_zero(&g_core);
        zeroed = true;
    }
    delay(1);
}
