/* pcw_kin.c - caster kinematics, MATH.md §2 (formulas in pcw_kin.h). */
#include "pcw/pcw_kin.h"

#include <math.h>
#include <string.h>

#include "pcw/pcw_mat.h"

#define PCW_PI_F 3.14159265358979f

float pcw_kin_wrap_angle(float a)
{
    if (!pcw_isfinite_n(&a, 1)) {
        return a;
    }
    float w = fmodf(a + PCW_PI_F, 2.0f * PCW_PI_F);
    if (w <= 0.0f) {
        w += 2.0f * PCW_PI_F;
    }
    return w - PCW_PI_F;
}

void pcw_kin_sincos(float x, float *s, float *c)
{
    const float ax = fabsf(x);
    if (ax <= 0.78539816f) { /* pi/4: no reduction */
        *s = sinf(x);
        *c = cosf(x);
        return;
    }
    if (!(ax <= 64.0f)) { /* large or not finite: libm's own reduction */
        *s = sinf(x);
        *c = cosf(x);
        return;
    }
    /* pi/2 = P1 + P2 + P3 (P1 12 significant bits, P2 17, P3 11; P1 + P2 + P3 is pi/2 to double
     * precision). |k| <= 41 here, so k P1 and k P2 are exact and x - k P1 is exact (Sterbenz). */
    const float p1 = 0x1.922p+0f, p2 = -0x1.2aefp-18f, p3 = 0x1.68cp-39f;
    const float q = x * 0x1.45f306p-1f; /* 2/pi */
    const int32_t k = (int32_t)(q >= 0.0f ? q + 0.5f : q - 0.5f);
    const float kf = (float)k;
    const float r = ((x - kf * p1) - kf * p2) - kf * p3;
    const float sr = sinf(r), cr = cosf(r);
    switch ((uint32_t)k & 3u) {
    case 0u: *s = sr; *c = cr; break;
    case 1u: *s = cr; *c = -sr; break;
    case 2u: *s = -sr; *c = -cr; break;
    default: *s = -cr; *c = sr; break;
    }
}

pcw_status_t pcw_kin_wheel_jacobian(const pcw_params_t *p, size_t wheel, float phi, pcw_mat3_t *j)
{
    if (p == NULL || j == NULL || wheel >= PCW_NUM_WHEELS) {
        return PCW_ERR_ARG;
    }
    if (!isfinite(phi)) {
        return PCW_ERR_NONFINITE;
    }
    const float beta = p->beta[wheel];
    const float psi = beta - phi;
    const float sb = sinf(beta), cb = cosf(beta);
    const float sp = sinf(psi), cp = cosf(psi);
    j->m[0][0] = p->h * sb + p->b * sp;
    j->m[0][1] = p->r * cp;
    j->m[0][2] = p->h * sb;
    j->m[1][0] = -p->h * cb - p->b * cp;
    j->m[1][1] = p->r * sp;
    j->m[1][2] = -p->h * cb;
    j->m[2][0] = 1.0f;
    j->m[2][1] = 0.0f;
    j->m[2][2] = 1.0f;
    return PCW_OK;
}

pcw_status_t pcw_kin_contact_point(const pcw_params_t *p, size_t wheel, float phi, float pc[2])
{
    if (p == NULL || pc == NULL || wheel >= PCW_NUM_WHEELS) {
        return PCW_ERR_ARG;
    }
    if (!isfinite(phi)) {
        return PCW_ERR_NONFINITE;
    }
    const float psi = p->beta[wheel] - phi;
    pc[0] = p->h * cosf(p->beta[wheel]) + p->b * cosf(psi);
    pc[1] = p->h * sinf(p->beta[wheel]) + p->b * sinf(psi);
    return PCW_OK;
}

pcw_status_t pcw_kin_update(pcw_kin_t *k, const pcw_params_t *p, const float phi[4])
{
    if (k == NULL || p == NULL || phi == NULL) {
        return PCW_ERR_ARG;
    }
    if (!pcw_isfinite_n(phi, 4)) {
        return PCW_ERR_NONFINITE;
    }
    /* Written in place, every field explicitly (this runs every control cycle). */
    const float ir = 1.0f / p->r, ib = 1.0f / p->b;
    float sx = 0.0f, sy = 0.0f, sr = 0.0f; /* sums of p_Cx, p_Cy, |p_C|^2 for A^T A */
    for (size_t i = 0; i < PCW_NUM_WHEELS; i++) {
        const float psi = p->beta[i] - phi[i];
        float cp, sp, cb, sb;
        pcw_kin_sincos(psi, &sp, &cp);
        pcw_kin_sincos(p->beta[i], &sb, &cb);
        k->phi[i] = phi[i];
        k->psi[i] = psi;
        k->u[i][0] = cp;
        k->u[i][1] = sp;
        k->n[i][0] = -sp;
        k->n[i][1] = cp;
        k->ps[i][0] = p->h * cb;
        k->ps[i][1] = p->h * sb;
        const float pcx = k->ps[i][0] + p->b * cp;
        const float pcy = k->ps[i][1] + p->b * sp;
        k->pc[i][0] = pcx;
        k->pc[i][1] = pcy;
        sx += pcx;
        sy += pcy;
        sr += pcx * pcx + pcy * pcy;
        /* A_i = [[1, 0, -p_Cy], [0, 1, p_Cx]] */
        k->A.m[2 * i][0] = 1.0f;
        k->A.m[2 * i][1] = 0.0f;
        k->A.m[2 * i][2] = -pcy;
        k->A.m[2 * i + 1][0] = 0.0f;
        k->A.m[2 * i + 1][1] = 1.0f;
        k->A.m[2 * i + 1][2] = pcx;
        k->B.b[i][0][0] = p->r * cp;
        k->B.b[i][0][1] = -p->b * sp;
        k->B.b[i][1][0] = p->r * sp;
        k->B.b[i][1][1] = p->b * cp;
        /* B_i^-1 = [[C/r, S/r], [-S/b, C/b]] in closed form (det B_i = r b > 0 always):
         * rho_dot = u.v_c / r, phi_dot = n.v_c / b with v_c = A_i xdot. */
        const float pcxu = pcx * sp - pcy * cp; /* p_C x u */
        const float pcxn = pcx * cp + pcy * sp; /* p_C x n */
        k->J_I.m[2 * i][0] = cp * ir;
        k->J_I.m[2 * i][1] = sp * ir;
        k->J_I.m[2 * i][2] = pcxu * ir;
        k->J_I.m[2 * i + 1][0] = -sp * ib;
        k->J_I.m[2 * i + 1][1] = cp * ib;
        k->J_I.m[2 * i + 1][2] = pcxn * ib;
    }
    /* J_F = (A^T A)^-1 A^T B. A^T A = [[4, 0, -Sy], [0, 4, Sx], [-Sy, Sx, S|p_C|^2]] is SPD
     * (rank 3 with two distinct contact points); inverted once by Cholesky. */
    const pcw_mat3_t ata = {{{4.0f, 0.0f, -sy}, {0.0f, 4.0f, sx}, {-sy, sx, sr}}};
    pcw_mat3_t atai;
    pcw_status_t st = pcw_mat3_inv_spd(&ata, PCW_MAT_CHOL_RTOL, &atai);
    if (st != PCW_OK) {
        memset(k, 0, sizeof(*k));
        return st;
    }
    for (size_t c = 0; c < 8; c++) {
        /* column c of A^T B: A_i^T [B_0c, B_1c] = [B_0c, B_1c, -p_Cy B_0c + p_Cx B_1c] */
        const size_t i = c / 2, cc = c % 2;
        const float b0 = k->B.b[i][0][cc], b1 = k->B.b[i][1][cc];
        const float col[3] = {b0, b1, -k->pc[i][1] * b0 + k->pc[i][0] * b1};
        for (size_t r = 0; r < 3; r++) {
            k->J_F.m[r][c] = atai.m[r][0] * col[0] + atai.m[r][1] * col[1] + atai.m[r][2] * col[2];
        }
    }
    return PCW_OK;
}

pcw_status_t pcw_kin_joint_rates(const pcw_kin_t *k, const pcw_vec3_t *xdot, float qa_dot[8],
                                 float sigma_dot[4])
{
    if (k == NULL || xdot == NULL) {
        return PCW_ERR_ARG;
    }
    if (!pcw_isfinite_n(xdot->v, 3)) {
        return PCW_ERR_NONFINITE;
    }
    pcw_vec8_t q;
    pcw_mat8x3_mulv(&k->J_I, xdot, &q);
    if (qa_dot != NULL) {
        memcpy(qa_dot, q.v, sizeof(q.v));
    }
    if (sigma_dot != NULL) {
        for (size_t i = 0; i < 4; i++) {
            sigma_dot[i] = xdot->v[2] - q.v[2 * i + 1];
        }
    }
    return PCW_OK;
}

pcw_status_t pcw_kin_twist(const pcw_kin_t *k, const float qa_dot[8], pcw_vec3_t *xdot)
{
    if (k == NULL || qa_dot == NULL || xdot == NULL) {
        return PCW_ERR_ARG;
    }
    if (!pcw_isfinite_n(qa_dot, 8)) {
        return PCW_ERR_NONFINITE;
    }
    pcw_vec8_t q;
    memcpy(q.v, qa_dot, sizeof(q.v));
    pcw_mat3x8_mulv(&k->J_F, &q, xdot);
    return PCW_OK;
}

pcw_status_t pcw_kin_slip_residual(const pcw_kin_t *k, const float qa_dot[8], float e[8],
                                   float slip[4])
{
    if (k == NULL || qa_dot == NULL) {
        return PCW_ERR_ARG;
    }
    if (!pcw_isfinite_n(qa_dot, 8)) {
        return PCW_ERR_NONFINITE;
    }
    pcw_vec8_t q, bq, ax;
    pcw_vec3_t x;
    memcpy(q.v, qa_dot, sizeof(q.v));
    pcw_blk8_mulv(&k->B, &q, &bq);
    pcw_mat3x8_mulv(&k->J_F, &q, &x);
    pcw_mat8x3_mulv(&k->A, &x, &ax);
    for (size_t i = 0; i < 4; i++) {
        const float e0 = bq.v[2 * i] - ax.v[2 * i];
        const float e1 = bq.v[2 * i + 1] - ax.v[2 * i + 1];
        if (e != NULL) {
            e[2 * i] = e0;
            e[2 * i + 1] = e1;
        }
        if (slip != NULL) {
            slip[i] = sqrtf(e0 * e0 + e1 * e1);
        }
    }
    return PCW_OK;
}

pcw_status_t pcw_kin_odom_step(pcw_vec3_t *pose, const pcw_vec3_t *xdot, float dt)
{
    if (pose == NULL || xdot == NULL) {
        return PCW_ERR_ARG;
    }
    if (!pcw_isfinite_n(pose->v, 3) || !pcw_isfinite_n(xdot->v, 3) || !pcw_isfinite_n(&dt, 1)) {
        return PCW_ERR_NONFINITE;
    }
    if (dt < 0.0f) {
        return PCW_ERR_RANGE;
    }
    /* Exact integration of a constant body twist: displacement in B is
     * [sin(a)/w * vx - (1-cos a)/w * vy, (1-cos a)/w * vx + sin(a)/w * vy], a = w dt. */
    const float a = xdot->v[2] * dt;
    float s_over, c_over; /* sin(a)/a and (1 - cos a)/a, series near 0 */
    if (fabsf(a) < 1.0e-3f) {
        s_over = 1.0f - a * a / 6.0f;
        c_over = 0.5f * a;
    } else {
        s_over = sinf(a) / a;
        c_over = (1.0f - cosf(a)) / a;
    }
    const float dx = (s_over * xdot->v[0] - c_over * xdot->v[1]) * dt;
    const float dy = (c_over * xdot->v[0] + s_over * xdot->v[1]) * dt;
    const float th = pose->v[2];
    float ct, st;
    pcw_kin_sincos(th, &st, &ct);
    pose->v[0] += ct * dx - st * dy;
    pose->v[1] += st * dx + ct * dy;
    pose->v[2] = pcw_kin_wrap_angle(th + a);
    return PCW_OK;
}
