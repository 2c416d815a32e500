/*
 * pcw_traj.h - smooth point-to-point trajectory (Fig. 5) and the planner for its duration.
 *
 * Trajectory: x(t) = x0 + (x1 - x0) s(t/T) per world axis X, Y, theta with the 7th-order
 * s(tau) = 35 tau^4 - 84 tau^5 + 70 tau^6 - 20 tau^7: zero velocity, acceleration and jerk at
 * both ends. theta is interpolated literally from start to goal (no wrapping: a goal of
 * start + 2 pi is a full turn). Before t = 0 the start holds, after t = T the goal.
 *
 * Planner: the shortest T such that along the trajectory, starting from the current steering
 * angles, every check below holds with the margin m = plan_margin:
 *   - steering angles integrated along the motion, phi_dot = J_I,phi xdot (RK2, steps of at most
 *     0.1 b of contact travel), base-frame twist and acceleration from the world trajectory with
 *     the rotating-frame terms;
 *   - required torques Gamma = distribution (scheme, no limits) of
 *     F* = Lambda* xdd + mu* + F_comp: |Gamma_j| <= m T_lim_j, Eq. 12 with m, the friction circle
 *     with m, and |translational acceleration| <= m mu g;
 *   checked at PCW_TRAJ_CHECKS + 1 evenly spaced instants (including both ends).
 * Duration search: a lower bound from m mu g, doubling until feasible (up to plan_t_max), then
 * bisection until (hi - lo) <= PCW_TRAJ_REL_TOL * hi; the result is the feasible bound hi.
 * Requested-duration mode: the request is checked; if it fails the request is either rejected
 * (PCW_TRAJ_OUTCOME_REJECTED) or stretched to the shortest safe duration (..._STRETCHED).
 *
 * Time-optimal mode (parameter plan_mode = 1, request SHORTEST): the plan is the time-optimal
 * time scaling of the straight path under the exact allocation's feasible set with the load
 * transfer (pcw_topp.h), the result a pcw_traj_t of kind PCW_TRAJ_KIND_TOPP (s(t) along the
 * path); if it fails (pcw_traj_plan_result_t.topp_fail) the septic search below runs instead.
 * Requested durations (REJECT / STRETCH) always use the septic profile.
 *
 * Bounded work: pcw_traj_plan_begin() does O(1) work; each pcw_traj_plan_iterate() call does at
 * most PCW_TRAJ_BUDGET work units (one integration step = 1, one torque check =
 * PCW_TRAJ_CHECK_COST), so it fits in a control cycle; call it once per cycle until *done.
 */
#ifndef PCW_TRAJ_H
#define PCW_TRAJ_H

#include "pcw/pcw_dist.h"
#include "pcw/pcw_params.h"
#include "pcw/pcw_topp.h"
#include "pcw/pcw_types.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Work units per pcw_traj_plan_iterate() call. One unit (an RK2 step) is about 0.4 us on a
 * 2020s x86 host and about 1,900 instructions on the Cortex-M4F (about 20 sinf/cosf). Measured
 * in QEMU (tests/target/test_app_m4.c, -icount): with 64 a control cycle in which the planner
 * runs took 142k instructions (1.4..1.8 ms at 168 MHz, too close to the 2 ms cycle); with the
 * default 24 it took about 68k (0.7..0.9 ms), 40k since the control step's rework (issue 12:
 * 0.37..0.43 ms), and the paper's move plans in about 250 cycles (0.5 s) instead of 109. The same default holds on every build (host, SIL, board), so planning
 * latency measured in SIL is the board's; a port may still override it. */
#ifndef PCW_CFG_TRAJ_BUDGET
#define PCW_CFG_TRAJ_BUDGET 24
#endif
#define PCW_TRAJ_BUDGET PCW_CFG_TRAJ_BUDGET
/* Work units of the time-optimal planner per iterate call (pcw_topp.h's units). */
#ifndef PCW_CFG_TOPP_BUDGET
#define PCW_CFG_TOPP_BUDGET 10
#endif
#define PCW_TOPP_BUDGET PCW_CFG_TOPP_BUDGET
_Static_assert(PCW_TOPP_BUDGET >= PCW_TOPP_SETUP_COST, "a call must fit one grid point's set-up");
#define PCW_TRAJ_CHECKS 128
#define PCW_TRAJ_CHECK_COST 8
#define PCW_TRAJ_REL_TOL 0.01f
#define PCW_TRAJ_MAX_STEPS 32768 /* integration steps per candidate */
#define PCW_TRAJ_T_MIN 0.05f     /* shortest duration considered, s */

/* The septic profile's data alone (the planner's candidate checks). */
typedef struct {
    pcw_vec3_t start;
    pcw_vec3_t goal;
    float duration;
} pcw_traj_septic_t;

typedef enum {
    PCW_TRAJ_KIND_SEPTIC = 0, /* the 7th-order profile s(t / T) */
    PCW_TRAJ_KIND_TOPP = 1    /* the time-optimal time scaling of the straight path (pcw_topp.h) */
} pcw_traj_kind_t;

typedef struct {
    pcw_vec3_t start; /* world pose at t = 0 */
    pcw_vec3_t goal;  /* world pose at t = T */
    float duration;   /* T > 0, s */
    pcw_traj_kind_t kind;
    pcw_topp_profile_t prof; /* KIND_TOPP: s(t) along the path, s in [0, prof.length] */
} pcw_traj_t;

/* s(tau) and its first three derivatives with respect to tau, tau clamped to [0, 1]. */
void pcw_traj_profile(float tau, float *s, float *ds, float *dds, float *ddds);

pcw_status_t pcw_traj_init(pcw_traj_t *tr, const pcw_vec3_t *start, const pcw_vec3_t *goal,
                           float duration);
/* World pose, velocity and acceleration at time t (any of x, xd, xdd may be NULL). */
pcw_status_t pcw_traj_eval(const pcw_traj_t *tr, float t, pcw_vec3_t *x, pcw_vec3_t *xd,
                           pcw_vec3_t *xdd);

typedef enum {
    PCW_TRAJ_REQUEST_SHORTEST = 0, /* find the shortest safe duration */
    PCW_TRAJ_REQUEST_REJECT = 1,   /* use the requested duration, reject it if unsafe */
    PCW_TRAJ_REQUEST_STRETCH = 2   /* use the requested duration, stretch it if unsafe */
} pcw_traj_request_t;

typedef enum {
    PCW_TRAJ_OUTCOME_NONE = 0,
    PCW_TRAJ_OUTCOME_SHORTEST = 1,   /* shortest safe duration found */
    PCW_TRAJ_OUTCOME_ACCEPTED = 2,   /* requested duration is safe, used as is */
    PCW_TRAJ_OUTCOME_STRETCHED = 3,  /* requested duration unsafe, stretched */
    PCW_TRAJ_OUTCOME_REJECTED = 4,   /* requested duration unsafe, rejected */
    PCW_TRAJ_OUTCOME_INFEASIBLE = 5  /* nothing up to plan_t_max passes */
} pcw_traj_outcome_t;

/* Why a candidate failed (first failing check), for diagnostics. */
typedef enum {
    PCW_TRAJ_FAIL_NONE = 0,
    PCW_TRAJ_FAIL_TORQUE = 1,
    PCW_TRAJ_FAIL_EQ12 = 2,
    PCW_TRAJ_FAIL_CIRCLE = 3,
    PCW_TRAJ_FAIL_ACCEL = 4,
    PCW_TRAJ_FAIL_NUMERIC = 5
} pcw_traj_fail_t;

/* Incremental check of one candidate duration. */
typedef struct {
    pcw_traj_septic_t traj;
    float phi[4];
    float ps[4][2];       /* steering axes in B (constant, cached) */
    uint32_t n_steps;     /* integration steps of this candidate */
    uint32_t check_every; /* steps between checks */
    uint32_t step;        /* next step index */
    bool running;
    bool passed;
    bool early_exit;      /* stop at the first failing check (the planner); else run to the end */
    pcw_traj_fail_t fail;
    float worst_util;     /* max over checks of |Gamma_j| / (m T_lim_j) and the others */
} pcw_traj_check_t;

typedef enum {
    PCW_TRAJ_PHASE_IDLE = 0,
    PCW_TRAJ_PHASE_REQUEST,  /* checking the requested duration */
    PCW_TRAJ_PHASE_BRACKET,  /* doubling up to a feasible duration */
    PCW_TRAJ_PHASE_BISECT,
    PCW_TRAJ_PHASE_TOPP,     /* plan_mode 1: the time-optimal scaling (septic on failure) */
    PCW_TRAJ_PHASE_DONE
} pcw_traj_phase_t;

typedef struct {
    pcw_params_t params; /* copied at begin: a parameter change mid-plan cannot tear it */
    pcw_dist_scheme_t scheme;
    pcw_traj_request_t request;
    pcw_vec3_t start;
    pcw_vec3_t goal;
    float phi0[4];
    float t_request;
    float lo; /* largest known infeasible */
    float hi; /* smallest known feasible */
    pcw_traj_phase_t phase;
    pcw_traj_check_t check;
    uint32_t candidates;  /* candidates checked */
    uint32_t iterations;  /* iterate calls */
    pcw_traj_outcome_t outcome;
    pcw_status_t status;
    pcw_topp_t topp;      /* plan_mode 1 */
    bool topp_used;       /* the result is the time-optimal profile */
    pcw_topp_fail_t topp_fail; /* why it fell back to the septic search (NONE if it did not) */
} pcw_traj_planner_t;

typedef struct {
    pcw_traj_outcome_t outcome;
    pcw_traj_t traj;       /* valid unless REJECTED / INFEASIBLE */
    float t_min;           /* shortest safe duration found (0 if not searched) */
    uint32_t candidates;
    uint32_t iterations;
    bool topp;             /* traj is the time-optimal profile */
    pcw_topp_fail_t topp_fail;
} pcw_traj_plan_result_t;

/* Starts a plan from start (current pose) to goal with the current steering angles phi0 and
 * the scheme used for the torque check. Zero-initialise a planner (= {0} or memset) before its
 * first begin; afterwards begin may be called again once a plan is done or aborted. request = SHORTEST ignores t_request. Returns
 * PCW_ERR_BUSY if a plan is running (abort it first). */
pcw_status_t pcw_traj_plan_begin(pcw_traj_planner_t *pl, const pcw_params_t *p,
                                 pcw_dist_scheme_t scheme, const pcw_vec3_t *start,
                                 const pcw_vec3_t *goal, const float phi0[4],
                                 pcw_traj_request_t request, float t_request);
/* One bounded slice of work; *done becomes true when the result is ready. */
pcw_status_t pcw_traj_plan_iterate(pcw_traj_planner_t *pl, bool *done);
/* PCW_ERR_NOT_READY while running; PCW_OK with the result otherwise (including REJECTED and
 * INFEASIBLE outcomes, which the caller must honour). */
pcw_status_t pcw_traj_plan_result(const pcw_traj_planner_t *pl, pcw_traj_plan_result_t *res);
void pcw_traj_plan_abort(pcw_traj_planner_t *pl);

/* One full (unbounded, up to PCW_TRAJ_MAX_STEPS) check of a duration, for tests and tools:
 * *passed, the first failure and the worst utilisation over the whole trajectory (1 = at
 * margin * limit; an Eq. 12 violation counts as just above 1). Unlike the planner, which stops
 * a candidate at its first failing check, this runs every check. */
pcw_status_t pcw_traj_check_duration(const pcw_params_t *p, pcw_dist_scheme_t scheme,
                                     const pcw_vec3_t *start, const pcw_vec3_t *goal,
                                     const float phi0[4], float duration, bool *passed,
                                     pcw_traj_fail_t *fail, float *worst_util);

#ifdef __cplusplus
}
#endif

#endif /* PCW_TRAJ_H */
