/* pcw_topp.c - time-optimal time scaling of the straight path (see pcw_topp.h). */
#include "pcw/pcw_topp.h"

#include <math.h>
#include <string.h>

#include "pcw/pcw_dist.h"
#include "pcw/pcw_dyn.h"
#include "pcw/pcw_ground.h"
#include "pcw/pcw_kin.h"
#include "pcw/pcw_mat.h"

#define TOPP_PI 3.14159265358979f
#define STEP_B 0.1f       /* RK2 step: at most this fraction of b of travel */
#define FEAS_TOL 1.0e-4f  /* row slack tolerance (rows normalised to unit norm, scaled variables) */
#define DIR_TOL 1.0e-9f   /* |d|^2 below this: the working set's vertex / face is stationary */
#define MULT_TOL 1.0e-6f
#define NULL_DIM 5
#define POLY_ROWS (4u * PCW_TOPP_POLY + 4u) /* polygons and load rows: not in opposite pairs */
#define VU 0              /* variable index of u */
#define VX 1              /* variable index of x */

static float fmax2(float a, float b)
{
    return (a > b) ? a : b;
}

static float fmin2(float a, float b)
{
    return (a < b) ? a : b;
}

/* ---- path ------------------------------------------------------------------------------- */

/* Base-frame twist per unit s_dot at s (xb = R(theta)^T q'_xy, q'_theta). */
static void unit_twist(const pcw_topp_t *tp, float s, pcw_vec3_t *xb)
{
    float sn, cs;
    pcw_kin_sincos(tp->start.v[2] + tp->dq[2] * s, &sn, &cs);
    xb->v[0] = cs * tp->dq[0] + sn * tp->dq[1];
    xb->v[1] = -sn * tp->dq[0] + cs * tp->dq[1];
    xb->v[2] = tp->dq[2];
}

/* dphi_i/ds = (n_i . v_c,i) / b, v_c the base velocity at the contact per unit s_dot. */
static void phi_slopes(const pcw_topp_t *tp, const float phi[4], float s, float out[4])
{
    const pcw_params_t *p = &tp->params;
    pcw_vec3_t xb;
    unit_twist(tp, s, &xb);
    for (size_t i = 0; i < 4; i++) {
        float sp, cp;
        pcw_kin_sincos(p->beta[i] - phi[i], &sp, &cp);
        const float pcx = tp->ps[i][0] + p->b * cp;
        const float pcy = tp->ps[i][1] + p->b * sp;
        const float vcx = xb.v[0] - xb.v[2] * pcy;
        const float vcy = xb.v[1] + xb.v[2] * pcx;
        out[i] = (-sp * vcx + cp * vcy) / p->b;
    }
}

/* ---- the LP ----------------------------------------------------------------------------- */

static float dot7(const float *a, const float *b)
{
    float acc = 0.0f;
    for (size_t j = 0; j < PCW_TOPP_NV; j++) {
        acc += a[j] * b[j];
    }
    return acc;
}

/* Cholesky solve of (A_W A_W^T) lam = rhs, k <= 7; false if singular. */
static bool gram_solve(const pcw_topp_lp_t *lp, const float rhs[PCW_TOPP_NV], float lam[PCW_TOPP_NV])
{
    const size_t k = lp->nw;
    float l[PCW_TOPP_NV][PCW_TOPP_NV];
    for (size_t i = 0; i < k; i++) {
        for (size_t j = 0; j <= i; j++) {
            float sum = dot7(lp->a[lp->w[i]], lp->a[lp->w[j]]);
            for (size_t q = 0; q < j; q++) {
                sum -= l[i][q] * l[j][q];
            }
            if (i == j) {
                if (!(sum > 1.0e-6f)) {
                    return false;
                }
                l[i][i] = sqrtf(sum);
            } else {
                l[i][j] = sum / l[j][j];
            }
        }
    }
    float y[PCW_TOPP_NV];
    for (size_t i = 0; i < k; i++) {
        float sum = rhs[i];
        for (size_t q = 0; q < i; q++) {
            sum -= l[i][q] * y[q];
        }
        y[i] = sum / l[i][i];
    }
    for (size_t ii = k; ii-- > 0;) {
        float sum = y[ii];
        for (size_t q = ii + 1; q < k; q++) {
            sum -= l[q][ii] * lam[q];
        }
        lam[ii] = sum / l[ii][ii];
    }
    return true;
}

typedef enum { LP_RUNNING = 0, LP_OPTIMAL, LP_FAILED } lp_state_t;

/* One active-set iteration (maximise c . z). */
static lp_state_t lp_iter(pcw_topp_lp_t *lp, float slack[PCW_TOPP_ROWS])
{
    float lam[PCW_TOPP_NV] = {0.0f};
    float d[PCW_TOPP_NV];
    memcpy(d, lp->c, sizeof(d));
    if (lp->nw > 0u) {
        float rhs[PCW_TOPP_NV];
        for (size_t i = 0; i < lp->nw; i++) {
            rhs[i] = dot7(lp->a[lp->w[i]], lp->c);
        }
        if (!gram_solve(lp, rhs, lam)) {
            return LP_FAILED;
        }
        for (size_t i = 0; i < lp->nw; i++) {
            const float *ai = lp->a[lp->w[i]];
            for (size_t j = 0; j < PCW_TOPP_NV; j++) {
                d[j] -= lam[i] * ai[j];
            }
        }
    }
    const float dn = (lp->nw >= lp->n_eff) ? 0.0f : dot7(d, d); /* a vertex: d = 0 */
    if (dn > DIR_TOL) {
        /* ratio test along d */
        float ad[PCW_TOPP_ROWS];
        float tbest = INFINITY;
        size_t jbest = PCW_TOPP_ROWS;
        /* rows and c have unit norm: the rounding of a . d is ~1e-7 whatever |d| is */
        const float dtol = 1.0e-5f;
        uint32_t inw[(PCW_TOPP_ROWS + 31) / 32] = {0u};
        for (size_t i = 0; i < lp->nw; i++) {
            inw[lp->w[i] / 32u] |= 1u << (lp->w[i] % 32u);
        }
        for (size_t j = 0; j < lp->m; j++) {
            ad[j] = dot7(lp->a[j], d);
            const size_t pj = j ^ 1u; /* the opposite row of a pair (box, x bounds, coupling) */
            const bool paired = (j < lp->n_box || j >= lp->n_box + POLY_ROWS) && pj < lp->m;
            if (((inw[j / 32u] >> (j % 32u)) & 1u) || (paired && ((inw[pj / 32u] >> (pj % 32u)) & 1u))) {
                continue;
            }
            if (ad[j] > dtol) {
                const float t = fmax2(slack[j], 0.0f) / ad[j];
                if (t < tbest) {
                    tbest = t;
                    jbest = j;
                }
            }
        }
        if (jbest == PCW_TOPP_ROWS || !isfinite(tbest) || lp->nw >= PCW_TOPP_NV) {
            return LP_FAILED; /* unbounded (the caps bound every LP) or no room */
        }
        for (size_t j = 0; j < PCW_TOPP_NV; j++) {
            lp->z[j] += tbest * d[j];
        }
        for (size_t j = 0; j < lp->m; j++) {
            slack[j] -= tbest * ad[j];
        }
        slack[jbest] = 0.0f;
        lp->w[lp->nw++] = (uint8_t)jbest;
        return LP_RUNNING;
    }
    /* stationary on the working set: optimal unless a multiplier is negative */
    size_t imin = 0;
    float lmin = 0.0f;
    for (size_t i = 0; i < lp->nw; i++) {
        if (lam[i] < lmin) {
            lmin = lam[i];
            imin = i;
        }
    }
    if (!(lmin < -MULT_TOL)) {
        return LP_OPTIMAL;
    }
    for (size_t i = imin + 1; i < lp->nw; i++) {
        lp->w[i - 1] = lp->w[i];
    }
    lp->nw--;
    return LP_RUNNING;
}

/* ---- one grid point's rows -------------------------------------------------------------- */

/* Orthonormal basis of the null space of J_I^T (8 x 5) and the minimum-norm particular solution
 * operator Gp = Q1 R^-T (J_I = Q1 R, modified Gram-Schmidt). */
static bool null_basis(const pcw_mat8x3_t *ji, float q1[3][8], float rinv_t[3][3], float nb[NULL_DIM][8])
{
    float r[3][3] = {{0.0f}};
    for (size_t c = 0; c < 3; c++) {
        float v[8];
        for (size_t j = 0; j < 8; j++) {
            v[j] = ji->m[j][c];
        }
        for (size_t k = 0; k < c; k++) {
            float d = 0.0f;
            for (size_t j = 0; j < 8; j++) {
                d += q1[k][j] * v[j];
            }
            r[k][c] = d;
            for (size_t j = 0; j < 8; j++) {
                v[j] -= d * q1[k][j];
            }
        }
        float nn = 0.0f;
        for (size_t j = 0; j < 8; j++) {
            nn += v[j] * v[j];
        }
        if (!(nn > 1.0e-12f)) {
            return false;
        }
        const float inv = 1.0f / sqrtf(nn);
        r[c][c] = nn * inv;
        for (size_t j = 0; j < 8; j++) {
            q1[c][j] = v[j] * inv;
        }
    }
    /* R^-T (lower triangular): columns of the inverse of R, transposed */
    float ri[3][3] = {{0.0f}};
    for (size_t c = 0; c < 3; c++) {
        for (size_t i = 3; i-- > 0;) {
            float sum = (i == c) ? 1.0f : 0.0f;
            for (size_t k = i + 1; k < 3; k++) {
                sum -= r[i][k] * ri[k][c];
            }
            ri[i][c] = sum / r[i][i];
        }
    }
    for (size_t i = 0; i < 3; i++) {
        for (size_t j = 0; j < 3; j++) {
            rinv_t[i][j] = ri[j][i];
        }
    }
    size_t found = 0;
    for (size_t e = 0; e < 8 && found < NULL_DIM; e++) {
        float v[8] = {0.0f};
        v[e] = 1.0f;
        for (size_t pass = 0; pass < 2; pass++) {
            for (size_t k = 0; k < 3 + found; k++) {
                const float *qk = (k < 3) ? q1[k] : nb[k - 3];
                float d = 0.0f;
                for (size_t j = 0; j < 8; j++) {
                    d += qk[j] * v[j];
                }
                for (size_t j = 0; j < 8; j++) {
                    v[j] -= d * qk[j];
                }
            }
        }
        float nn = 0.0f;
        for (size_t j = 0; j < 8; j++) {
            nn += v[j] * v[j];
        }
        if (nn > 0.09f) {
            const float inv = 1.0f / sqrtf(nn);
            for (size_t j = 0; j < 8; j++) {
                nb[found][j] = v[j] * inv;
            }
            found++;
        }
    }
    return found == NULL_DIM;
}

/* Gp = Q1 R^-T f */
static void particular(const float q1[3][8], const float rinv_t[3][3], const pcw_vec3_t *f, float g[8])
{
    float y[3];
    for (size_t i = 0; i < 3; i++) {
        y[i] = rinv_t[i][0] * f->v[0] + rinv_t[i][1] * f->v[1] + rinv_t[i][2] * f->v[2];
    }
    for (size_t j = 0; j < 8; j++) {
        g[j] = q1[0][j] * y[0] + q1[1][j] * y[1] + q1[2][j] * y[2];
    }
}

static void add_row(pcw_topp_lp_t *lp, const float a[PCW_TOPP_NV], float b)
{
    float nn = dot7(a, a);
    const float inv = (nn > 1.0e-20f) ? 1.0f / sqrtf(nn) : 1.0f;
    for (size_t j = 0; j < PCW_TOPP_NV; j++) {
        lp->a[lp->m][j] = a[j] * inv;
    }
    lp->b[lp->m] = b * inv;
    lp->m++;
}

static void raw_add(pcw_topp_t *tp, const float a[PCW_TOPP_NV], float b)
{
    memcpy(tp->raw_a[tp->raw_m], a, sizeof(tp->raw_a[0]));
    tp->raw_b[tp->raw_m] = b;
    tp->raw_m++;
}

/* The rows of grid point i in the scaled variables z (u = scale0 z0, x = scale1 z1, w = ...):
 * actuator box, friction polygons at Q_i(u), 0 <= x <= cap. */
static pcw_status_t build_raw(pcw_topp_t *tp, size_t i)
{
    const pcw_params_t *p = &tp->params;
    const float s = tp->prof.s[i];
    pcw_kin_t k;
    pcw_status_t st = pcw_kin_update(&k, p, tp->phi[i]);
    if (st != PCW_OK) {
        return st;
    }
    pcw_vec3_t xb, a1, a2;
    unit_twist(tp, s, &xb);
    a1 = xb; /* base acceleration per unit u: R^T q'_xy and q'_theta */
    a2.v[0] = tp->dq[2] * xb.v[1];
    a2.v[1] = -tp->dq[2] * xb.v[0];
    a2.v[2] = 0.0f;
    pcw_mat3_t lam;
    pcw_vec3_t mu1, fa, fx, fc;
    st = pcw_dyn_model(p, &k, &xb, &lam, &mu1);
    if (st != PCW_OK) {
        return st;
    }
    pcw_mat3_mulv(&lam, &a1, &fa);
    pcw_mat3_mulv(&lam, &a2, &fx);
    for (size_t j = 0; j < 3; j++) {
        fx.v[j] += mu1.v[j];
    }
    float q0[4], q1l[4];
    const float acc1[2] = {xb.v[0], xb.v[1]};
    if (pcw_ground_wheel_loads(p, &k, NULL, q0) != PCW_OK || pcw_ground_wheel_loads(p, &k, acc1, q1l) != PCW_OK) {
        return PCW_ERR_SINGULAR;
    }
    /* the compensation with each wheel's load (as the control step), exact signs: affine in u */
    float qd[8], sd[4];
    (void)pcw_kin_joint_rates(&k, &xb, qd, sd);
    pcw_vec3_t fc1;
    /* smooth signs at the rates of s_dot = 1 m/s: saturated while the wheels roll and the
     * casters swing, zero for the creep of aligned casters (whose exact sign is arbitrary) */
    pcw_ground_compensation_c(&tp->gc, pcw_ground_inv_eps(p->eps_roll), pcw_ground_inv_eps(p->eps_twist), &k,
                              qd, sd, q0, &fc);
    pcw_ground_compensation_c(&tp->gc, pcw_ground_inv_eps(p->eps_roll), pcw_ground_inv_eps(p->eps_twist), &k,
                              qd, sd, q1l, &fc1);
    for (size_t j = 0; j < 3; j++) {
        fa.v[j] += fc1.v[j] - fc.v[j];
    }
    float qb[3][8], rit[3][3];
    float(*nb)[8] = tp->ws_null; /* scratch in the state: the stack stays below 1.5 KiB */
    if (!null_basis(&k.J_I, qb, rit, nb)) {
        return PCW_ERR_SINGULAR;
    }
    float ga[8], gx[8], g0[8];
    particular(qb, rit, &fa, ga);
    particular(qb, rit, &fx, gx);
    particular(qb, rit, &fc, g0);
    /* joint j as coef[j] . z + g0[j] */
    float(*coef)[PCW_TOPP_NV] = tp->ws_coef;
    for (size_t j = 0; j < 8; j++) {
        coef[j][VU] = ga[j] * tp->scale[VU];
        coef[j][VX] = gx[j]; /* x unscaled here: its scale is per point (build_point) */
        for (size_t q = 0; q < NULL_DIM; q++) {
            coef[j][2 + q] = nb[q][j] * tp->scale[2 + q];
        }
    }
    const float m = p->plan_margin;
    tp->raw_m = 0;
    for (size_t j = 0; j < 8; j++) {
        const float tmax = m * (((j & 1u) == 0u) ? p->tau_roll_max : p->tau_steer_max);
        /* the friction polygon already bounds |Gamma_j| by (r | b) m mu Q_max: then the
         * actuator row cannot bind (the default limits: never) */
        const float fric = (((j & 1u) == 0u) ? p->r : p->b) * m * p->mu * tp->q_max;
        if (tmax >= fric) {
            continue;
        }
        float neg[PCW_TOPP_NV];
        for (size_t q = 0; q < PCW_TOPP_NV; q++) {
            neg[q] = -coef[j][q];
        }
        raw_add(tp, coef[j], tmax - g0[j]);
        raw_add(tp, neg, tmax + g0[j]);
    }
    /* Per wheel two polygons of radius m mu Q_i(u): on Gamma / (r, b) (what the allocation
     * limits) and on the contact force, which differs from it by the rolling resistance
     * (M_R = f_o Q r opposes the spin, so a braking wheel's contact force is |Gamma_rho| / r +
     * f_o Q). Both have the same edge normals n_k, so their intersection is one row per edge:
     * n_k . Gamma/(r, b) <= (m mu cos(pi/K) - f_o max(0, -n_k,rho sgn(rho_dot))) Q_i(u). */
    tp->raw_box = tp->raw_m;
    /* inside the allocation's 24-gon too: the 16-gon inscribed in the 24-gon's inner circle */
    const float rad = m * p->mu * cosf(TOPP_PI / (float)PCW_TOPP_POLY) * PCW_DIST_POLY_COS;
    const float ir = 1.0f / p->r, ib = 1.0f / p->b;
    for (size_t w = 0; w < 4; w++) {
        const float qa = q1l[w] - q0[w];
        const float sgn = (qd[2 * w] > 0.0f) ? 1.0f : ((qd[2 * w] < 0.0f) ? -1.0f : 0.0f);
        for (size_t e = 0; e < PCW_TOPP_POLY; e++) {
            const float ce = tp->poly[e][0], se = tp->poly[e][1];
            const float rk = rad - p->f_o * fmax2(0.0f, -ce * sgn);
            float row[PCW_TOPP_NV];
            for (size_t q = 0; q < PCW_TOPP_NV; q++) {
                row[q] = ce * ir * coef[2 * w][q] + se * ib * coef[2 * w + 1][q];
            }
            row[VU] -= rk * qa * tp->scale[VU];
            raw_add(tp, row, rk * q0[w] - (ce * ir * g0[2 * w] + se * ib * g0[2 * w + 1]));
        }
    }
    /* no wheel unloaded below PCW_TOPP_Q_MIN of its static share (a lifting wheel slides on
     * any force): Q_i(u) = q0 + qa u >= q_min */
    const float qmin = PCW_TOPP_Q_MIN * pcw_params_wheel_load(p);
    for (size_t w = 0; w < 4; w++) {
        float row[PCW_TOPP_NV] = {0.0f};
        row[VU] = -(q1l[w] - q0[w]) * tp->scale[VU];
        raw_add(tp, row, q0[w] - qmin);
    }
    /* the joint-rate cap of x (the jerk cap depends on s: build_point) */
    float rmax = 0.0f;
    for (size_t j = 0; j < 8; j++) {
        rmax = fmax2(rmax, fabsf(qd[j]));
    }
    tp->raw_cap = (rmax > 0.0f) ? (PCW_TOPP_RATE_MAX / rmax) * (PCW_TOPP_RATE_MAX / rmax) : 1.0e6f;
    return PCW_OK;
}

/* The LP rows of grid point i in the scaled variables z (u = scale0 z0, x = scale1 z1, w = ...):
 * actuator box, friction polygons at Q_i(u), wheel loads, 0 <= x <= cap, normalised. The
 * kinematic part (build_raw) is reused while the steering angles and the heading are those of
 * the last build (the cruise: casters aligned, every point alike). */
static pcw_status_t build_point(pcw_topp_t *tp, size_t i)
{
    const pcw_params_t *p = &tp->params;
    pcw_topp_lp_t *lp = &tp->lp;
    const float s = tp->prof.s[i];
    bool same = tp->raw_valid && tp->dq[2] == 0.0f;
    for (size_t w = 0; w < 4 && same; w++) {
        const float d = tp->phi[i][w] - tp->raw_phi[w];
        same = (d < PCW_TOPP_REUSE_RAD) && (d > -PCW_TOPP_REUSE_RAD);
    }
    if (!same) {
        tp->raw_valid = false;
        const pcw_status_t st = build_raw(tp, i);
        if (st != PCW_OK) {
            return st;
        }
        memcpy(tp->raw_phi, tp->phi[i], sizeof(tp->raw_phi));
        tp->raw_valid = true;
    }
    lp->m = 0;
    for (size_t r = 0; r < tp->raw_m; r++) {
        float row[PCW_TOPP_NV];
        memcpy(row, tp->raw_a[r], sizeof(row));
        row[VX] *= tp->scale[VX];
        add_row(lp, row, tp->raw_b[r]);
    }
    lp->n_box = tp->raw_box;
    const float jr = cbrtf(p->plan_jerk);
    const float dend = fmin2(s, tp->prof.length - s);
    const float vj = 0.5f * jr * cbrtf(36.0f * dend * dend);
    const float cap = fmin2(tp->raw_cap, vj * vj);
    float rx[PCW_TOPP_NV] = {0.0f};
    rx[VX] = -1.0f;
    add_row(lp, rx, 0.0f);
    rx[VX] = 1.0f;
    add_row(lp, rx, cap / tp->scale[VX]);
    return PCW_OK;
}

/* ---- phases ----------------------------------------------------------------------------- */

pcw_status_t pcw_topp_begin(pcw_topp_t *tp, const pcw_params_t *p, const pcw_vec3_t *start,
                            const pcw_vec3_t *goal, const float phi0[4])
{
    if (tp == NULL || p == NULL || start == NULL || goal == NULL || phi0 == NULL) {
        return PCW_ERR_ARG;
    }
    if (!pcw_isfinite_n(start->v, 3) || !pcw_isfinite_n(goal->v, 3) || !pcw_isfinite_n(phi0, 4)) {
        return PCW_ERR_NONFINITE;
    }
    memset(tp, 0, sizeof(*tp));
    tp->params = *p;
    tp->start = *start;
    tp->goal = *goal;
    const float rr = p->h + p->b;
    const float d0 = goal->v[0] - start->v[0], d1 = goal->v[1] - start->v[1];
    const float d2 = goal->v[2] - start->v[2];
    const float len = sqrtf(d0 * d0 + d1 * d1 + rr * rr * d2 * d2);
    if (!(len > 1.0e-4f) || !isfinite(len)) {
        tp->phase = PCW_TOPP_PHASE_FAILED;
        tp->fail = PCW_TOPP_FAIL_NUMERIC;
        return PCW_OK;
    }
    tp->dq[0] = d0 / len;
    tp->dq[1] = d1 / len;
    tp->dq[2] = d2 / len;
    tp->prof.length = len;
    const float q = pcw_params_wheel_load(p);
    tp->scale[VU] = p->mu * p->g;
    tp->scale[VX] = fmax2(p->mu * p->g * len, 0.01f);
    for (size_t j = 2; j < PCW_TOPP_NV; j++) {
        tp->scale[j] = p->mu * q * p->r;
    }
    for (size_t e = 0; e < PCW_TOPP_POLY; e++) {
        pcw_kin_sincos(2.0f * TOPP_PI * (float)e / (float)PCW_TOPP_POLY, &tp->poly[e][1], &tp->poly[e][0]);
    }
    for (size_t i = 0; i < 4; i++) {
        float sb, cb;
        pcw_kin_sincos(p->beta[i], &sb, &cb);
        tp->ps[i][0] = p->h * cb;
        tp->ps[i][1] = p->h * sb;
    }
    pcw_status_t gst = pcw_ground_coeffs(p, &tp->gc);
    if (gst != PCW_OK) {
        return gst;
    }
    /* the largest load any wheel can have (loads from an acceleration of at most mu g) */
    tp->q_max = pcw_params_wheel_load(p) + pcw_params_mass_height(p) * p->mu * p->g / (p->h - p->b);
    memcpy(tp->phi_run, phi0, sizeof(tp->phi_run));
    memcpy(tp->phi[0], phi0, sizeof(tp->phi[0]));
    tp->prof.s[0] = 0.0f;
    tp->n = 1;
    tp->s_run = 0.0f;
    tp->s_next = 0.0f;
    tp->phase = PCW_TOPP_PHASE_GRID;
    return PCW_OK;
}

static void fail(pcw_topp_t *tp, pcw_topp_fail_t why)
{
    tp->fail = why;
    tp->phase = PCW_TOPP_PHASE_FAILED;
}

/* Grid phase: picks the next point, then integrates phi up to it, one RK2 step per unit. */
static void grid_step(pcw_topp_t *tp, int32_t *budget)
{
    const float len = tp->prof.length;
    if (!(tp->s_next > tp->s_run)) {
        float sl[4];
        phi_slopes(tp, tp->phi_run, tp->s_run, sl);
        float smax = 0.0f;
        for (size_t i = 0; i < 4; i++) {
            smax = fmax2(smax, fabsf(sl[i]));
        }
        tp->slope_max = smax;
        const float left = (float)(PCW_TOPP_N - tp->n);
        float d = 2.5f * len / (float)PCW_TOPP_N;
        if (smax > 0.0f) {
            d = fmin2(d, PCW_TOPP_DPHI / smax);
        }
        /* graded towards both ends, where the jerk-limited ramps are (x ~ d^(4/3)) */
        d = fmin2(d, PCW_TOPP_END_GRADE * fmin2(tp->s_run, len - tp->s_run) + PCW_TOPP_END_STEP);
        if (left < 8.0f) {
            d = fmax2(d, (len - tp->s_run) / left); /* the last points share what is left */
        }
        float sn = tp->s_run + d;
        if (sn > len - 0.3f * d || tp->n == PCW_TOPP_N - 1) {
            sn = len;
        }
        tp->s_next = sn;
        *budget -= 1;
        return;
    }
    /* RK2 steps of 0.1 b while a caster swings, 0.5 b once they all follow (|dphi/ds| < 1/m) */
    const float hmax = ((tp->slope_max > 1.0f) ? STEP_B : 5.0f * STEP_B) * tp->params.b;
    const float h = fmin2(hmax, tp->s_next - tp->s_run);
    float k1[4], k2[4], mid[4];
    phi_slopes(tp, tp->phi_run, tp->s_run, k1);
    tp->slope_max = 0.0f;
    for (size_t i = 0; i < 4; i++) {
        mid[i] = tp->phi_run[i] + 0.5f * h * k1[i];
        tp->slope_max = fmax2(tp->slope_max, k1[i] < 0.0f ? -k1[i] : k1[i]);
    }
    phi_slopes(tp, mid, tp->s_run + 0.5f * h, k2);
    for (size_t i = 0; i < 4; i++) {
        tp->phi_run[i] += h * k2[i];
    }
    tp->s_run = (tp->s_next - tp->s_run <= hmax) ? tp->s_next : tp->s_run + h;
    *budget -= 1;
    if (!pcw_isfinite_n(tp->phi_run, 4)) {
        fail(tp, PCW_TOPP_FAIL_NUMERIC);
        return;
    }
    if (tp->s_run >= tp->s_next) {
        const size_t n = tp->n;
        tp->prof.s[n] = tp->s_next;
        memcpy(tp->phi[n], tp->phi_run, sizeof(tp->phi[n]));
        tp->n++;
        if (tp->s_next >= len) {
            tp->prof.n = tp->n;
            tp->h[tp->n - 1] = 0.0f;
            tp->i = (uint16_t)(tp->n - 1);
            tp->setup_done = false;
            tp->warm_n = 0;
            tp->phase = PCW_TOPP_PHASE_BACKWARD;
        }
    }
}

/* Starts the LP of the current point: warm from the last active set if its point is feasible,
 * else from z_cold (feasible by construction). */
static void lp_start(pcw_topp_t *tp, const float z_cold[PCW_TOPP_NV], float slack[PCW_TOPP_ROWS])
{
    pcw_topp_lp_t *lp = &tp->lp;
    bool warm = false;
    if (tp->warm_n > 0u) {
        lp->nw = tp->warm_n;
        memcpy(lp->w, tp->warm, sizeof(lp->w));
        float bw[PCW_TOPP_NV], lam[PCW_TOPP_NV];
        for (size_t i = 0; i < lp->nw; i++) {
            bw[i] = lp->b[lp->w[i]];
        }
        if (gram_solve(lp, bw, lam)) {
            float z[PCW_TOPP_NV] = {0.0f};
            for (size_t i = 0; i < lp->nw; i++) {
                for (size_t j = 0; j < PCW_TOPP_NV; j++) {
                    z[j] += lam[i] * lp->a[lp->w[i]][j];
                }
            }
            if (lp->c[VX] == 0.0f) {
                z[VX] = z_cold[VX]; /* forward pass: x is fixed (its coefficients are zero) */
            }
            /* slacks at the warm point; feasible if none is below -FEAS_TOL */
            warm = true;
            for (size_t j = 0; j < lp->m; j++) {
                slack[j] = lp->b[j] - dot7(lp->a[j], z);
                warm = warm && (slack[j] > -FEAS_TOL);
            }
            if (warm) {
                memcpy(lp->z, z, sizeof(z));
            }
        }
    }
    if (!warm) {
        lp->nw = 0;
        memcpy(lp->z, z_cold, sizeof(lp->z));
        for (size_t j = 0; j < lp->m; j++) {
            slack[j] = lp->b[j] - dot7(lp->a[j], lp->z);
        }
    }
    lp->iter = 0;
}

/* Runs the current LP by up to *budget iterations; true when it has finished (see st). */
static bool lp_run(pcw_topp_t *tp, int32_t *budget, lp_state_t *st, float slack[PCW_TOPP_ROWS])
{
    pcw_topp_lp_t *lp = &tp->lp;
    while (*budget > 0) {
        *budget -= PCW_TOPP_LP_COST;
        tp->lp_iterations++;
        lp->iter++;
        *st = lp_iter(lp, slack);
        if (*st != LP_RUNNING) {
            return true;
        }
        if (lp->iter >= PCW_TOPP_LP_ITER) {
            *st = LP_FAILED;
            return true;
        }
    }
    return false;
}

/* The scale of x at point i: what one step of the scale of u adds to H_{i+1} (u and x of the
 * same size in the LP however short the segment). */
static float x_scale(const pcw_topp_t *tp, size_t i)
{
    const float d = tp->prof.s[i + 1] - tp->prof.s[i];
    return tp->h[i + 1] + 2.0f * d * tp->scale[VU];
}

/* Runs point i's LP by the budget; true once it is optimal (its active set kept as the next
 * point's warm start, the point's x scale restored); on an LP failure the plan fails. */
static bool lp_advance(pcw_topp_t *tp, size_t i, int32_t *budget, float slack[PCW_TOPP_ROWS])
{
    lp_state_t st = LP_RUNNING;
    if (!lp_run(tp, budget, &st, slack)) {
        return false;
    }
    if (st != LP_OPTIMAL) {
        fail(tp, PCW_TOPP_FAIL_LP);
        return false;
    }
    tp->scale[VX] = x_scale(tp, i);
    tp->warm_n = tp->lp.nw;
    memcpy(tp->warm, tp->lp.w, sizeof(tp->warm));
    tp->setup_done = false;
    return true;
}

static void backward_step(pcw_topp_t *tp, int32_t *budget)
{
    pcw_topp_lp_t *lp = &tp->lp;
    if (tp->i == 0u) {
        tp->i = 0;
        tp->x[0] = 0.0f;
        tp->setup_done = false;
        tp->warm_n = 0;
        tp->phase = PCW_TOPP_PHASE_FORWARD;
        return;
    }
    const size_t i = (size_t)tp->i - 1u;
    float *slack = lp->slack;
    if (!tp->setup_done) {
        if (*budget < PCW_TOPP_SETUP_COST) {
            *budget = 0; /* a point's set-up is not split: it starts with the next call */
            return;
        }
        *budget -= PCW_TOPP_SETUP_COST;
        const float d = tp->prof.s[i + 1] - tp->prof.s[i];
        tp->scale[VX] = x_scale(tp, i);
        if (build_point(tp, i) != PCW_OK) {
            fail(tp, PCW_TOPP_FAIL_NUMERIC);
            return;
        }
        float row[PCW_TOPP_NV] = {0.0f};
        row[VU] = 2.0f * d * tp->scale[VU];
        row[VX] = tp->scale[VX];
        add_row(lp, row, tp->h[i + 1]);
        row[VU] = -row[VU];
        row[VX] = -row[VX];
        add_row(lp, row, 0.0f);
        for (size_t j = 0; j < lp->m; j++) {
            if (lp->b[j] < -FEAS_TOL) {
                fail(tp, PCW_TOPP_FAIL_REST);
                return;
            }
        }
        memset(lp->c, 0, sizeof(lp->c));
        lp->c[VX] = 1.0f;
        lp->n_eff = PCW_TOPP_NV;
        const float z0[PCW_TOPP_NV] = {0.0f};
        lp_start(tp, z0, slack);
        tp->setup_done = true;
        return;
    }
    if (!lp_advance(tp, i, budget, slack)) {
        return;
    }
    tp->h[i] = fmax2(lp->z[VX] * tp->scale[VX], 0.0f);
    memcpy(tp->zb[i], lp->z, sizeof(lp->z));
    tp->i = (uint16_t)i;
}

static void finish_profile(pcw_topp_t *tp)
{
    pcw_topp_profile_t *pr = &tp->prof;
    const size_t n = tp->n;
    tp->x[n - 1] = 0.0f;
    pr->t[0] = 0.0f;
    for (size_t i = 0; i < n; i++) {
        pr->v[i] = sqrtf(fmax2(tp->x[i], 0.0f));
    }
    for (size_t i = 0; i + 1 < n; i++) {
        const float vs = pr->v[i] + pr->v[i + 1];
        if (!(vs > 0.0f)) {
            fail(tp, PCW_TOPP_FAIL_NUMERIC);
            return;
        }
        pr->t[i + 1] = pr->t[i] + 2.0f * (pr->s[i + 1] - pr->s[i]) / vs;
    }
    if (!isfinite(pr->t[n - 1]) || pr->t[n - 1] > tp->params.plan_t_max) {
        fail(tp, PCW_TOPP_FAIL_TIME);
        return;
    }
    tp->phase = PCW_TOPP_PHASE_DONE;
}

static void forward_step(pcw_topp_t *tp, int32_t *budget)
{
    pcw_topp_lp_t *lp = &tp->lp;
    const size_t i = tp->i;
    if (i + 1u >= tp->n) {
        finish_profile(tp);
        return;
    }
    float *slack = lp->slack;
    const float xi = fmin2(tp->x[i], tp->h[i]);
    const float d = tp->prof.s[i + 1] - tp->prof.s[i];
    if (!tp->setup_done) {
        if (*budget < PCW_TOPP_SETUP_COST) {
            *budget = 0; /* a point's set-up is not split: it starts with the next call */
            return;
        }
        *budget -= PCW_TOPP_SETUP_COST;
        tp->scale[VX] = x_scale(tp, i);
        if (build_point(tp, i) != PCW_OK) {
            fail(tp, PCW_TOPP_FAIL_NUMERIC);
            return;
        }
        /* x fixed at x_i */
        const float zx = xi / tp->scale[VX];
        for (size_t j = 0; j < lp->m; j++) {
            lp->b[j] -= lp->a[j][VX] * zx;
            lp->a[j][VX] = 0.0f;
        }
        float row[PCW_TOPP_NV] = {0.0f};
        row[VU] = 2.0f * d * tp->scale[VU];
        add_row(lp, row, tp->h[i + 1] - xi);
        row[VU] = -row[VU];
        add_row(lp, row, xi);
        memset(lp->c, 0, sizeof(lp->c));
        lp->c[VU] = 1.0f;
        lp->n_eff = PCW_TOPP_NV - 1; /* x is fixed */
        float zc[PCW_TOPP_NV];
        const float lamb = (tp->h[i] > 0.0f) ? xi / tp->h[i] : 0.0f;
        for (size_t j = 0; j < PCW_TOPP_NV; j++) {
            zc[j] = lamb * tp->zb[i][j];
        }
        zc[VX] = zx;
        lp_start(tp, zc, slack);
        tp->setup_done = true;
        return;
    }
    if (!lp_advance(tp, i, budget, slack)) {
        return;
    }
    const float u = lp->z[VU] * tp->scale[VU];
    tp->x[i + 1] = fmin2(fmax2(xi + 2.0f * d * u, 0.0f), tp->h[i + 1]);
    tp->i = (uint16_t)(i + 1u);
}

pcw_status_t pcw_topp_iterate(pcw_topp_t *tp, int32_t budget, bool *done)
{
    if (tp == NULL || done == NULL) {
        return PCW_ERR_ARG;
    }
    const int32_t b0 = budget;
    while (budget > 0 && tp->phase != PCW_TOPP_PHASE_DONE && tp->phase != PCW_TOPP_PHASE_FAILED) {
        switch (tp->phase) {
        case PCW_TOPP_PHASE_GRID:
            grid_step(tp, &budget);
            break;
        case PCW_TOPP_PHASE_BACKWARD:
            backward_step(tp, &budget);
            break;
        case PCW_TOPP_PHASE_FORWARD:
            forward_step(tp, &budget);
            break;
        case PCW_TOPP_PHASE_IDLE:
        case PCW_TOPP_PHASE_DONE:
        case PCW_TOPP_PHASE_FAILED:
            budget = 0;
            break;
        }
    }
    tp->units += (uint32_t)(b0 - (budget > 0 ? budget : 0));
    *done = (tp->phase == PCW_TOPP_PHASE_DONE || tp->phase == PCW_TOPP_PHASE_FAILED);
    return (tp->phase == PCW_TOPP_PHASE_IDLE) ? PCW_ERR_NOT_READY : PCW_OK;
}

void pcw_topp_profile_eval(const pcw_topp_profile_t *pr, float t, float *s, float *sd, float *sdd)
{
    const size_t n = pr->n;
    if (n < 2u || t >= pr->t[n - 1]) {
        *s = (n > 0u) ? pr->s[n - 1] : 0.0f;
        *sd = 0.0f;
        *sdd = 0.0f;
        return;
    }
    if (t <= 0.0f) {
        *s = pr->s[0];
        *sd = 0.0f;
        *sdd = 0.0f;
        return;
    }
    size_t lo = 0, hi = n - 1; /* t[lo] <= t < t[hi] */
    while (hi - lo > 1u) {
        const size_t mid = (lo + hi) / 2u;
        if (pr->t[mid] <= t) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    const float ds = pr->s[lo + 1] - pr->s[lo];
    const float u = (pr->v[lo + 1] * pr->v[lo + 1] - pr->v[lo] * pr->v[lo]) / (2.0f * ds);
    const float tau = t - pr->t[lo];
    *s = fmin2(pr->s[lo] + pr->v[lo] * tau + 0.5f * u * tau * tau, pr->s[lo + 1]);
    *sd = pr->v[lo] + u * tau;
    *sdd = u;
}
