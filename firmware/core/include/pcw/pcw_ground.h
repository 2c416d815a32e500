/*
 * pcw_ground.h - wheel-ground interaction (MATH.md §4).
 *
 *   Q = (m_wheel + m_fork + m_base) g + payload g / 4
 *   F_R = f_o Q (at the contact, against rho_dot),  M_R = f_o Q r (the same effect at the axle)
 *   M_T = mu_o Q p (about the vertical, against sigma_dot), p from the patch (9.226 mm default)
 *   F_res = - sum_i [ M_R sgn(rho_dot_i) J_I,rho_i^T + M_T sgn(sigma_dot_i) (e3 - J_I,phi_i^T) ]
 *   F_comp = -F_res (what the actuators add to overcome the resistances)
 * sgn is the smooth sign tanh(v / eps) with eps_roll (on rho_dot) and eps_twist (on sigma_dot)
 * from the parameters; pass eps = 0 to the _sgn variants for the exact (discontinuous) sign.
 * The paper's Eq. 11 form (pure turning moment, no lateral force) is kept only for comparison.
 */
#ifndef PCW_GROUND_H
#define PCW_GROUND_H

#include "pcw/pcw_kin.h"
#include "pcw/pcw_params.h"
#include "pcw/pcw_types.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
    float q;      /* vertical load per wheel, N */
    float p;      /* patch averaging radius, m */
    float f_r;    /* rolling friction force, N */
    float m_r;    /* rolling resistance moment, N m */
    float m_t;    /* turning resistance moment, N m */
} pcw_ground_coeffs_t;

/* Vertical wheel loads Q_i, N (MATH.md §4a, load transfer). Rigid chassis on four contacts with
 * equal vertical compliance, so the loads are affine in the contact position (the minimum-norm
 * loads: for the square layout, equal sharing between the diagonals), centre of mass at the
 * robot centre at the height z_c of pcw_params_mass_height() / pcw_params_total_mass():
 *   sum_i Q_i = m g,  sum_i Q_i p_C,i = -m z_c acc   (moments about the ground),
 * p_C,i the contact points of k, acc the horizontal acceleration of the centre of mass in B
 * (m/s^2), limited in magnitude to mu g (beyond it the wheels slide: the robot cannot have that
 * acceleration). acc NULL or p->load_transfer == 0: acc = 0 (the static loads at these contacts).
 * A load below 1 % of m g / 4 (a wheel about to lift) is held there. */
pcw_status_t pcw_ground_wheel_loads(const pcw_params_t *p, const pcw_kin_t *k, const float acc[2],
                                    float q[4]);

/* Magnitudes of the resistances for the parameter set. */
pcw_status_t pcw_ground_coeffs(const pcw_params_t *p, pcw_ground_coeffs_t *out);

/* Patch radius p = [2D + (a^2/b) ln((b + D)/a) + (b^2/a) ln((a + D)/b)] / 12, D = sqrt(a^2+b^2). */
pcw_status_t pcw_ground_patch_radius(float a, float b, float *p);

/* tanh(v / eps) for eps > 0 (a tanh kernel within 1.0e-7 of the exact value), the exact sign
 * (0 at 0) for eps == 0. */
float pcw_ground_smooth_sign(float v, float eps);

/* 1 / eps for eps > 0, 0 for eps == 0 (the exact sign), as pcw_ground_compensation_c takes it. */
float pcw_ground_inv_eps(float eps);

/* Per-joint resistance torques opposing the motion, qa order: tau_res[2i] = -M_R sgn(rho_dot_i),
 * tau_res[2i+1] = -M_T sgn(sigma_dot_i) (the turning resistance acts on the passive twist). */
pcw_status_t pcw_ground_joint_resistance(const pcw_params_t *p, const float qa_dot[8],
                                         const float sigma_dot[4], float eps_roll, float eps_twist,
                                         float tau_res[8]);

/* F_res by virtual work (MATH.md §4) at the joint rates, with the given smooth-sign epsilons. */
pcw_status_t pcw_ground_fres_eps(const pcw_params_t *p, const pcw_kin_t *k, const float qa_dot[8],
                                 const float sigma_dot[4], float eps_roll, float eps_twist,
                                 pcw_vec3_t *f_res);

/* F_res with the parameters' eps_roll / eps_twist (what the controller uses). */
pcw_status_t pcw_ground_fres(const pcw_params_t *p, const pcw_kin_t *k, const float qa_dot[8],
                             const float sigma_dot[4], pcw_vec3_t *f_res);

/* The paper's Eq. 11 form, for comparison only: the rolling part of F_res plus a pure moment
 * -sum M_T sgn(sigma_dot_i) about z (loses the M_T / b lateral force per swivelling wheel). */
pcw_status_t pcw_ground_fres_eq11(const pcw_params_t *p, const pcw_kin_t *k, const float qa_dot[8],
                                  const float sigma_dot[4], float eps_roll, float eps_twist,
                                  pcw_vec3_t *f_res);

/* F_comp = -F_res (parameters' epsilons). */
pcw_status_t pcw_ground_compensation(const pcw_params_t *p, const pcw_kin_t *k,
                                     const float qa_dot[8], const float sigma_dot[4],
                                     pcw_vec3_t *f_comp);

/* F_comp = -F_res with the coefficients c of the parameter set (pcw_ground_coeffs, computed once
 * per set) and the smooth signs' 1 / eps (pcw_ground_inv_eps), without the input checks: the
 * rates must be finite (the control step checks its inputs once). q: the wheel loads (N,
 * pcw_ground_wheel_loads), each wheel's M_R and M_T scaled by q[i] / c->q (both resistances are
 * proportional to the load); NULL: the static load c->q for every wheel. */
void pcw_ground_compensation_c(const pcw_ground_coeffs_t *c, float inv_eps_roll,
                               float inv_eps_twist, const pcw_kin_t *k, const float qa_dot[8],
                               const float sigma_dot[4], const float q[4], pcw_vec3_t *f_comp);

#ifdef __cplusplus
}
#endif

#endif /* PCW_GROUND_H */
