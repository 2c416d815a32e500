/*
 * bench_m4.c - instructions per control step on the Cortex-M4F, in QEMU mps2-an386 with
 * -icount shift=0 (one instruction = 1 ns of virtual time, so SysTick counts instructions).
 *
 * SysTick runs from the board's 25 MHz clock in QEMU; the instructions per SysTick count are
 * calibrated with a loop of known length instead of being assumed. QEMU is not cycle accurate:
 * these are instruction counts, not cycles (the README states the conversion to time; the board's
 * own figure comes from bench_board.c, the same scenarios timed by the DWT cycle counter).
 * Scenarios: bench_step.h (nominal, limited, MTN).
 * Output lines "BENCH <key> <value>" are merged into out/bench.json by bench_merge.py.
 */
#include <stdint.h>

#include "bench_step.h"
#include "pcw/pcw_params.h"
#include "semihost.h"

#define SYST_CSR (*(volatile uint32_t *)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018u)
#define SYST_MAX 0x00FFFFFFu

/* Steps per scenario; the profile build (make profile-m4) runs fewer under QEMU's trace. */
#ifndef BENCH_STEPS
#define BENCH_STEPS 200u
#endif
/* Scenarios to run, a bit mask: 1 nominal, 2 limited, 4 mtn (the profile can pick one). */
#ifndef BENCH_SCENARIOS
#define BENCH_SCENARIOS 7u
#endif
#define CAL_ITER 200000u

static void systick_start(void)
{
    SYST_CSR = 0u;
    SYST_RVR = SYST_MAX;
    SYST_CVR = 0u;     /* any write clears the counter; it reloads on the next tick */
    SYST_CSR = 5u;     /* enable, processor clock, no interrupt */
    while (SYST_CVR == 0u) {
    }
}

uint32_t bench_clock_now(void)
{
    return SYST_CVR;
}

uint32_t bench_clock_elapsed(uint32_t t0, uint32_t t1)
{
    return (t0 - t1) & SYST_MAX; /* down-counter */
}

/* Exactly 2 instructions per iteration (subs, bne) plus a fixed few. */
__attribute__((noinline)) static void spin(uint32_t n)
{
    __asm__ volatile("1: subs %0, %0, #1\n\tbne 1b" : "+r"(n) : : "cc");
}

static void put_key(const char *key, const char *what, uint32_t v)
{
    sh_puts("BENCH ");
    sh_puts(key);
    sh_puts(what);
    sh_puts(" ");
    sh_put_u32(v);
    sh_puts("\n");
}

static void report(const char *key, const bench_result_t *r, float ipt, uint32_t overhead)
{
    const float mean = (float)r->sum_ticks / (float)r->steps * ipt - (float)overhead;
    const float worst = (float)r->max_ticks * ipt - (float)overhead;
    const float best = (float)r->min_ticks * ipt - (float)overhead;
    put_key(key, "_mean", (uint32_t)(mean + 0.5f));
    put_key(key, "_max", (uint32_t)(worst + 0.5f));
    put_key(key, "_min", (uint32_t)(best + 0.5f));
    put_key(key, "_limited_mask", r->limited_or);
    put_key(key, "_flags", r->flags_or);
}

int main(void)
{
    systick_start();
    /* Calibration: instructions per SysTick count, from a loop of 2 * CAL_ITER instructions. */
    uint32_t t0 = bench_clock_now();
    spin(CAL_ITER);
    uint32_t t1 = bench_clock_now();
    const uint32_t cal = bench_clock_elapsed(t0, t1);
    if (cal == 0u) {
        sh_puts("bench: SysTick does not advance (is QEMU run with -icount?)\n");
        return 2;
    }
    const float ipt = (float)(2u * CAL_ITER) / (float)cal;
    /* Cost of the two SysTick reads around an empty section. */
    t0 = bench_clock_now();
    t1 = bench_clock_now();
    const uint32_t overhead = (uint32_t)((float)bench_clock_elapsed(t0, t1) * ipt + 0.5f);
    sh_puts("BENCH instructions_per_systick ");
    sh_put_f32(ipt);
    sh_puts("\n");

    pcw_params_t p;
    pcw_params_default(&p);
    if (pcw_params_validate(&p, NULL) != PCW_OK) {
        sh_puts("bench: default parameters rejected\n");
        return 1;
    }
    for (unsigned sc = 0; sc < 3u; sc++) {
        if ((BENCH_SCENARIOS & (1u << sc)) == 0u) {
            continue;
        }
        bench_result_t r;
        if (bench_run((bench_scenario_t)sc, &p, BENCH_STEPS, &r) != 0) {
            sh_puts("bench: ");
            sh_puts(bench_scenario_name((bench_scenario_t)sc));
            sh_puts(" failed: ");
            sh_puts(pcw_status_str(r.status));
            sh_puts("\n");
            return 1;
        }
        report(bench_scenario_name((bench_scenario_t)sc), &r, ipt, overhead);
    }
    return 0;
}
