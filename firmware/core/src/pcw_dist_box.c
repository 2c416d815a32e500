/*
 * pcw_dist_box.c - the exact allocation within the box limits |G_j| <= T_j (pcw_dist.h, MATH.md
 * §6a): the largest deliverable fraction in closed form from the zonotope's facets, and the
 * closest allocation by a semismooth Newton method on the 3-D dual.
 *
 * Largest fraction. The wrenches the box can produce are the zonotope Z = J_I^T box =
 * sum_j [-T_j, T_j] g_j (g_j = row j of J_I). Every facet normal of a 3-D zonotope is the normal
 * u = g_a x g_b of two of its generators, its support value h(u) = sum_j T_j |g_j . u|, and for
 * any u with u . F > 0 a F in Z implies a (u . F) <= h(u). So
 *   alpha* = min over the 28 pairs (a, b) with u . F > 0 of h(u) / (u . F),
 * exactly (every u is an upper bound, the facets' are attained), no iteration; a pair of parallel
 * generators spans no facet and is skipped.
 *
 * Closest allocation at a fraction a (g0 = a Gp, b = a F):
 *   G = argmin 1/2 |G - g0|^2  s.t. J_I^T G = b, |G_j| <= T_j.
 * Its dual in the multiplier lambda of the three equations: G(lambda) = clamp(g0 + J_I lambda,
 * -T, T) minimises the Lagrangian, and lambda minimises the convex, piecewise quadratic, C^1
 *   psi(lambda) = sum_j huber_Tj(g0_j + g_j . lambda) - lambda . b,   grad psi = J_I^T G(lambda) - b
 * (huber_T(v) = v^2 / 2 for |v| <= T, T |v| - T^2 / 2 beyond). Newton steps with the generalised
 * Hessian sum over the joints not clamped of g_j g_j^T (plus a small multiple of the identity when
 * those do not span R^3), Armijo backtracking on psi: on a piecewise quadratic the step from the
 * right piece is exact, so the method stops after a few steps (one or two from the last step's
 * lambda). When a < alpha* the problem has an interior and lambda is finite. At a = alpha* (no
 * back-off) the feasible set is the facet's face: the joints off the facet's plane sit at their
 * bounds (sign of g_j . u) and the rest solve the same problem in the plane.
 */
#include <float.h>
#include <math.h>
#include <string.h>

#include "pcw/pcw_dist.h"
#include "pcw/pcw_mat.h"

/* a pair's normal counts when |g_a x g_b| > PAR_RTOL |g_a| |g_b| (about 1e-3 rad apart) */
#define PAR_RTOL 1.0e-3f
/* a joint is on a facet's plane when |g_j . u| <= PLANE_RTOL |g_j| |u| (two generators are in it
 * by construction, to float32 rounding; more in symmetric poses, e.g. the four roll joints of
 * aligned casters) */
#define PLANE_RTOL 1.0e-5f
/* Newton: converged when |J^T G - b|_1 <= RES_RTOL * scale (scale = |b|_1 + sum T_j |g_j|_1), or at
 * float32's floor (a step that no longer halves it) below RES_OK_RTOL * scale */
#define RES_RTOL 2.0e-7f
/* ... and accepted (else the fallback) at this */
#define RES_OK_RTOL 1.0e-5f
/* regularisation of the Newton matrix, relative to its scale */
#define REG_RTOL 1.0e-6f
#define ARMIJO 1.0e-4f
/* where the face cannot be held in float32: this fraction inside it */
#define FACE_BACKOFF 1.0e-5f

static float dot3(const float a[3], const float b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static float clampf(float x, float t)
{
    return x > t ? t : (x < -t ? -t : x);
}

pcw_status_t pcw_dist_max_fraction(const pcw_mat8x3_t *j_i, const pcw_vec3_t *f, const float t_lim[8],
                                   float *alpha)
{
    if (j_i == NULL || f == NULL || t_lim == NULL || alpha == NULL) {
        return PCW_ERR_ARG;
    }
    if (!pcw_isfinite_n(&j_i->m[0][0], 24) || !pcw_isfinite_n(f->v, 3) || !pcw_isfinite_n(t_lim, 8)) {
        return PCW_ERR_NONFINITE;
    }
    for (size_t j = 0; j < 8; j++) {
        if (!(t_lim[j] > 0.0f)) {
            return PCW_ERR_RANGE;
        }
    }
    *alpha = pcw_dist_box_fraction(j_i, f->v, t_lim, NULL);
    return PCW_OK;
}

float pcw_dist_box_fraction(const pcw_mat8x3_t *j_i, const float f[3], const float t_lim[8], float u_out[3])
{
    const float(*g)[3] = (const float(*)[3])j_i->m;
    float w[8][3], n2[8];
    for (size_t j = 0; j < 8; j++) {
        w[j][0] = t_lim[j] * g[j][0];
        w[j][1] = t_lim[j] * g[j][1];
        w[j][2] = t_lim[j] * g[j][2];
        n2[j] = dot3(w[j], w[j]);
    }
    float best_h = 1.0f, best_f = 0.0f; /* alpha* = best_h / best_f, +inf while best_f = 0 */
    for (size_t a = 0; a < 7; a++) {
        for (size_t b = a + 1; b < 8; b++) {
            const float u[3] = {w[a][1] * w[b][2] - w[a][2] * w[b][1], w[a][2] * w[b][0] - w[a][0] * w[b][2],
                                w[a][0] * w[b][1] - w[a][1] * w[b][0]};
            const float uu = dot3(u, u);
            if (!(uu > PAR_RTOL * PAR_RTOL * n2[a] * n2[b])) {
                continue; /* parallel: no facet */
            }
            const float uf = fabsf(dot3(u, f));
            /* h(u) over the scaled generators; a and b are orthogonal to u */
            float h = 0.0f;
            for (size_t j = 0; j < 8; j++) {
                if (j != a && j != b) {
                    h += fabsf(dot3(w[j], u));
                }
            }
            /* h / uf < best_h / best_f without a division */
            if (uf * best_h > h * best_f) {
                best_h = h;
                best_f = uf;
                if (u_out != NULL) {
                    const float sg = dot3(u, f) < 0.0f ? -1.0f : 1.0f;
                    u_out[0] = sg * u[0];
                    u_out[1] = sg * u[1];
                    u_out[2] = sg * u[2];
                }
            }
        }
    }
    if (!(best_f > 0.0f)) {
        if (u_out != NULL) {
            u_out[0] = u_out[1] = u_out[2] = 0.0f;
        }
        return FLT_MAX; /* F = 0 (or no facet faces it): every fraction */
    }
    return best_h / best_f;
}

/* G(lambda) (the clamp) and the residual r = J^T G - b over the joints in `use` (file comment);
 * the joints not in use keep g[j] (fixed; their part is in b already). v: g0 + J lambda. */
static void dual_point(const float (*gj)[3], const float g0[8], const float t[8], uint8_t use,
                       const float b[3], const float lam[3], float v[8], float g[8], uint8_t *free_mask,
                       float r[3])
{
    uint8_t fm = 0;
    r[0] = -b[0];
    r[1] = -b[1];
    r[2] = -b[2];
    for (size_t j = 0; j < 8; j++) {
        if ((use & (1u << j)) == 0u) {
            continue;
        }
        const float vj = g0[j] + dot3(gj[j], lam);
        float gv;
        if (fabsf(vj) < t[j]) {
            gv = vj;
            fm = (uint8_t)(fm | (1u << j));
        } else {
            gv = vj > 0.0f ? t[j] : -t[j];
        }
        v[j] = vj;
        g[j] = gv;
        r[0] += gv * gj[j][0];
        r[1] += gv * gj[j][1];
        r[2] += gv * gj[j][2];
    }
    *free_mask = fm;
}

/* huber_T(v) */
static float huber(float v, float t)
{
    const float av = fabsf(v);
    return av <= t ? 0.5f * v * v : t * (av - 0.5f * t);
}

/* psi(lambda + dlam) - psi(lambda) from the per-joint changes dv = g_j . dlam, computed as a
 * difference per joint (psi itself is a sum of terms up to T^2, and its float32 rounding would
 * hide the decrease of a step near the solution) */
static float dual_change(const float (*gj)[3], const float t[8], uint8_t use, const float b[3],
                         const float v[8], const float dlam[3])
{
    float dpsi = -dot3(dlam, b);
    for (size_t j = 0; j < 8; j++) {
        if ((use & (1u << j)) == 0u) {
            continue;
        }
        const float dv = dot3(gj[j], dlam);
        const float v0 = v[j], v1 = v0 + dv, tj = t[j];
        if (fabsf(v0) <= tj && fabsf(v1) <= tj) {
            dpsi += dv * (v0 + 0.5f * dv);
        } else if (v0 >= tj && v1 >= tj) {
            dpsi += tj * dv;
        } else if (v0 <= -tj && v1 <= -tj) {
            dpsi -= tj * dv;
        } else {
            dpsi += huber(v1, tj) - huber(v0, tj);
        }
    }
    return dpsi;
}

static float norm1(const float r[3])
{
    return fabsf(r[0]) + fabsf(r[1]) + fabsf(r[2]);
}

/* r minus its component along the unit vector u (u NULL: r unchanged) */
static void off_normal(float r[3], const float *u)
{
    if (u != NULL) {
        const float c = dot3(r, u);
        r[0] -= c * u[0];
        r[1] -= c * u[1];
        r[2] -= c * u[2];
    }
}

/* The dual Newton method (file comment) on the joints in `use`, from lam (updated). g holds the
 * fixed joints' values on entry and the allocation on return. un: NULL, or on a face the unit
 * normal of its plane: the joints in use then lie in the plane, and the residual's component
 * along un (the face's own rounding, which no lambda changes) is left out of the steps and the
 * test. Returns the iterations, or -1 when |J^T G - b| stayed above RES_OK_RTOL * scale. */
static int box_newton(const float (*gj)[3], const float g0[8], const float t[8], uint8_t use,
                      const float b[3], const float *un, float lam[3], float g[8], int max_it)
{
    float scale = norm1(b);
    float hscale = 0.0f;
    for (size_t j = 0; j < 8; j++) {
        if ((use & (1u << j)) != 0u) {
            scale += t[j] * (fabsf(gj[j][0]) + fabsf(gj[j][1]) + fabsf(gj[j][2]));
            hscale += dot3(gj[j], gj[j]);
        }
    }
    const float tol = RES_RTOL * scale, tol_ok = RES_OK_RTOL * scale;
    const float reg = REG_RTOL * hscale;
    uint8_t fm;
    float r[3], v[8];
    dual_point(gj, g0, t, use, b, lam, v, g, &fm, r);
    off_normal(r, un);
    float rn = norm1(r);
    int it = 0;
    float rn_prev = FLT_MAX;
    /* until the tolerance, or the float32 floor: a step that no longer halves the residual */
    while (rn > tol && it < max_it && !(rn > 0.5f * rn_prev && rn <= tol_ok)) {
        rn_prev = rn;
        it++;
        /* generalised Hessian over the free joints, regularised */
        pcw_mat3_t h = {{{reg, 0.0f, 0.0f}, {0.0f, reg, 0.0f}, {0.0f, 0.0f, reg}}};
        for (size_t j = 0; j < 8; j++) {
            if ((fm & (1u << j)) != 0u) {
                for (size_t p = 0; p < 3; p++) {
                    for (size_t q = 0; q <= p; q++) {
                        h.m[p][q] += gj[j][p] * gj[j][q];
                    }
                }
            }
        }
        pcw_mat3_t l;
        if (pcw_mat3_chol(&h, 0.0f, &l) != PCW_OK) {
            break;
        }
        const pcw_vec3_t rv = {{r[0], r[1], r[2]}};
        pcw_vec3_t dl;
        pcw_mat3_chol_solve(&l, &rv, &dl);
        /* direction -dl, slope r . (-dl) < 0; Armijo on the exact change of psi */
        const float slope = -(r[0] * dl.v[0] + r[1] * dl.v[1] + r[2] * dl.v[2]);
        if (!(slope < 0.0f)) {
            break;
        }
        float step = 1.0f;
        bool moved = false;
        for (int ls = 0; ls < 30 && !moved; ls++) {
            const float d3[3] = {-step * dl.v[0], -step * dl.v[1], -step * dl.v[2]};
            if (dual_change(gj, t, use, b, v, d3) <= ARMIJO * step * slope) {
                lam[0] += d3[0];
                lam[1] += d3[1];
                lam[2] += d3[2];
                dual_point(gj, g0, t, use, b, lam, v, g, &fm, r);
                off_normal(r, un);
                rn = norm1(r);
                moved = true;
            }
            step *= 0.5f;
        }
        if (!moved) {
            break; /* no decrease in float32: as close as it gets */
        }
    }
    return rn <= tol_ok ? it : -1;
}

/* The closest allocation at the fraction a < alpha* (interior), from lam (updated). */
static int solve_at(const float (*gj)[3], const float gp[8], const float f[3], const float t[8], float a,
                    float lam[3], float g[8])
{
    float g0[8];
    const float b[3] = {a * f[0], a * f[1], a * f[2]};
    for (size_t j = 0; j < 8; j++) {
        g0[j] = a * gp[j];
    }
    return box_newton(gj, g0, t, 0xFFu, b, NULL, lam, g, PCW_DIST_EXACT_MAX_ITER);
}

/* The closest allocation at a = alpha* on the face of the facet with normal u: the joints off
 * its plane at their bounds (sign of g_j . u), the others by the same method in the plane. */
static int solve_face(const float (*gj)[3], const float gp[8], const float f[3], const float t[8], float a,
                      const float u[3], float g[8])
{
    float g0[8], b[3] = {a * f[0], a * f[1], a * f[2]}, lam[3] = {0.0f, 0.0f, 0.0f};
    uint8_t use = 0xFFu;
    const float un = sqrtf(dot3(u, u));
    const float uh[3] = {u[0] / un, u[1] / un, u[2] / un};
    for (size_t j = 0; j < 8; j++) {
        g0[j] = a * gp[j];
        g[j] = 0.0f;
        const float c = dot3(gj[j], uh);
        if (fabsf(c) > PLANE_RTOL * sqrtf(dot3(gj[j], gj[j]))) {
            g[j] = c > 0.0f ? t[j] : -t[j];
            use = (uint8_t)(use & ~(1u << j));
            b[0] -= g[j] * gj[j][0];
            b[1] -= g[j] * gj[j][1];
            b[2] -= g[j] * gj[j][2];
        }
    }
    return box_newton(gj, g0, t, use, b, uh, lam, g, PCW_DIST_EXACT_MAX_ITER);
}

uint16_t pcw_dist_box_reasons(const pcw_dist_limits_t *lim, const float g[8], uint8_t *limited)
{
    uint16_t rs = 0;
    uint8_t mask = 0;
    for (size_t j = 0; j < 8; j++) {
        if (fabsf(g[j]) >= lim->t_lim[j] * (1.0f - PCW_DIST_AT_LIMIT_RTOL)) {
            rs = (uint16_t)(rs | ((unsigned)lim->reason[j] << (2 * j)));
            mask = (uint8_t)(mask | (1u << j));
        }
    }
    *limited = mask;
    return rs;
}

void pcw_dist_box_solve(const pcw_mat8x3_t *j_i, const pcw_vec8_t *gp, const pcw_vec3_t *f,
                        const pcw_dist_limits_t *lim, pcw_dist_warm_t *warm, pcw_dist_out_t *out)
{
    const float(*gj)[3] = (const float(*)[3])j_i->m;
    const float *t = lim->t_lim;
    out->flags = 0;
    out->passes = 0;
    out->delivered = 1.0f;
    /* Gp within the box: it is the answer */
    bool inside = true;
    for (size_t j = 0; j < 8; j++) {
        inside = inside && fabsf(gp->v[j]) <= t[j];
    }
    if (inside) {
        memcpy(out->gamma, gp->v, sizeof(out->gamma));
        out->limit_reason = pcw_dist_box_reasons(lim, out->gamma, &out->limited);
        if (warm != NULL) {
            memset(warm, 0, sizeof(*warm));
        }
        return;
    }
    float u[3];
    const float a_star = pcw_dist_box_fraction(j_i, f->v, t, u);
    const float d = lim->backoff;
    /* the fraction delivered: min(1, alpha* / (1 + d)) */
    float a = a_star >= 1.0f + d ? 1.0f : a_star / (1.0f + d);
    float g[8], lam[3] = {0.0f, 0.0f, 0.0f};
    int it;
    const bool on_face = !(a < a_star); /* d = 0 and alpha* < 1: the facet's face */
    if (on_face) {
        it = solve_face(gj, gp->v, f->v, t, a, u, g);
        if (it < 0) {
            /* float32 could not hold the face (a near-tie of facets): just inside it */
            it = solve_at(gj, gp->v, f->v, t, a * (1.0f - FACE_BACKOFF), lam, g);
            a *= 1.0f - FACE_BACKOFF;
        }
    } else {
        if (warm != NULL && warm->has_lambda) {
            memcpy(lam, warm->lambda, sizeof(lam));
            out->flags = (uint8_t)(out->flags | PCW_DIST_FLAG_WARM);
        }
        it = solve_at(gj, gp->v, f->v, t, a, lam, g);
        if (it < 0 && (out->flags & PCW_DIST_FLAG_WARM) != 0u) {
            lam[0] = lam[1] = lam[2] = 0.0f; /* cold again */
            out->flags = (uint8_t)(out->flags & ~PCW_DIST_FLAG_WARM);
            it = solve_at(gj, gp->v, f->v, t, a, lam, g);
        }
    }
    if (it < 0) {
        /* not converged (never seen in the tests, which count the iterations): the largest
         * multiple of Gp within the box, in the direction of F, flagged */
        float s = a;
        for (size_t j = 0; j < 8; j++) {
            const float ag = fabsf(gp->v[j]);
            if (ag * s > t[j]) {
                s = t[j] / ag;
            }
        }
        for (size_t j = 0; j < 8; j++) {
            g[j] = s * gp->v[j];
        }
        out->delivered = s;
        out->flags = (uint8_t)(out->flags | PCW_DIST_FLAG_ITER_CAP | PCW_DIST_FLAG_SCALED |
                               PCW_DIST_FLAG_INFEASIBLE);
        out->passes = PCW_DIST_EXACT_MAX_ITER;
        if (warm != NULL) {
            memset(warm, 0, sizeof(*warm));
        }
    } else {
        out->passes = (uint8_t)it;
        out->delivered = a;
        if (warm != NULL) {
            memset(warm, 0, sizeof(*warm));
            if (!on_face) {
                memcpy(warm->lambda, lam, sizeof(lam));
                warm->has_lambda = true;
            }
        }
    }
    for (size_t j = 0; j < 8; j++) {
        out->gamma[j] = clampf(g[j], t[j]);
    }
    if (out->delivered < 1.0f) {
        out->flags = (uint8_t)(out->flags | PCW_DIST_FLAG_SCALED);
    }
    if (a_star < 1.0f) {
        out->flags = (uint8_t)(out->flags | PCW_DIST_FLAG_INFEASIBLE);
    }
    out->limit_reason = pcw_dist_box_reasons(lim, out->gamma, &out->limited);
}
