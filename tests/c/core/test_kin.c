/* test_kin.c - kinematics identities, finite differences of the caster geometry, odometry. */
#include "core_test_util.h"

static void test_kin_det_ji_is_br(void **state)
{
    (void)state;
    pcw_params_t p = default_params();
    rng_t r = rng_seed(10);
    for (int n = 0; n < N_RANDOM; n++) {
        for (size_t i = 0; i < 4; i++) {
            pcw_mat3_t j;
            assert_int_equal(pcw_kin_wheel_jacobian(&p, i, (float)rng_uniform(&r, -10, 10), &j), PCW_OK);
            assert_near(pcw_mat3_det(&j), p.b * p.r, 1e-6, 1, "det J_i = b r");
        }
    }
}

static void test_kin_jf_ji_identity_and_bji_a(void **state)
{
    (void)state;
    pcw_params_t p = default_params();
    rng_t r = rng_seed(11);
    for (int n = 0; n < N_RANDOM; n++) {
        float phi[4];
        rng_phi(&r, phi);
        pcw_kin_t k;
        assert_int_equal(pcw_kin_update(&k, &p, phi), PCW_OK);
        pcw_mat3_t e;
        pcw_mat3x8_mul8x3(&k.J_F, &k.J_I, &e);
        for (int a = 0; a < 3; a++)
            for (int c = 0; c < 3; c++)
                assert_near(e.m[a][c], a == c ? 1.0 : 0.0, 1e-4, 1, "J_F J_I = E");
        /* B J_I = A, column by column */
        for (int c = 0; c < 3; c++) {
            pcw_vec8_t col, bc;
            for (int j = 0; j < 8; j++)
                col.v[j] = k.J_I.m[j][c];
            pcw_blk8_mulv(&k.B, &col, &bc);
            for (int j = 0; j < 8; j++)
                assert_near(bc.v[j], k.A.m[j][c], 1e-5, 1, "B J_I = A");
        }
    }
}

static void test_kin_residual_zero_for_rigid_motion_nonzero_for_slip(void **state)
{
    (void)state;
    pcw_params_t p = default_params();
    rng_t r = rng_seed(12);
    for (int n = 0; n < N_RANDOM; n++) {
        float phi[4], qd[8], sd[4], e[8], slip[4];
        rng_phi(&r, phi);
        pcw_kin_t k;
        pcw_kin_update(&k, &p, phi);
        pcw_vec3_t x = rng_vec3(&r, 1.5, 1.5, 2), xb;
        assert_int_equal(pcw_kin_joint_rates(&k, &x, qd, sd), PCW_OK);
        for (int i = 0; i < 4; i++)
            assert_near(sd[i], x.v[2] - qd[2 * i + 1], 1e-6, 1, "sigma_dot = w - phi_dot");
        assert_int_equal(pcw_kin_twist(&k, qd, &xb), PCW_OK);
        for (int j = 0; j < 3; j++)
            assert_near(xb.v[j], x.v[j], 1e-4, max_abs3(&x), "J_F J_I xdot = xdot");
        assert_int_equal(pcw_kin_slip_residual(&k, qd, e, slip), PCW_OK);
        for (int i = 0; i < 4; i++)
            assert_true(slip[i] < 2e-5f * (1.0f + (float)max_abs3(&x)));
        /* one wheel spins 0.2 rad/s faster than the rigid motion allows: 11 mm/s of slip */
        const int w = n % 4;
        qd[2 * w] += 0.2f;
        pcw_kin_slip_residual(&k, qd, e, slip);
        assert_true(slip[w] > 0.004f);
        double total = 0;
        for (int i = 0; i < 4; i++)
            total += slip[i];
        assert_true(total > 0.2 * p.r * 0.5);
    }
}

/* World position of wheel i's contact point for pose and phi. */
static void contact_world(const pcw_params_t *p, const pcw_vec3_t *pose, const float phi[4], int i, double out[2])
{
    float pc[2];
    pcw_kin_contact_point(p, (size_t)i, phi[i], pc);
    const double c = cos((double)pose->v[2]), s = sin((double)pose->v[2]);
    out[0] = (double)pose->v[0] + c * pc[0] - s * pc[1];
    out[1] = (double)pose->v[1] + s * pc[0] + c * pc[1];
}

/* Move the base by xdot * dt (exact arc), steer by J_I,phi xdot dt, and measure how the contact
 * points move in the world: along the wheel by r rho_dot dt, never sideways (no slip). */
static void test_kin_finite_difference_of_caster_geometry(void **state)
{
    (void)state;
    pcw_params_t p = default_params();
    rng_t r = rng_seed(13);
    const float dt = 1e-3f;
    double worst = 0;
    for (int n = 0; n < 500; n++) {
        float phi[4], qd[8];
        rng_phi(&r, phi);
        pcw_kin_t k;
        pcw_kin_update(&k, &p, phi);
        pcw_vec3_t x = rng_vec3(&r, 1, 1, 1.5);
        pcw_kin_joint_rates(&k, &x, qd, NULL);
        pcw_vec3_t pose0 = rng_vec3(&r, 0.05, 0.05, 3), pp = pose0, pm = pose0, xm = {{-x.v[0], -x.v[1], -x.v[2]}};
        pcw_kin_odom_step(&pp, &x, dt);
        pcw_kin_odom_step(&pm, &xm, dt);
        float fp[4], fm[4];
        for (int i = 0; i < 4; i++) {
            fp[i] = phi[i] + qd[2 * i + 1] * dt;
            fm[i] = phi[i] - qd[2 * i + 1] * dt;
        }
        for (int i = 0; i < 4; i++) {
            double cp[2], cm[2];
            contact_world(&p, &pp, fp, i, cp);
            contact_world(&p, &pm, fm, i, cm);
            const double vx = (cp[0] - cm[0]) / (2.0 * (double)dt), vy = (cp[1] - cm[1]) / (2.0 * (double)dt);
            const double hw = (double)pose0.v[2] + (double)k.psi[i];
            const double along = vx * cos(hw) + vy * sin(hw);
            const double side = -vx * sin(hw) + vy * cos(hw);
            const double scale = 1.0 + fabs((double)qd[2 * i + 1]) * p.b + fabs((double)qd[2 * i]) * p.r;
            /* float32 positions of ~0.3 m over 2 ms: ~3e-8 m / 2e-3 s = 1.5e-5 m/s per ulp, plus O(dt^2) */
            const double tol = 3e-4 * scale + 2e-3 * pow((double)qd[2 * i + 1], 2) * (double)dt;
            assert_near(along, (double)p.r * qd[2 * i], tol, 1, "contact moves r rho_dot along the wheel");
            assert_near(side, 0.0, tol, 1, "contact does not move sideways");
            worst = fmax(worst, fabs(side));
        }
    }
    print_message("kin FD: worst lateral contact velocity %.2e m/s (O(dt^2) truncation at phi_dot up to ~75 rad/s, float32 noise)\n", worst);
}

static void test_kin_odometry_exact_arc(void **state)
{
    (void)state;
    /* a full circle at constant twist returns to the start; a straight line is exact */
    pcw_vec3_t pose = {{1.0f, -2.0f, 0.3f}};
    const pcw_vec3_t x = {{0.5f, 0.2f, 0.8f}};
    const float dt = 0.002f;
    const int n = (int)lroundf(2.0f * (float)PI_D / (x.v[2] * dt));
    for (int i = 0; i < n; i++)
        assert_int_equal(pcw_kin_odom_step(&pose, &x, dt), PCW_OK);
    const double frac = (double)n * dt * x.v[2] / (2 * PI_D);
    assert_true(fabs(frac - 1.0) < 1e-3);
    assert_near(pose.v[0], 1.0, 5e-3, 1, "circle closes X");
    assert_near(pose.v[1], -2.0, 5e-3, 1, "circle closes Y");
    pcw_vec3_t line = {{0, 0, (float)(PI_D / 2)}};
    const pcw_vec3_t fwd = {{1.0f, 0.0f, 0.0f}};
    for (int i = 0; i < 1000; i++)
        pcw_kin_odom_step(&line, &fwd, 0.001f);
    assert_near(line.v[0], 0.0, 1e-4, 1, "heading 90 deg moves along Y, X");
    assert_near(line.v[1], 1.0, 1e-4, 1, "heading 90 deg moves along Y, Y");
    /* wrapping */
    assert_near(pcw_kin_wrap_angle(3.0f * (float)PI_D), PI_D, 1e-5, 1, "wrap 3 pi");
    assert_near(pcw_kin_wrap_angle(-3.5f), -3.5 + 2 * PI_D, 1e-5, 1, "wrap -3.5");
    assert_int_equal(pcw_kin_odom_step(&pose, &x, -1.0f), PCW_ERR_RANGE);
}

static void test_kin_rejects_invalid_inputs(void **state)
{
    (void)state;
    pcw_params_t p = default_params();
    pcw_kin_t k;
    float phi[4] = {0, 0, NAN, 0};
    assert_int_equal(pcw_kin_update(&k, &p, phi), PCW_ERR_NONFINITE);
    phi[2] = INFINITY;
    assert_int_equal(pcw_kin_update(&k, &p, phi), PCW_ERR_NONFINITE);
    phi[2] = 0;
    assert_int_equal(pcw_kin_update(NULL, &p, phi), PCW_ERR_ARG);
    assert_int_equal(pcw_kin_update(&k, &p, phi), PCW_OK);
    pcw_vec3_t bad = {{0, NAN, 0}};
    float qd[8];
    assert_int_equal(pcw_kin_joint_rates(&k, &bad, qd, NULL), PCW_ERR_NONFINITE);
    float q8[8] = {0, 0, 0, 0, 0, 0, INFINITY, 0};
    pcw_vec3_t x;
    assert_int_equal(pcw_kin_twist(&k, q8, &x), PCW_ERR_NONFINITE);
    assert_int_equal(pcw_kin_slip_residual(&k, q8, NULL, NULL), PCW_ERR_NONFINITE);
    pcw_mat3_t j;
    assert_int_equal(pcw_kin_wheel_jacobian(&p, 4, 0.0f, &j), PCW_ERR_ARG);
    pcw_vec3_t pose = {{0, 0, 0}};
    assert_int_equal(pcw_kin_odom_step(&pose, &x, NAN), PCW_ERR_NONFINITE);
}

/* pcw_kin_sincos against double-precision sin/cos and against sinf/cosf, over every float32 of
 * a dense sweep of [-70, 70] (both sides of the reduction's range) plus the quadrant edges. */
static void test_kin_sincos_matches_libm(void **state)
{
    (void)state;
    double worst_exact = 0.0, worst_libm = 0.0;
    const int n = 400000;
    for (int i = 0; i <= n + 16; i++) {
        float x;
        if (i <= n) {
            x = -70.0f + 140.0f * (float)i / (float)n;
        } else { /* k pi/4 and its neighbours, where the quadrant or the branch changes */
            const float e = 0.785398163f * (float)(i - n - 8); /* k pi/4 */
            x = (i % 2) ? nextafterf(e, 100.0f) : nextafterf(e, -100.0f);
        }
        float s, c;
        pcw_kin_sincos(x, &s, &c);
        worst_exact = fmax(worst_exact, fmax(fabs(s - sin((double)x)), fabs(c - cos((double)x))));
        worst_libm = fmax(worst_libm, fmax(fabs(s - sinf(x)), fabs(c - cosf(x))));
    }
    print_message("kin sincos: worst abs error %.2e vs double sin/cos, %.2e vs sinf/cosf\n",
                  worst_exact, worst_libm);
    /* 1 ulp of 1.0 in float32 (1.2e-7): measured 5.5e-8 / 6.0e-8 with glibc */
    assert_true(worst_exact <= 1.2e-7);
    assert_true(worst_libm <= 1.2e-7);
    float s, c;
    pcw_kin_sincos(NAN, &s, &c);
    assert_true(isnan(s) && isnan(c));
    pcw_kin_sincos(INFINITY, &s, &c);
    assert_true(isnan(s) && isnan(c));
    pcw_kin_sincos(1000.0f, &s, &c); /* outside the reduction's range: libm's values */
    assert_true(s == sinf(1000.0f) && c == cosf(1000.0f));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_kin_det_ji_is_br),
        cmocka_unit_test(test_kin_sincos_matches_libm),
        cmocka_unit_test(test_kin_jf_ji_identity_and_bji_a),
        cmocka_unit_test(test_kin_residual_zero_for_rigid_motion_nonzero_for_slip),
        cmocka_unit_test(test_kin_finite_difference_of_caster_geometry),
        cmocka_unit_test(test_kin_odometry_exact_arc),
        cmocka_unit_test(test_kin_rejects_invalid_inputs),
    };
    return cmocka_run_group_tests_name("kin", tests, NULL, NULL);
}
