/* bench_step.c - the control-step benchmark's scenarios (bench_step.h). */
#include "bench_step.h"

#include "pcw/pcw_kin.h"

const char *bench_scenario_name(bench_scenario_t sc)
{
    switch (sc) {
    case BENCH_NOMINAL: return "mifdc_nominal";
    case BENCH_LIMITED: return "mifdc_limited";
    case BENCH_MTN: return "mtn_nominal";
    }
    return "?";
}

int bench_run(bench_scenario_t sc, const pcw_params_t *p, uint32_t steps, bench_result_t *r)
{
    r->min_ticks = UINT32_MAX;
    r->max_ticks = 0u;
    r->sum_ticks = 0u;
    r->steps = 0u;
    r->flags_or = 0u;
    r->limited_or = 0u;
    r->min_delivered = 1.0f;
    r->status = PCW_ERR_ARG;
    if (steps < 2u) {
        return 1;
    }
    const pcw_dist_scheme_t scheme = sc == BENCH_MTN ? PCW_DIST_SCHEME_MTN : PCW_DIST_SCHEME_MIFDC;
    const float pos_err_max = sc == BENCH_LIMITED ? 0.2f : 0.0f;
    pcw_ctrl_state_t s;
    /* the constants of the set are computed at load, as the application does (pcw_ctrl.h) */
    r->status = pcw_ctrl_init(&s);
    if (r->status == PCW_OK) {
        r->status = pcw_ctrl_configure(&s, p);
    }
    if (r->status != PCW_OK) {
        return 1;
    }
    const float phi[4] = {0.349f, -0.175f, 0.611f, 0.087f};
    pcw_kin_t k;
    r->status = pcw_kin_update(&k, p, phi);
    const pcw_vec3_t xdot = {{0.5f, 0.1f, 0.2f}};
    pcw_ctrl_joints_t js;
    if (r->status == PCW_OK) {
        r->status = pcw_kin_joint_rates(&k, &xdot, js.qd, NULL);
    }
    if (r->status != PCW_OK) {
        return 1;
    }
    for (unsigned j = 0; j < 8u; ++j) {
        js.q[j] = (j % 2u) != 0u ? phi[j / 2u] : 0.1f * (float)j;
    }
    const pcw_ctrl_mode_t mode = {scheme, true, true};
    const float dt = 0.002f;
    for (uint32_t i = 0; i < steps; ++i) {
        const float t = dt * (float)i;
        const float pos_err = pos_err_max * (float)i / (float)(steps - 1u);
        const pcw_ctrl_ref_t ref = {
            .x = {{0.5f * t + pos_err, 0.1f * t + 0.5f * pos_err, 0.2f * t}},
            .xd = {{0.5f, 0.1f, 0.2f}},
            .xdd = {{0.3f, -0.1f, 0.05f}},
        };
        pcw_ctrl_out_t out;
        const uint32_t t0 = bench_clock_now();
        const pcw_status_t rc = pcw_ctrl_step(&s, p, &js, &ref, &mode, dt, &out);
        const uint32_t t1 = bench_clock_now();
        if (rc != PCW_OK) {
            r->status = rc;
            return 1;
        }
        const uint32_t d = bench_clock_elapsed(t0, t1);
        r->min_ticks = d < r->min_ticks ? d : r->min_ticks;
        r->max_ticks = d > r->max_ticks ? d : r->max_ticks;
        r->sum_ticks += d;
        r->steps++;
        r->flags_or |= out.flags;
        r->limited_or |= out.limited;
        r->min_delivered = out.delivered < r->min_delivered ? out.delivered : r->min_delivered;
    }
    if (sc == BENCH_LIMITED && r->limited_or == 0u) {
        r->status = PCW_ERR_INFEASIBLE; /* the scenario did not engage the limits */
        return 1;
    }
    return 0;
}
