/*
 * pcw_mat.h - the few linear-algebra operations the control math needs, CMSIS-DSP style.
 *
 * Conventions:
 *  - caller-owned fixed-size structs; inputs are const and never modified; outputs may NOT alias
 *    inputs unless a function says so;
 *  - no allocation, no VLAs; "n" variants work on the leading n x n block of an 8x8 struct;
 *  - singularity is detected against a documented relative tolerance, never against exact 0:
 *    a Cholesky pivot d_k is rejected when d_k <= tol * max_j |A_jj| (tol defaults to
 *    PCW_MAT_CHOL_RTOL), a 3x3 general inverse when |det| <= tol * (product of row norms).
 *    On PCW_ERR_SINGULAR the outputs are zeroed (except pcw_mat8_chol_n, see there).
 */
#ifndef PCW_MAT_H
#define PCW_MAT_H

#include "pcw/pcw_types.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Relative pivot tolerance of the Cholesky factorisations (float32: ~100 ulp of the diagonal). */
#define PCW_MAT_CHOL_RTOL 1.0e-5f
/* Relative determinant tolerance of pcw_mat3_inv (Hadamard-normalised determinant). */
#define PCW_MAT_INV_RTOL 1.0e-6f

/* true when every element is finite (false for NULL). x * 0 is +-0 for every finite x and NaN
 * for an infinity or a NaN, and a NaN stays NaN in the sum: one multiply-add per element and one
 * compare at the end, instead of isfinite(), which newlib turns into a __fpclassifyf call per
 * element. Exact (no overflow: the terms are all zero or NaN). Inline, so that a check of a
 * fixed-size array unrolls: about 3 instructions per element on the Cortex-M4. */
static inline bool pcw_isfinite_n(const float *x, size_t n)
{
    if (x == NULL) {
        return false;
    }
    float acc = 0.0f;
    for (size_t i = 0; i < n; i++) {
        acc += x[i] * 0.0f;
    }
    return acc == 0.0f;
}

void pcw_mat3_identity(pcw_mat3_t *out);
void pcw_mat3_transpose(const pcw_mat3_t *a, pcw_mat3_t *out);
void pcw_mat3_add(const pcw_mat3_t *a, const pcw_mat3_t *b, pcw_mat3_t *out);
void pcw_mat3_mul(const pcw_mat3_t *a, const pcw_mat3_t *b, pcw_mat3_t *out);
void pcw_mat3_mulv(const pcw_mat3_t *a, const pcw_vec3_t *x, pcw_vec3_t *out);
/* out = a^T x */
void pcw_mat3_tmulv(const pcw_mat3_t *a, const pcw_vec3_t *x, pcw_vec3_t *out);

/* Cholesky a = L L^T of a symmetric positive definite 3x3 (only the lower triangle is read). */
pcw_status_t pcw_mat3_chol(const pcw_mat3_t *a, float rtol, pcw_mat3_t *l);
/* Solve L L^T x = b with L from pcw_mat3_chol. */
void pcw_mat3_chol_solve(const pcw_mat3_t *l, const pcw_vec3_t *b, pcw_vec3_t *x);
/* Inverse of an SPD 3x3 through Cholesky. */
pcw_status_t pcw_mat3_inv_spd(const pcw_mat3_t *a, float rtol, pcw_mat3_t *out);
/* Inverse of a general 3x3 (adjugate / det), guarded by rtol on the normalised determinant.
 * *det_out (may be NULL) receives det(a) even when singular. */
pcw_status_t pcw_mat3_inv(const pcw_mat3_t *a, float rtol, pcw_mat3_t *out, float *det_out);
float pcw_mat3_det(const pcw_mat3_t *a);

/* out = a x  (8x3 times 3-vector) */
void pcw_mat8x3_mulv(const pcw_mat8x3_t *a, const pcw_vec3_t *x, pcw_vec8_t *out);
/* out = a^T x (3-vector) */
void pcw_mat8x3_tmulv(const pcw_mat8x3_t *a, const pcw_vec8_t *x, pcw_vec3_t *out);
void pcw_mat8x3_transpose(const pcw_mat8x3_t *a, pcw_mat3x8_t *out);
/* out = a^T a (3x3, symmetric) */
void pcw_mat8x3_gram(const pcw_mat8x3_t *a, pcw_mat3_t *out);
/* out = a m (8x3 times 3x3) */
void pcw_mat8x3_mul3(const pcw_mat8x3_t *a, const pcw_mat3_t *m, pcw_mat8x3_t *out);

/* out = a x (3x8 times 8-vector) */
void pcw_mat3x8_mulv(const pcw_mat3x8_t *a, const pcw_vec8_t *x, pcw_vec3_t *out);
/* out = a b (3x8 times 8x3) */
void pcw_mat3x8_mul8x3(const pcw_mat3x8_t *a, const pcw_mat8x3_t *b, pcw_mat3_t *out);

void pcw_mat8_identity(pcw_mat8_t *out);
void pcw_mat8_mulv(const pcw_mat8_t *a, const pcw_vec8_t *x, pcw_vec8_t *out);
/* out = E_8 - a b  (8x3 times 3x8): the projector form used by every distribution scheme */
void pcw_mat8_eye_minus_8x3_3x8(const pcw_mat8x3_t *a, const pcw_mat3x8_t *b, pcw_mat8_t *out);

/* Cholesky of the leading n x n block (1 <= n <= 8) of an SPD matrix (lower triangle read).
 * Only the lower triangle of the leading n x n block of *l is written and meaningful (l must
 * not alias a); on error *l is unspecified. */
pcw_status_t pcw_mat8_chol_n(const pcw_mat8_t *a, size_t n, float rtol, pcw_mat8_t *l);
/* Solve L L^T x = b for the leading n entries (b and x may alias). */
void pcw_mat8_chol_solve_n(const pcw_mat8_t *l, size_t n, const float *b, float *x);

/* Block-diagonal operations. */
void pcw_blk8_mulv(const pcw_blk8_t *a, const pcw_vec8_t *x, pcw_vec8_t *out);
/* out = a^T x */
void pcw_blk8_tmulv(const pcw_blk8_t *a, const pcw_vec8_t *x, pcw_vec8_t *out);
/* Inverse, block by block; rtol as pcw_mat3_inv on each 2x2 block. */
pcw_status_t pcw_blk8_inv(const pcw_blk8_t *a, float rtol, pcw_blk8_t *out);
/* out = a m (block diagonal times 8x3) */
void pcw_blk8_mul8x3(const pcw_blk8_t *a, const pcw_mat8x3_t *m, pcw_mat8x3_t *out);
/* out = m a (3x8 times block diagonal 8x8) */
void pcw_mat3x8_mul_blk8(const pcw_mat3x8_t *m, const pcw_blk8_t *a, pcw_mat3x8_t *out);
/* Dense copy. */
void pcw_blk8_to_mat8(const pcw_blk8_t *a, pcw_mat8_t *out);

#ifdef __cplusplus
}
#endif

#endif /* PCW_MAT_H */
