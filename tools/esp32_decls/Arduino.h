/* DECLARATION-ONLY stand-in (tools/esp32_decls/README.md): not Arduino-ESP32.
 * The Arduino API subset the glue uses: pins, ADC/DAC, LEDC PWM and hardware
 * timers (whose APIs changed between 2.x and 3.x), time, String, Print/Stream
 * and HardwareSerial. Like the real Arduino.h it brings in FreeRTOS and the
 * core version. */
#pragma once
#include <math.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "esp_arduino_version.h"
#include "esp_attr.h"
#include "esp_err.h"
#include "freertos/FreeRTOS.h"
#include "freertos/task.h"

#ifdef __cplusplus
#include <algorithm>
using std::max;
using std::min;
#endif

#define LOW 0x0
#define HIGH 0x1
#define INPUT 0x01
#define OUTPUT 0x03
#define PULLUP 0x04
#define INPUT_PULLUP 0x05
#define PULLDOWN 0x08
#define INPUT_PULLDOWN 0x09

#ifndef CONFIG_ARDUINO_RUNNING_CORE
#define CONFIG_ARDUINO_RUNNING_CORE 1
#endif
#define ARDUINO_RUNNING_CORE CONFIG_ARDUINO_RUNNING_CORE
#define ARDUINO_ISR_ATTR IRAM_ATTR

#define SERIAL_8N1 0x800001c

typedef enum { ADC_0db, ADC_2_5db, ADC_6db, ADC_11db } adc_attenuation_t;

#ifdef __cplusplus
extern "C" {
#endif
/* ---- esp32-hal-gpio / -adc / -dac ---- */
void pinMode(uint8_t pin, uint8_t mode);
void digitalWrite(uint8_t pin, uint8_t val);
int digitalRead(uint8_t pin);
uint16_t analogRead(uint8_t pin);
void analogReadResolution(uint8_t bits);
void analogSetAttenuation(adc_attenuation_t attenuation);
void dacWrite(uint8_t pin, uint8_t value);

/* ---- esp32-hal-misc ---- */
unsigned long micros(void);
unsigned long millis(void);
void delay(uint32_t ms);
void delayMicroseconds(uint32_t us);
void yield(void);

/* ---- esp32-hal-ledc: 2.x addresses a channel, 3.x a pin ---- */
#if ESP_ARDUINO_VERSION_MAJOR >= 3
bool ledcAttach(uint8_t pin, uint32_t freq, uint8_t resolution);
bool ledcWrite(uint8_t pin, uint32_t duty);
bool ledcDetach(uint8_t pin);
#else
uint32_t ledcSetup(uint8_t channel, uint32_t freq, uint8_t resolution_bits);
void ledcAttachPin(uint8_t pin, uint8_t channel);
void ledcWrite(uint8_t channel, uint32_t duty);
void ledcDetachPin(uint8_t pin);
#endif

/* ---- esp32-hal-timer: 2.x takes a timer number and prescaler, 3.x a frequency ---- */
typedef struct hw_timer_s hw_timer_t;
#if ESP_ARDUINO_VERSION_MAJOR >= 3
hw_timer_t *timerBegin(uint32_t frequency);
void timerEnd(hw_timer_t *timer);
void timerAttachInterrupt(hw_timer_t *timer, void (*userFunc)(void));
void timerDetachInterrupt(hw_timer_t *timer);
void timerAlarm(hw_timer_t *timer, uint64_t alarm_value, bool autoreload, uint64_t reload_count);
#else
hw_timer_t *timerBegin(uint8_t timer, uint16_t divider, bool countUp);
void timerEnd(hw_timer_t *timer);
void timerAttachInterrupt(hw_timer_t *timer, void (*fn)(void), bool edge);
void timerDetachInterrupt(hw_timer_t *timer);
void timerAlarmWrite(hw_timer_t *timer, uint64_t interruptAt, bool autoreload);
void timerAlarmEnable(hw_timer_t *timer);
void timerAlarmDisable(hw_timer_t *timer);
#endif
#ifdef __cplusplus
}
#endif

#ifdef __cplusplus
/* ---- WString ---- */
class String {
public:
    String(const char *cstr = "");
    String(const String &str);
    explicit String(char c);
    explicit String(int value, unsigned char base = 10);
    explicit String(unsigned int value, unsigned char base = 10);
    explicit String(long value, unsigned char base = 10);
    explicit String(unsigned long value, unsigned char base = 10);
    explicit String(float value, unsigned int decimalPlaces = 2);
    ~String();
    String &operator=(const String &rhs);
    String &operator=(const char *cstr);
    unsigned int length() const;
    const char *c_str() const;
    String &operator+=(const String &rhs);
    String &operator+=(const char *cstr);
    String &operator+=(char c);
    bool concat(const String &str);
    bool concat(char c);
    bool operator==(const String &rhs) const;
    bool operator==(const char *cstr) const;
    bool operator!=(const String &rhs) const;
    bool operator!=(const char *cstr) const;
    explicit operator bool() const;
    char operator[](unsigned int index) const;
    char &operator[](unsigned int index);
    char charAt(unsigned int index) const;
    bool startsWith(const String &prefix) const;
    bool startsWith(const char *prefix) const;
    bool endsWith(const String &suffix) const;
    int indexOf(char ch) const;
    int indexOf(char ch, unsigned int fromIndex) const;
    int indexOf(const String &str) const;
    int indexOf(const char *str) const;
    String substring(unsigned int beginIndex) const;
    String substring(unsigned int beginIndex, unsigned int endIndex) const;
    void trim(void);
    long toInt(void) const;
    float toFloat(void) const;
    double toDouble(void) const;
};

/* ---- Print / Stream ---- */
class Print {
public:
    virtual ~Print();
    virtual size_t write(uint8_t) = 0;
    virtual size_t write(const uint8_t *buffer, size_t size);
    size_t write(const char *str);
    size_t write(const char *buffer, size_t size);
    virtual int availableForWrite();
    virtual void flush();
    size_t printf(const char *format, ...) __attribute__((format(printf, 2, 3)));
    size_t print(const String &s);
    size_t print(const char *s);
    size_t print(char c);
    size_t print(int n, int base = 10);
    size_t print(unsigned int n, int base = 10);
    size_t print(long n, int base = 10);
    size_t print(unsigned long n, int base = 10);
    size_t print(double n, int digits = 2);
    size_t println(const String &s);
    size_t println(const char *s);
    size_t println(char c);
    size_t println(int n, int base = 10);
    size_t println(unsigned int n, int base = 10);
    size_t println(long n, int base = 10);
    size_t println(unsigned long n, int base = 10);
    size_t println(double n, int digits = 2);
    size_t println(void);
};

class Stream : public Print {
public:
    virtual int available() = 0;
    virtual int read() = 0;
    virtual int peek() = 0;
    void setTimeout(unsigned long timeout);
    virtual size_t readBytes(char *buffer, size_t length);
    virtual size_t readBytes(uint8_t *buffer, size_t length);
    String readString();
    String readStringUntil(char terminator);
};

/* ---- HardwareSerial (UART0 is `Serial` on the ESP32 DevKitC's USB bridge) ---- */
class HardwareSerial : public Stream {
public:
    explicit HardwareSerial(uint8_t uart_nr);
    void begin(unsigned long baud, uint32_t config = SERIAL_8N1, int8_t rxPin = -1, int8_t txPin = -1,
               bool invert = false, unsigned long timeout_ms = 20000UL, uint8_t rxfifo_full_thrhd = 112);
    void end();
    size_t setRxBufferSize(size_t new_size);
    size_t setTxBufferSize(size_t new_size);
    int available() override;
    int availableForWrite() override;
    int peek() override;
    int read() override;
    size_t read(uint8_t *buffer, size_t size);
    size_t readBytes(uint8_t *buffer, size_t length) override;
    size_t readBytes(char *buffer, size_t length) override;
    void flush() override;
    size_t write(uint8_t) override;
    size_t write(const uint8_t *buffer, size_t size) override;
    using Print::write;
    operator bool() const;
};
extern HardwareSerial Serial;
extern HardwareSerial Serial1;
extern HardwareSerial Serial2;

/* The sketch's entry points. */
void setup(void);
void loop(void);
#endif /* __cplusplus */
