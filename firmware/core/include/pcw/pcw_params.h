/*
 * pcw_params.h - every number of the model and the controller in one struct.
 *
 * Defaults are Table I of the paper plus the modelling choices of MATH.md §3 (physical mass
 * assignment: wheel = thin disc, fork = slender rod of length b, base link = slender rod of length
 * h, payload as a rigid body at the robot centre). The vertical load per wheel is derived, not a
 * parameter: Q = (m_wheel + m_fork + m_base) g + payload_mass g / 4 (pcw_params_wheel_load()).
 *
 * A parameter set is used only after pcw_params_validate() accepted it as a whole. The
 * descriptor table (pcw_params_count/describe/get/set) lets the CAN parameter service and
 * pcwtool address fields by a stable index; set() works on the caller's copy and range-checks
 * that one value; the caller validates the whole set before committing it ("never half-applied").
 * Indices are stable: new parameters are appended.
 */
#ifndef PCW_PARAMS_H
#define PCW_PARAMS_H

#include "pcw/pcw_types.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
    /* geometry (m, rad) */
    float r;       /* wheel radius, 0.055 */
    float b;       /* caster offset, 0.020 */
    float h;       /* robot centre to steering axis, 0.219 */
    float beta[4]; /* steering-axis angles in B: 45, 135, 225, 315 deg */
    /* masses (kg) and inertias (kg m^2) */
    float m_wheel;      /* 0.65, thin disc */
    float m_fork;       /* 2, slender rod of length b */
    float m_base;       /* 29, slender rod of length h (a quarter of the chassis) */
    float payload_mass; /* 0 by default, 0..200 */
    float payload_izz;  /* payload yaw inertia about the robot centre, 0 by default */
    float g;            /* 9.81 m/s^2 */
    /* wheel-ground interaction (MATH.md §4) */
    float f_o;     /* rolling friction coefficient, 0.06 */
    float mu_o;    /* cohesion coefficient (turning resistance), 0.4 */
    float mu;      /* static friction coefficient, 0.6 */
    float patch_a; /* contact patch length, 0.027 m */
    float patch_b; /* contact patch width, 0.021 m */
    /* actuators: T_lim = min(actuator limit, non-slip limit) per joint */
    float tau_roll_max;  /* 20 N m */
    float tau_steer_max; /* 10 N m */
    /* torque-limit redistribution: regulate violating joints to reg_fraction * T_lim */
    float reg_fraction; /* p, 0 < p < 1, default 0.9 */
    /* operational-space controller, per axis [X, Y, theta] in the world frame */
    float kp[3];        /* 100 1/s^2 */
    float kv[3];        /* 20 1/s */
    float ki[3];        /* 200 1/s^3 (removes the Coulomb dead band, MATH.md §4) */
    float int_limit[3]; /* clamp of the integral of the position error, 0.01 m s / rad s */
    /* smooth sign tanh(v / eps) of the resistances in control and planning */
    float eps_roll;  /* on rho_dot, 0.5 rad/s (about 27 mm/s at the contact) */
    float eps_twist; /* on sigma_dot, 0.01 rad/s (firmware/core/README.md: why so small) */
    /* slip detection: per-wheel |e_i| of the residual B qa_dot - A J_F qa_dot, m/s */
    float slip_threshold; /* 0.02 m/s */
    /* planner: required torques must stay below margin * T_lim (and the friction bounds) */
    float plan_margin; /* 0 < margin <= 1, default 0.8 */
    float plan_t_max;  /* longest duration the planner considers, 120 s */
    /* Eq. 28: J_F M_a J_I is treated as singular when |det| <= tol * product of its row norms */
    float eq28_tol; /* 1e-4 */
    /* torque allocation at the limits (pcw_dist.h): 0 = exact (default), 1 = the paper's heuristic */
    float redistribution;
    /* 1 = the per-wheel friction circle (inscribed 24-gon) joins the exact allocation's limits */
    float friction_circle; /* default 0 */
    /* load transfer (MATH.md §4a): centre-of-mass heights above the ground, m */
    float com_height;         /* the robot without payload, 0.15 (an assumption: not in the paper) */
    float payload_com_height; /* the payload's own centre of mass, 0.40 (an assumption) */
    float load_transfer;      /* 1 = wheel loads from the commanded acceleration (default), 0 = static */
    /* exact allocation: deliver alpha* / (1 + d) where the limits bind (pcw_dist.h), d = 0.01 */
    float alloc_backoff;
    /* planner (pcw_traj.h): 0 = the 7th-order profile stretched to a safe duration, 1 = the
     * time-optimal time scaling of the straight path (pcw_topp.h), septic as its fallback */
    float plan_mode;
    float plan_jerk; /* time-optimal plan: jerk limit of the ends, m/s^3 (path coordinate), 40 */
} pcw_params_t;

/* Table I defaults plus MATH.md's modelling choices (see the field comments). */
void pcw_params_default(pcw_params_t *p);

/* Whole-set check: every field finite and in its descriptor range, plus cross-field rules
 * (b < h, beta distinct, Q > 0 ...). On failure *reason (if not NULL) points to a static string
 * naming the field and the rule. Returns PCW_OK or PCW_ERR_INVALID_PARAMS (PCW_ERR_ARG on NULL). */
pcw_status_t pcw_params_validate(const pcw_params_t *p, const char **reason);

/* Derived quantities (valid parameters assumed). */
float pcw_params_wheel_load(const pcw_params_t *p); /* Q, N */
float pcw_params_patch_radius(const pcw_params_t *p); /* p of MATH.md §4, m */
/* T_lim per joint in qa order: min(tau_roll_max, mu Q r) and min(tau_steer_max, mu Q b), with the
 * static load Q. */
void pcw_params_torque_limits(const pcw_params_t *p, float t_lim[8]);
/* Robot mass (with payload) and its first moment of height, m z_c = sum m_k z_k, kg m. */
float pcw_params_total_mass(const pcw_params_t *p);
float pcw_params_mass_height(const pcw_params_t *p);

/* Descriptor table. */
typedef struct {
    const char *name; /* e.g. "r", "beta1", "kp_x" */
    const char *unit; /* e.g. "m", "rad", "1/s^2", "-" */
    float min;        /* inclusive */
    float max;        /* inclusive */
    float def;        /* the default of pcw_params_default() */
} pcw_param_desc_t;

size_t pcw_params_count(void);
/* Live parameters may be changed while the robot is enabled or moving (the actuator torque
 * limits, like a drive's runtime torque limit): the plan in progress keeps the values it was
 * planned with, the allocation uses the new ones from the next step on. */
bool pcw_params_is_live(size_t index);
pcw_status_t pcw_params_describe(size_t index, pcw_param_desc_t *out);
/* Index of a name, PCW_ERR_ARG if unknown. */
pcw_status_t pcw_params_find(const char *name, size_t *index);
pcw_status_t pcw_params_get(const pcw_params_t *p, size_t index, float *value);
/* Writes one field of *p after checking it is finite (PCW_ERR_NONFINITE) and within the
 * descriptor range (PCW_ERR_RANGE); *p is untouched on error. */
pcw_status_t pcw_params_set(pcw_params_t *p, size_t index, float value);

#ifdef __cplusplus
}
#endif

#endif /* PCW_PARAMS_H */
