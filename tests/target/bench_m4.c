/*
 * bench_m4.c - instructions per control step on the Cortex-M4F, in QEMU mps2-an386 with
 * -icount shift=0 (one instruction = 1 ns of virtual time, so SysTick counts instructions).
 *
 * SysTick runs from the board's 25 MHz clock in QEMU; the instructions per SysTick count are
 * calibrated with a loop of known length instead of being assumed. QEMU is not cycle accurate:
 * these are instruction counts, not cycles (the README states the conversion to time; the board's
 * own figure comes from bench_board.c, the same scenarios timed by the DWT cycle counter).
 * Scenarios: bench_step.h (nominal, limited, MTN), and here:
 *   alloc    pcw_dist_exact alone on 256 pseudo-random limited cases (steering angles, wrench
 *            directions, magnitudes 1..3x the limits; default limits and a 2 N m box), cold and
 *            warm-started from the previous case's neighbour: max / mean instructions, the most
 *            active-set changes seen, and the instructions per change of the worst case
 *   plan     the time-optimal plan of the Fig. 5 move (2 m, 1 m, theta held, casters from 0; the
 *            MIF-fast parameters of the demo) through pcw_traj_plan_iterate, one call per
 *            control cycle as the application does: total instructions, calls, the most
 *            instructions in one call, the duration planned (us)
 * Output lines "BENCH <key> <value>" are merged into out/bench.json by bench_merge.py.
 */
#include <stdint.h>

#include "bench_step.h"
#include "pcw/pcw_ctrl.h"
#include "pcw/pcw_dist.h"
#include "pcw/pcw_kin.h"
#include "pcw/pcw_nonslip.h"
#include "pcw/pcw_params.h"
#include "pcw/pcw_traj.h"
#include "semihost.h"

#define SYST_CSR (*(volatile uint32_t *)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018u)
#define SYST_MAX 0x00FFFFFFu

/* Steps per scenario; the profile build (make profile-m4) runs fewer under QEMU's trace. */
#ifndef BENCH_STEPS
#define BENCH_STEPS 200u
#endif
/* Scenarios to run, a bit mask: 1 nominal, 2 limited, 4 mtn, 8 alloc, 16 plan (the profile can
 * pick one). */
#ifndef BENCH_SCENARIOS
#define BENCH_SCENARIOS 31u
#endif
#ifndef ALLOC_CASES
#define ALLOC_CASES 256u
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

/* xorshift32: reproducible cases without the C library's rand() */
static uint32_t rng_state = 0x12345678u;
static float rng_unit(void)
{
    rng_state ^= rng_state << 13;
    rng_state ^= rng_state >> 17;
    rng_state ^= rng_state << 5;
    return (float)(rng_state >> 8) * (1.0f / 16777216.0f);
}

static void put_kv(const char *key, uint32_t v)
{
    sh_puts("BENCH ");
    sh_puts(key);
    sh_puts(" ");
    sh_put_u32(v);
    sh_puts("\n");
}

/* pcw_dist_exact alone. Each case: random steering angles and wrench direction, magnitude 1..3x
 * what the unconstrained MIFDC torques allow; then the same case again warm-started from a
 * solve of a wrench 1 % off (what a control loop sees from step to step). */
static int run_alloc(const char *key, const pcw_params_t *p, float box, float ipt, uint32_t overhead)
{
    pcw_dist_limits_t lim;
    if (pcw_nonslip_limits(p, NULL, &lim) != PCW_OK) {
        return 1;
    }
    if (box > 0.0f) {
        for (unsigned j = 0; j < 8u; ++j) {
            lim.t_lim[j] = box;
        }
    }
    uint32_t cold_max = 0u, warm_max = 0u, worst_changes = 0u, per_change = 0u;
    uint64_t cold_sum = 0u, warm_sum = 0u;
    uint32_t warm_hits = 0u;
    for (uint32_t c = 0; c < ALLOC_CASES; ++c) {
        float phi[4];
        for (unsigned i = 0; i < 4u; ++i) {
            phi[i] = 6.2831853f * rng_unit() - 3.1415927f;
        }
        pcw_kin_t k;
        if (pcw_kin_update(&k, p, phi) != PCW_OK) {
            return 1;
        }
        pcw_vec3_t f = {{200.0f * rng_unit() - 100.0f, 200.0f * rng_unit() - 100.0f, 20.0f * rng_unit() - 10.0f}};
        pcw_vec8_t gp;
        if (pcw_dist_particular(&k, PCW_DIST_SCHEME_MIFDC, &f, &gp) != PCW_OK) {
            return 1;
        }
        float u = 0.0f;
        for (unsigned j = 0; j < 8u; ++j) {
            const float a = (gp.v[j] < 0.0f ? -gp.v[j] : gp.v[j]) / lim.t_lim[j];
            u = a > u ? a : u;
        }
        const float scale = (1.0f + 2.0f * rng_unit()) / u;
        for (unsigned a = 0; a < 3u; ++a) {
            f.v[a] *= scale;
        }
        for (unsigned j = 0; j < 8u; ++j) {
            gp.v[j] *= scale;
        }
        pcw_dist_out_t out;
        uint32_t t0 = bench_clock_now();
        pcw_status_t rc = pcw_dist_exact(&k.J_I, &gp, &f, &lim, NULL, &out);
        uint32_t t1 = bench_clock_now();
        if (rc != PCW_OK) {
            return 1;
        }
        const uint32_t cold = (uint32_t)((float)bench_clock_elapsed(t0, t1) * ipt) - overhead;
        cold_max = cold > cold_max ? cold : cold_max;
        cold_sum += cold;
        if (out.passes > worst_changes) {
            worst_changes = out.passes;
        }
        if (out.passes > 0u && cold / out.passes > per_change) {
            per_change = cold / out.passes;
        }
        /* warm: a neighbour first (1 % off), then this case */
        pcw_dist_warm_t warm = {0};
        pcw_vec3_t f1 = f;
        pcw_vec8_t gp1 = gp;
        for (unsigned a = 0; a < 3u; ++a) {
            f1.v[a] *= 1.01f;
        }
        for (unsigned j = 0; j < 8u; ++j) {
            gp1.v[j] *= 1.01f;
        }
        (void)pcw_dist_exact(&k.J_I, &gp1, &f1, &lim, &warm, &out);
        t0 = bench_clock_now();
        rc = pcw_dist_exact(&k.J_I, &gp, &f, &lim, &warm, &out);
        t1 = bench_clock_now();
        if (rc != PCW_OK) {
            return 1;
        }
        const uint32_t w = (uint32_t)((float)bench_clock_elapsed(t0, t1) * ipt) - overhead;
        warm_max = w > warm_max ? w : warm_max;
        warm_sum += w;
        warm_hits += (out.flags & PCW_DIST_FLAG_WARM) != 0u ? 1u : 0u;
    }
    char k2[64];
    const char *parts[][2] = {{"_cold_max", ""}, {"_cold_mean", ""}, {"_warm_max", ""}, {"_warm_mean", ""},
                              {"_warm_hits", ""}, {"_max_changes", ""}, {"_per_change_max", ""}};
    const uint32_t vals[] = {cold_max, (uint32_t)(cold_sum / ALLOC_CASES), warm_max, (uint32_t)(warm_sum / ALLOC_CASES),
                             warm_hits, worst_changes, per_change};
    for (unsigned n = 0; n < 7u; ++n) {
        size_t m = 0;
        for (const char *q = key; *q != '\0' && m < 40u; ++q) {
            k2[m++] = *q;
        }
        for (const char *q = parts[n][0]; *q != '\0' && m < 62u; ++q) {
            k2[m++] = *q;
        }
        k2[m] = '\0';
        put_kv(k2, vals[n]);
    }
    return 0;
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

static pcw_traj_planner_t g_planner; /* 12 KB, as in the application's state */

/* The Fig. 5 plan with the demo's MIF-fast parameters (host_sim/pcwsim/paper.py FAST_FW). */
static int run_plan(float ipt, uint32_t overhead)
{
    pcw_params_t p;
    pcw_params_default(&p);
    p.plan_mode = 1.0f;
    p.com_height = 0.25f;
    p.mu = 0.44f;
    p.plan_margin = 1.0f;
    p.friction_circle = 1.0f;
    const pcw_vec3_t a = {{0.0f, 0.0f, 0.0f}}, b = {{2.0f, 1.0f, 0.0f}};
    const float phi0[4] = {0.0f, 0.0f, 0.0f, 0.0f};
    uint32_t t0 = bench_clock_now();
    if (pcw_traj_plan_begin(&g_planner, &p, PCW_DIST_SCHEME_MIFDC, &a, &b, phi0,
                            PCW_TRAJ_REQUEST_SHORTEST, 0.0f) != PCW_OK) {
        return 1;
    }
    uint32_t t1 = bench_clock_now();
    float total = (float)bench_clock_elapsed(t0, t1) * ipt - (float)overhead;
    float worst = 0.0f;
    uint32_t calls = 0;
    bool done = false;
    while (!done && calls < 100000u) {
        t0 = bench_clock_now();
        const pcw_status_t st = pcw_traj_plan_iterate(&g_planner, &done);
        t1 = bench_clock_now();
        if (st != PCW_OK) {
            return 1;
        }
        const float ins = (float)bench_clock_elapsed(t0, t1) * ipt - (float)overhead;
        total += ins;
        worst = (ins > worst) ? ins : worst;
        calls++;
    }
    pcw_traj_plan_result_t r;
    if (!done || pcw_traj_plan_result(&g_planner, &r) != PCW_OK || !r.topp) {
        sh_puts("bench: the Fig. 5 plan did not come from the time-optimal planner\n");
        return 1;
    }
    put_kv("plan_fig5_instructions", (uint32_t)(total + 0.5f));
    put_kv("plan_fig5_calls", calls);
    put_kv("plan_fig5_call_max", (uint32_t)(worst + 0.5f));
    put_kv("plan_fig5_duration_us", (uint32_t)(r.traj.duration * 1.0e6f + 0.5f));
    put_kv("plan_fig5_grid_points", r.traj.prof.n);
    put_kv("plan_fig5_lp_iterations", g_planner.topp.lp_iterations);
    put_kv("plan_planner_bytes", (uint32_t)sizeof(pcw_traj_planner_t));
    put_kv("plan_traj_bytes", (uint32_t)sizeof(pcw_traj_t));
    return 0;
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
    if ((BENCH_SCENARIOS & 8u) != 0u) {
        if (run_alloc("alloc_default", &p, 0.0f, ipt, overhead) != 0 ||
            run_alloc("alloc_box2", &p, 2.0f, ipt, overhead) != 0) {
            sh_puts("bench: pcw_dist_exact failed\n");
            return 1;
        }
    }
    if ((BENCH_SCENARIOS & 16u) != 0u && run_plan(ipt, overhead) != 0) {
        sh_puts("bench: the plan failed\n");
        return 1;
    }
    return 0;
}
