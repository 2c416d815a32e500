"""Simulated drives: saturation, watchdog, encoder quantisation and noise, CAN frames."""

import math

import can
import numpy as np
import pytest

import pcwproto
from pcwsim.plant.drives import STATUS_DISABLED, STATUS_FAULT, STATUS_OK, Drives, wrap_angle
from pcwsim.plant.drives_can import DrivesCan
from pcwsim.plant.plant import Plant


def test_commands_saturate_at_the_actuator_limits():
    d = Drives(Plant(), roll_limit=20.0, steer_limit=10.0)
    got = d.command([30.0, -15.0, 19.0, 9.0, -25.0, 0.0, 1.0, 10.5])
    np.testing.assert_array_equal(got, [20.0, -10.0, 19.0, 9.0, -20.0, 0.0, 1.0, 10.0])
    assert d.n_saturated == 4
    np.testing.assert_array_equal(d.torque(), got)


def test_no_torque_before_the_first_command_and_after_the_watchdog():
    p = Plant()
    d = Drives(p, timeout_s=0.010)
    assert np.all(d.torque() == 0.0)
    assert np.all(d.status() == STATUS_DISABLED)
    d.command(np.full(8, 1.0))
    assert np.all(d.status() == STATUS_OK)
    applied = []
    d.advance(0.020, record=lambda pl: applied.append(pl.gamma[0]))
    applied = np.array(applied)
    n_on = int(round(0.010 / p.dt))
    # The command is applied up to the timeout (inclusive), then the drive cuts the torque.
    assert np.all(applied[:n_on] == 1.0) and np.all(applied[n_on + 1:] == 0.0)
    assert np.all(d.status() == STATUS_DISABLED)
    d.command(np.full(8, 2.0), wheels=(1,))            # only drive 2 comes back
    np.testing.assert_array_equal(d.torque(), [0, 0, 2, 2, 0, 0, 0, 0])
    assert d.status().tolist() == [STATUS_DISABLED, STATUS_OK, STATUS_DISABLED, STATUS_DISABLED]


def test_injected_fault_cuts_torque_and_reports_fault():
    d = Drives(Plant())
    d.command(np.full(8, 1.0))
    d.fault[2] = True
    np.testing.assert_array_equal(d.torque(), [1, 1, 1, 1, 0, 0, 1, 1])
    assert d.status()[2] == STATUS_FAULT


def test_encoder_readings_are_quantised_and_wrapped():
    p = Plant()
    p.reset(phi=(3.0, -3.1, 0.5, 7.0), twist=(0.31, -0.17, 0.23))
    p.advance(np.zeros(8), 0.01)
    d = Drives(p, angle_res=1e-4, vel_res=2e-3)
    m = d.measure()
    q, qd = p.joint_state()
    for key, truth, res in (("steer_angle", wrap_angle(q[1::2]), 1e-4),
                            ("roll_vel", qd[0::2], 2e-3), ("steer_vel", qd[1::2], 2e-3)):
        v = m[key]
        np.testing.assert_allclose(v / res, np.round(v / res), atol=1e-6)
        assert np.max(np.abs(v - truth)) <= 0.5 * res + 1e-12
    assert np.all(m["steer_angle"] > -math.pi - 1e-4) and np.all(m["steer_angle"] <= math.pi + 1e-4)
    assert q[7] > math.pi                                # wrapped, not clipped
    assert m["steer_angle"][3] == pytest.approx(q[7] - 2 * math.pi, abs=1e-4)


def test_wrap_angle_convention():
    np.testing.assert_allclose(wrap_angle([math.pi, -math.pi, 3 * math.pi, 0.1]),
                               [math.pi, math.pi, math.pi, 0.1])


def test_encoder_noise_is_seeded():
    def readings(seed):
        p = Plant()
        p.reset(twist=(0.2, 0.0, 0.1))
        d = Drives(p, noise_angle=1e-3, noise_roll_vel=0.05, noise_steer_vel=0.05, seed=seed)
        return np.array([d.measure()["roll_vel"] for _ in range(400)])

    a, b, c = readings(1), readings(1), readings(2)
    np.testing.assert_array_equal(a, b)
    assert np.any(a != c)
    assert np.std(a[:, 0]) == pytest.approx(0.05, rel=0.15)


# ----- CAN ------------------------------------------------------------------------------
def cmd12(t1, s1, t2, s2, counter):
    return pcwproto.encode_data("DriveCmd12", {"TorqueRoll1": t1, "TorqueSteer1": s1,
                                               "TorqueRoll2": t2, "TorqueSteer2": s2}, counter)


def cmd34(t3, s3, t4, s4, counter):
    return pcwproto.encode_data("DriveCmd34", {"TorqueRoll3": t3, "TorqueSteer3": s3,
                                               "TorqueRoll4": t4, "TorqueSteer4": s4}, counter)


def decode(can_id, data):
    return pcwproto.decode(can.Message(arbitration_id=can_id, data=data, dlc=len(data),
                                       is_extended_id=False))


def test_can_commands_drive_the_plant_and_states_answer():
    p = Plant()
    p.reset(phi=np.arctan2(np.sin(np.radians([45, 135, 225, 315])),
                           np.cos(np.radians([45, 135, 225, 315]))))     # all wheels along +x
    dc = DrivesCan(p)
    id12 = pcwproto.message("DriveCmd12").frame_id
    id34 = pcwproto.message("DriveCmd34").frame_id
    for k in range(20):
        assert dc.rx(id12, cmd12(2.0, 0.1, 2.0, -0.1, k % 16))
        assert dc.rx(id34, cmd34(2.0, 0.1, 2.0, -0.1, k % 16))
        dc.advance(0.002)
        out = dc.tx()
        assert [i for i, _ in out] == [pcwproto.message(n).frame_id for n in
                                       ("Drive1State", "Drive2State", "Drive3State", "Drive4State")]
        frames = [decode(i, data) for i, data in out]
        assert all(f.counter == k % 16 for f in frames)
    np.testing.assert_allclose(p.gamma, [2.0, 0.1, 2.0, -0.1, 2.0, 0.1, 2.0, -0.1])
    q, qd = p.joint_state()
    for i, f in enumerate(frames):
        assert f["DriveStatus"] == "OK"
        assert f["RollVel"] == pytest.approx(qd[2 * i], abs=1e-3 + 1e-9)
        assert f["SteerVel"] == pytest.approx(qd[2 * i + 1], abs=1e-3 + 1e-9)
        assert f["SteerAngle"] == pytest.approx(wrap_angle(q[2 * i + 1]), abs=5e-5 + 1e-9)
    assert qd[0] > 0.3 and p.pose[0] > 1e-4             # it did roll forward
    assert dc.tx() == []                                 # nothing owed without a command


def test_can_rejects_bad_crc_and_repeated_counter_and_keeps_the_last_command():
    p = Plant()
    dc = DrivesCan(p)
    id12 = pcwproto.message("DriveCmd12").frame_id
    assert dc.rx(id12, cmd12(1.0, 0.0, 1.0, 0.0, 3))
    bad = bytearray(cmd12(5.0, 0.0, 5.0, 0.0, 4))
    bad[-1] ^= 0xFF
    assert not dc.rx(id12, bytes(bad))
    assert not dc.rx(id12, cmd12(5.0, 0.0, 5.0, 0.0, 3))     # same counter again
    assert not dc.rx(0x123, b"\x00" * 8)                      # not ours: ignored, not counted
    assert dc.rejects == {"BAD_CRC": 1, "REPEATED": 1}
    assert dc.drives.torque()[0] == 1.0
    assert len(dc.tx()) == 2


def test_can_timeout_when_commands_stop():
    p = Plant()
    dc = DrivesCan(p, timeout_s=0.006)
    id12 = pcwproto.message("DriveCmd12").frame_id
    dc.rx(id12, cmd12(3.0, 0.0, 3.0, 0.0, 0))
    dc.advance(0.004)
    assert p.gamma[0] == 3.0
    dc.advance(0.004)                                     # no command for 8 ms
    assert p.gamma[0] == 0.0
    assert dc.drives.status()[0] == STATUS_DISABLED
