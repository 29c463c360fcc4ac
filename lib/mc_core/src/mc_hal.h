/*
 * Hardware-abstraction layer of the motor controller: the few functions a
 * board implements (ESP32 glue in src/motor_controller, the simulated HAL in
 * src/sim). mc_hal.c gives weak generic defaults (no hardware: zero-current
 * readings, outputs discarded, a counting clock, no storage) that a board
 * overrides by defining the same functions.
 */
#ifndef MC_HAL_H
#define MC_HAL_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "mc_core.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Tick context (mc_core.h): the five current-sensor raw ADC readings, counts 0..4095, motor order M1..M5. */
void mc_hal_read_adc(uint16_t raw[MC_NUM_MOTORS]);

/* Tick context: applies five duty steps (0..254) and direction pins (MOTOR_DIR_*). */
void mc_hal_write_outputs(const mc_outputs_t *out);

/* Monotonic time since power-up, microseconds. */
uint64_t mc_hal_micros(void);

/* Persistent storage of the ADC table image: loads up to cap bytes into buf and
 * returns true with *len set to the bytes loaded; false if nothing is stored
 * (*len then unspecified: mc_core reads it only after true). Main context only. */
bool mc_hal_storage_load(uint8_t *buf, size_t cap, size_t *len);

/* Stores len bytes; false on failure. Main context only. */
bool mc_hal_storage_save(const uint8_t *buf, size_t len);

#ifdef __cplusplus
}
#endif
#endif /* MC_HAL_H */
