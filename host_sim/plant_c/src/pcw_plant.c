/*
 * pcw_plant.c - the plant's time step: bodies, implicit regularised Coulomb contacts (IRLS with
 * an arrow-matrix Schur solve), energy account, ground truth.
 *
 * A transcription of host_sim/pcwsim/plant/kernel.py (the readable oracle) with the same
 * operations in the same order, so that both round alike; the derivation and the properties of
 * the integrator are in host_sim/pcwsim/plant/README.md. Names follow kernel.py.
 */
#include "pcw_plant.h"

#include <math.h>
#include <string.h>

#include "pcw_plant_internal.h"

#define PLANT_G 9.81 /* m/s^2, as kernel.py and PlantParams */

size_t pcw_plant_sizeof(void)
{
    return sizeof(pcw_plant_t);
}

size_t pcw_plant_truth_sizeof(void)
{
    return sizeof(pcw_plant_truth_t);
}

size_t pcw_plant_params_sizeof(void)
{
    return sizeof(pcw_plant_params_t);
}

int pcw_plant_api_version(void)
{
    return PCW_PLANT_API_VERSION;
}

static bool all_finite(const double *v, size_t n)
{
    for (size_t i = 0; i < n; ++i) {
        if (!isfinite(v[i])) {
            return false;
        }
    }
    return true;
}

static pcw_status_t check_params(const pcw_plant_params_t *prm)
{
    if (!all_finite(&prm->r, offsetof(pcw_plant_params_t, max_iter) / sizeof(double)) ||
        !isfinite(prm->tol)) {
        return PCW_ERR_NONFINITE;
    }
    const double pos[] = {prm->r, prm->b, prm->h, prm->m_wheel, prm->m_fork, prm->m_base,
                          prm->p_patch, prm->eps_slip, prm->eps_roll, prm->eps_turn,
                          prm->slip_threshold, prm->dt};
    for (size_t i = 0; i < sizeof pos / sizeof pos[0]; ++i) {
        if (!(pos[i] > 0.0)) {
            return PCW_ERR_RANGE;
        }
    }
    const double nonneg[] = {prm->m_payload, prm->i_payload, prm->f_o, prm->mu_o, prm->tol,
                             prm->z_base, prm->z_fork, prm->z_payload, prm->load_tau};
    for (size_t i = 0; i < sizeof nonneg / sizeof nonneg[0]; ++i) {
        if (!(nonneg[i] >= 0.0)) {
            return PCW_ERR_RANGE;
        }
    }
    for (size_t i = 0; i < 4u; ++i) {
        if (!(prm->mu[i] >= 0.0) || !(prm->q_load[i] >= 0.0)) {
            return PCW_ERR_RANGE;
        }
    }
    return prm->max_iter >= 1u && prm->load_transfer <= 1u ? PCW_OK : PCW_ERR_RANGE;
}

/* Trigonometry of the steer angles: psi = beta - phi by the addition theorem (kernel._config). */
static void config(pcw_plant_t *p)
{
    const double b = p->prm.b;
    for (size_t i = 0; i < 4u; ++i) {
        const double cp = cos(p->phi[i]);
        const double sp = sin(p->phi[i]);
        p->cp[i] = cp;
        p->sp[i] = sp;
        p->cs[i] = p->cb[i] * cp + p->sb[i] * sp;
        p->sn[i] = p->sb[i] * cp - p->cb[i] * sp;
        p->pwx[i] = p->psx[i] + b * p->cs[i];
        p->pwy[i] = p->psy[i] + b * p->sn[i];
    }
}

/* IRLS weights k = K / sqrt(z^2 + eps^2) at the speeds nu (kernel._weights). */
static void weights(pcw_plant_t *p, const double nu[PCW_PLANT_NU])
{
    const double vx = nu[0], vy = nu[1], w = nu[2];
    const double b = p->prm.b, r = p->prm.r;
    for (size_t i = 0; i < 4u; ++i) {
        const double fd = nu[3 + i], rd = nu[7 + i];
        const double c = p->cs[i], s = p->sn[i];
        const double zx = vx - w * p->pwy[i] + b * s * fd - r * c * rd;
        const double zy = vy + w * p->pwx[i] - b * c * fd - r * s * rd;
        const double zt = w - fd;
        p->kc[i] = p->kmax_c[i] / sqrt(zx * zx + zy * zy + p->e2c);
        p->kr[i] = p->kmax_r[i] / sqrt(rd * rd + p->e2r);
        p->kt[i] = p->kmax_t[i] / sqrt(zt * zt + p->e2t);
    }
}

/* Coulomb magnitudes from the mu in force and the loads (kernel.set_loads). */
static void magnitudes(pcw_plant_t *p)
{
    const pcw_plant_params_t *prm = &p->prm;
    const double cr = prm->f_o * prm->r, ct = prm->mu_o * prm->p_patch;
    for (size_t i = 0; i < 4u; ++i) {
        p->kmax_c[i] = p->mu[i] * p->q[i];
        p->kmax_r[i] = cr * p->q[i];
        p->kmax_t[i] = ct * p->q[i];
    }
}

/* Determinant of a 3x3 matrix by its first row (kernel.transfer_loads' order). */
static double det3(const double m[3][3])
{
    return m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) -
           m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
           m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
}

/* Sum of m (g p - z a) over one body at (px, py) with acceleration (a0, a1) (B components). */
static void tip(double m, double z, double px, double py, double a0, double a1, double *mx,
                double *my)
{
    const double g = PLANT_G;
    *mx += m * (g * px - z * a0);
    *my += m * (g * py - z * a1);
}

/* Wheel loads from the bodies' accelerations over the step nu0 -> nu1, at the configuration
 * after it (kernel.transfer_loads, operation for operation): rigid chassis on four equally
 * compliant contacts, loads affine in the contact position, the minimum-norm solution of
 * sum Q = m g, sum Q p_C = sum_k m_k (g p_k - z_k a_k); a wheel cannot pull (Q >= 0). */
static void transfer_loads(const pcw_plant_t *p, const double nu0[PCW_PLANT_NU],
                           const double nu1[PCW_PLANT_NU], double q[4])
{
    const pcw_plant_params_t *prm = &p->prm;
    const double dt = prm->dt;
    const double vx = nu0[0], vy = nu0[1], w = nu0[2];
    const double ax0 = (nu1[0] - vx) / dt, ay0 = (nu1[1] - vy) / dt, aw = (nu1[2] - w) / dt;
    const double w2 = w * w;
    double mx = 0.0, my = 0.0;
    /* base links at their centroid, then the payload */
    const double bm[2] = {p->m_links, prm->m_payload};
    const double bz[2] = {prm->z_base, prm->z_payload};
    const double bx[2] = {p->clx, prm->p_payload[0]};
    const double by[2] = {p->cly, prm->p_payload[1]};
    for (size_t k = 0; k < 2u; ++k) {
        if (bm[k] > 0.0) {
            const double px = bx[k], py = by[k];
            const double a0 = ax0 - aw * py - w * vy - w2 * px;
            const double a1 = ay0 + aw * px + w * vx - w2 * py;
            tip(bm[k], bz[k], px, py, a0, a1, &mx, &my);
        }
    }
    const double b = prm->b;
    const double fm[2] = {prm->m_fork, prm->m_wheel};
    const double fz[2] = {prm->z_fork, prm->r};
    const double fl[2] = {0.5 * b, b};
    for (size_t i = 0; i < 4u; ++i) {
        const double c = p->cs[i], s = p->sn[i];
        const double f0 = nu0[3 + i], f1 = nu1[3 + i];
        const double fdd = (f1 - f0) / dt;
        for (size_t k = 0; k < 2u; ++k) {
            const double lev = fl[k];
            const double px = p->psx[i] + lev * c, py = p->psy[i] + lev * s;
            double a0 = ax0 - aw * py - w * vy - w2 * px;
            double a1 = ay0 + aw * px + w * vx - w2 * py;
            /* -c_k n phidd + c_k phid (2 w - phid) u, n = (-s, c), u = (c, s) */
            const double kk = lev * f0 * (2.0 * w - f0);
            a0 += lev * s * fdd + kk * c;
            a1 += -lev * c * fdd + kk * s;
            tip(fm[k], fz[k], px, py, a0, a1, &mx, &my);
        }
    }
    /* min-norm loads at the contact points: (sum v v^T) coef = [W, mx, my], v = [1, x, y] */
    const double *xs = p->pwx, *ys = p->pwy;
    const double sx = xs[0] + xs[1] + xs[2] + xs[3], sy = ys[0] + ys[1] + ys[2] + ys[3];
    double sxx = 0.0, syy = 0.0, sxy = 0.0;
    for (size_t i = 0; i < 4u; ++i) {
        sxx += xs[i] * xs[i];
    }
    for (size_t i = 0; i < 4u; ++i) {
        syy += ys[i] * ys[i];
    }
    for (size_t i = 0; i < 4u; ++i) {
        sxy += xs[i] * ys[i];
    }
    const double a[3][3] = {{4.0, sx, sy}, {sx, sxx, sxy}, {sy, sxy, syy}};
    const double rhs[3] = {p->m_all * PLANT_G, mx, my};
    const double det = det3(a);
    double cof[3];
    for (size_t col = 0; col < 3u; ++col) {
        double m3[3][3];
        memcpy(m3, a, sizeof m3);
        for (size_t r = 0; r < 3u; ++r) {
            m3[r][col] = rhs[r];
        }
        cof[col] = det3(m3) / det;
    }
    for (size_t i = 0; i < 4u; ++i) {
        const double v = cof[0] + cof[1] * xs[i] + cof[2] * ys[i];
        q[i] = v < 0.0 ? 0.0 : v;
    }
}

pcw_status_t pcw_plant_init(pcw_plant_t *p, const pcw_plant_params_t *prm)
{
    if (p == NULL || prm == NULL) {
        return PCW_ERR_ARG;
    }
    const pcw_status_t st = check_params(prm);
    if (st != PCW_OK) {
        return st;
    }
    memset(p, 0, sizeof *p);
    p->prm = *prm;
    const double r = prm->r, b = prm->b, h = prm->h;
    /* Bodies: the chassis is four base links (slender rods of length h, centres at h/2 along
     * beta_i) and the payload, welded (bodies.py). Sums in the same order as numpy's. */
    double m_chassis = 0.0, fx = 0.0, fy = 0.0;
    double cx[5], cy[5], m[5], own[5];
    for (size_t i = 0; i < 4u; ++i) {
        p->cb[i] = cos(prm->beta[i]);
        p->sb[i] = sin(prm->beta[i]);
        p->psx[i] = h * p->cb[i];
        p->psy[i] = h * p->sb[i];
        cx[i] = 0.5 * p->psx[i];
        cy[i] = 0.5 * p->psy[i];
        m[i] = prm->m_base;
        own[i] = prm->m_base * (h * h) / 12.0;
    }
    cx[4] = prm->p_payload[0];
    cy[4] = prm->p_payload[1];
    m[4] = prm->m_payload;
    own[4] = prm->i_payload;
    for (size_t k = 0; k < 5u; ++k) {
        m_chassis += m[k];
        fx += m[k] * cx[k];
        fy += m[k] * cy[k];
    }
    const double pcx = fx / m_chassis, pcy = fy / m_chassis;
    double i_chassis = 0.0;
    for (size_t k = 0; k < 5u; ++k) {
        const double dx = cx[k] - pcx, dy = cy[k] - pcy;
        i_chassis += own[k] + m[k] * (dx * dx + dy * dy);
    }
    const double i_fork = prm->m_fork * (b * b) / 12.0;
    const double i_wheel_yaw = prm->m_wheel * (r * r) / 4.0;
    const double m_fw = prm->m_fork + prm->m_wheel;
    p->mt = m_chassis + 4.0 * m_fw;
    p->s1 = b * (0.5 * prm->m_fork + prm->m_wheel);
    p->s2 = b * b * (0.25 * prm->m_fork + prm->m_wheel);
    const double iy = i_fork + i_wheel_yaw;
    p->dphi = p->s2 + iy;
    p->ispin = prm->m_wheel * (r * r) / 2.0;
    double sx = 0.0, sy = 0.0;
    for (size_t i = 0; i < 4u; ++i) {
        sx += p->psx[i];
        sy += p->psy[i];
    }
    p->pcx = m_chassis * pcx + m_fw * sx;
    p->pcy = m_chassis * pcy + m_fw * sy;
    const double i_o = i_chassis + m_chassis * (pcx * pcx + pcy * pcy);
    p->iw0 = i_o + 4.0 * (m_fw * h * h + p->s2 + iy);
    p->e2c = prm->eps_slip * prm->eps_slip;
    p->e2r = prm->eps_roll * prm->eps_roll;
    p->e2t = prm->eps_turn * prm->eps_turn;
    memcpy(p->mu_base, prm->mu, sizeof p->mu_base);
    memcpy(p->mu, prm->mu, sizeof p->mu);
    memcpy(p->q_static, prm->q_load, sizeof p->q_static);
    /* load transfer: the bodies' masses and the base links' centroid (kernel.py) */
    p->transfer = prm->load_transfer != 0u;
    const double lag = prm->load_tau > 0.0 ? prm->dt / prm->load_tau : 1.0;
    p->load_lag = lag < 1.0 ? lag : 1.0;
    p->m_links = 4.0 * prm->m_base;
    p->clx = 0.5 * ((((p->psx[0] + p->psx[1]) + p->psx[2]) + p->psx[3]) / 4.0);
    p->cly = 0.5 * ((((p->psy[0] + p->psy[1]) + p->psy[2]) + p->psy[3]) / 4.0);
    p->m_all = p->m_links + prm->m_payload + 4.0 * (prm->m_fork + prm->m_wheel);
    static const double zero[PCW_PLANT_NU] = {0.0};
    return pcw_plant_reset(p, zero, zero, zero, zero, 0.0);
}

pcw_status_t pcw_plant_reset(pcw_plant_t *p, const double pose[3], const double phi[4],
                             const double rho[4], const double nu[PCW_PLANT_NU], double t)
{
    if (p == NULL || pose == NULL || phi == NULL || rho == NULL || nu == NULL) {
        return PCW_ERR_ARG;
    }
    if (!all_finite(pose, 3u) || !all_finite(phi, 4u) || !all_finite(rho, 4u) ||
        !all_finite(nu, PCW_PLANT_NU) || !isfinite(t)) {
        return PCW_ERR_NONFINITE;
    }
    p->x = pose[0];
    p->y = pose[1];
    p->th = pose[2];
    memcpy(p->phi, phi, sizeof p->phi);
    memcpy(p->rho, rho, sizeof p->rho);
    memcpy(p->nu, nu, sizeof p->nu);
    p->t = t;
    config(p);
    (void)plant_floor_update(p);
    memcpy(p->q, p->q_static, sizeof p->q); /* a placed robot starts from its static loads */
    memcpy(p->q_step, p->q, sizeof p->q_step);
    plant_ground_changed(p);
    p->has_last = false;
    p->work_diss = 0.0;
    p->work_motor = 0.0;
    memset(p->gamma, 0, sizeof p->gamma);
    p->n_iter = 0u;
    p->n_steps = 0u;
    return PCW_OK;
}

pcw_status_t pcw_plant_set_ground(pcw_plant_t *p, const double mu[4], const double q_load[4])
{
    if (p == NULL || mu == NULL) {
        return PCW_ERR_ARG;
    }
    for (size_t i = 0; i < 4u; ++i) {
        if (isnan(mu[i]) || isinf(mu[i]) ||
            (q_load != NULL && (isnan(q_load[i]) || isinf(q_load[i])))) {
            return PCW_ERR_NONFINITE;
        }
        if (mu[i] < 0.0 || (q_load != NULL && q_load[i] < 0.0)) {
            return PCW_ERR_RANGE;
        }
    }
    memcpy(p->mu_base, mu, sizeof p->mu_base);
    if (q_load != NULL) { /* explicit loads: they replace the current ones and stay */
        memcpy(p->q_static, q_load, sizeof p->q_static);
        memcpy(p->q, q_load, sizeof p->q);
        memcpy(p->q_step, q_load, sizeof p->q_step);
        p->transfer = false;
    }
    (void)plant_floor_update(p);
    plant_ground_changed(p);
    return PCW_OK;
}

void plant_ground_changed(pcw_plant_t *p)
{
    magnitudes(p);
    weights(p, p->nu); /* the IRLS warm start under the new law */
}

pcw_status_t pcw_plant_step(pcw_plant_t *p, const double gamma[8])
{
    if (p == NULL || gamma == NULL) {
        return PCW_ERR_ARG;
    }
    if (!all_finite(gamma, 8u)) {
        return PCW_ERR_NONFINITE;
    }
    if (p->n_patches != 0u && plant_floor_update(p)) {
        plant_ground_changed(p);
    }
    double g_rho[4], g_phi[4];
    for (size_t i = 0; i < 4u; ++i) {
        g_rho[i] = gamma[2 * i];
        g_phi[i] = gamma[2 * i + 1];
    }
    const double dt = p->prm.dt;
    double nu[PCW_PLANT_NU]; /* the speeds at the start of the step (the load transfer's too) */
    memcpy(nu, p->nu, sizeof nu);
    memcpy(p->q_step, p->q, sizeof p->q_step); /* the loads this step's contacts use */
    const double vx = nu[0], vy = nu[1], w = nu[2];
    const double s1 = p->s1, h = p->prm.h, b = p->prm.b, r = p->prm.r, mt = p->mt;
    const double dphi = p->dphi, ispin = p->ispin;
    const double *cs = p->cs, *sn = p->sn, *cp = p->cp, *sp = p->sp;
    const double *pwx = p->pwx, *pwy = p->pwy;
    const double px = p->pcx + s1 * (cs[0] + cs[1] + cs[2] + cs[3]);
    const double py = p->pcy + s1 * (sn[0] + sn[1] + sn[2] + sn[3]);
    const double mww = p->iw0 + 2.0 * s1 * h * (cp[0] + cp[1] + cp[2] + cp[3]);
    /* rhs = M nu + dt (Q - c): core rows first, then one row per phi_i and rho_i. */
    const double w2 = w * w;
    double r0 = mt * vx - py * w + dt * (mt * w * vy + w2 * px);
    double r1 = mt * vy + px * w - dt * (mt * w * vx - w2 * py);
    double r2 = -py * vx + px * vy + mww * w - dt * w * (px * vx + py * vy);
    const double hb = h * b, bb = b * b, hh = h * h;
    /* per wheel, constants of this step (kernel.py's geo tuple) */
    double g_s[4], g_c[4], g_ss[4], g_sc[4], g_cc[4], g_bw[4], g_22[4], g_wp[4], g_hsp[4];
    double g_rphi[4], g_rrho[4];
    double z0[4][4];
    for (size_t i = 0; i < 4u; ++i) {
        const double f = nu[3 + i];
        const double c = cs[i], s = sn[i], cpi = cp[i], spi = sp[i];
        const double bw = -(s1 * h * cpi + dphi);          /* M[w, phi_i] */
        const double gi = dt * s1 * f * (2.0 * w - f);
        r0 += s1 * s * f - gi * c;
        r1 += -s1 * c * f - gi * s;
        r2 += bw * f + h * gi * spi;
        const double cphi = -s1 * (w * (c * vx + s * vy) - w2 * h * spi);
        const double rphi = s1 * s * vx - s1 * c * vy + bw * w + dphi * f + dt * (g_phi[i] - cphi);
        const double rrho = ispin * nu[7 + i] + dt * g_rho[i];
        /* dissipative velocities at the start of the step (for the energy account) */
        const double rdi = nu[7 + i];
        z0[i][0] = vx - w * pwy[i] + b * s * f - r * c * rdi;
        z0[i][1] = vy + w * pwx[i] - b * c * f - r * s * rdi;
        z0[i][2] = rdi;
        z0[i][3] = w - f;
        g_s[i] = s;
        g_c[i] = c;
        g_ss[i] = s * s;
        g_sc[i] = s * c;
        g_cc[i] = c * c;
        g_bw[i] = bw;
        g_22[i] = hh + 2.0 * hb * cpi + bb;
        g_wp[i] = hb * cpi + bb;
        g_hsp[i] = h * spi;
        g_rphi[i] = rphi;
        g_rrho[i] = rrho;
    }
    double kc[4], kr[4], kt[4];
    memcpy(kc, p->kc, sizeof kc);
    memcpy(kr, p->kr, sizeof kr);
    memcpy(kt, p->kt, sizeof kt);
    const double tol = p->prm.tol;
    double out[PCW_PLANT_NU];
    double nkc[4], nkr[4], nkt[4];
    double z[4][4];
    uint32_t it = 0u;
    for (;;) {
        ++it;
        /* Core of H and its Schur complement over the eight diagonal unknowns. Per wheel the
         * phi column is u = [beta s, -beta c, u2] (beta = s1 + k b) and the rho column
         * v = k r [-c, -s, h sin phi]: the products below are u u^T / d and v v^T / e. */
        double a00 = mt, a11 = mt, a01 = 0.0;
        double a02 = -py, a12 = px, a22 = mww;
        double q0 = r0, q1 = r1, q2 = r2;
        double c_biu[4], c_u2iu[4], c_tu[4], c_kriv[4], c_tv[4];
        for (size_t i = 0; i < 4u; ++i) {
            const double s = g_s[i], c = g_c[i], hsp = g_hsp[i];
            const double k = dt * kc[i];
            const double ktt = dt * kt[i];
            const double beta = s1 + k * b;
            const double u2 = g_bw[i] - k * g_wp[i] - ktt;
            const double iu = 1.0 / (dphi + k * bb + ktt);
            const double kr_ = k * r;
            const double iv = 1.0 / (ispin + kr_ * r + dt * kr[i]);
            const double bu = beta * beta * iu;
            const double bv = kr_ * kr_ * iv;
            const double t = beta * u2 * iu;
            const double tvh = bv * hsp;
            a00 += k - bu * g_ss[i] - bv * g_cc[i];
            a11 += k - bu * g_cc[i] - bv * g_ss[i];
            a01 += (bu - bv) * g_sc[i];
            a02 -= k * pwy[i] + s * t - c * tvh;
            a12 += k * pwx[i] + c * t + s * tvh;
            a22 += k * g_22[i] + ktt - u2 * u2 * iu - tvh * hsp;
            const double tu = g_rphi[i] * iu;
            const double tv = g_rrho[i] * iv;
            const double btu = beta * tu;
            const double ktv = kr_ * tv;
            q0 -= s * btu - c * ktv;
            q1 += c * btu + s * ktv;
            q2 -= u2 * tu + hsp * ktv;
            c_biu[i] = beta * iu;
            c_u2iu[i] = u2 * iu;
            c_tu[i] = tu;
            c_kriv[i] = kr_ * iv;
            c_tv[i] = tv;
        }
        /* 3x3 SPD solve (Cholesky) of the Schur complement. */
        const double l00 = sqrt(a00);
        const double l10 = a01 / l00;
        const double l20 = a02 / l00;
        const double l11 = sqrt(a11 - l10 * l10);
        const double l21 = (a12 - l20 * l10) / l11;
        const double l22 = sqrt(a22 - l20 * l20 - l21 * l21);
        const double y0 = q0 / l00;
        const double y1 = (q1 - l10 * y0) / l11;
        const double x2 = (q2 - l20 * y0 - l21 * y1) / (l22 * l22);
        const double x1 = (y1 - l21 * x2) / l11;
        const double x0 = (y0 - l10 * x1 - l20 * x2) / l00;
        /* Back substitution, the dissipative velocities z and the next weights. */
        out[0] = x0;
        out[1] = x1;
        out[2] = x2;
        bool moved = false;
        for (size_t i = 0; i < 4u; ++i) {
            const double s = g_s[i], c = g_c[i];
            const double fd = c_tu[i] - c_biu[i] * (s * x0 - c * x1) - c_u2iu[i] * x2;
            const double rd = c_tv[i] + c_kriv[i] * (c * x0 + s * x1 - g_hsp[i] * x2);
            out[3 + i] = fd;
            out[7 + i] = rd;
            const double zx = x0 - x2 * pwy[i] + b * s * fd - r * c * rd;
            const double zy = x1 + x2 * pwx[i] - b * c * fd - r * s * rd;
            const double zt = x2 - fd;
            z[i][0] = zx;
            z[i][1] = zy;
            z[i][2] = rd;
            z[i][3] = zt;
            const double a = p->kmax_c[i] / sqrt(zx * zx + zy * zy + p->e2c);
            const double bq = p->kmax_r[i] / sqrt(rd * rd + p->e2r);
            const double ct = p->kmax_t[i] / sqrt(zt * zt + p->e2t);
            nkc[i] = a;
            nkr[i] = bq;
            nkt[i] = ct;
            /* Converged when every weight moved by less than tol of itself (a zero weight,
             * e.g. mu = 0, stays zero and counts as converged). */
            if (fabs(a - kc[i]) > tol * kc[i] || fabs(bq - kr[i]) > tol * kr[i] ||
                fabs(ct - kt[i]) > tol * kt[i]) {
                moved = true;
            }
        }
        if (!moved || it >= p->prm.max_iter) {
            break;
        }
        memcpy(kc, nkc, sizeof kc);
        memcpy(kr, nkr, sizeof kr);
        memcpy(kt, nkt, sizeof kt);
    }
    /* Energy account: the work of the step's constant forces at the mean velocity. */
    double p_diss = 0.0, p_mot = 0.0;
    for (size_t i = 0; i < 4u; ++i) {
        const double zx = z[i][0], zy = z[i][1], rd = z[i][2], zt = z[i][3];
        const double ax = z0[i][0], ay = z0[i][1], ar = z0[i][2], at = z0[i][3];
        p_diss += 0.5 * (kc[i] * (zx * (zx + ax) + zy * (zy + ay)) + kr[i] * rd * (rd + ar) +
                         kt[i] * zt * (zt + at));
        p_mot += 0.5 * (g_rho[i] * (rd + ar) + g_phi[i] * (out[3 + i] + nu[3 + i]));
    }
    p->work_diss += dt * p_diss;
    p->work_motor += dt * p_mot;
    memcpy(p->lz, z, sizeof p->lz);
    memcpy(p->lkc, kc, sizeof p->lkc);
    memcpy(p->lkr, kr, sizeof p->lkr);
    memcpy(p->lkt, kt, sizeof p->lkt);
    p->has_last = true;
    memcpy(p->kc, nkc, sizeof p->kc);
    memcpy(p->kr, nkr, sizeof p->kr);
    memcpy(p->kt, nkt, sizeof p->kt);
    /* Configuration (symplectic Euler). */
    const double x0 = out[0], x1 = out[1], x2 = out[2];
    const double thm = p->th + 0.5 * dt * x2;
    const double c = cos(thm), s = sin(thm);
    p->x += dt * (c * x0 - s * x1);
    p->y += dt * (s * x0 + c * x1);
    p->th += dt * x2;
    for (size_t i = 0; i < 4u; ++i) {
        p->phi[i] += dt * out[3 + i];
        p->rho[i] += dt * out[7 + i];
    }
    memcpy(p->nu, out, sizeof p->nu);
    config(p);
    if (p->transfer) {
        double qs[4];
        transfer_loads(p, nu, out, qs);
        for (size_t i = 0; i < 4u; ++i) {
            p->q[i] = p->q[i] + p->load_lag * (qs[i] - p->q[i]);
        }
        magnitudes(p);
    }
    memcpy(p->gamma, gamma, sizeof p->gamma);
    p->n_iter = it;
    p->t += dt;
    p->n_steps += 1u;
    return PCW_OK;
}

pcw_status_t pcw_plant_advance(pcw_plant_t *p, const double gamma[8], uint32_t n)
{
    for (uint32_t k = 0; k < n; ++k) {
        const pcw_status_t st = pcw_plant_step(p, gamma);
        if (st != PCW_OK) {
            return st;
        }
    }
    return PCW_OK;
}

double pcw_plant_energy(const pcw_plant_t *p)
{
    const double *nu = p->nu;
    const double vx = nu[0], vy = nu[1], w = nu[2];
    const double s1 = p->s1, h = p->prm.h, dphi = p->dphi;
    const double *cs = p->cs, *sn = p->sn, *cp = p->cp;
    const double px = p->pcx + s1 * (cs[0] + cs[1] + cs[2] + cs[3]);
    const double py = p->pcy + s1 * (sn[0] + sn[1] + sn[2] + sn[3]);
    const double mww = p->iw0 + 2.0 * s1 * h * (cp[0] + cp[1] + cp[2] + cp[3]);
    double e = p->mt * (vx * vx + vy * vy) + 2.0 * w * (px * vy - py * vx) + mww * w * w;
    for (size_t i = 0; i < 4u; ++i) {
        const double f = nu[3 + i];
        const double bw = -(s1 * h * cp[i] + dphi);
        e += 2.0 * f * (s1 * sn[i] * vx - s1 * cs[i] * vy + bw * w) + dphi * f * f;
        e += p->ispin * (nu[7 + i] * nu[7 + i]);
    }
    return 0.5 * e;
}

/* Solve the 3x3 SPD system a x = y by Cholesky (A^T A of the contact points: 4 I on the
 * translations, positive definite for any layout with distinct points). */
static void solve3_spd(const double a[3][3], const double y[3], double x[3])
{
    const double l00 = sqrt(a[0][0]);
    const double l10 = a[1][0] / l00;
    const double l20 = a[2][0] / l00;
    const double l11 = sqrt(a[1][1] - l10 * l10);
    const double l21 = (a[2][1] - l20 * l10) / l11;
    const double l22 = sqrt(a[2][2] - l20 * l20 - l21 * l21);
    const double y0 = y[0] / l00;
    const double y1 = (y[1] - l10 * y0) / l11;
    const double y2 = (y[2] - l20 * y0 - l21 * y1) / l22;
    x[2] = y2 / l22;
    x[1] = (y1 - l21 * x[2]) / l11;
    x[0] = (y0 - l10 * x[1] - l20 * x[2]) / l00;
}

pcw_status_t pcw_plant_truth(const pcw_plant_t *p, pcw_plant_truth_t *out)
{
    if (p == NULL || out == NULL) {
        return PCW_ERR_ARG;
    }
    memset(out, 0, sizeof *out);
    const double *nu = p->nu;
    const double vx = nu[0], vy = nu[1], w = nu[2];
    const double b = p->prm.b, r = p->prm.r;
    double f[16] = {0.0};
    if (p->has_last) {
        for (size_t i = 0; i < 4u; ++i) {
            f[2 * i] = -p->lkc[i] * p->lz[i][0];
            f[2 * i + 1] = -p->lkc[i] * p->lz[i][1];
            f[8 + i] = -p->lkr[i] * p->lz[i][2];
            f[12 + i] = -p->lkt[i] * p->lz[i][3];
        }
    }
    out->t = p->t;
    out->pose[0] = p->x;
    out->pose[1] = p->y;
    out->pose[2] = p->th;
    const double ct = cos(p->th), st = sin(p->th);
    for (size_t k = 0; k < 3u; ++k) {
        out->twist[k] = nu[k];
    }
    out->twist_world[0] = ct * vx - st * vy;
    out->twist_world[1] = st * vx + ct * vy;
    out->twist_world[2] = w;
    for (size_t i = 0; i < 4u; ++i) {
        out->q[2 * i] = p->rho[i];
        out->q[2 * i + 1] = p->phi[i];
        out->qd[2 * i] = nu[7 + i];
        out->qd[2 * i + 1] = nu[3 + i];
        const double fd = nu[3 + i], rd = nu[7 + i];
        const double c = p->cs[i], s = p->sn[i];
        const double zx = vx - w * p->pwy[i] + b * s * fd - r * c * rd;
        const double zy = vy + w * p->pwx[i] - b * c * fd - r * s * rd;
        out->slip_long[i] = c * zx + s * zy;
        out->slip_lat[i] = -s * zx + c * zy;
        out->slip_speed[i] = hypot(zx, zy);
        out->slipping[i] = out->slip_speed[i] > p->prm.slip_threshold ? 1.0 : 0.0;
        const double fx = f[2 * i], fy = f[2 * i + 1];
        out->contact_force[2 * i] = fx;
        out->contact_force[2 * i + 1] = fy;
        out->contact_force_wheel[2 * i] = c * fx + s * fy;
        out->contact_force_wheel[2 * i + 1] = -s * fx + c * fy;
        const double cap = p->mu[i] * p->q_step[i];
        out->friction_ratio[i] = cap > 0.0 ? hypot(fx, fy) / cap : 0.0;
        out->m_roll[i] = f[8 + i];
        out->m_turn[i] = f[12 + i];
        out->mu[i] = p->mu[i];
        out->wheel_load[i] = p->q_step[i];
    }
    memcpy(out->gamma, p->gamma, sizeof out->gamma);
    /* Internal forces (MATH.md §6): pairwise along the lines between contact points, and the
     * part of the 8 contact forces outside range(A), |F|^2 - (A^T F)^T (A^T A)^-1 A^T F. */
    size_t k = 0;
    for (size_t i = 0; i < 4u; ++i) {
        for (size_t j = i + 1u; j < 4u; ++j) {
            const double ex = p->pwx[j] - p->pwx[i], ey = p->pwy[j] - p->pwy[i];
            const double d = hypot(ex, ey);
            out->internal_pairs[k++] =
                0.5 * ((f[2 * i] - f[2 * j]) * ex + (f[2 * i + 1] - f[2 * j + 1]) * ey) / d;
        }
    }
    double atf[3] = {0.0, 0.0, 0.0};
    double sx = 0.0, sy = 0.0, sq = 0.0, f2 = 0.0;
    for (size_t i = 0; i < 4u; ++i) {
        const double fx = f[2 * i], fy = f[2 * i + 1];
        atf[0] += fx;
        atf[1] += fy;
        atf[2] += p->pwx[i] * fy - p->pwy[i] * fx;
        sx += p->pwx[i];
        sy += p->pwy[i];
        sq += p->pwx[i] * p->pwx[i] + p->pwy[i] * p->pwy[i];
        f2 += fx * fx + fy * fy;
    }
    const double ata[3][3] = {{4.0, 0.0, -sy}, {0.0, 4.0, sx}, {-sy, sx, sq}};
    double sol[3];
    solve3_spd(ata, atf, sol);
    const double internal2 = f2 - (atf[0] * sol[0] + atf[1] * sol[1] + atf[2] * sol[2]);
    out->internal_norm = sqrt(internal2 > 0.0 ? internal2 : 0.0);
    out->energy = pcw_plant_energy(p);
    out->work_motor = p->work_motor;
    out->work_diss = p->work_diss;
    out->iterations = (double)p->n_iter;
    return PCW_OK;
}
