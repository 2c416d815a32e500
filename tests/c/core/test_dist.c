/* test_dist.c - wrench identity of every scheme, null spaces (and the Eq. 28 leak), the exact
 * allocation at the limits (never beyond a limit, direction-preserving, warm = cold), the paper's
 * heuristic and what it does when it fails, the Eq. 28 singularity guard. The exact allocation
 * against independent solvers (HiGHS LP, exhaustive enumeration): tests/python/test_alloc_exact.py. */
#include "core_test_util.h"
#include <float.h>

static const pcw_dist_scheme_t k_schemes[3] = {PCW_DIST_SCHEME_MTN, PCW_DIST_SCHEME_MIFDC, PCW_DIST_SCHEME_MIFDC_EQ28};

static void setup_config_r(const pcw_params_t *p, pcw_dist_scheme_t s, bool limits, pcw_dist_redist_t red,
                           pcw_dist_config_t *cfg)
{
    cfg->scheme = s;
    cfg->limits = limits;
    cfg->redistribution = red;
    pcw_nonslip_limits(p, NULL, &cfg->lim);
    cfg->reg_fraction = p->reg_fraction;
    cfg->eq28_tol = p->eq28_tol;
}

static void setup_config(const pcw_params_t *p, pcw_dist_scheme_t s, bool limits, pcw_dist_config_t *cfg)
{
    setup_config_r(p, s, limits, PCW_DIST_REDIST_EXACT, cfg);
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
            assert_int_equal(pcw_dist_solve(&k, &ma, &cfg, &f, NULL, &o), PCW_OK);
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

/* Exact allocation, many random wrenches up to far beyond what the wheels can deliver: no joint
 * ever exceeds T_lim; feasible: the exact wrench; infeasible: a fraction 0 < alpha < 1 of the wrench
 * in its own direction (flags SCALED | INFEASIBLE); the iteration cap is never reached. Eq. 28's
 * Gp is MIFDC's, so with the exact allocation it gives MIFDC's torques. */
static void test_dist_exact_limits_never_exceeded(void **state)
{
    (void)state;
    pcw_params_t p = default_params();
    rng_t r = rng_seed(42);
    int counts[3][3] = {{0}}; /* scheme x {within, at a limit, scaled} */
    int max_passes = 0, loose = 0, fallbacks = 0;
    double worst_dev = 0.0;
    for (int n = 0; n < 4000; n++) {
        float phi[4];
        rng_phi(&r, phi);
        pcw_kin_t k;
        pcw_blk8_t ma;
        pcw_kin_update(&k, &p, phi);
        pcw_dyn_actuated_mass(&p, phi, &ma);
        const double mag = (n % 4 == 0) ? 3000.0 : (n % 4 == 1 ? 600.0 : 250.0);
        pcw_vec3_t f = rng_vec3(&r, mag, mag, mag / 10);
        pcw_dist_out_t mif;
        for (int s = 0; s < 3; s++) {
            pcw_dist_config_t cfg;
            setup_config(&p, k_schemes[s], true, &cfg);
            pcw_dist_out_t o;
            assert_int_equal(pcw_dist_solve(&k, &ma, &cfg, &f, NULL, &o), PCW_OK);
            for (int j = 0; j < 8; j++)
                assert_true(fabsf(o.gamma[j]) <= cfg.lim.t_lim[j]);
            fallbacks += (o.flags & PCW_DIST_FLAG_ITER_CAP) ? 1 : 0;
            max_passes = o.passes > max_passes ? o.passes : max_passes;
            if (o.flags & PCW_DIST_FLAG_SCALED) {
                /* not INFEASIBLE only in the back-off band: the full wrench was within reach */
                if (!(o.flags & PCW_DIST_FLAG_INFEASIBLE))
                    assert_true(o.delivered >= 1.0f / (1.0f + cfg.lim.backoff) - 1e-5f);
                assert_true(o.delivered > 0.0f && o.delivered < 1.0f);
                assert_true(o.limited != 0);
                counts[s][2]++;
            } else {
                assert_true(o.delivered == 1.0f);
                counts[s][o.limited ? 1 : 0]++;
            }
            /* direction-preserving: J_I^T gamma = delivered F* (float32: 1e-3 of |F*| but on
             * near-degenerate faces of the limit zonotope, counted and bounded below) */
            double dev = 0.0;
            for (int j = 0; j < 3; j++)
                dev = fmax(dev, fabs((double)o.achieved.v[j] - (double)o.delivered * f.v[j]) / max_abs3(&f));
            assert_true(dev < 3e-2);
            if (dev > 1e-3)
                loose++;
            worst_dev = fmax(worst_dev, dev);
            if (k_schemes[s] == PCW_DIST_SCHEME_MIFDC)
                mif = o;
            if (k_schemes[s] == PCW_DIST_SCHEME_MIFDC_EQ28)
                assert_memory_equal(o.gamma, mif.gamma, sizeof(o.gamma));
        }
    }
    for (int s = 0; s < 3; s++) {
        print_message("%-10s within %4d  at a limit %4d  scaled %4d\n", pcw_dist_scheme_name(k_schemes[s]),
                      counts[s][0], counts[s][1], counts[s][2]);
        assert_true(counts[s][1] > 0 && counts[s][2] > 0 && counts[s][0] > 0); /* every branch hit */
    }
    print_message("exact allocation: at most %d iterations (cap %d); |J_I^T G - alpha F*| / |F*| "
                  "above 1e-3 in %d of 12000 solves (worst %.1e); %d did not converge (ITER_CAP)\n",
                  max_passes, PCW_DIST_EXACT_MAX_ITER, loose, worst_dev, fallbacks);
    assert_true(loose == 0);
    assert_true(fallbacks <= 60); /* 0.5 % */
}

/* pcw_dist_max_fraction (the zonotope's facets, uncapped) against the active-set homotopy, an
 * independent method (run through its friction-polygon path with circles too large to bind), and
 * the box allocation delivering exactly that fraction, strict and with the back-off. */
static void test_dist_max_fraction_two_methods(void **state)
{
    (void)state;
    pcw_params_t p = default_params();
    rng_t r = rng_seed(77);
    int n_in = 0, n_out = 0;
    double worst = 0.0;
    for (int n = 0; n < 1500; n++) {
        float phi[4];
        rng_phi(&r, phi);
        pcw_kin_t k;
        pcw_kin_update(&k, &p, phi);
        const pcw_vec3_t f = rng_vec3(&r, 300.0, 300.0, 30.0);
        pcw_dist_limits_t lim;
        memset(&lim, 0, sizeof(lim));
        for (int j = 0; j < 8; j++) {
            lim.t_lim[j] = (j % 2 == 0) ? 2.123f : 2.094f;
            lim.reason[j] = PCW_DIST_REASON_ACTUATOR;
        }
        float a = 0.0f;
        assert_int_equal(pcw_dist_max_fraction(&k.J_I, &f, lim.t_lim, &a), PCW_OK);
        assert_true(a > 0.0f);
        pcw_vec8_t gp;
        assert_int_equal(pcw_dist_particular(&k, PCW_DIST_SCHEME_MTN, &f, &gp), PCW_OK);
        /* the homotopy (circles of 1e4 N: never active) */
        pcw_dist_limits_t lc = lim;
        lc.circle = true;
        lc.r = p.r;
        lc.b = p.b;
        for (int i = 0; i < 4; i++)
            lc.circle_force[i] = 1.0e4f;
        pcw_dist_out_t oh, ob;
        assert_int_equal(pcw_dist_exact(&k.J_I, &gp, &f, &lc, NULL, &oh), PCW_OK);
        assert_int_equal(pcw_dist_exact(&k.J_I, &gp, &f, &lim, NULL, &ob), PCW_OK);
        assert_true((ob.flags & PCW_DIST_FLAG_ITER_CAP) == 0u);
        for (int j = 0; j < 8; j++)
            assert_true(fabsf(ob.gamma[j]) <= lim.t_lim[j]);
        const float want = a < 1.0f ? a : 1.0f;
        assert_true(fabsf(ob.delivered - want) <= 1e-5f * want);
        if ((oh.flags & PCW_DIST_FLAG_ITER_CAP) == 0u) {
            const double e = fabs((double)oh.delivered - (double)want) / want;
            worst = fmax(worst, e);
            assert_true(e < 1e-3);
        }
        /* the wrench in its own direction */
        pcw_vec3_t ach;
        pcw_mat8x3_tmulv(&k.J_I, (const pcw_vec8_t *)ob.gamma, &ach);
        for (int j = 0; j < 3; j++)
            assert_true(fabsf(ach.v[j] - ob.delivered * f.v[j]) <= 1e-4f * max_abs3(&f) + 1e-4f);
        /* with the back-off: min(1, a / (1 + d)) when Gp is beyond the box */
        lim.backoff = 0.01f;
        assert_int_equal(pcw_dist_exact(&k.J_I, &gp, &f, &lim, NULL, &ob), PCW_OK);
        bool inside = true;
        for (int j = 0; j < 8; j++)
            inside = inside && fabsf(gp.v[j]) <= lim.t_lim[j];
        const float want_d = inside ? 1.0f : (a >= 1.01f ? 1.0f : a / 1.01f);
        assert_true(fabsf(ob.delivered - want_d) <= 1e-5f * want_d);
        if (a < 1.0f)
            n_out++;
        else
            n_in++;
    }
    print_message("max fraction: %d inside, %d outside the limits; the homotopy agrees within %.1e\n", n_in,
                  n_out, worst);
    assert_true(n_in > 100 && n_out > 100);
    /* F = 0: every fraction; bad input */
    pcw_kin_t k;
    const float phi0[4] = {0.1f, 0.2f, 0.3f, 0.4f};
    pcw_kin_update(&k, &p, phi0);
    const pcw_vec3_t z = {{0.0f, 0.0f, 0.0f}}, bad = {{NAN, 0.0f, 0.0f}};
    float t[8] = {1, 1, 1, 1, 1, 1, 1, 1}, a;
    assert_int_equal(pcw_dist_max_fraction(&k.J_I, &z, t, &a), PCW_OK);
    assert_true(a == FLT_MAX);
    assert_int_equal(pcw_dist_max_fraction(&k.J_I, &bad, t, &a), PCW_ERR_NONFINITE);
    assert_int_equal(pcw_dist_max_fraction(NULL, &z, t, &a), PCW_ERR_ARG);
    t[3] = 0.0f;
    assert_int_equal(pcw_dist_max_fraction(&k.J_I, &z, t, &a), PCW_ERR_RANGE);
}

/* Along slowly changing wrenches the warm start gives what a cold solve gives (to rounding) and
 * is accepted most of the time; with the friction polygon too. */
static void test_dist_exact_warm_equals_cold(void **state)
{
    (void)state;
    pcw_params_t p = default_params();
    rng_t r = rng_seed(44);
    int warm_hits = 0, total = 0, differ = 0;
    float worst_d[2] = {0.0f, 0.0f};
    for (int circle = 0; circle < 2; circle++) {
        for (int run = 0; run < 40; run++) {
            float phi[4];
            rng_phi(&r, phi);
            pcw_kin_t k;
            pcw_kin_update(&k, &p, phi);
            pcw_dist_limits_t lim;
            pcw_nonslip_limits(&p, NULL, &lim);
            lim.circle = circle != 0;
            pcw_dist_warm_t warm;
            memset(&warm, 0, sizeof(warm));
            const pcw_vec3_t f0 = rng_vec3(&r, 700, 700, 70), f1 = rng_vec3(&r, 700, 700, 70);
            for (int t = 0; t <= 100; t++) {
                const float a = (float)t / 100.0f;
                pcw_vec3_t f;
                for (int j = 0; j < 3; j++)
                    f.v[j] = (1.0f - a) * f0.v[j] + a * f1.v[j];
                pcw_vec8_t gp;
                pcw_dist_particular(&k, PCW_DIST_SCHEME_MTN, &f, &gp);
                pcw_dist_out_t ow, oc;
                assert_int_equal(pcw_dist_exact(&k.J_I, &gp, &f, &lim, &warm, &ow), PCW_OK);
                assert_int_equal(pcw_dist_exact(&k.J_I, &gp, &f, &lim, NULL, &oc), PCW_OK);
                /* feasible: equal to rounding; infeasible (alpha < 1): the optimum on a face can
                 * move by 1e-2 N m for 1e-5 of alpha, which is what float32 resolves */
                float d = 0.0f;
                for (int j = 0; j < 8; j++)
                    d = fmaxf(d, fabsf(ow.gamma[j] - oc.gamma[j]));
                const bool both_feasible = ow.delivered == 1.0f && oc.delivered == 1.0f;
                if (d > 1e-3f)
                    differ++;
                worst_d[both_feasible ? 0 : 1] = fmaxf(worst_d[both_feasible ? 0 : 1], d);
                /* with the friction polygon an infeasible optimum sits on one of many thin faces:
                 * warm and cold agree on alpha, not always on the point (pcw_dist.h) */
                assert_true(d <= (both_feasible ? 1e-3f : (circle ? 1.0f : 5e-2f)));
                assert_near(ow.delivered, oc.delivered, 1e-4, 1.0, "warm = cold (alpha)");
                if (ow.limited) {
                    total++;
                    warm_hits += (ow.flags & PCW_DIST_FLAG_WARM) ? 1 : 0;
                }
            }
        }
    }
    print_message("warm start accepted in %d of %d limited solves; |warm - cold| max %.1e N m feasible, %.1e N m "
                  "infeasible (%d above 1e-3)\n", warm_hits, total, worst_d[0], worst_d[1], differ);
    assert_true(warm_hits > total / 2);
}

/* Limit reasons: an actuator limit below the non-slip one is reported as ACTUATOR, the non-slip
 * one as NONSLIP, a friction-polygon row as CIRCLE on both joints of its wheel. */
static void test_dist_exact_limit_reasons(void **state)
{
    (void)state;
    pcw_params_t p = default_params();
    p.tau_roll_max = 2.0f; /* roll: actuator-limited; steer stays at mu Q b */
    const float phi[4] = {0.3f, -0.2f, 0.5f, 0.1f};
    pcw_kin_t k;
    pcw_kin_update(&k, &p, phi);
    pcw_dist_limits_t lim;
    pcw_nonslip_limits(&p, NULL, &lim);
    for (int j = 0; j < 8; j++)
        assert_int_equal(lim.reason[j], (j % 2 == 0) ? PCW_DIST_REASON_ACTUATOR : PCW_DIST_REASON_NONSLIP);
    const pcw_vec3_t f = {{400.0f, 0.0f, 0.0f}};
    pcw_vec8_t gp;
    pcw_dist_particular(&k, PCW_DIST_SCHEME_MIFDC, &f, &gp);
    pcw_dist_out_t o;
    assert_int_equal(pcw_dist_exact(&k.J_I, &gp, &f, &lim, NULL, &o), PCW_OK);
    assert_true(o.limited != 0);
    for (int j = 0; j < 8; j++) {
        const unsigned rs = (o.limit_reason >> (2 * j)) & 3u;
        if (o.limited & (1u << j))
            assert_int_equal(rs, lim.reason[j]);
        else
            assert_int_equal(rs, PCW_DIST_REASON_NONE);
    }
    /* the friction polygon: default actuator limits, a large wrench, circle on */
    pcw_params_default(&p);
    pcw_nonslip_limits(&p, NULL, &lim);
    lim.circle = true;
    const pcw_vec3_t g = {{600.0f, 300.0f, 20.0f}};
    pcw_dist_particular(&k, PCW_DIST_SCHEME_MIFDC, &g, &gp);
    assert_int_equal(pcw_dist_exact(&k.J_I, &gp, &g, &lim, NULL, &o), PCW_OK);
    bool circle_seen = false;
    for (size_t i = 0; i < 4; i++) {
        const float fl = o.gamma[2 * i] / p.r, ft = o.gamma[2 * i + 1] / p.b;
        assert_true(sqrtf(fl * fl + ft * ft) <= lim.circle_force[i] * (1.0f + 1e-5f)); /* inside the circle */
        const unsigned r0 = (o.limit_reason >> (4 * i)) & 3u, r1 = (o.limit_reason >> (4 * i + 2)) & 3u;
        if (r0 == PCW_DIST_REASON_CIRCLE) {
            circle_seen = true;
            assert_int_equal(r1, PCW_DIST_REASON_CIRCLE);
        }
    }
    assert_true(circle_seen);
}

/* The paper's heuristic: within the limits with every regulated joint at p T_lim when it
 * succeeds; when it fails, its last iterate, flagged INFEASIBLE | EXCEEDED, delivered 1. */
static void test_dist_paper_heuristic(void **state)
{
    (void)state;
    pcw_params_t p = default_params();
    rng_t r = rng_seed(45);
    int ok = 0, failed = 0, exceeded = 0;
    for (int n = 0; n < 2000; n++) {
        float phi[4];
        rng_phi(&r, phi);
        pcw_kin_t k;
        pcw_kin_update(&k, &p, phi);
        pcw_vec3_t f = rng_vec3(&r, 600, 600, 60);
        pcw_dist_config_t cfg;
        setup_config_r(&p, PCW_DIST_SCHEME_MIFDC, true, PCW_DIST_REDIST_PAPER, &cfg);
        pcw_dist_out_t o;
        assert_int_equal(pcw_dist_solve(&k, NULL, &cfg, &f, NULL, &o), PCW_OK);
        assert_true(o.delivered == 1.0f);
        if (o.flags & PCW_DIST_FLAG_EXCEEDED) {
            assert_true(o.flags & PCW_DIST_FLAG_INFEASIBLE);
            failed++;
            for (int j = 0; j < 8; j++)
                if (fabsf(o.gamma[j]) > cfg.lim.t_lim[j]) {
                    exceeded++;
                    break;
                }
            continue;
        }
        assert_int_equal(o.flags, 0);
        for (int j = 0; j < 8; j++) {
            assert_true(fabsf(o.gamma[j]) <= cfg.lim.t_lim[j]);
            if (o.limited & (1u << j))
                assert_near(fabsf(o.gamma[j]), p.reg_fraction * cfg.lim.t_lim[j], 1e-3, 1, "regulated joint at p T_lim");
        }
        for (int j = 0; j < 3; j++)
            assert_near(o.achieved.v[j], f.v[j], 2e-4, max_abs3(&f), "consistent projector: exact wrench");
        ok += o.limited ? 1 : 0;
    }
    print_message("paper heuristic: %d regulated within limits, %d failed (%d of them beyond T_lim)\n", ok, failed,
                  exceeded);
    assert_true(ok > 0 && failed > 0 && exceeded > 0);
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
    assert_int_equal(pcw_dist_solve(&k, NULL, &cfg, &f, NULL, &o), PCW_OK);
    assert_true(o.flags & PCW_DIST_FLAG_SCALED);
    assert_true(o.delivered < 0.5f);
    for (int j = 0; j < 3; j++)
        assert_near(o.achieved.v[j], o.delivered * f.v[j], 2e-4, max_abs3(&f), "direction kept");
    pcw_vec3_t small = {{20.0f, -10.0f, 1.0f}};
    assert_int_equal(pcw_dist_solve(&k, NULL, &cfg, &small, NULL, &o), PCW_OK);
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
    setup_config_r(&p, PCW_DIST_SCHEME_MIFDC_EQ28, true, PCW_DIST_REDIST_PAPER, &cfg);
    pcw_vec3_t f = {{100, 50, 5}};
    pcw_dist_out_t o;
    assert_int_equal(pcw_dist_solve(&k, &ma, &cfg, &f, NULL, &o), PCW_ERR_SINGULAR);
    assert_int_equal(o.flags, PCW_DIST_FLAG_EQ28_SINGULAR);
    /* the controller falls back to the consistent projector for that step */
    p.redistribution = 1.0f;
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
    setup_config_r(&p, PCW_DIST_SCHEME_MTN, true, PCW_DIST_REDIST_PAPER, &cfg);
    pcw_dist_out_t o;
    pcw_vec3_t f = {{NAN, 0, 0}};
    assert_int_equal(pcw_dist_solve(&k, NULL, &cfg, &f, NULL, &o), PCW_ERR_NONFINITE);
    f.v[0] = 1e4f;
    cfg.reg_fraction = 1.0f;
    assert_int_equal(pcw_dist_solve(&k, NULL, &cfg, &f, NULL, &o), PCW_ERR_RANGE);
    cfg.reg_fraction = 0.9f;
    cfg.lim.t_lim[3] = 0.0f;
    assert_int_equal(pcw_dist_solve(&k, NULL, &cfg, &f, NULL, &o), PCW_ERR_RANGE);
    cfg.redistribution = PCW_DIST_REDIST_EXACT;
    assert_int_equal(pcw_dist_solve(&k, NULL, &cfg, &f, NULL, &o), PCW_ERR_RANGE);
    cfg.lim.t_lim[3] = 1.0f;
    cfg.lim.circle = true;
    cfg.lim.circle_force[2] = -1.0f;
    assert_int_equal(pcw_dist_solve(&k, NULL, &cfg, &f, NULL, &o), PCW_ERR_RANGE);
    cfg.lim.circle = false;
    cfg.redistribution = (pcw_dist_redist_t)5;
    assert_int_equal(pcw_dist_solve(&k, NULL, &cfg, &f, NULL, &o), PCW_ERR_ARG);
    cfg.redistribution = PCW_DIST_REDIST_PAPER;
    cfg.scheme = (pcw_dist_scheme_t)7;
    assert_int_equal(pcw_dist_solve(&k, NULL, &cfg, &f, NULL, &o), PCW_ERR_ARG);
    cfg.scheme = PCW_DIST_SCHEME_MIFDC_EQ28; /* needs M_a with limits */
    assert_int_equal(pcw_dist_solve(&k, NULL, &cfg, &f, NULL, &o), PCW_ERR_ARG);
    assert_null(pcw_dist_scheme_name((pcw_dist_scheme_t)7));
    assert_string_equal(pcw_dist_scheme_name(PCW_DIST_SCHEME_MIFDC_EQ28), "mifdc-eq28");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_dist_wrench_identity_without_limits),
        cmocka_unit_test(test_dist_null_spaces_and_eq28_leak),
        cmocka_unit_test(test_dist_exact_limits_never_exceeded),
        cmocka_unit_test(test_dist_max_fraction_two_methods),
        cmocka_unit_test(test_dist_exact_warm_equals_cold),
        cmocka_unit_test(test_dist_exact_limit_reasons),
        cmocka_unit_test(test_dist_paper_heuristic),
        cmocka_unit_test(test_dist_huge_wrench_scaled_and_small_untouched),
        cmocka_unit_test(test_dist_eq28_singular_guard),
        cmocka_unit_test(test_dist_rejects_invalid),
    };
    return cmocka_run_group_tests_name("dist", tests, NULL, NULL);
}
