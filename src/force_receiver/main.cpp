// force_receiver: WiFi TCP <-> UART bridge to the motor controller (Arduino-ESP32 glue).
//
// Forwards whole, valid frames only, byte for byte (lib/frame_gate over lib/link):
//   TCP -> UART: COBS, CRC, version, length, type, and for commands the MAC over
//                the controller's session plus a fresh sequence number; anything
//                else is dropped and counted, so nothing unauthenticated reaches
//                the controller's UART.
//   UART -> TCP: the controller's answers and telemetry, whole frames only; a
//                PONG teaches the bridge the controller's session (the MAC covers it).
// One TCP client at a time: a new connection replaces the old one (a host that
// reconnects after a WiFi drop need not wait for the dead socket to time out).
// WiFi reconnects by itself; link statistics go to the USB serial port every
// 10 s. Pins and settings: docs/bench.md.
#include <Arduino.h>
#include <WiFi.h>

#include "frame_gate.h"
#include "link.h"
#include "../common/provision.h"

#define PIN_UART_RX 16  // to the motor controller's TX (GPIO17)
#define PIN_UART_TX 17  // to the motor controller's RX (GPIO16)
#define PIN_CONSOLE_BUTTON 0
#define UART_BAUD 921600u  // the motor controller's BRIDGE_BAUD
#define STATS_PERIOD_MS 10000u
#define WIFI_RETRY_MS 10000u

static link_auth_t g_auth;
static frame_gate_t g_up;    // TCP -> UART
static frame_gate_t g_down;  // UART -> TCP
static WiFiServer g_server;  // port set at begin()
static WiFiClient g_client;
static provision::Secrets g_secrets;
static uint32_t g_clients, g_wifi_reconnects, g_uart_full, g_tcp_short;

static void print_stats()
{
    Serial.printf("BRIDGE STATS wifi=%s rssi_dbm=%d reconnects=%u clients=%u client=%s "
                  "up_passed=%u up_dropped=%u bad_mac=%u mac_required=%u stale_seq=%u bad_crc=%u uart_full=%u "
                  "down_passed=%u down_dropped=%u tcp_short=%u session=%08x\n",
                  WiFi.status() == WL_CONNECTED ? "up" : "down", (int)WiFi.RSSI(), (unsigned)g_wifi_reconnects,
                  (unsigned)g_clients, g_client.connected() ? "yes" : "no", (unsigned)g_up.stats.passed,
                  (unsigned)g_up.stats.dropped, (unsigned)g_up.stats.by_reason[LINK_ERR_BAD_MAC],
                  (unsigned)g_up.stats.by_reason[LINK_ERR_MAC_REQUIRED],
                  (unsigned)g_up.stats.by_reason[LINK_ERR_STALE_SEQUENCE],
                  (unsigned)g_up.stats.by_reason[LINK_ERR_BAD_CRC], (unsigned)g_uart_full,
                  (unsigned)g_down.stats.passed, (unsigned)g_down.stats.dropped, (unsigned)g_tcp_short,
                  (unsigned)g_auth.session);
}

static void keep_wifi()
{
    static uint32_t down_since = 0;
    if (WiFi.status() == WL_CONNECTED) {
        down_since = 0;
        return;
    }
    if (down_since == 0) down_since = millis() | 1u;
    if (millis() - down_since > WIFI_RETRY_MS) {
        WiFi.disconnect();
        WiFi.begin(g_secrets.ssid.c_str(), g_secrets.pass.c_str());
        g_wifi_reconnects++;
        down_since = millis() | 1u;
    }
}

static void accept_client()
{
    if (!g_server.hasClient()) return;
    WiFiClient c = g_server.accept();  // accept(): 2.x and 3.x (3.x deprecates available())
    if (g_client) g_client.stop();
    g_client = c;
    g_client.setNoDelay(true);
    g_clients++;
    // A frame the old client left half-sent is dropped; the replay window stays (a new
    // client must not be able to replay what an earlier one sent in this session).
    frame_gate_feed(&g_up, 0u, nullptr);
}

void setup()
{
    Serial.begin(115200);
    bool have_key = provision::load(g_secrets);
    if (!have_key || g_secrets.ssid.length() == 0 || provision::requested(Serial, PIN_CONSOLE_BUTTON, 3000)) {
        if (!have_key) Serial.println("no link key provisioned");
        provision::console(Serial, nullptr, "force_receiver");
        have_key = provision::load(g_secrets);
    }
    if (!have_key || link_auth_init(&g_auth, g_secrets.key, g_secrets.key_len, 0u) != LINK_OK) {
        // Without a key no command could be verified: forward nothing rather than anything.
        Serial.println("ERROR: no valid link key: bridge disabled; reset and provision");
        for (;;) delay(1000);
    }
    memset(g_secrets.key, 0, sizeof g_secrets.key);
    const link_rx_config_t up_cfg = {&g_auth, 0u};   // commands need the MAC
    const link_rx_config_t down_cfg = {nullptr, 0u}; // controller frames are not commands
    frame_gate_init(&g_up, &up_cfg);
    frame_gate_init(&g_down, &down_cfg);

    Serial2.setRxBufferSize(4096);
    Serial2.begin(UART_BAUD, SERIAL_8N1, PIN_UART_RX, PIN_UART_TX);
    WiFi.mode(WIFI_STA);
    WiFi.setSleep(false);  // modem sleep adds up to ~100 ms of latency
    WiFi.setAutoReconnect(true);
    WiFi.begin(g_secrets.ssid.c_str(), g_secrets.pass.c_str());
    const uint16_t port = (uint16_t)provision::get_long("port", 5000, 1, 65535);
    g_server.begin(port);
    g_server.setNoDelay(true);
    Serial.printf("force_receiver: TCP port %u, UART %u baud\n", (unsigned)port, (unsigned)UART_BAUD);
}

void loop()
{
    static uint32_t last_stats = 0;
    uint8_t buf[512];
    keep_wifi();
    accept_client();

    // TCP -> UART
    while (g_client && g_client.available() > 0) {
        int n = g_client.read(buf, sizeof buf);
        for (int i = 0; i < n; i++) {
            size_t len = frame_gate_feed(&g_up, buf[i], nullptr);
            if (len == 0) continue;
            if ((size_t)Serial2.availableForWrite() >= len) Serial2.write(g_up.buf, len);
            else g_uart_full++;  // never half a frame
        }
    }
    // UART -> TCP
    while (Serial2.available() > 0) {
        size_t n = Serial2.readBytes(buf, min((size_t)Serial2.available(), sizeof buf));
        for (size_t i = 0; i < n; i++) {
            size_t len = frame_gate_feed(&g_down, buf[i], nullptr);
            if (len == 0) continue;
            if (frame_gate_learn_session(&g_down, &g_auth)) frame_gate_new_session(&g_up);  // controller rebooted
            if (g_client.connected() && g_client.write(g_down.buf, len) != len) g_tcp_short++;
        }
    }
    if (millis() - last_stats >= STATS_PERIOD_MS) {
        last_stats = millis();
        print_stats();
    }
    delay(1);
}
