/*
 * main.c - the controller board's main loop (STM32F405).
 *
 * Boot: clock tree (168 MHz from the crystal), TIM2 time base, the application, CAN1, the TIM6
 * control tick, then the independent watchdog. Loop, once per TIM6 tick (PCW_CFG_TICK_US):
 *   bus-off recovery poll -> pcw_app_set_bus_status -> pcw_app_step -> drain the TX queue into
 *   the CAN driver -> feed the watchdog while control cycles complete on schedule.
 * The CAN RX interrupts push frames straight into the application's SPSC ring; everything else
 * runs here, in thread mode, so the application never runs in interrupt context.
 * Between ticks the core sleeps in WFI (interrupts wake it).
 *
 * Supply: the PVD (2.9 V) wakes the loop, which calls pcw_app_shutdown() and sends the zero-torque
 * commands at once (pcw_stm32_pvd.c).
 * Failure policy: no crystal or PLL -> park (the watchdog resets and the boot is retried);
 * CAN1 not starting (e.g. CANRX stuck dominant) -> the application runs with the bus reported
 * STOPPED and the driver is re-initialised every PCW_MAIN_CAN_RETRY_US; a control loop that stops
 * completing cycles -> the IWDG resets the board within 13.6..37.6 ms (LSI tolerance).
 * Not yet tested on hardware.
 */
#include "pcw/pcw_app.h"
#include "pcw_port.h"
#include "pcw_stm32.h"

#define PCW_MAIN_CAN_RETRY_US 100000u

/* CPU-only state: in CCM (no DMA master touches it, no bus contention with DMA). */
static pcw_app_t s_app __attribute__((section(".ccm_bss")));
static volatile bool s_app_ready;
static pcw_can_frame_t s_tx_hold;
static bool s_tx_held;

void pcw_stm32_can_on_rx(const pcw_can_frame_t *frame)
{
    if (s_app_ready) {
        /* A full ring is counted by the application (rx_overflows). */
        (void)pcw_app_rx_push(&s_app, frame, pcw_port_time_us());
    }
}

/* Frames go out in the application's order; one that finds the driver's queue full is kept and
 * retried first next cycle. With the bus stopped or off, frames are dropped: a torque command
 * must never be sent late. */
static void drain_tx(void)
{
    for (;;) {
        if (!s_tx_held) {
            if (pcw_app_tx_pop(&s_app, &s_tx_hold) != PCW_OK) {
                return;
            }
            s_tx_held = true;
        }
        if (pcw_port_can_send(&s_tx_hold) == PCW_ERR_BUSY) {
            return;
        }
        s_tx_held = false;
    }
}

static bool s_pvd_seen;

/* Latches the PVD event until on_brownout() has handled it. */
static bool pvd_pending(void)
{
    if (pcw_stm32_pvd_take()) {
        s_pvd_seen = true;
    }
    return s_pvd_seen;
}

static void wait_for_tick(void)
{
    /* Check and sleep with interrupts masked, so a tick between the check and WFI still wakes
     * the core (a pending interrupt ends WFI even while PRIMASK is set). */
    __asm__ volatile("cpsid i" ::: "memory");
    if (!pcw_stm32_tick_pending() && !pvd_pending()) {
        __asm__ volatile("dsb\n\twfi" ::: "memory");
    }
    __asm__ volatile("cpsie i" ::: "memory");
}

/* Supply falling: stop the drives in order (zero-torque commands) while there is still power.
 * The application ends in FAULT or IDLE; if the supply recovers the host may enable again. */
static void on_brownout(void)
{
    s_pvd_seen = false;
    (void)pcw_app_shutdown(&s_app);
    drain_tx();
}

int main(void)
{
    if (pcw_stm32_clock_init() != PCW_OK) {
        pcw_stm32_park();
    }
    pcw_stm32_time_init();

    pcw_app_cfg_t cfg;
    pcw_app_cfg_default(&cfg);
    cfg.lockstep = false; /* the board's ticks come from TIM6, never from SimTick frames */
    if (pcw_app_init(&s_app, &cfg) != PCW_OK) {
        pcw_stm32_park();
    }
    s_app_ready = true;

    bool can_up = pcw_stm32_can_init(PCW_CFG_CAN_BITRATE) == PCW_OK;
    uint64_t can_retry_at = pcw_port_time_us() + PCW_MAIN_CAN_RETRY_US;
    if (pcw_stm32_tick_init(PCW_CFG_TICK_US) != PCW_OK) {
        pcw_stm32_park();
    }
    pcw_stm32_pvd_init();
    pcw_stm32_iwdg_start(PCW_CFG_IWDG_TIMEOUT_MS);

    uint32_t ticks_seen = 0u;
    uint64_t last_cycle_us = pcw_port_time_us();
    for (;;) {
        wait_for_tick();
        if (pvd_pending()) {
            on_brownout();
        }
        if (!pcw_stm32_tick_take()) {
            continue;
        }
        const uint64_t now = pcw_port_time_us();
        if (!can_up && now >= can_retry_at) {
            can_up = pcw_stm32_can_init(PCW_CFG_CAN_BITRATE) == PCW_OK;
            can_retry_at = now + PCW_MAIN_CAN_RETRY_US;
        }
        pcw_stm32_can_poll(now);

        pcw_can_status_t bus;
        if (pcw_port_can_status(&bus) == PCW_OK) {
            (void)pcw_app_set_bus_status(&s_app, &bus);
        }
        const pcw_status_t rc = pcw_app_step(&s_app, now);
        const uint64_t done = pcw_port_time_us();
        drain_tx();

        /* The watchdog is fed while control cycles keep completing on schedule: in a step that
         * ran one, or in a step that came before the next one was due (the application's control
         * period, a parameter of 0.5..50 ms, may be longer than this loop's 2 ms tick). A
         * failed step, a hang, or control cycles that stop coming let the IWDG reset the board. */
        pcw_app_counters_t cnt;
        pcw_app_cfg_t acfg;
        if (rc == PCW_OK && pcw_app_get_counters(&s_app, &cnt) == PCW_OK &&
            pcw_app_get_cfg(&s_app, &acfg) == PCW_OK) {
            if (cnt.ticks != ticks_seen) {
                ticks_seen = cnt.ticks;
                last_cycle_us = now;
                (void)pcw_app_report_cycle_time(&s_app, (uint32_t)(done - now));
                pcw_port_watchdog_kick();
            } else if (now - last_cycle_us < (uint64_t)acfg.control_period_us + PCW_CFG_TICK_US) {
                pcw_port_watchdog_kick();
            }
        }
    }
}
