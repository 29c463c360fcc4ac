/*
 * Motor-controller pin map (ESP32-DevKitC, ESP32-WROOM-32). The one place
 * pins are named; docs/bench.md has the same table with the wiring.
 *
 * Choices: the five current sensors and the calibration loop-back use ADC1
 * only (ADC2 cannot be read while the radio is on, and the pins 34..39 are
 * input-only anyway); the strapping pins (0, 2, 12) are not driven; the H-bridge
 * inputs need pull-downs so the motors stay off while the ESP32 boots.
 */
#ifndef MOTOR_CONTROLLER_PINS_H
#define MOTOR_CONTROLLER_PINS_H

#include <stdint.h>

#define MC_PIN_MOTORS 5

/* Current sensors M1..M5 (Hall sensor output, 0..3.3 V, zero current at half supply): ADC1. */
static const uint8_t PIN_CURRENT_SENSE[MC_PIN_MOTORS] = {36, 39, 34, 35, 32};

/* H-bridge PWM inputs M1..M5 (LEDC channels 0..4). */
static const uint8_t PIN_PWM[MC_PIN_MOTORS] = {18, 19, 23, 26, 27};

/* H-bridge direction inputs M1..M5: HIGH = reel in (forward), LOW = pay out (reverse). */
static const uint8_t PIN_DIR[MC_PIN_MOTORS] = {4, 13, 14, 21, 22};

/* Calibration loop-back: DAC1 output jumpered to an ADC1 input on the same converter. */
#define PIN_CAL_DAC 25
#define PIN_CAL_ADC 33

/* UART2 to the force_receiver bridge (3.3 V TTL, cross TX/RX, common ground). */
#define PIN_BRIDGE_RX 16
#define PIN_BRIDGE_TX 17

/* TWAI (CAN) to an SN65HVD230-class 3.3 V transceiver (bench option `can_link`). 5 and 15 are
 * strapping pins whose boot level (high) is CAN's recessive idle: the transceiver keeps them there. */
#define PIN_CAN_TX 5
#define PIN_CAN_RX 15

/* BOOT button: held low at reset, the USB serial port starts in the provisioning console. */
#define PIN_CONSOLE_BUTTON 0

/* LEDC PWM: 20 kHz (above hearing), 8-bit resolution: duty 0..254 as the motor model outputs. */
#define PWM_FREQ_HZ 20000u
#define PWM_RES_BITS 8u

/* Link baud rates: a full 100 x 5 batch (about 2.1 kB) plus 100 Hz telemetry fit easily in 921600 baud. */
#define BRIDGE_BAUD 921600u
#define USB_BAUD 921600u
#define CAN_BITRATE_KBPS 500u /* main.cpp's TWAI timing matches it (checked at compile time) */

#endif
