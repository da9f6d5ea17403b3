"""Gait generator speed: ns per control tick (the generator alone, planning included), the
slowest tick (a step start, when the next step is sampled through the leg IK), and ns per
footprint planned (explicit push with its checks; path planner alone); instruction counts
per tick and per footprint from callgrind. Printed beside Pinocchio's RNEA on the same
model (the inverse-dynamics reference, one call per tick), as a ratio.

The driver is firmware/bench/bench_gait.c (built by `make build`)."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from ..benchtools import bench_exe, instructions_per_call, run_figures
from ..native import REPO_ROOT


def _run(exe: Path, mode: str, n: int) -> dict[str, float]:
    return run_figures([str(exe), mode, str(n)])


def _pinocchio_rnea_ns() -> float | None:
    try:
        import pinocchio as pin
    except ImportError:
        return None
    urdf = REPO_ROOT / "models" / "ref_biped" / "robot.urdf"
    model = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
    data = model.createData()
    q = pin.neutral(model)
    rng = np.random.default_rng(0)
    v, a = rng.normal(size=model.nv), rng.normal(size=model.nv)
    for _ in range(200):
        pin.rnea(model, data, q, v, a)
    best = float("inf")
    for _ in range(5):
        n = 2000
        t0 = time.perf_counter_ns()
        for _ in range(n):
            pin.rnea(model, data, q, v, a)
        best = min(best, (time.perf_counter_ns() - t0) / n)
    return best


def run() -> None:
    exe = bench_exe("bench_gait")
    runs = [_run(exe, "ticks", 20000) for _ in range(3)]
    ticks = min(runs, key=lambda d: d["ns_per_tick"])
    worst = min(r["worst_tick_ns"] for r in runs)
    push = min((_run(exe, "push", 2000) for _ in range(3)), key=lambda d: d["ns_per_footprint_push"])
    path = min((_run(exe, "path", 20000) for _ in range(3)), key=lambda d: d["ns_per_footprint_path"])
    pipe = min((_run(exe, "pipeline", 20000) for _ in range(3)), key=lambda d: d["ns_gait"] + d["ns_dynamics"])
    rnea = _pinocchio_rnea_ns()
    print(f"gait tick (ref_biped, velocity walk, {int(ticks['steps'])} steps in {int(ticks['ticks'])} ticks):")
    print(f"  ns per tick      {ticks['ns_per_tick']:10.0f}   median {ticks['median_tick_ns']:.0f}, "
          f"99th percentile {ticks['p99_tick_ns']:.0f}, slowest {worst:.0f}; whole-step checks done inside a tick: {int(ticks['sync_checks'])}")
    print(f"  ns per footprint {push['ns_per_footprint_push']:10.0f}   (explicit push: geometry + "
          f"step sampled through the leg IK)")
    print(f"  ns per footprint {path['ns_per_footprint_path']:10.0f}   (path planner alone)")
    print(f"  one control tick, side by side: generator {pipe['ns_gait']:.0f} ns, inverse dynamics of its "
          f"motion {pipe['ns_dynamics']:.0f} ns (derivatives, RNEA, ground, balance); "
          f"generator / dynamics = {pipe['ns_gait'] / pipe['ns_dynamics']:.2f}")
    if rnea is not None:
        print(f"  Pinocchio RNEA (Python call, free-flyer ref_biped) {rnea:.0f} ns per call; "
              f"gait tick / RNEA = {ticks['ns_per_tick'] / rnea:.2f}")
    print(f"  leg IK solves per tick: mean {ticks['ik_per_tick']:.1f}, most in one tick {int(ticks['ik_max_per_tick'])}; "
          f"per footprint push {push['ik_per_push']:.0f}")
    ipt = instructions_per_call(exe, ["ticks", "400"], ["ticks", "1400"], 1000)
    ipf = instructions_per_call(exe, ["push", "32"], ["push", "96"], 64)
    ipp = instructions_per_call(exe, ["path", "200"], ["path", "600"], 400)
    ipd = instructions_per_call(exe, ["pipeline", "400"], ["pipeline", "1400"], 1000)
    if ipt is not None and ipf is not None and ipp is not None:
        per_ik = ipf / push["ik_per_push"]
        print(f"  instructions per tick {ipt:10.0f}   per footprint push {ipf:10.0f}   per planned footprint {ipp:8.0f}"
              "   (callgrind, x86-64 host build)")
        if ipd is not None:
            print(f"  instructions per tick, side by side: generator {ipt:.0f}, inverse dynamics {ipd - ipt:.0f} "
                  f"(ratio {ipt / (ipd - ipt):.2f})")
        print(f"  worst tick, estimated: {ticks['ik_max_per_tick']:.0f} IK x ~{per_ik:.0f} instructions each "
              f"= ~{ticks['ik_max_per_tick'] * per_ik:.0f} instructions")
    else:
        print("  valgrind not found: instruction counts skipped")
