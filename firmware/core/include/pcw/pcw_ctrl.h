/*
 * pcw_ctrl.h - one control step (Fig. 4 of the paper, MATH.md §7).
 *
 * Per step, from the measured joint state:
 *  1. kinematics at phi; estimated base twist xhat = J_F qa_dot; slip residual and mask;
 *  2. odometry: world pose integrated with xhat over dt (exact arc);
 *  3. world-frame errors e_p = x_d - pose (theta wrapped), e_v = xd_d - R(theta) xhat;
 *     integral I += e_p dt, each axis clamped to +-int_limit (conditional integration: the
 *     integral is frozen on a step whose previous output was scaled, anti-windup);
 *  4. world command a_w = xdd_d + Kv e_v + Kp e_p + Ki I; converted to base-frame components
 *     including the rotating-frame term: xdd_b = R^T a_w,xy + [w vy, -w vx], wdot = a_w,theta;
 *  5. wheel loads Q_i from the commanded acceleration of the centre, R^T a_w,xy, at most mu g
 *     (load transfer, pcw_ground_wheel_loads(); static with load_transfer = 0);
 *  6. F* = Lambda*(phi) xdd_b + mu*(phi, xhat) + F_comp (if compensation on), in B;
 *     F_comp = -F_res with measured rho_dot_i and sigma_dot_i = what - phi_dot_i, smooth signs,
 *     each wheel's resistances with its load Q_i (the plant's follow its loads: with the static
 *     load instead the compensation is off by up to 30 % per wheel, and that mismatch drives a
 *     yaw limit cycle, docs/RESULTS.md);
 *  7. distribution with the scheme, with or without limits: T_j = min(actuator, Eq. 12 with Q_i),
 *     the friction circle mu Q_i if friction_circle; redistribution exact (default, warm-started
 *     from the last step's active set) or paper (pcw_dist.h).
 *     If MIFDC_EQ28 finds J_F M_a J_I singular (paper redistribution only), that step falls back
 *     to the consistent MIFDC projector and reports PCW_CTRL_FLAG_EQ28_SINGULAR (the step still
 *     returns PCW_OK).
 * The integral is reset by pcw_ctrl_init, pcw_ctrl_reset_integral, pcw_ctrl_set_pose and
 * pcw_ctrl_reset_odometry (a pose jump would otherwise dump a stale integral into the command).
 * On any non-OK status out->gamma is all zero and the other fields of *out are unspecified;
 * on PCW_OK every field is written.
 */
#ifndef PCW_CTRL_H
#define PCW_CTRL_H

#include "pcw/pcw_dist.h"
#include "pcw/pcw_dyn.h"
#include "pcw/pcw_ground.h"
#include "pcw/pcw_kin.h"
#include "pcw/pcw_params.h"
#include "pcw/pcw_types.h"

#ifdef __cplusplus
extern "C" {
#endif

#define PCW_CTRL_FLAG_SCALED PCW_DIST_FLAG_SCALED
#define PCW_CTRL_FLAG_INFEASIBLE PCW_DIST_FLAG_INFEASIBLE
#define PCW_CTRL_FLAG_EQ28_SINGULAR PCW_DIST_FLAG_EQ28_SINGULAR
#define PCW_CTRL_FLAG_SLIP 0x08u /* at least one wheel's slip residual above the threshold */
#define PCW_CTRL_FLAG_ITER_CAP PCW_DIST_FLAG_ITER_CAP
#define PCW_CTRL_FLAG_EXCEEDED PCW_DIST_FLAG_EXCEEDED
#define PCW_CTRL_FLAG_WARM PCW_DIST_FLAG_WARM

/* Longest accepted control period (s). */
#define PCW_CTRL_DT_MAX 0.1f

typedef struct {
    pcw_dist_scheme_t scheme;
    bool compensation;  /* add F_comp = -F_res (MTN-1 / MIF-1); off: MTN-2 / MIF-2 */
    bool torque_limits; /* allocate within the limits (the redistribution of p->redistribution) */
} pcw_ctrl_mode_t;

typedef struct {
    float q[8];  /* qa = [rho_1, phi_1, ..., rho_4, phi_4], rad */
    float qd[8]; /* rates, rad/s */
} pcw_ctrl_joints_t;

typedef struct {
    pcw_vec3_t x;   /* desired world pose [X, Y, theta] */
    pcw_vec3_t xd;  /* desired world velocity */
    pcw_vec3_t xdd; /* desired world acceleration */
} pcw_ctrl_ref_t;

/* The constants of the parameter set the step needs (trigonometry of the layout, mass moments,
 * resistance coefficients, 1 / eps), kept in the state. They are computed by
 * pcw_ctrl_configure() when a set is loaded or changed, and a step whose set differs from the
 * copy they were made from in a field they depend on (19 fields compared bitwise, about 80
 * instructions on the M4) computes them again first, so a changed set never runs with stale
 * constants. */
typedef struct {
    pcw_params_t src; /* the set they were computed from */
    bool valid;
    pcw_kin_geom_t geom;
    pcw_dyn_consts_t dyn;
    pcw_ground_coeffs_t ground;
    float inv_eps_roll, inv_eps_twist;
} pcw_ctrl_consts_t;

typedef struct {
    pcw_vec3_t pose;     /* odometry pose, world */
    pcw_vec3_t integral; /* integral of the world position error, clamped */
    bool last_scaled;    /* previous step's output was scaled (freezes the integral) */
    uint32_t steps;      /* steps since init */
    pcw_ctrl_consts_t consts;
    pcw_dist_warm_t warm; /* the exact allocation's last active set */
} pcw_ctrl_state_t;

typedef struct {
    float gamma[8];           /* joint torques, qa order, N m */
    uint8_t limited;          /* bit j = joint j limited */
    uint8_t flags;            /* PCW_CTRL_FLAG_* */
    float delivered;          /* fraction of F* delivered */
    pcw_vec3_t achieved;      /* J_I^T gamma, B */
    pcw_vec3_t f_star;        /* requested wrench, B */
    pcw_vec3_t f_comp;        /* compensation part of F* (zero when off), B */
    pcw_vec3_t pose;          /* estimated world pose */
    pcw_vec3_t twist;         /* estimated base twist J_F qa_dot */
    pcw_vec3_t e_p;           /* world position error used (theta wrapped) */
    float slip_residual[8];   /* e = B qa_dot - A J_F qa_dot, m/s */
    float slip[4];            /* per-wheel |e_i|, m/s */
    uint8_t slip_mask;        /* bit i = wheel i above slip_threshold */
    uint16_t limit_reason;    /* 2 bits per joint, PCW_DIST_REASON_* */
    float wheel_load[4];      /* Q_i used for the limits, N */
    float t_lim[8];           /* the box limits of this step, N m */
} pcw_ctrl_out_t;

/* Zero pose, zero integral, no constants yet (the first step computes them). */
pcw_status_t pcw_ctrl_init(pcw_ctrl_state_t *s);
/* Computes the constants of p for the steps that follow (call it on load and on SET, so that no
 * control step pays for them). PCW_ERR_INVALID_PARAMS if p fails pcw_params_validate() (the
 * state is then unchanged). */
pcw_status_t pcw_ctrl_configure(pcw_ctrl_state_t *s, const pcw_params_t *p);
pcw_status_t pcw_ctrl_reset_odometry(pcw_ctrl_state_t *s);
pcw_status_t pcw_ctrl_set_pose(pcw_ctrl_state_t *s, const pcw_vec3_t *pose);
pcw_status_t pcw_ctrl_reset_integral(pcw_ctrl_state_t *s);

/* One step. p must have passed pcw_params_validate() (re-checking costs more than the step;
 * a NULL or non-finite input is still rejected). dt in (0, PCW_CTRL_DT_MAX]. Every input is
 * checked for finiteness once, here, and the kernels below run unchecked; the outputs (F*, the
 * pose, the torques) are checked before they are committed, since finite inputs can still
 * overflow. On error the state is unchanged (except s->consts, recomputed for a changed p) and
 * out->gamma is zero (the rest of *out unspecified). */
pcw_status_t pcw_ctrl_step(pcw_ctrl_state_t *s, const pcw_params_t *p, const pcw_ctrl_joints_t *js,
                           const pcw_ctrl_ref_t *ref, const pcw_ctrl_mode_t *mode, float dt,
                           pcw_ctrl_out_t *out);

/* Inverse dynamics in B (steps 4-5 without the feedback): F* for a base-frame twist xdot and
 * base-frame acceleration xdd at the configuration k, joint rates for the resistances from
 * J_I xdot. Used by the planner and by diagnostics. */
pcw_status_t pcw_ctrl_inverse_dynamics(const pcw_params_t *p, const pcw_kin_t *k,
                                       const pcw_vec3_t *xdot, const pcw_vec3_t *xdd,
                                       bool compensation, pcw_vec3_t *f_star);

#ifdef __cplusplus
}
#endif

#endif /* PCW_CTRL_H */
