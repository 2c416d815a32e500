/* pcw_dist.c - MTN, MIFDC, MIFDC_EQ28 and the paper's redistribution heuristic (pcw_dist.h);
 * the exact allocation is in pcw_dist_exact.c. */
#include "pcw/pcw_dist.h"

#include <math.h>
#include <string.h>

#include "pcw/pcw_mat.h"

const char *pcw_dist_scheme_name(pcw_dist_scheme_t scheme)
{
    switch (scheme) {
    case PCW_DIST_SCHEME_MTN: return "mtn";
    case PCW_DIST_SCHEME_MIFDC: return "mifdc";
    case PCW_DIST_SCHEME_MIFDC_EQ28: return "mifdc-eq28";
    }
    return NULL;
}

static bool scheme_ok(pcw_dist_scheme_t scheme)
{
    return scheme == PCW_DIST_SCHEME_MTN || scheme == PCW_DIST_SCHEME_MIFDC ||
           scheme == PCW_DIST_SCHEME_MIFDC_EQ28;
}

/* (J_I^T)^+ = J_I (J_I^T J_I)^-1, 8x3 */
static pcw_status_t mtn_pinv(const pcw_kin_t *k, pcw_mat8x3_t *pinv)
{
    pcw_mat3_t g, gi;
    pcw_mat8x3_gram(&k->J_I, &g);
    pcw_status_t st = pcw_mat3_inv_spd(&g, PCW_MAT_CHOL_RTOL, &gi);
    if (st != PCW_OK) {
        return st;
    }
    pcw_mat8x3_mul3(&k->J_I, &gi, pinv);
    return PCW_OK;
}

pcw_status_t pcw_dist_particular(const pcw_kin_t *k, pcw_dist_scheme_t scheme,
                                 const pcw_vec3_t *f, pcw_vec8_t *gp)
{
    if (k == NULL || f == NULL || gp == NULL || !scheme_ok(scheme)) {
        return PCW_ERR_ARG;
    }
    if (!pcw_isfinite_n(f->v, 3)) {
        return PCW_ERR_NONFINITE;
    }
    if (scheme == PCW_DIST_SCHEME_MTN) {
        pcw_mat8x3_t pinv;
        pcw_status_t st = mtn_pinv(k, &pinv);
        if (st != PCW_OK) {
            return st;
        }
        pcw_mat8x3_mulv(&pinv, f, gp);
    } else {
        /* J_F^T F*, shared by MIFDC and Eq. 28 */
        for (size_t j = 0; j < 8; j++) {
            gp->v[j] = k->J_F.m[0][j] * f->v[0] + k->J_F.m[1][j] * f->v[1] + k->J_F.m[2][j] * f->v[2];
        }
    }
    return PCW_OK;
}

/* N = E - U Vt with U (8x3) and Vt (3x8) the scheme's factors:
 *   MTN    U = (J_I^T)^+ = J_I (J_I^T J_I)^-1, Vt = J_I^T
 *   MIFDC  U = J_F^T,                          Vt = J_I^T
 *   EQ28   U = J_F^T,                          Vt = Jbar_F^T = (J_F M_a J_I)^-T J_I^T M_a^T
 * (the redistribution works on these factors and never forms N). */
typedef struct {
    pcw_mat8x3_t u;
    pcw_mat3x8_t vt;
} proj_factors_t;

static pcw_status_t projector_factors(const pcw_kin_t *k, pcw_dist_scheme_t scheme,
                                      const pcw_blk8_t *ma, float eq28_tol, proj_factors_t *f)
{
    pcw_mat8x3_transpose(&k->J_I, &f->vt);
    if (scheme == PCW_DIST_SCHEME_MTN) {
        return mtn_pinv(k, &f->u);
    }
    for (size_t i = 0; i < 8; i++) {
        for (size_t j = 0; j < 3; j++) {
            f->u.m[i][j] = k->J_F.m[j][i]; /* J_F^T */
        }
    }
    if (scheme == PCW_DIST_SCHEME_MIFDC) {
        return PCW_OK;
    }
    /* Eq. 28 as printed: Jbar_F^T = (J_F M_a J_I)^-T J_I^T M_a^T */
    if (ma == NULL) {
        return PCW_ERR_ARG;
    }
    if (!pcw_isfinite_n(&ma->b[0][0][0], 16) || !pcw_isfinite_n(&eq28_tol, 1)) {
        return PCW_ERR_NONFINITE;
    }
    pcw_mat8x3_t ma_ji;
    pcw_blk8_mul8x3(ma, &k->J_I, &ma_ji);
    pcw_mat3_t c, ci;
    pcw_mat3x8_mul8x3(&k->J_F, &ma_ji, &c);
    pcw_status_t st = pcw_mat3_inv(&c, eq28_tol, &ci, NULL);
    if (st != PCW_OK) {
        return st;
    }
    pcw_mat3x8_t jit_mat; /* J_I^T M_a^T */
    pcw_blk8_t mat;
    for (size_t i = 0; i < 4; i++) {
        mat.b[i][0][0] = ma->b[i][0][0];
        mat.b[i][0][1] = ma->b[i][1][0];
        mat.b[i][1][0] = ma->b[i][0][1];
        mat.b[i][1][1] = ma->b[i][1][1];
    }
    const pcw_mat3x8_t jit = f->vt;
    pcw_mat3x8_mul_blk8(&jit, &mat, &jit_mat);
    for (size_t r = 0; r < 3; r++) { /* (C^-1)^T (J_I^T M_a^T) */
        for (size_t j = 0; j < 8; j++) {
            f->vt.m[r][j] = ci.m[0][r] * jit_mat.m[0][j] + ci.m[1][r] * jit_mat.m[1][j] +
                            ci.m[2][r] * jit_mat.m[2][j];
        }
    }
    return PCW_OK;
}

pcw_status_t pcw_dist_projector(const pcw_kin_t *k, pcw_dist_scheme_t scheme,
                                const pcw_blk8_t *ma, float eq28_tol, pcw_mat8_t *n)
{
    if (k == NULL || n == NULL || !scheme_ok(scheme)) {
        return PCW_ERR_ARG;
    }
    proj_factors_t f;
    const pcw_status_t st = projector_factors(k, scheme, ma, eq28_tol, &f);
    if (st != PCW_OK) {
        if (st == PCW_ERR_SINGULAR) {
            memset(n, 0, sizeof(*n));
        }
        return st;
    }
    pcw_mat8_eye_minus_8x3_3x8(&f.u, &f.vt, n); /* E - U Vt */
    return PCW_OK;
}

/* The projector as the redistribution reads it: either a full N (pcw_dist_redistribute) or
 * its factors with W = Vt Vt^T (pcw_dist_solve). gram_col() gives column a of N N^T. */
typedef struct {
    const pcw_mat8_t *n;
    const proj_factors_t *f;
    float w[3][3];
} proj_t;

static void gram_col(const proj_t *pr, size_t a, float col[8])
{
    if (pr->n != NULL) {
        const float *na = pr->n->m[a];
        for (size_t j = 0; j < 8; j++) {
            const float *nj = pr->n->m[j];
            float acc = 0.0f;
            for (size_t c = 0; c < 8; c++) {
                acc += nj[c] * na[c];
            }
            col[j] = acc;
        }
        return;
    }
    /* N N^T e_a = e_a - Vt^T U_a + U (W U_a - Vt_a), U_a = row a of U, Vt_a = column a of Vt */
    const pcw_mat8x3_t *u = &pr->f->u;
    const pcw_mat3x8_t *vt = &pr->f->vt;
    const float ua0 = u->m[a][0], ua1 = u->m[a][1], ua2 = u->m[a][2];
    float z[3];
    for (size_t r = 0; r < 3; r++) {
        z[r] = pr->w[r][0] * ua0 + pr->w[r][1] * ua1 + pr->w[r][2] * ua2 - vt->m[r][a];
    }
    for (size_t j = 0; j < 8; j++) {
        col[j] = u->m[j][0] * z[0] + u->m[j][1] * z[1] + u->m[j][2] * z[2] -
                 (vt->m[0][j] * ua0 + vt->m[1][j] * ua1 + vt->m[2][j] * ua2);
    }
    col[a] += 1.0f;
}

static uint8_t violations(const float g[8], const float t_lim[8])
{
    uint8_t v = 0;
    for (size_t j = 0; j < 8; j++) {
        if (fabsf(g[j]) > t_lim[j]) {
            v = (uint8_t)(v | (1u << j));
        }
    }
    return v;
}

static size_t popcount8(uint8_t m)
{
    size_t c = 0;
    for (size_t j = 0; j < 8; j++) {
        c += (size_t)(((unsigned)m >> j) & 1u);
    }
    return c;
}

/* T_lim finite and positive, 0 < p < 1. */
static pcw_status_t check_limits(const float t_lim[8], float reg_fraction)
{
    if (!pcw_isfinite_n(t_lim, 8) || !pcw_isfinite_n(&reg_fraction, 1)) {
        return PCW_ERR_NONFINITE;
    }
    for (size_t j = 0; j < 8; j++) {
        if (!(t_lim[j] > 0.0f)) {
            return PCW_ERR_RANGE;
        }
    }
    if (!(reg_fraction > 0.0f && reg_fraction < 1.0f)) {
        return PCW_ERR_RANGE;
    }
    return PCW_OK;
}

/* Steps 1-4 on checked inputs (pcw_dist_solve's own Gp and N are finite by construction).
 * G = Gp + N G_o with G_o = N_S^T y is evaluated as Gp + (N N^T)_{:,S} y: the columns of N N^T
 * of the joints in S are computed once, when a joint enters S (S only grows), and give both
 * the Gram matrix N_S N_S^T and the update, so no pass multiplies by N. */
static void redistribute_impl(const pcw_vec8_t *gp, const proj_t *pr, const float t_lim[8],
                              float reg_fraction, pcw_dist_out_t *out)
{
    float g[8];
    memcpy(g, gp->v, sizeof(g));
    uint8_t s = 0;
    uint8_t passes = 0;
    bool infeasible = false;
    float cols[8][8]; /* cols[j] = column j of N N^T, for j in `have` */
    uint8_t have = 0;
    for (;;) {
        const uint8_t v = violations(g, t_lim);
        if (v == 0) {
            break;
        }
        if (passes > 0 && (v & (uint8_t)~s) == 0u) {
            /* No new violator: the algorithm stops. A regulated joint sits at p T_lim < T_lim in
             * exact arithmetic, so a violation here is rounding in an ill-conditioned solve; it
             * counts as a failure (flagged; the numpy reference stops the same way). */
            infeasible = true;
            break;
        }
        if (passes >= PCW_DIST_MAX_PASSES) {
            infeasible = true;
            break;
        }
        s = (uint8_t)(s | v);
        const size_t ns = popcount8(s);
        if (ns > PCW_DIST_NULL_RANK) {
            infeasible = true;
            break;
        }
        size_t idx[8];
        size_t m = 0;
        for (size_t j = 0; j < 8; j++) {
            if ((((unsigned)s >> j) & 1u) != 0u) {
                idx[m++] = j;
                if (!(((unsigned)have >> j) & 1u)) {
                    gram_col(pr, j, cols[j]);
                }
            }
        }
        have = s;
        /* N_S N_S^T y = (t - Gp)_S */
        pcw_mat8_t nn, l; /* only the leading m x m blocks are used */
        float rhs[8];
        for (size_t a = 0; a < m; a++) {
            for (size_t c = 0; c <= a; c++) {
                nn.m[a][c] = cols[idx[c]][idx[a]];
            }
            const float gj = g[idx[a]];
            const float t = (gj >= 0.0f ? 1.0f : -1.0f) * reg_fraction * t_lim[idx[a]];
            rhs[a] = t - gp->v[idx[a]];
        }
        if (pcw_mat8_chol_n(&nn, m, PCW_DIST_REDIST_RTOL, &l) != PCW_OK) {
            infeasible = true;
            break;
        }
        float y[8];
        pcw_mat8_chol_solve_n(&l, m, rhs, y);
        for (size_t j = 0; j < 8; j++) {
            float acc = gp->v[j];
            for (size_t a = 0; a < m; a++) {
                acc += cols[idx[a]][j] * y[a];
            }
            g[j] = acc;
        }
        passes++;
    }
    out->passes = passes;
    out->flags = 0;
    out->delivered = 1.0f;
    out->limited = s;
    out->limit_reason = 0;
    if (infeasible) {
        /* the paper's heuristic has no answer here: its last iterate, flagged (pcw_dist.h) */
        out->flags = (uint8_t)(PCW_DIST_FLAG_INFEASIBLE | PCW_DIST_FLAG_EXCEEDED);
    }
    memcpy(out->gamma, g, sizeof(g));
}

pcw_status_t pcw_dist_redistribute(const pcw_vec8_t *gp, const pcw_mat8_t *n, const float t_lim[8],
                                   float reg_fraction, pcw_dist_out_t *out)
{
    if (gp == NULL || n == NULL || t_lim == NULL || out == NULL) {
        return PCW_ERR_ARG;
    }
    if (!pcw_isfinite_n(gp->v, 8) || !pcw_isfinite_n(&n->m[0][0], 64)) {
        return PCW_ERR_NONFINITE;
    }
    const pcw_status_t lst = check_limits(t_lim, reg_fraction);
    if (lst != PCW_OK) {
        return lst;
    }
    const proj_t pr = {n, NULL, {{0.0f, 0.0f, 0.0f}, {0.0f, 0.0f, 0.0f}, {0.0f, 0.0f, 0.0f}}};
    redistribute_impl(gp, &pr, t_lim, reg_fraction, out);
    return PCW_OK;
}

static void clear_out(pcw_dist_out_t *out)
{
    for (size_t j = 0; j < 8; j++) {
        out->gamma[j] = 0.0f;
    }
    out->limited = 0;
    out->flags = 0;
    out->passes = 0;
    out->limit_reason = 0;
    out->delivered = 0.0f;
    out->achieved.v[0] = 0.0f;
    out->achieved.v[1] = 0.0f;
    out->achieved.v[2] = 0.0f;
}

pcw_status_t pcw_dist_solve(const pcw_kin_t *k, const pcw_blk8_t *ma, const pcw_dist_config_t *cfg,
                            const pcw_vec3_t *f, pcw_dist_warm_t *warm, pcw_dist_out_t *out)
{
    if (k == NULL || cfg == NULL || f == NULL || out == NULL || !scheme_ok(cfg->scheme) ||
        (cfg->redistribution != PCW_DIST_REDIST_EXACT && cfg->redistribution != PCW_DIST_REDIST_PAPER)) {
        return PCW_ERR_ARG;
    }
    clear_out(out);
    pcw_vec8_t gp;
    pcw_status_t st = pcw_dist_particular(k, cfg->scheme, f, &gp);
    if (st != PCW_OK) {
        return st;
    }
    const bool paper = cfg->redistribution == PCW_DIST_REDIST_PAPER;
    if (cfg->limits) {
        st = paper ? check_limits(cfg->lim.t_lim, cfg->reg_fraction) : pcw_dist_limits_check(&cfg->lim);
        if (st != PCW_OK) {
            return st;
        }
    }
    if (cfg->limits && !paper) {
        st = pcw_dist_exact(&k->J_I, &gp, f, &cfg->lim, warm, out);
        if (st != PCW_OK) {
            clear_out(out);
            return st;
        }
    } else if (cfg->limits && (cfg->scheme == PCW_DIST_SCHEME_MIFDC_EQ28 ||
                               violations(gp.v, cfg->lim.t_lim) != 0u)) {
        /* The projector is needed only when Gp violates a limit (step 1 of the heuristic),
         * except for Eq. 28, whose singularity guard runs on every limited solve. */
        proj_factors_t fac;
        st = projector_factors(k, cfg->scheme, ma, cfg->eq28_tol, &fac);
        if (st != PCW_OK) {
            if (st == PCW_ERR_SINGULAR && cfg->scheme == PCW_DIST_SCHEME_MIFDC_EQ28) {
                out->flags = PCW_DIST_FLAG_EQ28_SINGULAR;
            }
            return st;
        }
        proj_t pr;
        pr.n = NULL;
        pr.f = &fac;
        for (size_t r = 0; r < 3; r++) { /* W = Vt Vt^T */
            for (size_t c = 0; c <= r; c++) {
                float acc = 0.0f;
                for (size_t j = 0; j < 8; j++) {
                    acc += fac.vt.m[r][j] * fac.vt.m[c][j];
                }
                pr.w[r][c] = acc;
                pr.w[c][r] = acc;
            }
        }
        redistribute_impl(&gp, &pr, cfg->lim.t_lim, cfg->reg_fraction, out);
    } else {
        for (size_t j = 0; j < 8; j++) {
            out->gamma[j] = gp.v[j];
        }
        out->delivered = 1.0f;
    }
    pcw_vec8_t g;
    memcpy(g.v, out->gamma, sizeof(g.v));
    pcw_mat8x3_tmulv(&k->J_I, &g, &out->achieved);
    return PCW_OK;
}
