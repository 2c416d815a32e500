/*
 * pcw_stm32_timer.c - time base (TIM2), control tick (TIM6), independent watchdog (IWDG) and the
 * critical section of the STM32F405 port.
 *
 * References: RM0090 §18 (TIM2: 32-bit up-counter, PSC, ARR, EGR.UG), §20 (TIM6 basic timer,
 *   update interrupt), §21 (IWDG: key register, prescaler, reload, PVU/RVU), §7.3.21 (RCC_CSR
 *   reset flags), §38.16.4 (DBGMCU freeze bits); PM0214 §2.3.7 (PRIMASK).
 * Assumptions: TIM2 and TIM6 are clocked at 84 MHz (APB1 = 42 MHz with prescaler 4, so the
 *   timers get 2 x PCLK1, RM0090 §7.2). The LSI of the IWDG is 17..47 kHz (DS8626), 32 kHz
 *   nominal.
 * Design: TIM2 counts microseconds (PSC = 83) from 0 to 2^32 - 1 without an interrupt; the port
 *   widens it to 64 bits by noticing the wrap, which needs one read per 71.6 minutes. TIM6 raises
 *   the control tick; its ISR only sets a flag, the main loop does the work. The watchdog is kicked
 *   by the main loop after a completed control step (never by an interrupt), so a stuck control
 *   loop resets the board even while interrupts still run.
 * Errata: ES0182 lists none for TIM2/TIM6/IWDG that affects this use as far as we know.
 * Not yet tested on hardware.
 */
#include "pcw_stm32.h"
#include "stm32f405_regs.h"

static uint32_t s_time_hi;
static uint32_t s_time_last;
static volatile uint32_t s_tick_pending;
static uint32_t s_tick_overruns;
static uint32_t s_crit_nest;
static uint32_t s_crit_primask;
static bool s_iwdg_running;
static bool s_iwdg_reset;

static inline uint32_t primask_get(void)
{
    uint32_t v;
    __asm__ volatile("mrs %0, primask" : "=r"(v));
    return v;
}

void pcw_stm32_critical_enter(void)
{
    const uint32_t pm = primask_get();
    __asm__ volatile("cpsid i" ::: "memory");
    if (s_crit_nest++ == 0u) {
        s_crit_primask = pm;
    }
}

void pcw_stm32_critical_exit(void)
{
    if (s_crit_nest == 0u) {
        return; /* unmatched exit: ignore rather than unmask interrupts of an outer owner */
    }
    if (--s_crit_nest == 0u && (s_crit_primask & 1u) == 0u) {
        __asm__ volatile("cpsie i" ::: "memory");
    }
}

void pcw_stm32_time_init(void)
{
    STM32_RCC->APB1ENR |= RCC_APB1ENR_TIM2EN;
    (void)STM32_RCC->APB1ENR;
    stm32_tim_t *const t = STM32_TIM2;
    t->CR1 = 0u;
    t->PSC = PCW_STM32_TIMCLK1_HZ / 1000000u - 1u;
    t->ARR = 0xFFFFFFFFu;
    t->EGR = TIM_EGR_UG; /* load PSC now, not at the first overflow */
    t->SR = 0u;
    t->CR1 = TIM_CR1_CEN;
    s_time_hi = 0u;
    s_time_last = 0u;
}

uint64_t pcw_stm32_time_us(void)
{
    pcw_stm32_critical_enter();
    const uint32_t lo = STM32_TIM2->CNT;
    if (lo < s_time_last) {
        ++s_time_hi;
    }
    s_time_last = lo;
    const uint64_t t = ((uint64_t)s_time_hi << 32) | lo;
    pcw_stm32_critical_exit();
    return t;
}

pcw_status_t pcw_stm32_tick_init(uint32_t period_us)
{
    if (period_us < 2u || period_us > 65536u) {
        return PCW_ERR_ARG;
    }
    STM32_RCC->APB1ENR |= RCC_APB1ENR_TIM6EN;
    (void)STM32_RCC->APB1ENR;
    stm32_tim_t *const t = STM32_TIM6;
    t->CR1 = 0u;
    t->PSC = PCW_STM32_TIMCLK1_HZ / 1000000u - 1u;
    t->ARR = period_us - 1u;
    t->CR1 = TIM_CR1_URS | TIM_CR1_ARPE; /* UG below must not raise the interrupt */
    t->EGR = TIM_EGR_UG;
    t->SR = 0u;
    t->DIER = TIM_DIER_UIE;
    CM4_NVIC_IPR[STM32_IRQ_TIM6_DAC] = (uint8_t)(PCW_STM32_PRIO_TICK << 4);
    CM4_NVIC_ICPR[STM32_IRQ_TIM6_DAC / 32u] = 1u << (STM32_IRQ_TIM6_DAC % 32u);
    CM4_NVIC_ISER[STM32_IRQ_TIM6_DAC / 32u] = 1u << (STM32_IRQ_TIM6_DAC % 32u);
    t->CR1 |= TIM_CR1_CEN;
    return PCW_OK;
}

void TIM6_DAC_IRQHandler(void)
{
    STM32_TIM6->SR = 0u; /* rc_w0: clears UIF */
    if (s_tick_pending != 0u) {
        ++s_tick_overruns; /* the main loop did not take the previous tick in time */
    }
    s_tick_pending = 1u;
    (void)STM32_TIM6->SR; /* make sure the clear reached the peripheral before returning */
}

bool pcw_stm32_tick_take(void)
{
    if (s_tick_pending == 0u) {
        return false;
    }
    s_tick_pending = 0u;
    return true;
}

bool pcw_stm32_tick_pending(void)
{
    return s_tick_pending != 0u;
}

uint32_t pcw_stm32_tick_overruns(void)
{
    return s_tick_overruns;
}

void pcw_stm32_iwdg_start(uint32_t timeout_ms)
{
    /* Remember why we reset before the flags are cleared. */
    s_iwdg_reset = (STM32_RCC->CSR & RCC_CSR_IWDGRSTF) != 0u;
    STM32_RCC->CSR |= RCC_CSR_RMVF;
    /* Keep IWDG and CAN1 frozen while a debugger halts the core. */
    STM32_DBGMCU->APB1_FZ |= DBGMCU_APB1_FZ_IWDG_STOP | DBGMCU_APB1_FZ_CAN1_STOP |
                             DBGMCU_APB1_FZ_TIM2_STOP | DBGMCU_APB1_FZ_TIM6_STOP;

    stm32_iwdg_t *const w = STM32_IWDG;
    w->KR = IWDG_KEY_START; /* starts the LSI as well */
    w->KR = IWDG_KEY_ACCESS;
    w->PR = 0u;             /* /4: 8 kHz nominal, 0.125 ms per count */
    uint32_t rl = timeout_ms * 8u;
    if (rl > 0xFFFu) {
        rl = 0xFFFu;
    }
    w->RLR = rl;
    /* The new values take effect once PVU/RVU clear (a few LSI cycles); bounded wait. */
    for (uint32_t i = 0u; i < 100000u && (w->SR & (IWDG_SR_PVU | IWDG_SR_RVU)) != 0u; ++i) {
    }
    w->KR = IWDG_KEY_RELOAD;
    s_iwdg_running = true;
}

void pcw_stm32_iwdg_kick(void)
{
    STM32_IWDG->KR = IWDG_KEY_RELOAD;
}

bool pcw_stm32_iwdg_caused_reset(void)
{
    return s_iwdg_reset;
}

void pcw_stm32_park(void)
{
    __asm__ volatile("cpsid i" ::: "memory");
    if (!s_iwdg_running) {
        /* Reset defaults: prescaler /4, reload 0xFFF, about 0.5 s. */
        STM32_IWDG->KR = IWDG_KEY_START;
    }
    for (;;) {
        __asm__ volatile("wfi");
    }
}
