/* test_ctrl.c - the control step: frames, integral clamp, slip flags, invalid inputs, and a
 * closed loop on the rigid no-slip model (the core's own model as the plant, resistances with a
 * near-Coulomb sign): tracking, the effect of compensation, limits never exceeded. */
#include "core_test_util.h"

static pcw_ctrl_joints_t rest_joints(const float phi[4])
{
    pcw_ctrl_joints_t js;
    memset(&js, 0, sizeof(js));
    for (int i = 0; i < 4; i++)
        js.q[2 * i + 1] = phi[i];
    return js;
}

static void test_ctrl_rest_gives_zero_torque(void **state)
{
    (void)state;
    pcw_params_t p = default_params();
    pcw_ctrl_state_t s;
    pcw_ctrl_init(&s);
    const float phi[4] = {0.3f, -1.0f, 2.0f, 0.1f};
    pcw_ctrl_joints_t js = rest_joints(phi);
    pcw_ctrl_ref_t ref;
    memset(&ref, 0, sizeof(ref));
    const pcw_ctrl_mode_t mode = {PCW_DIST_SCHEME_MIFDC, true, true};
    pcw_ctrl_out_t o;
    assert_int_equal(pcw_ctrl_step(&s, &p, &js, &ref, &mode, 0.002f, &o), PCW_OK);
    for (int j = 0; j < 8; j++)
        assert_true(o.gamma[j] == 0.0f);
    assert_true(o.delivered == 1.0f && o.flags == 0 && o.slip_mask == 0);
    assert_int_equal(s.steps, 1);
}

/* Feed-forward in a rotated pose: a world +X acceleration is -y in B at theta = 90 deg. */
static void test_ctrl_world_to_base_conversion(void **state)
{
    (void)state;
    pcw_params_t p = default_params();
    pcw_ctrl_state_t s;
    pcw_ctrl_init(&s);
    const pcw_vec3_t pose = {{1.0f, 2.0f, (float)(PI_D / 2)}};
    assert_int_equal(pcw_ctrl_set_pose(&s, &pose), PCW_OK);
    const float phi[4] = {0, 0, 0, 0};
    pcw_ctrl_joints_t js = rest_joints(phi);
    pcw_ctrl_ref_t ref;
    memset(&ref, 0, sizeof(ref));
    ref.x = pose;
    ref.xdd.v[0] = 1.0f;
    const pcw_ctrl_mode_t mode = {PCW_DIST_SCHEME_MTN, false, false};
    pcw_ctrl_out_t o;
    assert_int_equal(pcw_ctrl_step(&s, &p, &js, &ref, &mode, 0.002f, &o), PCW_OK);
    assert_near(o.f_star.v[0], 0.0, 1e-3, 126, "F*_x");
    assert_near(o.f_star.v[1], -125.74, 2e-3, 126, "F*_y = -Lambda_yy");
    assert_near(o.f_star.v[2], 0.0, 1e-3, 1, "F*_w");
    for (int j = 0; j < 3; j++)
        assert_near(o.achieved.v[j], o.f_star.v[j], 1e-4, 126, "achieved");
}

static void test_ctrl_integral_clamped_and_reset(void **state)
{
    (void)state;
    pcw_params_t p = default_params();
    pcw_ctrl_state_t s;
    pcw_ctrl_init(&s);
    const float phi[4] = {0, 0, 0, 0};
    pcw_ctrl_joints_t js = rest_joints(phi);
    pcw_ctrl_ref_t ref;
    memset(&ref, 0, sizeof(ref));
    ref.x.v[0] = 0.5f; /* a big, constant error */
    ref.x.v[2] = -0.2f;
    const pcw_ctrl_mode_t mode = {PCW_DIST_SCHEME_MIFDC, false, false};
    pcw_ctrl_out_t o;
    for (int n = 0; n < 2000; n++) {
        assert_int_equal(pcw_ctrl_step(&s, &p, &js, &ref, &mode, 0.002f, &o), PCW_OK);
        for (int j = 0; j < 3; j++)
            assert_true(fabsf(s.integral.v[j]) <= p.int_limit[j]);
    }
    assert_near(s.integral.v[0], p.int_limit[0], 1e-7, 1, "integral saturates at the clamp");
    assert_near(s.integral.v[2], -p.int_limit[2], 1e-7, 1, "integral saturates (theta)");
    /* with limits on the command is scaled: the integral is frozen (anti-windup) */
    pcw_ctrl_reset_integral(&s);
    ref.x.v[0] = 50.0f;
    const pcw_ctrl_mode_t lim = {PCW_DIST_SCHEME_MIFDC, false, true};
    pcw_ctrl_step(&s, &p, &js, &ref, &lim, 0.002f, &o);
    assert_true(o.flags & PCW_CTRL_FLAG_SCALED);
    const float frozen = s.integral.v[0];
    pcw_ctrl_step(&s, &p, &js, &ref, &lim, 0.002f, &o);
    assert_true(s.integral.v[0] == frozen);
    const pcw_vec3_t pose = {{3, 4, 5}};
    pcw_ctrl_set_pose(&s, &pose);
    assert_true(s.integral.v[0] == 0 && s.integral.v[1] == 0 && s.integral.v[2] == 0);
    assert_near(s.pose.v[2], 5.0 - 2 * PI_D, 1e-6, 1, "pose theta wrapped");
    pcw_ctrl_reset_odometry(&s);
    assert_true(s.pose.v[0] == 0 && s.pose.v[1] == 0 && s.pose.v[2] == 0);
}

static void test_ctrl_slip_detected(void **state)
{
    (void)state;
    pcw_params_t p = default_params();
    pcw_ctrl_state_t s;
    pcw_ctrl_init(&s);
    const float phi[4] = {0.1f, 0.2f, 0.3f, 0.4f};
    pcw_kin_t k;
    pcw_kin_update(&k, &p, phi);
    pcw_vec3_t x = {{0.5f, 0.2f, 0.3f}};
    pcw_ctrl_joints_t js = rest_joints(phi);
    pcw_kin_joint_rates(&k, &x, js.qd, NULL);
    pcw_ctrl_ref_t ref;
    memset(&ref, 0, sizeof(ref));
    const pcw_ctrl_mode_t mode = {PCW_DIST_SCHEME_MIFDC, true, true};
    pcw_ctrl_out_t o;
    pcw_ctrl_step(&s, &p, &js, &ref, &mode, 0.002f, &o);
    assert_int_equal(o.slip_mask, 0);
    for (int j = 0; j < 3; j++)
        assert_near(o.twist.v[j], x.v[j], 1e-4, 1, "twist estimate");
    js.qd[4] += 3.0f; /* wheel 3 spins 3 rad/s too fast: 0.165 m/s */
    pcw_ctrl_step(&s, &p, &js, &ref, &mode, 0.002f, &o);
    assert_true(o.slip_mask & (1u << 2));
    assert_true(o.flags & PCW_CTRL_FLAG_SLIP);
    assert_true(o.slip[2] > p.slip_threshold);
}

static void test_ctrl_rejects_invalid_inputs(void **state)
{
    (void)state;
    pcw_params_t p = default_params();
    pcw_ctrl_state_t s, before;
    pcw_ctrl_init(&s);
    const float phi[4] = {0, 0, 0, 0};
    pcw_ctrl_joints_t js = rest_joints(phi);
    pcw_ctrl_ref_t ref;
    memset(&ref, 0, sizeof(ref));
    ref.x.v[0] = 0.1f;
    pcw_ctrl_mode_t mode = {PCW_DIST_SCHEME_MIFDC, true, true};
    pcw_ctrl_out_t o;
    pcw_ctrl_step(&s, &p, &js, &ref, &mode, 0.002f, &o);
    before = s;
    js.qd[5] = NAN;
    assert_int_equal(pcw_ctrl_step(&s, &p, &js, &ref, &mode, 0.002f, &o), PCW_ERR_NONFINITE);
    js.qd[5] = 0;
    ref.xdd.v[1] = INFINITY;
    assert_int_equal(pcw_ctrl_step(&s, &p, &js, &ref, &mode, 0.002f, &o), PCW_ERR_NONFINITE);
    ref.xdd.v[1] = 0;
    assert_int_equal(pcw_ctrl_step(&s, &p, &js, &ref, &mode, 0.0f, &o), PCW_ERR_RANGE);
    assert_int_equal(pcw_ctrl_step(&s, &p, &js, &ref, &mode, 1.0f, &o), PCW_ERR_RANGE);
    assert_int_equal(pcw_ctrl_step(&s, &p, &js, &ref, &mode, NAN, &o), PCW_ERR_NONFINITE);
    mode.scheme = (pcw_dist_scheme_t)9;
    assert_int_equal(pcw_ctrl_step(&s, &p, &js, &ref, &mode, 0.002f, &o), PCW_ERR_ARG);
    for (int j = 0; j < 8; j++)
        assert_true(o.gamma[j] == 0.0f);
    assert_memory_equal(&s, &before, sizeof(s)); /* state untouched by rejected steps */
    assert_int_equal(pcw_ctrl_step(NULL, &p, &js, &ref, &mode, 0.002f, &o), PCW_ERR_ARG);
    assert_int_equal(pcw_ctrl_step(&s, &p, &js, &ref, &mode, 0.002f, NULL), PCW_ERR_ARG);
}

static void test_ctrl_inverse_dynamics_is_the_model(void **state)
{
    (void)state;
    pcw_params_t p = default_params();
    const float phi[4] = {0.4f, -0.3f, 1.9f, -2.5f};
    pcw_kin_t k;
    pcw_kin_update(&k, &p, phi);
    const pcw_vec3_t x = {{0.6f, -0.3f, 0.4f}}, a = {{1.0f, 0.5f, -0.7f}};
    pcw_vec3_t f_on, f_off, mu, lxdd, fr, fc;
    pcw_mat3_t lam;
    assert_int_equal(pcw_ctrl_inverse_dynamics(&p, &k, &x, &a, true, &f_on), PCW_OK);
    assert_int_equal(pcw_ctrl_inverse_dynamics(&p, &k, &x, &a, false, &f_off), PCW_OK);
    pcw_dyn_model(&p, &k, &x, &lam, &mu);
    pcw_mat3_mulv(&lam, &a, &lxdd);
    float qd[8], sd[4];
    pcw_kin_joint_rates(&k, &x, qd, sd);
    /* with load transfer: each wheel's resistances at its load for the physical acceleration of
     * the centre (a without the rotating-frame term) */
    const float acc[2] = {a.v[0] - x.v[2] * x.v[1], a.v[1] + x.v[2] * x.v[0]};
    float q[4];
    pcw_ground_coeffs_t gc;
    assert_int_equal(pcw_ground_wheel_loads(&p, &k, acc, q), PCW_OK);
    assert_int_equal(pcw_ground_coeffs(&p, &gc), PCW_OK);
    assert_true(fabsf(q[0] - gc.q) > 5.0f); /* the loads differ from the static one */
    pcw_ground_compensation_c(&gc, 1.0f / p.eps_roll, 1.0f / p.eps_twist, &k, qd, sd, q, &fc);
    for (int j = 0; j < 3; j++) {
        assert_near(f_off.v[j], lxdd.v[j] + mu.v[j], 1e-5, 200, "F* = Lambda* xdd + mu*");
        assert_near(f_on.v[j], lxdd.v[j] + mu.v[j] + fc.v[j], 1e-5, 300, "F* + F_comp (loads)");
    }
    /* without load transfer: the static loads at these contacts (equal only for a symmetric
     * layout of the contact points); with all four equal to the parameter set's Q, -F_res */
    p.load_transfer = 0.0f;
    assert_int_equal(pcw_ctrl_inverse_dynamics(&p, &k, &x, &a, true, &f_on), PCW_OK);
    assert_int_equal(pcw_ground_wheel_loads(&p, &k, NULL, q), PCW_OK);
    pcw_ground_compensation_c(&gc, 1.0f / p.eps_roll, 1.0f / p.eps_twist, &k, qd, sd, q, &fc);
    const float q_nom[4] = {gc.q, gc.q, gc.q, gc.q};
    pcw_vec3_t fc_nom;
    pcw_ground_compensation_c(&gc, 1.0f / p.eps_roll, 1.0f / p.eps_twist, &k, qd, sd, q_nom, &fc_nom);
    pcw_ground_fres(&p, &k, qd, sd, &fr);
    for (int j = 0; j < 3; j++) {
        assert_near(f_on.v[j], lxdd.v[j] + mu.v[j] + fc.v[j], 1e-5, 300, "F* + F_comp (static)");
        assert_near(fc_nom.v[j], -fr.v[j], 1e-5, 100, "F_comp at the nominal load = -F_res");
    }
    const pcw_vec3_t bad = {{0, NAN, 0}};
    assert_int_equal(pcw_ctrl_inverse_dynamics(&p, &k, &bad, &a, true, &f_on), PCW_ERR_NONFINITE);
}

typedef struct {
    double rms, max_err, final_err, max_torque_ratio;
    double th_rms, th_final; /* orientation error of the plant, rad */
    int scaled_steps;
} loop_result_t;

/* The plant's regularisation of the Coulomb resistances (rad/s): that of the SIL plant
 * (host_sim/pcwsim/plant, eps_roll = eps_turn = 1e-2 rad/s), well below the controller's. */
#define PLANT_EPS 0.01f

/* Track the paper's move with the controller on the rigid model. */
static loop_result_t closed_loop(const pcw_params_t *p, pcw_ctrl_mode_t mode, float duration)
{
    pcw_ctrl_state_t s;
    pcw_ctrl_init(&s);
    pcw_traj_t tr;
    const pcw_vec3_t a = {{0, 0, 0}}, b = {{2, 1, 0}};
    pcw_traj_init(&tr, &a, &b, duration);
    float phi[4] = {0, 0, 0, 0}, rho[4] = {0, 0, 0, 0};
    pcw_vec3_t xb = {{0, 0, 0}}, pose = {{0, 0, 0}};
    float tl[8];
    pcw_params_torque_limits(p, tl);
    const float dt = 0.002f;
    const int sub = 40; /* 50 us: the plant's twist resistance at PLANT_EPS is stiff (explicit Euler) */
    const int n = (int)((duration + 3.0f) / dt); /* 3 s to settle: stick-slip at rest is slow */
    loop_result_t res = {0, 0, 0, 0, 0, 0, 0};
    double th = 0.0;
    for (int it = 0; it < n; it++) {
        const float t = it * dt;
        pcw_kin_t k;
        pcw_kin_update(&k, p, phi);
        pcw_ctrl_joints_t js;
        float qd[8];
        pcw_kin_joint_rates(&k, &xb, qd, NULL);
        for (int i = 0; i < 4; i++) {
            js.q[2 * i] = rho[i];
            js.q[2 * i + 1] = phi[i];
        }
        memcpy(js.qd, qd, sizeof(qd));
        pcw_ctrl_ref_t ref;
        pcw_traj_eval(&tr, t, &ref.x, &ref.xd, &ref.xdd);
        pcw_ctrl_out_t o;
        assert_int_equal(pcw_ctrl_step(&s, p, &js, &ref, &mode, dt, &o), PCW_OK);
        for (int j = 0; j < 8; j++)
            res.max_torque_ratio = fmax(res.max_torque_ratio, fabs((double)o.gamma[j]) / tl[j]);
        res.scaled_steps += (o.flags & PCW_CTRL_FLAG_SCALED) ? 1 : 0;
        /* odometry agrees with the plant (no slip) */
        assert_near(o.pose.v[0], pose.v[0], 2e-3, 1, "odometry X vs plant");
        const double e = hypot((double)ref.x.v[0] - pose.v[0], (double)ref.x.v[1] - pose.v[1]);
        res.rms += e * e;
        res.max_err = fmax(res.max_err, e);
        res.final_err = e;
        const double eth = (double)ref.x.v[2] - th;
        res.th_rms += eth * eth;
        res.th_final = fabs(eth);
        /* plant: Lambda* xdd + mu* + F_res = J_I^T gamma, with a near-Coulomb sign */
        pcw_vec8_t g;
        memcpy(g.v, o.gamma, sizeof(g.v));
        pcw_vec3_t fj;
        pcw_mat8x3_tmulv(&k.J_I, &g, &fj);
        const float h = dt / sub;
        for (int ss = 0; ss < sub; ss++) {
            pcw_kin_t kk;
            pcw_kin_update(&kk, p, phi);
            pcw_mat3_t lam, li;
            pcw_vec3_t mu, fr, rhs, acc;
            float q8[8], sd[4];
            pcw_dyn_model(p, &kk, &xb, &lam, &mu);
            pcw_kin_joint_rates(&kk, &xb, q8, sd);
            pcw_ground_fres_eps(p, &kk, q8, sd, PLANT_EPS, PLANT_EPS, &fr);
            pcw_mat8x3_tmulv(&kk.J_I, &g, &fj);
            for (int j = 0; j < 3; j++)
                rhs.v[j] = fj.v[j] - mu.v[j] + fr.v[j];
            pcw_mat3_inv_spd(&lam, PCW_MAT_CHOL_RTOL, &li);
            pcw_mat3_mulv(&li, &rhs, &acc);
            for (int i = 0; i < 4; i++) {
                phi[i] += h * q8[2 * i + 1];
                rho[i] += h * q8[2 * i];
            }
            pcw_kin_odom_step(&pose, &xb, h);
            th = pose.v[2];
            for (int j = 0; j < 3; j++)
                xb.v[j] += h * acc.v[j];
        }
    }
    res.rms = sqrt(res.rms / n);
    res.th_rms = sqrt(res.th_rms / n);
    return res;
}

static void test_ctrl_closed_loop_tracking(void **state)
{
    (void)state;
    pcw_params_t p = default_params();
    const char *names[4] = {"MTN-1 (comp)", "MTN-2 (no comp)", "MIF-1 (comp)", "MIF-2 (no comp)"};
    loop_result_t r[4];
    for (int c = 0; c < 4; c++) {
        const pcw_ctrl_mode_t mode = {c < 2 ? PCW_DIST_SCHEME_MTN : PCW_DIST_SCHEME_MIFDC, (c % 2) == 0, true};
        r[c] = closed_loop(&p, mode, 5.0f);
        print_message("%-16s rms %.2f mm  max %.2f mm  final %.3f mm  theta rms %.2f mrad final %.2f mrad"
                      "  max |gamma|/T_lim %.3f  scaled %d\n",
                      names[c], r[c].rms * 1e3, r[c].max_err * 1e3, r[c].final_err * 1e3, r[c].th_rms * 1e3,
                      r[c].th_final * 1e3, r[c].max_torque_ratio, r[c].scaled_steps);
        assert_true(r[c].max_torque_ratio <= 1.0);
        /* At rest the plant's near-Coulomb resistances and the integral make a stick-slip limit
         * cycle of a few mm (MATH.md §4 predicts a ~6 mm dead band without integral action). */
        assert_true(r[c].final_err < 8e-3);
        assert_true(r[c].max_err < 0.05);
        if (c % 2 == 0) {
            /* orientation held at 0 during a pure translation: with compensation the yaw must
             * not drift (eps_twist = 0.5 rad/s gave 27 mrad rms here, 0.01 rad/s gives < 1) */
            assert_true(r[c].th_rms < 5e-3);
            assert_true(r[c].th_final < 5e-3);
        }
    }
    /* the paper's claim: compensation tracks better */
    assert_true(r[0].rms < r[1].rms);
    assert_true(r[2].rms < r[3].rms);
    assert_true(r[0].th_rms < r[1].th_rms);
    assert_true(r[2].th_rms < r[3].th_rms);
}

/* The constants kept in the state (pcw_ctrl_consts_t) never go stale: for every parameter, a
 * state configured with the default set and then stepped with the set where that parameter
 * changed gives bit for bit the outputs of a state configured with the changed set. A field
 * missing from the compared list of pcw_ctrl.c would fail here. Also: configure rejects an
 * invalid set, and a step without configure computes the constants itself. */
static void step_moving(pcw_ctrl_state_t *s, const pcw_params_t *p, pcw_ctrl_out_t *o)
{
    const float phi[4] = {0.4f, -0.9f, 1.7f, 2.6f};
    pcw_ctrl_joints_t js = rest_joints(phi);
    pcw_kin_t k;
    assert_int_equal(pcw_kin_update(&k, p, phi), PCW_OK);
    const pcw_vec3_t x = {{0.4f, -0.3f, 0.5f}};
    float sd[4];
    assert_int_equal(pcw_kin_joint_rates(&k, &x, js.qd, sd), PCW_OK);
    js.qd[1] += 0.02f; /* a little inconsistency: slip residual, twist rates off zero */
    pcw_ctrl_ref_t ref;
    memset(&ref, 0, sizeof(ref));
    ref.x.v[0] = 0.01f;
    ref.xd = x;
    ref.xdd.v[1] = 0.2f;
    const pcw_ctrl_mode_t mode = {PCW_DIST_SCHEME_MIFDC, true, true};
    assert_int_equal(pcw_ctrl_step(s, p, &js, &ref, &mode, 0.002f, o), PCW_OK);
}

static void test_ctrl_constants_follow_every_parameter(void **state)
{
    (void)state;
    const pcw_params_t p0 = default_params();
    int changed = 0;
    for (size_t i = 0; i < pcw_params_count(); i++) {
        pcw_param_desc_t d;
        assert_int_equal(pcw_params_describe(i, &d), PCW_OK);
        float v0;
        pcw_params_get(&p0, i, &v0);
        /* a valid value other than the default: towards the middle of the range, the ends (for
         * the 0/1 switches), then close by */
        const float cand[6] = {0.5f * (v0 + d.max), 0.5f * (v0 + d.min), d.max, d.min,
                               0.9f * v0 + 0.1f * d.max, 1.01f * v0};
        pcw_params_t p1 = p0;
        bool ok = false;
        for (int c = 0; c < 6 && !ok; c++) {
            p1 = p0;
            ok = cand[c] != v0 && pcw_params_set(&p1, i, cand[c]) == PCW_OK &&
                 pcw_params_validate(&p1, NULL) == PCW_OK;
        }
        if (!ok)
            continue;
        changed++;
        pcw_ctrl_state_t a, b;
        pcw_ctrl_init(&a);
        pcw_ctrl_init(&b);
        assert_int_equal(pcw_ctrl_configure(&a, &p0), PCW_OK);
        assert_int_equal(pcw_ctrl_configure(&b, &p1), PCW_OK);
        pcw_ctrl_out_t oa, ob;
        step_moving(&a, &p1, &oa);
        step_moving(&b, &p1, &ob);
        if (memcmp(&oa.gamma, &ob.gamma, sizeof(oa.gamma)) != 0 ||
            memcmp(&oa.f_star, &ob.f_star, sizeof(oa.f_star)) != 0 ||
            memcmp(&oa.pose, &ob.pose, sizeof(oa.pose)) != 0)
            fail_msg("parameter %s: a step after the change used stale constants", d.name);
    }
    assert_true(changed >= (int)pcw_params_count() - 2);
    pcw_ctrl_state_t s;
    pcw_ctrl_init(&s);
    pcw_params_t bad = p0;
    bad.b = 0.15f; /* in range, but >= h / 2 */
    assert_int_equal(pcw_ctrl_configure(&s, &bad), PCW_ERR_INVALID_PARAMS);
    assert_false(s.consts.valid);
    assert_int_equal(pcw_ctrl_configure(NULL, &p0), PCW_ERR_ARG);
    pcw_ctrl_out_t o1, o2;
    step_moving(&s, &p0, &o1); /* no configure: the step computes them */
    assert_true(s.consts.valid);
    pcw_ctrl_state_t t;
    pcw_ctrl_init(&t);
    pcw_ctrl_configure(&t, &p0);
    step_moving(&t, &p0, &o2);
    assert_memory_equal(o1.gamma, o2.gamma, sizeof(o1.gamma));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_ctrl_rest_gives_zero_torque),
        cmocka_unit_test(test_ctrl_world_to_base_conversion),
        cmocka_unit_test(test_ctrl_integral_clamped_and_reset),
        cmocka_unit_test(test_ctrl_slip_detected),
        cmocka_unit_test(test_ctrl_rejects_invalid_inputs),
        cmocka_unit_test(test_ctrl_inverse_dynamics_is_the_model),
        cmocka_unit_test(test_ctrl_closed_loop_tracking),
        cmocka_unit_test(test_ctrl_constants_follow_every_parameter),
    };
    return cmocka_run_group_tests_name("ctrl", tests, NULL, NULL);
}
