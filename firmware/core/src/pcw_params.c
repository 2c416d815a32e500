/* pcw_params.c - defaults, whole-set validation and the descriptor table. */
#include "pcw/pcw_params.h"

#include <math.h>
#include <stddef.h>
#include <string.h>

#include "pcw/pcw_ground.h"

#define PCW_PI_F 3.14159265358979f
#define DEG(x) ((x) * (PCW_PI_F / 180.0f))

void pcw_params_default(pcw_params_t *p)
{
    if (p == NULL) {
        return;
    }
    memset(p, 0, sizeof(*p));
    p->r = 0.055f;
    p->b = 0.020f;
    p->h = 0.219f;
    p->beta[0] = DEG(45.0f);
    p->beta[1] = DEG(135.0f);
    p->beta[2] = DEG(225.0f);
    p->beta[3] = DEG(315.0f);
    p->m_wheel = 0.65f;
    p->m_fork = 2.0f;
    p->m_base = 29.0f;
    p->payload_mass = 0.0f;
    p->payload_izz = 0.0f;
    p->g = 9.81f;
    p->f_o = 0.06f;
    p->mu_o = 0.4f;
    p->mu = 0.6f;
    p->patch_a = 0.027f;
    p->patch_b = 0.021f;
    p->tau_roll_max = 20.0f;
    p->tau_steer_max = 10.0f;
    p->reg_fraction = 0.9f;
    for (size_t i = 0; i < 3; i++) {
        p->kp[i] = 100.0f;
        p->kv[i] = 20.0f;
        p->ki[i] = 200.0f;
        p->int_limit[i] = 0.01f;
    }
    p->eps_roll = 0.5f;
    p->eps_twist = 0.01f;
    p->slip_threshold = 0.02f;
    p->plan_margin = 0.8f;
    p->plan_t_max = 120.0f;
    p->eq28_tol = 1.0e-4f;
    p->redistribution = 0.0f;
    p->friction_circle = 0.0f;
    p->com_height = 0.15f;
    p->payload_com_height = 0.40f;
    p->load_transfer = 1.0f;
    p->alloc_backoff = 0.01f;
    p->plan_mode = 0.0f;
    p->plan_jerk = 40.0f;
}

/* One row per float field; the index into this table is the public parameter index. */
typedef struct {
    const char *name;
    const char *unit;
    size_t offset;
    float min;
    float max;
    float def;
    const char *range_reason;
} param_row_t;

#define ROW(field, nm, unit, lo, hi, dflt) \
    { nm, unit, offsetof(pcw_params_t, field), lo, hi, dflt, nm ": not finite or outside its range" }

static const param_row_t k_rows[] = {
    ROW(r, "r", "m", 0.01f, 0.5f, 0.055f),
    ROW(b, "b", "m", 0.001f, 0.2f, 0.020f),
    ROW(h, "h", "m", 0.05f, 2.0f, 0.219f),
    ROW(beta[0], "beta1", "rad", -6.2832f, 6.2832f, DEG(45.0f)),
    ROW(beta[1], "beta2", "rad", -6.2832f, 6.2832f, DEG(135.0f)),
    ROW(beta[2], "beta3", "rad", -6.2832f, 6.2832f, DEG(225.0f)),
    ROW(beta[3], "beta4", "rad", -6.2832f, 6.2832f, DEG(315.0f)),
    ROW(m_wheel, "m_wheel", "kg", 0.01f, 50.0f, 0.65f),
    ROW(m_fork, "m_fork", "kg", 0.0f, 50.0f, 2.0f),
    ROW(m_base, "m_base", "kg", 0.1f, 500.0f, 29.0f),
    ROW(payload_mass, "payload_mass", "kg", 0.0f, 200.0f, 0.0f),
    ROW(payload_izz, "payload_izz", "kg m^2", 0.0f, 100.0f, 0.0f),
    ROW(g, "g", "m/s^2", 1.0f, 20.0f, 9.81f),
    ROW(f_o, "f_o", "-", 0.0f, 0.5f, 0.06f),
    ROW(mu_o, "mu_o", "-", 0.0f, 2.0f, 0.4f),
    ROW(mu, "mu", "-", 0.05f, 2.0f, 0.6f),
    ROW(patch_a, "patch_a", "m", 1.0e-4f, 0.2f, 0.027f),
    ROW(patch_b, "patch_b", "m", 1.0e-4f, 0.2f, 0.021f),
    ROW(tau_roll_max, "tau_roll_max", "N m", 0.1f, 200.0f, 20.0f),
    ROW(tau_steer_max, "tau_steer_max", "N m", 0.1f, 200.0f, 10.0f),
    ROW(reg_fraction, "reg_fraction", "-", 0.05f, 0.99f, 0.9f),
    ROW(kp[0], "kp_x", "1/s^2", 0.0f, 1.0e4f, 100.0f),
    ROW(kp[1], "kp_y", "1/s^2", 0.0f, 1.0e4f, 100.0f),
    ROW(kp[2], "kp_theta", "1/s^2", 0.0f, 1.0e4f, 100.0f),
    ROW(kv[0], "kv_x", "1/s", 0.0f, 1.0e3f, 20.0f),
    ROW(kv[1], "kv_y", "1/s", 0.0f, 1.0e3f, 20.0f),
    ROW(kv[2], "kv_theta", "1/s", 0.0f, 1.0e3f, 20.0f),
    ROW(ki[0], "ki_x", "1/s^3", 0.0f, 1.0e5f, 200.0f),
    ROW(ki[1], "ki_y", "1/s^3", 0.0f, 1.0e5f, 200.0f),
    ROW(ki[2], "ki_theta", "1/s^3", 0.0f, 1.0e5f, 200.0f),
    ROW(int_limit[0], "int_limit_x", "m s", 0.0f, 10.0f, 0.01f),
    ROW(int_limit[1], "int_limit_y", "m s", 0.0f, 10.0f, 0.01f),
    ROW(int_limit[2], "int_limit_theta", "rad s", 0.0f, 10.0f, 0.01f),
    ROW(eps_roll, "eps_roll", "rad/s", 1.0e-4f, 100.0f, 0.5f),
    ROW(eps_twist, "eps_twist", "rad/s", 1.0e-4f, 100.0f, 0.01f),
    ROW(slip_threshold, "slip_threshold", "m/s", 1.0e-4f, 10.0f, 0.02f),
    ROW(plan_margin, "plan_margin", "-", 0.05f, 1.0f, 0.8f),
    ROW(plan_t_max, "plan_t_max", "s", 0.5f, 3600.0f, 120.0f),
    ROW(eq28_tol, "eq28_tol", "-", 1.0e-7f, 0.1f, 1.0e-4f),
    ROW(redistribution, "redistribution", "-", 0.0f, 1.0f, 0.0f),
    ROW(friction_circle, "friction_circle", "-", 0.0f, 1.0f, 0.0f),
    ROW(com_height, "com_height", "m", 0.0f, 2.0f, 0.15f),
    ROW(payload_com_height, "payload_com_height", "m", 0.0f, 3.0f, 0.40f),
    ROW(load_transfer, "load_transfer", "-", 0.0f, 1.0f, 1.0f),
    ROW(alloc_backoff, "alloc_backoff", "-", 0.0f, 0.5f, 0.01f),
    ROW(plan_mode, "plan_mode", "-", 0.0f, 1.0f, 0.0f),
    ROW(plan_jerk, "plan_jerk", "m/s^3", 0.5f, 1000.0f, 40.0f),
};

#define N_ROWS (sizeof(k_rows) / sizeof(k_rows[0]))

/* Every float of the struct is in the table exactly once. */
_Static_assert(sizeof(pcw_params_t) == sizeof(k_rows) / sizeof(k_rows[0]) * sizeof(float),
               "pcw_params_t fields and the descriptor table disagree");

static float row_value(const pcw_params_t *p, const param_row_t *row)
{
    float v;
    memcpy(&v, (const unsigned char *)p + row->offset, sizeof(v));
    return v;
}

size_t pcw_params_count(void)
{
    return N_ROWS;
}

bool pcw_params_is_live(size_t index)
{
    return index < N_ROWS && (k_rows[index].offset == offsetof(pcw_params_t, tau_roll_max) ||
                              k_rows[index].offset == offsetof(pcw_params_t, tau_steer_max));
}

pcw_status_t pcw_params_describe(size_t index, pcw_param_desc_t *out)
{
    if (out == NULL || index >= N_ROWS) {
        return PCW_ERR_ARG;
    }
    out->name = k_rows[index].name;
    out->unit = k_rows[index].unit;
    out->min = k_rows[index].min;
    out->max = k_rows[index].max;
    out->def = k_rows[index].def;
    return PCW_OK;
}

pcw_status_t pcw_params_find(const char *name, size_t *index)
{
    if (name == NULL || index == NULL) {
        return PCW_ERR_ARG;
    }
    for (size_t i = 0; i < N_ROWS; i++) {
        if (strcmp(name, k_rows[i].name) == 0) {
            *index = i;
            return PCW_OK;
        }
    }
    return PCW_ERR_ARG;
}

pcw_status_t pcw_params_get(const pcw_params_t *p, size_t index, float *value)
{
    if (p == NULL || value == NULL || index >= N_ROWS) {
        return PCW_ERR_ARG;
    }
    *value = row_value(p, &k_rows[index]);
    return PCW_OK;
}

pcw_status_t pcw_params_set(pcw_params_t *p, size_t index, float value)
{
    if (p == NULL || index >= N_ROWS) {
        return PCW_ERR_ARG;
    }
    if (!isfinite(value)) {
        return PCW_ERR_NONFINITE;
    }
    if (value < k_rows[index].min || value > k_rows[index].max) {
        return PCW_ERR_RANGE;
    }
    memcpy((unsigned char *)p + k_rows[index].offset, &value, sizeof(value));
    return PCW_OK;
}

static pcw_status_t fail(const char **reason, const char *why)
{
    if (reason != NULL) {
        *reason = why;
    }
    return PCW_ERR_INVALID_PARAMS;
}

pcw_status_t pcw_params_validate(const pcw_params_t *p, const char **reason)
{
    if (reason != NULL) {
        *reason = "ok";
    }
    if (p == NULL) {
        if (reason != NULL) {
            *reason = "NULL parameter set";
        }
        return PCW_ERR_ARG;
    }
    for (size_t i = 0; i < N_ROWS; i++) {
        const float v = row_value(p, &k_rows[i]);
        /* written so that NaN fails too */
        if (!(v >= k_rows[i].min && v <= k_rows[i].max)) {
            return fail(reason, k_rows[i].range_reason);
        }
    }
    if (!(p->b < 0.5f * p->h)) {
        return fail(reason, "b: caster offset must be less than h / 2");
    }
    /* Steering axes at least 2 b apart: the wheels' swept circles must not overlap. */
    for (size_t i = 0; i < 4; i++) {
        for (size_t j = i + 1; j < 4; j++) {
            const float dx = p->h * (cosf(p->beta[i]) - cosf(p->beta[j]));
            const float dy = p->h * (sinf(p->beta[i]) - sinf(p->beta[j]));
            if (!(sqrtf(dx * dx + dy * dy) > 2.0f * p->b)) {
                return fail(reason, "beta: steering axes closer than 2 b (wheels would collide)");
            }
        }
    }
    for (size_t i = 0; i < 3; i++) {
        /* Routh-Hurwitz of s^3 + kv s^2 + kp s + ki: kv kp > ki (strictly, when ki > 0) */
        if (p->ki[i] > 0.0f && !(p->kv[i] * p->kp[i] > p->ki[i])) {
            return fail(reason, "ki: integral gain must be below kp * kv (closed loop unstable)");
        }
        if (p->kp[i] > 0.0f && !(p->kv[i] > 0.0f)) {
            return fail(reason, "kv: a position gain needs a positive velocity gain");
        }
    }
    if (!(pcw_params_wheel_load(p) > 0.0f)) {
        return fail(reason, "Q: wheel load not positive");
    }
    /* switches: exactly 0 or 1 */
    if (!(p->redistribution == 0.0f || p->redistribution == 1.0f)) {
        return fail(reason, "redistribution: 0 (exact) or 1 (paper)");
    }
    if (!(p->friction_circle == 0.0f || p->friction_circle == 1.0f)) {
        return fail(reason, "friction_circle: 0 or 1");
    }
    if (!(p->load_transfer == 0.0f || p->load_transfer == 1.0f)) {
        return fail(reason, "load_transfer: 0 or 1");
    }
    if (!(p->plan_mode == 0.0f || p->plan_mode == 1.0f)) {
        return fail(reason, "plan_mode: 0 (septic) or 1 (time-optimal)");
    }
    return PCW_OK;
}

float pcw_params_wheel_load(const pcw_params_t *p)
{
    return (p->m_wheel + p->m_fork + p->m_base) * p->g + 0.25f * p->payload_mass * p->g;
}

float pcw_params_patch_radius(const pcw_params_t *p)
{
    float r = 0.0f;
    (void)pcw_ground_patch_radius(p->patch_a, p->patch_b, &r);
    return r;
}

float pcw_params_total_mass(const pcw_params_t *p)
{
    return 4.0f * (p->m_wheel + p->m_fork + p->m_base) + p->payload_mass;
}

float pcw_params_mass_height(const pcw_params_t *p)
{
    return 4.0f * (p->m_wheel + p->m_fork + p->m_base) * p->com_height +
           p->payload_mass * p->payload_com_height;
}

void pcw_params_torque_limits(const pcw_params_t *p, float t_lim[8])
{
    const float q = pcw_params_wheel_load(p);
    const float roll = fminf(p->tau_roll_max, p->mu * q * p->r);
    const float steer = fminf(p->tau_steer_max, p->mu * q * p->b);
    for (size_t i = 0; i < 4; i++) {
        t_lim[2 * i] = roll;
        t_lim[2 * i + 1] = steer;
    }
}
