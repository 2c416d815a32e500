/*
 * pcw_stm32_pvd.c - supply monitor of the STM32F405 port: the programmable voltage detector.
 *
 * References: RM0090 §5.2.3 (PVD), §5.4.1-5.4.2 (PWR_CR PVDE/PLS, PWR_CSR PVDO), §12.2 (EXTI
 *   line 16 = PVD output), §12.3 (EXTI registers); DS8626 (PVD thresholds, 2.0..2.9 V falling).
 * Design: VDD falling below the threshold sets PVDO, a rising edge on EXTI line 16, whose
 *   interrupt only records the event; the main loop (woken by it) calls pcw_app_shutdown(), which
 *   queues zero-torque drive commands, and sends them while the supply still holds (the drives
 *   also stop on a missing command stream, so this is the orderly path, not the only one).
 * Assumptions: the 3.3 V rail droops slowly enough (bulk capacitance) for one main-loop pass and
 *   the two DriveCmd frames (about 250 us at 1 Mbit/s) between 2.9 V and the 1.8 V brown-out reset.
 * Limitations: one event per falling edge; a supply that stays below the threshold does not
 *   keep the application from being enabled again by the host.
 * Not yet tested on hardware.
 */
#include "pcw_stm32.h"
#include "stm32f405_regs.h"

static volatile bool s_pvd_event;

void pcw_stm32_pvd_init(void)
{
    STM32_RCC->APB1ENR |= RCC_APB1ENR_PWREN;
    (void)STM32_RCC->APB1ENR;
    STM32_PWR->CR = (STM32_PWR->CR & ~PWR_CR_PLS_MASK) |
                    ((PCW_CFG_PVD_LEVEL << PWR_CR_PLS_POS) & PWR_CR_PLS_MASK) | PWR_CR_PVDE;
    STM32_EXTI->RTSR |= EXTI_LINE_PVD; /* PVDO rises when VDD falls */
    STM32_EXTI->FTSR &= ~EXTI_LINE_PVD;
    STM32_EXTI->PR = EXTI_LINE_PVD;
    STM32_EXTI->IMR |= EXTI_LINE_PVD;
    CM4_NVIC_IPR[STM32_IRQ_PVD] = (uint8_t)(PCW_STM32_PRIO_PVD << 4);
    CM4_NVIC_ICPR[STM32_IRQ_PVD / 32u] = 1u << (STM32_IRQ_PVD % 32u);
    CM4_NVIC_ISER[STM32_IRQ_PVD / 32u] = 1u << (STM32_IRQ_PVD % 32u);
    /* Already low at start (slow ramp-up): report it once. */
    s_pvd_event = (STM32_PWR->CSR & PWR_CSR_PVDO) != 0u;
}

void PVD_IRQHandler(void)
{
    STM32_EXTI->PR = EXTI_LINE_PVD; /* rc_w1 */
    s_pvd_event = true;
    (void)STM32_EXTI->PR;
}

bool pcw_stm32_pvd_take(void)
{
    if (!s_pvd_event) {
        return false;
    }
    s_pvd_event = false;
    return true;
}
