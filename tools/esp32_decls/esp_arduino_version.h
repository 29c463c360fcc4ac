/* DECLARATION-ONLY stand-in (tools/esp32_decls/README.md): not Arduino-ESP32.
 * The core version the glue is checked against: 2.x or 3.x, chosen by
 * tools/glue_check.sh through WALLBOT_DECLS_ARDUINO_MAJOR. */
#pragma once
#if !defined(WALLBOT_DECLS_ARDUINO_MAJOR) || (WALLBOT_DECLS_ARDUINO_MAJOR != 2 && WALLBOT_DECLS_ARDUINO_MAJOR != 3)
#error "tools/esp32_decls: define WALLBOT_DECLS_ARDUINO_MAJOR as 2 or 3 (tools/glue_check.sh does)"
#endif
#define ESP_ARDUINO_VERSION_MAJOR WALLBOT_DECLS_ARDUINO_MAJOR
#define ESP_ARDUINO_VERSION_MINOR 0
#define ESP_ARDUINO_VERSION_PATCH 0
#define ESP_ARDUINO_VERSION_VAL(major, minor, patch) (((major) << 16) | ((minor) << 8) | (patch))
#define ESP_ARDUINO_VERSION \
    ESP_ARDUINO_VERSION_VAL(ESP_ARDUINO_VERSION_MAJOR, ESP_ARDUINO_VERSION_MINOR, ESP_ARDUINO_VERSION_PATCH)
