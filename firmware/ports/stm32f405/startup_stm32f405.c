/*
 * startup_stm32f405.c - vector table and reset handler of the STM32F405 (Cortex-M4F).
 *
 * References: PM0214 §2.3.4 (vector table), §4.6.1 (CPACR); RM0090 §12.2 Table 61 (the
 * STM32F405/407 vector table: 82 device interrupts, 0..81).
 * Assumptions: the linker script stm32f405.ld provides _sidata, _sdata, _edata, _sbss, _ebss,
 *   _sccm_bss, _eccm_bss and _estack; the stack lives in CCM RAM (see the linker script).
 * Limitations: every unused interrupt goes to Default_Handler, which parks the core in a loop
 *   with interrupts masked so that the independent watchdog resets the board.
 * Not yet tested on hardware (the vector table layout is checked by a _Static_assert and the
 *   image by `make firmware`).
 */
#include <stdint.h>

#include "pcw_stm32.h"
#include "stm32f405_regs.h"

extern uint32_t _sidata, _sdata, _edata, _sbss, _ebss, _sccm_bss, _eccm_bss, _estack;

int main(void);
void Reset_Handler(void);
void Default_Handler(void);

/* Core exceptions. */
void NMI_Handler(void) __attribute__((weak, alias("Default_Handler")));
void HardFault_Handler(void) __attribute__((weak, alias("Default_Handler")));
void MemManage_Handler(void) __attribute__((weak, alias("Default_Handler")));
void BusFault_Handler(void) __attribute__((weak, alias("Default_Handler")));
void UsageFault_Handler(void) __attribute__((weak, alias("Default_Handler")));
void SVC_Handler(void) __attribute__((weak, alias("Default_Handler")));
void DebugMon_Handler(void) __attribute__((weak, alias("Default_Handler")));
void PendSV_Handler(void) __attribute__((weak, alias("Default_Handler")));
void SysTick_Handler(void) __attribute__((weak, alias("Default_Handler")));

/* Device interrupts, RM0090 Table 61, in vector order. */
#define PCW_WEAK_IRQ(name) void name(void) __attribute__((weak, alias("Default_Handler")))
PCW_WEAK_IRQ(WWDG_IRQHandler);
PCW_WEAK_IRQ(PVD_IRQHandler);
PCW_WEAK_IRQ(TAMP_STAMP_IRQHandler);
PCW_WEAK_IRQ(RTC_WKUP_IRQHandler);
PCW_WEAK_IRQ(FLASH_IRQHandler);
PCW_WEAK_IRQ(RCC_IRQHandler);
PCW_WEAK_IRQ(EXTI0_IRQHandler);
PCW_WEAK_IRQ(EXTI1_IRQHandler);
PCW_WEAK_IRQ(EXTI2_IRQHandler);
PCW_WEAK_IRQ(EXTI3_IRQHandler);
PCW_WEAK_IRQ(EXTI4_IRQHandler);
PCW_WEAK_IRQ(DMA1_Stream0_IRQHandler);
PCW_WEAK_IRQ(DMA1_Stream1_IRQHandler);
PCW_WEAK_IRQ(DMA1_Stream2_IRQHandler);
PCW_WEAK_IRQ(DMA1_Stream3_IRQHandler);
PCW_WEAK_IRQ(DMA1_Stream4_IRQHandler);
PCW_WEAK_IRQ(DMA1_Stream5_IRQHandler);
PCW_WEAK_IRQ(DMA1_Stream6_IRQHandler);
PCW_WEAK_IRQ(ADC_IRQHandler);
PCW_WEAK_IRQ(CAN1_TX_IRQHandler);
PCW_WEAK_IRQ(CAN1_RX0_IRQHandler);
PCW_WEAK_IRQ(CAN1_RX1_IRQHandler);
PCW_WEAK_IRQ(CAN1_SCE_IRQHandler);
PCW_WEAK_IRQ(EXTI9_5_IRQHandler);
PCW_WEAK_IRQ(TIM1_BRK_TIM9_IRQHandler);
PCW_WEAK_IRQ(TIM1_UP_TIM10_IRQHandler);
PCW_WEAK_IRQ(TIM1_TRG_COM_TIM11_IRQHandler);
PCW_WEAK_IRQ(TIM1_CC_IRQHandler);
PCW_WEAK_IRQ(TIM2_IRQHandler);
PCW_WEAK_IRQ(TIM3_IRQHandler);
PCW_WEAK_IRQ(TIM4_IRQHandler);
PCW_WEAK_IRQ(I2C1_EV_IRQHandler);
PCW_WEAK_IRQ(I2C1_ER_IRQHandler);
PCW_WEAK_IRQ(I2C2_EV_IRQHandler);
PCW_WEAK_IRQ(I2C2_ER_IRQHandler);
PCW_WEAK_IRQ(SPI1_IRQHandler);
PCW_WEAK_IRQ(SPI2_IRQHandler);
PCW_WEAK_IRQ(USART1_IRQHandler);
PCW_WEAK_IRQ(USART2_IRQHandler);
PCW_WEAK_IRQ(USART3_IRQHandler);
PCW_WEAK_IRQ(EXTI15_10_IRQHandler);
PCW_WEAK_IRQ(RTC_Alarm_IRQHandler);
PCW_WEAK_IRQ(OTG_FS_WKUP_IRQHandler);
PCW_WEAK_IRQ(TIM8_BRK_TIM12_IRQHandler);
PCW_WEAK_IRQ(TIM8_UP_TIM13_IRQHandler);
PCW_WEAK_IRQ(TIM8_TRG_COM_TIM14_IRQHandler);
PCW_WEAK_IRQ(TIM8_CC_IRQHandler);
PCW_WEAK_IRQ(DMA1_Stream7_IRQHandler);
PCW_WEAK_IRQ(FSMC_IRQHandler);
PCW_WEAK_IRQ(SDIO_IRQHandler);
PCW_WEAK_IRQ(TIM5_IRQHandler);
PCW_WEAK_IRQ(SPI3_IRQHandler);
PCW_WEAK_IRQ(UART4_IRQHandler);
PCW_WEAK_IRQ(UART5_IRQHandler);
PCW_WEAK_IRQ(TIM6_DAC_IRQHandler);
PCW_WEAK_IRQ(TIM7_IRQHandler);
PCW_WEAK_IRQ(DMA2_Stream0_IRQHandler);
PCW_WEAK_IRQ(DMA2_Stream1_IRQHandler);
PCW_WEAK_IRQ(DMA2_Stream2_IRQHandler);
PCW_WEAK_IRQ(DMA2_Stream3_IRQHandler);
PCW_WEAK_IRQ(DMA2_Stream4_IRQHandler);
PCW_WEAK_IRQ(ETH_IRQHandler);
PCW_WEAK_IRQ(ETH_WKUP_IRQHandler);
PCW_WEAK_IRQ(CAN2_TX_IRQHandler);
PCW_WEAK_IRQ(CAN2_RX0_IRQHandler);
PCW_WEAK_IRQ(CAN2_RX1_IRQHandler);
PCW_WEAK_IRQ(CAN2_SCE_IRQHandler);
PCW_WEAK_IRQ(OTG_FS_IRQHandler);
PCW_WEAK_IRQ(DMA2_Stream5_IRQHandler);
PCW_WEAK_IRQ(DMA2_Stream6_IRQHandler);
PCW_WEAK_IRQ(DMA2_Stream7_IRQHandler);
PCW_WEAK_IRQ(USART6_IRQHandler);
PCW_WEAK_IRQ(I2C3_EV_IRQHandler);
PCW_WEAK_IRQ(I2C3_ER_IRQHandler);
PCW_WEAK_IRQ(OTG_HS_EP1_OUT_IRQHandler);
PCW_WEAK_IRQ(OTG_HS_EP1_IN_IRQHandler);
PCW_WEAK_IRQ(OTG_HS_WKUP_IRQHandler);
PCW_WEAK_IRQ(OTG_HS_IRQHandler);
PCW_WEAK_IRQ(DCMI_IRQHandler);
PCW_WEAK_IRQ(CRYP_IRQHandler);
PCW_WEAK_IRQ(HASH_RNG_IRQHandler);
PCW_WEAK_IRQ(FPU_IRQHandler);

typedef void (*pcw_vector_t)(void);

/* 16 core entries (initial SP, reset, 14 exceptions) then the device interrupts. */
#define PCW_VECTOR_COUNT (16u + STM32_IRQ_COUNT)

/* The first word is the initial stack pointer, which the hardware loads before Reset_Handler. */
__attribute__((section(".isr_vector"), used))
const pcw_vector_t pcw_vector_table[PCW_VECTOR_COUNT] = {
    (pcw_vector_t)(uintptr_t)&_estack,
    Reset_Handler, NMI_Handler, HardFault_Handler, MemManage_Handler, BusFault_Handler,
    UsageFault_Handler, 0, 0, 0, 0, SVC_Handler, DebugMon_Handler, 0, PendSV_Handler,
    SysTick_Handler,
    /* 0 */ WWDG_IRQHandler, PVD_IRQHandler, TAMP_STAMP_IRQHandler, RTC_WKUP_IRQHandler,
    /* 4 */ FLASH_IRQHandler, RCC_IRQHandler, EXTI0_IRQHandler, EXTI1_IRQHandler,
    /* 8 */ EXTI2_IRQHandler, EXTI3_IRQHandler, EXTI4_IRQHandler, DMA1_Stream0_IRQHandler,
    /* 12 */ DMA1_Stream1_IRQHandler, DMA1_Stream2_IRQHandler, DMA1_Stream3_IRQHandler,
    /* 15 */ DMA1_Stream4_IRQHandler, DMA1_Stream5_IRQHandler, DMA1_Stream6_IRQHandler,
    /* 18 */ ADC_IRQHandler, CAN1_TX_IRQHandler, CAN1_RX0_IRQHandler, CAN1_RX1_IRQHandler,
    /* 22 */ CAN1_SCE_IRQHandler, EXTI9_5_IRQHandler, TIM1_BRK_TIM9_IRQHandler,
    /* 25 */ TIM1_UP_TIM10_IRQHandler, TIM1_TRG_COM_TIM11_IRQHandler, TIM1_CC_IRQHandler,
    /* 28 */ TIM2_IRQHandler, TIM3_IRQHandler, TIM4_IRQHandler, I2C1_EV_IRQHandler,
    /* 32 */ I2C1_ER_IRQHandler, I2C2_EV_IRQHandler, I2C2_ER_IRQHandler, SPI1_IRQHandler,
    /* 36 */ SPI2_IRQHandler, USART1_IRQHandler, USART2_IRQHandler, USART3_IRQHandler,
    /* 40 */ EXTI15_10_IRQHandler, RTC_Alarm_IRQHandler, OTG_FS_WKUP_IRQHandler,
    /* 43 */ TIM8_BRK_TIM12_IRQHandler, TIM8_UP_TIM13_IRQHandler, TIM8_TRG_COM_TIM14_IRQHandler,
    /* 46 */ TIM8_CC_IRQHandler, DMA1_Stream7_IRQHandler, FSMC_IRQHandler, SDIO_IRQHandler,
    /* 50 */ TIM5_IRQHandler, SPI3_IRQHandler, UART4_IRQHandler, UART5_IRQHandler,
    /* 54 */ TIM6_DAC_IRQHandler, TIM7_IRQHandler, DMA2_Stream0_IRQHandler,
    /* 57 */ DMA2_Stream1_IRQHandler, DMA2_Stream2_IRQHandler, DMA2_Stream3_IRQHandler,
    /* 60 */ DMA2_Stream4_IRQHandler, ETH_IRQHandler, ETH_WKUP_IRQHandler, CAN2_TX_IRQHandler,
    /* 64 */ CAN2_RX0_IRQHandler, CAN2_RX1_IRQHandler, CAN2_SCE_IRQHandler, OTG_FS_IRQHandler,
    /* 68 */ DMA2_Stream5_IRQHandler, DMA2_Stream6_IRQHandler, DMA2_Stream7_IRQHandler,
    /* 71 */ USART6_IRQHandler, I2C3_EV_IRQHandler, I2C3_ER_IRQHandler,
    /* 74 */ OTG_HS_EP1_OUT_IRQHandler, OTG_HS_EP1_IN_IRQHandler, OTG_HS_WKUP_IRQHandler,
    /* 77 */ OTG_HS_IRQHandler, DCMI_IRQHandler, CRYP_IRQHandler, HASH_RNG_IRQHandler,
    /* 81 */ FPU_IRQHandler,
};
_Static_assert(sizeof(pcw_vector_table) == 4u * (16u + 82u), "vector table size");

/*
 * C run-time set-up, in its own function so that nothing in it can run before the FPU is on:
 * with -mfloat-abi=hard the compiler may use FPU registers in any function that is not marked
 * general-regs-only.
 */
__attribute__((noinline, target("general-regs-only"))) static void pcw_crt_init(void)
{
    const uint32_t *src = &_sidata;
    for (uint32_t *dst = &_sdata; dst < &_edata;) {
        *dst++ = *src++;
    }
    for (uint32_t *dst = &_sbss; dst < &_ebss;) {
        *dst++ = 0u;
    }
    for (uint32_t *dst = &_sccm_bss; dst < &_eccm_bss;) {
        *dst++ = 0u;
    }
}

__attribute__((noreturn, target("general-regs-only"))) void Reset_Handler(void)
{
    /* FPU on before any code that may touch it (PM0214 §4.6.1), then a barrier so that the next
     * instruction sees it. Lazy stacking is switched off (ASPEN on, LSPEN off): ARM erratum
     * 776924 (VDIV/VSQRT with very short ISRs, listed in ES0182 among the Cortex-M4F
     * limitations) cannot occur without lazy stacking, at the price of ~17 cycles per
     * interrupt taken while the FPU context is active. */
    CM4_SCB_CPACR |= CM4_CPACR_CP10_CP11_FULL;
    CM4_FPU_FPCCR = (CM4_FPU_FPCCR | CM4_FPCCR_ASPEN) & ~CM4_FPCCR_LSPEN;
    __asm__ volatile("dsb\n\tisb" ::: "memory");
    /* CCM RAM holds the stack and .ccm_bss; it is clocked after reset (RCC_AHB1ENR reset value
     * has CCMDATARAMEN set), so it can be zeroed here. */
    pcw_crt_init();
    CM4_SCB_VTOR = (uint32_t)(uintptr_t)pcw_vector_table;
    CM4_SCB_CCR |= CM4_CCR_DIV_0_TRP | CM4_CCR_STKALIGN;
    (void)main();
    pcw_stm32_park();
}

void Default_Handler(void)
{
    pcw_stm32_park();
}
