/*
 * bench_board.c - the control step's cost on the board itself (make bench-board): CPU cycles of
 * pcw_ctrl_step counted by the DWT cycle counter, reported over CAN.
 *
 * The image is built from the firmware's own objects with the same flags (the core, the bxCAN
 * driver, the clock set-up: 168 MHz from the crystal, flash at 5 wait states with prefetch and
 * caches on, pcw_stm32_clock_init) and passes the firmware image's checks (no heap, vector table
 * and memory map, worst-case stack). On the board it runs the scenarios of bench_step.h (those of
 * the QEMU benchmark, 200 steps each), then sends CtrlDiag page STEP_CYCLES every 100 ms, forever:
 *   StepCyclesNominal  mean cycles of a nominal step (MIFDC, limits on, not binding)
 *   StepCyclesWorst    the largest single step of the nominal and limited runs
 * both without the two counter reads around the call, 0 if the benchmark failed or the core has
 * no cycle counter (DWT_CTRL.NOCYCCNT). Any host reads it: `pcwtool monitor` (CtrlDiag, page
 * STEP_CYCLES) or `candump can0,1F0:7FF`. The watchdog is not started; the image listens to no
 * frame. DWT: ARMv7-M Architecture Reference Manual, C1.8 (DEMCR.TRCENA enables the DWT,
 * DWT_CTRL.CYCCNTENA starts DWT_CYCCNT, which counts every core clock cycle and wraps at 2^32,
 * 25 s at 168 MHz). Not yet run on hardware: QEMU has no DWT cycle counter and no bxCAN.
 */
#include <stdbool.h>
#include <stdint.h>

#include "bench_step.h"
#include "pcw/pcw_params.h"
#include "pcw_can.h"
#include "pcw_e2e.h"
#include "pcw_wire.h"
#include "pcw_stm32.h"

#define DEMCR (*(volatile uint32_t *)0xE000EDFCu)
#define DEMCR_TRCENA (1u << 24)
#define DWT_CTRL (*(volatile uint32_t *)0xE0001000u)
#define DWT_CTRL_CYCCNTENA (1u << 0)
#define DWT_CTRL_NOCYCCNT (1u << 25)
#define DWT_CYCCNT (*(volatile uint32_t *)0xE0001004u)

#define BENCH_BOARD_STEPS 200u
#define BENCH_BOARD_REPORT_US 100000u
#define BENCH_BOARD_CAN_RETRY_US 100000u

uint32_t bench_clock_now(void)
{
    return DWT_CYCCNT;
}

uint32_t bench_clock_elapsed(uint32_t t0, uint32_t t1)
{
    return t1 - t0; /* an up-counter, modulo 2^32 */
}

/* The bench listens to nothing; the driver's RX interrupts hand frames here. */
void pcw_stm32_can_on_rx(const pcw_can_frame_t *frame)
{
    (void)frame;
}

static bool dwt_start(void)
{
    DEMCR |= DEMCR_TRCENA;
    if ((DWT_CTRL & DWT_CTRL_NOCYCCNT) != 0u) {
        return false;
    }
    DWT_CYCCNT = 0u;
    DWT_CTRL |= DWT_CTRL_CYCCNTENA;
    const uint32_t t0 = DWT_CYCCNT;
    for (volatile uint32_t i = 0u; i < 100u; i++) {
    }
    return DWT_CYCCNT != t0;
}

/* Cycles of a nominal step (mean) and of the worst step; 0, 0 when the benchmark fails. */
static void measure(uint32_t *nominal, uint32_t *worst)
{
    *nominal = 0u;
    *worst = 0u;
    pcw_params_t p;
    pcw_params_default(&p);
    if (!dwt_start() || pcw_params_validate(&p, NULL) != PCW_OK) {
        return;
    }
    /* the two counter reads around an empty section */
    const uint32_t t0 = bench_clock_now();
    const uint32_t t1 = bench_clock_now();
    const uint32_t overhead = bench_clock_elapsed(t0, t1);
    bench_result_t nom, lim;
    if (bench_run(BENCH_NOMINAL, &p, BENCH_BOARD_STEPS, &nom) != 0 ||
        bench_run(BENCH_LIMITED, &p, BENCH_BOARD_STEPS, &lim) != 0) {
        return;
    }
    const uint32_t mean = (uint32_t)(nom.sum_ticks / nom.steps);
    const uint32_t max = nom.max_ticks > lim.max_ticks ? nom.max_ticks : lim.max_ticks;
    *nominal = mean > overhead ? mean - overhead : 1u;
    *worst = max > overhead ? max - overhead : 1u;
}

static uint32_t clamp_raw(uint32_t v, uint32_t max)
{
    return v > max ? max : v;
}

int main(void)
{
    if (pcw_stm32_clock_init() != PCW_OK) {
        pcw_stm32_park();
    }
    pcw_stm32_time_init();
    uint32_t nominal, worst;
    measure(&nominal, &worst);

    struct pcw_can_ctrl_diag_t m = {0};
    m.page = PCW_CAN_CTRL_DIAG_PAGE_STEP_CYCLES_CHOICE;
    m.step_cycles_nominal = clamp_raw(nominal, PCW_WIRE_CTRL_DIAG_STEP_CYCLES_NOMINAL_RAW_MAX);
    m.step_cycles_worst = clamp_raw(worst, PCW_WIRE_CTRL_DIAG_STEP_CYCLES_WORST_RAW_MAX);
    pcw_e2e_tx_t e2e;
    (void)pcw_e2e_tx_init(&e2e);
    bool can_up = pcw_stm32_can_init(0u, PCW_CFG_CAN_BITRATE) == PCW_OK;
    uint64_t can_retry_at = pcw_stm32_time_us() + BENCH_BOARD_CAN_RETRY_US;
    uint64_t next_report = pcw_stm32_time_us();
    for (;;) {
        const uint64_t now = pcw_stm32_time_us();
        if (!can_up && now >= can_retry_at) {
            can_up = pcw_stm32_can_init(0u, PCW_CFG_CAN_BITRATE) == PCW_OK;
            can_retry_at = now + BENCH_BOARD_CAN_RETRY_US;
        }
        pcw_stm32_can_poll(now);
        if (can_up && now >= next_report) {
            next_report = now + BENCH_BOARD_REPORT_US;
            pcw_can_frame_t f = {0};
            f.id = PCW_CAN_CTRL_DIAG_FRAME_ID;
            const int len = pcw_can_ctrl_diag_pack(f.data, &m, sizeof f.data);
            if (len > 0) {
                f.len = (uint8_t)len;
                (void)pcw_e2e_tx_protect(&e2e, f.id, f.data, f.len);
                (void)pcw_stm32_can_send(&f); /* a full queue drops this report; the next one follows */
            }
        }
    }
}
