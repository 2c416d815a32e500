/*
 * test_core_m4.c - the control core on the Cortex-M4F instruction set (QEMU mps2-an386,
 * hard-float FPv4-SP, the firmware's own objects), through semihosting.
 *
 * 1. Check values written down in docs/MATH.md (Lambda_i at beta = 45 deg, phi = 30 deg;
 *    Lambda* at phi = 0; patch radius; Eq. 12 limits).
 * 2. Identities at pseudo-random configurations: det J_i = b r, J_F J_I = E_3, J_I^T Gamma = F for
 *    MTN and MIFDC without limits, J_I^T N = 0 for the consistent projector, |Gamma_j| <= T_lim_j
 *    with limits on.
 * 3. The numpy reference's golden vectors, build/gen/pcw_vectors.h (test_ref_vectors_m4.c): every
 *    scheme with and without limits, every branch of the redistribution, the Eq. 28 guard.
 * Prints every failure (up to a limit) and a summary; the exit code (semihosting SYS_EXIT) is the
 * number of failed checks, capped at 99.
 */
#include <math.h>
#include <stdint.h>

#include "pcw/pcw_dist.h"
#include "pcw/pcw_dyn.h"
#include "pcw/pcw_ground.h"
#include "pcw/pcw_kin.h"
#include "pcw/pcw_mat.h"
#include "pcw/pcw_nonslip.h"
#include "pcw/pcw_params.h"
#include "semihost.h"
#include "tgt_check.h"

#define N_RANDOM 200u

static uint32_t s_rng = 0x2545F491u;

static float urand(float lo, float hi)
{
    s_rng ^= s_rng << 13;
    s_rng ^= s_rng >> 17;
    s_rng ^= s_rng << 5;
    return lo + (hi - lo) * (float)(s_rng >> 8) * (1.0f / 16777216.0f);
}

static void test_math_md_check_values(const pcw_params_t *p)
{
    /* MATH.md §3: beta = 45 deg (wheel 1), phi = 30 deg, two decimals given. */
    static const float want[3][3] = {{31.90f, 0.27f, -2.65f}, {0.27f, 30.97f, 2.51f},
                                     {-2.65f, 2.51f, 0.567f}};
    pcw_mat3_t lam;
    tgt_check_status("pcw_dyn_lambda_i", pcw_dyn_lambda_i(p, 0u, 0.52359878f, &lam));
    for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) {
            const float tol = (i == 2 && j == 2) ? 0.0006f : 0.006f;
            tgt_check_near("Lambda_1(phi=30deg)", lam.m[i][j], want[i][j], tol);
        }
    }
    /* Lambda* at all phi = 0 (body by body): diag(125.74, 125.74, 2.218). */
    const float phi0[4] = {0.0f, 0.0f, 0.0f, 0.0f};
    pcw_kin_t k;
    tgt_check_status("pcw_kin_update", pcw_kin_update(&k, p, phi0));
    const pcw_vec3_t zero = {{0.0f, 0.0f, 0.0f}};
    pcw_vec3_t mu;
    tgt_check_status("pcw_dyn_model", pcw_dyn_model(p, &k, &zero, &lam, &mu));
    static const float diag[3] = {125.74f, 125.74f, 2.218f};
    for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) {
            const float w = i == j ? diag[i] : 0.0f;
            tgt_check_near("Lambda*(phi=0)", lam.m[i][j], w, i == 2 && j == 2 ? 0.0006f : 0.006f);
        }
        tgt_check_near("mu*(xdot=0)", mu.v[i], 0.0f, 1e-4f);
    }
    /* MATH.md §4: p = 9.226 mm for the 27 x 21 mm patch. */
    float pr = 0.0f;
    tgt_check_status("pcw_ground_patch_radius", pcw_ground_patch_radius(0.027f, 0.021f, &pr));
    tgt_check_near("patch radius", pr, 0.009226f, 6e-7f);
    /* MATH.md §5: mu Q r = 10.25 N m, mu Q b = 3.73 N m. */
    float lim[8];
    tgt_check_status("pcw_nonslip_eq12_limits", pcw_nonslip_eq12_limits(p, lim));
    for (int j = 0; j < 8; ++j) {
        tgt_check_near("Eq. 12 limit", lim[j], (j % 2) == 0 ? 10.25f : 3.73f, 0.006f);
    }
}

static void test_identities(const pcw_params_t *p)
{
    float t_lim[8];
    pcw_params_torque_limits(p, t_lim);
    for (uint32_t n = 0; n < N_RANDOM; ++n) {
        float phi[4];
        for (int i = 0; i < 4; ++i) {
            phi[i] = urand(-3.14159f, 3.14159f);
        }
        for (size_t i = 0; i < 4u; ++i) {
            pcw_mat3_t j;
            tgt_check_status("pcw_kin_wheel_jacobian", pcw_kin_wheel_jacobian(p, i, phi[i], &j));
            tgt_check_near("det J_i = b r", pcw_mat3_det(&j), p->b * p->r, 1e-4f * p->b * p->r);
        }
        pcw_kin_t k;
        tgt_check_status("pcw_kin_update", pcw_kin_update(&k, p, phi));
        for (int r = 0; r < 3; ++r) {
            for (int c = 0; c < 3; ++c) {
                float s = 0.0f;
                for (int m = 0; m < 8; ++m) {
                    s += k.J_F.m[r][m] * k.J_I.m[m][c];
                }
                tgt_check_near("J_F J_I = E", s, r == c ? 1.0f : 0.0f, 2e-5f);
            }
        }
        const pcw_vec3_t f = {{urand(-300.0f, 300.0f), urand(-300.0f, 300.0f),
                               urand(-30.0f, 30.0f)}};
        const float fscale = 1e-4f * (fabsf(f.v[0]) + fabsf(f.v[1]) + fabsf(f.v[2]) + 1.0f);
        static const pcw_dist_scheme_t schemes[2] = {PCW_DIST_SCHEME_MTN, PCW_DIST_SCHEME_MIFDC};
        for (int s = 0; s < 2; ++s) {
            pcw_dist_config_t cfg = {0};
            cfg.scheme = schemes[s];
            cfg.limits = false;
            cfg.reg_fraction = p->reg_fraction;
            cfg.eq28_tol = p->eq28_tol;
            tgt_check_status("pcw_nonslip_limits", pcw_nonslip_limits(p, NULL, &cfg.lim));
            pcw_dist_out_t out;
            tgt_check_status("pcw_dist_solve", pcw_dist_solve(&k, NULL, &cfg, &f, NULL, &out));
            pcw_vec3_t w;
            pcw_vec8_t g;
            for (int j = 0; j < 8; ++j) {
                g.v[j] = out.gamma[j];
            }
            pcw_mat8x3_tmulv(&k.J_I, &g, &w);
            for (int i = 0; i < 3; ++i) {
                tgt_check_near("J_I^T Gamma = F", w.v[i], f.v[i], fscale);
            }
            /* With limits (the exact allocation): never above T_lim, whatever the request, and
             * in the request's direction (J_I^T Gamma = delivered F). */
            cfg.limits = true;
            const pcw_vec3_t big = {{10.0f * f.v[0], 10.0f * f.v[1], 10.0f * f.v[2]}};
            tgt_check_status("pcw_dist_solve(limits)", pcw_dist_solve(&k, NULL, &cfg, &big, NULL, &out));
            for (int j = 0; j < 8; ++j) {
                g.v[j] = out.gamma[j];
            }
            pcw_mat8x3_tmulv(&k.J_I, &g, &w);
            for (int i = 0; i < 3; ++i) {
                tgt_check_near("J_I^T Gamma = delivered F", w.v[i], out.delivered * big.v[i], 10.0f * fscale);
            }
            for (int j = 0; j < 8; ++j) {
                tgt_check_true("|Gamma_j| <= T_lim_j", fabsf(out.gamma[j]) <= t_lim[j] * 1.00001f);
            }
        }
        pcw_mat8_t nproj;
        tgt_check_status("pcw_dist_projector",
                         pcw_dist_projector(&k, PCW_DIST_SCHEME_MIFDC, NULL, p->eq28_tol, &nproj));
        for (int r = 0; r < 3; ++r) {
            for (int c = 0; c < 8; ++c) {
                float s = 0.0f;
                for (int m = 0; m < 8; ++m) {
                    s += k.J_I.m[m][r] * nproj.m[m][c];
                }
                tgt_check_near("J_I^T N = 0 (MIFDC)", s, 0.0f, 2e-4f);
            }
        }
    }
}

int main(void)
{
    pcw_params_t p;
    pcw_params_default(&p);
    const char *why = NULL;
    tgt_check_status("pcw_params_validate", pcw_params_validate(&p, &why));
    test_math_md_check_values(&p);
    test_identities(&p);
    tgt_run_ref_vectors(&p);
    return tgt_check_summary("core on Cortex-M4F (QEMU mps2-an386)");
}
