/* pcw_dyn.c - chain inertia, Lambda_i, and Lambda*, mu* body by body (MATH.md §3). */
#include "pcw/pcw_dyn.h"

#include <math.h>
#include <string.h>

#include "pcw/pcw_mat.h"

pcw_status_t pcw_dyn_chain_mass(const pcw_params_t *p, float phi, pcw_mat3_t *m)
{
    if (p == NULL || m == NULL) {
        return PCW_ERR_ARG;
    }
    if (!isfinite(phi)) {
        return PCW_ERR_NONFINITE;
    }
    const float m1 = p->m_wheel, m2 = p->m_fork, m3 = p->m_base;
    const float b = p->b, r = p->r;
    const float c2 = 0.5f * b, c3 = 0.5f * p->h;
    const float i2 = m2 * b * b / 12.0f, i3 = m3 * p->h * p->h / 12.0f;
    const float i1z = m1 * r * r / 4.0f, i1s = m1 * r * r / 2.0f;
    const float cphi = cosf(phi), sphi = sinf(phi);
    m->m[0][0] = i1z + i2 + i3 + m2 * c2 * c2 + m3 * (b * b + 2.0f * b * c3 * cphi + c3 * c3);
    m->m[1][1] = i1s + (m1 + m2 + m3) * r * r;
    m->m[2][2] = i3 + m3 * c3 * c3;
    m->m[0][1] = m3 * c3 * r * sphi;
    m->m[1][0] = m->m[0][1];
    m->m[1][2] = m->m[0][1];
    m->m[2][1] = m->m[0][1];
    m->m[0][2] = i3 + m3 * c3 * (c3 + b * cphi);
    m->m[2][0] = m->m[0][2];
    return PCW_OK;
}

pcw_status_t pcw_dyn_lambda_i(const pcw_params_t *p, size_t wheel, float phi, pcw_mat3_t *lambda)
{
    if (p == NULL || lambda == NULL || wheel >= PCW_NUM_WHEELS) {
        return PCW_ERR_ARG;
    }
    pcw_mat3_t j, ji, m, t;
    pcw_status_t st = pcw_kin_wheel_jacobian(p, wheel, phi, &j);
    if (st != PCW_OK) {
        return st;
    }
    st = pcw_mat3_inv(&j, PCW_MAT_INV_RTOL, &ji, NULL);
    if (st != PCW_OK) {
        return st;
    }
    (void)pcw_dyn_chain_mass(p, phi, &m);
    pcw_mat3_mul(&m, &ji, &t); /* M J^-1 */
    for (size_t a = 0; a < 3; a++) {
        for (size_t c = 0; c < 3; c++) {
            float s = 0.0f;
            for (size_t k = 0; k < 3; k++) {
                s += ji.m[k][a] * t.m[k][c];
            }
            lambda->m[a][c] = s;
        }
    }
    return PCW_OK;
}

static void add_payload_lambda(const pcw_params_t *p, pcw_mat3_t *lambda)
{
    lambda->m[0][0] += p->payload_mass;
    lambda->m[1][1] += p->payload_mass;
    lambda->m[2][2] += p->payload_izz;
}

pcw_status_t pcw_dyn_lambda_chain_sum(const pcw_params_t *p, const float phi[4], pcw_mat3_t *lambda)
{
    if (p == NULL || phi == NULL || lambda == NULL) {
        return PCW_ERR_ARG;
    }
    pcw_mat3_t sum;
    memset(&sum, 0, sizeof(sum));
    for (size_t i = 0; i < 4; i++) {
        pcw_mat3_t li;
        pcw_status_t st = pcw_dyn_lambda_i(p, i, phi[i], &li);
        if (st != PCW_OK) {
            return st;
        }
        pcw_mat3_add(&sum, &li, &sum);
    }
    add_payload_lambda(p, &sum);
    *lambda = sum;
    return PCW_OK;
}

/* Point body on the caster at r(phi) = p_S + d u: relative velocity (dr/dphi) phi_dot with
 * dr/dphi = -d n and d2r/dphi2 = -d u (u, n turn with psi = beta - phi). */
static void caster_point(const pcw_kin_t *k, size_t i, float d, const float jphi[3],
                         const float djphi[3], pcw_dyn_body_t *bd)
{
    const float pos_x = k->ps[i][0] + d * k->u[i][0];
    const float pos_y = k->ps[i][1] + d * k->u[i][1];
    const float r1[2] = {-d * k->n[i][0], -d * k->n[i][1]};
    const float r2[2] = {-d * k->u[i][0], -d * k->u[i][1]};
    bd->pos[0] = pos_x;
    bd->pos[1] = pos_y;
    for (size_t c = 0; c < 3; c++) {
        bd->jv[0][c] = r1[0] * jphi[c];
        bd->jv[1][c] = r1[1] * jphi[c];
        bd->djv[0][c] = r2[0] * jphi[c] + r1[0] * djphi[c];
        bd->djv[1][c] = r2[1] * jphi[c] + r1[1] * djphi[c];
        bd->jw[c] = -jphi[c];
        bd->djw[c] = -djphi[c];
    }
    /* base-fixed part [[1, 0, -y], [0, 1, x]] and its phi-derivative */
    bd->jv[0][0] += 1.0f;
    bd->jv[0][2] -= pos_y;
    bd->jv[1][1] += 1.0f;
    bd->jv[1][2] += pos_x;
    bd->djv[0][2] -= r1[1];
    bd->djv[1][2] += r1[0];
    bd->jw[2] += 1.0f;
}

/* Body `index` (3i: base link i, 3i+1: fork i, 3i+2: wheel i, 12: payload) at the configuration
 * of k; one at a time so the model needs one body on the stack, not thirteen. */
static void fill_body(const pcw_params_t *p, const pcw_kin_t *k, size_t index, pcw_dyn_body_t *bd)
{
    memset(bd, 0, sizeof(*bd));
    if (index >= 12) {
        bd->kind = PCW_DYN_BODY_PAYLOAD;
        bd->wheel = -1;
        bd->mass = p->payload_mass;
        bd->izz = p->payload_izz;
        bd->jv[0][0] = 1.0f;
        bd->jv[1][1] = 1.0f;
        bd->jw[2] = 1.0f;
        return;
    }
    const size_t i = index / 3;
    const float *u = k->u[i], *n = k->n[i], *ps = k->ps[i];
    bd->wheel = (int)i;
    if (index % 3 == 0) {
        bd->kind = PCW_DYN_BODY_BASE_LINK;
        bd->mass = p->m_base;
        bd->izz = p->m_base * p->h * p->h / 12.0f;
        bd->pos[0] = 0.5f * ps[0];
        bd->pos[1] = 0.5f * ps[1];
        bd->jv[0][0] = 1.0f;
        bd->jv[0][2] = -bd->pos[1];
        bd->jv[1][1] = 1.0f;
        bd->jv[1][2] = bd->pos[0];
        bd->jw[2] = 1.0f;
        return;
    }
    const float ib = 1.0f / p->b;
    const float psxu = ps[0] * u[1] - ps[1] * u[0];
    const float jphi[3] = {k->J_I.m[2 * i + 1][0], k->J_I.m[2 * i + 1][1], k->J_I.m[2 * i + 1][2]};
    /* d/dphi of J_I,phi = (1/b)[n, p_S x n + b] */
    const float djphi[3] = {u[0] * ib, u[1] * ib, psxu * ib};
    if (index % 3 == 1) {
        bd->kind = PCW_DYN_BODY_FORK;
        bd->mass = p->m_fork;
        bd->izz = p->m_fork * p->b * p->b / 12.0f;
        caster_point(k, i, 0.5f * p->b, jphi, djphi, bd);
        return;
    }
    const float ir = 1.0f / p->r;
    const float psxn = ps[0] * n[1] - ps[1] * n[0];
    bd->kind = PCW_DYN_BODY_WHEEL;
    bd->mass = p->m_wheel;
    bd->izz = p->m_wheel * p->r * p->r / 4.0f;
    bd->ispin = p->m_wheel * p->r * p->r / 2.0f;
    caster_point(k, i, p->b, jphi, djphi, bd);
    /* spin rate rho_dot = J_I,rho xdot, J_I,rho = (1/r)[u, p_S x u], d/dphi = -(1/r)[n, p_S x n] */
    for (size_t c = 0; c < 3; c++) {
        bd->js[c] = k->J_I.m[2 * i][c];
    }
    bd->djs[0] = -n[0] * ir;
    bd->djs[1] = -n[1] * ir;
    bd->djs[2] = -psxn * ir;
}

pcw_status_t pcw_dyn_bodies(const pcw_params_t *p, const pcw_kin_t *k,
                            pcw_dyn_body_t bodies[PCW_DYN_NUM_BODIES])
{
    if (p == NULL || k == NULL || bodies == NULL) {
        return PCW_ERR_ARG;
    }
    for (size_t b = 0; b < PCW_DYN_NUM_BODIES; b++) {
        fill_body(p, k, b, &bodies[b]);
    }
    return PCW_OK;
}

static float dot3(const float a[3], const float b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

pcw_status_t pcw_dyn_model(const pcw_params_t *p, const pcw_kin_t *k, const pcw_vec3_t *xdot,
                           pcw_mat3_t *lambda, pcw_vec3_t *mu)
{
    if (p == NULL || k == NULL || xdot == NULL) {
        return PCW_ERR_ARG;
    }
    if (!pcw_isfinite_n(xdot->v, 3)) {
        return PCW_ERR_NONFINITE;
    }
    const float *x = xdot->v;
    const float w = x[2];
    pcw_mat3_t lam;
    memset(&lam, 0, sizeof(lam));
    pcw_vec3_t m = {{0.0f, 0.0f, 0.0f}};
    for (size_t b = 0; b < PCW_DYN_NUM_BODIES; b++) {
        pcw_dyn_body_t body;
        fill_body(p, k, b, &body);
        const pcw_dyn_body_t *bd = &body;
        /* phi_dot of the body's own wheel (fixed bodies have zero derivatives anyway) */
        const float phid = (bd->wheel >= 0) ? dot3(k->J_I.m[2 * (size_t)bd->wheel + 1], x) : 0.0f;
        const float v0 = dot3(bd->jv[0], x), v1 = dot3(bd->jv[1], x);
        /* velocity part of the base-frame acceleration: Jdot xdot + w x v */
        const float a0 = phid * dot3(bd->djv[0], x) - w * v1;
        const float a1 = phid * dot3(bd->djv[1], x) + w * v0;
        const float aw = phid * dot3(bd->djw, x);
        const float as = phid * dot3(bd->djs, x);
        for (size_t r = 0; r < 3; r++) {
            m.v[r] += bd->mass * (bd->jv[0][r] * a0 + bd->jv[1][r] * a1) + bd->izz * bd->jw[r] * aw +
                      bd->ispin * bd->js[r] * as;
            for (size_t c = r; c < 3; c++) { /* upper triangle; mirrored below */
                lam.m[r][c] += bd->mass * (bd->jv[0][r] * bd->jv[0][c] + bd->jv[1][r] * bd->jv[1][c]) +
                               bd->izz * bd->jw[r] * bd->jw[c] + bd->ispin * bd->js[r] * bd->js[c];
            }
        }
    }
    lam.m[1][0] = lam.m[0][1];
    lam.m[2][0] = lam.m[0][2];
    lam.m[2][1] = lam.m[1][2];
    if (lambda != NULL) {
        *lambda = lam;
    }
    if (mu != NULL) {
        *mu = m;
    }
    return PCW_OK;
}

pcw_status_t pcw_dyn_actuated_mass(const pcw_params_t *p, const float phi[4], pcw_blk8_t *ma)
{
    if (p == NULL || phi == NULL || ma == NULL) {
        return PCW_ERR_ARG;
    }
    if (!pcw_isfinite_n(phi, 4)) {
        return PCW_ERR_NONFINITE;
    }
    for (size_t i = 0; i < 4; i++) {
        pcw_mat3_t m;
        (void)pcw_dyn_chain_mass(p, phi[i], &m);
        ma->b[i][0][0] = m.m[1][1];
        ma->b[i][0][1] = m.m[1][2];
        ma->b[i][1][0] = m.m[2][1];
        ma->b[i][1][1] = m.m[2][2];
    }
    return PCW_OK;
}
