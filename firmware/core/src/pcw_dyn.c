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

static void set3(float v[3], float a, float b, float c)
{
    v[0] = a;
    v[1] = b;
    v[2] = c;
}

/* Body `index` (3i: base link i, 3i+1: fork i, 3i+2: wheel i, 12: payload) at the configuration
 * of k; one at a time so the model needs one body on the stack, not thirteen. */
static void fill_body(const pcw_params_t *p, const pcw_kin_t *k, size_t index, pcw_dyn_body_t *bd)
{
    /* Every field is written explicitly: no memset, which newlib-nano runs byte by byte. */
    set3(bd->js, 0.0f, 0.0f, 0.0f);
    set3(bd->djs, 0.0f, 0.0f, 0.0f);
    bd->ispin = 0.0f;
    if (index >= 12 || index % 3 == 0) {
        /* payload at the centre, or base link i (rod from the steering axis to the centre) */
        const bool payload = index >= 12;
        bd->kind = payload ? PCW_DYN_BODY_PAYLOAD : PCW_DYN_BODY_BASE_LINK;
        bd->wheel = payload ? -1 : (int)(index / 3);
        bd->mass = payload ? p->payload_mass : p->m_base;
        bd->izz = payload ? p->payload_izz : p->m_base * p->h * p->h / 12.0f;
        bd->pos[0] = payload ? 0.0f : 0.5f * k->ps[index / 3][0];
        bd->pos[1] = payload ? 0.0f : 0.5f * k->ps[index / 3][1];
        set3(bd->jv[0], 1.0f, 0.0f, -bd->pos[1]);
        set3(bd->jv[1], 0.0f, 1.0f, bd->pos[0]);
        set3(bd->jw, 0.0f, 0.0f, 1.0f);
        set3(bd->djv[0], 0.0f, 0.0f, 0.0f);
        set3(bd->djv[1], 0.0f, 0.0f, 0.0f);
        set3(bd->djw, 0.0f, 0.0f, 0.0f);
        return;
    }
    const size_t i = index / 3;
    const float *u = k->u[i], *n = k->n[i], *ps = k->ps[i];
    bd->wheel = (int)i;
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
    set3(bd->js, k->J_I.m[2 * i][0], k->J_I.m[2 * i][1], k->J_I.m[2 * i][2]);
    set3(bd->djs, -n[0] * ir, -n[1] * ir, -psxn * ir);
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

/* Adds one translating point body to Lambda* (upper triangle) and mu*: mass m at pos in B,
 * moving with the caster of its wheel as pos(phi) with dpos/dphi = r1, d2pos/dphi2 = r2 (both
 * zero for bodies fixed in B). Its velocity Jacobian is jv = E'(pos) + r1 jphi^T with
 * E'(pos) = [[1, 0, -pos_y], [0, 1, pos_x]]; the velocity part of its base-frame acceleration is
 * phid (djv/dphi) xdot + w x v. This is pcw_dyn_bodies()' body sum, expanded (tests compare). */
static void add_point(float m, const float pos[2], const float r1[2], const float r2[2],
                      const float jphi[3], float phid, float dphid, const float x[3],
                      float lam[3][3], float mu[3])
{
    const float w = x[2];
    const float v0 = x[0] - w * pos[1] + r1[0] * phid;
    const float v1 = x[1] + w * pos[0] + r1[1] * phid;
    const float dj0 = r2[0] * phid + r1[0] * dphid - r1[1] * w; /* (djv/dphi xdot)_x */
    const float dj1 = r2[1] * phid + r1[1] * dphid + r1[0] * w;
    const float a0 = phid * dj0 - w * v1;
    const float a1 = phid * dj1 + w * v0;
    const float ra = r1[0] * a0 + r1[1] * a1;
    mu[0] += m * (a0 + jphi[0] * ra);
    mu[1] += m * (a1 + jphi[1] * ra);
    mu[2] += m * (-pos[1] * a0 + pos[0] * a1 + jphi[2] * ra);
    /* jv^T jv = E'^T E' + c jphi^T + jphi c^T + |r1|^2 jphi jphi^T, c = E'^T r1 */
    const float e[3][3] = {{1.0f, 0.0f, -pos[1]},
                           {0.0f, 1.0f, pos[0]},
                           {-pos[1], pos[0], pos[0] * pos[0] + pos[1] * pos[1]}};
    const float c[3] = {r1[0], r1[1], -pos[1] * r1[0] + pos[0] * r1[1]};
    const float rr = r1[0] * r1[0] + r1[1] * r1[1];
    for (size_t i = 0; i < 3; i++) {
        for (size_t j = i; j < 3; j++) {
            lam[i][j] += m * (e[i][j] + c[i] * jphi[j] + jphi[i] * c[j] + rr * jphi[i] * jphi[j]);
        }
    }
}

/* Adds a yaw (or spin) inertia I with rate jr . xdot and rate derivative ar (velocity part). */
static void add_rotor(float inertia, const float jr[3], float ar, float lam[3][3], float mu[3])
{
    for (size_t i = 0; i < 3; i++) {
        mu[i] += inertia * jr[i] * ar;
        for (size_t j = i; j < 3; j++) {
            lam[i][j] += inertia * jr[i] * jr[j];
        }
    }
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
    float lam[3][3] = {{0.0f, 0.0f, 0.0f}, {0.0f, 0.0f, 0.0f}, {0.0f, 0.0f, 0.0f}};
    float m[3] = {0.0f, 0.0f, 0.0f};
    const float ib = 1.0f / p->b, ir = 1.0f / p->r;
    const float zero2[2] = {0.0f, 0.0f};
    const float zero3[3] = {0.0f, 0.0f, 0.0f};
    const float e3[3] = {0.0f, 0.0f, 1.0f};
    const float i_base = p->m_base * p->h * p->h / 12.0f;
    /* fork and wheel yaw together: they share the rate w - phi_dot_i */
    const float i_yaw = p->m_fork * p->b * p->b / 12.0f + p->m_wheel * p->r * p->r / 4.0f;
    const float i_spin = p->m_wheel * p->r * p->r / 2.0f;
    for (size_t i = 0; i < 4; i++) {
        const float *u = k->u[i], *n = k->n[i], *ps = k->ps[i];
        const float *jphi = k->J_I.m[2 * i + 1], *jrho = k->J_I.m[2 * i];
        const float phid = dot3(jphi, x);
        /* (d J_I,phi / dphi) xdot and (d J_I,rho / dphi) xdot */
        const float dphid = (u[0] * x[0] + u[1] * x[1] + (ps[0] * u[1] - ps[1] * u[0]) * x[2]) * ib;
        const float drhod = -(n[0] * x[0] + n[1] * x[1] + (ps[0] * n[1] - ps[1] * n[0]) * x[2]) * ir;
        /* base link: rod from the steering axis to the centre, fixed in B */
        {
            const float bx = 0.5f * ps[0], by = 0.5f * ps[1];
            const float v0 = x[0] - x[2] * by, v1 = x[1] + x[2] * bx;
            const float a0 = -x[2] * v1, a1 = x[2] * v0; /* w x v only: no relative motion */
            m[0] += p->m_base * a0;
            m[1] += p->m_base * a1;
            m[2] += p->m_base * (-by * a0 + bx * a1);
            lam[0][0] += p->m_base;
            lam[1][1] += p->m_base;
            lam[0][2] -= p->m_base * by;
            lam[1][2] += p->m_base * bx;
            lam[2][2] += p->m_base * (bx * bx + by * by) + i_base;
        }
        /* fork (centre at b/2 along u) and wheel (centre above the contact, b along u) */
        const float hb = 0.5f * p->b;
        const float pf[2] = {ps[0] + hb * u[0], ps[1] + hb * u[1]};
        const float f1[2] = {-hb * n[0], -hb * n[1]}, f2[2] = {-hb * u[0], -hb * u[1]};
        add_point(p->m_fork, pf, f1, f2, jphi, phid, dphid, x, lam, m);
        const float w1[2] = {-p->b * n[0], -p->b * n[1]}, w2[2] = {-p->b * u[0], -p->b * u[1]};
        add_point(p->m_wheel, k->pc[i], w1, w2, jphi, phid, dphid, x, lam, m);
        const float jw[3] = {-jphi[0], -jphi[1], 1.0f - jphi[2]};
        add_rotor(i_yaw, jw, -phid * dphid, lam, m);
        add_rotor(i_spin, jrho, phid * drhod, lam, m);
    }
    if (p->payload_mass != 0.0f || p->payload_izz != 0.0f) {
        add_point(p->payload_mass, zero2, zero2, zero2, zero3, 0.0f, 0.0f, x, lam, m);
        add_rotor(p->payload_izz, e3, 0.0f, lam, m);
    }
    if (lambda != NULL) {
        for (size_t r = 0; r < 3; r++) {
            for (size_t c = 0; c < 3; c++) {
                lambda->m[r][c] = (c >= r) ? lam[r][c] : lam[c][r];
            }
        }
    }
    if (mu != NULL) {
        mu->v[0] = m[0];
        mu->v[1] = m[1];
        mu->v[2] = m[2];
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
