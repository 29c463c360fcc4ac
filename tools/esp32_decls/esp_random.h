/* DECLARATION-ONLY stand-in (tools/esp32_decls/README.md): not ESP-IDF.
 * The hardware RNG (ESP-IDF 4.4 and 5.x): true random while the radio or the
 * bootloader_random entropy source is on. */
#pragma once
#include <stddef.h>
#include <stdint.h>
#ifdef __cplusplus
extern "C" {
#endif
uint32_t esp_random(void);
void esp_fill_random(void *buf, size_t len);
#ifdef __cplusplus
}
#endif
