/*
 * test_ref_vectors_m4.c - the core against the reference's shared golden vectors
 * (`python -m pcwsim.reference.vectors`, format 1, the same file the host cmocka tests use), on the
 * Cortex-M4F in QEMU. The comparison rule is the one documented in
 * host_sim/pcwsim/reference/vectors.py: |c - e| <= tol * (max |e| + floor) over each array, with
 * floor = PCW_VEC_FLOOR_MU for mu* and F_res, 1e-3 for joint rates, 0 otherwise; status, limited,
 * flags and passes must be equal.
 */
#include <math.h>
#include <string.h>

#include "pcw/pcw_dist.h"
#include "pcw/pcw_dyn.h"
#include "pcw/pcw_ground.h"
#include "pcw/pcw_kin.h"
#include "pcw/pcw_nonslip.h"
#include "pcw/pcw_params.h"
#include "pcw_vectors.h"
#include "semihost.h"
#include "tgt_check.h"

#if PCW_VEC_FORMAT != 2
#error "pcw_vectors.h: unknown format (this test reads format 2)"
#endif

static void rule(const char *what, const float *got, const float *want, size_t n, float tol,
                 float floor_value)
{
    float m = 0.0f;
    for (size_t i = 0; i < n; ++i) {
        m = fabsf(want[i]) > m ? fabsf(want[i]) : m;
    }
    for (size_t i = 0; i < n; ++i) {
        tgt_check_near(what, got[i], want[i], tol * (m + floor_value));
    }
}

static void model_family(const pcw_params_t *p0)
{
    for (size_t c = 0; c < PCW_VEC_MODEL_COUNT; ++c) {
        const pcw_vec_model_t *v = &pcw_vec_model[c];
        pcw_params_t p = *p0;
        p.payload_mass = v->payload;
        pcw_kin_t k;
        tgt_check_status("ref model: pcw_kin_update", pcw_kin_update(&k, &p, v->phi));
        rule("ref model: J_I", &k.J_I.m[0][0], &v->J_I[0][0], 24u, PCW_VEC_TOL_KIN, 0.0f);
        rule("ref model: J_F", &k.J_F.m[0][0], &v->J_F[0][0], 24u, PCW_VEC_TOL_KIN, 0.0f);
        const pcw_vec3_t xdot = {{v->twist[0], v->twist[1], v->twist[2]}};
        float qa_dot[8], sigma_dot[4];
        tgt_check_status("ref model: pcw_kin_joint_rates",
                         pcw_kin_joint_rates(&k, &xdot, qa_dot, sigma_dot));
        rule("ref model: qa_dot", qa_dot, v->qa_dot, 8u, PCW_VEC_TOL_KIN, 1e-3f);
        rule("ref model: sigma_dot", sigma_dot, v->sigma_dot, 4u, PCW_VEC_TOL_KIN, 1e-3f);
        pcw_mat3_t lam;
        pcw_vec3_t mu;
        tgt_check_status("ref model: pcw_dyn_model", pcw_dyn_model(&p, &k, &xdot, &lam, &mu));
        rule("ref model: Lambda*", &lam.m[0][0], &v->Lambda[0][0], 9u, PCW_VEC_TOL_DYN, 0.0f);
        rule("ref model: mu*", mu.v, v->mu, 3u, PCW_VEC_TOL_MU, PCW_VEC_FLOOR_MU);
        pcw_vec3_t fres;
        tgt_check_status("ref model: pcw_ground_fres",
                         pcw_ground_fres(&p, &k, qa_dot, sigma_dot, &fres));
        rule("ref model: F_res", fres.v, v->F_res, 3u, PCW_VEC_TOL_MU, PCW_VEC_FLOOR_MU);
    }
}

static void dist_family(const pcw_params_t *p)
{
    for (size_t c = 0; c < PCW_VEC_DIST_COUNT; ++c) {
        const pcw_vec_dist_t *v = &pcw_vec_dist[c];
        pcw_kin_t k;
        tgt_check_status("ref dist: pcw_kin_update", pcw_kin_update(&k, p, v->phi));
        pcw_blk8_t ma;
        tgt_check_status("ref dist: pcw_dyn_actuated_mass", pcw_dyn_actuated_mass(p, v->phi, &ma));
        pcw_dist_config_t cfg;
        memset(&cfg, 0, sizeof cfg);
        cfg.scheme = (pcw_dist_scheme_t)v->scheme;
        cfg.limits = v->limits != 0;
        cfg.redistribution = (pcw_dist_redist_t)v->redistribution;
        cfg.reg_fraction = p->reg_fraction;
        cfg.eq28_tol = p->eq28_tol;
        tgt_check_status("ref dist: pcw_nonslip_limits", pcw_nonslip_limits(p, NULL, &cfg.lim));
        const pcw_vec3_t f = {{v->F[0], v->F[1], v->F[2]}};
        pcw_dist_out_t out;
        memset(&out, 0, sizeof out);
        const pcw_status_t rc = pcw_dist_solve(&k, &ma, &cfg, &f, NULL, &out);
        tgt_check_true(v->name, (int)rc == v->status);
        if (rc != PCW_OK) {
            continue;
        }
        rule(v->name, out.gamma, v->gamma, 8u, v->tol, 0.0f);
        rule(v->name, out.achieved.v, v->achieved, 3u, v->tol, 0.0f);
        tgt_check_true(v->name, out.limited == v->limited);
        tgt_check_true(v->name, out.flags == v->flags);
        tgt_check_true(v->name, v->passes < 0 || out.passes == (uint8_t)v->passes);
        tgt_check_near(v->name, out.delivered, v->delivered, v->tol);
    }
}

void tgt_run_ref_vectors(const pcw_params_t *p)
{
    model_family(p);
    dist_family(p);
    sh_puts("reference vectors (pcwsim.reference.vectors): ");
    sh_put_u32(PCW_VEC_MODEL_COUNT);
    sh_puts(" model and ");
    sh_put_u32(PCW_VEC_DIST_COUNT);
    sh_puts(" distribution cases\n");
}
