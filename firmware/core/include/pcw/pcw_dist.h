/*
 * pcw_dist.h - torque distribution F* -> Gamma (MATH.md §6) and the torque-limit redistribution
 * of ARCHITECTURE.md (Sec. V-B), one algorithm shared with the numpy reference.
 *
 * Schemes (particular solution Gp, null projector N):
 *   MTN         Gp = J_I (J_I^T J_I)^-1 F*,  N = E_8 - J_I (J_I^T J_I)^-1 J_I^T    (J_I^T N = 0)
 *   MIFDC       Gp = J_F^T F*,               N = E_8 - J_F^T J_I^T                  (J_I^T N = 0)
 *   MIFDC_EQ28  Gp = J_F^T F*,               N = E_8 - J_F^T Jbar_F^T,
 *               Jbar_F^T = (J_F M_a J_I)^-T J_I^T M_a^T, the paper's Eq. 28 exactly as printed.
 *               Its null space LEAKS operational force (J_I^T N != 0); kept for comparison.
 *               J_F M_a J_I singular (|det| <= eq28_tol * product of row norms) ->
 *               PCW_ERR_SINGULAR and PCW_DIST_FLAG_EQ28_SINGULAR.
 * Without limits Gamma = Gp (Gamma_o = 0). With limits, the redistribution:
 *   1. G = Gp; done if every |G_j| <= T_lim_j.
 *   2. S |= {j : |G_j| > T_lim_j}; t_j = sgn(G_j) p T_lim_j; G_o = N_S^T (N_S N_S^T)^-1 (t - Gp)_S.
 *   3. G = Gp + N G_o; repeat 2 while new joints violate, at most PCW_DIST_MAX_PASSES passes.
 *      (A regulated joint is at p T_lim < T_lim; if rounding alone leaves one above T_lim with no
 *      new violator, that counts as infeasible, so the output never exceeds T_lim.)
 *   4. Infeasible (|S| > 5, N_S N_S^T singular to PCW_DIST_REDIST_RTOL, passes exhausted):
 *      G *= k = min_j T_lim_j / |G_j|, flags SCALED | INFEASIBLE, limited = all joints,
 *      delivered = k. Otherwise limited = mask of S, delivered = 1.
 */
#ifndef PCW_DIST_H
#define PCW_DIST_H

#include "pcw/pcw_kin.h"
#include "pcw/pcw_types.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum {
    PCW_DIST_SCHEME_MTN = 0,
    PCW_DIST_SCHEME_MIFDC = 1,
    PCW_DIST_SCHEME_MIFDC_EQ28 = 2
} pcw_dist_scheme_t;

#define PCW_DIST_SCHEME_COUNT 3
#define PCW_DIST_MAX_PASSES 8
#define PCW_DIST_NULL_RANK 5
/* Relative Cholesky pivot tolerance for N_S N_S^T. */
#define PCW_DIST_REDIST_RTOL 1.0e-4f

/* flags */
#define PCW_DIST_FLAG_SCALED 0x01u        /* gamma was scaled down to fit the limits */
#define PCW_DIST_FLAG_INFEASIBLE 0x02u    /* redistribution could not meet the limits */
#define PCW_DIST_FLAG_EQ28_SINGULAR 0x04u /* J_F M_a J_I singular (Eq. 28 only) */

typedef struct {
    pcw_dist_scheme_t scheme;
    bool limits;          /* run the redistribution */
    float t_lim[8];       /* per joint, qa order, > 0 (pcw_params_torque_limits()) */
    float reg_fraction;   /* p, 0 < p < 1 */
    float eq28_tol;       /* see above */
} pcw_dist_config_t;

typedef struct {
    float gamma[8];
    uint8_t limited;      /* bit j = joint j regulated (all bits when scaled) */
    uint8_t flags;        /* PCW_DIST_FLAG_* */
    uint8_t passes;       /* redistribution passes used */
    float delivered;      /* fraction of the wrench delivered: k when scaled, else 1 */
    pcw_vec3_t achieved;  /* J_I^T gamma */
} pcw_dist_out_t;

/* "mtn", "mifdc", "mifdc-eq28" (NULL for an unknown value). */
const char *pcw_dist_scheme_name(pcw_dist_scheme_t scheme);

/* Particular solution Gp of the scheme. */
pcw_status_t pcw_dist_particular(const pcw_kin_t *k, pcw_dist_scheme_t scheme,
                                 const pcw_vec3_t *f, pcw_vec8_t *gp);

/* Null projector N of the scheme; ma (actuated mass, pcw_dyn_actuated_mass()) is read only for
 * MIFDC_EQ28 and may be NULL otherwise. */
pcw_status_t pcw_dist_projector(const pcw_kin_t *k, pcw_dist_scheme_t scheme,
                                const pcw_blk8_t *ma, float eq28_tol, pcw_mat8_t *n);

/* The redistribution steps 1-4 on a given Gp and N (fills gamma, limited, flags, passes,
 * delivered; not achieved). */
pcw_status_t pcw_dist_redistribute(const pcw_vec8_t *gp, const pcw_mat8_t *n, const float t_lim[8],
                                   float reg_fraction, pcw_dist_out_t *out);

/* The whole distribution: Gp, and with cfg->limits the redistribution. The projector's factors
 * (N = E - U Vt, U and Vt 8x3 / 3x8) are formed only when Gp violates a limit, except for
 * MIFDC_EQ28, whose factors (and singularity guard) are formed on every limited solve; N itself
 * is never formed here: the redistribution needs only the columns of N N^T of the regulated
 * joints, e_a - Vt^T U_a + U (Vt Vt^T U_a - Vt_a), about 60 multiply-adds each. MIFDC_EQ28 with limits needs ma; on a singular J_F M_a J_I
 * returns PCW_ERR_SINGULAR with out->flags = PCW_DIST_FLAG_EQ28_SINGULAR and gamma zero. */
pcw_status_t pcw_dist_solve(const pcw_kin_t *k, const pcw_blk8_t *ma, const pcw_dist_config_t *cfg,
                            const pcw_vec3_t *f, pcw_dist_out_t *out);

#ifdef __cplusplus
}
#endif

#endif /* PCW_DIST_H */
