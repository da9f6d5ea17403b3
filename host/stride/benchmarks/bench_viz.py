"""The live dashboard against the link: what its subscriber costs the link reader thread
per frame (next to the frame's own cantools decode), how long one full redraw takes (the
redraw rate it allows), and the reader's frame rate through a LinkClient with the dashboard
redrawing at 10 Hz in the main thread next to the same without it."""

from __future__ import annotations

import io
import threading
import time

from ..link import catalogue as cat
from ..link.client import LinkClient
from ..link.transports import Transport


class _Replay(Transport):
    """Frames as fast as the reader takes them (a board at an unbounded telemetry rate)."""

    def __init__(self, frames: list[tuple[int, bytes]], n: int) -> None:
        self.frames, self.n, self.k = frames, n, 0
        self.done = threading.Event()

    def send(self, can_id: int, data: bytes) -> None:
        pass

    def recv(self, timeout: float):
        if self.k >= self.n:
            self.done.set()
            time.sleep(timeout)
            return None
        f = self.frames[self.k % len(self.frames)]
        self.k += 1
        return f


def _telemetry(n_joints: int) -> list[tuple[int, bytes]]:
    out = [cat.encode("Heartbeat", 1, state=3, host_ok=1, torque_on=1, protocol=1, errors=0, queue_depth=1,
                      step_count=3, worst_ratio=0.5)]
    for leg in (0, 1):
        out.append(cat.encode("Balance", 1, leg=leg, support=1, bx=0.1, by=-0.05, bz=0.01))
        out.append(cat.encode("Reaction", 1, leg=leg, fx=0.5, fy=-0.2, fz=15.0))
    for j in range(n_joints):
        out.append(cat.encode("JointTorque", 1, joint=j, dynamic_torque=0.5, static_torque=0.3, ratio=0.4))
        out.append(cat.encode("JointStrength", 1, joint=j, positive=2.0, negative=2.0))
        out.append(cat.encode("ServoStatus", 1, joint=j, servo_id=j + 1, hw_error=0, temperature=40, voltage=12.0,
                              position=0.1, fault=0))
    return out


def _reader_rate(frames, n: int, dash=None, draw: bool = True) -> float:
    tr = _Replay(frames, n)
    client = LinkClient(tr, heartbeat_period=0)
    if dash is not None:
        client.subscribe(dash.state)
    t0 = time.perf_counter()
    if dash is not None and draw:
        from rich.console import Console

        dash.run(Console(file=io.StringIO(), width=150, color_system="truecolor"), tr.done.is_set)
    tr.done.wait()
    rate = n / (time.perf_counter() - t0)
    client.close()
    return rate


def run() -> None:
    from rich.console import Console

    from ..core import CoreModel
    from ..model import load_robot
    from ..model.compiler import pack
    from ..native import REPO_ROOT
    from ..viz.dashboard import Dashboard, LiveState, RobotView

    robot = load_robot(REPO_ROOT / "models" / "ref_biped")
    view = RobotView(robot, CoreModel(pack(robot)))
    frames = _telemetry(len(robot.joints))
    decoded = [cat.decode(*f) for f in frames]
    state = LiveState()
    n = 20000
    t0 = time.perf_counter_ns()
    for k in range(n):
        state(decoded[k % len(decoded)], 0.001 * k)
    sub_ns = (time.perf_counter_ns() - t0) / n
    t0 = time.perf_counter_ns()
    for k in range(n):
        cat.decode(*frames[k % len(frames)])
    dec_ns = (time.perf_counter_ns() - t0) / n
    print(f"dashboard subscriber per frame: {sub_ns:8.0f} ns   cantools decode of the frame {dec_ns:8.0f} ns   "
          f"ratio {sub_ns / dec_ns:5.2f}x")
    dash = Dashboard(state, robot, view)
    con = Console(file=io.StringIO(), width=150, color_system="truecolor")
    reps = 20
    t0 = time.perf_counter()
    for _ in range(reps):
        con.print(dash.frame())
    ms = (time.perf_counter() - t0) / reps * 1000
    print(f"dashboard redraw (snapshot, FK, rich render at 150 columns): {ms:6.1f} ms   allows {1000 / ms:5.0f} Hz")
    n = 200000
    base = _reader_rate(frames, n)
    fed = _reader_rate(frames, n, Dashboard(LiveState(), robot, view), draw=False)
    d = Dashboard(LiveState(), robot, view, hz=10)
    with_dash = _reader_rate(frames, n, d)
    print(f"link reader: {base:8.0f} frames/s alone, {fed:8.0f} feeding the dashboard's state (ratio "
          f"{fed / base:4.2f}), {with_dash:8.0f} with it also redrawing at 10 Hz ({d.renders} redraws; ratio "
          f"{with_dash / base:4.2f}); a 115200 baud serial link carries about 720 frames/s")
