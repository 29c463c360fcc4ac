/* DECLARATION-ONLY stand-in (tools/esp32_decls/README.md): not ESP-IDF. */
#pragma once
#include <stdint.h>
#include "esp_err.h"
#ifdef __cplusplus
extern "C" {
#endif
/* Hardware RNG: 32 random bits (true random while the radio is on). */
uint32_t esp_random(void);
void esp_restart(void) __attribute__((noreturn));
#ifdef __cplusplus
}
#endif
