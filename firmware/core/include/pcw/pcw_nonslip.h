/*
 * pcw_nonslip.h - non-slip conditions (MATH.md §5).
 *
 * Eq. 12 (necessary, per joint):  |Gamma_rho,i| < mu Q r,   |Gamma_phi,i| < mu Q b.
 * Friction circle (per wheel, stronger): the contact force implied by the torques,
 *   F_long = Gamma_rho,i / r, F_lat = Gamma_phi,i / b, must satisfy |F| <= mu Q.
 * Eq. 14 (planning heuristic): xddot < [J_i^T Lambda_i]_a^+ ([mu Q r, mu Q b] + M_res,i) per wheel,
 *   [.]_a the actuated (rho, phi) rows, ^+ the right pseudo-inverse X^T (X X^T)^-1.
 * The robot as a whole: |translational acceleration| <= mu g.
 */
#ifndef PCW_NONSLIP_H
#define PCW_NONSLIP_H

#include "pcw/pcw_dist.h"
#include "pcw/pcw_params.h"
#include "pcw/pcw_types.h"

#ifdef __cplusplus
extern "C" {
#endif

/* The allocation's limit set with the wheel loads q[4] (pcw_ground_wheel_loads(); NULL: the static
 * Q of every wheel): t_lim_j = min(actuator, mu Q_i r) for rho, min(actuator, mu Q_i b) for phi,
 * with the reason that governs; the friction circle mu Q_i when p->friction_circle. */
pcw_status_t pcw_nonslip_limits(const pcw_params_t *p, const float q[4], pcw_dist_limits_t *lim);

/* Friction-circle use per wheel with loads q (NULL: static): |(Gamma_rho/r, Gamma_phi/b)| / (mu Q_i). */
pcw_status_t pcw_nonslip_circle_util(const pcw_params_t *p, const float q[4], const float gamma[8],
                                     float util[4]);

/* Eq. 12 bounds per joint, qa order: mu Q r (rho) and mu Q b (phi). */
pcw_status_t pcw_nonslip_eq12_limits(const pcw_params_t *p, float lim[8]);

/* Eq. 12 check scaled by margin (0 < margin <= 1): bit j of *violations set when
 * |gamma_j| > margin * limit_j. */
pcw_status_t pcw_nonslip_eq12_check(const pcw_params_t *p, const float gamma[8], float margin,
                                    uint8_t *violations);

/* Friction circle: util[i] = |F_contact,i| / (mu Q) (1 = at the limit; may be NULL) and bit i of
 * *violations set when util[i] > margin. */
pcw_status_t pcw_nonslip_circle_check(const pcw_params_t *p, const float gamma[8], float margin,
                                      float util[4], uint8_t *violations);

/* Eq. 14 bound of wheel i at phi with resistance torques mres = [M_R, M_T] (magnitudes added to
 * the limits as Eq. 14 prints it): xdd_bound = [J_i^T Lambda_i]_a^+ (lim + mres). Heuristic. */
pcw_status_t pcw_nonslip_eq14_bound(const pcw_params_t *p, size_t wheel, float phi,
                                    const float mres[2], pcw_vec3_t *xdd_bound);

/* Robot-level bound: |[ax, ay]| <= margin * mu g. *ok receives the verdict. */
pcw_status_t pcw_nonslip_accel_check(const pcw_params_t *p, const float acc_xy[2], float margin,
                                     bool *ok);

#ifdef __cplusplus
}
#endif

#endif /* PCW_NONSLIP_H */
