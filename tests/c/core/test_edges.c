/*
 * test_edges.c - the core's public functions and error paths the module tests do not reach
 * (found by make coverage): the small matrix helpers against direct sums, the redistribution on
 * an explicit null projector, angle wrapping far outside (-pi, pi] and of non-finite values,
 * odometry over a large heading change, and the argument checks (NULL, non-finite, range) of
 * the ground model, the non-slip limits, the trajectory and the planner.
 */
#include "core_test_util.h"
#include "pcw/pcw_topp.h"

static void test_mat_helpers_against_sums(void **state)
{
    (void)state;
    rng_t r = rng_seed(11);
    pcw_mat3_t a, id;
    pcw_vec3_t x = rng_vec3(&r, 2, 2, 2), y;
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++) {
            a.m[i][j] = (float)rng_uniform(&r, -1, 1);
        }
    }
    pcw_mat3_identity(&id);
    pcw_mat3_tmulv(&a, &x, &y);
    for (int i = 0; i < 3; i++) {
        double s = 0;
        for (int k = 0; k < 3; k++) {
            s += (double)a.m[k][i] * x.v[k];
            assert_true(id.m[i][k] == (i == k ? 1.0f : 0.0f));
        }
        assert_near(y.v[i], s, TOL_ID, 2, "A^T x");
    }
    pcw_mat3x8_t b;
    pcw_mat8x3_t c;
    pcw_vec8_t v;
    for (int i = 0; i < 3; i++) {
        for (int k = 0; k < 8; k++) {
            b.m[i][k] = (float)rng_uniform(&r, -1, 1);
            c.m[k][i] = (float)rng_uniform(&r, -1, 1);
        }
    }
    for (int k = 0; k < 8; k++) {
        v.v[k] = (float)rng_uniform(&r, -1, 1);
    }
    pcw_vec3_t bv;
    pcw_mat3_t bc;
    pcw_mat3x8_mulv(&b, &v, &bv);
    pcw_mat3x8_mul8x3(&b, &c, &bc);
    for (int i = 0; i < 3; i++) {
        double s = 0;
        for (int k = 0; k < 8; k++) {
            s += (double)b.m[i][k] * v.v[k];
        }
        assert_near(bv.v[i], s, TOL_ID, 8, "B v");
        for (int j = 0; j < 3; j++) {
            double t = 0;
            for (int k = 0; k < 8; k++) {
                t += (double)b.m[i][k] * c.m[k][j];
            }
            assert_near(bc.m[i][j], t, TOL_ID, 8, "B C");
        }
    }
    pcw_mat8_t e;
    pcw_mat8_identity(&e);
    for (int i = 0; i < 8; i++) {
        for (int j = 0; j < 8; j++) {
            assert_true(e.m[i][j] == (i == j ? 1.0f : 0.0f));
        }
    }
    pcw_blk8_t blk, inv;
    memset(&blk, 0, sizeof blk);
    blk.b[2][1][0] = NAN;
    assert_int_equal(pcw_blk8_inv(&blk, 1e-6f, &inv), PCW_ERR_NONFINITE);
    assert_int_equal(pcw_blk8_inv(NULL, 1e-6f, &inv), PCW_ERR_ARG);
}

/* Redistribution on the explicit MIFDC projector: within the limits, wrench kept (J_I^T N = 0). */
static void test_redistribute_explicit_projector(void **state)
{
    (void)state;
    const pcw_params_t p = default_params();
    const float phi[4] = {0.3f, -1.1f, 2.0f, 0.7f};
    pcw_kin_t k;
    assert_int_equal(pcw_kin_update(&k, &p, phi), PCW_OK);
    pcw_mat8_t n;
    assert_int_equal(pcw_dist_projector(&k, PCW_DIST_SCHEME_MIFDC, NULL, p.eq28_tol, &n), PCW_OK);
    float t_lim[8];
    pcw_params_torque_limits(&p, t_lim);
    const pcw_vec3_t f = {{40.0f, 10.0f, 5.0f}};
    pcw_vec8_t gp;
    assert_int_equal(pcw_dist_particular(&k, PCW_DIST_SCHEME_MIFDC, &f, &gp), PCW_OK);
    gp.v[1] += 1.5f * t_lim[1]; /* one joint past its limit */
    pcw_dist_out_t out;
    memset(&out, 0, sizeof out);
    assert_int_equal(pcw_dist_redistribute(&gp, &n, t_lim, 0.9f, &out), PCW_OK);
    for (int j = 0; j < 8; j++) {
        assert_true(fabsf(out.gamma[j]) <= t_lim[j] * (1.0f + 1e-5f));
    }
    assert_true(out.limited != 0u);
    const pcw_vec8_t bad = {{NAN, 0, 0, 0, 0, 0, 0, 0}};
    assert_int_equal(pcw_dist_redistribute(&bad, &n, t_lim, 0.9f, &out), PCW_ERR_NONFINITE);
    assert_int_equal(pcw_dist_redistribute(NULL, &n, t_lim, 0.9f, &out), PCW_ERR_ARG);
    assert_int_equal(pcw_dist_redistribute(&gp, &n, t_lim, 2.0f, &out) != PCW_OK, 1);
}

static void test_wrap_and_odometry(void **state)
{
    (void)state;
    const float big[] = {7.5f * (float)PI_D, -9.25f * (float)PI_D, 1000.0f, -1234.5f};
    for (size_t i = 0; i < sizeof big / sizeof big[0]; i++) {
        const float w = pcw_kin_wrap_angle(big[i]);
        assert_true(w > -(float)PI_D - 1e-6f && w <= (float)PI_D + 1e-6f);
        assert_near(sinf(w), sin((double)big[i]), 1e-3, 1, "wrap keeps the angle");
    }
    assert_true(isnan(pcw_kin_wrap_angle(NAN)));
    assert_true(isinf(pcw_kin_wrap_angle(INFINITY)));
    /* a full quarter turn in one step: the exact arc (series not used) */
    pcw_vec3_t pose = {{0, 0, 0}};
    const pcw_vec3_t xd = {{1.0f, 0.0f, (float)PI_D / 2}};
    assert_int_equal(pcw_kin_odom_step(&pose, &xd, 1.0f), PCW_OK);
    assert_near(pose.v[0], 2.0 / PI_D, 1e-5, 1, "arc x");
    assert_near(pose.v[1], 2.0 / PI_D, 1e-5, 1, "arc y");
    assert_near(pose.v[2], PI_D / 2, 1e-6, 1, "arc heading");
    assert_int_equal(pcw_kin_odom_step(NULL, &xd, 1.0f), PCW_ERR_ARG);
    const pcw_params_t p = default_params();
    float pc[2];
    assert_int_equal(pcw_kin_contact_point(&p, 4, 0.0f, pc), PCW_ERR_ARG);
    assert_int_equal(pcw_kin_contact_point(&p, 0, NAN, pc), PCW_ERR_NONFINITE);
    assert_int_equal(pcw_kin_contact_point(NULL, 0, 0.0f, pc), PCW_ERR_ARG);
}

static void test_nonslip_argument_checks(void **state)
{
    (void)state;
    const pcw_params_t p = default_params();
    float g[8] = {0};
    float lim[8];
    uint8_t viol = 0;
    float util[4];
    assert_int_equal(pcw_nonslip_eq12_limits(NULL, lim), PCW_ERR_ARG);
    assert_int_equal(pcw_nonslip_eq12_check(NULL, g, 0.5f, &viol), PCW_ERR_ARG);
    assert_int_equal(pcw_nonslip_eq12_check(&p, g, 0.0f, &viol), PCW_ERR_RANGE);
    assert_int_equal(pcw_nonslip_eq12_check(&p, g, NAN, &viol), PCW_ERR_NONFINITE);
    assert_int_equal(pcw_nonslip_circle_check(NULL, g, 0.5f, util, &viol), PCW_ERR_ARG);
    assert_int_equal(pcw_nonslip_circle_check(&p, g, 1.5f, util, &viol), PCW_ERR_RANGE);
    g[3] = INFINITY;
    assert_int_equal(pcw_nonslip_circle_check(&p, g, 0.5f, util, &viol), PCW_ERR_NONFINITE);
    const float mres[2] = {0.1f, 0.2f};
    pcw_vec3_t b;
    assert_int_equal(pcw_nonslip_eq14_bound(NULL, 0, 0.0f, mres, &b), PCW_ERR_ARG);
    assert_int_equal(pcw_nonslip_eq14_bound(&p, 4, 0.0f, mres, &b), PCW_ERR_ARG);
    assert_int_equal(pcw_nonslip_eq14_bound(&p, 0, NAN, mres, &b), PCW_ERR_NONFINITE);
    const float acc[2] = {0.1f, 0.0f};
    bool ok = true;
    assert_int_equal(pcw_nonslip_accel_check(NULL, acc, 0.5f, &ok), PCW_ERR_ARG);
}

static void test_planner_idle_and_abort(void **state)
{
    (void)state;
    pcw_traj_planner_t pl;
    memset(&pl, 0, sizeof pl);
    bool done = true;
    assert_int_equal(pcw_traj_plan_iterate(&pl, &done), PCW_ERR_NOT_READY);
    assert_false(done);
    assert_int_equal(pcw_traj_plan_iterate(NULL, &done), PCW_ERR_ARG);
    pcw_traj_plan_result_t res;
    assert_int_equal(pcw_traj_plan_result(NULL, &res), PCW_ERR_ARG);
    assert_true(pcw_traj_plan_result(&pl, &res) != PCW_OK); /* nothing planned */
    const pcw_params_t p = default_params();
    const pcw_vec3_t start = {{0, 0, 0}}, goal = {{0.5f, 0.2f, 0.3f}};
    const float phi[4] = {0, 0, 0, 0};
    assert_int_equal(pcw_traj_plan_begin(&pl, &p, PCW_DIST_SCHEME_MIFDC, &start, &goal, phi,
                                         PCW_TRAJ_REQUEST_SHORTEST, 0.0f), PCW_OK);
    assert_int_equal(pcw_traj_plan_iterate(&pl, &done), PCW_OK);
    pcw_traj_plan_abort(&pl);
    assert_int_equal(pcw_traj_plan_iterate(&pl, &done), PCW_ERR_NOT_READY);
    pcw_traj_plan_abort(NULL); /* no-op */
}

/* The argument checks of the ground model, the non-slip limits and the trajectory. */
static void test_ground_nonslip_traj_argument_checks(void **state)
{
    (void)state;
    const pcw_params_t p = default_params();
    const float phi[4] = {0, 0, 0, 0};
    pcw_kin_t k;
    assert_int_equal(pcw_kin_update(&k, &p, phi), PCW_OK);
    float r = 0.0f;
    assert_int_equal(pcw_ground_patch_radius(0.1f, 0.2f, NULL), PCW_ERR_ARG);
    assert_int_equal(pcw_ground_patch_radius(NAN, 0.2f, &r), PCW_ERR_NONFINITE);
    assert_int_equal(pcw_ground_patch_radius(0.1f, -0.2f, &r), PCW_ERR_RANGE);
    float q[4];
    assert_int_equal(pcw_ground_wheel_loads(NULL, &k, NULL, q), PCW_ERR_ARG);
    pcw_params_t pt = p;
    pt.load_transfer = 1.0f;
    const float bad_acc[2] = {NAN, 0.0f};
    assert_int_equal(pcw_ground_wheel_loads(&pt, &k, bad_acc, q), PCW_ERR_NONFINITE);
    pcw_ground_coeffs_t c;
    assert_int_equal(pcw_ground_coeffs(NULL, &c), PCW_ERR_ARG);
    const float qd[8] = {0}, sd[4] = {0};
    float tau[8];
    pcw_vec3_t f;
    assert_int_equal(pcw_ground_joint_resistance(NULL, qd, sd, 0.1f, 0.1f, tau), PCW_ERR_ARG);
    assert_int_equal(pcw_ground_joint_resistance(&p, NULL, sd, 0.1f, 0.1f, tau), PCW_ERR_ARG);
    assert_int_equal(pcw_ground_joint_resistance(&p, qd, sd, NAN, 0.1f, tau), PCW_ERR_NONFINITE);
    assert_int_equal(pcw_ground_joint_resistance(&p, qd, sd, -1.0f, 0.1f, tau), PCW_ERR_RANGE);
    assert_int_equal(pcw_ground_fres_eq11(NULL, &k, qd, sd, 0.1f, 0.1f, &f), PCW_ERR_ARG);
    assert_int_equal(pcw_ground_compensation(&p, &k, qd, sd, NULL), PCW_ERR_ARG);
    pcw_dist_limits_t lim;
    assert_int_equal(pcw_nonslip_limits(NULL, NULL, &lim), PCW_ERR_ARG);
    const float bad_q[4] = {NAN, 1, 1, 1};
    assert_int_equal(pcw_nonslip_limits(&p, bad_q, &lim), PCW_ERR_NONFINITE);
    float util[4];
    const float g[8] = {0};
    assert_int_equal(pcw_nonslip_circle_util(NULL, NULL, g, util), PCW_ERR_ARG);
    bool ok = false;
    const float acc_nan[2] = {NAN, 0.0f}, acc[2] = {0.1f, 0.0f};
    assert_int_equal(pcw_nonslip_accel_check(&p, acc_nan, 0.5f, &ok), PCW_ERR_NONFINITE);
    assert_int_equal(pcw_nonslip_accel_check(&p, acc, 0.0f, &ok), PCW_ERR_RANGE);
    pcw_traj_t tr;
    const pcw_vec3_t a = {{0, 0, 0}}, b = {{0.5f, 0, 0}};
    assert_int_equal(pcw_traj_init(NULL, &a, &b, 1.0f), PCW_ERR_ARG);
    memset(&tr, 0, sizeof tr);
    pcw_vec3_t x;
    assert_int_equal(pcw_traj_eval(NULL, 0.0f, &x, NULL, NULL), PCW_ERR_ARG);
    assert_int_equal(pcw_traj_eval(&tr, 0.0f, &x, NULL, NULL), PCW_ERR_RANGE); /* duration 0 */
    bool passed = false;
    pcw_traj_fail_t why;
    float worst;
    assert_int_equal(pcw_traj_check_duration(&p, PCW_DIST_SCHEME_MIFDC, &a, &b, NULL, 1.0f, &passed,
                                             &why, &worst), PCW_ERR_ARG);
    const float phi_nan[4] = {NAN, 0, 0, 0};
    assert_int_equal(pcw_traj_check_duration(&p, PCW_DIST_SCHEME_MIFDC, &a, &b, phi_nan, 1.0f,
                                             &passed, &why, &worst), PCW_ERR_NONFINITE);
    pcw_traj_planner_t pl;
    memset(&pl, 0, sizeof pl);
    assert_int_equal(pcw_traj_plan_begin(&pl, &p, PCW_DIST_SCHEME_MIFDC, &a, &b, phi,
                                         (pcw_traj_request_t)9, 1.0f), PCW_ERR_ARG);
}

static void test_ctrl_argument_checks(void **state)
{
    (void)state;
    pcw_ctrl_state_t *s = test_malloc(sizeof *s);
    assert_int_equal(pcw_ctrl_init(NULL), PCW_ERR_ARG);
    assert_int_equal(pcw_ctrl_init(s), PCW_OK);
    assert_int_equal(pcw_ctrl_reset_integral(NULL), PCW_ERR_ARG);
    assert_int_equal(pcw_ctrl_reset_odometry(NULL), PCW_ERR_ARG);
    const pcw_vec3_t pose = {{0.1f, 0.2f, 0.3f}}, bad = {{NAN, 0, 0}};
    assert_int_equal(pcw_ctrl_set_pose(NULL, &pose), PCW_ERR_ARG);
    assert_int_equal(pcw_ctrl_set_pose(s, &bad), PCW_ERR_NONFINITE);
    assert_int_equal(pcw_ctrl_set_pose(s, &pose), PCW_OK);
    test_free(s);
    /* the time-optimal planner's argument checks */
    pcw_topp_t *tp = test_malloc(sizeof *tp);
    const pcw_params_t p = default_params();
    const pcw_vec3_t g = {{0.5f, 0, 0}};
    const float phi[4] = {0, 0, 0, 0};
    bool done = false;
    assert_int_equal(pcw_topp_begin(NULL, &p, &pose, &g, phi), PCW_ERR_ARG);
    assert_int_equal(pcw_topp_begin(tp, &p, &bad, &g, phi), PCW_ERR_NONFINITE);
    assert_int_equal(pcw_topp_iterate(NULL, 10, &done), PCW_ERR_ARG);
    memset(tp, 0, sizeof *tp); /* IDLE: nothing to do, the budget is not spent on it */
    tp->phase = PCW_TOPP_PHASE_IDLE;
    (void)pcw_topp_iterate(tp, 10, &done);
    assert_false(done);
    test_free(tp);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_mat_helpers_against_sums),
        cmocka_unit_test(test_redistribute_explicit_projector),
        cmocka_unit_test(test_wrap_and_odometry),
        cmocka_unit_test(test_nonslip_argument_checks),
        cmocka_unit_test(test_planner_idle_and_abort),
        cmocka_unit_test(test_ground_nonslip_traj_argument_checks),
        cmocka_unit_test(test_ctrl_argument_checks),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
