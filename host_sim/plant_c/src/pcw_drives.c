/*
 * pcw_drives.c - the four motor drives around one plant: saturation, watchdog, encoders.
 *
 * A transcription of host_sim/pcwsim/plant/drives.py (same rules, same order of operations).
 * The only part that cannot match it draw for draw is the encoder noise: numpy's generator is
 * not reproducible in C, so this file has its own seeded one (xoshiro256** seeded through
 * splitmix64, normals by Box-Muller): same distribution, reproducible per seed, different draws.
 */
#include <math.h>
#include <string.h>

#include "pcw_plant.h"

#define WATCHDOG_SLACK_S 1e-9 /* a command exactly timeout_s old still counts (float time) */
#define PI 3.141592653589793    /* math.pi */

size_t pcw_drives_sizeof(void)
{
    return sizeof(pcw_drives_t);
}

size_t pcw_drives_meas_sizeof(void)
{
    return sizeof(pcw_drives_meas_t);
}

static uint64_t splitmix64(uint64_t *x)
{
    uint64_t z = (*x += 0x9E3779B97F4A7C15u);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9u;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBu;
    return z ^ (z >> 31);
}

static uint64_t rotl(uint64_t v, int k)
{
    return (v << k) | (v >> (64 - k));
}

static uint64_t next_u64(uint64_t s[4])
{
    const uint64_t out = rotl(s[1] * 5u, 7) * 9u;
    const uint64_t t = s[1] << 17;
    s[2] ^= s[0];
    s[3] ^= s[1];
    s[1] ^= s[2];
    s[0] ^= s[3];
    s[2] ^= t;
    s[3] = rotl(s[3], 45);
    return out;
}

/* Uniform in [0, 1) with 53 random bits. */
static double uniform(uint64_t s[4])
{
    return (double)(next_u64(s) >> 11) * 0x1.0p-53;
}

double pcw_drives_normal(pcw_drives_t *d)
{
    if (d->has_spare) {
        d->has_spare = false;
        return d->spare;
    }
    const double u1 = 1.0 - uniform(d->rng); /* (0, 1]: log is finite */
    const double u2 = uniform(d->rng);
    const double rad = sqrt(-2.0 * log(u1));
    const double ang = 6.283185307179586 * u2;
    d->spare = rad * sin(ang);
    d->has_spare = true;
    return rad * cos(ang);
}

pcw_status_t pcw_drives_init(pcw_drives_t *d, const pcw_drives_cfg_t *cfg)
{
    if (d == NULL || cfg == NULL) {
        return PCW_ERR_ARG;
    }
    const double v[] = {cfg->roll_limit, cfg->steer_limit, cfg->timeout_s, cfg->angle_res,
                        cfg->vel_res, cfg->angle_range, cfg->vel_range, cfg->noise_angle,
                        cfg->noise_roll_vel, cfg->noise_steer_vel};
    for (size_t i = 0; i < sizeof v / sizeof v[0]; ++i) {
        if (!isfinite(v[i])) {
            return PCW_ERR_NONFINITE;
        }
    }
    for (size_t i = 0; i < 4u; ++i) {
        if (!isfinite(cfg->bias_angle[i]) || !isfinite(cfg->bias_roll_vel[i]) ||
            !isfinite(cfg->bias_steer_vel[i])) {
            return PCW_ERR_NONFINITE;
        }
    }
    if (!(cfg->roll_limit > 0.0 && cfg->steer_limit > 0.0 && cfg->timeout_s > 0.0 &&
          cfg->angle_res > 0.0 && cfg->vel_res > 0.0 && cfg->angle_range > 0.0 &&
          cfg->vel_range > 0.0 && cfg->noise_angle >= 0.0 && cfg->noise_roll_vel >= 0.0 &&
          cfg->noise_steer_vel >= 0.0)) {
        return PCW_ERR_RANGE;
    }
    memset(d, 0, sizeof *d);
    d->cfg = *cfg;
    for (size_t i = 0; i < 4u; ++i) {
        d->limit[2 * i] = cfg->roll_limit;
        d->limit[2 * i + 1] = cfg->steer_limit;
    }
    uint64_t x = cfg->seed;
    for (size_t i = 0; i < 4u; ++i) {
        d->rng[i] = splitmix64(&x);
    }
    pcw_drives_reset(d);
    return PCW_OK;
}

void pcw_drives_reset(pcw_drives_t *d)
{
    memset(d->cmd, 0, sizeof d->cmd);
    for (size_t i = 0; i < 4u; ++i) {
        d->t_cmd[i] = -INFINITY;
    }
    d->n_saturated = 0u;
}

pcw_status_t pcw_drives_command(pcw_drives_t *d, const pcw_plant_t *p, const double gamma[8],
                                uint32_t wheel_mask)
{
    if (d == NULL || p == NULL || gamma == NULL || wheel_mask > 0xFu) {
        return PCW_ERR_ARG;
    }
    for (size_t j = 0; j < 8u; ++j) {
        if (!isfinite(gamma[j])) {
            return PCW_ERR_NONFINITE;
        }
    }
    for (size_t i = 0; i < 4u; ++i) {
        if ((wheel_mask & (1u << i)) == 0u) {
            continue;
        }
        for (size_t j = 2 * i; j < 2 * i + 2; ++j) {
            const double lim = d->limit[j];
            const double sat = gamma[j] < -lim ? -lim : (gamma[j] > lim ? lim : gamma[j]);
            if (sat != gamma[j]) {
                d->n_saturated += 1u;
            }
            d->cmd[j] = sat;
        }
        d->t_cmd[i] = p->t;
    }
    return PCW_OK;
}

void pcw_drives_torque(const pcw_drives_t *d, double t, double out[8])
{
    for (size_t i = 0; i < 4u; ++i) {
        const bool on = (t - d->t_cmd[i]) <= d->cfg.timeout_s + WATCHDOG_SLACK_S &&
                        d->fault[i] == 0u;
        const double k = on ? 1.0 : 0.0;
        out[2 * i] = d->cmd[2 * i] * k;
        out[2 * i + 1] = d->cmd[2 * i + 1] * k;
    }
}

/* The earliest watchdog expiry at or after t (drives.py: torques change only there). */
static double next_expiry(const double expiry[4], double t)
{
    double e = INFINITY;
    for (size_t i = 0; i < 4u; ++i) {
        if (expiry[i] >= t && expiry[i] < e) {
            e = expiry[i];
        }
    }
    return e;
}

pcw_status_t pcw_drives_advance(const pcw_drives_t *d, pcw_plant_t *p, uint32_t n)
{
    if (d == NULL || p == NULL) {
        return PCW_ERR_ARG;
    }
    double expiry[4];
    for (size_t i = 0; i < 4u; ++i) {
        expiry[i] = d->t_cmd[i] + d->cfg.timeout_s + WATCHDOG_SLACK_S;
    }
    double gamma[8];
    pcw_drives_torque(d, p->t, gamma);
    double next = next_expiry(expiry, p->t);
    for (uint32_t k = 0; k < n; ++k) {
        if (p->t > next) {
            pcw_drives_torque(d, p->t, gamma);
            next = next_expiry(expiry, p->t);
        }
        const pcw_status_t st = pcw_plant_step(p, gamma);
        if (st != PCW_OK) {
            return st;
        }
    }
    return PCW_OK;
}

/* drives.wrap_angle: to (-pi, pi], as numpy's mod (result with the divisor's sign). */
static double wrap_angle(double a)
{
    const double two_pi = 2.0 * PI;
    double m = fmod(a + PI, two_pi);
    if (m < 0.0) {
        m += two_pi;
    }
    double w = m - PI;
    if (w <= -PI) {
        w += two_pi;
    }
    return w;
}

/* drives.quantise: nearest multiple of step (ties to even, as numpy.round), clipped. */
static double quantise(double x, double step, double range)
{
    const double q = rint(x / step) * step;
    return q < -range ? -range : (q > range ? range : q);
}

static void add_bias(double x[4], const double bias[4])
{
    if (bias[0] != 0.0 || bias[1] != 0.0 || bias[2] != 0.0 || bias[3] != 0.0) {
        for (size_t i = 0; i < 4u; ++i) {
            x[i] = x[i] + bias[i];
        }
    }
}

pcw_status_t pcw_drives_measure(pcw_drives_t *d, const pcw_plant_t *p, pcw_drives_meas_t *out)
{
    if (d == NULL || p == NULL || out == NULL) {
        return PCW_ERR_ARG;
    }
    double phi[4], rho_d[4], phi_d[4];
    for (size_t i = 0; i < 4u; ++i) {
        phi[i] = p->phi[i];
        rho_d[i] = p->nu[7 + i];
        phi_d[i] = p->nu[3 + i];
    }
    /* biases, then noise; as drives.py, each group only when set (adding 0.0 to -0.0 would
     * change its sign bit) and the draws in its order: 4 angles, 4 roll rates, 4 steer rates */
    add_bias(phi, d->cfg.bias_angle);
    add_bias(rho_d, d->cfg.bias_roll_vel);
    add_bias(phi_d, d->cfg.bias_steer_vel);
    if (d->cfg.noise_angle > 0.0) {
        for (size_t i = 0; i < 4u; ++i) {
            phi[i] = phi[i] + d->cfg.noise_angle * pcw_drives_normal(d);
        }
    }
    if (d->cfg.noise_roll_vel > 0.0) {
        for (size_t i = 0; i < 4u; ++i) {
            rho_d[i] = rho_d[i] + d->cfg.noise_roll_vel * pcw_drives_normal(d);
        }
    }
    if (d->cfg.noise_steer_vel > 0.0) {
        for (size_t i = 0; i < 4u; ++i) {
            phi_d[i] = phi_d[i] + d->cfg.noise_steer_vel * pcw_drives_normal(d);
        }
    }
    for (size_t i = 0; i < 4u; ++i) {
        out->steer_angle[i] = quantise(wrap_angle(phi[i]), d->cfg.angle_res, d->cfg.angle_range);
        out->roll_vel[i] = quantise(rho_d[i], d->cfg.vel_res, d->cfg.vel_range);
        out->steer_vel[i] = quantise(phi_d[i], d->cfg.vel_res, d->cfg.vel_range);
        const bool on = (p->t - d->t_cmd[i]) <= d->cfg.timeout_s + WATCHDOG_SLACK_S;
        out->status[i] = d->fault[i] != 0u ? PCW_DRIVE_STATUS_FAULT
                         : (on ? PCW_DRIVE_STATUS_OK : PCW_DRIVE_STATUS_DISABLED);
    }
    return PCW_OK;
}
