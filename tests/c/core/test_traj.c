/* test_traj.c - 7th-order profile, trajectory endpoints and continuity, the duration planner. */
#include "core_test_util.h"

static void test_traj_profile_boundary_conditions(void **state)
{
    (void)state;
    float s, ds, dds, ddds;
    pcw_traj_profile(0.0f, &s, &ds, &dds, &ddds);
    assert_true(s == 0 && ds == 0 && dds == 0 && ddds == 0);
    pcw_traj_profile(1.0f, &s, &ds, &dds, &ddds);
    assert_near(s, 1.0, 1e-6, 1, "s(1)");
    assert_near(ds, 0.0, 1e-4, 1, "s'(1)");
    assert_near(dds, 0.0, 1e-3, 1, "s''(1)");
    assert_near(ddds, 0.0, 1e-2, 1, "s'''(1)");
    pcw_traj_profile(0.5f, &s, &ds, NULL, NULL);
    assert_near(s, 0.5, 1e-6, 1, "s(0.5)");
    assert_near(ds, 2.1875, 1e-5, 1, "peak s'");
    /* derivatives are derivatives: central differences */
    for (int i = 1; i < 100; i++) {
        const double t = i / 100.0, h = 1e-3;
        float sp, sm, dp, dm, ddp, ddm, d0, dd0, ddd0;
        pcw_traj_profile((float)(t + h), &sp, &dp, &ddp, NULL);
        pcw_traj_profile((float)(t - h), &sm, &dm, &ddm, NULL);
        pcw_traj_profile((float)t, NULL, &d0, &dd0, &ddd0);
        assert_near((sp - sm) / (2 * h), d0, 2e-3, 1, "ds");
        assert_near((dp - dm) / (2 * h), dd0, 1e-2, 5, "dds");
        assert_near((ddp - ddm) / (2 * h), ddd0, 5e-2, 50, "ddds");
    }
}

static void test_traj_endpoints_and_continuity(void **state)
{
    (void)state;
    pcw_traj_t tr;
    const pcw_vec3_t a = {{0.5f, -1.0f, 0.2f}}, b = {{2.5f, 0.0f, -1.0f}};
    assert_int_equal(pcw_traj_init(&tr, &a, &b, 3.0f), PCW_OK);
    pcw_vec3_t x, v, ac;
    pcw_traj_eval(&tr, 0.0f, &x, &v, &ac);
    for (int j = 0; j < 3; j++)
        assert_true(x.v[j] == a.v[j] && v.v[j] == 0 && ac.v[j] == 0);
    pcw_traj_eval(&tr, 3.0f, &x, &v, &ac);
    for (int j = 0; j < 3; j++) {
        assert_near(x.v[j], b.v[j], 1e-6, 1, "goal");
        assert_true(v.v[j] == 0 && ac.v[j] == 0);
    }
    pcw_traj_eval(&tr, -1.0f, &x, &v, NULL);
    assert_true(x.v[0] == a.v[0] && v.v[0] == 0);
    pcw_traj_eval(&tr, 10.0f, &x, &v, NULL);
    assert_near(x.v[1], b.v[1], 1e-6, 1, "hold goal");
    /* velocity is the derivative of position; no jump anywhere, including near the ends */
    float prev[3] = {a.v[0], a.v[1], a.v[2]};
    const float dt = 0.01f; /* float32 s(tau) cancels ~1e-6 of 2 m: keep dt coarse enough */
    for (int i = 1; i <= 300; i++) {
        pcw_vec3_t xm, xp, vm;
        const float t = i * dt;
        pcw_traj_eval(&tr, t, &xp, NULL, NULL);
        pcw_traj_eval(&tr, t - 0.5f * dt, &xm, &vm, NULL);
        for (int j = 0; j < 3; j++) {
            assert_near((xp.v[j] - prev[j]) / dt, vm.v[j], 3e-3, 1, "xd = d x / dt");
            prev[j] = xp.v[j];
        }
    }
    assert_int_equal(pcw_traj_init(&tr, &a, &b, 0.0f), PCW_ERR_RANGE);
    assert_int_equal(pcw_traj_init(&tr, &a, &b, NAN), PCW_ERR_NONFINITE);
    assert_int_equal(pcw_traj_eval(&tr, NAN, &x, NULL, NULL), PCW_ERR_NONFINITE);
}

static pcw_traj_plan_result_t run_plan(const pcw_params_t *p, pcw_dist_scheme_t sch, const pcw_vec3_t *s,
                                       const pcw_vec3_t *g, const float phi[4], pcw_traj_request_t req, float treq)
{
    pcw_traj_planner_t pl;
    memset(&pl, 0, sizeof(pl));
    assert_int_equal(pcw_traj_plan_begin(&pl, p, sch, s, g, phi, req, treq), PCW_OK);
    pcw_traj_plan_result_t res;
    assert_int_equal(pcw_traj_plan_result(&pl, &res), PCW_ERR_NOT_READY);
    /* a second plan cannot start while one runs */
    bool done = false;
    assert_int_equal(pcw_traj_plan_iterate(&pl, &done), PCW_OK);
    if (!done)
        assert_int_equal(pcw_traj_plan_begin(&pl, p, sch, s, g, phi, req, treq), PCW_ERR_BUSY);
    int guard = 0;
    while (!done) {
        assert_int_equal(pcw_traj_plan_iterate(&pl, &done), PCW_OK);
        assert_true(++guard < 100000);
    }
    assert_int_equal(pcw_traj_plan_result(&pl, &res), PCW_OK);
    return res;
}

/* The paper's move (2 m in x, 1 m in y, orientation held): the planned duration passes its own
 * check, 10% less does not, and the work was spread over many bounded iterate calls. */
static void test_traj_planner_shortest_is_tight(void **state)
{
    (void)state;
    pcw_params_t p = default_params();
    const pcw_vec3_t s = {{0, 0, 0}}, g = {{2, 1, 0}};
    const float phi[4] = {0, 0, 0, 0};
    const pcw_dist_scheme_t schemes[2] = {PCW_DIST_SCHEME_MTN, PCW_DIST_SCHEME_MIFDC};
    for (int k = 0; k < 2; k++) {
        pcw_traj_plan_result_t res = run_plan(&p, schemes[k], &s, &g, phi, PCW_TRAJ_REQUEST_SHORTEST, 0);
        assert_int_equal(res.outcome, PCW_TRAJ_OUTCOME_SHORTEST);
        const float t = res.traj.duration;
        bool ok;
        pcw_traj_fail_t why;
        float util;
        assert_int_equal(pcw_traj_check_duration(&p, schemes[k], &s, &g, phi, t, &ok, &why, &util), PCW_OK);
        assert_true(ok);
        assert_true(util <= 1.0f);
        assert_int_equal(pcw_traj_check_duration(&p, schemes[k], &s, &g, phi, 0.9f * t, &ok, &why, &util), PCW_OK);
        assert_false(ok);
        assert_true(res.iterations > 20);
        print_message("%s: shortest safe duration %.3f s (%u candidates, %u iterate calls); 0.9 T fails by check %d\n",
                      pcw_dist_scheme_name(schemes[k]), t, res.candidates, res.iterations, why);
        /* never faster than the robot-level bound: T^2 >= s''max D / (m mu g) */
        assert_true(t * t >= 7.5f * sqrtf(5.0f) / (p.plan_margin * p.mu * p.g));
    }
}

static void test_traj_planner_requested_duration_modes(void **state)
{
    (void)state;
    pcw_params_t p = default_params();
    const pcw_vec3_t s = {{0, 0, 0}}, g = {{1.0f, -0.5f, 0.8f}};
    const float phi[4] = {0.3f, -0.2f, 1.0f, 2.0f};
    pcw_traj_plan_result_t r0 = run_plan(&p, PCW_DIST_SCHEME_MIFDC, &s, &g, phi, PCW_TRAJ_REQUEST_SHORTEST, 0);
    assert_int_equal(r0.outcome, PCW_TRAJ_OUTCOME_SHORTEST);
    const float tmin = r0.traj.duration;
    pcw_traj_plan_result_t r1 = run_plan(&p, PCW_DIST_SCHEME_MIFDC, &s, &g, phi, PCW_TRAJ_REQUEST_REJECT, 1.5f * tmin);
    assert_int_equal(r1.outcome, PCW_TRAJ_OUTCOME_ACCEPTED);
    assert_true(r1.traj.duration == 1.5f * tmin);
    pcw_traj_plan_result_t r2 = run_plan(&p, PCW_DIST_SCHEME_MIFDC, &s, &g, phi, PCW_TRAJ_REQUEST_REJECT, 0.5f * tmin);
    assert_int_equal(r2.outcome, PCW_TRAJ_OUTCOME_REJECTED);
    pcw_traj_plan_result_t r3 = run_plan(&p, PCW_DIST_SCHEME_MIFDC, &s, &g, phi, PCW_TRAJ_REQUEST_STRETCH, 0.5f * tmin);
    assert_int_equal(r3.outcome, PCW_TRAJ_OUTCOME_STRETCHED);
    assert_true(r3.traj.duration > 0.5f * tmin && r3.traj.duration < 1.1f * tmin);
    bool ok;
    pcw_traj_check_duration(&p, PCW_DIST_SCHEME_MIFDC, &s, &g, phi, r3.traj.duration, &ok, NULL, NULL);
    assert_true(ok);
    print_message("move with turn: shortest %.3f s, stretched 0.5 T_min request to %.3f s\n", tmin, r3.traj.duration);
}

static void test_traj_planner_infeasible_and_invalid(void **state)
{
    (void)state;
    pcw_params_t p = default_params();
    const pcw_vec3_t s = {{0, 0, 0}}, g = {{2, 1, 0}};
    const float phi[4] = {0, 0, 0, 0};
    /* a 1 s time budget cannot fit this move */
    p.plan_t_max = 1.0f;
    pcw_traj_plan_result_t r = run_plan(&p, PCW_DIST_SCHEME_MIFDC, &s, &g, phi, PCW_TRAJ_REQUEST_SHORTEST, 0);
    assert_int_equal(r.outcome, PCW_TRAJ_OUTCOME_INFEASIBLE);
    p = default_params();
    pcw_traj_planner_t pl;
    memset(&pl, 0, sizeof(pl));
    const pcw_vec3_t bad = {{NAN, 0, 0}};
    assert_int_equal(pcw_traj_plan_begin(&pl, &p, PCW_DIST_SCHEME_MIFDC, &s, &bad, phi, PCW_TRAJ_REQUEST_SHORTEST, 0),
                     PCW_ERR_NONFINITE);
    assert_int_equal(pcw_traj_plan_begin(&pl, &p, PCW_DIST_SCHEME_MIFDC, &s, &g, phi, PCW_TRAJ_REQUEST_REJECT, -1.0f),
                     PCW_ERR_RANGE);
    p.mu = -1.0f;
    assert_int_equal(pcw_traj_plan_begin(&pl, &p, PCW_DIST_SCHEME_MIFDC, &s, &g, phi, PCW_TRAJ_REQUEST_SHORTEST, 0),
                     PCW_ERR_INVALID_PARAMS);
    bool done;
    assert_int_equal(pcw_traj_plan_iterate(&pl, &done), PCW_ERR_NOT_READY);
    /* no motion: the shortest duration is the floor */
    p = default_params();
    r = run_plan(&p, PCW_DIST_SCHEME_MTN, &s, &s, phi, PCW_TRAJ_REQUEST_SHORTEST, 0);
    assert_int_equal(r.outcome, PCW_TRAJ_OUTCOME_SHORTEST);
    assert_near(r.traj.duration, PCW_TRAJ_T_MIN, 1e-6, 1, "zero move");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_traj_profile_boundary_conditions),
        cmocka_unit_test(test_traj_endpoints_and_continuity),
        cmocka_unit_test(test_traj_planner_shortest_is_tight),
        cmocka_unit_test(test_traj_planner_requested_duration_modes),
        cmocka_unit_test(test_traj_planner_infeasible_and_invalid),
    };
    return cmocka_run_group_tests_name("traj", tests, NULL, NULL);
}
