/* pcw_dist.c - MTN, MIFDC, MIFDC_EQ28 and the torque-limit redistribution (pcw_dist.h). */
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

pcw_status_t pcw_dist_projector(const pcw_kin_t *k, pcw_dist_scheme_t scheme,
                                const pcw_blk8_t *ma, float eq28_tol, pcw_mat8_t *n)
{
    if (k == NULL || n == NULL || !scheme_ok(scheme)) {
        return PCW_ERR_ARG;
    }
    pcw_mat3x8_t jit;
    pcw_mat8x3_transpose(&k->J_I, &jit);
    if (scheme == PCW_DIST_SCHEME_MTN) {
        pcw_mat8x3_t pinv;
        pcw_status_t st = mtn_pinv(k, &pinv);
        if (st != PCW_OK) {
            return st;
        }
        pcw_mat8_eye_minus_8x3_3x8(&pinv, &jit, n); /* E - (J_I^T)^+ J_I^T */
        return PCW_OK;
    }
    pcw_mat8x3_t jft; /* J_F^T */
    for (size_t i = 0; i < 8; i++) {
        for (size_t j = 0; j < 3; j++) {
            jft.m[i][j] = k->J_F.m[j][i];
        }
    }
    if (scheme == PCW_DIST_SCHEME_MIFDC) {
        pcw_mat8_eye_minus_8x3_3x8(&jft, &jit, n); /* E - J_F^T J_I^T */
        return PCW_OK;
    }
    /* Eq. 28 as printed: Jbar_F^T = (J_F M_a J_I)^-T J_I^T M_a^T */
    if (ma == NULL) {
        return PCW_ERR_ARG;
    }
    if (!pcw_isfinite_n(&ma->b[0][0][0], 16) || !isfinite(eq28_tol)) {
        return PCW_ERR_NONFINITE;
    }
    pcw_mat8x3_t ma_ji;
    pcw_blk8_mul8x3(ma, &k->J_I, &ma_ji);
    pcw_mat3_t c, ci;
    pcw_mat3x8_mul8x3(&k->J_F, &ma_ji, &c);
    pcw_status_t st = pcw_mat3_inv(&c, eq28_tol, &ci, NULL);
    if (st != PCW_OK) {
        memset(n, 0, sizeof(*n));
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
    pcw_mat3x8_mul_blk8(&jit, &mat, &jit_mat);
    pcw_mat3x8_t jbar; /* (C^-1)^T (J_I^T M_a^T) */
    for (size_t r = 0; r < 3; r++) {
        for (size_t j = 0; j < 8; j++) {
            jbar.m[r][j] = ci.m[0][r] * jit_mat.m[0][j] + ci.m[1][r] * jit_mat.m[1][j] +
                           ci.m[2][r] * jit_mat.m[2][j];
        }
    }
    pcw_mat8_eye_minus_8x3_3x8(&jft, &jbar, n);
    return PCW_OK;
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
    if (!pcw_isfinite_n(t_lim, 8) || !isfinite(reg_fraction)) {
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

/* Steps 1-4 on checked inputs (pcw_dist_solve's own Gp and N are finite by construction). */
static void redistribute_impl(const pcw_vec8_t *gp, const pcw_mat8_t *n, const float t_lim[8],
                              float reg_fraction, pcw_dist_out_t *out)
{
    float g[8];
    memcpy(g, gp->v, sizeof(g));
    uint8_t s = 0;
    uint8_t passes = 0;
    bool infeasible = false;
    /* (N N^T)_{jl} for j, l in S, computed once per pair: S only grows */
    float gram[8][8];
    uint8_t have = 0; /* joints whose Gram entries against every joint of S exist */
    for (;;) {
        const uint8_t v = violations(g, t_lim);
        if (v == 0) {
            break;
        }
        if (passes > 0 && (v & (uint8_t)~s) == 0u) {
            /* No new violator: the algorithm stops. A regulated joint sits at p T_lim < T_lim in
             * exact arithmetic, so a violation here is rounding in an ill-conditioned solve; it
             * is treated as infeasible so the output never exceeds T_lim (the numpy reference
             * stops the same way). */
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
            if (((unsigned)s >> j) & 1u) {
                idx[m++] = j;
            }
        }
        /* new Gram entries: pairs with at least one joint new to S */
        for (size_t a = 0; a < m; a++) {
            for (size_t c = 0; c <= a; c++) {
                const size_t ja = idx[a], jc = idx[c];
                if ((((unsigned)have >> ja) & 1u) && (((unsigned)have >> jc) & 1u)) {
                    continue;
                }
                float acc = 0.0f;
                for (size_t j = 0; j < 8; j++) {
                    acc += n->m[ja][j] * n->m[jc][j];
                }
                gram[ja][jc] = acc;
                gram[jc][ja] = acc;
            }
        }
        have = s;
        /* N_S N_S^T y = (t - Gp)_S, G_o = N_S^T y */
        pcw_mat8_t nn, l; /* only the leading m x m blocks are used */
        float rhs[8];
        for (size_t a = 0; a < m; a++) {
            for (size_t c = 0; c <= a; c++) {
                nn.m[a][c] = gram[idx[a]][idx[c]];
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
        pcw_vec8_t go, ngo;
        for (size_t j = 0; j < 8; j++) {
            float acc = 0.0f;
            for (size_t a = 0; a < m; a++) {
                acc += n->m[idx[a]][j] * y[a];
            }
            go.v[j] = acc;
        }
        pcw_mat8_mulv(n, &go, &ngo);
        for (size_t j = 0; j < 8; j++) {
            g[j] = gp->v[j] + ngo.v[j];
        }
        passes++;
    }
    out->passes = passes;
    out->flags = 0;
    out->delivered = 1.0f;
    out->limited = s;
    if (infeasible) {
        float k = 1.0f;
        for (size_t j = 0; j < 8; j++) {
            const float a = fabsf(g[j]);
            if (a > t_lim[j]) {
                k = fminf(k, t_lim[j] / a);
            }
        }
        for (size_t j = 0; j < 8; j++) {
            g[j] *= k;
            /* rounding of k * g may land one ulp above the limit: clamp that ulp */
            if (fabsf(g[j]) > t_lim[j]) {
                g[j] = copysignf(t_lim[j], g[j]);
            }
        }
        out->flags = (uint8_t)(PCW_DIST_FLAG_SCALED | PCW_DIST_FLAG_INFEASIBLE);
        out->delivered = k;
        out->limited = 0xFFu;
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
    redistribute_impl(gp, n, t_lim, reg_fraction, out);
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
    out->delivered = 0.0f;
    out->achieved.v[0] = 0.0f;
    out->achieved.v[1] = 0.0f;
    out->achieved.v[2] = 0.0f;
}

pcw_status_t pcw_dist_solve(const pcw_kin_t *k, const pcw_blk8_t *ma, const pcw_dist_config_t *cfg,
                            const pcw_vec3_t *f, pcw_dist_out_t *out)
{
    if (k == NULL || cfg == NULL || f == NULL || out == NULL || !scheme_ok(cfg->scheme)) {
        return PCW_ERR_ARG;
    }
    clear_out(out);
    pcw_vec8_t gp;
    pcw_status_t st = pcw_dist_particular(k, cfg->scheme, f, &gp);
    if (st != PCW_OK) {
        return st;
    }
    if (cfg->limits) {
        st = check_limits(cfg->t_lim, cfg->reg_fraction);
        if (st != PCW_OK) {
            return st;
        }
    }
    /* The projector is needed only when Gp violates a limit (step 1 of the redistribution),
     * except for Eq. 28, whose singularity guard runs on every limited solve. */
    const bool need_n = cfg->limits && (cfg->scheme == PCW_DIST_SCHEME_MIFDC_EQ28 ||
                                        violations(gp.v, cfg->t_lim) != 0u);
    if (need_n) {
        pcw_mat8_t n;
        st = pcw_dist_projector(k, cfg->scheme, ma, cfg->eq28_tol, &n);
        if (st != PCW_OK) {
            if (st == PCW_ERR_SINGULAR && cfg->scheme == PCW_DIST_SCHEME_MIFDC_EQ28) {
                out->flags = PCW_DIST_FLAG_EQ28_SINGULAR;
            }
            return st;
        }
        redistribute_impl(&gp, &n, cfg->t_lim, cfg->reg_fraction, out);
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
