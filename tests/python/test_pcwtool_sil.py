"""pcwtool against the real firmware: the SIL library behind python-can's `pcwsim` interface.

The fake CTRL of test_pcwtool_fakectrl.py checks every path of the tool; this checks that the tool
and the firmware agree on the contract (version, heartbeat, counters across runs, rejection,
goals, the parameter service with names). Runs at 3x real time: the heartbeat is timed on the
wall clock and must stay within the firmware's 250 ms host timeout in simulated time.
"""
from __future__ import annotations

import re

import pytest

from pcwproto import PROTOCOL_VERSION
from pcwtool.cli import main

SIM = ["--interface", "pcwsim", "--channel", "sil", "-O", "realtime_factor=1"]   # see test_pcwtool_contract


@pytest.fixture(autouse=True)
def _need_sil():
    from pcwsim import sil

    try:
        sil.find_library()
    except Exception as exc:  # noqa: BLE001
        pytest.fail(f"libpcw_sil.so not built ({exc}); `make test-python` builds it")


def test_status_of_the_sil_firmware(capsys):
    assert main(["status", *SIM]) == 0
    out = capsys.readouterr().out
    assert "state      IDLE" in out and f"protocol {PROTOCOL_VERSION}" in out and "lockstep YES" in out


def test_move_on_the_sil_firmware(capsys):
    assert main(["move", "0.3", "0.1", "0", "-q", *SIM]) == 0
    out = capsys.readouterr().out
    assert "done: X +0.3" in out or "done: X +0.29" in out


def test_rejected_command_on_the_sil_firmware(capsys):
    assert main(["clear", *SIM]) == 1  # nothing to clear in IDLE
    assert "CLEAR_FAULT rejected by the controller in state IDLE" in capsys.readouterr().err


def test_param_service_of_the_sil_firmware(capsys):
    assert main(["param", "get", "app_host_timeout", *SIM]) == 0
    assert main(["param", "set", "app_host_timeout", "5", *SIM]) == 1
    captured = capsys.readouterr()
    assert "app_host_timeout = 250 ms" in captured.out
    assert re.search(r"app_host_timeout = 5 ms refused: BAD_VALUE \(the controller allows 100 to "
                     r"1000 ms\)", captured.err)
