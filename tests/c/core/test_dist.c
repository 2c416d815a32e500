/* test_dist.c - wrench identity of every scheme, null spaces (and the Eq. 28 leak), the
 * torque-limit redistribution, the Eq. 28 singularity guard. */
#include "core_test_util.h"

static const pcw_dist_scheme_t k_schemes[3] = {PCW_DIST_SCHEME_MTN, PCW_DIST_SCHEME_MIFDC, PCW_DIST_SCHEME_MIFDC_EQ28};

static void setup_config(const pcw_params_t *p, pcw_dist_scheme_t s, bool limits, pcw_dist_config_t *cfg)
{
    cfg->scheme = s;
    cfg->limits = limits;
    pcw_params_torque_limits(p, cfg->t_lim);
    cfg->reg_fraction = p->reg_fraction;
    cfg->eq28_tol = p->eq28_tol;
}

static void test_dist_wrench_identity_without_limits(void **state)
{
    (void)state;
    pcw_params_t p = default_params();
    rng_t r = rng_seed(40);
    for (int n = 0; n < N_RANDOM; n++) {
        float phi[4];
        rng_phi(&r, phi);
        pcw_kin_t k;
        pcw_blk8_t ma;
        pcw_kin_update(&k, &p, phi);
        pcw_dyn_actuated_mass(&p, phi, &ma);
        pcw_vec3_t f = rng_vec3(&r, 300, 300, 30);
        for (int s = 0; s < 3; s++) {
            pcw_dist_config_t cfg;
            setup_config(&p, k_schemes[s], false, &cfg);
            pcw_dist_out_t o;
            assert_int_equal(pcw_dist_solve(&k, &ma, &cfg, &f, &o), PCW_OK);
            for (int j = 0; j < 3; j++)
                assert_near(o.achieved.v[j], f.v[j], 1e-4, max_abs3(&f), "J_I^T gamma = F");
            assert_true(o.delivered == 1.0f && o.limited == 0 && o.flags == 0);
        }
    }
}

static double null_force(const pcw_kin_t *k, const pcw_mat8_t *n, const pcw_vec8_t *go)
{
    pcw_vec8_t g;
    pcw_vec3_t f;
    pcw_mat8_mulv(n, go, &g);
    pcw_mat8x3_tmulv(&k->J_I, &g, &f);
    return sqrt((double)f.v[0] * f.v[0] + (double)f.v[1] * f.v[1] + (double)f.v[2] * f.v[2]);
}

static int cmp_double(const void *a, const void *b)
{
    const double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* MTN and consistent MIFDC: null-space torques give no operational force. Eq. 28 as printed:
 * they do; the leak is measured and must be clearly nonzero (MATH.md §6: median ~38 N per N m). */
static void test_dist_null_spaces_and_eq28_leak(void **state)
{
    (void)state;
    pcw_params_t p = default_params();
    rng_t r = rng_seed(41);
    enum { N = 1000 };
    static double leak[N];
    int m = 0;
    double worst_consistent = 0;
    for (int n = 0; n < N; n++) {
        float phi[4];
        rng_phi(&r, phi);
        pcw_kin_t k;
        pcw_blk8_t ma;
        pcw_kin_update(&k, &p, phi);
        pcw_dyn_actuated_mass(&p, phi, &ma);
        pcw_vec8_t go;
        double norm = 0;
        for (int j = 0; j < 8; j++) {
            go.v[j] = (float)rng_uniform(&r, -1, 1);
            norm += (double)go.v[j] * go.v[j];
        }
        for (int j = 0; j < 8; j++)
            go.v[j] = (float)(go.v[j] / sqrt(norm)); /* 1 N m */
        for (int s = 0; s < 2; s++) {
            pcw_mat8_t nn;
            assert_int_equal(pcw_dist_projector(&k, k_schemes[s], NULL, p.eq28_tol, &nn), PCW_OK);
            const double fo = null_force(&k, &nn, &go);
            worst_consistent = fmax(worst_consistent, fo);
            assert_true(fo < 2e-3);
            /* a projector: N N = N */
            pcw_vec8_t a, b;
            pcw_mat8_mulv(&nn, &go, &a);
            pcw_mat8_mulv(&nn, &a, &b);
            for (int j = 0; j < 8; j++)
                assert_near(b.v[j], a.v[j], 1e-4, 1, "N idempotent");
        }
        pcw_mat8_t n28;
        const pcw_status_t st = pcw_dist_projector(&k, PCW_DIST_SCHEME_MIFDC_EQ28, &ma, p.eq28_tol, &n28);
        if (st == PCW_OK)
            leak[m++] = null_force(&k, &n28, &go);
        else
            assert_int_equal(st, PCW_ERR_SINGULAR);
    }
    qsort(leak, (size_t)m, sizeof(double), cmp_double);
    print_message("null-space force per 1 N m: MTN/MIFDC worst %.2e N; Eq. 28 as printed median %.1f N, "
                  "10%% %.1f N, 90%% %.1f N (%d of %d configurations with a projector)\n",
                  worst_consistent, leak[m / 2], leak[m / 10], leak[9 * m / 10], m, N);
    assert_true(leak[m / 2] > 5.0); /* the leak is real, not rounding */
    assert_true(m > N * 9 / 10);
}

/* Over many random wrenches up to far beyond what the wheels can deliver: no joint ever exceeds
 * T_lim, anything infeasible is scaled and flagged, and the consistent schemes deliver the exact
 * wrench whenever they do not scale. */
static void test_dist_limits_never_exceeded(void **state)
{
    (void)state;
    pcw_params_t p = default_params();
    rng_t r = rng_seed(42);
    int counts[3][3] = {{0}}; /* scheme x {within, redistributed, scaled} */
    for (int n = 0; n < 4000; n++) {
        float phi[4];
        rng_phi(&r, phi);
        pcw_kin_t k;
        pcw_blk8_t ma;
        pcw_kin_update(&k, &p, phi);
        pcw_dyn_actuated_mass(&p, phi, &ma);
        const double mag = (n % 4 == 0) ? 3000.0 : (n % 4 == 1 ? 600.0 : 250.0);
        pcw_vec3_t f = rng_vec3(&r, mag, mag, mag / 10);
        for (int s = 0; s < 3; s++) {
            pcw_dist_config_t cfg;
            setup_config(&p, k_schemes[s], true, &cfg);
            pcw_dist_out_t o;
            const pcw_status_t st = pcw_dist_solve(&k, &ma, &cfg, &f, &o);
            if (st == PCW_ERR_SINGULAR) {
                assert_int_equal(k_schemes[s], PCW_DIST_SCHEME_MIFDC_EQ28);
                assert_true(o.flags & PCW_DIST_FLAG_EQ28_SINGULAR);
                continue;
            }
            assert_int_equal(st, PCW_OK);
            for (int j = 0; j < 8; j++)
                assert_true(fabsf(o.gamma[j]) <= cfg.t_lim[j]);
            if (o.flags & PCW_DIST_FLAG_SCALED) {
                assert_true(o.flags & PCW_DIST_FLAG_INFEASIBLE);
                assert_true(o.delivered > 0.0f && o.delivered < 1.0f);
                assert_int_equal(o.limited, 0xFF);
                counts[s][2]++;
            } else {
                assert_true(o.delivered == 1.0f);
                if (o.limited) {
                    counts[s][1]++;
                    for (int j = 0; j < 8; j++)
                        if (o.limited & (1u << j))
                            assert_near(fabsf(o.gamma[j]), p.reg_fraction * cfg.t_lim[j], 1e-3, 1, "regulated joint at p T_lim");
                } else {
                    counts[s][0]++;
                }
                if (k_schemes[s] != PCW_DIST_SCHEME_MIFDC_EQ28)
                    for (int j = 0; j < 3; j++)
                        assert_near(o.achieved.v[j], f.v[j], 2e-4, max_abs3(&f), "unscaled: exact wrench");
            }
        }
    }
    for (int s = 0; s < 3; s++) {
        print_message("%-10s within %4d  redistributed %4d  scaled %4d\n", pcw_dist_scheme_name(k_schemes[s]),
                      counts[s][0], counts[s][1], counts[s][2]);
        assert_true(counts[s][1] > 0 && counts[s][2] > 0 && counts[s][0] > 0); /* every branch hit */
    }
}

static void test_dist_huge_wrench_scaled_and_small_untouched(void **state)
{
    (void)state;
    pcw_params_t p = default_params();
    const float phi[4] = {0.2f, 1.0f, -2.0f, 0.5f};
    pcw_kin_t k;
    pcw_kin_update(&k, &p, phi);
    pcw_dist_config_t cfg;
    setup_config(&p, PCW_DIST_SCHEME_MIFDC, true, &cfg);
    pcw_vec3_t f = {{5000.0f, -3000.0f, 400.0f}};
    pcw_dist_out_t o;
    assert_int_equal(pcw_dist_solve(&k, NULL, &cfg, &f, &o), PCW_OK);
    assert_true(o.flags & PCW_DIST_FLAG_SCALED);
    assert_true(o.delivered < 0.5f);
    pcw_vec3_t small = {{20.0f, -10.0f, 1.0f}};
    assert_int_equal(pcw_dist_solve(&k, NULL, &cfg, &small, &o), PCW_OK);
    assert_int_equal(o.limited, 0);
    assert_int_equal(o.passes, 0);
    pcw_vec8_t gp;
    pcw_dist_particular(&k, PCW_DIST_SCHEME_MIFDC, &small, &gp);
    assert_memory_equal(o.gamma, gp.v, sizeof(gp.v)); /* step 1: G = Gp exactly */
}

static float eq28_det(const pcw_params_t *p, const float phi[4])
{
    pcw_kin_t k;
    pcw_blk8_t ma;
    pcw_mat8x3_t maji;
    pcw_mat3_t c;
    pcw_kin_update(&k, p, phi);
    pcw_dyn_actuated_mass(p, phi, &ma);
    pcw_blk8_mul8x3(&ma, &k.J_I, &maji);
    pcw_mat3x8_mul8x3(&k.J_F, &maji, &c);
    return pcw_mat3_det(&c);
}

/* Find a configuration where det(J_F M_a J_I) changes sign, bisect onto the singular point:
 * the projector reports PCW_ERR_SINGULAR, the solve flags it, the controller falls back. */
static void test_dist_eq28_singular_guard(void **state)
{
    (void)state;
    pcw_params_t p = default_params();
    rng_t r = rng_seed(43);
    float a[4], b[4], m[4];
    bool found = false;
    for (int n = 0; n < 20000 && !found; n++) {
        rng_phi(&r, a);
        for (int i = 0; i < 4; i++)
            b[i] = a[i] + (float)rng_uniform(&r, -0.3, 0.3);
        found = (eq28_det(&p, a) > 0) != (eq28_det(&p, b) > 0);
    }
    assert_true(found);
    for (int it = 0; it < 60; it++) {
        for (int i = 0; i < 4; i++)
            m[i] = 0.5f * (a[i] + b[i]);
        if ((eq28_det(&p, m) > 0) == (eq28_det(&p, a) > 0))
            memcpy(a, m, sizeof(a));
        else
            memcpy(b, m, sizeof(b));
    }
    pcw_kin_t k;
    pcw_blk8_t ma;
    pcw_kin_update(&k, &p, m);
    pcw_dyn_actuated_mass(&p, m, &ma);
    pcw_mat8_t nn;
    assert_int_equal(pcw_dist_projector(&k, PCW_DIST_SCHEME_MIFDC_EQ28, &ma, p.eq28_tol, &nn), PCW_ERR_SINGULAR);
    pcw_dist_config_t cfg;
    setup_config(&p, PCW_DIST_SCHEME_MIFDC_EQ28, true, &cfg);
    pcw_vec3_t f = {{100, 50, 5}};
    pcw_dist_out_t o;
    assert_int_equal(pcw_dist_solve(&k, &ma, &cfg, &f, &o), PCW_ERR_SINGULAR);
    assert_int_equal(o.flags, PCW_DIST_FLAG_EQ28_SINGULAR);
    /* the controller falls back to the consistent projector for that step */
    pcw_ctrl_state_t s;
    pcw_ctrl_init(&s);
    pcw_ctrl_joints_t js;
    memset(&js, 0, sizeof(js));
    for (int i = 0; i < 4; i++)
        js.q[2 * i + 1] = m[i];
    pcw_ctrl_ref_t ref;
    memset(&ref, 0, sizeof(ref));
    ref.xdd.v[0] = 2.0f;
    const pcw_ctrl_mode_t mode = {PCW_DIST_SCHEME_MIFDC_EQ28, true, true};
    pcw_ctrl_out_t out;
    assert_int_equal(pcw_ctrl_step(&s, &p, &js, &ref, &mode, 0.002f, &out), PCW_OK);
    assert_true(out.flags & PCW_CTRL_FLAG_EQ28_SINGULAR);
    float tl[8];
    pcw_params_torque_limits(&p, tl);
    for (int j = 0; j < 8; j++)
        assert_true(fabsf(out.gamma[j]) <= tl[j]);
    print_message("Eq. 28 singular configuration found: phi = [%.4f %.4f %.4f %.4f]\n", m[0], m[1], m[2], m[3]);
}

static void test_dist_rejects_invalid(void **state)
{
    (void)state;
    pcw_params_t p = default_params();
    const float phi[4] = {0, 0, 0, 0};
    pcw_kin_t k;
    pcw_kin_update(&k, &p, phi);
    pcw_dist_config_t cfg;
    setup_config(&p, PCW_DIST_SCHEME_MTN, true, &cfg);
    pcw_dist_out_t o;
    pcw_vec3_t f = {{NAN, 0, 0}};
    assert_int_equal(pcw_dist_solve(&k, NULL, &cfg, &f, &o), PCW_ERR_NONFINITE);
    f.v[0] = 1e4f;
    cfg.reg_fraction = 1.0f;
    assert_int_equal(pcw_dist_solve(&k, NULL, &cfg, &f, &o), PCW_ERR_RANGE);
    cfg.reg_fraction = 0.9f;
    cfg.t_lim[3] = 0.0f;
    assert_int_equal(pcw_dist_solve(&k, NULL, &cfg, &f, &o), PCW_ERR_RANGE);
    cfg.t_lim[3] = 1.0f;
    cfg.scheme = (pcw_dist_scheme_t)7;
    assert_int_equal(pcw_dist_solve(&k, NULL, &cfg, &f, &o), PCW_ERR_ARG);
    cfg.scheme = PCW_DIST_SCHEME_MIFDC_EQ28; /* needs M_a with limits */
    assert_int_equal(pcw_dist_solve(&k, NULL, &cfg, &f, &o), PCW_ERR_ARG);
    assert_null(pcw_dist_scheme_name((pcw_dist_scheme_t)7));
    assert_string_equal(pcw_dist_scheme_name(PCW_DIST_SCHEME_MIFDC_EQ28), "mifdc-eq28");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_dist_wrench_identity_without_limits),
        cmocka_unit_test(test_dist_null_spaces_and_eq28_leak),
        cmocka_unit_test(test_dist_limits_never_exceeded),
        cmocka_unit_test(test_dist_huge_wrench_scaled_and_small_untouched),
        cmocka_unit_test(test_dist_eq28_singular_guard),
        cmocka_unit_test(test_dist_rejects_invalid),
    };
    return cmocka_run_group_tests_name("dist", tests, NULL, NULL);
}
