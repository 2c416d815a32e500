/*
 * main.c - the controller board's main loop (STM32F405).
 *
 * Boot: clock tree (168 MHz from the crystal), TIM2 time base, the application, CAN1, the TIM6
 * control tick, then the independent watchdog. Loop, once per TIM6 tick (PCW_CFG_TICK_US):
 *   bus-off recovery poll -> the one port runner (firmware/port/pcw_runner.c): bus status,
 *   pcw_app_step, cycle time, the TX queue into the CAN driver, and the watchdog fed only while
 *   control cycles complete on schedule.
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
#include "pcw_runner.h"
#include "pcw_stm32.h"

#define PCW_MAIN_CAN_RETRY_US 100000u

/* CPU-only state: in CCM (no DMA master touches it, no bus contention with DMA). */
static pcw_app_t s_app __attribute__((section(".ccm_bss")));
static volatile bool s_app_ready;
static pcw_runner_t s_runner;

void pcw_stm32_can_on_rx(const pcw_can_frame_t *frame)
{
    if (s_app_ready) {
        /* A full ring is counted by the application (rx_overflows). */
        (void)pcw_app_rx_push(&s_app, frame, pcw_port_time_us(pcw_stm32_port()));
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
    (void)pcw_runner_shutdown(&s_runner, pcw_stm32_port(), &s_app);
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
    cfg.drives = PCW_CFG_DRIVES == 1 ? PCW_APP_DRIVES_CIA402 : PCW_APP_DRIVES_NATIVE;
    if (pcw_app_init(&s_app, &cfg) != PCW_OK) {
        pcw_stm32_park();
    }
    pcw_port_t *port = pcw_stm32_port();
    pcw_runner_init(&s_runner, PCW_CFG_TICK_US);
    s_app_ready = true;

    bool can_up = pcw_stm32_can_init(0u, PCW_CFG_CAN_BITRATE) == PCW_OK;
    /* CiA 402 drives on CAN2 (after CAN1: its reset would clear CAN2's filter banks) */
    const bool drive_bus = cfg.drives == PCW_APP_DRIVES_CIA402;
    bool can2_up = !drive_bus || pcw_stm32_can_init(1u, PCW_CIA402_BITRATE) == PCW_OK;
    uint64_t can_retry_at = pcw_port_time_us(port) + PCW_MAIN_CAN_RETRY_US;
    if (pcw_stm32_tick_init(PCW_CFG_TICK_US) != PCW_OK) {
        pcw_stm32_park();
    }
    pcw_stm32_pvd_init();
    pcw_stm32_iwdg_start(PCW_CFG_IWDG_TIMEOUT_MS);

    for (;;) {
        wait_for_tick();
        if (pvd_pending()) {
            on_brownout();
        }
        if (!pcw_stm32_tick_take()) {
            continue;
        }
        const uint64_t now = pcw_port_time_us(port);
        if ((!can_up || !can2_up) && now >= can_retry_at) {
            if (!can_up) {
                can_up = pcw_stm32_can_init(0u, PCW_CFG_CAN_BITRATE) == PCW_OK;
                can2_up = !drive_bus; /* CAN1's reset cleared the shared filters */
            }
            if (!can2_up) {
                can2_up = pcw_stm32_can_init(1u, PCW_CIA402_BITRATE) == PCW_OK;
            }
            can_retry_at = now + PCW_MAIN_CAN_RETRY_US;
        }
        pcw_stm32_can_poll(now);
        /* Bus status, step, cycle time, TX, and the IWDG fed only while control cycles keep
         * completing on schedule (the application's control period, a parameter of 0.5..50 ms,
         * may be longer than this loop's 2 ms tick). A failed step, a hang, or control cycles
         * that stop coming let the IWDG reset the board. */
        (void)pcw_runner_cycle(&s_runner, port, &s_app, NULL);
    }
}
