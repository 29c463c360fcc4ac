/* DECLARATION-ONLY stand-in (tools/esp32_decls/README.md): not Arduino-ESP32.
 * WiFi station, TCP client and server. 3.x moved the sockets to the Network
 * library (NetworkClient/NetworkServer; WiFiClient/WiFiServer are their
 * aliases) and deprecated WiFiServer::available() for accept(), which 2.x
 * also has. */
#pragma once
#include "Arduino.h"

typedef enum { WIFI_MODE_NULL = 0, WIFI_MODE_STA, WIFI_MODE_AP, WIFI_MODE_APSTA, WIFI_MODE_MAX } wifi_mode_t;
#define WIFI_OFF WIFI_MODE_NULL
#define WIFI_STA WIFI_MODE_STA
#define WIFI_AP WIFI_MODE_AP
#define WIFI_AP_STA WIFI_MODE_APSTA

typedef enum {
    WL_NO_SHIELD = 255,
    WL_IDLE_STATUS = 0,
    WL_NO_SSID_AVAIL = 1,
    WL_SCAN_COMPLETED = 2,
    WL_CONNECTED = 3,
    WL_CONNECT_FAILED = 4,
    WL_CONNECTION_LOST = 5,
    WL_DISCONNECTED = 6
} wl_status_t;

class Client : public Stream {
public:
    virtual int connect(const char *host, uint16_t port) = 0;
    virtual int read(uint8_t *buf, size_t size) = 0;
    virtual void stop() = 0;
    virtual uint8_t connected() = 0;
    virtual operator bool() = 0;
    using Stream::read;
};

#if ESP_ARDUINO_VERSION_MAJOR >= 3
#define WALLBOT_DECL_CLIENT NetworkClient
#define WALLBOT_DECL_SERVER NetworkServer
#else
#define WALLBOT_DECL_CLIENT WiFiClient
#define WALLBOT_DECL_SERVER WiFiServer
#endif

class WALLBOT_DECL_CLIENT : public Client {
public:
    WALLBOT_DECL_CLIENT();
    WALLBOT_DECL_CLIENT(const WALLBOT_DECL_CLIENT &other);
    ~WALLBOT_DECL_CLIENT() override;
    WALLBOT_DECL_CLIENT &operator=(const WALLBOT_DECL_CLIENT &other);
    int connect(const char *host, uint16_t port) override;
    int connect(const char *host, uint16_t port, int32_t timeout_ms);
    size_t write(uint8_t data) override;
    size_t write(const uint8_t *buf, size_t size) override;
    using Print::write;
    int available() override;
    int read() override;
    int read(uint8_t *buf, size_t size) override;
    int peek() override;
    void flush() override;
    void stop() override;
    uint8_t connected() override;
    operator bool() override;
    int setNoDelay(bool nodelay);
    bool getNoDelay();
};

class WALLBOT_DECL_SERVER {
public:
    WALLBOT_DECL_SERVER(uint16_t port = 80, uint8_t max_clients = 4);
    ~WALLBOT_DECL_SERVER();
#if ESP_ARDUINO_VERSION_MAJOR >= 3
    WALLBOT_DECL_CLIENT available() __attribute__((deprecated("Renamed to accept().")));
#else
    WALLBOT_DECL_CLIENT available();
#endif
    WALLBOT_DECL_CLIENT accept();
    void begin(uint16_t port = 0);
    void begin(uint16_t port, int reuse_enable);
    void setNoDelay(bool nodelay);
    bool getNoDelay();
    bool hasClient();
    void end();
    void close();
    void stop();
    operator bool();
};

#if ESP_ARDUINO_VERSION_MAJOR >= 3
typedef NetworkClient WiFiClient;
typedef NetworkServer WiFiServer;
#endif
#undef WALLBOT_DECL_CLIENT
#undef WALLBOT_DECL_SERVER

class WiFiClass {
public:
    wl_status_t begin(const char *ssid, const char *passphrase = NULL, int32_t channel = 0,
                      const uint8_t *bssid = NULL, bool connect = true);
    bool disconnect(bool wifioff = false, bool eraseap = false);
    wl_status_t status();
    int8_t RSSI();
    bool mode(wifi_mode_t m);
    wifi_mode_t getMode();
    bool setSleep(bool enabled);
    bool getSleep();
    bool setAutoReconnect(bool autoReconnect);
    bool getAutoReconnect();
    bool isConnected();
};
extern WiFiClass WiFi;
