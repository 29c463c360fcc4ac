/* DECLARATION-ONLY stand-in (tools/esp32_decls/README.md): not Arduino-ESP32.
 * Preferences: key/value storage in an NVS namespace (same API in 2.x and 3.x). */
#pragma once
#include "Arduino.h"

class Preferences {
public:
    Preferences();
    ~Preferences();
    bool begin(const char *name, bool readOnly = false, const char *partition_label = NULL);
    void end();
    bool clear();
    bool remove(const char *key);
    bool isKey(const char *key);
    size_t putString(const char *key, const char *value);
    size_t putString(const char *key, String value);
    size_t putBytes(const char *key, const void *value, size_t len);
    size_t putLong(const char *key, int32_t value);
    size_t getString(const char *key, char *value, size_t maxLen);
    String getString(const char *key, String defaultValue = String());
    size_t getBytesLength(const char *key);
    size_t getBytes(const char *key, void *buf, size_t maxLen);
    int32_t getLong(const char *key, int32_t defaultValue = 0);
};
