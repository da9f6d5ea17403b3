"""Telemetry logs and what the displays derive from them.

A log is JSON lines, one frame each: `{"t": s, "msg": NAME, <signals in SI units>}` as
`stride log`, `stride sim --log` and `stride demo` write them. Board-to-host messages
(Balance, Reaction, JointTorque, ...) are the telemetry; `stride sim --log` adds the
commands the host sent (rows with `"dir": "host"`: Footprint, Load, LoadOffset, Force,
ForcePoint, WalkTo, ...) and the simulator's measured landings (`SimLanding`: side, x, y,
yaw). Everything here works on plain row dicts, so live views and log plots share it."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable

import numpy as np

from ..sim.landings import match_landings


class LogError(ValueError):
    pass


@dataclass
class Log:
    path: Path
    rows: list[dict[str, Any]]

    def of(self, *names: str) -> list[dict[str, Any]]:
        return [r for r in self.rows if r["msg"] in names]

    @property
    def name(self) -> str:
        return self.path.stem

    @property
    def t0(self) -> float:
        """Time of the first frame (figures count from it: `stride log` writes unix time)."""
        return float(self.rows[0]["t"])


def read_log(path: str | Path) -> Log:
    """Rows in time order; a clear error naming the file and line for anything malformed."""
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as exc:
        raise LogError(f"cannot read log {p}: {exc.strerror or exc}") from None
    rows = []
    for n, line in enumerate(text.splitlines(), start=1):
        if not line.strip():
            continue
        try:
            row = json.loads(line)
        except json.JSONDecodeError as exc:
            raise LogError(f"{p}:{n}: not a JSON object ({exc.msg})") from None
        if not isinstance(row, dict) or "msg" not in row or "t" not in row:
            raise LogError(f"{p}:{n}: a log row needs \"t\" and \"msg\" (got {line[:60]!r})")
        if not isinstance(row["t"], (int, float)):
            raise LogError(f"{p}:{n}: \"t\" is not a number")
        rows.append(row)
    if not rows:
        raise LogError(f"{p}: the log is empty")
    rows.sort(key=lambda r: r["t"])   # stable: frames of one tick keep their order
    return Log(p, rows)


# --- declared payload: loads and forces as the host commanded them --------------------------

@dataclass
class Payload:
    """The loads and forces declared to the board (slot -> dict), following the link's
    staging rules: LoadOffset/ForcePoint stage a slot, the next Load/Force uses it."""
    loads: dict[int, dict] = field(default_factory=dict)
    forces: dict[int, dict] = field(default_factory=dict)
    _offset: dict[int, tuple] = field(default_factory=dict)
    _point: dict[int, tuple] = field(default_factory=dict)

    def apply(self, row: dict) -> bool:
        """Take one host command row; True when it changed the payload."""
        m = row.get("msg")
        slot = int(row.get("slot", 0))
        if m == "LoadOffset":
            self._offset[slot] = (row["x"], row["y"], row["z"])
        elif m == "ForcePoint":
            self._point[slot] = (int(row["link"]), (row["px"], row["py"], row["pz"]))
        elif m == "Load":
            if int(row["attach"]):
                self.loads[slot] = {"link": int(row["link"]), "mass": float(row["mass"]),
                                    "offset": self._offset.pop(slot, (0.0, 0.0, 0.0))}
            else:
                self.loads.pop(slot, None)
            return True
        elif m == "Force":
            if int(row["set"]) and slot in self._point:
                link, point = self._point[slot]
                self.forces[slot] = {"link": link, "point": point, "force": (row["fx"], row["fy"], row["fz"])}
            else:
                self.forces.pop(slot, None)
            return True
        return False


def declared_payload(rows: Iterable[dict], until: float | None = None) -> Payload:
    p = Payload()
    for r in rows:
        if until is not None and r["t"] > until:
            break
        p.apply(r)
    return p


# --- footprints ------------------------------------------------------------------------------

@dataclass
class Step:
    index: int                      # 1-based, order of completion
    seq: int
    foot: int                       # 0 left, 1 right
    t: float
    outcome: int                    # FootprintDone.outcome: 0 reached, 1 adjusted, 2 skipped
    reached: tuple[float, float, float]            # FootprintDone (the board's report)
    requested: tuple[float, float, float] | None   # the Footprint command, if the host sent one
    measured: tuple[float, float, float] | None    # SimLanding (simulation only)
    violations: list[int] = field(default_factory=list)   # joints of StrengthViolation in this step


OUTCOMES = {0: "reached", 1: "adjusted", 2: "skipped"}


def _compose(base: tuple[float, float, float], rel: tuple[float, float, float]) -> tuple[float, float, float]:
    c, s = math.cos(base[2]), math.sin(base[2])
    return (base[0] + c * rel[0] - s * rel[1], base[1] + s * rel[0] + c * rel[1], base[2] + rel[2])


def steps(log: Log) -> list[Step]:
    """One Step per FootprintDone; requested from the Footprint command of the same seq
    (a relative one composed onto the previous step's reached pose), measured landings
    matched as the simulator's summary does (sim.landings.match_landings)."""
    commands: dict[int, dict] = {}
    landings: list[tuple[float, int, tuple[float, float, float]]] = []
    out: list[Step] = []
    pending: list[int] = []
    last: tuple[float, float, float] | None = None
    for r in log.rows:
        m = r["msg"]
        if m == "Footprint" and r.get("dir") == "host":
            commands[int(r["seq"])] = r
        elif m == "SimLanding":
            landings.append((r["t"], int(r["side"]), (r["x"], r["y"], r["yaw"])))
        elif m == "StrengthViolation":
            # sent during the step in progress: it belongs to the next FootprintDone
            if int(r["joint"]) not in pending:
                pending.append(int(r["joint"]))
        elif m == "FootprintDone":
            seq = int(r["seq"])
            reached = (r["x"], r["y"], r["heading"])
            req = None
            cmd = commands.pop(seq, None)
            if cmd is not None:
                req = (cmd["x"], cmd["y"], cmd["heading"])
                if int(cmd.get("frame", 0)) == 1:
                    req = _compose(last or (0.0, 0.0, 0.0), req)
            out.append(Step(len(out) + 1, seq, int(r["foot"]), r["t"], int(r["outcome"]), reached, req, None,
                            sorted(pending)))
            pending = []
            if int(r["outcome"]) != 2:
                last = reached
    taken = [s for s in out if s.outcome != 2]
    for s, i in zip(taken, match_landings([(s.t, s.foot) for s in taken], [(t, f) for t, f, _ in landings])):
        if i is not None:
            s.measured = landings[i][2]
    return out


# --- time series ------------------------------------------------------------------------------

def ticks(log: Log, names: tuple[str, ...]) -> list[tuple[float, list[dict]]]:
    """Rows of the given messages grouped by time stamp (one telemetry burst each)."""
    out: list[tuple[float, list[dict]]] = []
    for r in log.rows:
        if r["msg"] not in names:
            continue
        if out and out[-1][0] == r["t"]:
            out[-1][1].append(r)
        else:
            out.append((r["t"], [r]))
    return out


def sole_polygon(x: float, y: float, yaw: float, length: float, width: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    corners = np.array([[length / 2, width / 2], [-length / 2, width / 2], [-length / 2, -width / 2],
                        [length / 2, -width / 2]])
    return corners @ np.array([[c, s], [-s, c]]) + np.array([x, y])


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Monotone chain, counter-clockwise."""
    pts = sorted(set(map(tuple, np.round(points, 9))))
    if len(pts) <= 2:
        return np.array(pts)

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    lower: list = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    upper: list = []
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


@dataclass
class ZmpSample:
    t: float
    zmp: np.ndarray | None          # world (x, y); None when nothing supports
    polygon: np.ndarray             # support polygon corners (counter-clockwise)
    inside: bool


def zmp_track(log: Log, sole: tuple[float, float], stance_width: float) -> list[ZmpSample]:
    """The ZMP from Balance and Reaction: the balance vector B is the moment of the ground
    wrench about the planned ZMP p, so the real ZMP is p + (-B_y, B_x) / F_z. The board does
    not send p; it is taken as the supporting soles' centres weighted by their vertical
    reaction (the double-support plan; in single support the gait's planned ZMP lies inside
    the stance sole, so this is an estimate there). Sole poses are the latest FootprintDone
    per foot, starting from a stance of the given width about the origin."""
    feet = {0: (0.0, stance_width / 2, 0.0), 1: (0.0, -stance_width / 2, 0.0)}
    out: list[ZmpSample] = []
    for t, rows in ticks(log, ("Balance", "Reaction", "FootprintDone")):
        for r in rows:
            if r["msg"] == "FootprintDone" and int(r["outcome"]) != 2:
                feet[int(r["foot"])] = (r["x"], r["y"], r["heading"])
        bal = {int(r["leg"]): r for r in rows if r["msg"] == "Balance"}
        rea = {int(r["leg"]): r for r in rows if r["msg"] == "Reaction"}
        if not bal:
            continue
        support = [s for s in (0, 1) if s in bal and int(bal[s].get("support", 0))]
        if not support:
            continue
        poly = convex_hull(np.vstack([sole_polygon(*feet[s], *sole) for s in support]))
        fz = {s: max(0.0, rea[s]["fz"]) if s in rea else 0.0 for s in support}
        Fz = sum(fz.values())
        if Fz <= 1e-6:
            out.append(ZmpSample(t, None, poly, False))
            continue
        if 2 in bal:
            B = (bal[2]["bx"], bal[2]["by"])
        else:
            B = (sum(bal[s]["bx"] for s in (0, 1) if s in bal), sum(bal[s]["by"] for s in (0, 1) if s in bal))
        p = sum(np.array(feet[s][:2]) * fz[s] for s in support) / Fz
        z = p + np.array([-B[1], B[0]]) / Fz
        out.append(ZmpSample(t, z, poly, point_in_convex(z, poly)))
    return out


def point_in_convex(p: np.ndarray, poly: np.ndarray) -> bool:
    if len(poly) < 3:
        return False
    for i in range(len(poly)):
        a, b = poly[i], poly[(i + 1) % len(poly)]
        if (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]) < -1e-12:
            return False
    return True


def strength_limits(row: dict) -> tuple[float, float]:
    """(flexion limit >= 0, extension limit <= 0) of a JointStrength row. The DBC documents
    `negative` as <= 0, while the firmware sends the extension magnitude (stride_strength's
    neg >= 0): both read the same here."""
    return abs(float(row["positive"])), -abs(float(row["negative"]))


def joint_series(log: Log, joint: int) -> dict[str, np.ndarray]:
    """Per joint: t, dynamic, static, ratio (JointTorque) and positive/negative strength
    (JointStrength, held from its latest value at each torque sample)."""
    t, dyn, sta, ratio, pos, neg = [], [], [], [], [], []
    cur = (math.nan, math.nan)
    for r in log.rows:
        if r["msg"] == "JointStrength" and int(r["joint"]) == joint:
            cur = strength_limits(r)
            if t and t[-1] == r["t"]:   # sent just after the torque of the same tick
                pos[-1], neg[-1] = cur
        elif r["msg"] == "JointTorque" and int(r["joint"]) == joint:
            t.append(r["t"]); dyn.append(r["dynamic_torque"]); sta.append(r["static_torque"])
            ratio.append(r["ratio"]); pos.append(cur[0]); neg.append(cur[1])
    return {k: np.array(v, dtype=float) for k, v in
            (("t", t), ("dynamic", dyn), ("static", sta), ("ratio", ratio), ("positive", pos), ("negative", neg))}
