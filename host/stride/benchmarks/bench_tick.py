"""The whole control tick (stride_ctl_tick: gait with leg IK, inverse dynamics and strength,
balance, comfort, compliance compensation) and its stages, in ns and in instructions, on
the reference robot walking with a backpack of 45 % of its mass declared (so balance and
comfort control do real work: comfort counts violations and adapts the steps, balance moves
pelvis and torso), walking towards a goal far ahead.

The stages are measured in place, on the controller's own data: the bench driver
(firmware/bench/bench_tick.c) is linked with -Wl,--wrap for the stage functions the
controller calls (firmware/bench/stride_tick_probe.{h,c}); firmware/core is unchanged.
ns: every other tick timed by stage (medians; means are printed too, they carry the
machine's preemptions), the ticks in between timed whole without the probe.
Instructions: callgrind collecting only the measured ticks, each stage's inclusive cost as
the controller calls it (x86-64 host build, -O2). Prints the share of the tick balance and
comfort take beside the gait-only tick (the paper lost half its frame rate to them).
Prints figures; asserts nothing."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import tempfile
from pathlib import Path

from ..benchtools import bench_exe, run_figures
from ..model import load_robot
from ..sim.scenarios import backpack_position

LOAD = 0.45
REF = Path(__file__).resolve().parents[3] / "models" / "ref_biped"


def _load_args() -> list[str]:
    """The load share and where it sits: the load-N scenarios' backpack on the reference robot."""
    return [str(LOAD), *(f"{v:.6f}" for v in backpack_position(load_robot(REF)))]
STAGES = ("gait", "dynamics", "balance", "comfort", "other", "tick")
DYNAMICS = ("stride_kin_forward", "stride_deriv_gen_push", "stride_dyn_plan_soles", "stride_dyn_tick",
            "stride_dyn_bodies", "stride_dyn_rnea", "stride_dyn_ground", "stride_dyn_balance",
            "stride_strength_check", "stride_strength_available", "stride_strength_judge")


def measure_ns(exe: Path, ticks: int = 6000, repeats: int = 3) -> dict[str, float]:
    """Figures of the run with the fastest plain tick (the least disturbed on a shared machine)."""
    runs = [run_figures([str(exe), "walk", str(ticks), *_load_args()]) for _ in range(repeats)]
    return min(runs, key=lambda r: r["median_ns_tick"])


def _callees(tree: str, fn: str) -> dict[str, int]:
    """Inclusive cost of each call made by fn, from `callgrind_annotate --tree=calling`."""
    out: dict[str, int] = {}
    lines = tree.splitlines()
    for i, line in enumerate(lines):
        if re.search(rf"\*\s+\S*:{re.escape(fn)} \[", line):
            for sub in lines[i + 1:]:
                m = re.match(r"\s*([\d,]+) \([^)]*\)\s+>\s+\S*?:(\S+) \(", sub)
                if not m:
                    break
                out[m.group(2)] = out.get(m.group(2), 0) + int(m.group(1).replace(",", ""))
    return out


def measure_instructions(exe: Path, ticks: int = 2000) -> dict[str, float] | None:
    """Instructions per walking tick by stage, or None without valgrind."""
    if shutil.which("valgrind") is None or shutil.which("callgrind_annotate") is None:
        return None
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "cg.out")
        subprocess.run(["valgrind", "--tool=callgrind", "--toggle-collect=bench_walk_tick",
                        f"--callgrind-out-file={out}", str(exe), "count", str(ticks), *_load_args()],
                       check=True, capture_output=True, text=True)
        tree = subprocess.run(["callgrind_annotate", "--inclusive=yes", "--tree=calling", "--threshold=100", out],
                              check=True, capture_output=True, text=True).stdout
    ctl = _callees(tree, "stride_ctl_tick")
    for inner in ("analyse", "correct", "compose_run", "stride_ctl_params"):  # when not inlined
        for k, v in _callees(tree, inner).items():
            ctl[k] = ctl.get(k, 0) + v
    whole = _callees(tree, "__wrap_stride_ctl_tick").get("stride_ctl_tick", 0)

    def pick(*names: str) -> int:
        return sum(ctl.get(n, 0) + ctl.get("__wrap_" + n, 0) for n in names)

    st = {"gait": pick("stride_gait_tick"), "dynamics": pick(*DYNAMICS),
          "balance": pick("stride_balance_update", "stride_balance_apply"),
          "comfort": pick("stride_comfort_update", "stride_comfort_apply"), "tick": whole}
    st["other"] = whole - sum(st[k] for k in ("gait", "dynamics", "balance", "comfort"))
    return {k: v / ticks for k, v in st.items()}


def run() -> None:
    exe = bench_exe("bench_tick")
    ns = measure_ns(exe)
    ins = measure_instructions(exe)
    rate = ns["rate_hz"]
    print(f"control tick (ref_biped at {rate:.0f} Hz, walk to a far goal with a {ns['load_kg']:.2f} kg backpack declared; "
          f"{int(ns['ticks'])} walking ticks, {int(ns['steps'])} steps, violations in {int(ns['violation_ticks'])} ticks, "
          f"comfort step-length factor down to {ns['comfort_len_scale_min']:.2f}, width factor to {ns['comfort_width_scale_min']:.2f}, "
          f"balance pelvis up to {1000 * ns['balance_pelvis_max_m']:.0f} mm, torso up to {ns['balance_torso_max_rad']:.3f} rad)")
    print("  stages measured in place (link-time wrappers around the controller's calls, same data)")
    head = f"  {'stage':28s} {'ns median':>9s} {'ns mean':>9s} {'share':>6s}"
    if ins is not None:
        head += f" {'instructions':>13s}"
    print(head)
    labels = {"gait": "gait (stride_gait_tick, IK)", "dynamics": "dynamics + strength", "balance": "balance",
              "comfort": "comfort", "other": "other (params, compliance)", "tick": "whole tick (stride_ctl_tick)"}
    for s in STAGES:
        med = ns["median_ns_" + s]
        row = f"  {labels[s]:28s} {med:9.0f} {ns['ns_' + s]:9.0f} {med / ns['median_ns_tick']:6.1%}"
        if ins is not None:
            row += f" {ins[s]:13.0f}"
        print(row)
    print(f"  whole tick without the probe: mean {ns['ns_tick_plain']:.0f} ns, median {ns['median_ns_tick_plain']:.0f}, "
          f"99th percentile {ns['p99_ns_tick_plain']:.0f}")
    tick = ns["median_ns_tick"]
    bc = ns["median_ns_balance"] + ns["median_ns_comfort"]
    rest = tick - bc
    print(f"  balance + comfort (medians): {bc:.0f} ns = {bc / tick:.1%} of the tick "
          f"(gait-only tick {ns['median_ns_gait']:.0f} ns; tick without balance and comfort {rest:.0f} ns); "
          f"the frame rate they cost: {1e9 / tick:.0f} vs {1e9 / rest:.0f} ticks/s "
          f"(the paper: about half)")
    print(f"  (each timed call carries about one clock read, {ns['clock_read_ns']:.0f} ns: balance and comfort are "
          f"3 calls each a tick, so their ns share is high; the instruction share is exact)")
    if ins is not None:
        ibc = ins["balance"] + ins["comfort"]
        print(f"  instructions: balance + comfort {ibc:.0f} of {ins['tick']:.0f} = {ibc / ins['tick']:.1%}; "
              f"gait-only {ins['gait']:.0f}; (callgrind, x86-64 host build)")
    else:
        print("  valgrind not found: instruction counts skipped")
