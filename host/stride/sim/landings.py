"""Which measured landing measures which completed step (the simulation's summary, the
demo's step table and the log's step list share it; no MuJoCo needed, so a log reader can
use it)."""

from __future__ import annotations

import math
from collections.abc import Sequence


def match_landings(steps: Sequence[tuple[float, int]], landings: Sequence[tuple[float, int]]) -> list[int | None]:
    """For each completed step, (time its FootprintDone came, foot), the index into landings,
    (time, side), of the landing that measures it, or None: the foot's last landing between
    the midpoints to its previous and its next step. A foot set down, lifted again and set
    down in one step is measured where it finally stood; matching the k-th landing to the
    k-th step would shift every later step of that foot by one."""
    out: list[int | None] = [None] * len(steps)
    for side in (0, 1):
        ks = [k for k, (_, f) in enumerate(steps) if f == side]
        ts = [steps[k][0] for k in ks]
        ls = [(t, i) for i, (t, f) in enumerate(landings) if f == side]
        for n, k in enumerate(ks):
            lo = -math.inf if n == 0 else 0.5 * (ts[n - 1] + ts[n])
            hi = math.inf if n + 1 == len(ks) else 0.5 * (ts[n] + ts[n + 1])
            inside = [i for t, i in ls if lo < t <= hi]
            out[k] = inside[-1] if inside else None
    return out
