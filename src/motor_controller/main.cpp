// motor_controller: ESP32 board glue for lib/mc_core (Arduino-ESP32). No control logic here.
//
// Tick: a hardware timer fires every 10 ms; its ISR wakes the control task,
// which runs mc_core_run_tick (HAL read of five ADC channels -> tick -> HAL
// write of five PWM duties and direction pins). analogRead is not ISR-safe,
// hence the task; it has the highest priority and is pinned to the core that
// runs loop(), so loop() (the link, the main context of mc_core.h) never
// preempts a tick.
// Link: UART2 to the force_receiver bridge (authenticated); optionally the
// USB serial port (setting usb_link = 1) and the TWAI (CAN) port (can_link = 1),
// both bench options. Telemetry every tick on every port. CAN frames are
// reassembled by lib/link's link_can and fed to their mc_link exactly as UART
// bytes are; answers and telemetry go back segmented the same way.
// Calibration: the console command `cal` sweeps the DAC (GPIO25) looped to
// GPIO33 and stores the lib/adc_lut table in NVS. See docs/bench.md.
#include <Arduino.h>
#include <Preferences.h>
#include <bootloader_random.h>
#include <driver/twai.h>
#include <esp_random.h>
#include <esp_system.h>
#include <esp_timer.h>
#include <stdio.h>

#include "adc_lut.h"
#include "link_can.h"
#include "mc_core.h"
#include "mc_hal.h"
#include "mc_link.h"
#include "pins.h"
#include "../common/provision.h"

static mc_core_t g_core;
static mc_link_t g_bridge;
static mc_link_t g_usb;
static mc_link_t g_can;
static bool g_usb_link;
static bool g_can_link;
static link_can_tx_t g_can_tx;
static link_can_rx_t g_can_rx;     // one reassembly buffer per host id, about 20.6 kB
static uint32_t g_can_rx_errors;   // transfers lost to BAD_SEGMENT / TOO_LONG (the host resends on no ACK)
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

// At most PUMP_BYTES per loop() and port: the tick runs in its own task anyway, but bounded
// link work keeps telemetry and the other ports going under a flood (as in the sim).
static const size_t PUMP_BYTES = 1024;

static void pump(HardwareSerial &port, mc_link_t &link)
{
    uint8_t buf[256];
    int n;
    for (size_t budget = PUMP_BYTES; budget > 0 && (n = port.available()) > 0;) {
        size_t want = (size_t)n < sizeof buf ? (size_t)n : sizeof buf;
        size_t got = port.readBytes(buf, want < budget ? want : budget);
        if (got == 0) break;
        budget -= got;
        mc_link_feed(&link, buf, got);
    }
}

// This boot's session id from the hardware RNG with an entropy source on. Before WiFi or
// Bluetooth starts (this image never starts either) esp_random() gives only pseudo-random
// numbers; bootloader_random_enable() feeds the RNG from the SAR ADC's noise. It must be off
// again before the ADC is used (analogRead), so this runs first in setup().
static uint32_t draw_session()
{
    uint32_t session;
    bootloader_random_enable();
    esp_fill_random(&session, sizeof session);
    bootloader_random_disable();
    return session;
}

// ---- TWAI (CAN) port: 500 kbit/s classic frames, segmented as hil/link/wallbot.dbc maps them -------
#if CAN_BITRATE_KBPS != 500
#error "can_start() uses TWAI_TIMING_CONFIG_500KBITS(): change both together"
#endif
// TX: a telemetry frame is 23 segments (link.can_telemetry_frames, python -m hil.link_bench), a full-size
// answer (PONG, ACK) 5..7: room for three ticks' worth and an answer.
// RX: a 100 x 5 batch is 341 segments arriving about 4 per ms; loop() drains the queue every ~1 ms.
static const uint32_t CAN_TX_QUEUE = 80;
static const uint32_t CAN_RX_QUEUE = 128;
static_assert((LINK_CAN_ID_HOST_BASE & 0xFu) == 0 && LINK_CAN_TYPES <= 16, "host ids fit one 16-id filter");

static bool can_start()
{
    link_can_tx_init(&g_can_tx, LINK_CAN_NODE_CONTROLLER);
    link_can_rx_init(&g_can_rx, LINK_CAN_NODE_CONTROLLER);  // takes the host's ids
    twai_general_config_t g =
        TWAI_GENERAL_CONFIG_DEFAULT((gpio_num_t)PIN_CAN_TX, (gpio_num_t)PIN_CAN_RX, TWAI_MODE_NORMAL);
    g.tx_queue_len = CAN_TX_QUEUE;
    g.rx_queue_len = CAN_RX_QUEUE;
    twai_timing_config_t t = TWAI_TIMING_CONFIG_500KBITS();
    // Single filter, standard frames: bits 31..21 id, 20 RTR, 19..0 data bytes; mask bit 1 = don't care.
    // Passes data frames with ids HOST_BASE..HOST_BASE+15 only (link_can ignores the unused ones).
    twai_filter_config_t f;
    f.acceptance_code = (uint32_t)LINK_CAN_ID_HOST_BASE << 21;
    f.acceptance_mask = (0xFu << 21) | 0xFFFFFu;
    f.single_filter = true;
    return twai_driver_install(&g, &t, &f) == ESP_OK && twai_start() == ESP_OK;
}

// mc_link write function: queues one frame's segments, all of them or none (a frame cut short would
// only reach the host as BAD_SEGMENT). Never blocks: twai_transmit with 0 ticks.
static void can_write(void *, const uint8_t *bytes, size_t len)
{
    twai_status_info_t st;
    if (link_can_tx_start(&g_can_tx, bytes, len) != LINK_OK || twai_get_status_info(&st) != ESP_OK ||
        st.state != TWAI_STATE_RUNNING || st.msgs_to_tx + link_can_tx_remaining(&g_can_tx) > CAN_TX_QUEUE) {
        g_dropped_tx++;
        return;
    }
    twai_message_t m = {};  // 11-bit id, data frame
    m.data_length_code = LINK_CAN_DATA_BYTES;
    link_can_frame_t f;
    while (link_can_tx_next(&g_can_tx, &f)) {
        m.identifier = f.id;
        memcpy(m.data, f.data, LINK_CAN_DATA_BYTES);
        if (twai_transmit(&m, 0) != ESP_OK) {  // only if the bus failed meanwhile
            g_dropped_tx++;
            return;
        }
    }
}

// Drains the RX queue (bounded per call) into the reassembler; a completed frame goes to mc_link.
// Restarts the controller after bus-off (cable pulled, no termination), as the driver requires.
static void can_pump()
{
    twai_message_t m;
    for (uint32_t k = 0; k < CAN_RX_QUEUE && twai_receive(&m, 0) == ESP_OK; k++) {
        if (m.extd || m.rtr) continue;  // the filter passes neither; belt and braces
        const uint8_t *wire;
        size_t len;
        link_reason_t r = link_can_rx_push(&g_can_rx, (uint16_t)m.identifier, m.data, m.data_length_code, &wire, &len);
        if (r == LINK_OK) {
            mc_link_feed(&g_can, wire, len);
        } else if (r != LINK_PENDING) {
            g_can_rx_errors++;
            mc_link_reject(&g_can, r);  // the host learns why its transfer went nowhere
        }
    }
    twai_status_info_t st;
    if (twai_get_status_info(&st) != ESP_OK) return;
    if (st.state == TWAI_STATE_BUS_OFF) twai_initiate_recovery();  // ends in STOPPED after 128 x 11 recessive bits
    else if (st.state == TWAI_STATE_STOPPED) twai_start();
}

// An optional bench port: setting `<name>_link 1` opens it; `<name>_unauth 1` lets it take unsigned
// commands (bench only: said on the console and flagged in every telemetry frame). True if opened.
static bool open_bench_port(const char *name, mc_link_t &ml, const uint8_t *key, size_t key_len, uint32_t session,
                            mc_link_write_fn write, void *ctx)
{
    char setting[16];
    snprintf(setting, sizeof setting, "%s_link", name);
    if (provision::get_long(setting, 0, 0, 1) != 1) return false;
    snprintf(setting, sizeof setting, "%s_unauth", name);
    const bool unauth = provision::get_long(setting, 0, 0, 1) == 1;
    if (unauth) Serial.printf("WARNING: %s link accepts UNAUTHENTICATED commands (bench mode)\n", name);
    return mc_link_init(&ml, &g_core, key, key_len, session, unauth, write, ctx) == LINK_OK;
}

void setup()
{
    const uint32_t session = draw_session();  // before any analogRead: the entropy source is the ADC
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

    const uint8_t *key = have_key ? secrets.key : nullptr;
    const size_t key_len = have_key ? secrets.key_len : 0;
    Serial2.setRxBufferSize(4096);  // a whole 2 kB batch frame fits
    Serial2.begin(BRIDGE_BAUD, SERIAL_8N1, PIN_BRIDGE_RX, PIN_BRIDGE_TX);
    mc_link_init(&g_bridge, &g_core, key, key_len, session, false, uart_write, &Serial2);
    g_can_link = open_bench_port("can", g_can, key, key_len, session, can_write, nullptr);
    if (g_can_link) {
        g_can_link = can_start();
        if (g_can_link) Serial.printf("CAN link: TWAI TX GPIO%d RX GPIO%d, %u kbit/s\n", PIN_CAN_TX, PIN_CAN_RX,
                                      CAN_BITRATE_KBPS);
        else Serial.println("ERROR: TWAI driver did not start: CAN link off");
    }
    g_usb_link = open_bench_port("usb", g_usb, key, key_len, session, uart_write, &Serial);
    if (g_usb_link) {
        Serial.println("USB serial is now a link port (binary frames from here on)");
        Serial.flush();
    }
    memset(secrets.key, 0, sizeof secrets.key);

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
    if (g_can_link) can_pump();

    mc_telemetry_t t;
    if (!mc_core_get_telemetry(&g_core, &t)) return;
    if (t.tick != last_sent) {
        const uint64_t us = g_tick_us[t.tick & 3u];
        mc_link_send_snapshot(&g_bridge, &t, us);
        if (g_usb_link) mc_link_send_snapshot(&g_usb, &t, us);
        if (g_can_link) mc_link_send_snapshot(&g_can, &t, us);
        last_sent = t.tick;
    }
    // Once the filters are full (1 s) with no drive, take each sensor's zero-current offset.
    if (!zeroed && t.tick > 150 && t.state == MC_STATE_IDLE) {
        mc_core_calibrate_zero(&g_core);
        zeroed = true;
    }
    delay(1);
}
