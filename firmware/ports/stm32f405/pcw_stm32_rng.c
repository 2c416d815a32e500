/*
 * pcw_stm32_rng.c - the boot nonce of the host session from the STM32F405's true RNG.
 *
 * References: RM0090 §24.3 (RNG operation: RNGEN, DRDY, the clock and seed error flags), §24.3.1
 *   (the RNG needs the 48 MHz PLL48CLK, set by pcw_stm32_clock.c with PLLQ = 7), §24.4 (RNG_CR,
 *   RNG_SR, RNG_DR).
 * Design: one 32-bit value at boot, after the clock tree is up; the first value after RNGEN is
 *   discarded (§24.3.1 recommends not to use it for security), and on a seed or clock error
 *   (SECS/CECS) the generator is restarted. The application uses 24 bits (protocol/README.md).
 * Failure policy: no value within the poll budget (no 48 MHz clock) -> PCW_ERR_NOT_READY; the
 *   caller then parks and the watchdog retries the boot, because a fixed nonce would make the
 *   previous boot's recorded host frames valid again.
 * Not yet tested on hardware (QEMU's mps2 machines have no RNG; the target tests pass a nonce).
 */
#include "pcw_stm32.h"
#include "stm32f405_regs.h"

#define RNG_POLL_MAX 100000u /* a value takes 40 PLL48CLK periods; this is far more */

static pcw_status_t rng_word(uint32_t *out)
{
    for (uint32_t n = 0u; n < RNG_POLL_MAX; n++) {
        const uint32_t sr = STM32_RNG->SR;
        if ((sr & (RNG_SR_SECS | RNG_SR_CECS)) != 0u) {
            STM32_RNG->CR &= ~RNG_CR_RNGEN; /* restart after a seed or clock error */
            STM32_RNG->SR = 0u;
            STM32_RNG->CR |= RNG_CR_RNGEN;
            continue;
        }
        if ((sr & RNG_SR_DRDY) != 0u) {
            *out = STM32_RNG->DR;
            return PCW_OK;
        }
    }
    return PCW_ERR_NOT_READY;
}

pcw_status_t pcw_stm32_rng_nonce(uint32_t *nonce)
{
    if (nonce == NULL) {
        return PCW_ERR_ARG;
    }
    STM32_RCC->AHB2ENR |= RCC_AHB2ENR_RNGEN;
    (void)STM32_RCC->AHB2ENR;
    STM32_RNG->CR |= RNG_CR_RNGEN;
    uint32_t first = 0u;
    uint32_t value = 0u;
    pcw_status_t st = rng_word(&first);
    if (st == PCW_OK) {
        st = rng_word(&value);
    }
    STM32_RNG->CR &= ~RNG_CR_RNGEN; /* not needed again until the next boot */
    *nonce = value;
    return st;
}
