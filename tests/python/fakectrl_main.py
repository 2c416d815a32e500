"""Run one pcwtool command in this process against the fake CTRL (for tests that need a process:
signals, a terminal). Usage:

    python fakectrl_main.py REPORT.json '{"move_duration": 30}' move 1 0 0

The fake controller's options are JSON; the rest is pcwtool's command line (the virtual channel
is added). "MOVING" is printed on stdout when the fake controller starts moving. At the end,
REPORT.json gets pcwtool's exit status and what the fake controller saw.
"""
from __future__ import annotations

import json
import sys
import threading
import time

from pcwtool.cli import main
from test_pcwtool_fakectrl import FakeCtrl, new_channel


def _run() -> int:
    report, options, argv = sys.argv[1], json.loads(sys.argv[2]), sys.argv[3:]
    channel = new_channel()
    rc = None
    with FakeCtrl(channel, **options) as ctrl:
        stop = threading.Event()

        def watch() -> None:
            while not stop.wait(0.01):
                if ctrl.state == "MOVING":
                    print("MOVING", flush=True)
                    return

        watcher = threading.Thread(target=watch, daemon=True)
        watcher.start()
        try:
            rc = main(argv + ["--interface", "virtual", "--channel", channel])
        finally:
            stop.set()
            time.sleep(0.1)  # let the last frames (a DISABLE) be processed before reporting
            with open(report, "w") as f:
                json.dump({"rc": rc, "commands": ctrl.real_commands, "state": ctrl.state,
                           "goal_status": ctrl.goal_status}, f)
    return rc


if __name__ == "__main__":
    raise SystemExit(_run())
