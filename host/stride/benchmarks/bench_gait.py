"""Gait generator speed: ns per control tick (the generator alone, planning included), the
slowest tick (a step start, when the next step is sampled through the leg IK), and ns per
footprint planned (explicit push with its checks; path planner alone); instruction counts
per tick and per footprint from callgrind. Printed beside Pinocchio's RNEA on the same
model (the inverse-dynamics reference, one call per tick), as a ratio.

Builds firmware/bench/bench_gait.c here against the host build's static libraries."""

from __future__ import annotations

import re
import shutil
import subprocess
import time
from pathlib import Path

import numpy as np

from ..native import REPO_ROOT, build_dir


def _build() -> Path:
    b = build_dir()
    exe = b / "bench" / "bench_gait"
    src = REPO_ROOT / "firmware" / "bench" / "bench_gait.c"
    libs = [b / "libstride_model_default.a", b / "libstride_core.a"]
    for lib in libs:
        if not lib.exists():
            raise FileNotFoundError(f"{lib} missing: run `make build` first")
    newest = max(p.stat().st_mtime for p in [src, *libs])
    if not exe.exists() or exe.stat().st_mtime < newest:
        exe.parent.mkdir(parents=True, exist_ok=True)
        subprocess.run(["gcc", "-std=c11", "-O3", "-DNDEBUG", "-fno-math-errno", "-Wall", "-Wextra", "-Werror",
                        "-I", str(REPO_ROOT / "firmware" / "core"), str(src), *map(str, libs), "-lm",
                        "-Wl,--wrap=stride_leg_ik", "-o", str(exe)],
                       check=True)
    return exe


def _run(exe: Path, mode: str, n: int) -> dict[str, float]:
    out = subprocess.run([str(exe), mode, str(n)], check=True, capture_output=True, text=True).stdout
    return {k: float(v) for k, v in (line.split() for line in out.splitlines())}


def _instructions(exe: Path, mode: str, n: int) -> int:
    r = subprocess.run(["valgrind", "--tool=callgrind", "--callgrind-out-file=/dev/null", str(exe), mode, str(n)],
                       capture_output=True, text=True, check=True)
    m = re.search(r"Collected\s*:\s*(\d+)", r.stderr)
    if not m:
        raise RuntimeError("callgrind printed no instruction count")
    return int(m.group(1))


def _per_item_instructions(exe: Path, mode: str, n1: int, n2: int) -> float:
    """Difference of two runs, so start-up and model loading cancel out."""
    return (_instructions(exe, mode, n2) - _instructions(exe, mode, n1)) / (n2 - n1)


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
    exe = _build()
    runs = [_run(exe, "ticks", 20000) for _ in range(3)]
    ticks = min(runs, key=lambda d: d["ns_per_tick"])
    worst = min(r["worst_tick_ns"] for r in runs)
    push = min((_run(exe, "push", 2000) for _ in range(3)), key=lambda d: d["ns_per_footprint_push"])
    path = min((_run(exe, "path", 20000) for _ in range(3)), key=lambda d: d["ns_per_footprint_path"])
    rnea = _pinocchio_rnea_ns()
    print(f"gait tick (ref_biped, velocity walk, {int(ticks['steps'])} steps in {int(ticks['ticks'])} ticks):")
    print(f"  ns per tick      {ticks['ns_per_tick']:10.0f}   median {ticks['median_tick_ns']:.0f}, "
          f"99th percentile {ticks['p99_tick_ns']:.0f}, slowest {worst:.0f}; whole-step checks done inside a tick: {int(ticks['sync_checks'])}")
    print(f"  ns per footprint {push['ns_per_footprint_push']:10.0f}   (explicit push: geometry + "
          f"step sampled through the leg IK)")
    print(f"  ns per footprint {path['ns_per_footprint_path']:10.0f}   (path planner alone)")
    if rnea is not None:
        print(f"  Pinocchio RNEA (Python call, free-flyer ref_biped) {rnea:.0f} ns per call; "
              f"gait tick / RNEA = {ticks['ns_per_tick'] / rnea:.2f}")
    print(f"  leg IK solves per tick: mean {ticks['ik_per_tick']:.1f}, most in one tick {int(ticks['ik_max_per_tick'])}; "
          f"per footprint push {push['ik_per_push']:.0f}")
    if shutil.which("valgrind"):
        ipt = _per_item_instructions(exe, "ticks", 400, 1400)
        ipf = _per_item_instructions(exe, "push", 32, 96)
        ipp = _per_item_instructions(exe, "path", 200, 600)
        per_ik = ipf / push["ik_per_push"]
        print(f"  instructions per tick {ipt:10.0f}   per footprint push {ipf:10.0f}   per planned footprint {ipp:8.0f}"
              "   (callgrind, x86-64 -O3)")
        print(f"  worst tick, estimated: {ticks['ik_max_per_tick']:.0f} IK x ~{per_ik:.0f} instructions each "
              f"= ~{ticks['ik_max_per_tick'] * per_ik:.0f} instructions")
    else:
        print("  valgrind not found: instruction counts skipped")
