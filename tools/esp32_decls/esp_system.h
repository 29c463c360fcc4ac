/* DECLARATION-ONLY stand-in (tools/esp32_decls/README.md): not ESP-IDF. */
#pragma once
#include <stdint.h>
#include "esp_err.h"
#include "esp_random.h" /* esp_random(), which esp_system.h declared before esp_random.h existed */
#ifdef __cplusplus
extern "C" {
#endif
void esp_restart(void) __attribute__((noreturn));
#ifdef __cplusplus
}
#endif
