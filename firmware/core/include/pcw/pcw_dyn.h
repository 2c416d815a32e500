/*
 * pcw_dyn.h - dynamics: chain inertia M_i, Lambda_i, and the augmented model Lambda*, mu*
 * derived body by body (MATH.md §3).
 *
 * Bodies (13): per wheel i a base link (rod of length h from the steering axis to the centre,
 * fixed in B), a fork (rod of length b, yaw rate w - phi_dot_i) and a wheel (disc: yaw inertia
 * m r^2/4, spin inertia m r^2/2 about its axle with spin rate rho_dot_i); plus the payload
 * (mass, yaw inertia at the centre). For body k, in base-frame components:
 *   v_k = J_k(phi) xdot (2x3),  w_k = J_wk(phi) xdot (1x3),  spin_k = J_sk(phi) xdot (wheels),
 *   a_k = J_k xddot + (dJ_k/dphi_i phi_dot_i) xdot + w x v_k   (rotating-frame term),
 *   phi_dot_i = J_I,phi_i xdot.
 *   Lambda* = sum J_k^T m_k J_k + J_wk^T I_k J_wk + J_sk^T I_sk J_sk
 *   mu*     = sum J_k^T m_k (a_k - J_k xddot) + J_wk^T I_k dJ_wk xdot + J_sk^T I_sk dJ_sk xdot
 * so that Lambda* xddot + mu* (+ F_res) = J_I^T Gamma (Eq. 15) with xddot = d/dt of the
 * base-frame components of the twist.
 */
#ifndef PCW_DYN_H
#define PCW_DYN_H

#include "pcw/pcw_kin.h"
#include "pcw/pcw_params.h"
#include "pcw/pcw_types.h"

#ifdef __cplusplus
extern "C" {
#endif

#define PCW_DYN_NUM_BODIES 13

typedef enum {
    PCW_DYN_BODY_BASE_LINK = 0,
    PCW_DYN_BODY_FORK = 1,
    PCW_DYN_BODY_WHEEL = 2,
    PCW_DYN_BODY_PAYLOAD = 3
} pcw_dyn_body_kind_t;

/* One rigid body's geometry and velocity Jacobians at a configuration (base frame). */
typedef struct {
    pcw_dyn_body_kind_t kind;
    int wheel;         /* 0..3, -1 for the payload */
    float mass;        /* kg */
    float izz;         /* yaw inertia about its centre of mass, kg m^2 */
    float ispin;       /* spin inertia about the wheel axle (wheels only), kg m^2 */
    float pos[2];      /* centre of mass in B, m */
    float jv[2][3];    /* v_k = jv xdot */
    float jw[3];       /* w_k = jw . xdot */
    float js[3];       /* spin rate = js . xdot (wheels; zero otherwise) */
    float djv[2][3];   /* d jv / d phi_i (own wheel), zero for fixed bodies */
    float djw[3];
    float djs[3];
} pcw_dyn_body_t;

/* Chain inertia M_i(phi) in joint coordinates [sigma, rho, phi] (MATH.md §3). */
pcw_status_t pcw_dyn_chain_mass(const pcw_params_t *p, float phi, pcw_mat3_t *m);

/* Lambda_i = J_i^-T M_i J_i^-1 of wheel i at phi. */
pcw_status_t pcw_dyn_lambda_i(const pcw_params_t *p, size_t wheel, float phi, pcw_mat3_t *lambda);

/* sum_i Lambda_i + Lambda_payload (the chain route; equals the body route to float tolerance). */
pcw_status_t pcw_dyn_lambda_chain_sum(const pcw_params_t *p, const float phi[4], pcw_mat3_t *lambda);

/* The 13 bodies at the configuration of k (body 3i: base link i, 3i+1: fork i, 3i+2: wheel i,
 * 12: payload). */
pcw_status_t pcw_dyn_bodies(const pcw_params_t *p, const pcw_kin_t *k,
                            pcw_dyn_body_t bodies[PCW_DYN_NUM_BODIES]);

/* Lambda* and mu* at the configuration of k and base twist xdot, body by body.
 * Either output may be NULL. */
pcw_status_t pcw_dyn_model(const pcw_params_t *p, const pcw_kin_t *k, const pcw_vec3_t *xdot,
                           pcw_mat3_t *lambda, pcw_vec3_t *mu);

/* M_a: block diagonal of the actuated (rho, phi) 2x2 blocks of the four M_i (for Eq. 28). */
pcw_status_t pcw_dyn_actuated_mass(const pcw_params_t *p, const float phi[4], pcw_blk8_t *ma);

#ifdef __cplusplus
}
#endif

#endif /* PCW_DYN_H */
