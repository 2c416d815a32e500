/*
 * pcw_topp.h - time-optimal time scaling of the straight point-to-point path (TOPP-RA style).
 *
 * Path: q(s) = start + (goal - start) s / L in (X, Y, theta), s in [0, L],
 * L = sqrt(dX^2 + dY^2 + ((h + b) dtheta)^2) (a turn counts as the travel of the steering axes).
 * Why the straight path: it is the shortest in (X, Y, theta), and with theta held the friction
 * and the load transfer act along one fixed direction. The casters' swing is part of it:
 * phi(s) follows from phi_dot = J_I,phi xdot, a function of s only (a caster cannot steer while
 * the base is still), so the swing costs path, not time at rest. Swinging first does not pay:
 * the Fig. 5 move planned with the casters already aligned is 0.028 s (1.5 %) shorter, less
 * than any manoeuvre that would align them (they swing within the first 0.1 m, at low speed).
 *
 * Grid: s_0 = 0 < ... < s_{n-1} = L, at most PCW_TOPP_N points: spacing 2.5 L / PCW_TOPP_N,
 * at most PCW_TOPP_DPHI / max |dphi_i/ds| where the casters swing, and graded towards both ends
 * (PCW_TOPP_END_GRADE of the distance to the end plus PCW_TOPP_END_STEP) where the jerk-limited
 * ramps are; phi(s) integrated by RK2 in steps of 0.1 b of travel (0.5 b once every caster
 * follows, |dphi/ds| < 1 rad/m).
 *
 * Per grid point, with u = s_ddot and x = s_dot^2 (TOPP-RA's variables):
 *   F*(u, x) = Lambda*(phi) (A1 u + A2 x) + mu*(phi, xdot_1) x + F_comp(Q(u))  (xdot_1: s_dot = 1)
 *   Q_i(u)   = the wheel loads with the centre's acceleration q'_xy u (load transfer, MATH.md §4a);
 *   F_comp   = the resistances' compensation with each wheel's load (as the control step) and
 *              the smooth signs at the joint rates of s_dot = 1 m/s: saturated while the wheels
 *              roll and the casters swing, zero for the creep of aligned casters (whose sign is
 *              arbitrary); affine in u through Q(u).
 *   The allocation's feasible set (the exact allocation with the friction circle): some Gamma
 *   with J_I^T Gamma = F*(u, x) and
 *     |Gamma_j| <= m tau_max_j (actuator; rows left out where the friction polygon already
 *       bounds |Gamma_j| below it, at the largest load an acceleration of mu g gives),
 *     per wheel and edge k of the inscribed PCW_TOPP_POLY-gon (normals n_k):
 *       n_k . (Gamma_rho/r, Gamma_phi/b) <= (m mu cos(pi/K) c24 - f_o max(0, -n_k,rho sgn rho_dot)) Q_i(u),
 *       c24 = cos(pi/24) (PCW_DIST_POLY_COS): the 16-gon inscribed in the inner circle of the
 *       allocation's 24-gon, so a plan is inside the allocation's own polygon; the intersection of the polygon on Gamma/(r, b) (what the allocation limits) with the one
 *       on the contact force, which for a braking wheel is |Gamma_rho|/r + f_o Q (the rolling
 *       resistance opposes the spin); it implies Eq. 12 at m mu Q_i;
 *     Q_i(u) >= PCW_TOPP_Q_MIN Q (no wheel unloaded below 30 % of its static share: a lifting
 *       wheel slides on any force, and the plant's loads lag the commanded ones by 10 ms);
 *   m = plan_margin. Gamma = Gp(F*) + N w, N an orthonormal basis of the null space of J_I^T:
 *   everything is linear in (u, x, w), so each grid point is an LP in 7 variables.
 *   Also 0 <= x <= x_cap: every joint rate below PCW_TOPP_RATE_MAX, and the jerk limit of the
 *   ends, plan_jerk = J, as the speed a ramp of jerk J reaches over the distance d to either end,
 *   v_J(d) = (6 d)^(2/3) J^(1/3) / 2: the acceleration starts and ends at zero and rises at J
 *   (per grid segment: constant u). The switch from acceleration to braking in the middle is
 *   not jerk-limited.
 * Backward pass: K_i = [0, H_i], H_{n-1} = 0, H_i = max x subject to the point's LP and
 * 0 <= x + 2 d_i u <= H_{i+1}. Forward pass: x_0 = 0, u_i = max u at x_i with
 * x_i + 2 d_i u <= H_{i+1}; x_{i+1} = x_i + 2 d_i u_i. Times from the exact constant-u segments.
 * The constraints hold at the grid points (TOPP-RA); between them the steering angles move on.
 *
 * The LP: a primal active-set method from a feasible point (the backward pass: the origin, the
 * rest with the resistances; the forward pass: the backward optimum scaled to x_i), warm-started
 * from the last grid point's active set when that vertex is feasible; at most PCW_TOPP_LP_ITER
 * changes. A grid point's model (kinematics, dynamics, loads, null basis, rows) is reused while
 * the steering angles stay within PCW_TOPP_REUSE_RAD of the last build (the cruise).
 * Failure (pcw_topp_fail_t) leaves the profile invalid; pcw_traj falls back to the septic plan.
 *
 * Bounded work: each pcw_topp_iterate() call spends at most `budget` units (an RK2 step 1, a grid
 * point's set-up PCW_TOPP_SETUP_COST, never split across calls, an LP iteration PCW_TOPP_LP_COST).
 * Measured on the Cortex-M4 (make bench-m4, QEMU -icount, core -O3), the Fig. 5 move with the
 * demo's MIF-fast parameters: 3.91 M instructions in 211 calls of PCW_TOPP_BUDGET = 10 units, at
 * most 46k per call; 82 grid points, 346 LP iterations.
 * Memory: pcw_topp_t 15.1 KB (the grid's phi, H, the backward optima, the LP's rows, the cached
 * rows) inside pcw_traj_planner_t (15.5 KB); the profile pcw_topp_profile_t 1.5 KB inside
 * pcw_traj_t. No heap, no recursion, fixed sizes.
 */
#ifndef PCW_TOPP_H
#define PCW_TOPP_H

#include "pcw/pcw_ground.h"
#include "pcw/pcw_params.h"
#include "pcw/pcw_types.h"

#ifdef __cplusplus
extern "C" {
#endif

#define PCW_TOPP_N 128          /* grid points, at most */
#define PCW_TOPP_POLY 16        /* sides of the inscribed friction polygon (1.9 % inside) */
#define PCW_TOPP_NV 7           /* LP variables: u, x, w[5] */
#define PCW_TOPP_ROWS (16 + 4 * PCW_TOPP_POLY + 4 + 4)
#define PCW_TOPP_Q_MIN 0.3f     /* no wheel load below this fraction of the static one */
#define PCW_TOPP_LP_ITER 60     /* active-set changes per LP */
#define PCW_TOPP_RATE_MAX 150.0f /* joint rate limit, rad/s (a drive's speed limit) */
#define PCW_TOPP_DPHI 0.15f     /* max steering change between grid points, rad */
#define PCW_TOPP_END_GRADE 0.4f /* spacing at most this fraction of the distance to an end */
#define PCW_TOPP_END_STEP 0.0005f /* ... plus this, m */
#define PCW_TOPP_REUSE_RAD 1.0e-5f /* steering angles this close: a grid point's model is reused */
#define PCW_TOPP_SETUP_COST 6
#define PCW_TOPP_LP_COST 1

/* The time scaling: s(t) piecewise quadratic between the grid points. */
typedef struct {
    uint16_t n;               /* grid points, 2..PCW_TOPP_N */
    float length;             /* L, m */
    float s[PCW_TOPP_N];      /* path coordinate of each point */
    float t[PCW_TOPP_N];      /* time at each point, t[0] = 0, t[n-1] = duration */
    float v[PCW_TOPP_N];      /* s_dot at each point */
} pcw_topp_profile_t;

typedef enum {
    PCW_TOPP_PHASE_IDLE = 0,
    PCW_TOPP_PHASE_GRID,
    PCW_TOPP_PHASE_BACKWARD,
    PCW_TOPP_PHASE_FORWARD,
    PCW_TOPP_PHASE_DONE,
    PCW_TOPP_PHASE_FAILED
} pcw_topp_phase_t;

typedef enum {
    PCW_TOPP_FAIL_NONE = 0,
    PCW_TOPP_FAIL_REST = 1,       /* the resistances alone exceed the limits at a grid point */
    PCW_TOPP_FAIL_LP = 2,         /* LP iteration cap, unbounded or a degenerate working set */
    PCW_TOPP_FAIL_NUMERIC = 3,    /* non-finite values, singular kinematics, a zero-length path */
    PCW_TOPP_FAIL_TIME = 4        /* longer than plan_t_max */
} pcw_topp_fail_t;

/* The LP in its working state (fixed size). */
typedef struct {
    float a[PCW_TOPP_ROWS][PCW_TOPP_NV];
    float b[PCW_TOPP_ROWS];
    float c[PCW_TOPP_NV];
    float z[PCW_TOPP_NV];
    float slack[PCW_TOPP_ROWS];   /* b - a z per row */
    uint8_t m;                    /* rows */
    uint8_t nw;                   /* working set size */
    uint8_t n_eff;                /* rank a vertex needs (7, or 6 with x fixed) */
    uint8_t n_box;                /* actuator rows (in opposite pairs) before the polygons */
    uint8_t w[PCW_TOPP_NV];       /* working set (row indices) */
    uint8_t iter;
} pcw_topp_lp_t;

typedef struct {
    pcw_params_t params;
    pcw_vec3_t start, goal;
    float dq[3];                  /* q'(s) = (goal - start) / L */
    float scale[PCW_TOPP_NV];     /* variable scales of the LP */
    float poly[PCW_TOPP_POLY][2]; /* edge normals (cos, sin) of the friction polygon */
    float ps[4][2];               /* steering axes in B */
    float q_max;                  /* the largest wheel load at an acceleration of mu g, N */
    float slope_max;              /* max |dphi_i/ds| at the last step (grid phase) */
    pcw_ground_coeffs_t gc;       /* the resistances' magnitudes */
    pcw_topp_phase_t phase;
    pcw_topp_fail_t fail;
    /* grid */
    uint16_t n;
    uint16_t i;                   /* current point of the phase */
    float phi_run[4];             /* steering angles at s_run (grid phase) */
    float s_run;
    float s_next;                 /* next grid point (grid phase) */
    float phi[PCW_TOPP_N][4];
    float h[PCW_TOPP_N];          /* H_i of the backward pass */
    float zb[PCW_TOPP_N][PCW_TOPP_NV]; /* the backward LP's optimum (forward's feasible start) */
    float x[PCW_TOPP_N];          /* forward pass: s_dot^2 */
    bool setup_done;              /* the LP of point i is built */
    uint8_t warm_n;
    uint8_t warm[PCW_TOPP_NV];    /* the last optimum's active set */
    pcw_topp_lp_t lp;
    /* the last point's rows before the x scale and the normalisation (reused while phi holds) */
    float raw_a[PCW_TOPP_ROWS][PCW_TOPP_NV];
    float raw_b[PCW_TOPP_ROWS];
    float raw_phi[4];
    float raw_cap;
    uint8_t raw_m;
    uint8_t raw_box;
    bool raw_valid;
    float ws_null[5][8];          /* scratch of a build: the null basis of J_I^T */
    float ws_coef[8][PCW_TOPP_NV]; /* scratch of a build: each joint's torque in z */
    uint32_t lp_iterations;       /* total, for diagnostics and the bench */
    uint32_t units;               /* total work units spent */
    pcw_topp_profile_t prof;
} pcw_topp_t;

/* Starts a plan (params validated by the caller; start/goal/phi0 finite). */
pcw_status_t pcw_topp_begin(pcw_topp_t *tp, const pcw_params_t *p, const pcw_vec3_t *start,
                            const pcw_vec3_t *goal, const float phi0[4]);
/* Spends at most budget units; *done when the phase is DONE or FAILED. */
pcw_status_t pcw_topp_iterate(pcw_topp_t *tp, int32_t budget, bool *done);

/* s, s_dot, s_ddot of the profile at time t (clamped to [0, duration]). */
void pcw_topp_profile_eval(const pcw_topp_profile_t *pr, float t, float *s, float *sd, float *sdd);

#ifdef __cplusplus
}
#endif

#endif /* PCW_TOPP_H */
