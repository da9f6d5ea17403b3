"""The board's parameter table (ID, name, unit, range, default), read from the firmware's
own definition in firmware/core/stride_params.h (the STRIDE_PARAM_LIST X-macro), so host
and board cannot disagree; a test compares it with the compiled table through libstride."""

from __future__ import annotations

import re
from dataclasses import dataclass
from functools import lru_cache

from ..native import REPO_ROOT

HEADER = REPO_ROOT / "firmware" / "core" / "stride_params.h"
_ROW = re.compile(r'X\(\s*(\w+),\s*(\d+),\s*"([^"]+)",\s*"([^"]+)",\s*([-0-9.eE]+)f,\s*([-0-9.eE]+)f,\s*([-0-9.eE]+)f\)')


@dataclass(frozen=True)
class Param:
    id: int
    name: str
    unit: str
    min: float
    max: float
    default: float


@lru_cache(maxsize=1)
def table() -> tuple[Param, ...]:
    rows = [Param(int(m[2]), m[3], m[4], float(m[5]), float(m[6]), float(m[7])) for m in _ROW.finditer(HEADER.read_text())]
    if not rows:
        raise RuntimeError(f"no parameters found in {HEADER}")
    return tuple(rows)


def lookup(key: str | int) -> Param:
    """A parameter by name or ID; KeyError with the known names otherwise."""
    for p in table():
        if p.name == key or str(p.id) == str(key):
            return p
    raise KeyError(f"unknown parameter '{key}' (known: {', '.join(p.name for p in table())})")
