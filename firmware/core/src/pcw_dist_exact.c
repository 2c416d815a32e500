/*
 * pcw_dist_exact.c - the exact torque allocation at the limits (pcw_dist.h, MATH.md §6a).
 *
 * Problem, with Gp the scheme's unconstrained solution (J_I^T Gp = F) and C the limit set (per
 * wheel i a convex polygon in (tau_rho_i, tau_phi_i): the box |tau_j| <= T_j and optionally the
 * inscribed friction polygon):
 *   feasible   (F in J_I^T C):  G = argmin |G - Gp|^2  s.t. J_I^T G = F, G in C;
 *   infeasible:                 alpha = max{a in [0,1] : a F in J_I^T C}, then
 *                               G = argmin |G - alpha Gp|^2  s.t. J_I^T G = alpha F, G in C.
 * Both are one parametric problem in the limit scale s >= 1 (G = H / s, alpha = 1 / s):
 *   H(s) = argmin |H - Gp|^2  s.t. J_I^T H = F, H in s C,
 * because |G - alpha Gp|^2 = alpha^2 |H - Gp|^2 and J_I^T G = alpha F <=> J_I^T H = F. H(s) is
 * piecewise affine in s. The homotopy starts at s0 = the smallest scale that holds Gp (H = Gp, no
 * constraint active) and follows s down to 1; at each breakpoint one constraint enters the active
 * set (a wheel's point reaches it) or leaves it (its multiplier reaches zero). It ends at s = 1
 * (feasible: the exact optimum) or earlier, at the s* where a constraint must enter that is
 * linearly dependent on the active ones and no active one can leave for it: then nothing in
 * s C satisfies J_I^T H = F for s < s* (the Farkas certificate is the dependency's signs), so
 * alpha = 1 / s* is the largest deliverable fraction and H(s*) / s* its closest allocation.
 *
 * Per segment the active set fixes, per wheel, a projector P_i onto its free directions (identity,
 * an edge's tangent, or zero at a vertex) and a point q_i per unit s on its active constraints:
 *   H_i = s q_i + P_i (Gp_i + J_i lambda),  S lambda = F - sum J_i^T P_i Gp_i - s sum J_i^T q_i,
 *   S = sum_i J_i^T P_i J_i (3x3), multipliers from Gp_i + J_i lambda - H_i = sum_k mu_k a_k.
 * One 3x3 Cholesky and two solves per segment; breakpoints by comparing each constraint at the
 * best s found so far (no division unless it improves). Warm start: the last step's active set is
 * tried first and accepted if its KKT conditions (or its infeasibility certificate) hold.
 */
#include <math.h>
#include <string.h>

#include "pcw/pcw_dist.h"
#include "pcw/pcw_mat.h"

/* Tolerances, relative to the constraint's bound (feasibility), to the largest multiplier scale
 * (dual feasibility), to the Gram diagonal (Cholesky pivot). Stated in pcw_dist.h. */
#define FEAS_RTOL 1.0e-5f
#define DUAL_TOL 1.0e-6f
#define PIVOT_RTOL 1.0e-5f
#define PAR_RTOL 1.0e-6f
/* tie-breaking tightening of the bounds, per row (at most 13 of these: 1.3e-4 relative) */
#define TIE_STEP 0.0f
/* a returned point must meet J_I^T H = F to this fraction of |F| + the limits' wrench scale */
#define EQ_RTOL 1.0e-4f
/* ... and every row to this fraction of its bound (the box is clamped exactly afterwards; the
 * polygon lies 0.86 % inside the true circle) */
#define ROW_OK_RTOL 1.0e-3f

/* host debugging only: build with -DPCW_DIST_EXACT_TRACE -include stdio.h */
#ifdef PCW_DIST_EXACT_TRACE
#define TRACE(...) printf(__VA_ARGS__)
#else
#define TRACE(...) ((void)0)
#endif


/* cos and sin of the friction polygon's edge normals, k * 15 deg (PCW_DIST_POLY_SIDES = 24). */
static const float k_poly_c[PCW_DIST_POLY_SIDES] = {
    1.0f, 0.96592583f, 0.8660254f, 0.70710678f, 0.5f, 0.25881905f,
    0.0f, -0.25881905f, -0.5f, -0.70710678f, -0.8660254f, -0.96592583f,
    -1.0f, -0.96592583f, -0.8660254f, -0.70710678f, -0.5f, -0.25881905f,
    0.0f, 0.25881905f, 0.5f, 0.70710678f, 0.8660254f, 0.96592583f};
static const float k_poly_s[PCW_DIST_POLY_SIDES] = {
    0.0f, 0.25881905f, 0.5f, 0.70710678f, 0.8660254f, 0.96592583f,
    1.0f, 0.96592583f, 0.8660254f, 0.70710678f, 0.5f, 0.25881905f,
    0.0f, -0.25881905f, -0.5f, -0.70710678f, -0.8660254f, -0.96592583f,
    -1.0f, -0.96592583f, -0.8660254f, -0.70710678f, -0.5f, -0.25881905f};

/* Constraint rows of wheel i, a . x <= c with x = (tau_rho, tau_phi): k = 0..3 the box
 * (+rho, -rho, +phi, -phi), k = 4..4+P-1 the friction polygon (kr cos t_k, sin t_k) . x <=
 * b Fmax_i cos(pi / P), generated on the fly (no table per step). */
static const float k_box_a[4][2] = {{1.0f, 0.0f}, {-1.0f, 0.0f}, {0.0f, 1.0f}, {0.0f, -1.0f}};

typedef struct {
    const pcw_mat8x3_t *J;
    float gp[8];
    float f[3];
    float t_box[4][2]; /* per wheel: T_rho, T_phi */
    float c_poly[4];   /* per wheel: b Fmax_i cos(pi / P) */
    uint8_t n_rows;    /* rows per wheel: 4, or 4 + P with the friction polygon */
    float kr;          /* b / r */
    bool circle;
    /* active set: per wheel up to two row indices */
    uint8_t n_act[4];
    uint8_t act[4][2];
    /* the current segment: H = h0 + s h1, multipliers mu0 + s mu1 (per wheel, per slot) */
    float h0[8], h1[8];
    /* the path's point hb at sb, carried from breakpoint to breakpoint: H(s) = hb + (s - sb) h1
     * (evaluated this way, not as h0 + s h1, which cancels badly near a degenerate vertex) */
    float hb[8];
    float sb;
    float q[4][2];
    float mu0[4][2], mu1[4][2];
    /* S's Cholesky factor, kept for the dependency test; per wheel P_i */
    float l[3][3];
    float p[4][3]; /* P_i as (p00, p01, p11) */
} ws_t;

/* ---- small linear algebra (3x3 SPD, 2x2) ---- */

/* L (lower, S = L L^T) for S = V^T V from the free directions V (m x 3, m <= 8) by Householder QR
 * of V: L = R^T. Works on V, not on S, so a near-dependency shows as |R_kk| ~ sin(angle), not
 * its square: three generators 3e-4 rad from coplanar are resolved in float32. Singular when
 * |R_kk| <= PIVOT_RTOL times the largest column norm, or m < 3. */
static bool qr_factor(float v[8][3], size_t m, float l[3][3])
{
    if (m < 3u) {
        return false;
    }
    float cmax = 0.0f;
    for (size_t c = 0; c < 3; c++) {
        float n2 = 0.0f;
        for (size_t r = 0; r < m; r++) {
            n2 += v[r][c] * v[r][c];
        }
        cmax = n2 > cmax ? n2 : cmax;
    }
    const float thr = PIVOT_RTOL * sqrtf(cmax);
    float rr[3][3] = {{0.0f, 0.0f, 0.0f}, {0.0f, 0.0f, 0.0f}, {0.0f, 0.0f, 0.0f}};
    for (size_t k = 0; k < 3; k++) {
        float n2 = 0.0f;
        for (size_t r = k; r < m; r++) {
            n2 += v[r][k] * v[r][k];
        }
        const float nrm = sqrtf(n2);
        if (!(nrm > thr)) {
            return false;
        }
        const float alpha = v[k][k] > 0.0f ? -nrm : nrm;
        /* u = x - alpha e1 (stored in place), beta = 2 / |u|^2 = 1 / (nrm (nrm + |x0|)) */
        v[k][k] -= alpha;
        const float beta = 1.0f / (nrm * (nrm + fabsf(v[k][k] + alpha)));
        for (size_t c = k + 1; c < 3; c++) {
            float d = 0.0f;
            for (size_t r = k; r < m; r++) {
                d += v[r][k] * v[r][c];
            }
            d *= beta;
            for (size_t r = k; r < m; r++) {
                v[r][c] -= d * v[r][k];
            }
        }
        rr[k][k] = alpha;
        for (size_t c = k + 1; c < 3; c++) {
            rr[k][c] = v[k][c];
        }
    }
    for (size_t a = 0; a < 3; a++) {
        for (size_t b = 0; b < 3; b++) {
            l[a][b] = rr[b][a];
        }
    }
    return true;
}

static void chol3_solve(const float l[3][3], const float b[3], float x[3])
{
    const float y0 = b[0] / l[0][0];
    const float y1 = (b[1] - l[1][0] * y0) / l[1][1];
    const float y2 = (b[2] - l[2][0] * y0 - l[2][1] * y1) / l[2][2];
    x[2] = y2 / l[2][2];
    x[1] = (y1 - l[2][1] * x[2]) / l[1][1];
    x[0] = (y0 - l[1][0] * x[1] - l[2][0] * x[2]) / l[0][0];
}

/* ---- rows ---- */

static void build_rows(ws_t *ws, const pcw_dist_limits_t *lim)
{
    ws->circle = lim->circle;
    ws->kr = lim->circle ? lim->b / lim->r : 0.0f;
    ws->n_rows = (uint8_t)(lim->circle ? 4 + PCW_DIST_POLY_SIDES : 4);
    for (size_t i = 0; i < 4; i++) {
        /* each bound tightened by a distinct few 1e-5: no two rows share a breakpoint by
         * symmetry (degenerate ties are what makes an active-set path cycle or misstep) */
        ws->t_box[i][0] = lim->t_lim[2 * i] * (1.0f - TIE_STEP * (float)(2 * i + 1));
        ws->t_box[i][1] = lim->t_lim[2 * i + 1] * (1.0f - TIE_STEP * (float)(2 * i + 2));
        ws->c_poly[i] = lim->circle ? lim->b * lim->circle_force[i] * PCW_DIST_POLY_COS *
                                          (1.0f - TIE_STEP * (float)(9 + i))
                                    : 0.0f;
    }
}

static void row(const ws_t *ws, size_t i, size_t k, float a[2], float *c)
{
    if (k < 4) {
        a[0] = k_box_a[k][0];
        a[1] = k_box_a[k][1];
        *c = ws->t_box[i][k >> 1];
    } else {
        a[0] = ws->kr * k_poly_c[k - 4];
        a[1] = k_poly_s[k - 4];
        *c = ws->c_poly[i];
    }
}

/* (kr x0)^2 + x1^2 <= (s c_poly)^2: x is inside every polygon row at scale s (the inscribed
 * circle of the polygon in the weighted coordinates), so none of them needs testing. */
static bool in_circle(const ws_t *ws, size_t i, float x0, float x1, float s)
{
    const float u = ws->kr * x0;
    const float r = s * ws->c_poly[i];
    return u * u + x1 * x1 <= r * r;
}

static bool is_active(const ws_t *ws, size_t i, size_t k)
{
    for (size_t m = 0; m < ws->n_act[i]; m++) {
        if (ws->act[i][m] == k) {
            return true;
        }
    }
    return false;
}

/* ---- one segment of the homotopy for the current active set ---- */

/* Per wheel: P_i and q_i (per unit s) of its active rows. false if two active rows are parallel. */
static bool wheel_frame(const ws_t *ws, size_t i, float p[3], float q[2])
{
    if (ws->n_act[i] == 0u) {
        p[0] = 1.0f;
        p[1] = 0.0f;
        p[2] = 1.0f;
        q[0] = 0.0f;
        q[1] = 0.0f;
        return true;
    }
    if (ws->n_act[i] == 1u) {
        float a[2], c;
        row(ws, i, ws->act[i][0], a, &c);
        const float aa = a[0] * a[0] + a[1] * a[1];
        const float t0 = -a[1], t1 = a[0]; /* tangent; P = t t^T / aa */
        p[0] = t0 * t0 / aa;
        p[1] = t0 * t1 / aa;
        p[2] = t1 * t1 / aa;
        const float cq = c / aa;
        q[0] = cq * a[0];
        q[1] = cq * a[1];
        return true;
    }
    float a1[2], a2[2], c1, c2;
    row(ws, i, ws->act[i][0], a1, &c1);
    row(ws, i, ws->act[i][1], a2, &c2);
    const float det = a1[0] * a2[1] - a1[1] * a2[0];
    const float scale = (a1[0] * a1[0] + a1[1] * a1[1]) * (a2[0] * a2[0] + a2[1] * a2[1]);
    if (!(det * det > PAR_RTOL * scale)) {
        return false;
    }
    p[0] = 0.0f;
    p[1] = 0.0f;
    p[2] = 0.0f;
    q[0] = (a2[1] * c1 - a1[1] * c2) / det;
    q[1] = (a1[0] * c2 - a2[0] * c1) / det;
    return true;
}

/* Multipliers of wheel i's active rows for a residual r (r = sum_k mu_k a_k). */
static void wheel_mult(const ws_t *ws, size_t i, const float r[2], float mu[2])
{
    mu[0] = 0.0f;
    mu[1] = 0.0f;
    float c;
    if (ws->n_act[i] == 1u) {
        float a[2];
        row(ws, i, ws->act[i][0], a, &c);
        mu[0] = (a[0] * r[0] + a[1] * r[1]) / (a[0] * a[0] + a[1] * a[1]);
    } else if (ws->n_act[i] == 2u) {
        float a1[2], a2[2];
        row(ws, i, ws->act[i][0], a1, &c);
        row(ws, i, ws->act[i][1], a2, &c);
        const float det = a1[0] * a2[1] - a1[1] * a2[0];
        mu[0] = (r[0] * a2[1] - r[1] * a2[0]) / det;
        mu[1] = (a1[0] * r[1] - a1[1] * r[0]) / det;
    }
}

/* Solves the segment: h0, h1, mu0, mu1, l, p. false if S is singular (active set dependent). */
static bool segment(ws_t *ws)
{
    const pcw_mat8x3_t *J = ws->J;
    /* rank S <= free directions: fewer than 3 is singular by structure, whatever rounding says */
    unsigned free_dirs = 0;
    for (size_t i = 0; i < 4; i++) {
        free_dirs += 2u - ws->n_act[i];
    }
    if (free_dirs < 3u) {
        return false;
    }
    float vd[8][3]; /* the free directions, S = sum of their outer products */
    size_t m = 0;
    float u[3] = {ws->f[0], ws->f[1], ws->f[2]};
    float v[3] = {0.0f, 0.0f, 0.0f};
    float q[4][2];
    for (size_t i = 0; i < 4; i++) {
        float *p = ws->p[i];
        if (!wheel_frame(ws, i, p, q[i])) {
            return false;
        }
        const float *jr = J->m[2 * i], *jp = J->m[2 * i + 1];
        const float g0 = ws->gp[2 * i], g1 = ws->gp[2 * i + 1];
        const float pg0 = p[0] * g0 + p[1] * g1, pg1 = p[1] * g0 + p[2] * g1;
        for (size_t a = 0; a < 3; a++) {
            u[a] -= jr[a] * pg0 + jp[a] * pg1;
            v[a] -= jr[a] * q[i][0] + jp[a] * q[i][1];
        }
        if (ws->n_act[i] == 0u) {
            for (size_t a = 0; a < 3; a++) {
                vd[m][a] = jr[a];
                vd[m + 1][a] = jp[a];
            }
            m += 2;
        } else if (ws->n_act[i] == 1u) {
            /* P = t t^T with t the unit tangent: p = (t0^2, t0 t1, t1^2) */
            const float t0 = sqrtf(p[0]);
            const float t1 = t0 > 0.0f ? p[1] / t0 : sqrtf(p[2]);
            for (size_t a = 0; a < 3; a++) {
                vd[m][a] = t0 * jr[a] + t1 * jp[a];
            }
            m += 1;
        }
    }
    if (!qr_factor(vd, m, ws->l)) {
        return false;
    }
    float lam0[3], lam1[3];
    chol3_solve(ws->l, u, lam0);
    chol3_solve(ws->l, v, lam1);
    memcpy(ws->q, q, sizeof(ws->q));
    for (size_t i = 0; i < 4; i++) {
        const float *jr = J->m[2 * i], *jp = J->m[2 * i + 1];
        const float *p = ws->p[i];
        const float x0[2] = {ws->gp[2 * i] + jr[0] * lam0[0] + jr[1] * lam0[1] + jr[2] * lam0[2],
                             ws->gp[2 * i + 1] + jp[0] * lam0[0] + jp[1] * lam0[1] + jp[2] * lam0[2]};
        const float x1[2] = {jr[0] * lam1[0] + jr[1] * lam1[1] + jr[2] * lam1[2],
                             jp[0] * lam1[0] + jp[1] * lam1[1] + jp[2] * lam1[2]};
        const float h00 = p[0] * x0[0] + p[1] * x0[1], h01 = p[1] * x0[0] + p[2] * x0[1];
        const float h10 = q[i][0] + p[0] * x1[0] + p[1] * x1[1];
        const float h11 = q[i][1] + p[1] * x1[0] + p[2] * x1[1];
        ws->h0[2 * i] = h00;
        ws->h0[2 * i + 1] = h01;
        ws->h1[2 * i] = h10;
        ws->h1[2 * i + 1] = h11;
        const float r0[2] = {x0[0] - h00, x0[1] - h01};
        const float r1[2] = {x1[0] - h10, x1[1] - h11};
        wheel_mult(ws, i, r0, ws->mu0[i]);
        wheel_mult(ws, i, r1, ws->mu1[i]);
    }
    return true;
}

/* H_j(s) of the current segment, from the carried point. */
static float pt(const ws_t *ws, size_t j, float s)
{
    return ws->hb[j] + (s - ws->sb) * ws->h1[j];
}

static void refine(const ws_t *ws, float h[8]);

/* The carried point from the segment's own formula at s (no earlier point to carry). */
static void fresh(ws_t *ws, float s)
{
    for (size_t j = 0; j < 8; j++) {
        ws->hb[j] = ws->h0[j] + s * ws->h1[j];
    }
    ws->sb = s;
}

/* Moves the carried point to s along the current segment, or (anchor) onto a new segment: the
 * point is snapped onto the active rows at s (H_i = s q_i + P_i H_i) and refined onto
 * J_I^T H = F. */
static void carry(ws_t *ws, float s, bool anchor)
{
    for (size_t j = 0; j < 8; j++) {
        ws->hb[j] = pt(ws, j, s);
    }
    ws->sb = s;
    if (anchor) {
        for (size_t i = 0; i < 4; i++) {
            const float *p = ws->p[i];
            const float x0 = ws->hb[2 * i], x1 = ws->hb[2 * i + 1];
            ws->hb[2 * i] = s * ws->q[i][0] + p[0] * x0 + p[1] * x1;
            ws->hb[2 * i + 1] = s * ws->q[i][1] + p[1] * x0 + p[2] * x1;
        }
    }
}

/* H += P J_I dl with S dl = F - J_I^T H: the equality residual moved onto the free directions. */
static void refine(const ws_t *ws, float h[8])
{
    const pcw_mat8x3_t *J = ws->J;
    float e[3] = {ws->f[0], ws->f[1], ws->f[2]};
    for (size_t j = 0; j < 8; j++) {
        for (size_t a = 0; a < 3; a++) {
            e[a] -= J->m[j][a] * h[j];
        }
    }
    float dl[3];
    chol3_solve(ws->l, e, dl);
    for (size_t i = 0; i < 4; i++) {
        const float *jr = J->m[2 * i], *jp = J->m[2 * i + 1];
        const float *p = ws->p[i];
        const float x0 = jr[0] * dl[0] + jr[1] * dl[1] + jr[2] * dl[2];
        const float x1 = jp[0] * dl[0] + jp[1] * dl[1] + jp[2] * dl[2];
        h[2 * i] += p[0] * x0 + p[1] * x1;
        h[2 * i + 1] += p[1] * x0 + p[2] * x1;
    }
}

/* g(s) = a . H_i(s) - s c of row k of wheel i (<= 0: satisfied). */
static float row_g(const ws_t *ws, size_t i, size_t k, float s, float *c_out)
{
    float a[2], c;
    row(ws, i, k, a, &c);
    *c_out = c;
    return a[0] * pt(ws, 2 * i, s) + a[1] * pt(ws, 2 * i + 1, s) - s * c;
}

/* Root of row k of wheel i: s with g(s) = 0 (slope d g/ds < 0 assumed by the caller's test). */
static float row_root(const ws_t *ws, size_t i, size_t k, float *slope)
{
    float a[2], c;
    row(ws, i, k, a, &c);
    const float gb = a[0] * ws->hb[2 * i] + a[1] * ws->hb[2 * i + 1] - ws->sb * c;
    const float ah1 = a[0] * ws->h1[2 * i] + a[1] * ws->h1[2 * i + 1];
    *slope = ah1 - c;
    return ws->sb - gb / *slope;
}

typedef enum { EV_NONE = 0, EV_ADD, EV_DROP } event_t;

typedef struct {
    event_t kind;
    uint8_t wheel;
    uint8_t row;  /* EV_ADD: row index; EV_DROP: slot */
    float s;
} bp_t;

/* Rows dropped at the current s, not to be re-added before s moves on (anti-cycling at ties). */
typedef struct {
    uint8_t n;
    uint8_t row[PCW_DIST_WARM_MAX]; /* wheel << 5 | row */
    float s;
} tabu_t;

static bool tabu_has(const tabu_t *t, size_t i, size_t k)
{
    for (size_t m = 0; m < t->n; m++) {
        if (t->row[m] == (uint8_t)((i << 5) | k)) {
            return true;
        }
    }
    return false;
}

/* Largest breakpoint in [s_lo, s_cur): an inactive row becoming violated or an active
 * multiplier reaching zero. Rows in the tabu list are not re-added at the same s. */
static bp_t next_breakpoint(const ws_t *ws, float s_cur, float s_lo, const tabu_t *tabu)
{
    bp_t bp = {EV_NONE, 0, 0, s_lo};
    for (size_t i = 0; i < 4; i++) {
        for (size_t m = 0; m < ws->n_act[i]; m++) {
            const float mu_b = ws->mu0[i][m] + bp.s * ws->mu1[i][m];
            const float scale = fabsf(ws->mu0[i][m]) + s_cur * fabsf(ws->mu1[i][m]);
            if (mu_b < -DUAL_TOL * (scale + 1.0f) && ws->mu1[i][m] > 0.0f) {
                float root = -ws->mu0[i][m] / ws->mu1[i][m];
                root = root < s_cur ? root : s_cur;
                bp.kind = EV_DROP;
                bp.wheel = (uint8_t)i;
                bp.row = (uint8_t)m;
                bp.s = root > bp.s ? root : bp.s;
            }
        }
        if (ws->n_act[i] >= 2u) {
            continue; /* a vertex scales with s: no other row of this wheel can bind */
        }
        size_t n_rows = ws->n_rows;
        if (ws->circle) {
            /* at the best s so far, if the point is inside the inscribed circle no polygon row
             * binds before it */
            const float x0 = pt(ws, 2 * i, bp.s);
            const float x1 = pt(ws, 2 * i + 1, bp.s);
            if (in_circle(ws, i, x0, x1, bp.s)) {
                n_rows = 4;
            }
        }
        for (size_t k = 0; k < n_rows; k++) {
            if (is_active(ws, i, k)) {
                continue;
            }
            float c;
            if (row_g(ws, i, k, bp.s, &c) > FEAS_RTOL * bp.s * c) {
                float slope;
                (void)row_root(ws, i, k, &slope);
                /* the root from the value at s_cur (accurate near s_cur, where it matters): a row
                 * clearly satisfied at s_cur has its root below s_cur, however flat its slope */
                float c_cur;
                const float g_cur = row_g(ws, i, k, s_cur, &c_cur);
                float root = s_cur;
                if (g_cur < 0.0f && slope < 0.0f) {
                    root = s_cur - g_cur / slope;
                }
                /* a row dropped at this s may come back only below it */
                if (tabu->n > 0u && tabu_has(tabu, i, k) && root >= tabu->s * (1.0f - 1.0e-6f)) {
                    root = tabu->s * (1.0f - 1.0e-6f);
                    if (!(root > bp.s)) {
                        continue;
                    }
                }
                root = root < s_cur ? root : s_cur;
                root = root > bp.s ? root : bp.s;
                bp.kind = EV_ADD;
                bp.wheel = (uint8_t)i;
                bp.row = (uint8_t)k;
                bp.s = root;
            }
        }
    }
    return bp;
}

/* Dependency of a new row (wheel i, row k) on the active set, with S of the current set:
 * r = J_I w_eq + sum_k w_k a_k. Writes w per wheel/slot; returns the relative residual of the
 * representation (small: dependent). */
static float dependency(const ws_t *ws, size_t i, size_t k, float w[4][2])
{
    const pcw_mat8x3_t *J = ws->J;
    float a[2], c;
    row(ws, i, k, a, &c);
    const float *p = ws->p[i];
    const float pa0 = p[0] * a[0] + p[1] * a[1], pa1 = p[1] * a[0] + p[2] * a[1];
    const float *jr = J->m[2 * i], *jp = J->m[2 * i + 1];
    const float b3[3] = {jr[0] * pa0 + jp[0] * pa1, jr[1] * pa0 + jp[1] * pa1, jr[2] * pa0 + jp[2] * pa1};
    float weq[3];
    chol3_solve(ws->l, b3, weq);
    float res2 = 0.0f;
    for (size_t j = 0; j < 4; j++) {
        const float *kr = J->m[2 * j], *kp = J->m[2 * j + 1];
        float z[2] = {-(kr[0] * weq[0] + kr[1] * weq[1] + kr[2] * weq[2]),
                      -(kp[0] * weq[0] + kp[1] * weq[1] + kp[2] * weq[2])};
        if (j == i) {
            z[0] += a[0];
            z[1] += a[1];
        }
        const float *pj = ws->p[j];
        const float f0 = pj[0] * z[0] + pj[1] * z[1], f1 = pj[1] * z[0] + pj[2] * z[1];
        res2 += f0 * f0 + f1 * f1;
        wheel_mult(ws, j, z, w[j]);
    }
    return res2 / (a[0] * a[0] + a[1] * a[1]);
}

/* Gauge of Gp: the smallest s with Gp in s C, and which row attains it. */
static float gauge(const ws_t *ws)
{
    float s = 0.0f;
    for (size_t i = 0; i < 4; i++) {
        const float x0 = ws->gp[2 * i], x1 = ws->gp[2 * i + 1];
        size_t n_rows = ws->n_rows;
        if (ws->circle && in_circle(ws, i, x0, x1, s > 1.0f ? s : 1.0f)) {
            n_rows = 4;
        }
        for (size_t k = 0; k < n_rows; k++) {
            float a[2], c;
            row(ws, i, k, a, &c);
            const float v = (a[0] * x0 + a[1] * x1) / c;
            s = v > s ? v : s;
        }
    }
    return s;
}

/* A given point h at scale s: every row (within ROW_OK_RTOL) and J_I^T h = F (EQ_RTOL). */
static bool given_ok(const ws_t *ws, float s, const float h[8])
{
    const pcw_mat8x3_t *J = ws->J;
    float e[3] = {ws->f[0], ws->f[1], ws->f[2]};
    float fn = fabsf(ws->f[0]) + fabsf(ws->f[1]) + fabsf(ws->f[2]);
    for (size_t j = 0; j < 8; j++) {
        for (size_t a = 0; a < 3; a++) {
            e[a] -= J->m[j][a] * h[j];
        }
    }
    for (size_t i = 0; i < 4; i++) {
        for (size_t k = 0; k < ws->n_rows; k++) {
            float a[2], c;
            row(ws, i, k, a, &c);
            if (a[0] * h[2 * i] + a[1] * h[2 * i + 1] > s * c * (1.0f + ROW_OK_RTOL)) {
                return false;
            }
        }
        fn += ws->t_box[i][0] * (fabsf(J->m[2 * i][0]) + fabsf(J->m[2 * i][1]) + fabsf(J->m[2 * i][2]));
    }
    return fabsf(e[0]) + fabsf(e[1]) + fabsf(e[2]) <= EQ_RTOL * fn;
}

static void refine(const ws_t *ws, float h[8]);

/* H(s) of the current segment, refined once onto J_I^T H = F, and whether it may be returned
 * (given_ok). */
static bool point_ok(const ws_t *ws, float s, float h[8])
{
    for (size_t j = 0; j < 8; j++) {
        h[j] = pt(ws, j, s);
    }
    refine(ws, h);
    return given_ok(ws, s, h);
}

/* Every inactive row satisfied at s, every multiplier >= 0 at s. */
static bool kkt_at(const ws_t *ws, float s)
{
    for (size_t i = 0; i < 4; i++) {
        for (size_t m = 0; m < ws->n_act[i]; m++) {
            const float mu = ws->mu0[i][m] + s * ws->mu1[i][m];
            const float scale = fabsf(ws->mu0[i][m]) + s * fabsf(ws->mu1[i][m]);
            if (mu < -DUAL_TOL * (scale + 1.0f)) {
                return false;
            }
        }
        if (ws->n_act[i] >= 2u) {
            continue;
        }
        const float x0 = pt(ws, 2 * i, s);
        const float x1 = pt(ws, 2 * i + 1, s);
        const size_t n_rows = (ws->circle && in_circle(ws, i, x0, x1, s)) ? 4u : ws->n_rows;
        for (size_t k = 0; k < n_rows; k++) {
            float c;
            if (!is_active(ws, i, k) && row_g(ws, i, k, s, &c) > FEAS_RTOL * s * c) {
                return false;
            }
        }
    }
    return true;
}

/* The dependency certificate of row (i, k): dependent, and no active row can leave for it. */
static bool certifies_infeasible(const ws_t *ws, size_t i, size_t k)
{
    float w[4][2];
    if (dependency(ws, i, k, w) > PAR_RTOL) {
        return false;
    }
    for (size_t j = 0; j < 4; j++) {
        for (size_t m = 0; m < ws->n_act[j]; m++) {
            if (w[j][m] > DUAL_TOL) {
                return false;
            }
        }
    }
    return true;
}


static void save_active(const ws_t *ws, bool infeasible, size_t bw, size_t bk, pcw_dist_warm_t *warm)
{
    uint8_t n = 0;
    for (size_t i = 0; i < 4; i++) {
        for (size_t m = 0; m < ws->n_act[i]; m++) {
            warm->act[n++] = (uint8_t)((i << 5) | ws->act[i][m]);
        }
    }
    warm->n = n;
    warm->infeasible = infeasible;
    warm->backed_off = false;
    warm->block = (uint8_t)((bw << 5) | bk);
}

/* Loads the active set n/act (wheel << 5 | row entries) into ws. */
static void load_set(ws_t *ws, uint8_t n, const uint8_t act[PCW_DIST_WARM_MAX])
{
    memset(ws->n_act, 0, sizeof(ws->n_act));
    for (size_t m = 0; m < n && m < PCW_DIST_WARM_MAX; m++) {
        const size_t i = (size_t)(act[m] >> 5), k = (size_t)(act[m] & 31u);
        if (i < 4 && k < ws->n_rows && ws->n_act[i] < 2u && !is_active(ws, i, k)) {
            ws->act[i][ws->n_act[i]++] = (uint8_t)k;
        }
    }
}

/* Warm start: the last step's active set(s), accepted only when their optimality holds again:
 *   feasible with margin: KKT at s = 1 and at 1 / (1 + d) on one segment;
 *   infeasible: the blocking row's root s* with KKT there and the infeasibility certificate,
 *   then (backed off) the second set's KKT at s_t = (1 + d) s*.
 * On success *s_out, h (the point at it, refined) and the reasons' active set are in ws. */
static bool try_warm(ws_t *ws, const pcw_dist_warm_t *warm, float d, float *s_out, float *s_star_out,
                     float h[8], bool *infeasible, size_t *bw, size_t *bk)
{
    if (warm->n == 0u && !warm->infeasible) {
        return false;
    }
    load_set(ws, warm->n, warm->act);
    if (!segment(ws)) {
        return false;
    }
    fresh(ws, 1.0f);
    if (!warm->infeasible) {
        const float s_lo = 1.0f / (1.0f + d);
        *s_out = 1.0f;
        *infeasible = false;
        return kkt_at(ws, 1.0f) && kkt_at(ws, s_lo) && point_ok(ws, 1.0f, h);
    }
    const size_t i = (size_t)(warm->block >> 5), k = (size_t)(warm->block & 31u);
    if (i >= 4 || k >= ws->n_rows || is_active(ws, i, k) || ws->n_act[i] >= 2u) {
        return false;
    }
    float slope;
    const float s_star = row_root(ws, i, k, &slope);
    if (!(slope < 0.0f) || !(s_star >= 1.0f / (1.0f + d)) || !kkt_at(ws, s_star) ||
        !certifies_infeasible(ws, i, k)) {
        return false;
    }
    *infeasible = true;
    *s_star_out = s_star;
    *bw = i;
    *bk = k;
    if (!warm->backed_off) {
        *s_out = s_star;
        fresh(ws, s_star);
        return point_ok(ws, s_star, h);
    }
    const float s_t = (1.0f + d) * s_star;
    load_set(ws, warm->n2, warm->act2);
    if (!segment(ws)) {
        return false;
    }
    fresh(ws, s_t);
    *s_out = s_t;
    return kkt_at(ws, s_t) && point_ok(ws, s_t, h);
}

/* limited: joints at their box bound (within PCW_DIST_AT_LIMIT_RTOL of it) with the bound's
 * reason, and both joints of every wheel with an active friction-polygon row (CIRCLE). The same
 * rule as the reference's, so the masks compare. */
static uint16_t reasons(const ws_t *ws, const pcw_dist_limits_t *lim, const float g[8], uint8_t *limited)
{
    uint8_t mask = 0;
    uint16_t rs = pcw_dist_box_reasons(lim, g, &mask);
    for (size_t i = 0; i < 4; i++) {
        for (size_t m = 0; m < ws->n_act[i]; m++) {
            if (ws->act[i][m] >= 4u) {
                for (size_t j = 2 * i; j <= 2 * i + 1; j++) {
                    rs = (uint16_t)((rs & ~(3u << (2 * j))) | ((unsigned)PCW_DIST_REASON_CIRCLE << (2 * j)));
                    mask = (uint8_t)(mask | (1u << j));
                }
            }
        }
    }
    *limited = mask;
    return rs;
}

pcw_status_t pcw_dist_limits_check(const pcw_dist_limits_t *lim)
{
    if (lim == NULL) {
        return PCW_ERR_ARG;
    }
    if (!pcw_isfinite_n(lim->t_lim, 8) || !pcw_isfinite_n(lim->circle_force, 4) ||
        !pcw_isfinite_n(&lim->r, 1) || !pcw_isfinite_n(&lim->b, 1) || !pcw_isfinite_n(&lim->backoff, 1)) {
        return PCW_ERR_NONFINITE;
    }
    for (size_t j = 0; j < 8; j++) {
        if (!(lim->t_lim[j] > 0.0f) || lim->reason[j] > PCW_DIST_REASON_CIRCLE) {
            return PCW_ERR_RANGE;
        }
    }
    if (!(lim->backoff >= 0.0f && lim->backoff <= 0.5f)) {
        return PCW_ERR_RANGE;
    }
    if (lim->circle) {
        if (!(lim->r > 0.0f) || !(lim->b > 0.0f)) {
            return PCW_ERR_RANGE;
        }
        for (size_t i = 0; i < 4; i++) {
            if (!(lim->circle_force[i] > 0.0f)) {
                return PCW_ERR_RANGE;
            }
        }
    }
    return PCW_OK;
}

/* Result of one homotopy pass. */
typedef struct {
    float s;            /* where it stopped: s_lo, or s* (infeasible) */
    bool infeasible;    /* stopped at s* by the dependency certificate */
    bool missed;        /* the cap, or an end point that did not verify: h is the last verified one */
    uint8_t bw, bk;     /* infeasible: the row that could not enter */
    uint8_t it;         /* active-set changes */
    float h[8];         /* H at s (refined) */
    bool marked;        /* the pass went through s_mark with a verified point */
    float h_mark[8];    /* H(s_mark) */
    uint8_t mark_n[4];  /* the active set there */
    uint8_t mark_act[4][2];
} path_t;

/* The homotopy from Gp at s0 down to s_lo (or an earlier s* where the limits stop it), keeping
 * the point at s_mark on the way (s_lo <= s_mark). The active set of the last segment stays in
 * ws (the warm start's). */
static void homotopy(ws_t *ws, float s0, float s_lo, float s_mark, path_t *r)
{
    memset(r, 0, sizeof(*r));
    memset(ws->n_act, 0, sizeof(ws->n_act));
    (void)segment(ws); /* no active row: S = J_I^T J_I, nonsingular for valid kinematics */
    float s = s0;
    fresh(ws, s0); /* H = Gp */
    tabu_t tabu = {0, {0}, s0};
    uint8_t it = 0;
    bool capped = false, infeasible = false;
    size_t bw = 0, bk = 0;
    /* the last breakpoints' points: if the path missteps (float32 on a near-degenerate vertex)
     * the latest of them that verifies is returned (within the limits, in the direction of F),
     * else Gp at s0, which always does */
    float h_prev[2][8];
    float s_prev[2] = {0.0f, 0.0f};
        for (;;) {
        if (it >= PCW_DIST_EXACT_MAX_ITER) {
            capped = true;
            break;
        }
        const bp_t bp = next_breakpoint(ws, s, s_lo, &tabu);
        if (s_mark < s && (bp.kind == EV_NONE || bp.s <= s_mark) && !r->marked) {
            /* the segment covers s_mark: keep its point and active set */
            float hm[8];
            r->marked = point_ok(ws, s_mark, hm);
            memcpy(r->h_mark, hm, sizeof(hm));
            memcpy(r->mark_n, ws->n_act, sizeof(r->mark_n));
            memcpy(r->mark_act, ws->act, sizeof(r->mark_act));
        }
        if (bp.kind == EV_NONE) {
            s = s_lo;
            break;
        }
        it++;
        s = bp.s;
        const size_t i = bp.wheel;
        carry(ws, s, false); /* the point at the breakpoint, along the segment ending here */
        /* keep the last two breakpoints' points (verified only if the end fails) */
        memcpy(h_prev[1], h_prev[0], sizeof(h_prev[0]));
        s_prev[1] = s_prev[0];
        memcpy(h_prev[0], ws->hb, sizeof(h_prev[0]));
        s_prev[0] = s;
        TRACE("it %u s %.7f %s wheel %u row %u\n", (unsigned)it, (double)s, bp.kind == EV_DROP ? "drop" : "add",
              (unsigned)bp.wheel, (unsigned)bp.row);
        if (s < tabu.s * (1.0f - 1.0e-6f)) {
            tabu.n = 0; /* s moved on: every row may enter again */
            tabu.s = s;
        }
        if (bp.kind == EV_DROP) {
            const size_t m = bp.row;
            if (tabu.n < PCW_DIST_WARM_MAX) {
                tabu.row[tabu.n++] = (uint8_t)((i << 5) | ws->act[i][m]);
            }
            ws->act[i][m] = ws->act[i][ws->n_act[i] - 1u];
            ws->n_act[i]--;
            if (!segment(ws)) {
                capped = true; /* cannot happen in exact arithmetic; keep the last segment */
                break;
            }
            carry(ws, s, true);
            continue;
        }
        /* EV_ADD of row bp.row on wheel i */
        const size_t k = bp.row;
        ws->act[i][ws->n_act[i]++] = (uint8_t)k;
        if (segment(ws)) {
            carry(ws, s, true);
            continue;
        }
        ws->n_act[i]--;
        (void)segment(ws); /* back to the previous (nonsingular) set */
        float w[4][2];
        (void)dependency(ws, i, k, w);
        /* exchange: the active row that leaves first as the new one's multiplier grows */
        int dw = -1, dm = -1;
        float best = 0.0f;
        for (size_t jw = 0; jw < 4; jw++) {
            for (size_t m = 0; m < ws->n_act[jw]; m++) {
                if (w[jw][m] > DUAL_TOL) {
                    const float mu = fmaxf(ws->mu0[jw][m] + s * ws->mu1[jw][m], 0.0f);
                    const float t = mu / w[jw][m];
                    if (dw < 0 || t < best) {
                        best = t;
                        dw = (int)jw;
                        dm = (int)m;
                    }
                }
            }
        }
        TRACE("  dependent: w = [%g %g | %g %g | %g %g | %g %g] -> drop %d/%d\n", (double)w[0][0],
              (double)w[0][1], (double)w[1][0], (double)w[1][1], (double)w[2][0], (double)w[2][1],
              (double)w[3][0], (double)w[3][1], dw, dm);
        if (dw < 0) {
            infeasible = true; /* Farkas: nothing in s C for a smaller s */
            bw = i;
            bk = k;
            break;
        }
        if (tabu.n < PCW_DIST_WARM_MAX) {
            tabu.row[tabu.n++] = (uint8_t)(((size_t)dw << 5) | ws->act[dw][dm]);
        }
        ws->act[dw][dm] = ws->act[dw][ws->n_act[dw] - 1u];
        ws->n_act[dw]--;
        ws->act[i][ws->n_act[i]++] = (uint8_t)k;
        if (!segment(ws)) {
            capped = true;
            break;
        }
        carry(ws, s, true);
    }
    r->it = it;
    r->infeasible = infeasible;
    r->bw = (uint8_t)bw;
    r->bk = (uint8_t)bk;
    if (capped || !point_ok(ws, s, r->h)) {
        r->missed = true;
        size_t m = 0;
        while (m < 2u && !(s_prev[m] > 0.0f && given_ok(ws, s_prev[m], h_prev[m]))) {
            m++;
        }
        if (m < 2u) {
            s = s_prev[m];
            memcpy(r->h, h_prev[m], sizeof(r->h));
        } else {
            s = s0;
            memcpy(r->h, ws->gp, sizeof(r->h));
        }
        r->marked = r->marked && s_mark >= s;
    }
    r->s = s;
}

pcw_status_t pcw_dist_exact(const pcw_mat8x3_t *j_i, const pcw_vec8_t *gp, const pcw_vec3_t *f,
                            const pcw_dist_limits_t *lim, pcw_dist_warm_t *warm, pcw_dist_out_t *out)
{
    if (j_i == NULL || gp == NULL || f == NULL || lim == NULL || out == NULL) {
        return PCW_ERR_ARG;
    }
    if (!pcw_isfinite_n(&j_i->m[0][0], 24) || !pcw_isfinite_n(gp->v, 8) || !pcw_isfinite_n(f->v, 3)) {
        return PCW_ERR_NONFINITE;
    }
    const pcw_status_t lst = pcw_dist_limits_check(lim);
    if (lst != PCW_OK) {
        return lst;
    }
    if (!lim->circle) {
        pcw_dist_box_solve(j_i, gp, f, lim, warm, out);
        return PCW_OK;
    }
    ws_t ws;
    ws.J = j_i;
    memcpy(ws.gp, gp->v, sizeof(ws.gp));
    memcpy(ws.f, f->v, sizeof(ws.f));
    build_rows(&ws, lim);
    memset(ws.n_act, 0, sizeof(ws.n_act));
    out->flags = 0;
    out->passes = 0;
    out->delivered = 1.0f;
    out->limited = 0;
    out->limit_reason = 0;
    const float s0 = gauge(&ws);
    if (s0 <= 1.0f) {
        memcpy(out->gamma, gp->v, sizeof(out->gamma));
        out->limit_reason = reasons(&ws, lim, out->gamma, &out->limited);
        if (warm != NULL) {
            memset(warm, 0, sizeof(*warm));
        }
        return PCW_OK;
    }
    /* back-off (pcw_dist.h): the target scale is s_t = max(1, (1 + d) s*); pass 1 runs down to
     * 1 / (1 + d) keeping the point at 1; if it stops at s* with s_t > 1, pass 2 runs to s_t */
    const float d = lim->backoff;
    const float s_lo = 1.0f / (1.0f + d);
    float s = 1.0f;
    float s_star = 0.0f; /* infeasible: where the path stopped */
    float hh[8];
    bool infeasible = false, missed = false, warm_ok = false;
    size_t bw = 0, bk = 0;
    if (warm != NULL) {
        warm_ok = try_warm(&ws, warm, d, &s, &s_star, hh, &infeasible, &bw, &bk);
    }
    if (warm_ok) {
        out->flags = (uint8_t)(out->flags | PCW_DIST_FLAG_WARM);
    } else {
        path_t r;
        homotopy(&ws, s0, s_lo, 1.0f, &r);
        out->passes = r.it;
        missed = r.missed;
        if (!r.infeasible && !r.missed) {
            /* alpha* >= 1 + d: the exact full wrench, from the point kept at s = 1 */
            s = 1.0f;
            if (r.marked) {
                memcpy(hh, r.h_mark, sizeof(hh));
                memcpy(ws.n_act, r.mark_n, sizeof(ws.n_act));
                memcpy(ws.act, r.mark_act, sizeof(ws.act));
            } else {
                missed = true; /* cannot happen: s_lo < 1 is on the path */
                s = r.s;
                memcpy(hh, r.h, sizeof(hh));
            }
        } else {
            infeasible = r.infeasible;
            s_star = r.s;
            bw = r.bw;
            bk = r.bk;
            const float s_t = r.infeasible ? (1.0f + d) * r.s : r.s;
            if (!r.infeasible || s_t <= r.s) {
                s = r.s; /* missed, or no back-off: where the path stopped */
                memcpy(hh, r.h, sizeof(hh));
            } else if (s_t <= 1.0f && r.marked) {
                s = 1.0f; /* alpha* in (1 / (1 + d), 1]: the full wrench */
                memcpy(hh, r.h_mark, sizeof(hh));
                memcpy(ws.n_act, r.mark_n, sizeof(ws.n_act));
                memcpy(ws.act, r.mark_act, sizeof(ws.act));
                infeasible = false;
            } else {
                /* pass 2 to s_t, above s*: it ends feasible there */
                const uint8_t n1[4] = {ws.n_act[0], ws.n_act[1], ws.n_act[2], ws.n_act[3]};
                uint8_t a1[4][2];
                memcpy(a1, ws.act, sizeof(a1));
                path_t r2;
                homotopy(&ws, s0, s_t, s_t, &r2);
                out->passes = (uint8_t)(out->passes + r2.it);
                missed = r2.missed;
                s = r2.s;
                memcpy(hh, r2.h, sizeof(hh));
                if (warm != NULL && !missed) {
                    /* the warm start keeps pass 1's end (for s*) and pass 2's set (for s_t) */
                    save_active(&ws, false, 0, 0, warm);
                    memcpy(warm->act2, warm->act, sizeof(warm->act2));
                    warm->n2 = warm->n;
                    memcpy(ws.n_act, n1, sizeof(n1));
                    memcpy(ws.act, a1, sizeof(a1));
                    save_active(&ws, true, bw, bk, warm);
                    warm->backed_off = true;
                    warm = NULL; /* saved */
                }
            }
        }
    }
    /* G = H / s, clamped to the box and (with the circle) into each wheel's true friction circle
     * against rounding: never beyond a limit */
    const float inv = 1.0f / s;
    for (size_t j = 0; j < 8; j++) {
        float g = hh[j] * inv;
        const float t = lim->t_lim[j];
        g = g > t ? t : (g < -t ? -t : g);
        out->gamma[j] = g;
    }
    if (lim->circle) {
        for (size_t i = 0; i < 4; i++) {
            const float fl = out->gamma[2 * i] / lim->r, ft = out->gamma[2 * i + 1] / lim->b;
            const float u2 = (fl * fl + ft * ft) / (lim->circle_force[i] * lim->circle_force[i]);
            if (u2 > 1.0f) {
                const float k = 1.0f / sqrtf(u2);
                out->gamma[2 * i] *= k;
                out->gamma[2 * i + 1] *= k;
            }
        }
    }
    out->delivered = inv < 1.0f ? inv : 1.0f;
    /* SCALED: less than the full wrench; INFEASIBLE: the full wrench is beyond the limits (with
     * the back-off a feasible request within d of the boundary is SCALED but not INFEASIBLE) */
    if (s > 1.0f) {
        out->flags = (uint8_t)(out->flags | PCW_DIST_FLAG_SCALED);
    }
    if (infeasible && s_star > 1.0f) {
        out->flags = (uint8_t)(out->flags | PCW_DIST_FLAG_INFEASIBLE);
    }
    if (missed) {
        out->flags = (uint8_t)(out->flags | PCW_DIST_FLAG_ITER_CAP);
        if (s > 1.0f) {
            out->flags = (uint8_t)(out->flags | PCW_DIST_FLAG_INFEASIBLE);
        }
    }
    out->limit_reason = reasons(&ws, lim, out->gamma, &out->limited);
    if (warm != NULL && !warm_ok) {
        if (missed) {
            memset(warm, 0, sizeof(*warm));
        } else {
            save_active(&ws, infeasible, bw, bk, warm);
        }
    }
    return PCW_OK;
}
