/* DECLARATION-ONLY stand-in (tools/esp32_decls/README.md): not ESP-IDF. */
#pragma once
#include <stdint.h>
#ifdef __cplusplus
extern "C" {
#endif
/* Microseconds since boot (64-bit, does not wrap in practice). */
int64_t esp_timer_get_time(void);
#ifdef __cplusplus
}
#endif
