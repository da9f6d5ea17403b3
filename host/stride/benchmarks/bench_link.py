"""Host link, board side (C, -O2) against the host's codec as the reference: a Footprint
command from serial bytes to a validated queued command and its Ack back as serial bytes,
and one telemetry frame encoded and serialised; the host decodes the same traffic with
cantools and the Python deframer."""

from __future__ import annotations

import time

from ..benchtools import bench_exe, instructions_per_call, run_figures
from ..link import catalogue as cat
from ..link.framing import Deframer, encode_frame


def _python_ns(fn, n: int) -> float:
    t0 = time.perf_counter_ns()
    for _ in range(n):
        fn()
    return (time.perf_counter_ns() - t0) / n


def run() -> None:
    exe = bench_exe("bench_link")
    figs = run_figures([str(exe), "200000"])
    can_id, data = cat.encode("Footprint", 1, seq=1, foot=2, frame=0, x=0.1, y=0.05, heading=0.1)
    wire = encode_frame(can_id, data)
    dec = Deframer()

    def host_rx():
        for fid, d in dec.feed(wire):
            cat.decode(fid, d)

    tid, tdata = cat.encode("JointTorque", 1, joint=3, dynamic_torque=0.5, static_torque=-0.5, ratio=0.3)

    def host_tx():
        encode_frame(*cat.encode("JointTorque", 1, joint=3, dynamic_torque=0.5, static_torque=-0.5, ratio=0.3))

    py_rx = _python_ns(host_rx, 5000)
    py_tx = _python_ns(host_tx, 5000)
    c_rx, c_tx = figs["command_roundtrip_ns"], figs["telemetry_frame_ns"]
    print(f"command in + ack out : C {c_rx:8.1f} ns   host (cantools decode + deframe) {py_rx:9.1f} ns   "
          f"ratio {py_rx / c_rx:6.1f}x")
    print(f"telemetry frame out  : C {c_tx:8.1f} ns   host (cantools encode + frame)   {py_tx:9.1f} ns   "
          f"ratio {py_tx / c_tx:6.1f}x")
    ipc = instructions_per_call(exe, ["1000"], ["5000"], 4000)
    if ipc is not None:
        print(f"instructions per (command round trip + telemetry frame): {ipc:.0f} (callgrind)")
