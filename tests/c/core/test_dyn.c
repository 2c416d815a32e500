/* test_dyn.c - M_i, Lambda_i check values, Lambda* body sum vs chain sum, mu* against finite
 * differences of the bodies' motion along a trajectory, the energy identity. */
#include "core_test_util.h"

static void test_dyn_check_values(void **state)
{
    (void)state;
    pcw_params_t p = default_params();
    pcw_mat3_t l;
    assert_int_equal(pcw_dyn_lambda_i(&p, 0, (float)(PI_D / 6), &l), PCW_OK);
    const double want[3][3] = {{31.90, 0.27, -2.65}, {0.27, 30.97, 2.51}, {-2.65, 2.51, 0.567}};
    for (int a = 0; a < 3; a++)
        for (int c = 0; c < 3; c++)
            assert_near(l.m[a][c], want[a][c], a == 2 && c == 2 ? 0.001 : 0.01, 1, "Lambda_1 at phi = 30 deg");
    const float zero[4] = {0, 0, 0, 0};
    pcw_kin_t k;
    pcw_kin_update(&k, &p, zero);
    pcw_vec3_t x = {{0, 0, 0}};
    pcw_mat3_t ls;
    assert_int_equal(pcw_dyn_model(&p, &k, &x, &ls, NULL), PCW_OK);
    assert_near(ls.m[0][0], 125.74, 0.01, 1, "Lambda*_xx");
    assert_near(ls.m[1][1], 125.74, 0.01, 1, "Lambda*_yy");
    assert_near(ls.m[2][2], 2.218, 0.001, 1, "Lambda*_ww");
    assert_near(ls.m[0][1], 0.0, 1e-4, 1, "Lambda*_xy");
    assert_near(ls.m[0][2], 0.0, 1e-4, 1, "Lambda*_xw");
    /* M_i symmetric, positive definite */
    pcw_mat3_t m, lm;
    pcw_dyn_chain_mass(&p, 1.1f, &m);
    assert_true(m.m[0][1] == m.m[1][0] && m.m[0][2] == m.m[2][0] && m.m[1][2] == m.m[2][1]);
    assert_int_equal(pcw_mat3_chol(&m, PCW_MAT_CHOL_RTOL, &lm), PCW_OK);
}

static void test_dyn_lambda_body_sum_equals_chain_sum(void **state)
{
    (void)state;
    pcw_params_t p = default_params();
    p.payload_mass = 80.0f;
    p.payload_izz = 6.0f;
    rng_t r = rng_seed(20);
    double worst = 0;
    for (int n = 0; n < N_RANDOM; n++) {
        float phi[4];
        rng_phi(&r, phi);
        pcw_kin_t k;
        pcw_kin_update(&k, &p, phi);
        pcw_vec3_t x = rng_vec3(&r, 1, 1, 1);
        pcw_mat3_t lb, lc, ll;
        assert_int_equal(pcw_dyn_model(&p, &k, &x, &lb, NULL), PCW_OK);
        assert_int_equal(pcw_dyn_lambda_chain_sum(&p, phi, &lc), PCW_OK);
        for (int a = 0; a < 3; a++)
            for (int c = 0; c < 3; c++) {
                assert_near(lb.m[a][c], lc.m[a][c], 2e-5, 206.0, "Lambda* body vs chain");
                worst = fmax(worst, fabs((double)lb.m[a][c] - (double)lc.m[a][c]));
            }
        assert_int_equal(pcw_mat3_chol(&lb, PCW_MAT_CHOL_RTOL, &ll), PCW_OK);
    }
    print_message("Lambda* body sum vs chain sum: worst |diff| %.2e (mass scale 206 kg)\n", worst);
}

/* Integrate phi over time t (may be negative) at constant base twist x, RK4 in small steps. */
static void integrate_phi(const pcw_params_t *p, const float phi0[4], const pcw_vec3_t *x, double t, float out[4])
{
    double phi[4];
    for (int i = 0; i < 4; i++)
        phi[i] = phi0[i];
    const int n = 20;
    const double h = t / n;
    for (int s = 0; s < n; s++) {
        double k[4][4];
        for (int stage = 0; stage < 4; stage++) {
            const double f = stage == 0 ? 0 : (stage == 3 ? 1.0 : 0.5);
            for (int i = 0; i < 4; i++) {
                const double ph = phi[i] + (stage == 0 ? 0 : f * h * k[stage - 1][i]);
                const double psi = (double)p->beta[i] - ph;
                const double pcx = p->h * cos((double)p->beta[i]) + p->b * cos(psi);
                const double pcy = p->h * sin((double)p->beta[i]) + p->b * sin(psi);
                const double vcx = x->v[0] - x->v[2] * pcy, vcy = x->v[1] + x->v[2] * pcx;
                k[stage][i] = (-sin(psi) * vcx + cos(psi) * vcy) / p->b;
            }
        }
        for (int i = 0; i < 4; i++)
            phi[i] += h / 6 * (k[0][i] + 2 * k[1][i] + 2 * k[2][i] + k[3][i]);
    }
    for (int i = 0; i < 4; i++)
        out[i] = (float)phi[i];
}

typedef struct {
    double pos[PCW_DYN_NUM_BODIES][2]; /* world */
    double vel[PCW_DYN_NUM_BODIES][2]; /* world */
    double w[PCW_DYN_NUM_BODIES];
    double s[PCW_DYN_NUM_BODIES];
    double heading[PCW_DYN_NUM_BODIES]; /* world yaw angle of the body */
} body_motion_t;

static void body_motion_at(const pcw_params_t *p, const float phi0[4], const pcw_vec3_t *x, double t, body_motion_t *bm)
{
    float phi[4];
    integrate_phi(p, phi0, x, t, phi);
    pcw_kin_t k;
    pcw_kin_update(&k, p, phi);
    pcw_dyn_body_t b[PCW_DYN_NUM_BODIES];
    pcw_dyn_bodies(p, &k, b);
    /* pose at t from the start pose 0 with constant base twist (exact arc, in double) */
    const double th = x->v[2] * t;
    double dx, dy;
    if (fabs(th) < 1e-9) {
        dx = x->v[0] * t;
        dy = x->v[1] * t;
    } else {
        dx = (sin(th) * x->v[0] - (1 - cos(th)) * x->v[1]) / x->v[2];
        dy = ((1 - cos(th)) * x->v[0] + sin(th) * x->v[1]) / x->v[2];
    }
    const double c = cos(th), s = sin(th);
    for (int j = 0; j < PCW_DYN_NUM_BODIES; j++) {
        bm->pos[j][0] = dx + c * b[j].pos[0] - s * b[j].pos[1];
        bm->pos[j][1] = dy + s * b[j].pos[0] + c * b[j].pos[1];
        double v[2];
        for (int a = 0; a < 2; a++)
            v[a] = (double)b[j].jv[a][0] * x->v[0] + (double)b[j].jv[a][1] * x->v[1] + (double)b[j].jv[a][2] * x->v[2];
        bm->vel[j][0] = c * v[0] - s * v[1];
        bm->vel[j][1] = s * v[0] + c * v[1];
        bm->w[j] = (double)b[j].jw[0] * x->v[0] + (double)b[j].jw[1] * x->v[1] + (double)b[j].jw[2] * x->v[2];
        bm->s[j] = (double)b[j].js[0] * x->v[0] + (double)b[j].js[1] * x->v[1] + (double)b[j].js[2] * x->v[2];
        /* forks and wheels point along u_i: heading theta + beta_i - phi_i */
        const bool swivels = b[j].kind == PCW_DYN_BODY_FORK || b[j].kind == PCW_DYN_BODY_WHEEL;
        bm->heading[j] = th + (swivels ? (double)p->beta[b[j].wheel] - (double)phi[b[j].wheel] : 0.0);
    }
}

/* mu* against finite differences of the bodies' actual motion: move along the trajectory with a
 * constant base twist (xddot = 0, so F = mu*), integrate phi from phi_dot = J_I,phi xdot,
 * difference each body's world velocity, yaw rate and spin rate, and sum the inertial forces
 * through the bodies' Jacobians. Also checks each body's velocity against the finite difference
 * of its world position. */
static void test_dyn_mu_against_body_motion_finite_differences(void **state)
{
    (void)state;
    pcw_params_t p = default_params();
    p.payload_mass = 50.0f;
    p.payload_izz = 4.0f;
    rng_t r = rng_seed(21);
    const double h = 2e-4;
    double worst = 0, worst_rel = 0, med_mu = 0;
    for (int n = 0; n < 300; n++) {
        float phi0[4];
        rng_phi(&r, phi0);
        pcw_vec3_t x = rng_vec3(&r, 0.6, 0.6, 1.0);
        pcw_kin_t k;
        pcw_kin_update(&k, &p, phi0);
        pcw_dyn_body_t b[PCW_DYN_NUM_BODIES];
        pcw_dyn_bodies(&p, &k, b);
        pcw_vec3_t mu;
        assert_int_equal(pcw_dyn_model(&p, &k, &x, NULL, &mu), PCW_OK);
        body_motion_t bp, bm, b0;
        body_motion_at(&p, phi0, &x, h, &bp);
        body_motion_at(&p, phi0, &x, -h, &bm);
        body_motion_at(&p, phi0, &x, 0.0, &b0);
        double f[3] = {0, 0, 0};
        for (int j = 0; j < PCW_DYN_NUM_BODIES; j++) {
            for (int a = 0; a < 2; a++) {
                const double vfd = (bp.pos[j][a] - bm.pos[j][a]) / (2 * h);
                assert_near(vfd, b0.vel[j][a], 2e-3, 1, "body velocity vs FD of its position");
            }
            assert_near((bp.heading[j] - bm.heading[j]) / (2 * h), b0.w[j], 2e-3, 1 + fabs(b0.w[j]),
                        "body yaw rate vs FD of its heading");
            /* world acceleration; at t = 0 world and base axes coincide */
            const double ax = (bp.vel[j][0] - bm.vel[j][0]) / (2 * h);
            const double ay = (bp.vel[j][1] - bm.vel[j][1]) / (2 * h);
            const double wd = (bp.w[j] - bm.w[j]) / (2 * h);
            const double sd = (bp.s[j] - bm.s[j]) / (2 * h);
            for (int c = 0; c < 3; c++)
                f[c] += b[j].mass * (b[j].jv[0][c] * ax + b[j].jv[1][c] * ay) + b[j].izz * b[j].jw[c] * wd +
                        b[j].ispin * b[j].js[c] * sd;
        }
        for (int c = 0; c < 3; c++) {
            const double d = fabs(f[c] - (double)mu.v[c]);
            assert_near(mu.v[c], f[c], 0.02, 1.0 + 0.05 * fabs(f[c]), "mu* vs FD of body motion");
            worst = fmax(worst, d);
            worst_rel = fmax(worst_rel, d / (1.0 + fabs(f[c])));
        }
        med_mu += sqrt(f[0] * f[0] + f[1] * f[1]) / 300.0;
    }
    print_message("mu* vs body-motion FD: worst |diff| %.3g N (rel %.2e), mean |mu*_xy| %.1f N\n", worst, worst_rel, med_mu);
}

/* Necessary (not sufficient, MATH.md §3) energy identity xdot^T mu* = 1/2 xdot^T (d Lambda* / dt) xdot. */
static void test_dyn_energy_identity(void **state)
{
    (void)state;
    pcw_params_t p = default_params();
    rng_t r = rng_seed(22);
    const double h = 1e-3; /* float32 Lambda* (~126 kg): a shorter step drowns in rounding */
    for (int n = 0; n < 300; n++) {
        float phi0[4], fp[4], fm[4];
        rng_phi(&r, phi0);
        pcw_vec3_t x = rng_vec3(&r, 0.6, 0.6, 1.0);
        integrate_phi(&p, phi0, &x, h, fp);
        integrate_phi(&p, phi0, &x, -h, fm);
        pcw_mat3_t lp, lm;
        pcw_dyn_lambda_chain_sum(&p, fp, &lp);
        pcw_dyn_lambda_chain_sum(&p, fm, &lm);
        pcw_kin_t k;
        pcw_kin_update(&k, &p, phi0);
        pcw_vec3_t mu;
        pcw_dyn_model(&p, &k, &x, NULL, &mu);
        double lhs = 0, rhs = 0;
        for (int a = 0; a < 3; a++) {
            lhs += x.v[a] * mu.v[a];
            for (int c = 0; c < 3; c++)
                rhs += 0.5 * x.v[a] * ((double)lp.m[a][c] - (double)lm.m[a][c]) / (2 * h) * x.v[c];
        }
        assert_near(lhs, rhs, 0.05, 1.0 + fabs(rhs) * 0.4, "xdot.mu* = 1/2 xdot^T dLambda*/dt xdot");
    }
}

/* pcw_dyn_model's closed form per wheel against the generic body sum over pcw_dyn_bodies():
 * Lambda* = sum J^T m J + ..., mu* = sum J^T m (phi_dot dJ xdot + w x v) + ...
 * mu* is checked relative to the scale of its operands, sum_k |body term k| per component
 * (core_test_util.h's rule): a swivelling caster's fork and wheel carry centripetal terms of
 * hundreds of N (M1 (w - phi_dot)^2 at phi_dot ~ 60 rad/s) that cancel across the wheels, and
 * a component of the sum can be 0.1 N. Measured: 2.3e-7 to 2.9e-7 of that scale (the former
 * body-by-body code: 2.0e-7 to 3.3e-7, 8 seeds); relative to the component itself both reach
 * 6e-5 on some seeds, so that is no measure of the implementation. */
static void test_dyn_model_matches_generic_body_sum(void **state)
{
    (void)state;
    pcw_params_t p = default_params();
    p.payload_mass = 60.0f;
    p.payload_izz = 3.0f;
    rng_t r = rng_seed(23);
    for (int n = 0; n < N_RANDOM; n++) {
        float phi[4];
        rng_phi(&r, phi);
        pcw_kin_t k;
        pcw_kin_update(&k, &p, phi);
        const pcw_vec3_t x = rng_vec3(&r, 1.5, 1.5, 2.0);
        pcw_dyn_body_t b[PCW_DYN_NUM_BODIES];
        pcw_dyn_bodies(&p, &k, b);
        double lam[3][3] = {{0}}, mu[3] = {0}, mu_scale[3] = {0};
        for (int j = 0; j < PCW_DYN_NUM_BODIES; j++) {
            const double phid = b[j].wheel >= 0 ? (double)k.J_I.m[2 * b[j].wheel + 1][0] * x.v[0] +
                                                      (double)k.J_I.m[2 * b[j].wheel + 1][1] * x.v[1] +
                                                      (double)k.J_I.m[2 * b[j].wheel + 1][2] * x.v[2]
                                                : 0.0;
            double v[2], dv[2], dw = 0, ds = 0;
            for (int a = 0; a < 2; a++) {
                v[a] = dv[a] = 0;
                for (int c = 0; c < 3; c++) {
                    v[a] += (double)b[j].jv[a][c] * x.v[c];
                    dv[a] += (double)b[j].djv[a][c] * x.v[c];
                }
            }
            for (int c = 0; c < 3; c++) {
                dw += (double)b[j].djw[c] * x.v[c];
                ds += (double)b[j].djs[c] * x.v[c];
            }
            const double a0 = phid * dv[0] - x.v[2] * v[1], a1 = phid * dv[1] + x.v[2] * v[0];
            for (int i = 0; i < 3; i++) {
                const double tm = b[j].mass * (b[j].jv[0][i] * a0 + b[j].jv[1][i] * a1);
                const double tr = b[j].izz * b[j].jw[i] * phid * dw + b[j].ispin * b[j].js[i] * phid * ds;
                mu[i] += tm + tr;
                mu_scale[i] += fabs(tm) + fabs(tr);
                for (int c = 0; c < 3; c++)
                    lam[i][c] += b[j].mass * ((double)b[j].jv[0][i] * b[j].jv[0][c] + (double)b[j].jv[1][i] * b[j].jv[1][c]) +
                                 b[j].izz * (double)b[j].jw[i] * b[j].jw[c] + b[j].ispin * (double)b[j].js[i] * b[j].js[c];
            }
        }
        pcw_mat3_t l;
        pcw_vec3_t m;
        pcw_dyn_model(&p, &k, &x, &l, &m);
        for (int i = 0; i < 3; i++) {
            assert_near(m.v[i], mu[i], 2e-6, 1 + mu_scale[i], "mu*: closed form vs generic body sum");
            for (int c = 0; c < 3; c++)
                assert_near(l.m[i][c], lam[i][c], 2e-5, 200, "Lambda*: closed form vs generic body sum");
        }
    }
}

static void test_dyn_payload_and_invalid(void **state)
{
    (void)state;
    pcw_params_t p = default_params(), q = default_params();
    q.payload_mass = 100.0f;
    q.payload_izz = 5.0f;
    float phi[4] = {0.1f, 0.2f, -0.3f, 1.0f};
    pcw_kin_t k;
    pcw_kin_update(&k, &p, phi);
    pcw_vec3_t x = {{0.3f, -0.4f, 0.7f}}, m0, m1;
    pcw_mat3_t l0, l1;
    pcw_dyn_model(&p, &k, &x, &l0, &m0);
    pcw_dyn_model(&q, &k, &x, &l1, &m1);
    assert_near(l1.m[0][0] - l0.m[0][0], 100.0, 1e-3, 100, "payload mass in Lambda*");
    assert_near(l1.m[2][2] - l0.m[2][2], 5.0, 1e-4, 5, "payload yaw inertia in Lambda*");
    /* a point mass at the centre: mu_l = m [-w vy, w vx, 0] */
    assert_near(m1.v[0] - m0.v[0], 100.0 * -0.7 * -0.4, 1e-3, 30, "payload mu x");
    assert_near(m1.v[1] - m0.v[1], 100.0 * 0.7 * 0.3, 1e-3, 30, "payload mu y");
    assert_near(m1.v[2] - m0.v[2], 0.0, 1e-4, 1, "payload mu w");
    pcw_vec3_t bad = {{NAN, 0, 0}};
    assert_int_equal(pcw_dyn_model(&p, &k, &bad, &l0, &m0), PCW_ERR_NONFINITE);
    assert_int_equal(pcw_dyn_model(&p, NULL, &x, &l0, &m0), PCW_ERR_ARG);
    assert_int_equal(pcw_dyn_lambda_i(&p, 0, INFINITY, &l0), PCW_ERR_NONFINITE);
    float badphi[4] = {0, 0, 0, NAN};
    pcw_blk8_t ma;
    assert_int_equal(pcw_dyn_actuated_mass(&p, badphi, &ma), PCW_ERR_NONFINITE);
    assert_int_equal(pcw_dyn_actuated_mass(&p, phi, &ma), PCW_OK);
    pcw_mat3_t m;
    pcw_dyn_chain_mass(&p, phi[2], &m);
    assert_true(ma.b[2][0][0] == m.m[1][1] && ma.b[2][0][1] == m.m[1][2] && ma.b[2][1][1] == m.m[2][2]);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_dyn_check_values),
        cmocka_unit_test(test_dyn_lambda_body_sum_equals_chain_sum),
        cmocka_unit_test(test_dyn_mu_against_body_motion_finite_differences),
        cmocka_unit_test(test_dyn_energy_identity),
        cmocka_unit_test(test_dyn_model_matches_generic_body_sum),
        cmocka_unit_test(test_dyn_payload_and_invalid),
    };
    return cmocka_run_group_tests_name("dyn", tests, NULL, NULL);
}
