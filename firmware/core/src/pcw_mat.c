/* pcw_mat.c - small fixed-size linear algebra (see pcw_mat.h for conventions). */
#include "pcw/pcw_mat.h"

#include <math.h>
#include <string.h>

/* max of two finite floats (fmaxf is a library call on the Cortex-M4, with NaN handling the
 * callers never need: their inputs are checked finite) */
static float maxf(float a, float b)
{
    return a > b ? a : b;
}

void pcw_mat3_identity(pcw_mat3_t *out)
{
    memset(out, 0, sizeof(*out));
    out->m[0][0] = 1.0f;
    out->m[1][1] = 1.0f;
    out->m[2][2] = 1.0f;
}

void pcw_mat3_transpose(const pcw_mat3_t *a, pcw_mat3_t *out)
{
    pcw_mat3_t t;
    for (size_t i = 0; i < 3; i++) {
        for (size_t j = 0; j < 3; j++) {
            t.m[i][j] = a->m[j][i];
        }
    }
    *out = t;
}

void pcw_mat3_add(const pcw_mat3_t *a, const pcw_mat3_t *b, pcw_mat3_t *out)
{
    for (size_t i = 0; i < 3; i++) {
        for (size_t j = 0; j < 3; j++) {
            out->m[i][j] = a->m[i][j] + b->m[i][j];
        }
    }
}

void pcw_mat3_mul(const pcw_mat3_t *a, const pcw_mat3_t *b, pcw_mat3_t *out)
{
    pcw_mat3_t t;
    for (size_t i = 0; i < 3; i++) {
        for (size_t j = 0; j < 3; j++) {
            t.m[i][j] = a->m[i][0] * b->m[0][j] + a->m[i][1] * b->m[1][j] + a->m[i][2] * b->m[2][j];
        }
    }
    *out = t;
}

void pcw_mat3_mulv(const pcw_mat3_t *a, const pcw_vec3_t *x, pcw_vec3_t *out)
{
    pcw_vec3_t t;
    for (size_t i = 0; i < 3; i++) {
        t.v[i] = a->m[i][0] * x->v[0] + a->m[i][1] * x->v[1] + a->m[i][2] * x->v[2];
    }
    *out = t;
}

void pcw_mat3_tmulv(const pcw_mat3_t *a, const pcw_vec3_t *x, pcw_vec3_t *out)
{
    pcw_vec3_t t;
    for (size_t i = 0; i < 3; i++) {
        t.v[i] = a->m[0][i] * x->v[0] + a->m[1][i] * x->v[1] + a->m[2][i] * x->v[2];
    }
    *out = t;
}

static float max_abs_diag3(const pcw_mat3_t *a)
{
    float d = fabsf(a->m[0][0]);
    d = maxf(d, fabsf(a->m[1][1]));
    return maxf(d, fabsf(a->m[2][2]));
}

pcw_status_t pcw_mat3_chol(const pcw_mat3_t *a, float rtol, pcw_mat3_t *l)
{
    if (a == NULL || l == NULL) {
        return PCW_ERR_ARG;
    }
    if (!pcw_isfinite_n(&a->m[0][0], 9)) {
        memset(l, 0, sizeof(*l));
        return PCW_ERR_NONFINITE;
    }
    const float tol = rtol * max_abs_diag3(a);
    pcw_mat3_t t = {{{0.0f, 0.0f, 0.0f}, {0.0f, 0.0f, 0.0f}, {0.0f, 0.0f, 0.0f}}};
    for (size_t j = 0; j < 3; j++) {
        float d = a->m[j][j];
        for (size_t k = 0; k < j; k++) {
            d -= t.m[j][k] * t.m[j][k];
        }
        if (!(d > tol) || !(d > 0.0f)) {
            memset(l, 0, sizeof(*l));
            return PCW_ERR_SINGULAR;
        }
        const float ljj = sqrtf(d);
        t.m[j][j] = ljj;
        for (size_t i = j + 1; i < 3; i++) {
            float s = a->m[i][j];
            for (size_t k = 0; k < j; k++) {
                s -= t.m[i][k] * t.m[j][k];
            }
            t.m[i][j] = s / ljj;
        }
    }
    *l = t;
    return PCW_OK;
}

void pcw_mat3_chol_solve(const pcw_mat3_t *l, const pcw_vec3_t *b, pcw_vec3_t *x)
{
    float y[3];
    for (size_t i = 0; i < 3; i++) {
        float s = b->v[i];
        for (size_t k = 0; k < i; k++) {
            s -= l->m[i][k] * y[k];
        }
        y[i] = s / l->m[i][i];
    }
    for (size_t ii = 3; ii-- > 0;) {
        float s = y[ii];
        for (size_t k = ii + 1; k < 3; k++) {
            s -= l->m[k][ii] * x->v[k];
        }
        x->v[ii] = s / l->m[ii][ii];
    }
}

pcw_status_t pcw_mat3_inv_spd(const pcw_mat3_t *a, float rtol, pcw_mat3_t *out)
{
    if (a == NULL || out == NULL) {
        return PCW_ERR_ARG;
    }
    pcw_mat3_t l;
    pcw_status_t st = pcw_mat3_chol(a, rtol, &l);
    if (st != PCW_OK) {
        memset(out, 0, sizeof(*out));
        return st;
    }
    pcw_mat3_t t;
    for (size_t j = 0; j < 3; j++) {
        pcw_vec3_t e = {{0.0f, 0.0f, 0.0f}};
        pcw_vec3_t x;
        e.v[j] = 1.0f;
        pcw_mat3_chol_solve(&l, &e, &x);
        for (size_t i = 0; i < 3; i++) {
            t.m[i][j] = x.v[i];
        }
    }
    /* symmetrise: the exact inverse is symmetric, rounding is not */
    for (size_t i = 0; i < 3; i++) {
        for (size_t j = i + 1; j < 3; j++) {
            const float s = 0.5f * (t.m[i][j] + t.m[j][i]);
            t.m[i][j] = s;
            t.m[j][i] = s;
        }
    }
    *out = t;
    return PCW_OK;
}

float pcw_mat3_det(const pcw_mat3_t *a)
{
    return a->m[0][0] * (a->m[1][1] * a->m[2][2] - a->m[1][2] * a->m[2][1]) -
           a->m[0][1] * (a->m[1][0] * a->m[2][2] - a->m[1][2] * a->m[2][0]) +
           a->m[0][2] * (a->m[1][0] * a->m[2][1] - a->m[1][1] * a->m[2][0]);
}

pcw_status_t pcw_mat3_inv(const pcw_mat3_t *a, float rtol, pcw_mat3_t *out, float *det_out)
{
    if (a == NULL || out == NULL) {
        return PCW_ERR_ARG;
    }
    if (!pcw_isfinite_n(&a->m[0][0], 9)) {
        memset(out, 0, sizeof(*out));
        return PCW_ERR_NONFINITE;
    }
    const float det = pcw_mat3_det(a);
    if (det_out != NULL) {
        *det_out = det;
    }
    /* Hadamard: |det| <= product of the row norms; the ratio is scale-free */
    float hn = 1.0f;
    for (size_t i = 0; i < 3; i++) {
        hn *= sqrtf(a->m[i][0] * a->m[i][0] + a->m[i][1] * a->m[i][1] + a->m[i][2] * a->m[i][2]);
    }
    if (!(fabsf(det) > rtol * hn) || det == 0.0f) {
        memset(out, 0, sizeof(*out));
        return PCW_ERR_SINGULAR;
    }
    const float id = 1.0f / det;
    pcw_mat3_t t;
    t.m[0][0] = (a->m[1][1] * a->m[2][2] - a->m[1][2] * a->m[2][1]) * id;
    t.m[0][1] = (a->m[0][2] * a->m[2][1] - a->m[0][1] * a->m[2][2]) * id;
    t.m[0][2] = (a->m[0][1] * a->m[1][2] - a->m[0][2] * a->m[1][1]) * id;
    t.m[1][0] = (a->m[1][2] * a->m[2][0] - a->m[1][0] * a->m[2][2]) * id;
    t.m[1][1] = (a->m[0][0] * a->m[2][2] - a->m[0][2] * a->m[2][0]) * id;
    t.m[1][2] = (a->m[0][2] * a->m[1][0] - a->m[0][0] * a->m[1][2]) * id;
    t.m[2][0] = (a->m[1][0] * a->m[2][1] - a->m[1][1] * a->m[2][0]) * id;
    t.m[2][1] = (a->m[0][1] * a->m[2][0] - a->m[0][0] * a->m[2][1]) * id;
    t.m[2][2] = (a->m[0][0] * a->m[1][1] - a->m[0][1] * a->m[1][0]) * id;
    *out = t;
    return PCW_OK;
}

void pcw_mat8x3_mulv(const pcw_mat8x3_t *a, const pcw_vec3_t *x, pcw_vec8_t *out)
{
    for (size_t i = 0; i < 8; i++) {
        out->v[i] = a->m[i][0] * x->v[0] + a->m[i][1] * x->v[1] + a->m[i][2] * x->v[2];
    }
}

void pcw_mat8x3_tmulv(const pcw_mat8x3_t *a, const pcw_vec8_t *x, pcw_vec3_t *out)
{
    pcw_vec3_t t = {{0.0f, 0.0f, 0.0f}};
    for (size_t i = 0; i < 8; i++) {
        for (size_t j = 0; j < 3; j++) {
            t.v[j] += a->m[i][j] * x->v[i];
        }
    }
    *out = t;
}

void pcw_mat8x3_transpose(const pcw_mat8x3_t *a, pcw_mat3x8_t *out)
{
    for (size_t i = 0; i < 8; i++) {
        for (size_t j = 0; j < 3; j++) {
            out->m[j][i] = a->m[i][j];
        }
    }
}

void pcw_mat8x3_gram(const pcw_mat8x3_t *a, pcw_mat3_t *out)
{
    pcw_mat3_t t;
    for (size_t i = 0; i < 3; i++) {
        for (size_t j = i; j < 3; j++) {
            float s = 0.0f;
            for (size_t k = 0; k < 8; k++) {
                s += a->m[k][i] * a->m[k][j];
            }
            t.m[i][j] = s;
            t.m[j][i] = s;
        }
    }
    *out = t;
}

void pcw_mat8x3_mul3(const pcw_mat8x3_t *a, const pcw_mat3_t *m, pcw_mat8x3_t *out)
{
    pcw_mat8x3_t t;
    for (size_t i = 0; i < 8; i++) {
        for (size_t j = 0; j < 3; j++) {
            t.m[i][j] = a->m[i][0] * m->m[0][j] + a->m[i][1] * m->m[1][j] + a->m[i][2] * m->m[2][j];
        }
    }
    *out = t;
}

void pcw_mat3x8_mulv(const pcw_mat3x8_t *a, const pcw_vec8_t *x, pcw_vec3_t *out)
{
    pcw_vec3_t t;
    for (size_t i = 0; i < 3; i++) {
        float s = 0.0f;
        for (size_t k = 0; k < 8; k++) {
            s += a->m[i][k] * x->v[k];
        }
        t.v[i] = s;
    }
    *out = t;
}

void pcw_mat3x8_mul8x3(const pcw_mat3x8_t *a, const pcw_mat8x3_t *b, pcw_mat3_t *out)
{
    for (size_t i = 0; i < 3; i++) {
        for (size_t j = 0; j < 3; j++) {
            float s = 0.0f;
            for (size_t k = 0; k < 8; k++) {
                s += a->m[i][k] * b->m[k][j];
            }
            out->m[i][j] = s;
        }
    }
}

void pcw_mat8_identity(pcw_mat8_t *out)
{
    memset(out, 0, sizeof(*out));
    for (size_t i = 0; i < 8; i++) {
        out->m[i][i] = 1.0f;
    }
}

void pcw_mat8_mulv(const pcw_mat8_t *a, const pcw_vec8_t *x, pcw_vec8_t *out)
{
    pcw_vec8_t t;
    for (size_t i = 0; i < 8; i++) {
        float s = 0.0f;
        for (size_t k = 0; k < 8; k++) {
            s += a->m[i][k] * x->v[k];
        }
        t.v[i] = s;
    }
    *out = t;
}

void pcw_mat8_eye_minus_8x3_3x8(const pcw_mat8x3_t *a, const pcw_mat3x8_t *b, pcw_mat8_t *out)
{
    for (size_t i = 0; i < 8; i++) {
        for (size_t j = 0; j < 8; j++) {
            const float s = a->m[i][0] * b->m[0][j] + a->m[i][1] * b->m[1][j] + a->m[i][2] * b->m[2][j];
            out->m[i][j] = (i == j ? 1.0f : 0.0f) - s;
        }
    }
}

pcw_status_t pcw_mat8_chol_n(const pcw_mat8_t *a, size_t n, float rtol, pcw_mat8_t *l)
{
    if (a == NULL || l == NULL || a == l || n == 0 || n > 8) {
        return PCW_ERR_ARG;
    }
    float dmax = 0.0f;
    for (size_t i = 0; i < n; i++) {
        if (!pcw_isfinite_n(&a->m[i][0], i + 1)) {
            return PCW_ERR_NONFINITE;
        }
        dmax = maxf(dmax, fabsf(a->m[i][i]));
    }
    const float tol = rtol * dmax;
    /* in place into *l, lower triangle of the n x n block only (no full-struct memset/copy:
     * this runs in every redistribution pass) */
    for (size_t j = 0; j < n; j++) {
        float d = a->m[j][j];
        for (size_t k = 0; k < j; k++) {
            d -= l->m[j][k] * l->m[j][k];
        }
        if (!(d > tol) || !(d > 0.0f)) {
            return PCW_ERR_SINGULAR;
        }
        const float ljj = sqrtf(d);
        l->m[j][j] = ljj;
        for (size_t i = j + 1; i < n; i++) {
            float s_ = a->m[i][j];
            for (size_t k = 0; k < j; k++) {
                s_ -= l->m[i][k] * l->m[j][k];
            }
            l->m[i][j] = s_ / ljj;
        }
    }
    return PCW_OK;
}

void pcw_mat8_chol_solve_n(const pcw_mat8_t *l, size_t n, const float *b, float *x)
{
    float y[8];
    for (size_t i = 0; i < n; i++) {
        float s = b[i];
        for (size_t k = 0; k < i; k++) {
            s -= l->m[i][k] * y[k];
        }
        y[i] = s / l->m[i][i];
    }
    for (size_t ii = n; ii-- > 0;) {
        float s = y[ii];
        for (size_t k = ii + 1; k < n; k++) {
            s -= l->m[k][ii] * y[k];
        }
        y[ii] = s / l->m[ii][ii];
    }
    for (size_t i = 0; i < n; i++) {
        x[i] = y[i];
    }
}

void pcw_blk8_mulv(const pcw_blk8_t *a, const pcw_vec8_t *x, pcw_vec8_t *out)
{
    pcw_vec8_t t;
    for (size_t i = 0; i < 4; i++) {
        const float x0 = x->v[2 * i];
        const float x1 = x->v[2 * i + 1];
        t.v[2 * i] = a->b[i][0][0] * x0 + a->b[i][0][1] * x1;
        t.v[2 * i + 1] = a->b[i][1][0] * x0 + a->b[i][1][1] * x1;
    }
    *out = t;
}

void pcw_blk8_tmulv(const pcw_blk8_t *a, const pcw_vec8_t *x, pcw_vec8_t *out)
{
    pcw_vec8_t t;
    for (size_t i = 0; i < 4; i++) {
        const float x0 = x->v[2 * i];
        const float x1 = x->v[2 * i + 1];
        t.v[2 * i] = a->b[i][0][0] * x0 + a->b[i][1][0] * x1;
        t.v[2 * i + 1] = a->b[i][0][1] * x0 + a->b[i][1][1] * x1;
    }
    *out = t;
}

pcw_status_t pcw_blk8_inv(const pcw_blk8_t *a, float rtol, pcw_blk8_t *out)
{
    if (a == NULL || out == NULL) {
        return PCW_ERR_ARG;
    }
    if (!pcw_isfinite_n(&a->b[0][0][0], 16)) {
        memset(out, 0, sizeof(*out));
        return PCW_ERR_NONFINITE;
    }
    pcw_blk8_t t;
    for (size_t i = 0; i < 4; i++) {
        const float a00 = a->b[i][0][0], a01 = a->b[i][0][1];
        const float a10 = a->b[i][1][0], a11 = a->b[i][1][1];
        const float det = a00 * a11 - a01 * a10;
        const float hn = sqrtf(a00 * a00 + a01 * a01) * sqrtf(a10 * a10 + a11 * a11);
        if (!(fabsf(det) > rtol * hn) || det == 0.0f) {
            memset(out, 0, sizeof(*out));
            return PCW_ERR_SINGULAR;
        }
        const float id = 1.0f / det;
        t.b[i][0][0] = a11 * id;
        t.b[i][0][1] = -a01 * id;
        t.b[i][1][0] = -a10 * id;
        t.b[i][1][1] = a00 * id;
    }
    *out = t;
    return PCW_OK;
}

void pcw_blk8_mul8x3(const pcw_blk8_t *a, const pcw_mat8x3_t *m, pcw_mat8x3_t *out)
{
    pcw_mat8x3_t t;
    for (size_t i = 0; i < 4; i++) {
        for (size_t j = 0; j < 3; j++) {
            const float m0 = m->m[2 * i][j];
            const float m1 = m->m[2 * i + 1][j];
            t.m[2 * i][j] = a->b[i][0][0] * m0 + a->b[i][0][1] * m1;
            t.m[2 * i + 1][j] = a->b[i][1][0] * m0 + a->b[i][1][1] * m1;
        }
    }
    *out = t;
}

void pcw_mat3x8_mul_blk8(const pcw_mat3x8_t *m, const pcw_blk8_t *a, pcw_mat3x8_t *out)
{
    /* (m a)_{r, 2i+c} = sum_k m_{r, 2i+k} a_i[k][c] */
    pcw_mat3x8_t t;
    for (size_t r = 0; r < 3; r++) {
        for (size_t i = 0; i < 4; i++) {
            const float m0 = m->m[r][2 * i];
            const float m1 = m->m[r][2 * i + 1];
            t.m[r][2 * i] = m0 * a->b[i][0][0] + m1 * a->b[i][1][0];
            t.m[r][2 * i + 1] = m0 * a->b[i][0][1] + m1 * a->b[i][1][1];
        }
    }
    *out = t;
}

void pcw_blk8_to_mat8(const pcw_blk8_t *a, pcw_mat8_t *out)
{
    memset(out, 0, sizeof(*out));
    for (size_t i = 0; i < 4; i++) {
        for (size_t r = 0; r < 2; r++) {
            for (size_t c = 0; c < 2; c++) {
                out->m[2 * i + r][2 * i + c] = a->b[i][r][c];
            }
        }
    }
}
