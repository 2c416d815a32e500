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
 * Without limits Gamma = Gp (Gamma_o = 0). With limits, one of two redistributions:
 *
 * EXACT (the default; pcw_dist_exact.c, MATH.md §6a). Per joint T_j = min(actuator, non-slip with
 * the wheel's load Q_i); optionally per wheel the friction circle, as the inscribed polygon of
 * PCW_DIST_POLY_SIDES sides (radius error 1 - cos(pi/24) = 0.86 %). With C that limit set:
 *   if some G in C has J_I^T G = F*: G = argmin |G - Gp|^2 over them (for MTN: the minimum-norm
 *   solution within the limits), delivered = 1;
 *   else: alpha = the largest fraction in [0, 1] with alpha F* in J_I^T C, and G = argmin
 *   |G - alpha Gp|^2 with J_I^T G = alpha F*, G in C (direction-preserving), delivered = alpha,
 *   flags SCALED | INFEASIBLE.
 *   Back-off d (pcw_dist_limits_t.backoff, parameter alloc_backoff): with alpha* the largest
 *   fraction, the allocation delivers min(1, alpha* / (1 + d)) and is the closest G to that
 *   fraction of Gp within the limits. d = 0 is the strict problem above. Why d > 0: at alpha*
 *   the allocation lies on a face of the zonotope J_I^T C, and for nearly aligned casters (every
 *   straight cruise) those faces are thin, so in float32 the point on them jumps by ~1 N m
 *   between steps for unchanged F* (the SIL runs count the reversals: docs/RESULTS.md); a
 *   fraction d below alpha* the feasible set has an interior and the closest point moves
 *   smoothly. It costs at most a fraction d of the wrench, only where the limits bind.
 *   The method (box limits, the default): alpha* in closed form from the facets of the
 *   zonotope J_I^T box (28 pair normals, no iteration; pcw_dist_max_fraction), then the closest
 *   allocation by a semismooth Newton method on the 3-D dual (the multiplier lambda of
 *   J_I^T G = alpha F*, G = clamp(alpha Gp + J_I lambda, -T, T)), at most
 *   PCW_DIST_EXACT_MAX_ITER steps (at most 10 seen in the tests), warm-started from the last
 *   step's lambda (pcw_dist_warm_t); pcw_dist_box.c. With the friction polygon: a parametric
 *   active-set homotopy in the limit scale (pcw_dist_exact.c), at most PCW_DIST_EXACT_MAX_ITER
 *   active-set changes, warm-started from the last step's active set (accepted only when its
 *   KKT conditions, or its infeasibility certificate, hold). No allocation, no recursion. If a
 *   solve does not converge the output is still within C and in the direction of F* (flag
 *   ITER_CAP: the largest multiple of Gp within the box; never seen in the tests).
 *   Float32 tolerances: feasibility 1e-5 relative to each bound, J_I^T G = alpha F* to 1e-5 of
 *   the wrench scale; the output is clamped to the box, so |G_j| <= T_j holds exactly.
 * PAPER (the paper's Sec. V-B heuristic, for comparison):
 *   1. G = Gp; done if every |G_j| <= T_lim_j.
 *   2. S |= {j : |G_j| > T_lim_j}; t_j = sgn(G_j) p T_lim_j; G_o = N_S^T (N_S N_S^T)^-1 (t - Gp)_S.
 *   3. G = Gp + N G_o; repeat 2 while new joints violate, at most PCW_DIST_MAX_PASSES passes.
 *   4. When it fails (|S| > 5 = rank N, N_S N_S^T singular to PCW_DIST_REDIST_RTOL, passes
 *      exhausted, or rounding leaves a regulated joint above T_lim): it returns its last iterate
 *      G as it is, flags INFEASIBLE | EXCEEDED: joints may then exceed T_lim (by any amount: the
 *      last solve can be ill-conditioned) and nothing is scaled. The application's guard clips
 *      each torque to its actuator limit before the bus; the non-slip limits are not enforced.
 *   It uses T_lim only (no friction circle). delivered = 1.
 * limited: bit j = joint j at a limit (EXACT: |G_j| within PCW_DIST_AT_LIMIT_RTOL of T_j, or an
 * active friction-polygon row on its wheel, which marks both of its joints) or regulated (PAPER). limit_reason: 2 bits per joint j at bit 2j,
 * PCW_DIST_REASON_* (actuator / non-slip Eq. 12 / friction circle), like moteus's limit codes.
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

typedef enum {
    PCW_DIST_REDIST_EXACT = 0, /* the exact allocation (default) */
    PCW_DIST_REDIST_PAPER = 1  /* the paper's heuristic, no fallback */
} pcw_dist_redist_t;

/* Exact allocation: friction polygon sides, cos(pi / sides), iterations per solve. */
#define PCW_DIST_POLY_SIDES 24
#define PCW_DIST_POLY_COS 0.99144486f
#define PCW_DIST_ROWS_MAX (4 + PCW_DIST_POLY_SIDES)
#define PCW_DIST_EXACT_MAX_ITER 24
#define PCW_DIST_WARM_MAX 8
/* a joint within this fraction of its box limit counts as at the limit (limited, limit_reason) */
#define PCW_DIST_AT_LIMIT_RTOL 1.0e-5f

/* flags */
#define PCW_DIST_FLAG_SCALED 0x01u        /* delivered < 1: less than the requested wrench */
#define PCW_DIST_FLAG_INFEASIBLE 0x02u    /* F* is outside what the limits allow */
#define PCW_DIST_FLAG_EQ28_SINGULAR 0x04u /* J_F M_a J_I singular (Eq. 28 only) */
/* 0x08 is PCW_CTRL_FLAG_SLIP */
#define PCW_DIST_FLAG_ITER_CAP 0x10u      /* exact: iteration cap reached (still within limits) */
#define PCW_DIST_FLAG_EXCEEDED 0x20u      /* paper: the heuristic failed, joints may exceed T_lim */
#define PCW_DIST_FLAG_WARM 0x40u          /* exact: solved from the warm start (box: lambda; polygon: active set) */

/* limit reasons, 2 bits per joint */
#define PCW_DIST_REASON_NONE 0u
#define PCW_DIST_REASON_ACTUATOR 1u /* the actuator limit (tau_roll_max / tau_steer_max) */
#define PCW_DIST_REASON_NONSLIP 2u  /* Eq. 12: mu Q_i r or mu Q_i b */
#define PCW_DIST_REASON_CIRCLE 3u   /* the wheel's friction circle (both of its joints) */

/* The limit set of the exact allocation (pcw_params_dist_limits() fills it). */
typedef struct {
    float t_lim[8];        /* per joint box limit, qa order, > 0 */
    uint8_t reason[8];     /* why t_lim[j] is what it is: ACTUATOR or NONSLIP */
    bool circle;           /* add the friction polygon per wheel */
    float circle_force[4]; /* mu Q_i, N (read when circle) */
    float r, b;            /* wheel radius and caster offset (read when circle) */
    float backoff;         /* d in [0, 0.5]: deliver alpha* / (1 + d) (see above); 0 = strict */
} pcw_dist_limits_t;

/* The exact allocation's warm start: the last step's dual multiplier (box) or active set
 * (friction polygon). Zero-initialise. */
typedef struct {
    uint8_t n;
    uint8_t act[PCW_DIST_WARM_MAX];  /* wheel << 5 | row (infeasible: the set at s*) */
    uint8_t block;                   /* infeasible: the row that could not enter */
    bool infeasible;
    bool backed_off;                 /* infeasible with d > 0: act2 is the set at (1 + d) s* */
    uint8_t n2;
    uint8_t act2[PCW_DIST_WARM_MAX];
    bool has_lambda;                 /* box limits: the dual multiplier of the last solve */
    float lambda[3];
} pcw_dist_warm_t;

typedef struct {
    pcw_dist_scheme_t scheme;
    bool limits;                     /* apply the limits */
    pcw_dist_redist_t redistribution;
    pcw_dist_limits_t lim;           /* t_lim as before; circle for EXACT only */
    float reg_fraction;              /* p, 0 < p < 1 (PAPER) */
    float eq28_tol;                  /* see above */
} pcw_dist_config_t;

typedef struct {
    float gamma[8];
    uint8_t limited;       /* bit j = joint j at a limit / regulated */
    uint8_t flags;         /* PCW_DIST_FLAG_* */
    uint8_t passes;        /* PAPER: passes; EXACT: Newton steps (box) or active-set changes (polygon) */
    uint16_t limit_reason; /* 2 bits per joint, PCW_DIST_REASON_* */
    float delivered;       /* fraction of the wrench delivered (EXACT: alpha; PAPER: 1) */
    pcw_vec3_t achieved;   /* J_I^T gamma */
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

/* The paper's heuristic (steps 1-4 above) on a given Gp and N (fills gamma, limited, flags,
 * passes, delivered; not achieved, limit_reason 0). */
pcw_status_t pcw_dist_redistribute(const pcw_vec8_t *gp, const pcw_mat8_t *n, const float t_lim[8],
                                   float reg_fraction, pcw_dist_out_t *out);

/* PCW_OK if the limit set is usable (finite, t_lim > 0, reasons known; r, b, forces > 0 with
 * circle), else PCW_ERR_NONFINITE / PCW_ERR_RANGE / PCW_ERR_ARG. */
pcw_status_t pcw_dist_limits_check(const pcw_dist_limits_t *lim);

/* The exact allocation on given J_I, Gp (J_I^T Gp = F), F and limits. warm may be NULL (cold
 * every time); otherwise it is read and updated. Fills gamma, limited, flags, passes,
 * limit_reason, delivered; not achieved. */
pcw_status_t pcw_dist_exact(const pcw_mat8x3_t *j_i, const pcw_vec8_t *gp, const pcw_vec3_t *f,
                            const pcw_dist_limits_t *lim, pcw_dist_warm_t *warm, pcw_dist_out_t *out);

/* The largest fraction alpha* >= 0 of the wrench f the box |G_j| <= t_lim[j] can deliver in its
 * own direction (alpha* f in J_I^T box), NOT capped at 1: > 1 says how much room there is
 * (FLT_MAX for f = 0). Closed form from the zonotope's 28 facet normals (pcw_dist_box.c), about
 * 2,000 M4 instructions; for the planner (is a planned wrench deliverable, by how much). Box
 * only: the friction circle is not in it. */
pcw_status_t pcw_dist_max_fraction(const pcw_mat8x3_t *j_i, const pcw_vec3_t *f, const float t_lim[8],
                                   float *alpha);

/* Internal (pcw_dist_box.c, used by pcw_dist_exact without the friction circle; the inputs are
 * checked by the callers): the same alpha*, and the minimising facet's normal (u . f > 0) in u
 * (may be NULL); the whole box allocation into out (gamma, limited, flags, passes,
 * limit_reason, delivered). */
float pcw_dist_box_fraction(const pcw_mat8x3_t *j_i, const float f[3], const float t_lim[8], float u[3]);
void pcw_dist_box_solve(const pcw_mat8x3_t *j_i, const pcw_vec8_t *gp, const pcw_vec3_t *f,
                        const pcw_dist_limits_t *lim, pcw_dist_warm_t *warm, pcw_dist_out_t *out);
/* limit_reason and limited of the box part: the joints within PCW_DIST_AT_LIMIT_RTOL of T_j,
 * with their bound's reason. */
uint16_t pcw_dist_box_reasons(const pcw_dist_limits_t *lim, const float g[8], uint8_t *limited);

/* The whole distribution: Gp, and with cfg->limits the chosen redistribution. PAPER forms the
 * projector's factors (N = E - U Vt) only when Gp violates a limit, except for MIFDC_EQ28, whose
 * factors (and singularity guard) are formed on every limited solve; N itself is never formed:
 * the heuristic needs only the columns of N N^T of the regulated joints. MIFDC_EQ28 with PAPER
 * limits needs ma; on a singular J_F M_a J_I returns PCW_ERR_SINGULAR with out->flags =
 * PCW_DIST_FLAG_EQ28_SINGULAR and gamma zero. EXACT needs no projector (for MIFDC_EQ28 its Gp is
 * MIFDC's, so the result is MIFDC's). warm: as for pcw_dist_exact (EXACT only; may be NULL). */
pcw_status_t pcw_dist_solve(const pcw_kin_t *k, const pcw_blk8_t *ma, const pcw_dist_config_t *cfg,
                            const pcw_vec3_t *f, pcw_dist_warm_t *warm, pcw_dist_out_t *out);

#ifdef __cplusplus
}
#endif

#endif /* PCW_DIST_H */
