"""Reference controller (MATH.md §7): frame conversion, the law, and a closed loop on the
reference's own rigid-body model (no slip) with the resistances as the plant has them."""
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from pcwsim.reference import control as ctrl, distribution as dist, dynamics as dyn
from pcwsim.reference import ground, kinematics as kin, trajectory as tr
from pcwsim.reference.params import Params
from pcwsim.reference.testing import accels, phis, twists

P = Params()


@settings(max_examples=100, deadline=None)
@given(st.floats(0.1, 0.9), st.floats(-3, 3), st.floats(-3, 3), st.floats(-3, 3))
def test_world_to_base_accel_is_the_derivative_of_the_base_twist(tau, gx, gy, gth):
    traj = tr.Trajectory((0.1, 0.2, 0.3), (gx, gy, gth), 2.0)
    h = 1e-5

    def vb(t):
        pose, vel, _ = traj.eval(t)
        return ctrl.world_to_base_vel(pose[2], vel)

    t = tau * 2.0
    pose, vel, acc = traj.eval(t)
    fd = (vb(t + h) - vb(t - h)) / (2 * h)
    np.testing.assert_allclose(ctrl.world_to_base_accel(pose[2], vb(t), acc), fd, atol=1e-6)


@settings(max_examples=100, deadline=None)
@given(phis, twists, accels, st.sampled_from(list(dist.Scheme)), st.booleans())
def test_on_the_reference_the_step_is_inverse_dynamics(phi, xd, acc_w, scheme, comp):
    # When the estimate sits exactly on the reference (no error, empty integral), F* is the
    # model's inverse dynamics of the reference acceleration.
    qd = kin.J_I(P, phi) @ xd
    dt = 0.002
    s = ctrl.CtrlState(pose=np.array([0.5, -0.2, 0.4]))
    pose1 = kin.odometry_step(s.pose, xd, dt)
    out = ctrl.step(P, s, phi, qd, dt, pose1, ctrl.base_to_world_vel(pose1[2], xd), acc_w,
                    scheme, comp, limits=False)
    xdd = ctrl.world_to_base_accel(pose1[2], xd, acc_w)
    np.testing.assert_allclose(out.f_star, ctrl.inverse_dynamics(P, phi, xd, xdd, comp), atol=1e-9)
    np.testing.assert_allclose(out.pose, pose1)
    np.testing.assert_allclose(s.integral, 0.0, atol=1e-15)
    assert out.slip_mask == 0


def test_integral_is_clamped_and_frozen_after_a_scaled_step():
    s = ctrl.CtrlState()
    phi, qd = np.zeros(4), np.zeros(8)
    for _ in range(30):
        out = ctrl.step(P, s, phi, qd, 0.1, [0.01, -0.01, 0.01], np.zeros(3), np.zeros(3))
        assert not out.flags & dist.FLAG_SCALED
    np.testing.assert_allclose(s.integral, P.int_limit * np.array([1, -1, 1]))
    # A 1 m error through Kp asks for 12.6 kN: scaled, and the integral freezes after it.
    s2 = ctrl.CtrlState(integral=np.array([0.001, 0.0, 0.0]))
    out = ctrl.step(P, s2, phi, qd, 0.01, [1.0, 0.0, 0.0], np.zeros(3), np.zeros(3))
    assert out.flags & dist.FLAG_SCALED and s2.last_scaled
    np.testing.assert_allclose(s2.integral, [0.01, 0.0, 0.0])     # 0.001 + 1 m * 0.01 s, clamped
    s2.integral = np.array([0.002, 0.0, 0.0])
    ctrl.step(P, s2, phi, qd, 0.01, [1.0, 0.0, 0.0], np.zeros(3), np.zeros(3))
    np.testing.assert_allclose(s2.integral, [0.002, 0.0, 0.0])    # frozen


def test_slip_flag():
    phi = np.array([0.3, 1.0, -2.0, 0.5])
    qd = kin.J_I(P, phi) @ np.array([0.5, 0.0, 0.0])
    qd[0] += 2.0                                 # wheel 1 spins 0.11 m/s faster than the rest
    out = ctrl.step(P, ctrl.CtrlState(), phi, qd, 0.002, np.zeros(3), np.zeros(3), np.zeros(3))
    assert out.flags & ctrl.FLAG_SLIP and out.slip_mask & 1
    np.testing.assert_allclose(out.slip, np.hypot(out.slip_residual[0::2], out.slip_residual[1::2]))


# The closed loops below integrate the plant explicitly at 2 ms with the controller at 4 ms: they
# need resistances that are smooth on that time scale, so both use eps_twist = 0.5 rad/s (the
# default, 0.01 rad/s, is a stiff twist resistance, h/b amplified into the yaw; it is exercised
# against a 50 us plant in tests/c/core/test_ctrl.c and against the implicit plant in SIL).
P_SOFT = P.with_(eps_twist=0.5)


def simulate(scheme, compensation, limits, T=2.5, dt=0.004, sub=2, tail=0.2, P=P_SOFT):
    """Reference rigid-body plant, Lambda* xdd + mu* = J_I^T Gamma + F_res, with the same
    smooth-sign resistances the controller models: with compensation the model is exact."""
    traj = tr.Trajectory((0.0, 0.0, 0.0), (2.0, 1.0, 0.0), T)
    pose, xd, phi = np.zeros(3), np.zeros(3), np.zeros(4)
    s = ctrl.CtrlState()
    err, est, peak = [], [], 0.0
    for k in range(int((T + tail) / dt)):
        t = k * dt
        qd = kin.J_I(P, phi) @ xd
        ref = traj.eval(t + dt)
        out = ctrl.step(P, s, phi, qd, dt, *ref, scheme, compensation, limits)
        peak = max(peak, float(np.max(np.abs(out.gamma) / P.T_lim)))
        est.append(np.hypot(out.e_p[0], out.e_p[1]))
        h = dt / sub
        for _ in range(sub):            # semi-implicit Euler on the plant
            L, mu = dyn.model(P, phi, xd)
            F = kin.J_I(P, phi).T @ out.gamma + ground.F_res(P, phi, xd) - mu
            xd = xd + h * np.linalg.solve(L, F)
            phi = phi + h * (kin.J_I(P, phi)[1::2] @ xd)
            pose = kin.odometry_step(pose, xd, h)
        e = traj.eval(t + dt)[0] - pose
        err.append(np.hypot(e[0], e[1]))
    return np.array(err), np.array(est), peak


def test_closed_loop_tracks_and_compensation_helps(capsys):
    # MIF-1 vs MIF-2 on an exact plant: the tracking error the controller sees (reference minus
    # its odometry) comes only from the one-step delay when compensating; the true error also
    # carries the odometry's O(dt) integration lag (xhat held over each tick).
    true_on, est_on, _ = simulate(dist.Scheme.MIFDC, True, False)
    true_off, est_off, _ = simulate(dist.Scheme.MIFDC, False, False)
    with capsys.disabled():   # shown in `make test`
        print(f"\n[reference] MIFDC: max tracking error (estimate) {1e3 * est_on.max():.2f} mm with compensation, "
              f"{1e3 * est_off.max():.2f} mm without; true {1e3 * true_on.max():.2f} / "
              f"{1e3 * true_off.max():.2f} mm; final true {1e3 * true_on[-1]:.2f} / {1e3 * true_off[-1]:.2f} mm")
    assert est_on.max() < 2e-3
    assert est_off.max() > 5 * est_on.max()
    assert true_on.max() < 8e-3 and true_on[-1] < 1e-3 < true_off[-1]


def test_closed_loop_with_limits_stays_within_them(capsys):
    # MTN needs up to 1.4 T_lim on this move from radial wheels: the redistribution holds it.
    _, est_nolim, peak_nolim = simulate(dist.Scheme.MTN, True, False, tail=0.0)
    _, est, peak = simulate(dist.Scheme.MTN, True, True, tail=0.0)
    with capsys.disabled():   # shown in `make test`
        print(f"\n[reference] MTN: peak |G|/T_lim {peak_nolim:.2f} without limits, {peak:.2f} with; "
              f"max error {1e3 * est_nolim.max():.2f} / {1e3 * est.max():.2f} mm")
    assert peak_nolim > 1.1 and peak <= 1.0 + 1e-9
    assert est.max() < 3e-3


@settings(max_examples=200, deadline=None)
@given(phis, twists, st.tuples(*[st.floats(-2, 2)] * 9).map(np.array), st.sampled_from(list(dist.Scheme)),
       st.booleans(), st.booleans(), st.floats(0.0, 0.2))
def test_workspace_step_equals_step(phi, xd, ref, scheme, comp, limits, slipq):
    # The preallocated step of the benchmark is the same computation as step().
    ws = ctrl.Workspace(P)
    s1, s2 = ctrl.CtrlState(pose=np.array([0.1, 0.2, 0.3])), ctrl.CtrlState(pose=np.array([0.1, 0.2, 0.3]))
    qd = kin.J_I(P, phi) @ xd
    qd[3] += slipq / P.b
    for _ in range(3):
        a = ctrl.step(P, s1, phi, qd, 0.004, ref[:3], ref[3:6], ref[6:], scheme, comp, limits)
        g, lim, flags, dl = ws.step(s2, phi, qd, 0.004, ref[:3], ref[3:6], ref[6:], scheme, comp, limits)
        np.testing.assert_allclose(ws.F, a.f_star, rtol=1e-10, atol=1e-8)
        np.testing.assert_allclose(g, a.gamma, rtol=1e-9, atol=1e-8)
        assert (lim, flags) == (a.limited, a.flags) and dl == pytest.approx(a.delivered, abs=1e-12)
        np.testing.assert_allclose(s2.pose, s1.pose, atol=1e-14)
        np.testing.assert_allclose(s2.integral, s1.integral, atol=1e-14)
