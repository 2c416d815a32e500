/*
 * test_vectors_m4.c - the core against the numpy reference's golden vectors, on the Cortex-M4F.
 *
 * The vectors and their tolerances come from tests/target/gen_vectors.py (pcwsim.reference,
 * float64): J_I and J_F, Lambda* and mu* (body by body), F_res, and the torques of MTN and MIFDC
 * with the torque-limit redistribution (gamma, limited mask, flags, delivered fraction).
 * Each quantity is compared as |c - ref| <= TOL * scale, scale = the largest magnitude of the
 * reference quantity in that case (with a floor), so one tolerance per quantity holds for small
 * and large entries alike.
 */
#include <math.h>

#include "pcw/pcw_dist.h"
#include "pcw/pcw_dyn.h"
#include "pcw/pcw_ground.h"
#include "pcw/pcw_kin.h"
#include "pcw/pcw_params.h"
#include "semihost.h"
#include "tgt_check.h"
#include "tgt_vectors.h"

static float max_abs(const float *x, size_t n, float floor_value)
{
    float m = floor_value;
    for (size_t i = 0; i < n; ++i) {
        m = fabsf(x[i]) > m ? fabsf(x[i]) : m;
    }
    return m;
}

/* The largest error seen per quantity, as a fraction of its tolerance (printed at the end). */
#define N_WORST 12u
static const char *s_worst_name[N_WORST];
static float s_worst[N_WORST];

static void note_worst(const char *what, float ratio)
{
    for (size_t i = 0; i < N_WORST; ++i) {
        if (s_worst_name[i] == what || s_worst_name[i] == NULL) {
            s_worst_name[i] = what;
            s_worst[i] = ratio > s_worst[i] ? ratio : s_worst[i];
            return;
        }
    }
}

static void near_n(const char *what, const float *got, const float *want, size_t n, float rtol,
                   float floor_value)
{
    const float tol = rtol * max_abs(want, n, floor_value);
    for (size_t i = 0; i < n; ++i) {
        tgt_check_near(what, got[i], want[i], tol);
        note_worst(what, fabsf(got[i] - want[i]) / tol);
    }
}

void tgt_run_vectors(const pcw_params_t *p)
{
    static const float t_lim_ref[8] = TGT_T_LIM;
    float t_lim[8];
    pcw_params_torque_limits(p, t_lim);
    near_n("vectors: T_lim (same parameters as the reference)", t_lim, t_lim_ref, 8u, 1e-6f,
           1.0f);
    static const pcw_dist_scheme_t schemes[2] = {PCW_DIST_SCHEME_MTN, PCW_DIST_SCHEME_MIFDC};
    for (size_t c = 0; c < TGT_VEC_COUNT; ++c) {
        const tgt_vec_t *v = &tgt_vectors[c];
        pcw_kin_t k;
        tgt_check_status("vectors: pcw_kin_update", pcw_kin_update(&k, p, v->phi));
        near_n("vectors: J_I", &k.J_I.m[0][0], &v->ji[0][0], 24u, TGT_TOL_KIN, 1.0f);
        near_n("vectors: J_F", &k.J_F.m[0][0], &v->jf[0][0], 24u, TGT_TOL_KIN, 0.01f);

        const pcw_vec3_t xdot = {{v->xdot[0], v->xdot[1], v->xdot[2]}};
        pcw_mat3_t lam;
        pcw_vec3_t mu;
        tgt_check_status("vectors: pcw_dyn_model", pcw_dyn_model(p, &k, &xdot, &lam, &mu));
        near_n("vectors: Lambda*", &lam.m[0][0], &v->lam[0][0], 9u, TGT_TOL_DYN, 1.0f);
        near_n("vectors: mu*", mu.v, v->mu, 3u, TGT_TOL_DYN,
               0.01f * max_abs(&v->lam[0][0], 9u, 1.0f));

        float qa_dot[8], sigma_dot[4];
        tgt_check_status("vectors: pcw_kin_joint_rates",
                         pcw_kin_joint_rates(&k, &xdot, qa_dot, sigma_dot));
        pcw_vec3_t fres;
        tgt_check_status("vectors: pcw_ground_fres",
                         pcw_ground_fres(p, &k, qa_dot, sigma_dot, &fres));
        near_n("vectors: F_res", fres.v, v->fres, 3u, TGT_TOL_RES, 1.0f);

        const pcw_vec3_t f = {{v->f[0], v->f[1], v->f[2]}};
        for (size_t s = 0; s < 2u; ++s) {
            pcw_dist_config_t cfg = {0};
            cfg.scheme = schemes[s];
            cfg.limits = true;
            cfg.reg_fraction = p->reg_fraction;
            cfg.eq28_tol = p->eq28_tol;
            for (size_t j = 0; j < 8u; ++j) {
                cfg.t_lim[j] = t_lim[j];
            }
            pcw_dist_out_t out;
            tgt_check_status("vectors: pcw_dist_solve", pcw_dist_solve(&k, NULL, &cfg, &f, &out));
            near_n(s == 0u ? "vectors: gamma MTN" : "vectors: gamma MIFDC", out.gamma,
                   v->gamma[s], 8u, TGT_TOL_DIST, 1.0f);
            tgt_check_true(s == 0u ? "vectors: limited mask MTN" : "vectors: limited mask MIFDC",
                           out.limited == v->limited[s]);
            tgt_check_true(s == 0u ? "vectors: flags MTN" : "vectors: flags MIFDC",
                           (out.flags & (PCW_DIST_FLAG_SCALED | PCW_DIST_FLAG_INFEASIBLE)) ==
                               v->flags[s]);
            tgt_check_near("vectors: delivered", out.delivered, v->delivered[s], TGT_TOL_DIST);
        }
    }
    sh_puts("vectors: ");
    sh_put_u32(TGT_VEC_COUNT);
    sh_puts(" cases; largest error as a fraction of its tolerance:\n");
    for (size_t i = 0; i < N_WORST && s_worst_name[i] != NULL; ++i) {
        sh_puts("  ");
        sh_puts(s_worst_name[i]);
        sh_puts(" ");
        sh_put_f32(s_worst[i]);
        sh_puts("\n");
    }
}
