"""`stride sim --realtime`: the firmware on its real-time clock driving the MuJoCo robot,
announced as `LINK tcp:...` for the console; `--link sim` starts it, commands it, and
stops it with no process left behind."""

from __future__ import annotations

import os
import time
from pathlib import Path

from stride.link import catalogue as cat
from stride.link.client import LinkClient


def children(pid: int) -> list[int]:
    out = []
    for task in Path(f"/proc/{pid}/task").iterdir():
        text = (task / "children").read_text().split()
        out += [int(x) for x in text]
    return out


def test_console_link_sim_starts_commands_and_stops_the_simulation():
    c = LinkClient.open("sim")
    proc = c.transport.proc
    try:
        kids = children(proc.pid)
        assert kids, "the simulation runs the firmware as a child process"
        assert any("stride_fw" in Path(f"/proc/{k}/cmdline").read_text() for k in kids)
        assert c.check_version(5.0) == cat.PROTOCOL_VERSION
        end = time.monotonic() + 10
        while cat.state_name(int(c.wait_heartbeat(5.0)["state"])) == "booting" and time.monotonic() < end:
            pass
        c.torque(True)
        c.posture(True)
        end = time.monotonic() + 15
        while c.status()["state"] != "standing" and time.monotonic() < end:
            time.sleep(0.1)
        assert c.status()["state"] == "standing"
        assert c.status()["torque_on"]
    finally:
        c.close()
    assert proc.poll() is not None, "the simulation is still running after close"
    for k in kids:
        assert not os.path.exists(f"/proc/{k}") or "zombie" in Path(f"/proc/{k}/status").read_text().lower()
