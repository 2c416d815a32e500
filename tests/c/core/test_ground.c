/* test_ground.c - Table I numbers, F_res by virtual work (power), Eq. 11 difference. */
#include "core_test_util.h"

static void test_ground_table_i_numbers(void **state)
{
    (void)state;
    pcw_params_t p = default_params();
    pcw_ground_coeffs_t c;
    assert_int_equal(pcw_ground_coeffs(&p, &c), PCW_OK);
    assert_near(c.q, 310.49, 0.01, 1, "Q");
    assert_near(c.f_r, 18.63, 0.01, 1, "F_R");
    assert_near(c.m_r, 1.025, 0.001, 1, "M_R");
    assert_near(c.p * 1000, 9.226, 0.001, 1, "p (mm)");
    assert_near(c.m_t, 1.146, 0.001, 1, "M_T");
    float pr;
    /* square patch: mean distance of a unit square's points from its centre = 0.3826 */
    assert_int_equal(pcw_ground_patch_radius(1.0f, 1.0f, &pr), PCW_OK);
    assert_near(pr, 0.382598, 1e-5, 1, "square patch");
    assert_int_equal(pcw_ground_patch_radius(0.0f, 1.0f, &pr), PCW_ERR_RANGE);
    assert_int_equal(pcw_ground_patch_radius(NAN, 1.0f, &pr), PCW_ERR_NONFINITE);
    assert_true(pcw_ground_smooth_sign(-2.0f, 0.0f) == -1.0f && pcw_ground_smooth_sign(0.0f, 0.0f) == 0.0f);
    assert_near(pcw_ground_smooth_sign(0.5f, 0.5f), tanh(1.0), 1e-6, 1, "smooth sign");
}

/* The smooth sign's tanh against double-precision tanh over a dense sweep of [-12, 12] and the
 * edges of its three ranges (0.55, 9). */
static void test_ground_smooth_sign_matches_tanh(void **state)
{
    (void)state;
    double worst = 0.0, worst_ulp = 0.0;
    const int n = 600000;
    const float edges[] = {0.55f, 9.0f, -0.55f, -9.0f};
    for (int i = 0; i <= n + 4 * 64; i++) {
        float x;
        if (i <= n) {
            x = -12.0f + 24.0f * (float)i / (float)n;
        } else { /* 32 floats either side of each edge */
            const int j = i - n - 1;
            x = edges[j / 64];
            for (int s = 0; s < j % 64 - 32; s++)
                x = nextafterf(x, 100.0f);
            for (int s = 0; s > j % 64 - 32; s--)
                x = nextafterf(x, -100.0f);
        }
        const double t = tanh((double)x);
        const double err = fabs((double)pcw_ground_smooth_sign(x, 1.0f) - t);
        worst = fmax(worst, err);
        const float ft = (float)fabs(t);
        if (ft > 0.0f)
            worst_ulp = fmax(worst_ulp, err / ((double)nextafterf(ft, INFINITY) - (double)ft));
    }
    print_message("smooth sign: worst abs error %.2e vs double tanh (%.2f ulp)\n", worst, worst_ulp);
    /* 1 ulp of 1.0 in float32 (1.2e-7), as pcw_kin_sincos: measured 9.3e-8 here, 1.00e-7 (1.7 ulp)
     * over 4 M points in scripts/fit_core_kernels.py */
    assert_true(worst <= 1.2e-7);
    assert_true(isnan(pcw_ground_smooth_sign(NAN, 1.0f)));
    assert_true(pcw_ground_smooth_sign(INFINITY, 1.0f) == 1.0f);
    assert_true(pcw_ground_smooth_sign(-INFINITY, 1.0f) == -1.0f);
    assert_true(pcw_ground_smooth_sign(0.0f, 1.0f) == 0.0f);
    assert_true(pcw_ground_smooth_sign(1e-30f, 1.0f) == 1e-30f); /* tanh x = x to float precision */
}

/* F_res . xdot equals the power of the joint resistances: -sum M_R sgn(rho_dot) rho_dot
 * - sum M_T sgn(sigma_dot) sigma_dot (virtual work), with any epsilons. */
static void test_ground_fres_power_balance(void **state)
{
    (void)state;
    pcw_params_t p = default_params();
    p.payload_mass = 120.0f;
    pcw_ground_coeffs_t c;
    pcw_ground_coeffs(&p, &c);
    rng_t r = rng_seed(30);
    for (int n = 0; n < N_RANDOM; n++) {
        float phi[4], qd[8], sd[4];
        rng_phi(&r, phi);
        pcw_kin_t k;
        pcw_kin_update(&k, &p, phi);
        pcw_vec3_t x = rng_vec3(&r, 1, 1, 1.5);
        pcw_kin_joint_rates(&k, &x, qd, sd);
        const float eps = (n % 2) ? 0.0f : 0.3f;
        pcw_vec3_t f, f11, fc;
        assert_int_equal(pcw_ground_fres_eps(&p, &k, qd, sd, eps, eps, &f), PCW_OK);
        double power = 0, dissip = 0;
        for (int j = 0; j < 3; j++)
            power += (double)f.v[j] * x.v[j];
        float tau[8];
        assert_int_equal(pcw_ground_joint_resistance(&p, qd, sd, eps, eps, tau), PCW_OK);
        for (int i = 0; i < 4; i++) {
            dissip += (double)tau[2 * i] * qd[2 * i] + (double)tau[2 * i + 1] * sd[i];
            assert_near(tau[2 * i], -c.m_r * pcw_ground_smooth_sign(qd[2 * i], eps), 1e-6, 1, "roll resistance");
        }
        assert_near(power, dissip, 1e-4, fabs(dissip) + 1, "F_res . xdot = joint resistance power");
        assert_true(power <= 1e-4); /* resistances never feed energy in */
        /* Eq. 11 form: same rolling part, turning as a pure moment -> differs by the lateral
         * forces M_T sgn(sigma_dot) J_I,phi^T */
        pcw_ground_fres_eq11(&p, &k, qd, sd, eps, eps, &f11);
        pcw_vec3_t diff = {{0, 0, 0}};
        for (int i = 0; i < 4; i++)
            for (int j = 0; j < 3; j++)
                diff.v[j] += c.m_t * pcw_ground_smooth_sign(sd[i], eps) * k.J_I.m[2 * i + 1][j];
        for (int j = 0; j < 3; j++)
            assert_near(f.v[j] - f11.v[j], diff.v[j], 1e-4, 60, "F_res - Eq.11 = turning lateral part");
        pcw_ground_compensation(&p, &k, qd, sd, &fc);
        /* compensation uses the parameters' epsilons */
        pcw_vec3_t fp;
        pcw_ground_fres(&p, &k, qd, sd, &fp);
        for (int j = 0; j < 3; j++)
            assert_true(fc.v[j] == -fp.v[j]);
    }
}

/* A pure spin of one swivelling wheel: the lateral force M_T / b = 57 N at the contact that
 * Eq. 11 loses (MATH.md §4). */
static void test_ground_eq11_loses_lateral_force(void **state)
{
    (void)state;
    pcw_params_t p = default_params();
    const float phi[4] = {0.4f, -0.8f, 1.3f, 2.0f};
    pcw_kin_t k;
    pcw_kin_update(&k, &p, phi);
    pcw_vec3_t x = {{0.4f, 0.1f, 0.0f}};
    float qd[8], sd[4];
    pcw_kin_joint_rates(&k, &x, qd, sd);
    pcw_vec3_t f, f11;
    pcw_ground_fres_eps(&p, &k, qd, sd, 0, 0, &f);
    pcw_ground_fres_eq11(&p, &k, qd, sd, 0, 0, &f11);
    const double dxy = hypot((double)f.v[0] - f11.v[0], (double)f.v[1] - f11.v[1]);
    print_message("F_res vs Eq. 11 form: |difference in force| = %.1f N\n", dxy);
    assert_true(dxy > 20.0);
    /* at rest with the exact sign: no resistance */
    const float z8[8] = {0}, z4[4] = {0};
    pcw_ground_fres_eps(&p, &k, z8, z4, 0, 0, &f);
    assert_true(f.v[0] == 0 && f.v[1] == 0 && f.v[2] == 0);
}

static void test_ground_rejects_invalid(void **state)
{
    (void)state;
    pcw_params_t p = default_params();
    const float phi[4] = {0, 0, 0, 0};
    pcw_kin_t k;
    pcw_kin_update(&k, &p, phi);
    float qd[8] = {0}, sd[4] = {0};
    pcw_vec3_t f;
    qd[3] = NAN;
    assert_int_equal(pcw_ground_fres(&p, &k, qd, sd, &f), PCW_ERR_NONFINITE);
    qd[3] = 0;
    assert_int_equal(pcw_ground_fres_eps(&p, &k, qd, sd, -1.0f, 0.1f, &f), PCW_ERR_RANGE);
    assert_int_equal(pcw_ground_fres(&p, NULL, qd, sd, &f), PCW_ERR_ARG);
    assert_int_equal(pcw_ground_compensation(&p, &k, qd, sd, NULL), PCW_ERR_ARG);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_ground_table_i_numbers),
        cmocka_unit_test(test_ground_smooth_sign_matches_tanh),
        cmocka_unit_test(test_ground_fres_power_balance),
        cmocka_unit_test(test_ground_eq11_loses_lateral_force),
        cmocka_unit_test(test_ground_rejects_invalid),
    };
    return cmocka_run_group_tests_name("ground", tests, NULL, NULL);
}
