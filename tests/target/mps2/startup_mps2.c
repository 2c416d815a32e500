/*
 * startup_mps2.c - minimal start-up for the semihosted target tests on QEMU mps2-an386.
 *
 * Vector table with the stack pointer, reset and the fault handlers (a test that faults must fail,
 * not hang); .data copy, .bss zero, FPU on (PM0214 §4.6.1) before any float code, then main();
 * its return value leaves QEMU through semihosting SYS_EXIT_EXTENDED.
 */
#include <stdint.h>

#include "semihost.h"

extern uint32_t _sidata, _sdata, _edata, _sbss, _ebss, _estack;
int main(void);
void Reset_Handler(void);
void tgt_fault_handler(void);

typedef void (*tgt_vector_t)(void);

__attribute__((section(".isr_vector"), used)) const tgt_vector_t tgt_vectors[16] = {
    (tgt_vector_t)(uintptr_t)&_estack,
    Reset_Handler,
    tgt_fault_handler, /* NMI */
    tgt_fault_handler, /* HardFault */
    tgt_fault_handler, /* MemManage */
    tgt_fault_handler, /* BusFault */
    tgt_fault_handler, /* UsageFault */
    0, 0, 0, 0,
    tgt_fault_handler, /* SVCall */
    tgt_fault_handler, /* DebugMonitor */
    0,
    tgt_fault_handler, /* PendSV */
    tgt_fault_handler, /* SysTick: the benchmark polls it, an interrupt would be a bug */
};

__attribute__((noinline, target("general-regs-only"))) static void tgt_crt_init(void)
{
    const uint32_t *src = &_sidata;
    for (uint32_t *dst = &_sdata; dst < &_edata;) {
        *dst++ = *src++;
    }
    for (uint32_t *dst = &_sbss; dst < &_ebss;) {
        *dst++ = 0u;
    }
}

__attribute__((noreturn, target("general-regs-only"))) void Reset_Handler(void)
{
    *(volatile uint32_t *)0xE000ED88u |= 0xFu << 20; /* CPACR: CP10, CP11 full access */
    __asm__ volatile("dsb\n\tisb" ::: "memory");
    tgt_crt_init();
    const int rc = main();
    sh_exit(rc);
}

void tgt_fault_handler(void)
{
    uint32_t ipsr;
    __asm__ volatile("mrs %0, ipsr" : "=r"(ipsr));
    sh_puts("FATAL: exception ");
    sh_put_u32(ipsr & 0x1FFu);
    sh_puts(" (2 NMI, 3 HardFault, 4 MemManage, 5 BusFault, 6 UsageFault)\n");
    sh_exit(99);
}
