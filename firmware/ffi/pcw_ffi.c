/* pcw_ffi.c - flat ctypes API over the core (see pcw_ffi.h). Host-only glue: no logic here. */
#include "pcw_ffi.h"

#include <math.h>
#include <string.h>

#include "pcw/pcw_ctrl.h"
#include "pcw/pcw_dist.h"
#include "pcw/pcw_dyn.h"
#include "pcw/pcw_ground.h"
#include "pcw/pcw_kin.h"
#include "pcw/pcw_mat.h"
#include "pcw/pcw_nonslip.h"
#include "pcw/pcw_params.h"
#include "pcw/pcw_traj.h"

#define FFI_VERSION 2

#define TRY(expr)                          \
    do {                                   \
        const pcw_status_t st_ = (expr);   \
        if (st_ != PCW_OK) {               \
            return (int)st_;               \
        }                                  \
    } while (0)

int pcw_ffi_version(void)
{
    return FFI_VERSION;
}

const char *pcw_ffi_status_str(int status)
{
    return pcw_status_str((pcw_status_t)status);
}

static pcw_status_t load(const float *arr, pcw_params_t *p)
{
    pcw_params_default(p);
    if (arr != NULL) {
        for (size_t i = 0; i < pcw_params_count(); i++) {
            const pcw_status_t st = pcw_params_set(p, i, arr[i]);
            if (st != PCW_OK) {
                return st;
            }
        }
    }
    return pcw_params_validate(p, NULL);
}

static pcw_status_t load_kin(const float *arr, const float phi[4], pcw_params_t *p, pcw_kin_t *k)
{
    pcw_status_t st = load(arr, p);
    if (st != PCW_OK) {
        return st;
    }
    return pcw_kin_update(k, p, phi);
}

static bool scheme_ok(int s)
{
    return s >= 0 && s < PCW_DIST_SCHEME_COUNT;
}

int pcw_ffi_params_count(void)
{
    return (int)pcw_params_count();
}

int pcw_ffi_params_describe(int index, const char **name, const char **unit, float *min, float *max,
                            float *def)
{
    if (index < 0) {
        return PCW_ERR_ARG;
    }
    pcw_param_desc_t d;
    TRY(pcw_params_describe((size_t)index, &d));
    if (name) *name = d.name;
    if (unit) *unit = d.unit;
    if (min) *min = d.min;
    if (max) *max = d.max;
    if (def) *def = d.def;
    return PCW_OK;
}

int pcw_ffi_params_default(float *out)
{
    if (out == NULL) {
        return PCW_ERR_ARG;
    }
    pcw_params_t p;
    pcw_params_default(&p);
    for (size_t i = 0; i < pcw_params_count(); i++) {
        TRY(pcw_params_get(&p, i, &out[i]));
    }
    return PCW_OK;
}

/* Address of parameter `index` inside *p, found by a legal probe write (the descriptor table
 * keeps offsets private to the core; the FFI must not need a raw setter from the firmware). */
static float *param_slot(pcw_params_t *p, size_t index)
{
    pcw_param_desc_t d;
    if (pcw_params_describe(index, &d) != PCW_OK) {
        return NULL;
    }
    pcw_params_t q = *p;
    float cur = 0.0f;
    (void)pcw_params_get(p, index, &cur);
    (void)pcw_params_set(&q, index, cur == d.min ? d.max : d.min);
    for (size_t off = 0; off < sizeof(q); off += sizeof(float)) {
        if (memcmp((unsigned char *)p + off, (unsigned char *)&q + off, sizeof(float)) != 0) {
            return (float *)(void *)((unsigned char *)p + off);
        }
    }
    return NULL;
}

int pcw_ffi_params_validate(const float *params, const char **reason)
{
    if (params == NULL) {
        return PCW_ERR_ARG;
    }
    /* raw copy, bypassing set()'s range checks, so that validate() names the bad field */
    pcw_params_t p;
    pcw_params_default(&p);
    for (size_t i = 0; i < pcw_params_count(); i++) {
        float *slot = param_slot(&p, i);
        if (slot == NULL) {
            return PCW_ERR_ARG;
        }
        memcpy(slot, &params[i], sizeof(float));
    }
    return (int)pcw_params_validate(&p, reason);
}

int pcw_ffi_torque_limits(const float *params, float t_lim[8])
{
    pcw_params_t p;
    if (t_lim == NULL) return PCW_ERR_ARG;
    TRY(load(params, &p));
    pcw_params_torque_limits(&p, t_lim);
    return PCW_OK;
}

int pcw_ffi_kin(const float *params, const float phi[4], float J_I[24], float J_F[24], float A[24],
                float B[64])
{
    pcw_params_t p;
    pcw_kin_t k;
    if (phi == NULL) return PCW_ERR_ARG;
    TRY(load_kin(params, phi, &p, &k));
    if (J_I) memcpy(J_I, &k.J_I.m[0][0], 24 * sizeof(float));
    if (J_F) memcpy(J_F, &k.J_F.m[0][0], 24 * sizeof(float));
    if (A) memcpy(A, &k.A.m[0][0], 24 * sizeof(float));
    if (B) {
        pcw_mat8_t d;
        pcw_blk8_to_mat8(&k.B, &d);
        memcpy(B, &d.m[0][0], 64 * sizeof(float));
    }
    return PCW_OK;
}

int pcw_ffi_wheel_jacobian(const float *params, int wheel, float phi, float J[9])
{
    pcw_params_t p;
    pcw_mat3_t j;
    if (wheel < 0 || J == NULL) return PCW_ERR_ARG;
    TRY(load(params, &p));
    TRY(pcw_kin_wheel_jacobian(&p, (size_t)wheel, phi, &j));
    memcpy(J, &j.m[0][0], sizeof(j.m));
    return PCW_OK;
}

int pcw_ffi_contact_point(const float *params, int wheel, float phi, float pc[2])
{
    pcw_params_t p;
    if (wheel < 0) return PCW_ERR_ARG;
    TRY(load(params, &p));
    return (int)pcw_kin_contact_point(&p, (size_t)wheel, phi, pc);
}

int pcw_ffi_joint_rates(const float *params, const float phi[4], const float twist[3], float qa_dot[8],
                        float sigma_dot[4])
{
    pcw_params_t p;
    pcw_kin_t k;
    if (phi == NULL || twist == NULL) return PCW_ERR_ARG;
    TRY(load_kin(params, phi, &p, &k));
    const pcw_vec3_t x = {{twist[0], twist[1], twist[2]}};
    return (int)pcw_kin_joint_rates(&k, &x, qa_dot, sigma_dot);
}

int pcw_ffi_twist(const float *params, const float phi[4], const float qa_dot[8], float twist[3])
{
    pcw_params_t p;
    pcw_kin_t k;
    pcw_vec3_t x;
    if (phi == NULL || twist == NULL) return PCW_ERR_ARG;
    TRY(load_kin(params, phi, &p, &k));
    TRY(pcw_kin_twist(&k, qa_dot, &x));
    memcpy(twist, x.v, sizeof(x.v));
    return PCW_OK;
}

int pcw_ffi_slip(const float *params, const float phi[4], const float qa_dot[8], float e[8], float slip[4])
{
    pcw_params_t p;
    pcw_kin_t k;
    if (phi == NULL) return PCW_ERR_ARG;
    TRY(load_kin(params, phi, &p, &k));
    return (int)pcw_kin_slip_residual(&k, qa_dot, e, slip);
}

int pcw_ffi_odom_step(float pose[3], const float twist[3], float dt)
{
    if (pose == NULL || twist == NULL) return PCW_ERR_ARG;
    pcw_vec3_t ps = {{pose[0], pose[1], pose[2]}};
    const pcw_vec3_t x = {{twist[0], twist[1], twist[2]}};
    TRY(pcw_kin_odom_step(&ps, &x, dt));
    memcpy(pose, ps.v, sizeof(ps.v));
    return PCW_OK;
}

int pcw_ffi_chain_mass(const float *params, float phi, float M[9])
{
    pcw_params_t p;
    pcw_mat3_t m;
    if (M == NULL) return PCW_ERR_ARG;
    TRY(load(params, &p));
    TRY(pcw_dyn_chain_mass(&p, phi, &m));
    memcpy(M, &m.m[0][0], sizeof(m.m));
    return PCW_OK;
}

int pcw_ffi_lambda_i(const float *params, int wheel, float phi, float L[9])
{
    pcw_params_t p;
    pcw_mat3_t l;
    if (wheel < 0 || L == NULL) return PCW_ERR_ARG;
    TRY(load(params, &p));
    TRY(pcw_dyn_lambda_i(&p, (size_t)wheel, phi, &l));
    memcpy(L, &l.m[0][0], sizeof(l.m));
    return PCW_OK;
}

int pcw_ffi_lambda_chain_sum(const float *params, const float phi[4], float L[9])
{
    pcw_params_t p;
    pcw_mat3_t l;
    if (L == NULL) return PCW_ERR_ARG;
    TRY(load(params, &p));
    TRY(pcw_dyn_lambda_chain_sum(&p, phi, &l));
    memcpy(L, &l.m[0][0], sizeof(l.m));
    return PCW_OK;
}

int pcw_ffi_actuated_mass(const float *params, const float phi[4], float Ma[64])
{
    pcw_params_t p;
    pcw_blk8_t ma;
    pcw_mat8_t d;
    if (Ma == NULL) return PCW_ERR_ARG;
    TRY(load(params, &p));
    TRY(pcw_dyn_actuated_mass(&p, phi, &ma));
    pcw_blk8_to_mat8(&ma, &d);
    memcpy(Ma, &d.m[0][0], sizeof(d.m));
    return PCW_OK;
}

int pcw_ffi_bodies(const float *params, const float phi[4], float *out)
{
    pcw_params_t p;
    pcw_kin_t k;
    pcw_dyn_body_t b[PCW_DYN_NUM_BODIES];
    if (phi == NULL || out == NULL) return PCW_ERR_ARG;
    TRY(load_kin(params, phi, &p, &k));
    TRY(pcw_dyn_bodies(&p, &k, b));
    for (size_t i = 0; i < PCW_DYN_NUM_BODIES; i++) {
        float *o = out + i * PCW_FFI_BODY_STRIDE;
        o[0] = (float)b[i].kind;
        o[1] = (float)b[i].wheel;
        o[2] = b[i].mass;
        o[3] = b[i].izz;
        o[4] = b[i].ispin;
        memcpy(o + 5, b[i].pos, 2 * sizeof(float));
        memcpy(o + 7, b[i].jv, 6 * sizeof(float));
        memcpy(o + 13, b[i].jw, 3 * sizeof(float));
        memcpy(o + 16, b[i].js, 3 * sizeof(float));
        memcpy(o + 19, b[i].djv, 6 * sizeof(float));
        memcpy(o + 25, b[i].djw, 3 * sizeof(float));
        memcpy(o + 28, b[i].djs, 3 * sizeof(float));
    }
    return PCW_OK;
}

int pcw_ffi_model(const float *params, const float phi[4], const float twist[3], float payload,
                  float Lambda[9], float mu[3], float F_res[3], float qa_dot[8], float sigma_dot[4])
{
    pcw_params_t p;
    pcw_kin_t k;
    if (phi == NULL || twist == NULL) return PCW_ERR_ARG;
    TRY(load(params, &p));
    if (!isfinite(payload)) {
        return PCW_ERR_NONFINITE;
    }
    if (payload >= 0.0f) {
        size_t idx;
        TRY(pcw_params_find("payload_mass", &idx));
        TRY(pcw_params_set(&p, idx, payload));
        TRY(pcw_params_validate(&p, NULL));
    }
    TRY(pcw_kin_update(&k, &p, phi));
    const pcw_vec3_t x = {{twist[0], twist[1], twist[2]}};
    pcw_mat3_t lam;
    pcw_vec3_t m, f;
    float qd[8], sd[4];
    TRY(pcw_dyn_model(&p, &k, &x, &lam, &m));
    TRY(pcw_kin_joint_rates(&k, &x, qd, sd));
    TRY(pcw_ground_fres(&p, &k, qd, sd, &f));
    if (Lambda) memcpy(Lambda, &lam.m[0][0], sizeof(lam.m));
    if (mu) memcpy(mu, m.v, sizeof(m.v));
    if (F_res) memcpy(F_res, f.v, sizeof(f.v));
    if (qa_dot) memcpy(qa_dot, qd, sizeof(qd));
    if (sigma_dot) memcpy(sigma_dot, sd, sizeof(sd));
    return PCW_OK;
}

int pcw_ffi_ground_coeffs(const float *params, float out[5])
{
    pcw_params_t p;
    pcw_ground_coeffs_t c;
    if (out == NULL) return PCW_ERR_ARG;
    TRY(load(params, &p));
    TRY(pcw_ground_coeffs(&p, &c));
    out[0] = c.q;
    out[1] = c.p;
    out[2] = c.f_r;
    out[3] = c.m_r;
    out[4] = c.m_t;
    return PCW_OK;
}

int pcw_ffi_fres(const float *params, const float phi[4], const float qa_dot[8], const float sigma_dot[4],
                 float eps_roll, float eps_twist, int form, float F[3])
{
    pcw_params_t p;
    pcw_kin_t k;
    pcw_vec3_t f;
    if (phi == NULL || F == NULL || (form != 0 && form != 1)) return PCW_ERR_ARG;
    TRY(load_kin(params, phi, &p, &k));
    const float er = eps_roll < 0.0f ? p.eps_roll : eps_roll;
    const float et = eps_twist < 0.0f ? p.eps_twist : eps_twist;
    if (form == 0) {
        TRY(pcw_ground_fres_eps(&p, &k, qa_dot, sigma_dot, er, et, &f));
    } else {
        TRY(pcw_ground_fres_eq11(&p, &k, qa_dot, sigma_dot, er, et, &f));
    }
    memcpy(F, f.v, sizeof(f.v));
    return PCW_OK;
}

int pcw_ffi_joint_resistance(const float *params, const float qa_dot[8], const float sigma_dot[4],
                             float eps_roll, float eps_twist, float tau[8])
{
    pcw_params_t p;
    TRY(load(params, &p));
    const float er = eps_roll < 0.0f ? p.eps_roll : eps_roll;
    const float et = eps_twist < 0.0f ? p.eps_twist : eps_twist;
    return (int)pcw_ground_joint_resistance(&p, qa_dot, sigma_dot, er, et, tau);
}

int pcw_ffi_eq12_limits(const float *params, float lim[8])
{
    pcw_params_t p;
    TRY(load(params, &p));
    return (int)pcw_nonslip_eq12_limits(&p, lim);
}

int pcw_ffi_eq12_check(const float *params, const float gamma[8], float margin, int *violations)
{
    pcw_params_t p;
    uint8_t v = 0;
    if (violations == NULL) return PCW_ERR_ARG;
    TRY(load(params, &p));
    TRY(pcw_nonslip_eq12_check(&p, gamma, margin, &v));
    *violations = v;
    return PCW_OK;
}

int pcw_ffi_circle_check(const float *params, const float gamma[8], float margin, float util[4],
                         int *violations)
{
    pcw_params_t p;
    uint8_t v = 0;
    if (violations == NULL) return PCW_ERR_ARG;
    TRY(load(params, &p));
    TRY(pcw_nonslip_circle_check(&p, gamma, margin, util, &v));
    *violations = v;
    return PCW_OK;
}

int pcw_ffi_eq14_bound(const float *params, int wheel, float phi, const float mres[2], float out[3])
{
    pcw_params_t p;
    pcw_vec3_t b;
    if (wheel < 0 || out == NULL) return PCW_ERR_ARG;
    TRY(load(params, &p));
    TRY(pcw_nonslip_eq14_bound(&p, (size_t)wheel, phi, mres, &b));
    memcpy(out, b.v, sizeof(b.v));
    return PCW_OK;
}

int pcw_ffi_accel_check(const float *params, const float acc[2], float margin, int *ok)
{
    pcw_params_t p;
    bool b = false;
    if (ok == NULL) return PCW_ERR_ARG;
    TRY(load(params, &p));
    TRY(pcw_nonslip_accel_check(&p, acc, margin, &b));
    *ok = b ? 1 : 0;
    return PCW_OK;
}

int pcw_ffi_particular(const float *params, const float phi[4], int scheme, const float F[3], float gp[8])
{
    pcw_params_t p;
    pcw_kin_t k;
    pcw_vec8_t g;
    if (!scheme_ok(scheme) || F == NULL || gp == NULL || phi == NULL) return PCW_ERR_ARG;
    TRY(load_kin(params, phi, &p, &k));
    const pcw_vec3_t f = {{F[0], F[1], F[2]}};
    TRY(pcw_dist_particular(&k, (pcw_dist_scheme_t)scheme, &f, &g));
    memcpy(gp, g.v, sizeof(g.v));
    return PCW_OK;
}

int pcw_ffi_projector(const float *params, const float phi[4], int scheme, float N[64])
{
    pcw_params_t p;
    pcw_kin_t k;
    pcw_blk8_t ma;
    pcw_mat8_t n;
    if (!scheme_ok(scheme) || N == NULL || phi == NULL) return PCW_ERR_ARG;
    TRY(load_kin(params, phi, &p, &k));
    TRY(pcw_dyn_actuated_mass(&p, phi, &ma));
    TRY(pcw_dist_projector(&k, (pcw_dist_scheme_t)scheme, &ma, p.eq28_tol, &n));
    memcpy(N, &n.m[0][0], sizeof(n.m));
    return PCW_OK;
}

static void copy_out(const pcw_dist_out_t *o, float gamma[8], int *limited, int *flags, float *delivered)
{
    if (gamma) memcpy(gamma, o->gamma, sizeof(o->gamma));
    if (limited) *limited = o->limited;
    if (flags) *flags = o->flags;
    if (delivered) *delivered = o->delivered;
}

int pcw_ffi_redistribute(const float gp[8], const float N[64], const float t_lim[8], float reg_fraction,
                         float gamma[8], int *limited, int *flags, int *passes, float *delivered)
{
    if (gp == NULL || N == NULL) return PCW_ERR_ARG;
    pcw_vec8_t g;
    pcw_mat8_t n;
    pcw_dist_out_t o;
    memcpy(g.v, gp, sizeof(g.v));
    memcpy(&n.m[0][0], N, sizeof(n.m));
    TRY(pcw_dist_redistribute(&g, &n, t_lim, reg_fraction, &o));
    copy_out(&o, gamma, limited, flags, delivered);
    if (passes) *passes = o.passes;
    return PCW_OK;
}

int pcw_ffi_alloc(const float *params, const float phi[4], const float F[3], int scheme, int limits,
                  int redistribution, const float *t_lim, int circle, float backoff, float gamma[8], int *limited,
                  int *flags, float *delivered, float achieved[3], int *limit_reason, int *passes)
{
    pcw_params_t p;
    pcw_kin_t k;
    pcw_blk8_t ma;
    pcw_dist_config_t cfg;
    pcw_dist_out_t o;
    if (!scheme_ok(scheme) || F == NULL || phi == NULL || redistribution < -1 || redistribution > 1 ||
        circle < -1 || circle > 1) {
        return PCW_ERR_ARG;
    }
    TRY(load_kin(params, phi, &p, &k));
    TRY(pcw_dyn_actuated_mass(&p, phi, &ma));
    float q[4];
    TRY(pcw_ground_wheel_loads(&p, &k, NULL, q)); /* static loads at these contacts */
    cfg.scheme = (pcw_dist_scheme_t)scheme;
    cfg.limits = limits != 0;
    cfg.redistribution = redistribution < 0 ? (p.redistribution != 0.0f ? PCW_DIST_REDIST_PAPER : PCW_DIST_REDIST_EXACT)
                                            : (pcw_dist_redist_t)redistribution;
    TRY(pcw_nonslip_limits(&p, q, &cfg.lim));
    if (t_lim != NULL) {
        /* an explicit box: exactly these limits, the circle only when asked for */
        memcpy(cfg.lim.t_lim, t_lim, sizeof(cfg.lim.t_lim));
        for (size_t j = 0; j < 8; j++) {
            cfg.lim.reason[j] = PCW_DIST_REASON_ACTUATOR;
        }
        cfg.lim.circle = circle == 1;
        cfg.lim.backoff = 0.0f; /* the strict problem, checkable against a box solver */
    } else if (circle >= 0) {
        cfg.lim.circle = circle == 1;
    }
    if (backoff >= 0.0f) {
        cfg.lim.backoff = backoff;
    }
    cfg.reg_fraction = p.reg_fraction;
    cfg.eq28_tol = p.eq28_tol;
    const pcw_vec3_t f = {{F[0], F[1], F[2]}};
    const pcw_status_t st = pcw_dist_solve(&k, &ma, &cfg, &f, NULL, &o);
    copy_out(&o, gamma, limited, flags, delivered); /* flags carry EQ28_SINGULAR on error */
    if (achieved) memcpy(achieved, o.achieved.v, sizeof(o.achieved.v));
    if (limit_reason) *limit_reason = o.limit_reason;
    if (passes) *passes = o.passes;
    return (int)st;
}

int pcw_ffi_warm_size(void)
{
    return (int)sizeof(pcw_dist_warm_t);
}

int pcw_ffi_exact(const float J_I[24], const float gp[8], const float F[3], const float t_lim[8],
                  const int reason[8], int circle, const float circle_force[4], float r, float b,
                  float backoff, void *warm, float gamma[8], int *limited, int *flags, float *delivered,
                  int *limit_reason, int *passes)
{
    if (J_I == NULL || gp == NULL || F == NULL || t_lim == NULL) return PCW_ERR_ARG;
    pcw_mat8x3_t j;
    pcw_vec8_t g;
    pcw_dist_limits_t lim;
    pcw_dist_out_t o;
    memcpy(&j.m[0][0], J_I, sizeof(j.m));
    memcpy(g.v, gp, sizeof(g.v));
    memcpy(lim.t_lim, t_lim, sizeof(lim.t_lim));
    for (size_t a = 0; a < 8; a++) {
        const int rs = reason != NULL ? reason[a] : (int)PCW_DIST_REASON_ACTUATOR;
        if (rs < 0 || rs > 3) return PCW_ERR_RANGE;
        lim.reason[a] = (uint8_t)rs;
    }
    lim.circle = circle != 0;
    for (size_t i = 0; i < 4; i++) {
        lim.circle_force[i] = circle_force != NULL ? circle_force[i] : 1.0f;
    }
    lim.r = r;
    lim.b = b;
    lim.backoff = backoff;
    const pcw_vec3_t f = {{F[0], F[1], F[2]}};
    TRY(pcw_dist_exact(&j, &g, &f, &lim, (pcw_dist_warm_t *)warm, &o));
    copy_out(&o, gamma, limited, flags, delivered);
    if (limit_reason) *limit_reason = o.limit_reason;
    if (passes) *passes = o.passes;
    return PCW_OK;
}

int pcw_ffi_max_fraction(const float J_I[24], const float F[3], const float t_lim[8], float *alpha)
{
    if (J_I == NULL || F == NULL || t_lim == NULL || alpha == NULL) return PCW_ERR_ARG;
    pcw_mat8x3_t j;
    memcpy(&j.m[0][0], J_I, sizeof(j.m));
    const pcw_vec3_t f = {{F[0], F[1], F[2]}};
    return (int)pcw_dist_max_fraction(&j, &f, t_lim, alpha);
}

int pcw_ffi_wheel_loads(const float *params, const float phi[4], const float acc[2], float q[4])
{
    pcw_params_t p;
    pcw_kin_t k;
    if (phi == NULL || q == NULL) return PCW_ERR_ARG;
    TRY(load_kin(params, phi, &p, &k));
    return (int)pcw_ground_wheel_loads(&p, &k, acc, q);
}

int pcw_ffi_nonslip_limits(const float *params, const float q[4], float t_lim[8], int reason[8],
                           float circle_force[4], int *circle)
{
    pcw_params_t p;
    pcw_dist_limits_t lim;
    TRY(load(params, &p));
    TRY(pcw_nonslip_limits(&p, q, &lim));
    if (t_lim) memcpy(t_lim, lim.t_lim, sizeof(lim.t_lim));
    if (reason) {
        for (size_t j = 0; j < 8; j++) reason[j] = lim.reason[j];
    }
    if (circle_force) memcpy(circle_force, lim.circle_force, sizeof(lim.circle_force));
    if (circle) *circle = lim.circle ? 1 : 0;
    return PCW_OK;
}

void pcw_ffi_traj_profile(float tau, float out[4])
{
    if (out != NULL) {
        pcw_traj_profile(tau, &out[0], &out[1], &out[2], &out[3]);
    }
}

int pcw_ffi_traj_eval(const float start[3], const float goal[3], float duration, float t, float x[3],
                      float xd[3], float xdd[3])
{
    if (start == NULL || goal == NULL) return PCW_ERR_ARG;
    pcw_traj_t tr;
    const pcw_vec3_t a = {{start[0], start[1], start[2]}}, b = {{goal[0], goal[1], goal[2]}};
    pcw_vec3_t vx, vv, va;
    TRY(pcw_traj_init(&tr, &a, &b, duration));
    TRY(pcw_traj_eval(&tr, t, &vx, &vv, &va));
    if (x) memcpy(x, vx.v, sizeof(vx.v));
    if (xd) memcpy(xd, vv.v, sizeof(vv.v));
    if (xdd) memcpy(xdd, va.v, sizeof(va.v));
    return PCW_OK;
}

int pcw_ffi_traj_check(const float *params, int scheme, const float start[3], const float goal[3],
                       const float phi0[4], float duration, int *passed, int *fail, float *worst_util)
{
    pcw_params_t p;
    if (!scheme_ok(scheme) || start == NULL || goal == NULL || passed == NULL) return PCW_ERR_ARG;
    TRY(load(params, &p));
    const pcw_vec3_t a = {{start[0], start[1], start[2]}}, b = {{goal[0], goal[1], goal[2]}};
    bool ok = false;
    pcw_traj_fail_t f = PCW_TRAJ_FAIL_NONE;
    float u = 0.0f;
    TRY(pcw_traj_check_duration(&p, (pcw_dist_scheme_t)scheme, &a, &b, phi0, duration, &ok, &f, &u));
    *passed = ok ? 1 : 0;
    if (fail) *fail = (int)f;
    if (worst_util) *worst_util = u;
    return PCW_OK;
}

int pcw_ffi_traj_plan(const float *params, int scheme, const float start[3], const float goal[3],
                      const float phi0[4], int request, float t_request, int *outcome, float *duration,
                      int *candidates, int *iterations)
{
    pcw_params_t p;
    if (!scheme_ok(scheme) || start == NULL || goal == NULL || outcome == NULL || duration == NULL) {
        return PCW_ERR_ARG;
    }
    TRY(load(params, &p));
    const pcw_vec3_t a = {{start[0], start[1], start[2]}}, b = {{goal[0], goal[1], goal[2]}};
    pcw_traj_planner_t pl;
    memset(&pl, 0, sizeof(pl));
    TRY(pcw_traj_plan_begin(&pl, &p, (pcw_dist_scheme_t)scheme, &a, &b, phi0, (pcw_traj_request_t)request,
                            t_request));
    bool done = false;
    while (!done) {
        TRY(pcw_traj_plan_iterate(&pl, &done));
    }
    pcw_traj_plan_result_t r;
    TRY(pcw_traj_plan_result(&pl, &r));
    *outcome = (int)r.outcome;
    *duration = r.traj.duration;
    if (candidates) *candidates = (int)r.candidates;
    if (iterations) *iterations = (int)r.iterations;
    return PCW_OK;
}

/* The time-optimal plan alone (pcw_topp.h): status of the plan in *fail (pcw_topp_fail_t), the
 * grid (n points, at most PCW_TOPP_N: s, t, v and phi[4] per point) and the work (units, LP
 * iterations). Arrays may be NULL. */
int pcw_ffi_topp_plan(const float *params, const float start[3], const float goal[3], const float phi0[4],
                      int *fail, int *n, float *s, float *t, float *v, float *phi, int *units, int *lp_iters)
{
    static pcw_topp_t tp; /* 12 KB; the FFI is single-threaded per process */
    pcw_params_t p;
    if (start == NULL || goal == NULL || phi0 == NULL || fail == NULL || n == NULL) {
        return PCW_ERR_ARG;
    }
    TRY(load(params, &p));
    const pcw_vec3_t a = {{start[0], start[1], start[2]}}, b = {{goal[0], goal[1], goal[2]}};
    TRY(pcw_topp_begin(&tp, &p, &a, &b, phi0));
    bool done = false;
    while (!done) {
        TRY(pcw_topp_iterate(&tp, PCW_TOPP_BUDGET, &done));
    }
    *fail = (int)tp.fail;
    *n = (tp.phase == PCW_TOPP_PHASE_DONE) ? (int)tp.prof.n : 0;
    for (int i = 0; i < *n; i++) {
        if (s) s[i] = tp.prof.s[i];
        if (t) t[i] = tp.prof.t[i];
        if (v) v[i] = tp.prof.v[i];
        if (phi) memcpy(&phi[4 * i], tp.phi[i], 4 * sizeof(float));
    }
    if (units) *units = (int)tp.units;
    if (lp_iters) *lp_iters = (int)tp.lp_iterations;
    return PCW_OK;
}

int pcw_ffi_topp_max_points(void)
{
    return PCW_TOPP_N;
}

int pcw_ffi_ctrl_state_size(void)
{
    return (int)sizeof(pcw_ctrl_state_t);
}

int pcw_ffi_ctrl_init(void *state)
{
    return (int)pcw_ctrl_init((pcw_ctrl_state_t *)state);
}

int pcw_ffi_ctrl_set_pose(void *state, const float pose[3])
{
    if (pose == NULL) return PCW_ERR_ARG;
    const pcw_vec3_t ps = {{pose[0], pose[1], pose[2]}};
    return (int)pcw_ctrl_set_pose((pcw_ctrl_state_t *)state, &ps);
}

int pcw_ffi_ctrl_reset_integral(void *state)
{
    return (int)pcw_ctrl_reset_integral((pcw_ctrl_state_t *)state);
}

int pcw_ffi_ctrl_step(void *state, const float *params, const float q[8], const float qd[8],
                      const float ref[9], int scheme, int compensation, int limits, float dt,
                      float out[PCW_FFI_CTRL_OUT_LEN], int iout[PCW_FFI_CTRL_IOUT_LEN])
{
    pcw_params_t p;
    if (state == NULL || q == NULL || qd == NULL || ref == NULL || out == NULL || iout == NULL ||
        !scheme_ok(scheme)) {
        return PCW_ERR_ARG;
    }
    TRY(load(params, &p));
    pcw_ctrl_joints_t js;
    memcpy(js.q, q, sizeof(js.q));
    memcpy(js.qd, qd, sizeof(js.qd));
    pcw_ctrl_ref_t r;
    memcpy(r.x.v, ref, 3 * sizeof(float));
    memcpy(r.xd.v, ref + 3, 3 * sizeof(float));
    memcpy(r.xdd.v, ref + 6, 3 * sizeof(float));
    const pcw_ctrl_mode_t mode = {(pcw_dist_scheme_t)scheme, compensation != 0, limits != 0};
    pcw_ctrl_out_t o;
    const pcw_status_t st = pcw_ctrl_step((pcw_ctrl_state_t *)state, &p, &js, &r, &mode, dt, &o);
    memcpy(out, o.gamma, 8 * sizeof(float));
    out[8] = o.delivered;
    memcpy(out + 9, o.achieved.v, 3 * sizeof(float));
    memcpy(out + 12, o.f_star.v, 3 * sizeof(float));
    memcpy(out + 15, o.f_comp.v, 3 * sizeof(float));
    memcpy(out + 18, o.pose.v, 3 * sizeof(float));
    memcpy(out + 21, o.twist.v, 3 * sizeof(float));
    memcpy(out + 24, o.e_p.v, 3 * sizeof(float));
    memcpy(out + 27, o.slip_residual, 8 * sizeof(float));
    memcpy(out + 35, o.slip, 4 * sizeof(float));
    memcpy(out + 39, o.wheel_load, 4 * sizeof(float));
    memcpy(out + 43, o.t_lim, 8 * sizeof(float));
    iout[0] = o.limited;
    iout[1] = o.flags;
    iout[2] = o.slip_mask;
    iout[3] = o.limit_reason;
    return (int)st;
}

int pcw_ffi_ctrl_get(const void *state, float pose[3], float integral[3])
{
    if (state == NULL) return PCW_ERR_ARG;
    const pcw_ctrl_state_t *s = (const pcw_ctrl_state_t *)state;
    if (pose) memcpy(pose, s->pose.v, sizeof(s->pose.v));
    if (integral) memcpy(integral, s->integral.v, sizeof(s->integral.v));
    return PCW_OK;
}
