"""The plant's time step in closed form, on Python floats: the cheap path (~90 us per step).

This is the same model as ``Bodies`` + the dense step of ``plant.py`` (a test checks them
against each other to rounding), with every matrix written out per wheel. Two facts make it
cheap:

- With the generalised speeds ``[vx, vy, w | phid_1..4 | rhod_1..4]`` the matrix of each implicit
  solve, ``H = M + dt Jd^T diag(k) Jd``, is an *arrow* matrix: a 3x3 core, a 3x8 border and a
  diagonal 8x8 block (no phid_i-phid_j, rhod_i-rhod_j or phid_i-rhod_i coupling: the fork's and
  wheel's centres move along ``n_i`` when steering and the spin moves the contact along ``u_i``,
  and ``u_i . n_i = 0``). One Schur complement reduces it to a 3x3 solve.
- For the masses of a fork and wheel at distance ``c_k`` from the steer axis, every entry of M
  and of the velocity-product vector depends on ``phi_i`` only through ``cos/sin psi_i`` and
  ``cos/sin phi_i``, with the moments ``s1 = sum m_k c_k`` and ``s2 = sum m_k c_k^2``.

Numpy costs about 1 us per call on arrays this small, so four wheels of scalar arithmetic beat it.
"""

from __future__ import annotations

import math

from .bodies import Bodies


class Kernel:
    """Holds the state as floats and advances it. ``Plant`` wraps it with numpy outputs."""

    def __init__(self, bodies: Bodies, dt: float, max_iter: int, tol: float):
        p = bodies.params
        self.dt = dt
        self.max_iter = max_iter
        self.tol = tol
        self.r, self.b, self.h = p.r, p.b, p.h
        self.cb = [math.cos(x) for x in p.beta]
        self.sb = [math.sin(x) for x in p.beta]
        m_fw = p.m_fork + p.m_wheel
        self.mt = bodies.m_chassis + 4.0 * m_fw
        self.s1 = p.b * (0.5 * p.m_fork + p.m_wheel)
        self.s2 = p.b * p.b * (0.25 * p.m_fork + p.m_wheel)
        iy = bodies.i_fork + bodies.i_wheel_yaw
        self.dphi = self.s2 + iy                       # M[phi_i, phi_i]
        self.ispin = bodies.i_wheel_spin               # M[rho_i, rho_i]
        pc = bodies.p_chassis
        ps = bodies.p_s
        self.pcx = bodies.m_chassis * pc[0] + m_fw * float(ps[:, 0].sum())
        self.pcy = bodies.m_chassis * pc[1] + m_fw * float(ps[:, 1].sum())
        i_o = bodies.i_chassis + bodies.m_chassis * float(pc @ pc)
        self.iw0 = i_o + 4.0 * (m_fw * p.h * p.h + self.s2 + iy)
        self.psx = [float(x) for x in ps[:, 0]]
        self.psy = [float(x) for x in ps[:, 1]]
        # Load transfer (README "Loads"): masses, heights and fixed centres of the bodies.
        self.transfer = bool(p.load_transfer) and p.q_load is None
        self.g = 9.81
        self.m_links = 4.0 * p.m_base
        cl = 0.5 * ps.mean(axis=0)               # the base links' centroid (0 for the square)
        self.clx, self.cly = float(cl[0]), float(cl[1])
        self.m_pay = p.m_payload
        self.ppx, self.ppy = float(p.p_payload[0]), float(p.p_payload[1])
        self.z_links, self.z_fork, self.z_wheel, self.z_pay = p.z_base, p.z_fork, p.r, p.z_payload
        self.load_lag = min(1.0, dt / p.load_tau) if p.load_tau > 0.0 else 1.0
        self.m_fork, self.m_wheel = p.m_fork, p.m_wheel
        self.m_all = self.m_links + self.m_pay + 4.0 * (p.m_fork + p.m_wheel)
        self.coef = (p.mu, p.f_o * p.r, p.mu_o * p.p_patch)  # K per unit load: contact, roll, turn
        self.q = [self.m_all * self.g / 4.0] * 4
        self.q_step = self.q
        self.mu_w = [0.0] * 4
        self.set_ground([0.0] * 4, [1.0] * 4, [1.0] * 4, 1.0, 1.0, 1.0)
        self.set_state([0.0] * 3, [0.0] * 4, [0.0] * 4, [0.0] * 11)

    def set_loads(self, q, mu) -> None:
        """Vertical loads per wheel: the Coulomb magnitudes follow them (mu per wheel)."""
        self.q = [float(v) for v in q]
        self.mu_w = [float(v) for v in mu]
        cr, ct = self.coef[1], self.coef[2]
        self.kmax_c = [self.mu_w[i] * self.q[i] for i in range(4)]
        self.kmax_r = [cr * self.q[i] for i in range(4)]
        self.kmax_t = [ct * self.q[i] for i in range(4)]

    def transfer_loads(self, nu0, nu1) -> list:
        """Wheel loads from the bodies' accelerations over the step (rigid chassis on four equally
        compliant contacts: loads affine in the contact position, the minimum-norm solution of
        sum Q = m g, sum Q p_C = sum_k m_k (g p_k - z_k a_k)); a wheel cannot pull (Q >= 0)."""
        dt = self.dt
        vx, vy, w = nu0[0], nu0[1], nu0[2]
        ax0, ay0, aw = (nu1[0] - vx) / dt, (nu1[1] - vy) / dt, (nu1[2] - w) / dt
        w2 = w * w
        g = self.g

        def acc(px, py):   # acceleration of a chassis point (B components)
            return ax0 - aw * py - w * vy - w2 * px, ay0 + aw * px + w * vx - w2 * py

        mx = my = 0.0      # sum_k m_k (g p_k - z_k a_k)
        for m, z, px, py in ((self.m_links, self.z_links, self.clx, self.cly),
                             (self.m_pay, self.z_pay, self.ppx, self.ppy)):
            if m > 0.0:
                a0, a1 = acc(px, py)
                mx += m * (g * px - z * a0)
                my += m * (g * py - z * a1)
        b = self.b
        for i in range(4):
            c, s = self.cs[i], self.sn[i]
            f0, f1 = nu0[3 + i], nu1[3 + i]
            fdd = (f1 - f0) / dt
            for m, z, lev in ((self.m_fork, self.z_fork, 0.5 * b), (self.m_wheel, self.z_wheel, b)):
                px, py = self.psx[i] + lev * c, self.psy[i] + lev * s
                a0, a1 = acc(px, py)
                # -c_k n phidd + c_k phid (2 w - phid) u, n = (-s, c), u = (c, s)
                k = lev * f0 * (2.0 * w - f0)
                a0 += lev * s * fdd + k * c
                a1 += -lev * c * fdd + k * s
                mx += m * (g * px - z * a0)
                my += m * (g * py - z * a1)
        # min-norm loads at the contact points: (sum v v^T) coef = [W, mx, my], v = [1, x, y]
        xs, ys = self.pwx, self.pwy
        sx, sy = xs[0] + xs[1] + xs[2] + xs[3], ys[0] + ys[1] + ys[2] + ys[3]
        sxx = sum(x * x for x in xs)
        syy = sum(y * y for y in ys)
        sxy = sum(xs[i] * ys[i] for i in range(4))
        a = ((4.0, sx, sy), (sx, sxx, sxy), (sy, sxy, syy))
        rhs = (self.m_all * g, mx, my)
        det = (a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1]) - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0])
               + a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]))
        cof = []
        for col in range(3):
            m3 = [list(r) for r in a]
            for r in range(3):
                m3[r][col] = rhs[r]
            cof.append((m3[0][0] * (m3[1][1] * m3[2][2] - m3[1][2] * m3[2][1])
                        - m3[0][1] * (m3[1][0] * m3[2][2] - m3[1][2] * m3[2][0])
                        + m3[0][2] * (m3[1][0] * m3[2][1] - m3[1][1] * m3[2][0])) / det)
        return [max(cof[0] + cof[1] * xs[i] + cof[2] * ys[i], 0.0) for i in range(4)]

    def set_ground(self, kc, kr, kt, eps_c, eps_r, eps_t) -> None:
        """Coulomb magnitudes per wheel (contact mu Q, rolling M_R, turning M_T) and eps."""
        self.kmax_c = [float(x) for x in kc]
        self.kmax_r = [float(x) for x in kr]
        self.kmax_t = [float(x) for x in kt]
        self.set_eps(eps_c, eps_r, eps_t)

    def set_eps(self, eps_c, eps_r, eps_t) -> None:
        """Regularisation speeds of the contact, rolling and turning laws."""
        self.e2c, self.e2r, self.e2t = eps_c * eps_c, eps_r * eps_r, eps_t * eps_t

    def set_state(self, pose, phi, rho, nu) -> None:
        self.x, self.y, self.th = (float(v) for v in pose)
        self.phi = [float(v) for v in phi]
        self.rho = [float(v) for v in rho]
        self.nu = [float(v) for v in nu]
        self._config()
        self.kc, self.kr, self.kt = self._weights(self.nu)
        self.last = None
        self.work_diss = 0.0
        self.work_motor = 0.0

    def _config(self) -> None:
        """Trigonometry of the steer angles: ``psi = beta - phi`` by the addition theorem."""
        b = self.b
        cp = [math.cos(v) for v in self.phi]
        sp = [math.sin(v) for v in self.phi]
        cb, sb = self.cb, self.sb
        cs = [cb[i] * cp[i] + sb[i] * sp[i] for i in range(4)]
        sn = [sb[i] * cp[i] - cb[i] * sp[i] for i in range(4)]
        self.pwx = [self.psx[i] + b * cs[i] for i in range(4)]
        self.pwy = [self.psy[i] + b * sn[i] for i in range(4)]
        self.cs, self.sn, self.cp, self.sp = cs, sn, cp, sp

    def _weights(self, nu):
        """IRLS weights ``k = K / sqrt(z^2 + eps^2)`` and the dissipative velocities ``z``."""
        vx, vy, w = nu[0], nu[1], nu[2]
        b, r = self.b, self.r
        kc, kr, kt, z = [], [], [], []
        for i in range(4):
            fd, rd = nu[3 + i], nu[7 + i]
            c, s = self.cs[i], self.sn[i]
            zx = vx - w * self.pwy[i] + b * s * fd - r * c * rd
            zy = vy + w * self.pwx[i] - b * c * fd - r * s * rd
            zt = w - fd
            kc.append(self.kmax_c[i] / math.sqrt(zx * zx + zy * zy + self.e2c))
            kr.append(self.kmax_r[i] / math.sqrt(rd * rd + self.e2r))
            kt.append(self.kmax_t[i] / math.sqrt(zt * zt + self.e2t))
            z.append((zx, zy, rd, zt))
        self.z = z
        return kc, kr, kt

    def step(self, g_rho, g_phi) -> int:
        """One step with roll torques ``g_rho`` and steer torques ``g_phi`` (4 each).

        Returns the number of IRLS iterations used. Written for CPython speed: locals only,
        no allocation inside the iteration beyond a few small lists.
        """
        dt = self.dt
        nu = self.nu
        self.q_step = self.q          # the loads this step's contacts use (truth reports them)
        vx, vy, w = nu[0], nu[1], nu[2]
        s1, h, b, r, mt = self.s1, self.h, self.b, self.r, self.mt
        dphi, ispin = self.dphi, self.ispin
        cs, sn, cp, sp = self.cs, self.sn, self.cp, self.sp
        pwx, pwy = self.pwx, self.pwy
        px = self.pcx + s1 * (cs[0] + cs[1] + cs[2] + cs[3])
        py = self.pcy + s1 * (sn[0] + sn[1] + sn[2] + sn[3])
        mww = self.iw0 + 2.0 * s1 * h * (cp[0] + cp[1] + cp[2] + cp[3])
        # rhs = M nu + dt (Q - c): core rows first, then one row per phi_i and rho_i.
        w2 = w * w
        r0 = mt * vx - py * w + dt * (mt * w * vy + w2 * px)
        r1 = mt * vy + px * w - dt * (mt * w * vx - w2 * py)
        r2 = -py * vx + px * vy + mww * w - dt * w * (px * vx + py * vy)
        hb, bb, hh, rr = h * b, b * b, h * h, r * r
        geo = []          # per wheel, constants of this step
        z0 = []
        for i in range(4):
            f = nu[3 + i]
            c, s, cpi, spi = cs[i], sn[i], cp[i], sp[i]
            bw = -(s1 * h * cpi + dphi)                  # M[w, phi_i]
            gi = dt * s1 * f * (2.0 * w - f)
            r0 += s1 * s * f - gi * c
            r1 += -s1 * c * f - gi * s
            r2 += bw * f + h * gi * spi
            cphi = -s1 * (w * (c * vx + s * vy) - w2 * h * spi)
            rphi = s1 * s * vx - s1 * c * vy + bw * w + dphi * f + dt * (g_phi[i] - cphi)
            rrho = ispin * nu[7 + i] + dt * g_rho[i]
            # Dissipative velocities at the start of the step (for the energy account).
            rdi = nu[7 + i]
            z0.append((vx - w * pwy[i] + b * s * f - r * c * rdi,
                       vy + w * pwx[i] - b * c * f - r * s * rdi, rdi, w - f))
            geo.append((s, c, s * s, s * c, c * c, bw, hh + 2.0 * hb * cpi + bb, hb * cpi + bb,
                        h * spi, pwx[i], pwy[i], rphi, rrho))
        kc, kr, kt = self.kc, self.kr, self.kt
        kmc, kmr, kmt = self.kmax_c, self.kmax_r, self.kmax_t
        e2c, e2r, e2t = self.e2c, self.e2r, self.e2t
        tol = self.tol
        it = 0
        while True:
            it += 1
            # Core of H and its Schur complement over the eight diagonal unknowns. Per wheel
            # the phi column is u = [beta s, -beta c, u2] (beta = s1 + k b) and the rho column
            # v = k r [-c, -s, h sin phi]: the products below are u u^T / d and v v^T / e.
            a00 = a11 = mt
            a01 = 0.0
            a02, a12, a22 = -py, px, mww
            q0, q1, q2 = r0, r1, r2
            cols = []
            for i in range(4):
                (s, c, ss, sc, cc, bw, g22, gwp, hsp, x, y, rphi, rrho) = geo[i]
                k = dt * kc[i]
                ktt = dt * kt[i]
                beta = s1 + k * b
                u2 = bw - k * gwp - ktt
                iu = 1.0 / (dphi + k * bb + ktt)
                kr_ = k * r
                iv = 1.0 / (ispin + kr_ * r + dt * kr[i])
                bu = beta * beta * iu
                bv = kr_ * kr_ * iv
                t = beta * u2 * iu
                tvh = bv * hsp
                a00 += k - bu * ss - bv * cc
                a11 += k - bu * cc - bv * ss
                a01 += (bu - bv) * sc
                a02 -= k * y + s * t - c * tvh
                a12 += k * x + c * t + s * tvh
                a22 += k * g22 + ktt - u2 * u2 * iu - tvh * hsp
                tu = rphi * iu
                tv = rrho * iv
                btu = beta * tu
                ktv = kr_ * tv
                q0 -= s * btu - c * ktv
                q1 += c * btu + s * ktv
                q2 -= u2 * tu + hsp * ktv
                cols.append((beta * iu, u2 * iu, tu, kr_ * iv, tv))
            # 3x3 SPD solve (Cholesky) of the Schur complement.
            l00 = math.sqrt(a00)
            l10 = a01 / l00
            l20 = a02 / l00
            l11 = math.sqrt(a11 - l10 * l10)
            l21 = (a12 - l20 * l10) / l11
            l22 = math.sqrt(a22 - l20 * l20 - l21 * l21)
            y0 = q0 / l00
            y1 = (q1 - l10 * y0) / l11
            x2 = (q2 - l20 * y0 - l21 * y1) / (l22 * l22)
            x1 = (y1 - l21 * x2) / l11
            x0 = (y0 - l10 * x1 - l20 * x2) / l00
            # Back substitution, the dissipative velocities z and the next weights.
            out = [x0, x1, x2, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
            nkc = [0.0] * 4
            nkr = [0.0] * 4
            nkt = [0.0] * 4
            z = []
            moved = False
            for i in range(4):
                biu, u2iu, tu, kriv, tv = cols[i]
                g = geo[i]
                s, c = g[0], g[1]
                fd = tu - biu * (s * x0 - c * x1) - u2iu * x2
                rd = tv + kriv * (c * x0 + s * x1 - g[8] * x2)
                out[3 + i] = fd
                out[7 + i] = rd
                zx = x0 - x2 * g[10] + b * s * fd - r * c * rd
                zy = x1 + x2 * g[9] - b * c * fd - r * s * rd
                zt = x2 - fd
                z.append((zx, zy, rd, zt))
                a = kmc[i] / math.sqrt(zx * zx + zy * zy + e2c)
                bq = kmr[i] / math.sqrt(rd * rd + e2r)
                ct = kmt[i] / math.sqrt(zt * zt + e2t)
                nkc[i], nkr[i], nkt[i] = a, bq, ct
                # Converged when every weight moved by less than tol of itself (a zero weight,
                # e.g. mu = 0, stays zero and counts as converged).
                if (abs(a - kc[i]) > tol * kc[i] or abs(bq - kr[i]) > tol * kr[i]
                        or abs(ct - kt[i]) > tol * kt[i]):
                    moved = True
            if not moved or it >= self.max_iter:
                break
            kc, kr, kt = nkc, nkr, nkt
        # Forces applied in this step: the weights of the final solve times its velocities.
        # Energy account: the work of these (constant) forces over the step, with the velocity
        # going linearly from nu_n to nu_n+1, i.e. at the mean velocity. With it the kinetic
        # energy identity of the discrete step is exact up to the configuration terms.
        p_diss = 0.0
        p_mot = 0.0
        for i in range(4):
            zx, zy, rd, zt = z[i]
            ax, ay, ar, at = z0[i]
            p_diss += 0.5 * (kc[i] * (zx * (zx + ax) + zy * (zy + ay)) + kr[i] * rd * (rd + ar)
                             + kt[i] * zt * (zt + at))
            p_mot += 0.5 * (g_rho[i] * (rd + ar) + g_phi[i] * (out[3 + i] + nu[3 + i]))
        self.work_diss += dt * p_diss
        self.work_motor += dt * p_mot
        self.z = z
        self.last = (kc, kr, kt, z)
        self.kc, self.kr, self.kt = nkc, nkr, nkt
        # Configuration (symplectic Euler).
        thm = self.th + 0.5 * dt * x2
        c, s = math.cos(thm), math.sin(thm)
        self.x += dt * (c * x0 - s * x1)
        self.y += dt * (s * x0 + c * x1)
        self.th += dt * x2
        phi, rho = self.phi, self.rho
        for i in range(4):
            phi[i] += dt * out[3 + i]
            rho[i] += dt * out[7 + i]
        nu_prev = self.nu
        self.nu = out
        self._config()
        if self.transfer:
            qs = self.transfer_loads(nu_prev, out)
            lag = self.load_lag
            self.set_loads([q + lag * (qn - q) for q, qn in zip(self.q, qs)], self.mu_w)
        return it

    def energy(self) -> float:
        """Kinetic energy ``nu^T M nu / 2`` at the current state, from the closed-form M."""
        nu = self.nu
        vx, vy, w = nu[0], nu[1], nu[2]
        s1, h, dphi = self.s1, self.h, self.dphi
        cs, sn, cp = self.cs, self.sn, self.cp
        px = self.pcx + s1 * (cs[0] + cs[1] + cs[2] + cs[3])
        py = self.pcy + s1 * (sn[0] + sn[1] + sn[2] + sn[3])
        mww = self.iw0 + 2.0 * s1 * h * (cp[0] + cp[1] + cp[2] + cp[3])
        e = self.mt * (vx * vx + vy * vy) + 2.0 * w * (px * vy - py * vx) + mww * w * w
        for i in range(4):
            f = nu[3 + i]
            bw = -(s1 * h * cp[i] + dphi)
            e += 2.0 * f * (s1 * sn[i] * vx - s1 * cs[i] * vy + bw * w) + dphi * f * f
            e += self.ispin * nu[7 + i] ** 2
        return 0.5 * e

    def dissipative(self):
        """``(f, z)``: forces and velocities (16 each, ``jd`` row order) of the last step."""
        kc, kr, kt, z = self.last
        f = [0.0] * 16
        zz = [0.0] * 16
        for i in range(4):
            zx, zy, zr, zt = z[i]
            f[2 * i], f[2 * i + 1] = -kc[i] * zx, -kc[i] * zy
            f[8 + i] = -kr[i] * zr
            f[12 + i] = -kt[i] * zt
            zz[2 * i], zz[2 * i + 1], zz[8 + i], zz[12 + i] = zx, zy, zr, zt
        return f, zz
