/*
 * pcw_stm32.h - the STM32F405 port's board configuration and its internal driver API.
 *
 * Nothing outside firmware/ports/stm32f405 includes this header: the application sees the board
 * only through firmware/port/pcw_port.h, implemented in pcw_port_stm32.c.
 */
#ifndef PCW_STM32_H
#define PCW_STM32_H

#include <stdbool.h>
#include <stdint.h>

#include "pcw/pcw_can_types.h"
#include "pcw/pcw_types.h"
#include "pcw_port.h"

/* ---- Board configuration (PCW_CFG_* knobs; override with -D) ------------------------------- */

/* Crystal on OSC_IN/OSC_OUT. The PLL settings below are derived from it at compile time. */
#ifndef PCW_CFG_HSE_HZ
#define PCW_CFG_HSE_HZ 8000000u
#endif

/* 1: HSE from an external clock on OSC_IN (HSEBYP, e.g. the ST-LINK's 8 MHz MCO on Nucleo
 * boards); 0: a crystal between OSC_IN and OSC_OUT. */
#ifndef PCW_CFG_HSE_BYPASS
#define PCW_CFG_HSE_BYPASS 0
#endif

/* CAN1 pins: 0 = PB8 (RX) / PB9 (TX), AF9, the usual choice on STM32F405 boards (PA11/PA12
 * collide with USB OTG FS); 1 = PA11 (RX) / PA12 (TX), AF9. */
#ifndef PCW_CFG_CAN1_PINS
#define PCW_CFG_CAN1_PINS 0
#endif

/* CAN2 pins (the drive bus of CiA 402 drives): 0 = PB12 (RX) / PB13 (TX), 1 = PB5 / PB6, AF9. */
#ifndef PCW_CFG_CAN2_PINS
#define PCW_CFG_CAN2_PINS 0
#endif

/* The drives: 0 = pcw's native protocol on CAN1, 1 = CiA 402 drives on CAN2 (its bit rate from
 * protocol/canopen/drives.toml, PCW_CIA402_BITRATE). */
#ifndef PCW_CFG_DRIVES
#define PCW_CFG_DRIVES 0
#endif

/* CAN bit rate in bit/s: 1000000 (the protocol's default) or 500000. */
#ifndef PCW_CFG_CAN_BITRATE
#define PCW_CFG_CAN_BITRATE 1000000u
#endif

/* Control tick period of TIM6 in microseconds (the application's control cycle is 2 ms). */
#ifndef PCW_CFG_TICK_US
#define PCW_CFG_TICK_US 2000u
#endif

/* Independent watchdog timeout, nominal (LSI at 32 kHz). The LSI may run at 17..47 kHz
 * (datasheet DS8626), so the real timeout is 0.68x..1.88x of this. */
#ifndef PCW_CFG_IWDG_TIMEOUT_MS
#define PCW_CFG_IWDG_TIMEOUT_MS 20u
#endif

/* Software TX queue in front of the three mailboxes (frames). A power of two. */
#ifndef PCW_CFG_CAN_TXQ_LEN
#define PCW_CFG_CAN_TXQ_LEN 32u
#endif

/* Bus-off recovery back-off: first wait, doubled on every bus-off up to the maximum; reset to
 * the first wait after PCW_CFG_CAN_BACKOFF_RESET_MS error-active operation. */
#ifndef PCW_CFG_CAN_BACKOFF_MIN_MS
#define PCW_CFG_CAN_BACKOFF_MIN_MS 10u
#endif
#ifndef PCW_CFG_CAN_BACKOFF_MAX_MS
#define PCW_CFG_CAN_BACKOFF_MAX_MS 1000u
#endif
#ifndef PCW_CFG_CAN_BACKOFF_RESET_MS
#define PCW_CFG_CAN_BACKOFF_RESET_MS 1000u
#endif

/* ---- Clock tree (fixed by the design, checked at compile time) ----------------------------- */
#define PCW_STM32_SYSCLK_HZ 168000000u
#define PCW_STM32_HCLK_HZ   168000000u
#define PCW_STM32_APB1_HZ   42000000u   /* HCLK / 4: bxCAN, TIM2, TIM6, IWDG bus */
#define PCW_STM32_APB2_HZ   84000000u   /* HCLK / 2 */
#define PCW_STM32_TIMCLK1_HZ 84000000u  /* APB1 timers run at 2 x PCLK1 when PPRE1 != 1 */
/* PLL: VCO in = HSE / M = 2 MHz (RM0090 §7.3.2 recommends 2 MHz to limit jitter), VCO out =
 * 2 MHz x N = 336 MHz, SYSCLK = VCO / P (P = 2), 48 MHz domain = VCO / Q (Q = 7). */
#define PCW_STM32_PLL_M (PCW_CFG_HSE_HZ / 2000000u)
#define PCW_STM32_PLL_N 168u
#define PCW_STM32_PLL_P 2u
#define PCW_STM32_PLL_Q 7u
_Static_assert(PCW_CFG_HSE_HZ % 2000000u == 0u && PCW_CFG_HSE_HZ >= 4000000u &&
                   PCW_CFG_HSE_HZ <= 26000000u,
               "HSE must be 4..26 MHz and a multiple of 2 MHz for a 2 MHz PLL input");
_Static_assert(2000000u * PCW_STM32_PLL_N / PCW_STM32_PLL_P == PCW_STM32_SYSCLK_HZ,
               "PLL does not give 168 MHz");
_Static_assert(PCW_CFG_CAN_TXQ_LEN >= 2u && PCW_CFG_CAN_TXQ_LEN <= 128u &&
                   (PCW_CFG_CAN_TXQ_LEN & (PCW_CFG_CAN_TXQ_LEN - 1u)) == 0u,
               "TX queue length must be a power of two in 2..128");
_Static_assert(PCW_CFG_TICK_US >= 100u && PCW_CFG_TICK_US <= 65536u, "tick out of TIM6 range");
_Static_assert(PCW_CFG_IWDG_TIMEOUT_MS >= 4u && PCW_CFG_IWDG_TIMEOUT_MS <= 500u,
               "IWDG timeout out of range for prescaler /4 (RLR <= 4095)");

/* NVIC priorities (4 bits, 0 = highest). CAN RX0 and RX1 share one level, so they never preempt
 * each other and the application's single-producer RX ring sees one producer at a time. */
#define PCW_STM32_PRIO_PVD     4u
#define PCW_STM32_PRIO_CAN_RX  5u
#define PCW_STM32_PRIO_CAN_TX  6u
#define PCW_STM32_PRIO_CAN_SCE 6u
#define PCW_STM32_PRIO_TICK    7u

/* ---- Clock, timers, watchdog ------------------------------------------------------------- */

/* HSE -> PLL -> 168 MHz, flash 5 wait states with prefetch and caches, APB1 42 / APB2 84 MHz.
 * PCW_ERR_NOT_READY if the crystal or the PLL does not start (the caller resets). */
pcw_status_t pcw_stm32_clock_init(void);

/* TIM2 as a free-running 1 MHz, 32-bit counter (time base of pcw_port_time_us). */
void pcw_stm32_time_init(void);
/* 64-bit microseconds: TIM2 extended in software; needs a call at least every 71 minutes
 * (the 2 ms control loop guarantees it). Safe from any context. */
uint64_t pcw_stm32_time_us(void);

/* TIM6 update interrupt every period_us: the control tick. */
pcw_status_t pcw_stm32_tick_init(uint32_t period_us);
/* True once per elapsed tick since the last call (ticks missed while busy are counted in
 * pcw_stm32_tick_overruns()). */
bool pcw_stm32_tick_take(void);
/* True if a tick is waiting (does not take it). */
bool pcw_stm32_tick_pending(void);
uint32_t pcw_stm32_tick_overruns(void);

/* Independent watchdog; once started it cannot be stopped (RM0090 §21.3). */
void pcw_stm32_iwdg_start(uint32_t timeout_ms);
void pcw_stm32_iwdg_kick(void);
/* True if the last reset came from the IWDG (read once at start, flags then cleared). */
bool pcw_stm32_iwdg_caused_reset(void);

/* Supply monitor: the PVD raises an interrupt when VDD falls below PCW_CFG_PVD_LEVEL. */
#ifndef PCW_CFG_PVD_LEVEL
#define PCW_CFG_PVD_LEVEL 7u /* PLS code: 7 = 2.9 V (DS8626 "PVD" thresholds) */
#endif
void pcw_stm32_pvd_init(void);
/* True once VDD has fallen below the threshold since the last call (the flag is cleared). */
bool pcw_stm32_pvd_take(void);

/* Nesting critical section (PRIMASK). */
void pcw_stm32_critical_enter(void);
void pcw_stm32_critical_exit(void);

/* Fatal: mask interrupts, make sure the IWDG runs, and wait for it to reset the board. */
__attribute__((noreturn)) void pcw_stm32_park(void);

/* ---- bxCAN driver (pcw_stm32_can.c) ------------------------------------------------------ */

/* bxCAN controllers: CAN1 = bus 0 (the protocol), CAN2 = bus 1 (CiA 402 drives). */
#define PCW_STM32_CAN_CONTROLLERS 2u

/* Configure controller `bus` (pins, bit timing, acceptance filters for the IDs the controller
 * receives on it) and join the bus. PCW_ERR_ARG for an unsupported bit rate or bus,
 * PCW_ERR_NOT_READY if the controller does not acknowledge init or normal mode (e.g. CANRX stuck
 * dominant). Re-initialising CAN1 clears the shared filter banks: initialise CAN2 again after. */
pcw_status_t pcw_stm32_can_init(uint8_t bus, uint32_t bitrate);
/* Queue a frame on frame->bus: PCW_OK, PCW_ERR_BUSY (queue full: keep it and retry),
 * PCW_ERR_NOT_READY (stopped or bus-off), PCW_ERR_ARG (NULL, length > 8, error frame, ID out of
 * range, no such bus). */
pcw_status_t pcw_stm32_can_send(const pcw_can_frame_t *frame);
pcw_status_t pcw_stm32_can_status(uint8_t bus, pcw_can_status_t *status);
/* Bus-off recovery with back-off, on every started controller; call from the main loop. */
void pcw_stm32_can_poll(uint64_t now_us);

/* The board's pcw_port_t (pcw_port_stm32.c). */
pcw_port_t *pcw_stm32_port(void);

/* Provided by the main loop: called from the CAN RX interrupts (one priority level) for every
 * received frame. */
void pcw_stm32_can_on_rx(const pcw_can_frame_t *frame);

#endif /* PCW_STM32_H */
