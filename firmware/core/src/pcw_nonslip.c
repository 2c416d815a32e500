/* pcw_nonslip.c - Eq. 12, the friction circle, Eq. 14 and the robot-level bound (MATH.md §5). */
#include "pcw/pcw_nonslip.h"

#include <math.h>

#include "pcw/pcw_dyn.h"
#include "pcw/pcw_kin.h"
#include "pcw/pcw_mat.h"

pcw_status_t pcw_nonslip_limits(const pcw_params_t *p, const float q[4], pcw_dist_limits_t *lim)
{
    if (p == NULL || lim == NULL) {
        return PCW_ERR_ARG;
    }
    const float q0 = pcw_params_wheel_load(p);
    if (q != NULL && !pcw_isfinite_n(q, 4)) {
        return PCW_ERR_NONFINITE;
    }
    for (size_t i = 0; i < 4; i++) {
        const float qi = q != NULL ? q[i] : q0;
        const float ns[2] = {p->mu * qi * p->r, p->mu * qi * p->b};
        const float act[2] = {p->tau_roll_max, p->tau_steer_max};
        for (size_t a = 0; a < 2; a++) {
            const bool by_act = act[a] <= ns[a];
            lim->t_lim[2 * i + a] = by_act ? act[a] : ns[a];
            lim->reason[2 * i + a] = (uint8_t)(by_act ? PCW_DIST_REASON_ACTUATOR : PCW_DIST_REASON_NONSLIP);
        }
        lim->circle_force[i] = p->mu * qi;
    }
    lim->circle = p->friction_circle != 0.0f;
    lim->r = p->r;
    lim->b = p->b;
    lim->backoff = p->alloc_backoff;
    return PCW_OK;
}

pcw_status_t pcw_nonslip_circle_util(const pcw_params_t *p, const float q[4], const float gamma[8],
                                     float util[4])
{
    if (p == NULL || gamma == NULL || util == NULL) {
        return PCW_ERR_ARG;
    }
    const float q0 = pcw_params_wheel_load(p);
    for (size_t i = 0; i < 4; i++) {
        const float fmax = p->mu * (q != NULL ? q[i] : q0);
        const float fl = gamma[2 * i] / p->r;
        const float ft = gamma[2 * i + 1] / p->b;
        util[i] = sqrtf(fl * fl + ft * ft) / fmax;
    }
    return PCW_OK;
}

pcw_status_t pcw_nonslip_eq12_limits(const pcw_params_t *p, float lim[8])
{
    if (p == NULL || lim == NULL) {
        return PCW_ERR_ARG;
    }
    const float q = pcw_params_wheel_load(p);
    for (size_t i = 0; i < 4; i++) {
        lim[2 * i] = p->mu * q * p->r;
        lim[2 * i + 1] = p->mu * q * p->b;
    }
    return PCW_OK;
}

static pcw_status_t check_margin(const float gamma[8], float margin)
{
    if (!pcw_isfinite_n(gamma, 8) || !isfinite(margin)) {
        return PCW_ERR_NONFINITE;
    }
    if (!(margin > 0.0f && margin <= 1.0f)) {
        return PCW_ERR_RANGE;
    }
    return PCW_OK;
}

pcw_status_t pcw_nonslip_eq12_check(const pcw_params_t *p, const float gamma[8], float margin,
                                    uint8_t *viol)
{
    if (p == NULL || gamma == NULL || viol == NULL) {
        return PCW_ERR_ARG;
    }
    pcw_status_t st = check_margin(gamma, margin);
    if (st != PCW_OK) {
        return st;
    }
    float lim[8];
    (void)pcw_nonslip_eq12_limits(p, lim);
    uint8_t v = 0;
    for (size_t j = 0; j < 8; j++) {
        if (fabsf(gamma[j]) > margin * lim[j]) {
            v = (uint8_t)(v | (1u << j));
        }
    }
    *viol = v;
    return PCW_OK;
}

pcw_status_t pcw_nonslip_circle_check(const pcw_params_t *p, const float gamma[8], float margin,
                                      float util[4], uint8_t *viol)
{
    if (p == NULL || gamma == NULL || viol == NULL) {
        return PCW_ERR_ARG;
    }
    pcw_status_t st = check_margin(gamma, margin);
    if (st != PCW_OK) {
        return st;
    }
    const float fmax = p->mu * pcw_params_wheel_load(p);
    uint8_t v = 0;
    for (size_t i = 0; i < 4; i++) {
        const float fl = gamma[2 * i] / p->r;     /* longitudinal, from the roll torque */
        const float ft = gamma[2 * i + 1] / p->b; /* lateral, from the steer torque via the offset */
        const float u = sqrtf(fl * fl + ft * ft) / fmax;
        if (util != NULL) {
            util[i] = u;
        }
        if (u > margin) {
            v = (uint8_t)(v | (1u << i));
        }
    }
    *viol = v;
    return PCW_OK;
}

pcw_status_t pcw_nonslip_eq14_bound(const pcw_params_t *p, size_t wheel, float phi,
                                    const float mres[2], pcw_vec3_t *xdd_bound)
{
    if (p == NULL || mres == NULL || xdd_bound == NULL || wheel >= PCW_NUM_WHEELS) {
        return PCW_ERR_ARG;
    }
    if (!isfinite(phi) || !pcw_isfinite_n(mres, 2)) {
        return PCW_ERR_NONFINITE;
    }
    pcw_mat3_t j, lam;
    pcw_status_t st = pcw_kin_wheel_jacobian(p, wheel, phi, &j);
    if (st != PCW_OK) {
        return st;
    }
    st = pcw_dyn_lambda_i(p, wheel, phi, &lam);
    if (st != PCW_OK) {
        return st;
    }
    /* X = rows (rho, phi) = columns 1, 2 of J_i, transposed, times Lambda_i: X_{a,c} */
    float x[2][3];
    for (size_t a = 0; a < 2; a++) {
        for (size_t c = 0; c < 3; c++) {
            x[a][c] = j.m[0][a + 1] * lam.m[0][c] + j.m[1][a + 1] * lam.m[1][c] +
                      j.m[2][a + 1] * lam.m[2][c];
        }
    }
    const float q = pcw_params_wheel_load(p);
    const float rhs[2] = {p->mu * q * p->r + mres[0], p->mu * q * p->b + mres[1]};
    /* X^+ = X^T (X X^T)^-1 (X has full row rank: J_i and Lambda_i are invertible) */
    const float g00 = x[0][0] * x[0][0] + x[0][1] * x[0][1] + x[0][2] * x[0][2];
    const float g01 = x[0][0] * x[1][0] + x[0][1] * x[1][1] + x[0][2] * x[1][2];
    const float g11 = x[1][0] * x[1][0] + x[1][1] * x[1][1] + x[1][2] * x[1][2];
    const float det = g00 * g11 - g01 * g01;
    if (!(det > PCW_MAT_CHOL_RTOL * g00 * g11)) {
        return PCW_ERR_SINGULAR;
    }
    const float y0 = (g11 * rhs[0] - g01 * rhs[1]) / det;
    const float y1 = (-g01 * rhs[0] + g00 * rhs[1]) / det;
    for (size_t c = 0; c < 3; c++) {
        xdd_bound->v[c] = x[0][c] * y0 + x[1][c] * y1;
    }
    return PCW_OK;
}

pcw_status_t pcw_nonslip_accel_check(const pcw_params_t *p, const float acc_xy[2], float margin,
                                     bool *ok)
{
    if (p == NULL || acc_xy == NULL || ok == NULL) {
        return PCW_ERR_ARG;
    }
    if (!pcw_isfinite_n(acc_xy, 2) || !isfinite(margin)) {
        return PCW_ERR_NONFINITE;
    }
    if (!(margin > 0.0f && margin <= 1.0f)) {
        return PCW_ERR_RANGE;
    }
    *ok = sqrtf(acc_xy[0] * acc_xy[0] + acc_xy[1] * acc_xy[1]) <= margin * p->mu * p->g;
    return PCW_OK;
}
