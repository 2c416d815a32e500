"""CAN glue of the simulated drives: DriveCmd12/34 in, Drive1State..Drive4State out.

Frames are raw ``(can_id, data)`` pairs, encoded and decoded only through ``pcwproto`` (the
DBC, E2E CRC and alive counters). The physics (``Plant``) and the drive behaviour (``Drives``)
know nothing of CAN; this module is the whole protocol surface of the simulated drives.

Behaviour, as a drive node on the bus:
- A DriveCmd frame is checked (length, CRC, range, then its alive counter with a
  ``CounterReceiver``); a rejected frame is counted in ``rejects`` and changes nothing, so the
  drives keep their last command until their watchdog (``Drives.timeout_s``) disables them.
- Each accepted DriveCmd12 is answered by Drive1State and Drive2State (DriveCmd34 by Drive3State
  and Drive4State), as protocol/pcw.dbc describes. The answers are produced by ``tx()`` and
  carry the encoder state at the time ``tx()`` is called (after the plant has integrated the
  control period, in the SIL order), each message with its own alive counter.
"""

from __future__ import annotations

import can
import numpy as np

import pcwproto

from .drives import Drives

CMD_WHEELS = {"DriveCmd12": (0, 1), "DriveCmd34": (2, 3)}
STATE_NAMES = ("Drive1State", "Drive2State", "Drive3State", "Drive4State")


def _signal_scale(msg_name: str, sig_name: str) -> float:
    return float(pcwproto.message(msg_name).get_signal_by_name(sig_name).scale)


def _signal_max(msg_name: str, sig_name: str) -> float:
    return float(pcwproto.message(msg_name).get_signal_by_name(sig_name).maximum)


class DrivesCan:
    """The four drives of ``plant`` on the bus. Options not listed go to ``Drives``.

    The encoder resolutions and ranges default to the DBC's signal scales and limits (read from
    protocol/pcw.dbc, not repeated here).
    """

    def __init__(self, plant, *, max_delta: int = 2, **drive_options):
        opts = {
            "angle_res": _signal_scale("Drive1State", "SteerAngle"),
            "vel_res": _signal_scale("Drive1State", "RollVel"),
            "angle_range": _signal_max("Drive1State", "SteerAngle"),
            "vel_range": _signal_max("Drive1State", "RollVel"),
        }
        opts.update(drive_options)
        self.drives = Drives(plant, **opts)
        self.plant = plant
        self.ids = {name: pcwproto.message(name).frame_id for name in (*CMD_WHEELS, *STATE_NAMES)}
        self._cmd_by_id = {self.ids[n]: n for n in CMD_WHEELS}
        self._rx = {n: pcwproto.CounterReceiver(max_delta) for n in CMD_WHEELS}
        self._tx_counter = {n: pcwproto.CounterSender() for n in STATE_NAMES}
        self._pending: list[int] = []                # wheels owed a state frame
        self.rejects: dict[str, int] = {}
        self.accepted = 0

    # ----- bus side -----------------------------------------------------------------------
    def rx(self, can_id: int, data: bytes) -> bool:
        """Offer one received frame; True if it was a valid DriveCmd and was applied.

        Frames of other IDs are ignored (False, not counted: the bus carries everything).
        """
        name = self._cmd_by_id.get(int(can_id))
        if name is None:
            return False
        msg = can.Message(arbitration_id=int(can_id), data=bytes(data), dlc=len(data),
                          is_extended_id=False)
        try:
            fr = pcwproto.decode(msg, choices=False)
        except pcwproto.ProtocolError as exc:
            reason = getattr(exc, "reason", type(exc).__name__)
            self.rejects[reason] = self.rejects.get(reason, 0) + 1
            return False
        check = self._rx[name].check_counter(fr.counter)
        if not check.accepted:
            self.rejects[check.name] = self.rejects.get(check.name, 0) + 1
            return False
        a, b = CMD_WHEELS[name]
        g = np.zeros(8)
        g[2 * a] = fr[f"TorqueRoll{a + 1}"]
        g[2 * a + 1] = fr[f"TorqueSteer{a + 1}"]
        g[2 * b] = fr[f"TorqueRoll{b + 1}"]
        g[2 * b + 1] = fr[f"TorqueSteer{b + 1}"]
        self.drives.command(g, wheels=(a, b))
        self._pending.extend((a, b))
        self.accepted += 1
        return True

    def advance(self, duration: float, record=None) -> int:
        """Integrate the plant for ``duration`` under the drives' torques."""
        return self.drives.advance(duration, record)

    def tx(self):
        """The state frames owed for the commands accepted since the last call, as
        ``(can_id, data)``, in wheel order of arrival."""
        if not self._pending:
            return []
        m = self.drives.measure()
        out = []
        for i in self._pending:
            name = STATE_NAMES[i]
            data = pcwproto.encode_data(name, {
                "SteerAngle": float(m["steer_angle"][i]),
                "RollVel": float(m["roll_vel"][i]),
                "SteerVel": float(m["steer_vel"][i]),
                "DriveStatus": int(m["status"][i]),
            }, self._tx_counter[name].next())
            out.append((self.ids[name], data))
        self._pending = []
        return out
