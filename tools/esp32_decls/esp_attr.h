/* DECLARATION-ONLY stand-in (tools/esp32_decls/README.md): not ESP-IDF.
 * IRAM_ATTR places a function in instruction RAM (ISRs must be there). */
#pragma once
#define IRAM_ATTR __attribute__((section(".iram1")))
#define DRAM_ATTR __attribute__((section(".dram1")))
