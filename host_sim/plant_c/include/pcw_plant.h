/*
 * pcw_plant.h - the plant's time step in C: rigid bodies on regularised Coulomb contacts, and
 * the four drives around it. build/host/libpcw_plant.so (host_sim/pcwsim/plant/cplant.py is the
 * Python side, pcwsim.plant.Plant(..., backend="c")).
 *
 * Host simulation code, not firmware: double precision throughout (the contact is stiff, the
 * friction slope mu Q / eps is 1.9e5 N s/m, and the oracle it is compared with is CPython's
 * doubles). Same model and the same operations in the same order as host_sim/pcwsim/plant
 * (kernel.py: closed-form arrow-matrix Schur solve; drives.py), whose README.md is the
 * documentation of the physics; tests/python/test_plant_c.py bounds the difference.
 *
 * Conventions of the project: generalised speeds nu = [vx, vy, w, phid_1..4, rhod_1..4] (B frame
 * velocity of the robot centre, yaw rate, steer and spin rates); joint vectors (torques, q, qd)
 * in the order [rho_1, phi_1, ..., rho_4, phi_4]; pose [X, Y, theta] in the world frame.
 *
 * Caller-owned structs, no heap, no globals: one pcw_plant_t per simulated robot, any number of
 * them, independent (one thread per instance at a time). Every fallible function returns a
 * pcw_status_t (firmware/base/include/pcw/pcw_status.h) and changes nothing when it fails.
 */
#ifndef PCW_PLANT_H
#define PCW_PLANT_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "pcw/pcw_status.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Bumped whenever a struct below changes layout (the ctypes mirror checks it). */
#define PCW_PLANT_API_VERSION 3

#define PCW_PLANT_NU 11
/* Floor patches (pcw_plant_set_floor): rectangles of the world with their own mu. */
#define PCW_PLANT_MAX_PATCHES 32

/* Physical parameters (pcwsim.plant.PlantParams, with its derived loads and patch radius). */
typedef struct {
    double r, b, h;            /* wheel radius, caster offset, centre to steer axis [m] */
    double beta[4];            /* steer-axis angles [rad] */
    double m_wheel, m_fork, m_base;
    double m_payload, i_payload;   /* payload mass [kg], own yaw inertia [kg m^2] */
    double p_payload[2];       /* its centre of mass in B [m] */
    double mu[4];              /* friction coefficient per wheel (friction circle mu Q) */
    double q_load[4];          /* vertical load per wheel [N] (PlantParams.q) */
    double f_o;                /* rolling friction coefficient: M_R = f_o Q r */
    double mu_o;               /* turning resistance: M_T = mu_o Q p */
    double p_patch;            /* contact-patch mean radius p [m] */
    double eps_slip, eps_roll, eps_turn;   /* regularisation speeds [m/s, rad/s, rad/s] */
    double slip_threshold;     /* |slip velocity| [m/s] that truth reports as slipping */
    /* load transfer (pcwsim.plant README "Loads"): heights of the centres of mass [m] of the
     * base links, forks and payload (the wheels' is r), and the loads' time constant [s] */
    double z_base, z_fork, z_payload;
    double load_tau;
    double dt;                 /* time step [s] */
    uint32_t max_iter;         /* IRLS iterations per step, >= 1 */
    uint32_t load_transfer;    /* 1: the loads follow the bodies' accelerations (q_load is the
                                * start); 0: q_load stays */
    double tol;                /* IRLS stop: every weight moved by less than tol of itself */
} pcw_plant_params_t;

typedef struct {
    double x0, y0, x1, y1;     /* world rectangle [m], x0 < x1, y0 < y1 */
    double mu;
} pcw_plant_patch_t;

/* The state of one plant. Fields are readable; change them only through the functions. */
typedef struct {
    pcw_plant_params_t prm;
    /* constants of the bodies (pcw_plant_init; kernel.py's names) */
    double cb[4], sb[4], psx[4], psy[4];
    double mt, s1, s2, dphi, ispin, pcx, pcy, iw0;
    /* ground: per-wheel mu in force (base value or floor patch), Coulomb magnitudes */
    double mu_base[4];
    double mu[4];
    double q[4];               /* vertical loads now [N] */
    double q_static[4];        /* the loads a placed robot starts from (static or explicit) */
    double q_step[4];          /* the loads the last step's contacts used */
    bool transfer;             /* the loads follow the load transfer */
    double load_lag;           /* dt / load_tau, at most 1 */
    double m_links, clx, cly, m_all;   /* load transfer: base links' mass and centroid, total */
    double kmax_c[4], kmax_r[4], kmax_t[4];
    double e2c, e2r, e2t;
    uint32_t n_patches;
    pcw_plant_patch_t patch[PCW_PLANT_MAX_PATCHES];
    /* state */
    double t;
    double x, y, th;
    double phi[4], rho[4];
    double nu[PCW_PLANT_NU];
    /* trigonometry of the steer angles and the contact points in B */
    double cs[4], sn[4], cp[4], sp[4], pwx[4], pwy[4];
    /* IRLS weights for the next step (warm start) */
    double kc[4], kr[4], kt[4];
    /* last step: the weights of its final solve and its dissipative velocities */
    bool has_last;
    double lkc[4], lkr[4], lkt[4];
    double lz[4][4];           /* per wheel: slip x, slip y (B), spin rate, yaw rate vs ground */
    double work_diss, work_motor;
    double gamma[8];           /* torques of the last step, joint order */
    uint32_t n_iter;           /* IRLS iterations of the last step */
    uint64_t n_steps;
} pcw_plant_t;

/* Ground truth after the last step (pcwsim.plant.Plant.truth(), key for key). */
typedef struct {
    double t;
    double pose[3], twist[3], twist_world[3];
    double q[8], qd[8], gamma[8];
    double slip_long[4], slip_lat[4], slip_speed[4];
    double slipping[4];                 /* 1.0 or 0.0 */
    double contact_force[8];            /* (4, 2): B components per wheel */
    double contact_force_wheel[8];      /* (4, 2): along [u_i, n_i] */
    double friction_ratio[4];
    double wheel_load[4];               /* vertical load per wheel of the last step [N] */
    double internal_pairs[6];           /* pairs 1-2, 1-3, 1-4, 2-3, 2-4, 3-4 */
    double internal_norm;
    double m_roll[4], m_turn[4];
    double energy, work_motor, work_diss;
    double iterations;
    double mu[4];                       /* friction coefficient in force per wheel */
} pcw_plant_truth_t;

size_t pcw_plant_sizeof(void);
size_t pcw_plant_truth_sizeof(void);
size_t pcw_plant_params_sizeof(void);
int pcw_plant_api_version(void);

/* Check the parameters (positive lengths, masses, eps, dt; mu, loads >= 0; finite) and set up
 * the bodies; the robot is at rest at the origin with phi = 0. */
pcw_status_t pcw_plant_init(pcw_plant_t *p, const pcw_plant_params_t *prm);

/* Place the robot: pose, steer angles, spin angles, generalised speeds (11), time. Clears the
 * energy account and the last step; the loads start from q_static. */
pcw_status_t pcw_plant_reset(pcw_plant_t *p, const double pose[3], const double phi[4],
                             const double rho[4], const double nu[PCW_PLANT_NU], double t);

/* Base friction coefficient and vertical load per wheel, mid-run allowed (the motion is kept;
 * the IRLS warm start is recomputed under the new law, as Plant.set_ground does). q_load NULL
 * keeps the current loads; explicit loads replace them and stop the load transfer. */
pcw_status_t pcw_plant_set_ground(pcw_plant_t *p, const double mu[4], const double q_load[4]);

/* Floor patches: while a wheel's contact point (world) is inside a patch, the patch's mu
 * replaces that wheel's base mu (the last matching patch wins). Evaluated at the start of every
 * step; a change of mu acts like pcw_plant_set_ground. n = 0 removes the floor. */
pcw_status_t pcw_plant_set_floor(pcw_plant_t *p, const pcw_plant_patch_t *patches, uint32_t n);

/* One step dt under joint torques gamma (8, joint order). */
pcw_status_t pcw_plant_step(pcw_plant_t *p, const double gamma[8]);

/* n steps under constant torques (the loop of Plant.advance without a record callback). */
pcw_status_t pcw_plant_advance(pcw_plant_t *p, const double gamma[8], uint32_t n);

/* Kinetic energy at the current state [J]. */
double pcw_plant_energy(const pcw_plant_t *p);

pcw_status_t pcw_plant_truth(const pcw_plant_t *p, pcw_plant_truth_t *out);

/* ----- drives (pcwsim.plant.Drives) ------------------------------------------------------- */

#define PCW_DRIVE_STATUS_OK 0u
#define PCW_DRIVE_STATUS_DISABLED 1u
#define PCW_DRIVE_STATUS_FAULT 2u

typedef struct {
    double roll_limit, steer_limit;    /* actuator limits [N m] */
    double timeout_s;                  /* drive watchdog */
    double angle_res, vel_res;         /* encoder resolutions (the CAN signals' scales) */
    double angle_range, vel_range;     /* and ranges (clip) */
    double noise_angle, noise_roll_vel, noise_steer_vel;   /* Gaussian sigma, 0 = none */
    double bias_angle[4], bias_roll_vel[4], bias_steer_vel[4];   /* constant offsets per drive */
    uint64_t seed;
} pcw_drives_cfg_t;

typedef struct {
    pcw_drives_cfg_t cfg;
    double limit[8];
    double cmd[8];             /* saturated commands, joint order */
    double t_cmd[4];           /* plant time of each drive's last command (-inf: never) */
    uint8_t fault[4];          /* injected faults: zero torque, status FAULT */
    uint8_t pad_[4];
    uint64_t n_saturated;      /* clipped command values */
    uint64_t rng[4];           /* xoshiro256** state */
    bool has_spare;            /* Box-Muller's second normal */
    double spare;
} pcw_drives_t;

/* Encoder readings as the CAN signals carry them. */
typedef struct {
    double steer_angle[4], roll_vel[4], steer_vel[4];
    uint32_t status[4];
} pcw_drives_meas_t;

size_t pcw_drives_sizeof(void);
size_t pcw_drives_meas_sizeof(void);

pcw_status_t pcw_drives_init(pcw_drives_t *d, const pcw_drives_cfg_t *cfg);
/* Forget every command: the drives start disabled. */
void pcw_drives_reset(pcw_drives_t *d);
/* Command the drives of the wheels in wheel_mask (bit i = wheel i) at the plant's time: the two
 * joints of each such wheel are taken from gamma (8), saturated and held. Non-finite: ERR_NONFINITE,
 * nothing applied. */
pcw_status_t pcw_drives_command(pcw_drives_t *d, const pcw_plant_t *p, const double gamma[8],
                                uint32_t wheel_mask);
/* Torques the motors produce at time t (8). */
void pcw_drives_torque(const pcw_drives_t *d, double t, double out[8]);
/* n plant steps under the drives' torques, the watchdog checked at every step. */
pcw_status_t pcw_drives_advance(const pcw_drives_t *d, pcw_plant_t *p, uint32_t n);
/* Encoder readings now: true value + bias + noise (drawn from the drives' generator, then
 * quantised, clipped). */
pcw_status_t pcw_drives_measure(pcw_drives_t *d, const pcw_plant_t *p, pcw_drives_meas_t *out);
/* One standard normal draw from the drives' generator (tests of the noise). */
double pcw_drives_normal(pcw_drives_t *d);

#ifdef __cplusplus
}
#endif

#endif /* PCW_PLANT_H */
