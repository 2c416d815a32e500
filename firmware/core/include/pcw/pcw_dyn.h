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

/* Lambda* and mu* at the configuration of k and base twist xdot: the body-by-body sum in closed
 * form per wheel (below; tests compare it with the sum over pcw_dyn_bodies()). Either output may
 * be NULL. Computes the constants of p first (pcw_dyn_consts_init). */
pcw_status_t pcw_dyn_model(const pcw_params_t *p, const pcw_kin_t *k, const pcw_vec3_t *xdot,
                           pcw_mat3_t *lambda, pcw_vec3_t *mu);

/*
 * The closed form (MATH.md §3, "closed form per wheel"). Per wheel, with u_i the rolling
 * direction, n_i = z x u_i, p_S,i the steering axis and
 *   e_i = [u_i, p_S,i x u_i],  c_i = [n_i, p_S,i . u_i]   (so J_I,rho_i = e_i / r,
 *   J_I,phi_i = (c_i + b e3) / b, and the fork's yaw rate is w - phi_dot_i = -c_i . xdot / b),
 * every point of fork and wheel on the line p_S + d u moves with J = E'(p_S) - (d / b) n c^T, and
 * the yaw rotor with -c^T / b, so their sum depends on the masses only through the moments
 * M0 = sum m, M1 = sum m d, K = sum m d^2 + I_yaw (fork rod and wheel disc about the vertical):
 *   Lambda* = Lambda_0 + sum_i [ kappa c_i c_i^T + (I_spin / r^2) e_i e_i^T ],
 *             kappa = K / b^2 - 2 M1 / b,
 *   mu*     = mu_0(xdot) + sum_i [ s_i (I_spin b phi_dot_i / r^2 - M1 s_i) e_i
 *                                + (e_i . xdot / b) ((K / b - M1) phi_dot_i - M1 w) c_i ],
 *             s_i = w - phi_dot_i,
 * with Lambda_0, mu_0 those of the bodies fixed in B (base links, payload, and M0 at each p_S):
 * total mass m0, first moment S0 = sum m p, yaw inertia I0 = sum (m |p|^2 + I_zz) about the centre,
 *   Lambda_0 = [[m0, 0, -S0y], [0, m0, S0x], [-S0y, S0x, I0]],
 *   mu_0 = [-w (m0 vy + w S0x), w (m0 vx - w S0y), w (vx S0x + vy S0y)].
 */
typedef struct {
    float ib;        /* 1 / b */
    float m1;        /* M1 = m_fork b / 2 + m_wheel b, kg m */
    float kappa;     /* K / b^2 - 2 M1 / b, kg */
    float k_b_m1;    /* K / b - M1, kg m */
    float ispin_r2;  /* I_spin / r^2, kg */
    float ispin_br2; /* I_spin b / r^2, kg m */
    float m0;        /* bodies fixed in B: mass, kg */
    float s0[2];     /* first moment, kg m */
    float i0;        /* yaw inertia about the centre, kg m^2 */
} pcw_dyn_consts_t;

/* The constants of a (validated) parameter set with steering axes ps (pcw_kin_geom_t, or the
 * ps of a pcw_kin_t): computed once per set. */
void pcw_dyn_consts_init(pcw_dyn_consts_t *c, const pcw_params_t *p, const float ps[4][2]);

/* pcw_dyn_model with the constants of c (whose ps must be those of k) and without the input
 * check: xdot must be finite (the control step checks its inputs once). Both outputs required. */
void pcw_dyn_model_c(const pcw_dyn_consts_t *c, const pcw_kin_t *k, const pcw_vec3_t *xdot,
                     pcw_mat3_t *lambda, pcw_vec3_t *mu);

/* M_a: block diagonal of the actuated (rho, phi) 2x2 blocks of the four M_i (for Eq. 28). */
pcw_status_t pcw_dyn_actuated_mass(const pcw_params_t *p, const float phi[4], pcw_blk8_t *ma);

#ifdef __cplusplus
}
#endif

#endif /* PCW_DYN_H */
