"""Kinematics on the reference model: whole-body FK + centre of mass, and one leg IK."""

from __future__ import annotations

from ..benchtools import bench_exe, callgrind_instructions, run_figures


def run() -> None:
    exe = bench_exe("bench_kinematics")
    figs = run_figures([str(exe), "200000"])
    print(f"fk+com  : {figs['fk_com_ns']:8.1f} ns/call (21 joints, float32)")
    print(f"leg ik  : {figs['leg_ik_ns']:8.1f} ns/call (closed-form seed; a Newton polish only where the model's closed form is not certified, or after a clamp)")
    a = callgrind_instructions([str(exe), "1000"])
    b = callgrind_instructions([str(exe), "5000"])
    if a is not None and b is not None:
        # each extra iteration runs one FK+CoM and a quarter of an IK
        print(f"instructions per (fk+com + ik/4): {(b - a) / 4000:.0f} (callgrind)")
