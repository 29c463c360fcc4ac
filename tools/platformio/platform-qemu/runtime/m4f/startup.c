/*
 * C runtime for the Unity suites on QEMU mps2-an386 (Cortex-M4F), with newlib
 * and its semihosting library (stdio, files and exit go to the host through
 * QEMU's -semihosting).
 *
 * - Reset: FPU on, the test's stack moved to PSP (handlers keep MSP), the
 *   test stack painted, .data/.bss set up, an MPU no-access guard (8 KB, see
 *   mps2_an386.ld) put below the stack: an overflow faults instead of
 *   silently overwriting the heap.
 * - Any fault prints its status registers and exits QEMU with code 1, so
 *   PlatformIO reports the suite ERRORED instead of waiting for a hung CPU.
 * - At exit: the stack high-water mark, the deepest word that lost its paint:
 *   a lower bound (a local array never written keeps its paint).
 */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define REG(addr) (*(volatile uint32_t *)(addr))
#define SCB_CPACR 0xE000ED88u
#define SCB_SHCSR 0xE000ED24u
#define SCB_CFSR 0xE000ED28u
#define SCB_HFSR 0xE000ED2Cu
#define SCB_MMFAR 0xE000ED34u
#define SCB_BFAR 0xE000ED38u
#define MPU_CTRL 0xE000ED94u
#define MPU_RNR 0xE000ED98u
#define MPU_RBAR 0xE000ED9Cu
#define MPU_RASR 0xE000EDA0u
#define STACK_PAINT 0x5AFEC0DEu

extern uint32_t __stack_guard[], __stack_bottom[], __stack_top[], __handler_stack_top[];
extern uint32_t __data_start[], __data_end[], __data_load[], __bss_start__[], __bss_end__[];
extern void initialise_monitor_handles(void);
extern void __libc_init_array(void);
extern int main(void);

void Reset_Handler(void);
void runtime_start(void);
void _init(void);
void _fini(void);

/* newlib's __libc_init_array calls these (crti.o's, which -nostartfiles drops). */
void _init(void) {}
void _fini(void) {}

/* Semihosting SYS_WRITE0: no stdio, safe from a fault handler. */
static void sh_write0(const char *s)
{
    register uint32_t op __asm("r0") = 0x04u;
    register const char *arg __asm("r1") = s;
    __asm volatile("bkpt 0xAB" : "+r"(op) : "r"(arg) : "memory");
}

static void sh_write_hex(const char *name, uint32_t v)
{
    char buf[20];
    unsigned i = 0;
    sh_write0(name);
    buf[i++] = '0';
    buf[i++] = 'x';
    for (int shift = 28; shift >= 0; shift -= 4) buf[i++] = "0123456789abcdef"[(v >> shift) & 0xFu];
    buf[i++] = ' ';
    buf[i] = '\0';
    sh_write0(buf);
}

static void fault_handler(void)
{
    uint32_t cfsr = REG(SCB_CFSR);
    uint32_t mmfar = REG(SCB_MMFAR);
    int in_guard = (cfsr & 0x80u) && mmfar >= (uint32_t)__stack_guard && mmfar < (uint32_t)__stack_bottom;
    sh_write0((cfsr & 0x10u) || in_guard ? "\nm4f runtime: STACK OVERFLOW (MPU guard below the stack hit) "
                                         : "\nm4f runtime: FAULT ");
    sh_write_hex("CFSR=", cfsr);
    sh_write_hex("HFSR=", REG(SCB_HFSR));
    sh_write_hex("MMFAR=", mmfar);
    sh_write_hex("BFAR=", REG(SCB_BFAR));
    sh_write0("\n");
    _exit(1);
}

/* Cortex-M vector table: initial MSP, reset, then the fault vectors. */
__attribute__((section(".vectors"), used)) static void (*const vector_table[16])(void) = {
    (void (*)(void))(uintptr_t)__handler_stack_top, Reset_Handler,
    fault_handler, /* NMI */ fault_handler, /* HardFault */
    fault_handler, /* MemManage */ fault_handler, /* BusFault */ fault_handler, /* UsageFault */
    0, 0, 0, 0, fault_handler, /* SVC */ fault_handler, /* DebugMon */ 0,
    fault_handler, /* PendSV */ fault_handler, /* SysTick */
};

/* Naked: nothing may touch a stack or the FPU before both are set up. */
__attribute__((naked)) void Reset_Handler(void)
{
    __asm volatile(
        "ldr r0, =0xE000ED88\n" /* CPACR: CP10/CP11 full access */
        "ldr r1, [r0]\n"
        "orr r1, r1, #(0xF << 20)\n"
        "str r1, [r0]\n"
        "dsb\n"
        "isb\n"
        "ldr r0, =__stack_top\n" /* thread mode on PSP */
        "msr psp, r0\n"
        "movs r0, #2\n"
        "msr control, r0\n"
        "isb\n"
        "ldr r0, =__stack_bottom\n" /* paint the whole thread stack */
        "ldr r2, =__stack_top\n"
        "ldr r1, =0x5AFEC0DE\n"
        "1: cmp r0, r2\n"
        "bhs 2f\n"
        "str r1, [r0], #4\n"
        "b 1b\n"
        "2: b runtime_start\n");
}

static void stack_guard_on(void)
{
    const uint32_t guard_bytes = (uint32_t)__stack_bottom - (uint32_t)__stack_guard; /* a power of two */
    REG(MPU_RNR) = 0u;
    REG(MPU_RBAR) = (uint32_t)__stack_guard;
    /* AP = no access, SIZE field n for 2^(n+1) bytes, enabled */
    REG(MPU_RASR) = ((uint32_t)(__builtin_ctz(guard_bytes) - 1) << 1) | 1u;
    REG(SCB_SHCSR) |= 1u << 16;     /* MemManage faults on (not escalated) */
    REG(MPU_CTRL) = 5u;             /* enabled, default map for everything else */
    __asm volatile("dsb\nisb" ::: "memory");
}

static void report_stack_high_water(void)
{
    const uint32_t *p = __stack_bottom;
    while (p < __stack_top && *p == STACK_PAINT) p++;
    printf("m4f stack high-water: %lu of %lu bytes\n", (unsigned long)((uintptr_t)__stack_top - (uintptr_t)p),
           (unsigned long)((uintptr_t)__stack_top - (uintptr_t)__stack_bottom));
}

void runtime_start(void)
{
    memcpy(__data_start, __data_load, (size_t)((uintptr_t)__data_end - (uintptr_t)__data_start));
    memset(__bss_start__, 0, (size_t)((uintptr_t)__bss_end__ - (uintptr_t)__bss_start__));
    stack_guard_on();
    initialise_monitor_handles();
    __libc_init_array();
    atexit(report_stack_high_water);
    exit(main());
}
