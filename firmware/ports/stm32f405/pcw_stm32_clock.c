/*
 * pcw_stm32_clock.c - clock tree of the STM32F405: HSE crystal -> PLL -> 168 MHz.
 *
 * References: RM0090 §7.2 (clocks, PLL), §7.3.1-7.3.3 (RCC_CR, RCC_PLLCFGR, RCC_CFGR),
 *   §3.5.1 and Table 10 (flash wait states against HCLK and supply voltage), §5.4.1 (PWR_CR VOS).
 * Result: SYSCLK = HCLK = 168 MHz, APB1 = 42 MHz (bxCAN, TIM2/TIM6 at 84 MHz), APB2 = 84 MHz,
 *   48 MHz domain = 48 MHz (USB/SDIO/RNG, unused here).
 * Assumptions: VDD 2.7..3.6 V, for which 168 MHz needs 5 wait states (Table 10); a crystal of
 *   PCW_CFG_HSE_HZ (8 MHz by default) on OSC_IN/OSC_OUT.
 * Errata: none of ES0182's items apply to this sequence as far as we know.
 * Limitations: no fallback to the internal HSI oscillator: its accuracy (1 % at 25 °C, worse over
 *   temperature) is outside the CAN oscillator tolerance at 1 Mbit/s, so without a working crystal
 *   the board does not join the bus and the caller parks it for the watchdog to reset. The clock
 *   security system is on: losing the crystal later raises an NMI (which parks, then resets).
 * Not yet tested on hardware.
 */
#include "pcw_stm32.h"
#include "stm32f405_regs.h"

/* Poll budget for a ready flag. Before the switch the core runs from HSI at 16 MHz; each poll is
 * a few cycles, so this is well over the 2 ms an 8 MHz crystal typically needs (DS8626). */
#define PCW_CLOCK_POLL_LIMIT 200000u

static pcw_status_t wait_set(volatile uint32_t *reg, uint32_t mask, uint32_t value)
{
    for (uint32_t i = 0u; i < PCW_CLOCK_POLL_LIMIT; ++i) {
        if ((*reg & mask) == value) {
            return PCW_OK;
        }
    }
    return PCW_ERR_NOT_READY;
}

pcw_status_t pcw_stm32_clock_init(void)
{
    stm32_rcc_t *const rcc = STM32_RCC;

    /* Voltage scale 1 (the reset value on F405, written anyway): needed above 144 MHz. */
    rcc->APB1ENR |= RCC_APB1ENR_PWREN;
    (void)rcc->APB1ENR; /* the enable takes effect after one bus cycle; the read-back waits */
    STM32_PWR->CR |= PWR_CR_VOS;

#if PCW_CFG_HSE_BYPASS
    rcc->CR |= RCC_CR_HSEBYP; /* only while HSE is off (RM0090 §7.3.1) */
#endif
    rcc->CR |= RCC_CR_HSEON;
    if (wait_set(&rcc->CR, RCC_CR_HSERDY, RCC_CR_HSERDY) != PCW_OK) {
        return PCW_ERR_NOT_READY;
    }

    /* The PLL may only be configured while it is off. */
    rcc->CR &= ~RCC_CR_PLLON;
    if (wait_set(&rcc->CR, RCC_CR_PLLRDY, 0u) != PCW_OK) {
        return PCW_ERR_NOT_READY;
    }
    rcc->PLLCFGR = (PCW_STM32_PLL_M << RCC_PLLCFGR_PLLM_POS) |
                   (PCW_STM32_PLL_N << RCC_PLLCFGR_PLLN_POS) |
                   (((PCW_STM32_PLL_P / 2u) - 1u) << RCC_PLLCFGR_PLLP_POS) |
                   RCC_PLLCFGR_PLLSRC_HSE | (PCW_STM32_PLL_Q << RCC_PLLCFGR_PLLQ_POS);
    rcc->CR |= RCC_CR_PLLON;
    if (wait_set(&rcc->CR, RCC_CR_PLLRDY, RCC_CR_PLLRDY) != PCW_OK) {
        return PCW_ERR_NOT_READY;
    }

    /* Wait states before the clock goes up, and read back: the new latency must be in effect
     * before the first access at 168 MHz (RM0090 §3.5.1). */
    STM32_FLASH->ACR = 5u | FLASH_ACR_PRFTEN | FLASH_ACR_ICEN | FLASH_ACR_DCEN;
    if ((STM32_FLASH->ACR & FLASH_ACR_LATENCY_MASK) != 5u) {
        return PCW_ERR_NOT_READY;
    }

    /* Bus prescalers first, so no bus runs above its limit (APB1 42, APB2 84 MHz) during the
     * switch. */
    rcc->CFGR = (rcc->CFGR & ~((0xFu << 4) | (0x7u << 10) | (0x7u << 13))) | RCC_CFGR_HPRE_DIV1 |
                RCC_CFGR_PPRE1_DIV4 | RCC_CFGR_PPRE2_DIV2;
    rcc->CFGR = (rcc->CFGR & ~RCC_CFGR_SW_MASK) | RCC_CFGR_SW_PLL;
    if (wait_set(&rcc->CFGR, RCC_CFGR_SWS_MASK, RCC_CFGR_SWS_PLL) != PCW_OK) {
        return PCW_ERR_NOT_READY;
    }

    rcc->CR |= RCC_CR_CSSON;
    return PCW_OK;
}
