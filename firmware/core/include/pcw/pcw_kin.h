/*
 * pcw_kin.h - kinematics of the four powered casters (MATH.md §1-2).
 *
 * Per wheel i: psi_i = beta_i - phi_i, u_i = [cos psi_i, sin psi_i], n_i = [-sin psi_i, cos psi_i],
 * steering axis p_S,i = h [cos beta_i, sin beta_i], contact point p_C,i = p_S,i + b u_i (base
 * frame B). Twist xdot = [vx, vy, w] in B; pose [X, Y, theta] in the world (odometry) frame.
 *   A_i = [[1, 0, -p_Cy], [0, 1, p_Cx]],   B_i = [[r C_psi, -b S_psi], [r S_psi, b C_psi]]
 *   J_I = B^-1 A (8x3, exact inverse kinematics),  J_F = (A^T A)^-1 A^T B (3x8, least squares)
 *   e = B qa_dot - A J_F qa_dot  (slip / inconsistency residual, m/s, two per wheel)
 *   sigma_dot_i = w - phi_dot_i
 */
#ifndef PCW_KIN_H
#define PCW_KIN_H

#include "pcw/pcw_params.h"
#include "pcw/pcw_types.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Everything kinematic at one steering configuration. Filled by pcw_kin_update(). */
typedef struct {
    float phi[4];
    float psi[4];
    float u[4][2];  /* rolling direction per wheel, B */
    float n[4][2];  /* lateral direction per wheel, B */
    float ps[4][2]; /* steering axis position, B */
    float pc[4][2]; /* contact point position, B */
    pcw_mat8x3_t A;
    pcw_blk8_t B;
    pcw_mat8x3_t J_I;
    pcw_mat3x8_t J_F;
} pcw_kin_t;

/* Chain Jacobian J_i (columns [sigma, rho, phi], MATH.md §2) of wheel i (0..3) at phi. */
pcw_status_t pcw_kin_wheel_jacobian(const pcw_params_t *p, size_t wheel, float phi, pcw_mat3_t *j);

/* Contact point p_C,i in B of wheel i at steering angle phi (for geometry checks). */
pcw_status_t pcw_kin_contact_point(const pcw_params_t *p, size_t wheel, float phi, float pc[2]);

/* A, B, J_I, J_F at phi[4]. PCW_ERR_NONFINITE on a NaN/inf angle (*k untouched);
 * PCW_ERR_SINGULAR if A^T A is singular, impossible with validated parameters (*k zeroed).
 * Computes the constants of p first (pcw_kin_geom_init); the control step keeps them. */
pcw_status_t pcw_kin_update(pcw_kin_t *k, const pcw_params_t *p, const float phi[4]);

/* The constants of a (validated) parameter set the kinematics needs: computed once per set. */
typedef struct {
    float r, b;     /* wheel radius, caster offset */
    float ir, ib;   /* 1 / r, 1 / b */
    float beta[4];  /* steering-axis angles */
    float sb[4];    /* sin beta_i */
    float cb[4];    /* cos beta_i */
    float ps[4][2]; /* steering axes p_S,i = h [cos beta_i, sin beta_i], B */
} pcw_kin_geom_t;

void pcw_kin_geom_init(pcw_kin_geom_t *g, const pcw_params_t *p);

/* pcw_kin_update with the constants of g and without the input check: phi must be finite (the
 * control step checks its inputs once, at its boundary). PCW_ERR_SINGULAR as pcw_kin_update. */
pcw_status_t pcw_kin_update_geom(pcw_kin_t *k, const pcw_kin_geom_t *g, const float phi[4]);

/* qa_dot = J_I xdot and sigma_dot_i = w - phi_dot_i (either output may be NULL). */
pcw_status_t pcw_kin_joint_rates(const pcw_kin_t *k, const pcw_vec3_t *xdot, float qa_dot[8],
                                 float sigma_dot[4]);

/* Least-squares twist xdot = J_F qa_dot. */
pcw_status_t pcw_kin_twist(const pcw_kin_t *k, const float qa_dot[8], pcw_vec3_t *xdot);

/* Residual e = B qa_dot - A J_F qa_dot (8, m/s) and per-wheel magnitude |(e_2i, e_2i+1)|
 * (either output may be NULL). */
pcw_status_t pcw_kin_slip_residual(const pcw_kin_t *k, const float qa_dot[8], float e[8],
                                   float slip[4]);

/* Integrates the world pose over dt with a constant base-frame twist (exact SE(2) arc).
 * theta is wrapped to (-pi, pi]. dt must be finite and >= 0. */
pcw_status_t pcw_kin_odom_step(pcw_vec3_t *pose, const pcw_vec3_t *xdot, float dt);

/* The unchecked cores of the control step (inputs finite, checked once at its boundary):
 * xdot = J_F qa_dot and, when e / slip are not NULL, the residual and its per-wheel magnitude;
 * the odometry step of pcw_kin_odom_step (dt >= 0). */
void pcw_kin_twist_slip(const pcw_kin_t *k, const float qa_dot[8], pcw_vec3_t *xdot, float e[8],
                        float slip[4]);
void pcw_kin_odom_advance(pcw_vec3_t *pose, const pcw_vec3_t *xdot, float dt);

/* Wraps an angle to (-pi, pi]. */
float pcw_kin_wrap_angle(float a);

/* *s = sin x, *c = cos x with one argument reduction for both (the control step's angles):
 * x = k pi/2 + r, |r| <~ pi/4, pi/2 in three parts (Cody-Waite), then minimax polynomials of
 * degree 7 (sin) and 8 (cos) on r. For |x| > 64 or a non-finite x it is sinf(x), cosf(x).
 * Within 1.2e-7 (1 ulp of 1.0) of the exact values (7.7e-8 measured over [-70, 70] in test_kin;
 * coefficients from scripts/fit_core_kernels.py). About 58 instructions for both on the
 * Cortex-M4 (newlib's sinf + cosf: about 135). */
void pcw_kin_sincos(float x, float *s, float *c);
/* The same for |x| <= 64 only (unchecked: the control step's own angles, whose range it knows). */
void pcw_kin_sincos_reduced(float x, float *s, float *c);

#ifdef __cplusplus
}
#endif

#endif /* PCW_KIN_H */
