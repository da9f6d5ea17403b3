"""Helpers shared by the benchmarks: locate bench executables, time them, and count
instructions with valgrind's callgrind (repeatable on a noisy shared machine)."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import tempfile
from pathlib import Path

from .native import build_dir


def bench_exe(name: str) -> Path:
    path = build_dir() / "bench" / name
    if not path.exists():
        raise FileNotFoundError(f"{path} not built: run `make build`")
    return path


def run_figures(cmd: list[str]) -> dict[str, float]:
    """Run a bench driver that prints 'name value' lines; return them as a dict."""
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    figs: dict[str, float] = {}
    for line in out.splitlines():
        parts = line.split()
        if len(parts) == 2:
            try:
                figs[parts[0]] = float(parts[1])
            except ValueError:
                pass
    return figs


def callgrind_instructions(cmd: list[str]) -> int | None:
    """Total instructions executed by cmd under callgrind, or None without valgrind."""
    if shutil.which("valgrind") is None:
        return None
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "cg.out")
        res = subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", *cmd],
                             capture_output=True, text=True)
        m = re.search(r"Collected\s*:\s*(\d+)", res.stderr)
        return int(m.group(1)) if m else None


def instructions_per_call(exe: Path, args_small: list[str], args_large: list[str], calls_delta: int) -> float | None:
    """Instructions per call from two runs differing by calls_delta calls (start-up cancels)."""
    a = callgrind_instructions([str(exe), *args_small])
    b = callgrind_instructions([str(exe), *args_large])
    if a is None or b is None:
        return None
    return (b - a) / calls_delta
