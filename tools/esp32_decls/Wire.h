/* DECLARATION-ONLY stand-in (tools/esp32_decls/README.md): not Arduino-ESP32.
 * TwoWire (I2C master) as 2.x and 3.x declare it. */
#pragma once
#include "Arduino.h"

class TwoWire : public Stream {
public:
    explicit TwoWire(uint8_t bus_num);
    bool begin(int sda = -1, int scl = -1, uint32_t frequency = 0);
    bool end();
    bool setClock(uint32_t frequency);
    void beginTransmission(uint8_t address);
    void beginTransmission(int address);
    uint8_t endTransmission(bool sendStop);
    uint8_t endTransmission(void);
    uint8_t requestFrom(uint8_t address, uint8_t size);
    uint8_t requestFrom(uint8_t address, uint8_t size, bool sendStop);
    size_t requestFrom(uint16_t address, size_t size, bool sendStop);
    size_t write(uint8_t) override;
    size_t write(const uint8_t *buffer, size_t size) override;
    using Print::write;
    int available() override;
    int read() override;
    int peek() override;
    void flush() override;
};
extern TwoWire Wire;
extern TwoWire Wire1;
