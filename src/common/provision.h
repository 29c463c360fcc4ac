// Serial provisioning shared by the three ESP32 images (Arduino-ESP32 glue).
//
// Secrets (the link key, WiFi credentials) and per-board settings live in NVS
// (Preferences namespace "wallbot"), written over the USB serial console at
// flash time: never in the repository, never printed back (the key is shown
// only as its length and an 8-hex-digit fingerprint).
//
// The console starts when the BOOT button (GPIO0) is held at reset, or when
// "provision" is typed within 3 s of reset, or when the image has no link key
// yet. Commands, one per line (115200 baud, `pio device monitor`):
//   key <hex>            link key, 32..128 hex digits (16..64 bytes; shorter ones are refused)
//   wifi <ssid> <pass>   WiFi credentials (force_receiver, imu_node)
//   set <name> <value>   a setting (names per image, see docs/bench.md)
//   show                 what is stored
//   erase                clears the namespace
//   done                 leaves the console and starts the image
// plus the image's own commands (the motor controller's `cal`).
#pragma once

#include <Arduino.h>

namespace provision {

struct Secrets {
    uint8_t key[64];
    size_t key_len;  // 0: no key provisioned (or a stored one shorter than LINK_KEY_MIN_BYTES)
    String ssid;
    String pass;
};

// Loads what is stored. Returns false if no link key is provisioned.
bool load(Secrets &s);

// A stored setting, or dflt.
String get(const char *name, const char *dflt);
long get_long(const char *name, long dflt, long lo, long hi);

// An image-specific console command: returns true if it handled the line.
typedef bool (*Extra)(Stream &io, const String &line);

// True if the console was asked for (button held, or "provision" typed in window_ms).
bool requested(Stream &io, uint8_t button_pin, uint32_t window_ms);

// Runs the console until "done". extra may be nullptr.
void console(Stream &io, Extra extra, const char *image_name);

}  // namespace provision
