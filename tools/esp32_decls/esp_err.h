/* DECLARATION-ONLY stand-in (tools/esp32_decls/README.md): not ESP-IDF. */
#pragma once
#include <stdint.h>
typedef int esp_err_t;
#define ESP_OK 0
#define ESP_FAIL -1
