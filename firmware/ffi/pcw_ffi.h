/*
 * pcw_ffi.h - flat C API over the control core for Python (ctypes): float32 arrays, ints.
 *
 * Conventions:
 *  - matrices are row-major float arrays (J_I: 8x3 = 24 floats, J_F: 3x8 = 24, N: 8x8 = 64);
 *  - `params` is an array of pcw_ffi_params_count() floats in descriptor order, or NULL for the
 *    defaults. It is loaded field by field (range-checked) and validated as a whole; an invalid
 *    set returns its status before anything is computed;
 *  - every function returns a pcw_status_t value as int (0 = PCW_OK); optional outputs may be
 *    NULL where stated;
 *  - joint order qa = [rho_1, phi_1, ..., rho_4, phi_4]; twists in B; poses in the world.
 * Host-only: this file is not part of the firmware (the core stays free of it).
 */
#ifndef PCW_FFI_H
#define PCW_FFI_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* floats per body in pcw_ffi_bodies():
 * [kind, wheel, mass, izz, ispin, pos(2), jv(2x3), jw(3), js(3), djv(2x3), djw(3), djs(3)] */
#define PCW_FFI_BODY_STRIDE 31
/* floats in pcw_ffi_ctrl_step()'s out: gamma[0..7], delivered[8], achieved[9..11],
 * f_star[12..14], f_comp[15..17], pose[18..20], twist[21..23], e_p[24..26],
 * slip_residual[27..34], slip[35..38], wheel_load[39..42], t_lim[43..50];
 * iout: [limited, flags, slip_mask, limit_reason] */
#define PCW_FFI_CTRL_OUT_LEN 51
#define PCW_FFI_CTRL_IOUT_LEN 4

int pcw_ffi_version(void); /* bumped when a signature changes */
const char *pcw_ffi_status_str(int status);

/* parameters */
int pcw_ffi_params_count(void);
int pcw_ffi_params_describe(int index, const char **name, const char **unit, float *min, float *max,
                            float *def);
int pcw_ffi_params_default(float *out); /* pcw_ffi_params_count() floats */
/* *reason: a static string ("ok" when valid). */
int pcw_ffi_params_validate(const float *params, const char **reason);
int pcw_ffi_torque_limits(const float *params, float t_lim[8]);

/* kinematics; A (8x3) and B (8x8 dense) may be NULL */
int pcw_ffi_kin(const float *params, const float phi[4], float J_I[24], float J_F[24], float A[24],
                float B[64]);
int pcw_ffi_wheel_jacobian(const float *params, int wheel, float phi, float J[9]);
int pcw_ffi_contact_point(const float *params, int wheel, float phi, float pc[2]);
int pcw_ffi_joint_rates(const float *params, const float phi[4], const float twist[3], float qa_dot[8],
                        float sigma_dot[4]);
int pcw_ffi_twist(const float *params, const float phi[4], const float qa_dot[8], float twist[3]);
int pcw_ffi_slip(const float *params, const float phi[4], const float qa_dot[8], float e[8], float slip[4]);
/* pose is updated in place */
int pcw_ffi_odom_step(float pose[3], const float twist[3], float dt);

/* dynamics */
int pcw_ffi_chain_mass(const float *params, float phi, float M[9]);
int pcw_ffi_lambda_i(const float *params, int wheel, float phi, float L[9]);
int pcw_ffi_lambda_chain_sum(const float *params, const float phi[4], float L[9]);
int pcw_ffi_actuated_mass(const float *params, const float phi[4], float Ma[64]);
/* 13 bodies x PCW_FFI_BODY_STRIDE floats */
int pcw_ffi_bodies(const float *params, const float phi[4], float *out);
/* Lambda* (body by body), mu*, F_res (the controller's smooth signs), qa_dot = J_I twist,
 * sigma_dot. payload >= 0 overrides payload_mass, < 0 keeps the parameter set's. Outputs after
 * Lambda may be NULL. */
int pcw_ffi_model(const float *params, const float phi[4], const float twist[3], float payload,
                  float Lambda[9], float mu[3], float F_res[3], float qa_dot[8], float sigma_dot[4]);

/* ground: eps < 0 uses the parameters' epsilon; form 0 = virtual work (MATH.md §4), 1 = Eq. 11 */
int pcw_ffi_ground_coeffs(const float *params, float out[5]); /* Q, p, F_R, M_R, M_T */
int pcw_ffi_fres(const float *params, const float phi[4], const float qa_dot[8], const float sigma_dot[4],
                 float eps_roll, float eps_twist, int form, float F[3]);
int pcw_ffi_joint_resistance(const float *params, const float qa_dot[8], const float sigma_dot[4],
                             float eps_roll, float eps_twist, float tau[8]);

/* non-slip */
int pcw_ffi_eq12_limits(const float *params, float lim[8]);
int pcw_ffi_eq12_check(const float *params, const float gamma[8], float margin, int *violations);
int pcw_ffi_circle_check(const float *params, const float gamma[8], float margin, float util[4],
                         int *violations);
int pcw_ffi_eq14_bound(const float *params, int wheel, float phi, const float mres[2], float out[3]);
int pcw_ffi_accel_check(const float *params, const float acc[2], float margin, int *ok);

/* distribution; scheme 0 = MTN, 1 = MIFDC, 2 = MIFDC_EQ28 */
int pcw_ffi_particular(const float *params, const float phi[4], int scheme, const float F[3], float gp[8]);
int pcw_ffi_projector(const float *params, const float phi[4], int scheme, float N[64]);
/* the redistribution algorithm alone, on given Gp, N, limits and fraction */
int pcw_ffi_redistribute(const float gp[8], const float N[64], const float t_lim[8], float reg_fraction,
                         float gamma[8], int *limited, int *flags, int *passes, float *delivered);
/* The whole distribution as the controller runs it, with the static wheel loads at phi.
 * redistribution: -1 = the parameter set's, 0 = exact, 1 = paper. t_lim (8, may be NULL): an
 * explicit box instead of the parameter set's limits (reason ACTUATOR, friction circle only if
 * circle == 1, back-off 0); circle: -1 = the parameter set's, 0 off, 1 on; backoff >= 0 overrides
 * (< 0: the parameter set's, or 0 with t_lim). limit_reason, passes may be NULL. */
int pcw_ffi_alloc(const float *params, const float phi[4], const float F[3], int scheme, int limits,
                  int redistribution, const float *t_lim, int circle, float backoff, float gamma[8],
                  int *limited, int *flags, float *delivered, float achieved[3], int *limit_reason,
                  int *passes);
/* The exact allocation alone on given J_I (8x3), Gp, F, limits (reason: 8 PCW_DIST_REASON_*, NULL =
 * actuator; circle_force NULL = 1 N) and an optional warm-start buffer of pcw_ffi_warm_size()
 * bytes (zeroed before its first use; NULL: cold). */
int pcw_ffi_warm_size(void);
int pcw_ffi_exact(const float J_I[24], const float gp[8], const float F[3], const float t_lim[8],
                  const int reason[8], int circle, const float circle_force[4], float r, float b,
                  float backoff, void *warm, float gamma[8], int *limited, int *flags, float *delivered,
                  int *limit_reason, int *passes);
/* Wheel loads with load transfer at phi for a base-frame acceleration acc (NULL: static). */
int pcw_ffi_wheel_loads(const float *params, const float phi[4], const float acc[2], float q[4]);
/* The allocation's limit set for loads q (NULL: the static Q): box, reasons, mu Q_i, circle switch. */
int pcw_ffi_nonslip_limits(const float *params, const float q[4], float t_lim[8], int reason[8],
                           float circle_force[4], int *circle);

/* trajectory and planner; request 0 = shortest, 1 = reject, 2 = stretch */
void pcw_ffi_traj_profile(float tau, float out[4]);
int pcw_ffi_traj_eval(const float start[3], const float goal[3], float duration, float t, float x[3],
                      float xd[3], float xdd[3]);
int pcw_ffi_traj_check(const float *params, int scheme, const float start[3], const float goal[3],
                       const float phi0[4], float duration, int *passed, int *fail, float *worst_util);
int pcw_ffi_topp_plan(const float *params, const float start[3], const float goal[3], const float phi0[4],
                      int *fail, int *n, float *s, float *t, float *v, float *phi, int *units, int *lp_iters);
int pcw_ffi_topp_max_points(void);
int pcw_ffi_traj_plan(const float *params, int scheme, const float start[3], const float goal[3],
                      const float phi0[4], int request, float t_request, int *outcome, float *duration,
                      int *candidates, int *iterations);

/* control step; the state lives in a caller buffer of pcw_ffi_ctrl_state_size() bytes, aligned
 * to 8 */
int pcw_ffi_ctrl_state_size(void);
int pcw_ffi_ctrl_init(void *state);
int pcw_ffi_ctrl_set_pose(void *state, const float pose[3]);
int pcw_ffi_ctrl_reset_integral(void *state);
/* ref = [x(3), xd(3), xdd(3)] world; out / iout layouts above */
int pcw_ffi_ctrl_step(void *state, const float *params, const float q[8], const float qd[8],
                      const float ref[9], int scheme, int compensation, int limits, float dt,
                      float out[PCW_FFI_CTRL_OUT_LEN], int iout[PCW_FFI_CTRL_IOUT_LEN]);
/* state readback: pose(3), integral(3) */
int pcw_ffi_ctrl_get(const void *state, float pose[3], float integral[3]);

#ifdef __cplusplus
}
#endif

#endif /* PCW_FFI_H */
