/* test_nonslip.c - Eq. 12 bounds, friction circle, Eq. 14 bound, robot-level bound. */
#include "core_test_util.h"

static void test_nonslip_eq12_limits_and_check(void **state)
{
    (void)state;
    pcw_params_t p = default_params();
    float lim[8];
    assert_int_equal(pcw_nonslip_eq12_limits(&p, lim), PCW_OK);
    assert_near(lim[0], 10.25, 0.01, 1, "mu Q r");
    assert_near(lim[1], 3.73, 0.01, 1, "mu Q b");
    float g[8] = {10.0f, 3.0f, -10.2f, -3.7f, 0, 0, 0, 0};
    uint8_t v = 0xFF;
    assert_int_equal(pcw_nonslip_eq12_check(&p, g, 1.0f, &v), PCW_OK);
    assert_int_equal(v, 0);
    g[6] = 10.3f; /* one past */
    pcw_nonslip_eq12_check(&p, g, 1.0f, &v);
    assert_int_equal(v, 1u << 6);
    pcw_nonslip_eq12_check(&p, g, 0.8f, &v); /* with margin every big entry fails */
    assert_int_equal(v, (1u << 0) | (1u << 1) | (1u << 2) | (1u << 3) | (1u << 6));
    assert_int_equal(pcw_nonslip_eq12_check(&p, g, 0.0f, &v), PCW_ERR_RANGE);
    g[0] = NAN;
    assert_int_equal(pcw_nonslip_eq12_check(&p, g, 1.0f, &v), PCW_ERR_NONFINITE);
}

static void test_nonslip_friction_circle_stronger_than_eq12(void **state)
{
    (void)state;
    pcw_params_t p = default_params();
    /* both torques at 80% of their Eq. 12 bound pass Eq. 12 but not the circle (|.| = 1.13) */
    float lim[8], g[8], util[4];
    pcw_nonslip_eq12_limits(&p, lim);
    for (int j = 0; j < 8; j++)
        g[j] = 0.8f * lim[j] * ((j % 3) ? 1.0f : -1.0f);
    uint8_t v12, vc;
    pcw_nonslip_eq12_check(&p, g, 1.0f, &v12);
    assert_int_equal(pcw_nonslip_circle_check(&p, g, 1.0f, util, &vc), PCW_OK);
    assert_int_equal(v12, 0);
    assert_int_equal(vc, 0x0F);
    for (int i = 0; i < 4; i++)
        assert_near(util[i], sqrt(2.0) * 0.8, 1e-5, 1, "circle utilisation");
}

static void test_nonslip_eq14_and_accel(void **state)
{
    (void)state;
    pcw_params_t p = default_params();
    const float mres[2] = {1.025f, 1.146f};
    pcw_vec3_t b;
    assert_int_equal(pcw_nonslip_eq14_bound(&p, 0, 0.3f, mres, &b), PCW_OK);
    /* the bound maps back onto the limits: [J^T Lambda]_a b = lim + mres */
    pcw_mat3_t j, l;
    pcw_kin_wheel_jacobian(&p, 0, 0.3f, &j);
    pcw_dyn_lambda_i(&p, 0, 0.3f, &l);
    const float q = pcw_params_wheel_load(&p);
    const double rhs[2] = {p.mu * q * p.r + mres[0], p.mu * q * p.b + mres[1]};
    for (int a = 0; a < 2; a++) {
        double s = 0;
        for (int c = 0; c < 3; c++) {
            double x = 0;
            for (int kk = 0; kk < 3; kk++)
                x += (double)j.m[kk][a + 1] * l.m[kk][c];
            s += x * b.v[c];
        }
        assert_near(s, rhs[a], 1e-3, rhs[a], "Eq. 14 right inverse");
    }
    bool ok;
    const float a1[2] = {4.0f, 2.5f}, a2[2] = {5.0f, 3.5f};
    assert_int_equal(pcw_nonslip_accel_check(&p, a1, 1.0f, &ok), PCW_OK);
    assert_true(ok); /* 4.7 < 5.886 */
    pcw_nonslip_accel_check(&p, a2, 1.0f, &ok);
    assert_false(ok); /* 6.1 */
    pcw_nonslip_accel_check(&p, a1, 0.5f, &ok);
    assert_false(ok);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_nonslip_eq12_limits_and_check),
        cmocka_unit_test(test_nonslip_friction_circle_stronger_than_eq12),
        cmocka_unit_test(test_nonslip_eq14_and_accel),
    };
    return cmocka_run_group_tests_name("nonslip", tests, NULL, NULL);
}
