/* pcw_ground.c - rolling and turning resistance and their operational wrench, MATH.md §4. */
#include "pcw/pcw_ground.h"

#include <math.h>
#include <string.h>

#include "pcw/pcw_mat.h"

pcw_status_t pcw_ground_patch_radius(float a, float b, float *p)
{
    if (p == NULL) {
        return PCW_ERR_ARG;
    }
    if (!pcw_isfinite_n(&a, 1) || !pcw_isfinite_n(&b, 1)) {
        return PCW_ERR_NONFINITE;
    }
    if (!(a > 0.0f) || !(b > 0.0f)) {
        return PCW_ERR_RANGE;
    }
    /* Mean distance of a uniform a x b rectangle's points from its centre. */
    const float d = sqrtf(a * a + b * b);
    *p = (2.0f * d + (a * a / b) * logf((b + d) / a) + (b * b / a) * logf((a + d) / b)) / 12.0f;
    return PCW_OK;
}

pcw_status_t pcw_ground_wheel_loads(const pcw_params_t *p, const pcw_kin_t *k, const float acc[2],
                                    float q[4])
{
    if (p == NULL || k == NULL || q == NULL) {
        return PCW_ERR_ARG;
    }
    float ax = 0.0f, ay = 0.0f;
    if (acc != NULL && p->load_transfer != 0.0f) {
        if (!pcw_isfinite_n(acc, 2)) {
            return PCW_ERR_NONFINITE;
        }
        ax = acc[0];
        ay = acc[1];
        /* beyond mu g the wheels slide: the centre accelerates at what friction gives, and the
         * loads follow that (a commanded acceleration the robot cannot have, e.g. the feedback
         * of a move beyond its limits, must not unload wheels it does not unload) */
        const float a2 = ax * ax + ay * ay, amax = p->mu * p->g;
        if (a2 > amax * amax) {
            const float sc = amax / sqrtf(a2);
            ax *= sc;
            ay *= sc;
        }
    }
    const float w = pcw_params_total_mass(p) * p->g;
    const float mz = pcw_params_mass_height(p);
    /* Q_i = c0 + c1 x_i + c2 y_i with (sum [1 x y]^T [1 x y]) c = [W, -mz ax, -mz ay] */
    pcw_mat3_t m = {{{0.0f, 0.0f, 0.0f}, {0.0f, 0.0f, 0.0f}, {0.0f, 0.0f, 0.0f}}};
    for (size_t i = 0; i < 4; i++) {
        const float v[3] = {1.0f, k->pc[i][0], k->pc[i][1]};
        for (size_t a = 0; a < 3; a++) {
            for (size_t b = 0; b < 3; b++) {
                m.m[a][b] += v[a] * v[b];
            }
        }
    }
    pcw_mat3_t l;
    pcw_status_t st = pcw_mat3_chol(&m, PCW_MAT_CHOL_RTOL, &l);
    if (st != PCW_OK) {
        return st;
    }
    const pcw_vec3_t rhs = {{w, -mz * ax, -mz * ay}};
    pcw_vec3_t c;
    pcw_mat3_chol_solve(&l, &rhs, &c);
    const float q_min = 0.0025f * w;
    for (size_t i = 0; i < 4; i++) {
        const float qi = c.v[0] + c.v[1] * k->pc[i][0] + c.v[2] * k->pc[i][1];
        q[i] = qi > q_min ? qi : q_min;
    }
    return PCW_OK;
}

pcw_status_t pcw_ground_coeffs(const pcw_params_t *p, pcw_ground_coeffs_t *out)
{
    if (p == NULL || out == NULL) {
        return PCW_ERR_ARG;
    }
    float pr = 0.0f;
    pcw_status_t st = pcw_ground_patch_radius(p->patch_a, p->patch_b, &pr);
    if (st != PCW_OK) {
        return st;
    }
    const float q = pcw_params_wheel_load(p);
    out->q = q;
    out->p = pr;
    out->f_r = p->f_o * q;
    out->m_r = p->f_o * q * p->r;
    out->m_t = p->mu_o * q * pr;
    return PCW_OK;
}

/* tanh(x) within 1.00e-7 (1.7 ulp) of the exact value, measured over [0, 10] in float32
 * (coefficients and the measurement: scripts/fit_core_kernels.py; test_ground checks 1.2e-7): an
 * odd polynomial of degree 11 below 0.55, above it 1 - 2e / (1 + e) with e = exp(-2|x|) =
 * 2^(k + f), |f| <= 1/2, 2^f a polynomial of degree 6 and 2^k put into the exponent bits; 1 from
 * 9 on (tanh(9) rounds to 1). About 22 instructions on the Cortex-M4 (newlib's tanhf: about 62).
 * NaN stays NaN. */
static float tanh_kernel(float x)
{
    const float a = fabsf(x);
    float t;
    if (a < 0.55f) {
        const float a2 = a * a;
        t = a + a * a2 *
                    (-0x1.555554p-2f +
                     a2 * (0x1.110fecp-3f + a2 * (-0x1.b9a072p-5f + a2 * (0x1.5d23acp-6f + a2 * -0x1.b13fp-8f))));
    } else if (a < 9.0f) {
        const float shifter = 0x1.8p+23f;
        const float y = a * -0x1.715476p+1f; /* -2 / ln 2: e = 2^y */
        const float kf = (y + shifter) - shifter;
        const float f = y - kf; /* exact (Sterbenz): |y| > 1.5 */
        const float p2f = 1.0f + f * (0x1.62e43p-1f +
                                      f * (0x1.ebfbep-3f +
                                           f * (0x1.c6aedp-5f +
                                                f * (0x1.3b29aap-7f + f * (0x1.5f47b6p-10f + f * 0x1.448f26p-13f)))));
        uint32_t bits;
        memcpy(&bits, &p2f, sizeof(bits));
        bits += (uint32_t)(int32_t)kf << 23; /* times 2^k, k in [-26, -2]: stays normal */
        float e;
        memcpy(&e, &bits, sizeof(e));
        t = 1.0f - (e + e) / (1.0f + e);
    } else {
        t = a >= 9.0f ? 1.0f : a; /* a NaN falls through to here */
    }
    return x < 0.0f ? -t : t;
}

/* sgn with a precomputed 1 / eps; inv_eps = 0 means eps = 0, the exact sign (0 at 0) */
static float sgn_inv(float v, float inv_eps)
{
    if (inv_eps > 0.0f) {
        return tanh_kernel(v * inv_eps);
    }
    return (v > 0.0f) ? 1.0f : ((v < 0.0f) ? -1.0f : 0.0f);
}

float pcw_ground_smooth_sign(float v, float eps)
{
    if (eps > 0.0f) {
        return tanh_kernel(v / eps);
    }
    return sgn_inv(v, 0.0f);
}

float pcw_ground_inv_eps(float eps)
{
    return eps > 0.0f ? 1.0f / eps : 0.0f;
}

static pcw_status_t check_rates(const float qa_dot[8], const float sigma_dot[4], float eps_roll,
                                float eps_twist)
{
    if (qa_dot == NULL || sigma_dot == NULL) {
        return PCW_ERR_ARG;
    }
    if (!pcw_isfinite_n(qa_dot, 8) || !pcw_isfinite_n(sigma_dot, 4) ||
        !pcw_isfinite_n(&eps_roll, 1) || !pcw_isfinite_n(&eps_twist, 1)) {
        return PCW_ERR_NONFINITE;
    }
    if (eps_roll < 0.0f || eps_twist < 0.0f) {
        return PCW_ERR_RANGE;
    }
    return PCW_OK;
}

pcw_status_t pcw_ground_joint_resistance(const pcw_params_t *p, const float qa_dot[8],
                                         const float sigma_dot[4], float eps_roll, float eps_twist,
                                         float tau_res[8])
{
    if (p == NULL || tau_res == NULL) {
        return PCW_ERR_ARG;
    }
    pcw_status_t st = check_rates(qa_dot, sigma_dot, eps_roll, eps_twist);
    if (st != PCW_OK) {
        return st;
    }
    pcw_ground_coeffs_t c;
    st = pcw_ground_coeffs(p, &c);
    if (st != PCW_OK) {
        return st;
    }
    for (size_t i = 0; i < 4; i++) {
        tau_res[2 * i] = -c.m_r * pcw_ground_smooth_sign(qa_dot[2 * i], eps_roll);
        tau_res[2 * i + 1] = -c.m_t * pcw_ground_smooth_sign(sigma_dot[i], eps_twist);
    }
    return PCW_OK;
}

/* F_res (virtual_work) or the Eq. 11 form, unchecked: M_R, M_T of c, 1 / eps as sgn_inv */
static void fres_core(const pcw_ground_coeffs_t *c, float inv_eps_roll, float inv_eps_twist,
                      const pcw_kin_t *k, const float qa_dot[8], const float sigma_dot[4],
                      const float q[4], bool virtual_work, pcw_vec3_t *f_res)
{
    float f0 = 0.0f, f1 = 0.0f, f2 = 0.0f;
    const float inv_q = q != NULL ? 1.0f / c->q : 0.0f;
    for (size_t i = 0; i < 4; i++) {
        /* both resistances are proportional to the wheel's load */
        const float ls = q != NULL ? q[i] * inv_q : 1.0f;
        const float sr = ls * c->m_r * sgn_inv(qa_dot[2 * i], inv_eps_roll);
        const float st_ = ls * c->m_t * sgn_inv(sigma_dot[i], inv_eps_twist);
        const float *jr = k->J_I.m[2 * i], *jp = k->J_I.m[2 * i + 1];
        f0 -= sr * jr[0];
        f1 -= sr * jr[1];
        f2 -= sr * jr[2];
        if (virtual_work) {
            /* the twist sigma_i = theta - phi_i: its rate row is e3 - J_I,phi_i */
            f0 += st_ * jp[0];
            f1 += st_ * jp[1];
            f2 -= st_ * (1.0f - jp[2]);
        } else {
            f2 -= st_;
        }
    }
    f_res->v[0] = f0;
    f_res->v[1] = f1;
    f_res->v[2] = f2;
}

static pcw_status_t fres_impl(const pcw_params_t *p, const pcw_kin_t *k, const float qa_dot[8],
                              const float sigma_dot[4], float eps_roll, float eps_twist,
                              bool virtual_work, pcw_vec3_t *f_res)
{
    if (p == NULL || k == NULL || f_res == NULL) {
        return PCW_ERR_ARG;
    }
    pcw_status_t st = check_rates(qa_dot, sigma_dot, eps_roll, eps_twist);
    if (st != PCW_OK) {
        return st;
    }
    pcw_ground_coeffs_t c;
    st = pcw_ground_coeffs(p, &c);
    if (st != PCW_OK) {
        return st;
    }
    fres_core(&c, pcw_ground_inv_eps(eps_roll), pcw_ground_inv_eps(eps_twist), k, qa_dot,
              sigma_dot, NULL, virtual_work, f_res);
    return PCW_OK;
}

void pcw_ground_compensation_c(const pcw_ground_coeffs_t *c, float inv_eps_roll,
                               float inv_eps_twist, const pcw_kin_t *k, const float qa_dot[8],
                               const float sigma_dot[4], const float q[4], pcw_vec3_t *f_comp)
{
    pcw_vec3_t f;
    fres_core(c, inv_eps_roll, inv_eps_twist, k, qa_dot, sigma_dot, q, true, &f);
    f_comp->v[0] = -f.v[0];
    f_comp->v[1] = -f.v[1];
    f_comp->v[2] = -f.v[2];
}

pcw_status_t pcw_ground_fres_eps(const pcw_params_t *p, const pcw_kin_t *k, const float qa_dot[8],
                                 const float sigma_dot[4], float eps_roll, float eps_twist,
                                 pcw_vec3_t *f_res)
{
    return fres_impl(p, k, qa_dot, sigma_dot, eps_roll, eps_twist, true, f_res);
}

pcw_status_t pcw_ground_fres(const pcw_params_t *p, const pcw_kin_t *k, const float qa_dot[8],
                             const float sigma_dot[4], pcw_vec3_t *f_res)
{
    if (p == NULL) {
        return PCW_ERR_ARG;
    }
    return fres_impl(p, k, qa_dot, sigma_dot, p->eps_roll, p->eps_twist, true, f_res);
}

pcw_status_t pcw_ground_fres_eq11(const pcw_params_t *p, const pcw_kin_t *k, const float qa_dot[8],
                                  const float sigma_dot[4], float eps_roll, float eps_twist,
                                  pcw_vec3_t *f_res)
{
    return fres_impl(p, k, qa_dot, sigma_dot, eps_roll, eps_twist, false, f_res);
}

pcw_status_t pcw_ground_compensation(const pcw_params_t *p, const pcw_kin_t *k,
                                     const float qa_dot[8], const float sigma_dot[4],
                                     pcw_vec3_t *f_comp)
{
    if (f_comp == NULL) {
        return PCW_ERR_ARG;
    }
    pcw_vec3_t f;
    pcw_status_t st = pcw_ground_fres(p, k, qa_dot, sigma_dot, &f);
    if (st != PCW_OK) {
        return st;
    }
    f_comp->v[0] = -f.v[0];
    f_comp->v[1] = -f.v[1];
    f_comp->v[2] = -f.v[2];
    return PCW_OK;
}
