/* pcw_ctrl.c - the operational-space control step of Fig. 4 (sequence in pcw_ctrl.h). */
#include "pcw/pcw_ctrl.h"

#include <math.h>
#include <string.h>

#include "pcw/pcw_ground.h"
#include "pcw/pcw_mat.h"
#include "pcw/pcw_nonslip.h"

pcw_status_t pcw_ctrl_init(pcw_ctrl_state_t *s)
{
    if (s == NULL) {
        return PCW_ERR_ARG;
    }
    memset(s, 0, sizeof(*s));
    return PCW_OK;
}

/* The fields of the parameter set the constants are computed from. Only these are compared on
 * every step (about 4 instructions each); test_ctrl proves the list complete: for every field,
 * a state configured before the field changed steps exactly like one configured after. */
#define CONST_FIELDS(X)                                                                            \
    X(r) X(b) X(h) X(beta[0]) X(beta[1]) X(beta[2]) X(beta[3]) X(m_wheel) X(m_fork) X(m_base)      \
    X(payload_mass) X(payload_izz) X(g) X(f_o) X(mu_o) X(patch_a) X(patch_b) X(eps_roll)          \
    X(eps_twist)

static uint32_t word_of(const float *x)
{
    uint32_t w;
    memcpy(&w, x, sizeof(w));
    return w;
}

#define DIFF_FIELD(f) | (word_of(&a->f) ^ word_of(&b->f))

/* bitwise equality of the fields the constants depend on */
static bool same_const_fields(const pcw_params_t *a, const pcw_params_t *b)
{
    return (0u CONST_FIELDS(DIFF_FIELD)) == 0u;
}

/* p valid */
static void make_consts(pcw_ctrl_consts_t *c, const pcw_params_t *p)
{
    c->src = *p;
    pcw_kin_geom_init(&c->geom, p);
    pcw_dyn_consts_init(&c->dyn, p, (const float(*)[2])c->geom.ps);
    (void)pcw_ground_coeffs(p, &c->ground); /* cannot fail on a valid set */
    c->inv_eps_roll = pcw_ground_inv_eps(p->eps_roll);
    c->inv_eps_twist = pcw_ground_inv_eps(p->eps_twist);
    c->valid = true;
}

pcw_status_t pcw_ctrl_configure(pcw_ctrl_state_t *s, const pcw_params_t *p)
{
    if (s == NULL || p == NULL) {
        return PCW_ERR_ARG;
    }
    if (pcw_params_validate(p, NULL) != PCW_OK) {
        return PCW_ERR_INVALID_PARAMS;
    }
    make_consts(&s->consts, p);
    return PCW_OK;
}

pcw_status_t pcw_ctrl_reset_integral(pcw_ctrl_state_t *s)
{
    if (s == NULL) {
        return PCW_ERR_ARG;
    }
    memset(&s->integral, 0, sizeof(s->integral));
    s->last_scaled = false;
    memset(&s->warm, 0, sizeof(s->warm));
    return PCW_OK;
}

pcw_status_t pcw_ctrl_reset_odometry(pcw_ctrl_state_t *s)
{
    if (s == NULL) {
        return PCW_ERR_ARG;
    }
    memset(&s->pose, 0, sizeof(s->pose));
    return pcw_ctrl_reset_integral(s);
}

pcw_status_t pcw_ctrl_set_pose(pcw_ctrl_state_t *s, const pcw_vec3_t *pose)
{
    if (s == NULL || pose == NULL) {
        return PCW_ERR_ARG;
    }
    if (!pcw_isfinite_n(pose->v, 3)) {
        return PCW_ERR_NONFINITE;
    }
    s->pose = *pose;
    s->pose.v[2] = pcw_kin_wrap_angle(pose->v[2]);
    return pcw_ctrl_reset_integral(s);
}

pcw_status_t pcw_ctrl_inverse_dynamics(const pcw_params_t *p, const pcw_kin_t *k,
                                       const pcw_vec3_t *xdot, const pcw_vec3_t *xdd,
                                       bool compensation, pcw_vec3_t *f_star)
{
    if (p == NULL || k == NULL || xdot == NULL || xdd == NULL || f_star == NULL) {
        return PCW_ERR_ARG;
    }
    if (!pcw_isfinite_n(xdot->v, 3) || !pcw_isfinite_n(xdd->v, 3)) {
        return PCW_ERR_NONFINITE;
    }
    pcw_mat3_t lam;
    pcw_vec3_t mu, f;
    pcw_status_t st = pcw_dyn_model(p, k, xdot, &lam, &mu);
    if (st != PCW_OK) {
        return st;
    }
    pcw_mat3_mulv(&lam, xdd, &f);
    for (size_t j = 0; j < 3; j++) {
        f.v[j] += mu.v[j];
    }
    if (compensation) {
        float qd[8], sd[4], q[4];
        pcw_vec3_t fc;
        pcw_ground_coeffs_t gc;
        (void)pcw_kin_joint_rates(k, xdot, qd, sd);
        /* each wheel's resistances with its load at the physical acceleration of the centre
         * (xdd without the rotating-frame term), as the control step has them */
        const float acc_b[2] = {xdd->v[0] - xdot->v[2] * xdot->v[1], xdd->v[1] + xdot->v[2] * xdot->v[0]};
        st = pcw_ground_wheel_loads(p, k, acc_b, q);
        if (st == PCW_OK) {
            st = pcw_ground_coeffs(p, &gc);
        }
        if (st != PCW_OK) {
            return st;
        }
        pcw_ground_compensation_c(&gc, pcw_ground_inv_eps(p->eps_roll), pcw_ground_inv_eps(p->eps_twist), k,
                                  qd, sd, q, &fc);
        for (size_t j = 0; j < 3; j++) {
            f.v[j] += fc.v[j];
        }
    }
    *f_star = f;
    return PCW_OK;
}

/* eight explicit stores: GCC turns a zeroing loop into a memset call, a byte loop in newlib-nano */
static void zero8(float x[8])
{
    x[0] = 0.0f;
    x[1] = 0.0f;
    x[2] = 0.0f;
    x[3] = 0.0f;
    x[4] = 0.0f;
    x[5] = 0.0f;
    x[6] = 0.0f;
    x[7] = 0.0f;
}

static bool mode_ok(const pcw_ctrl_mode_t *m)
{
    return m->scheme == PCW_DIST_SCHEME_MTN || m->scheme == PCW_DIST_SCHEME_MIFDC ||
           m->scheme == PCW_DIST_SCHEME_MIFDC_EQ28;
}

/* x limited to [-lim, lim], lim >= 0, x finite (fminf/fmaxf are library calls on the M4) */
static float clampf(float x, float lim)
{
    return x > lim ? lim : (x < -lim ? -lim : x);
}

pcw_status_t pcw_ctrl_step(pcw_ctrl_state_t *s, const pcw_params_t *p, const pcw_ctrl_joints_t *js,
                           const pcw_ctrl_ref_t *ref, const pcw_ctrl_mode_t *mode, float dt,
                           pcw_ctrl_out_t *out)
{
    if (out == NULL) {
        return PCW_ERR_ARG;
    }
    /* only gamma is defined on error; the rest is written on success */
    zero8(out->gamma);
    if (s == NULL || p == NULL || js == NULL || ref == NULL || mode == NULL || !mode_ok(mode)) {
        return PCW_ERR_ARG;
    }
    /* the one finiteness check of the inputs: the kernels below do not check again */
    if (!pcw_isfinite_n(js->q, 8) || !pcw_isfinite_n(js->qd, 8) || !pcw_isfinite_n(ref->x.v, 3) ||
        !pcw_isfinite_n(ref->xd.v, 3) || !pcw_isfinite_n(ref->xdd.v, 3) || !pcw_isfinite_n(&dt, 1)) {
        return PCW_ERR_NONFINITE;
    }
    if (!(dt > 0.0f && dt <= PCW_CTRL_DT_MAX)) {
        return PCW_ERR_RANGE;
    }
    pcw_ctrl_consts_t *c = &s->consts;
    if (!c->valid || !same_const_fields(&c->src, p)) {
        make_consts(c, p);
    }
    /* 1. kinematics, estimate, slip */
    const float phi[4] = {js->q[1], js->q[3], js->q[5], js->q[7]};
    pcw_kin_t kin;
    pcw_status_t st = pcw_kin_update_geom(&kin, &c->geom, phi);
    if (st != PCW_OK) {
        return st;
    }
    pcw_vec3_t xh;
    float e[8], slip[4];
    pcw_kin_twist_slip(&kin, js->qd, &xh, e, slip);
    /* 2. odometry */
    pcw_vec3_t pose = s->pose;
    pcw_kin_odom_advance(&pose, &xh, dt);
    /* 3. world-frame errors and the clamped integral */
    float ct, sn;
    pcw_kin_sincos(pose.v[2], &sn, &ct);
    const float vw[3] = {ct * xh.v[0] - sn * xh.v[1], sn * xh.v[0] + ct * xh.v[1], xh.v[2]};
    pcw_vec3_t ep, integ = s->integral;
    ep.v[0] = ref->x.v[0] - pose.v[0];
    ep.v[1] = ref->x.v[1] - pose.v[1];
    ep.v[2] = pcw_kin_wrap_angle(ref->x.v[2] - pose.v[2]);
    float aw[3];
    for (size_t j = 0; j < 3; j++) {
        if (!s->last_scaled) {
            integ.v[j] = clampf(integ.v[j] + ep.v[j] * dt, p->int_limit[j]);
        }
        aw[j] = ref->xdd.v[j] + p->kv[j] * (ref->xd.v[j] - vw[j]) + p->kp[j] * ep.v[j] +
                p->ki[j] * integ.v[j];
    }
    /* 4. base-frame components: d/dt(R^T V) = R^T A - w Jz (R^T V) */
    pcw_vec3_t xdd_b;
    xdd_b.v[0] = ct * aw[0] + sn * aw[1] + xh.v[2] * xh.v[1];
    xdd_b.v[1] = -sn * aw[0] + ct * aw[1] - xh.v[2] * xh.v[0];
    xdd_b.v[2] = aw[2];
    /* 5. wheel loads from the commanded acceleration of the centre (no rotating-frame term);
     * the compensation below scales each wheel's resistances with its load */
    const float acc_b[2] = {ct * aw[0] + sn * aw[1], -sn * aw[0] + ct * aw[1]};
    float q[4];
    st = pcw_ground_wheel_loads(p, &kin, acc_b, q);
    if (st != PCW_OK) {
        return st;
    }
    /* 6. F* = Lambda* xdd + mu* (+ F_comp from the measured joint rates) */
    pcw_mat3_t lam;
    pcw_vec3_t mu, fstar, fcomp = {{0.0f, 0.0f, 0.0f}};
    pcw_dyn_model_c(&c->dyn, &kin, &xh, &lam, &mu);
    pcw_mat3_mulv(&lam, &xdd_b, &fstar);
    if (mode->compensation) {
        float sd[4];
        for (size_t i = 0; i < 4; i++) {
            sd[i] = xh.v[2] - js->qd[2 * i + 1];
        }
        pcw_ground_compensation_c(&c->ground, c->inv_eps_roll, c->inv_eps_twist, &kin, js->qd, sd,
                                  q, &fcomp);
    }
    for (size_t j = 0; j < 3; j++) {
        fstar.v[j] += mu.v[j] + fcomp.v[j];
    }
    /* finite inputs can still overflow: F* and the pose are checked before they are used */
    if (!pcw_isfinite_n(fstar.v, 3) || !pcw_isfinite_n(pose.v, 3)) {
        return PCW_ERR_NONFINITE;
    }
    /* 7. distribution */
    pcw_dist_config_t cfg;
    cfg.scheme = mode->scheme;
    cfg.limits = mode->torque_limits;
    cfg.redistribution = p->redistribution != 0.0f ? PCW_DIST_REDIST_PAPER : PCW_DIST_REDIST_EXACT;
    (void)pcw_nonslip_limits(p, q, &cfg.lim);
    cfg.reg_fraction = p->reg_fraction;
    cfg.eq28_tol = p->eq28_tol;
    pcw_blk8_t ma;
    const pcw_blk8_t *map = NULL;
    if (mode->scheme == PCW_DIST_SCHEME_MIFDC_EQ28 && cfg.redistribution == PCW_DIST_REDIST_PAPER) {
        (void)pcw_dyn_actuated_mass(p, phi, &ma);
        map = &ma;
    }
    pcw_dist_out_t d;
    pcw_dist_warm_t warm = s->warm;
    st = pcw_dist_solve(&kin, map, &cfg, &fstar, &warm, &d);
    uint8_t extra = 0;
    if (st == PCW_ERR_SINGULAR && mode->scheme == PCW_DIST_SCHEME_MIFDC_EQ28) {
        /* the printed Eq. 28 has no projector here: use the consistent one this cycle */
        extra = PCW_CTRL_FLAG_EQ28_SINGULAR;
        cfg.scheme = PCW_DIST_SCHEME_MIFDC;
        st = pcw_dist_solve(&kin, NULL, &cfg, &fstar, &warm, &d);
    }
    if (st != PCW_OK) {
        return st; /* d.gamma is not copied: out->gamma stays zero */
    }
    if (!pcw_isfinite_n(d.gamma, 8)) {
        return PCW_ERR_NONFINITE;
    }
    /* commit */
    s->pose = pose;
    s->integral = integ;
    /* anti-windup: freeze the integral while the wrench is beyond the limits (not for the
     * exact allocation's back-off band, where the full wrench would still be feasible) */
    s->last_scaled = (d.flags & PCW_DIST_FLAG_INFEASIBLE) != 0u;
    s->steps++;
    s->warm = warm;

    memcpy(out->gamma, d.gamma, sizeof(out->gamma));
    out->limited = d.limited;
    out->limit_reason = d.limit_reason;
    memcpy(out->wheel_load, q, sizeof(q));
    memcpy(out->t_lim, cfg.lim.t_lim, sizeof(out->t_lim));
    out->flags = (uint8_t)(d.flags | extra);
    out->delivered = d.delivered;
    out->achieved = d.achieved;
    out->f_star = fstar;
    out->f_comp = fcomp;
    out->pose = pose;
    out->twist = xh;
    out->e_p = ep;
    memcpy(out->slip_residual, e, sizeof(e));
    memcpy(out->slip, slip, sizeof(slip));
    out->slip_mask = 0;
    for (size_t i = 0; i < 4; i++) {
        if (slip[i] > p->slip_threshold) {
            out->slip_mask = (uint8_t)(out->slip_mask | (1u << i));
        }
    }
    if (out->slip_mask != 0u) {
        out->flags = (uint8_t)(out->flags | PCW_CTRL_FLAG_SLIP);
    }
    return PCW_OK;
}
