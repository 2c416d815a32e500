/* pcw_kin.c - caster kinematics, MATH.md §2 (formulas in pcw_kin.h). */
#include "pcw/pcw_kin.h"

#include <math.h>
#include <string.h>

#include "pcw/pcw_mat.h"

#define PCW_PI_F 3.14159265358979f

float pcw_kin_wrap_angle(float a)
{
    /* the control step's angles are within a turn or two of the interval: one or two exact
     * subtractions of the float 2 pi (a - 2 pi is exact for a in [pi, 4 pi], Sterbenz) */
    const float two_pi = 2.0f * PCW_PI_F;
    if (a > -PCW_PI_F && a <= PCW_PI_F) {
        return a;
    }
    if (a > PCW_PI_F && a <= 3.0f * PCW_PI_F) {
        const float w = a - two_pi;
        return w > -PCW_PI_F ? w : w + two_pi;
    }
    if (a <= -PCW_PI_F && a > -3.0f * PCW_PI_F) {
        const float w = a + two_pi;
        return w <= PCW_PI_F ? w : w - two_pi;
    }
    if (!pcw_isfinite_n(&a, 1)) {
        return a;
    }
    float w = fmodf(a + PCW_PI_F, two_pi);
    if (w <= 0.0f) {
        w += two_pi;
    }
    return w - PCW_PI_F;
}

/* sin r and cos r for |r| <= pi/4 (plus a few ulp of the reduction): minimax polynomials of
 * degree 7 and 8 (coefficients from scripts/fit_core_kernels.py), within 4.2e-8 and 5.9e-8 of
 * the exact values in float32 evaluation. */
static void sincos_kernel(float r, float *s, float *c)
{
    const float z = r * r;
    *s = r + r * z * (-0x1.55554p-3f + z * (0x1.1105b4p-7f + z * -0x1.98da5cp-13f));
    *c = 1.0f - (0.5f * z - z * z * (0x1.55554ap-5f + z * (-0x1.6c0c8cp-10f + z * 0x1.9a025p-16f)));
}

void pcw_kin_sincos(float x, float *s, float *c)
{
    if (fabsf(x) <= 64.0f) {
        pcw_kin_sincos_reduced(x, s, c);
        return;
    }
    *s = sinf(x); /* large or not finite: libm's own reduction */
    *c = cosf(x);
}

void pcw_kin_sincos_reduced(float x, float *s, float *c)
{
    /* x = k pi/2 + r. pi/2 = P1 + P2 + P3 (P1 12 significant bits, P2 17, P3 11; P1 + P2 + P3 is
     * pi/2 to double precision). |k| <= 41 here, so k P1 and k P2 are exact and x - k P1 is exact
     * (Sterbenz); k = 0 gives r = x exactly. k is x 2/pi rounded to nearest by the 1.5 * 2^23
     * shifter (exact for |q| < 2^22; needs IEEE evaluation, no -ffast-math). */
    const float p1 = 0x1.922p+0f, p2 = -0x1.2aefp-18f, p3 = 0x1.68cp-39f;
    const float shifter = 0x1.8p+23f;
    const float kf = (x * 0x1.45f306p-1f + shifter) - shifter; /* 2/pi */
    const float r = ((x - kf * p1) - kf * p2) - kf * p3;
    float sr, cr;
    sincos_kernel(r, &sr, &cr);
    const uint32_t k = (uint32_t)(int32_t)kf;
    /* quadrant k mod 4: odd k swaps sin and cos; sin is negated in quadrants 2, 3, cos in 1, 2 */
    const float a = (k & 1u) != 0u ? cr : sr;
    const float b = (k & 1u) != 0u ? sr : cr;
    *s = (k & 2u) != 0u ? -a : a;
    *c = ((k + 1u) & 2u) != 0u ? -b : b;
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

void pcw_kin_geom_init(pcw_kin_geom_t *g, const pcw_params_t *p)
{
    g->r = p->r;
    g->b = p->b;
    g->ir = 1.0f / p->r;
    g->ib = 1.0f / p->b;
    for (size_t i = 0; i < PCW_NUM_WHEELS; i++) {
        g->beta[i] = p->beta[i];
    }
    for (size_t i = 0; i < PCW_NUM_WHEELS; i++) {
        pcw_kin_sincos(p->beta[i], &g->sb[i], &g->cb[i]);
        g->ps[i][0] = p->h * g->cb[i];
        g->ps[i][1] = p->h * g->sb[i];
    }
}

pcw_status_t pcw_kin_update(pcw_kin_t *k, const pcw_params_t *p, const float phi[4])
{
    if (k == NULL || p == NULL || phi == NULL) {
        return PCW_ERR_ARG;
    }
    if (!pcw_isfinite_n(phi, 4)) {
        return PCW_ERR_NONFINITE;
    }
    pcw_kin_geom_t g;
    pcw_kin_geom_init(&g, p);
    return pcw_kin_update_geom(k, &g, phi);
}

pcw_status_t pcw_kin_update_geom(pcw_kin_t *k, const pcw_kin_geom_t *g, const float phi[4])
{
    /* Written in place, every field explicitly (this runs every control cycle). */
    const float r = g->r, b = g->b, ir = g->ir, ib = g->ib;
    float sx = 0.0f, sy = 0.0f, sr = 0.0f; /* sums of p_Cx, p_Cy, |p_C|^2 */
    for (size_t i = 0; i < PCW_NUM_WHEELS; i++) {
        const float psi = g->beta[i] - phi[i];
        float cp, sp;
        pcw_kin_sincos(psi, &sp, &cp);
        k->phi[i] = phi[i];
        k->psi[i] = psi;
        k->u[i][0] = cp;
        k->u[i][1] = sp;
        k->n[i][0] = -sp;
        k->n[i][1] = cp;
        const float psx = g->ps[i][0], psy = g->ps[i][1];
        k->ps[i][0] = psx;
        k->ps[i][1] = psy;
        const float pcx = psx + b * cp;
        const float pcy = psy + b * sp;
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
        k->B.b[i][0][0] = r * cp;
        k->B.b[i][0][1] = -b * sp;
        k->B.b[i][1][0] = r * sp;
        k->B.b[i][1][1] = b * cp;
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
    /* J_F = (A^T A)^-1 A^T B in closed form: the least-squares rigid motion of the four contact
     * velocities v_i = B_i qa_dot_i. With the centroid c = mean p_C,i, d_i = p_C,i - c and the
     * spread D = sum |d_i|^2 = sum |p_C,i|^2 - |sum p_C,i|^2 / 4 (the last pivot of the Cholesky
     * factor of A^T A = [[4, 0, -Sy], [0, 4, Sx], [-Sy, Sx, S|p_C|^2]]):
     *   w = sum_i d_i x v_i / D,  [vx, vy] = mean v_i + w [c_y, -c_x]
     * so the column of joint j of wheel i, whose contact velocity is B_i e_j (r u_i for the roll,
     * b n_i for the steer), is w_j = d_i x (B_i e_j) / D and (B_i e_j) / 4 + w_j [c_y, -c_x].
     * Singular when D <= PCW_MAT_CHOL_RTOL max(4, S|p_C|^2), the Cholesky rule of pcw_mat3_chol:
     * impossible with validated parameters (the steering axes are at least 2 b apart). */
    const float cx = 0.25f * sx, cy = 0.25f * sy;
    const float spread = sr - (sx * cx + sy * cy);
    if (!(spread > PCW_MAT_CHOL_RTOL * (sr > 4.0f ? sr : 4.0f))) {
        memset(k, 0, sizeof(*k));
        return PCW_ERR_SINGULAR;
    }
    const float id = 1.0f / spread;
    for (size_t i = 0; i < PCW_NUM_WHEELS; i++) {
        const float cp = k->u[i][0], sp = k->u[i][1];
        const float dx = k->pc[i][0] - cx, dy = k->pc[i][1] - cy;
        const float wr = r * (dx * sp - dy * cp) * id; /* d_i x (r u_i) / D */
        const float wp = b * (dx * cp + dy * sp) * id; /* d_i x (b n_i) / D */
        k->J_F.m[0][2 * i] = 0.25f * r * cp + cy * wr;
        k->J_F.m[1][2 * i] = 0.25f * r * sp - cx * wr;
        k->J_F.m[2][2 * i] = wr;
        k->J_F.m[0][2 * i + 1] = -0.25f * b * sp + cy * wp;
        k->J_F.m[1][2 * i + 1] = 0.25f * b * cp - cx * wp;
        k->J_F.m[2][2 * i + 1] = wp;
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

void pcw_kin_twist_slip(const pcw_kin_t *k, const float qa_dot[8], pcw_vec3_t *xdot, float e[8],
                        float slip[4])
{
    float x0 = 0.0f, x1 = 0.0f, x2 = 0.0f;
    for (size_t j = 0; j < 8; j++) {
        x0 += k->J_F.m[0][j] * qa_dot[j];
        x1 += k->J_F.m[1][j] * qa_dot[j];
        x2 += k->J_F.m[2][j] * qa_dot[j];
    }
    xdot->v[0] = x0;
    xdot->v[1] = x1;
    xdot->v[2] = x2;
    if (e == NULL && slip == NULL) {
        return;
    }
    for (size_t i = 0; i < 4; i++) {
        /* B_i qa_dot_i (the wheel's own contact velocity) - A_i xdot (the rigid motion's) */
        const float rd = qa_dot[2 * i], pd = qa_dot[2 * i + 1];
        const float e0 = k->B.b[i][0][0] * rd + k->B.b[i][0][1] * pd - (x0 - k->pc[i][1] * x2);
        const float e1 = k->B.b[i][1][0] * rd + k->B.b[i][1][1] * pd - (x1 + k->pc[i][0] * x2);
        if (e != NULL) {
            e[2 * i] = e0;
            e[2 * i + 1] = e1;
        }
        if (slip != NULL) {
            slip[i] = sqrtf(e0 * e0 + e1 * e1);
        }
    }
}

pcw_status_t pcw_kin_twist(const pcw_kin_t *k, const float qa_dot[8], pcw_vec3_t *xdot)
{
    if (k == NULL || qa_dot == NULL || xdot == NULL) {
        return PCW_ERR_ARG;
    }
    if (!pcw_isfinite_n(qa_dot, 8)) {
        return PCW_ERR_NONFINITE;
    }
    pcw_kin_twist_slip(k, qa_dot, xdot, NULL, NULL);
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
    pcw_vec3_t x;
    pcw_kin_twist_slip(k, qa_dot, &x, e, slip);
    return PCW_OK;
}

void pcw_kin_odom_advance(pcw_vec3_t *pose, const pcw_vec3_t *xdot, float dt)
{
    /* Exact integration of a constant body twist: displacement in B is
     * [sin(a)/w * vx - (1-cos a)/w * vy, (1-cos a)/w * vx + sin(a)/w * vy], a = w dt. */
    const float a = xdot->v[2] * dt;
    float s_over, c_over; /* sin(a)/a and (1 - cos a)/a */
    if (fabsf(a) < 0.1f) {
        /* series: the first omitted terms are a^6/5040 and a^7/40320, below 2.5e-10 */
        const float a2 = a * a;
        s_over = 1.0f - a2 * (1.0f / 6.0f - a2 * (1.0f / 120.0f));
        c_over = a * (0.5f - a2 * (1.0f / 24.0f - a2 * (1.0f / 720.0f)));
    } else {
        /* sin a = 2 sin(a/2) cos(a/2), 1 - cos a = 2 sin^2(a/2): no cancellation */
        float sh, ch;
        pcw_kin_sincos(0.5f * a, &sh, &ch);
        s_over = 2.0f * sh * ch / a;
        c_over = 2.0f * sh * sh / a;
    }
    const float dx = (s_over * xdot->v[0] - c_over * xdot->v[1]) * dt;
    const float dy = (c_over * xdot->v[0] + s_over * xdot->v[1]) * dt;
    const float th = pose->v[2];
    float ct, st;
    pcw_kin_sincos(th, &st, &ct);
    pose->v[0] += ct * dx - st * dy;
    pose->v[1] += st * dx + ct * dy;
    pose->v[2] = pcw_kin_wrap_angle(th + a);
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
    pcw_kin_odom_advance(pose, xdot, dt);
    return PCW_OK;
}
