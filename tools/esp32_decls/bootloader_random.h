/* DECLARATION-ONLY stand-in (tools/esp32_decls/README.md): not ESP-IDF.
 * The SAR-ADC entropy source for the RNG, usable from an application before
 * WiFi/BT start while the ADC is not in use; disable it when done. */
#pragma once
#include <stddef.h>
#ifdef __cplusplus
extern "C" {
#endif
void bootloader_random_enable(void);
void bootloader_random_disable(void);
void bootloader_fill_random(void *buffer, size_t length);
#ifdef __cplusplus
}
#endif
