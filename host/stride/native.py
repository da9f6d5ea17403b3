"""Locates and loads the firmware's shared library (libstride.so, built by `make build`
from the very same firmware/core sources the board runs) for ctypes bindings."""

from __future__ import annotations

import ctypes
import os
from functools import lru_cache
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[2]


def build_dir() -> Path:
    """The host CMake build folder: $STRIDE_BUILD, else build/host in the repository."""
    return Path(os.environ.get("STRIDE_BUILD", REPO_ROOT / "build" / "host"))


@lru_cache(maxsize=1)
def lib() -> ctypes.CDLL:
    path = build_dir() / "libstride.so"
    if not path.exists():
        raise FileNotFoundError(f"{path} not found: run `make build` first (or set STRIDE_BUILD)")
    return ctypes.CDLL(str(path))


def posix_dir() -> Path:
    """Folder of the POSIX port's executables (stride_fw, stride_dxl_probe, tools/): $STRIDE_POSIX_DIR
    (e.g. build/asan/ports/posix, the sanitizer build), else the host build's."""
    env = os.environ.get("STRIDE_POSIX_DIR")
    return Path(env) if env else build_dir() / "ports" / "posix"


def posix_firmware() -> Path:
    """Path of the POSIX firmware executable: $STRIDE_FW, else stride_fw in posix_dir()."""
    env = os.environ.get("STRIDE_FW")
    return Path(env) if env else posix_dir() / "stride_fw"
