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

void pcw_dyn_consts_init(pcw_dyn_consts_t *c, const pcw_params_t *p, const float ps[4][2])
{
    const float b = p->b, r = p->r;
    /* fork: rod with its centre at d = b / 2; wheel: disc with its centre at d = b (MATH.md §3) */
    const float m1 = p->m_fork * 0.5f * b + p->m_wheel * b;
    const float i_yaw = p->m_fork * b * b / 12.0f + p->m_wheel * r * r / 4.0f;
    const float i_spin = p->m_wheel * r * r / 2.0f;
    /* K / b^2 - 2 M1 / b = sum m ((d / b - 1)^2 - 1) + I_yaw / b^2, written without cancellation:
     * -3/4 m_fork - m_wheel + I_yaw / b^2 */
    c->ib = 1.0f / b;
    c->m1 = m1;
    c->kappa = i_yaw / (b * b) - 0.75f * p->m_fork - p->m_wheel;
    /* K / b - M1 = b (kappa + M1 / b) */
    c->k_b_m1 = b * (c->kappa + m1 / b);
    c->ispin_r2 = i_spin / (r * r);
    c->ispin_br2 = i_spin * b / (r * r);
    /* fixed in B: four base links (rods from the centre to p_S, centre at p_S / 2), fork and
     * wheel masses at p_S (their zeroth moment), the payload at the centre */
    const float m_line = p->m_fork + p->m_wheel;
    const float i_base = p->m_base * p->h * p->h / 12.0f;
    float m0 = p->payload_mass, s0x = 0.0f, s0y = 0.0f, i0 = p->payload_izz;
    for (size_t i = 0; i < PCW_NUM_WHEELS; i++) {
        const float x = ps[i][0], y = ps[i][1];
        const float r2 = x * x + y * y;
        m0 += p->m_base + m_line;
        s0x += (0.5f * p->m_base + m_line) * x;
        s0y += (0.5f * p->m_base + m_line) * y;
        i0 += (0.25f * p->m_base + m_line) * r2 + i_base;
    }
    c->m0 = m0;
    c->s0[0] = s0x;
    c->s0[1] = s0y;
    c->i0 = i0;
}

void pcw_dyn_model_c(const pcw_dyn_consts_t *c, const pcw_kin_t *k, const pcw_vec3_t *xdot,
                     pcw_mat3_t *lambda, pcw_vec3_t *mu)
{
    const float vx = xdot->v[0], vy = xdot->v[1], w = xdot->v[2];
    const float ib = c->ib, m1 = c->m1, kappa = c->kappa, kbm = c->k_b_m1;
    const float isr2 = c->ispin_r2, isbr2 = c->ispin_br2;
    float l00 = c->m0, l01 = 0.0f, l02 = -c->s0[1], l11 = c->m0, l12 = c->s0[0], l22 = c->i0;
    float mu0 = -w * (c->m0 * vy + w * c->s0[0]);
    float mu1 = w * (c->m0 * vx - w * c->s0[1]);
    float mu2 = w * (vx * c->s0[0] + vy * c->s0[1]);
    for (size_t i = 0; i < PCW_NUM_WHEELS; i++) {
        const float ux = k->u[i][0], uy = k->u[i][1];
        const float px = k->ps[i][0], py = k->ps[i][1];
        /* e = [u, p_S x u], c = [n, p_S . u], n = [-uy, ux] */
        const float e2 = px * uy - py * ux;
        const float c2 = px * ux + py * uy;
        const float rho_v = ux * vx + uy * vy + e2 * w;  /* e . xdot = r rho_dot */
        const float s = -(ux * vy - uy * vx + c2 * w) * ib; /* -c . xdot / b = w - phi_dot */
        const float phid = w - s;
        const float fe = s * (isbr2 * phid - m1 * s);
        const float fc = rho_v * ib * (kbm * phid - m1 * w);
        mu0 += fe * ux - fc * uy;
        mu1 += fe * uy + fc * ux;
        mu2 += fe * e2 + fc * c2;
        /* kappa c c^T + (I_spin / r^2) e e^T */
        const float kc0 = -kappa * uy, kc1 = kappa * ux, kc2 = kappa * c2;
        const float ie0 = isr2 * ux, ie1 = isr2 * uy, ie2 = isr2 * e2;
        l00 += -kc0 * uy + ie0 * ux;
        l01 += kc0 * ux + ie0 * uy;
        l02 += kc0 * c2 + ie0 * e2;
        l11 += kc1 * ux + ie1 * uy;
        l12 += kc1 * c2 + ie1 * e2;
        l22 += kc2 * c2 + ie2 * e2;
    }
    lambda->m[0][0] = l00;
    lambda->m[0][1] = l01;
    lambda->m[0][2] = l02;
    lambda->m[1][0] = l01;
    lambda->m[1][1] = l11;
    lambda->m[1][2] = l12;
    lambda->m[2][0] = l02;
    lambda->m[2][1] = l12;
    lambda->m[2][2] = l22;
    mu->v[0] = mu0;
    mu->v[1] = mu1;
    mu->v[2] = mu2;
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
    pcw_dyn_consts_t c;
    pcw_dyn_consts_init(&c, p, k->ps);
    pcw_mat3_t l;
    pcw_vec3_t m;
    pcw_dyn_model_c(&c, k, xdot, &l, &m);
    if (lambda != NULL) {
        *lambda = l;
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
        const pcw_status_t st = pcw_dyn_chain_mass(p, phi[i], &m);
        if (st != PCW_OK) {
            return st;
        }
        ma->b[i][0][0] = m.m[1][1];
        ma->b[i][0][1] = m.m[1][2];
        ma->b[i][1][0] = m.m[2][1];
        ma->b[i][1][1] = m.m[2][2];
    }
    return PCW_OK;
}
