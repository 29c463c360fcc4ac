/* DECLARATION-ONLY stand-in (tools/esp32_decls/README.md): not FreeRTOS.
 * Types and constants of ESP-IDF's FreeRTOS port (Xtensa ESP32). */
#pragma once
#include <stddef.h>
#include <stdint.h>
typedef int BaseType_t;
typedef unsigned int UBaseType_t;
typedef uint32_t TickType_t;
#define pdFALSE ((BaseType_t)0)
#define pdTRUE ((BaseType_t)1)
#define pdPASS pdTRUE
#define portMAX_DELAY ((TickType_t)0xffffffffUL)
#define configMAX_PRIORITIES 25
#define portTICK_PERIOD_MS ((TickType_t)1)
#define pdMS_TO_TICKS(ms) ((TickType_t)(ms))
#ifdef __cplusplus
/* portYIELD_FROM_ISR() or portYIELD_FROM_ISR(xHigherPriorityTaskWoken). */
void wallbot_decl_port_yield_from_isr(void);
void wallbot_decl_port_yield_from_isr(BaseType_t higher_priority_task_woken);
#define portYIELD_FROM_ISR(...) wallbot_decl_port_yield_from_isr(__VA_ARGS__)
#endif
