/*
 * bench_step.h - the control-step benchmark's scenarios, shared by the QEMU benchmark
 * (bench_m4.c: instructions, SysTick under -icount) and the board's (bench_board.c: CPU cycles,
 * the DWT cycle counter). The program provides the clock.
 *
 * Scenarios (pcw_ctrl_step with compensation and torque limits on, default parameters, the
 * wheels steered to 20, -10, 35, 5 deg, the base moving at [0.5, 0.1, 0.2]):
 *   nominal  MIFDC tracking with small errors: limits on, not binding
 *   limited  MIFDC, the position error ramps from 0 to 0.2 m over the run: the request crosses
 *            T_lim and the allocation passes through every regime (the worst step is reported)
 *   mtn      the nominal case with MTN
 */
#ifndef BENCH_STEP_H
#define BENCH_STEP_H

#include <stdint.h>

#include "pcw/pcw_ctrl.h"

/* Provided by the program: a free-running counter and the ticks between two of its readings. */
uint32_t bench_clock_now(void);
uint32_t bench_clock_elapsed(uint32_t t0, uint32_t t1);

typedef enum { BENCH_NOMINAL = 0, BENCH_LIMITED = 1, BENCH_MTN = 2 } bench_scenario_t;

typedef struct {
    uint32_t min_ticks, max_ticks;
    uint64_t sum_ticks;
    uint32_t steps;
    uint32_t flags_or;   /* PCW_CTRL_FLAG_* seen */
    uint8_t limited_or;  /* joints limited in any step */
    float min_delivered;
    pcw_status_t status; /* PCW_OK, or the first failing step's status */
} bench_result_t;

const char *bench_scenario_name(bench_scenario_t sc);

/* Runs `steps` control steps (>= 2) of the scenario from a fresh state configured with p and
 * times each pcw_ctrl_step() call with the program's clock. 0 on success. */
int bench_run(bench_scenario_t sc, const pcw_params_t *p, uint32_t steps, bench_result_t *r);

#endif /* BENCH_STEP_H */
