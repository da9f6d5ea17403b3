"""The live terminal dashboard (rich): the paper's displays from telemetry.

- Balance bars per leg: bx, by (imbalance) and bz (twisting reaction) of the balance vector.
- Reaction force per leg: fx, fy with the friction limit (mu * fz) marked, fz.
- Torque panel per leg, one bar per DOF: the available band from negative to positive
  strength, the dynamic torque as a bar, the static torque as a mark, the part beyond
  strength in red.
- The robot: side and front stick figures from the firmware's own forward kinematics
  (libstride) with the joint positions of ServoStatus, the base placed on the stance
  sole's latest footprint; joints coloured white -> blue with the torque ratio, red beyond
  strength; declared loads as boxes sized by mass, declared forces as arrows; a plan view
  of the footprints, requested (+) and landed (L / R).

`LiveState` is what the link's reader thread feeds: each frame costs a dict store under a
lock, nothing more, so the link never waits for drawing. The renderer takes a snapshot
(a copy) at its own pace (10 Hz by default) in the main thread."""

from __future__ import annotations

import math
import threading
import time
from collections import deque
from dataclasses import dataclass
from typing import Any

import numpy as np
from rich.console import Group
from rich.panel import Panel
from rich.table import Table
from rich.text import Text

from .colour import BLUE, RED, hex_colour, load_edge, torque_colour
from .log import Payload, strength_limits

RED_HEX = hex_colour(RED)
BLUE_HEX = hex_colour(BLUE)
BAND = "grey30"
LEG_NAMES = ("left", "right")
NAME = 14          # joint name characters in the torque panels
VIOLATION_SHOWN = 1.0   # s: a joint's name stays red this long after a StrengthViolation


class LiveState:
    """Latest telemetry, written by the link reader thread, read through snapshot()."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self.balance: dict[int, tuple[float, float, float, int]] = {}
        self.reaction: dict[int, tuple[float, float, float]] = {}
        self.torque: dict[int, tuple[float, float, float]] = {}
        self.strength: dict[int, tuple[float, float]] = {}
        self.position: dict[int, float] = {}
        self.violation: dict[int, float] = {}          # joint -> self.t of its latest StrengthViolation
        self.heartbeat: dict[str, Any] | None = None
        self.comfort: dict[str, Any] | None = None
        self.correction: dict[str, Any] | None = None
        self.landed: deque = deque(maxlen=24)            # (foot, x, y, yaw)
        self.requested: deque = deque(maxlen=24)         # (foot, x, y, yaw) from Footprint commands
        self.feet: dict[int, tuple[float, float, float]] = {}
        self.payload = Payload()
        self.frames = 0
        self.t = 0.0                 # since the first frame
        self._t0: float | None = None

    def __call__(self, msg, t: float) -> None:
        """LinkClient subscriber."""
        self.on_row({"t": t, "msg": msg.name, **msg.signals})

    def on_row(self, r: dict) -> None:
        m = r["msg"]
        with self._lock:
            self.frames += 1
            if self._t0 is None:
                self._t0 = r["t"]
            self.t = r["t"] - self._t0
            if m == "Balance":
                self.balance[int(r["leg"])] = (r["bx"], r["by"], r["bz"], int(r.get("support", 0)))
            elif m == "Reaction":
                self.reaction[int(r["leg"])] = (r["fx"], r["fy"], r["fz"])
            elif m == "JointTorque":
                self.torque[int(r["joint"])] = (r["dynamic_torque"], r["static_torque"], r["ratio"])
            elif m == "JointStrength":
                self.strength[int(r["joint"])] = strength_limits(r)
            elif m == "ServoStatus":
                self.position[int(r["joint"])] = r["position"]
            elif m == "StrengthViolation":
                self.violation[int(r["joint"])] = self.t
            elif m == "Heartbeat":
                self.heartbeat = dict(r)
            elif m == "Comfort":
                self.comfort = dict(r)
            elif m == "BalanceCorr":
                self.correction = dict(r)
            elif m == "FootprintDone" and int(r["outcome"]) != 2:
                pose = (r["x"], r["y"], r["heading"])
                self.landed.append((int(r["foot"]),) + pose)
                self.feet[int(r["foot"])] = pose
            elif m == "Footprint" and r.get("dir") == "host" and int(r.get("frame", 0)) == 0:
                self.requested.append((int(r["foot"]),) + (r["x"], r["y"], r["heading"]))
            elif r.get("dir") == "host":
                self.payload.apply(r)

    def snapshot(self) -> dict[str, Any]:
        with self._lock:
            return {"balance": dict(self.balance), "reaction": dict(self.reaction), "torque": dict(self.torque),
                    "strength": dict(self.strength), "position": dict(self.position),
                    "violation": dict(self.violation), "heartbeat": self.heartbeat, "comfort": self.comfort,
                    "correction": self.correction,
                    "landed": list(self.landed), "requested": list(self.requested), "feet": dict(self.feet),
                    "loads": {k: dict(v) for k, v in self.payload.loads.items()},
                    "forces": {k: dict(v) for k, v in self.payload.forces.items()},
                    "frames": self.frames, "t": self.t}


# --- bars --------------------------------------------------------------------------------------

def _runs(cells: list[str], styles: list[str | None]) -> Text:
    """Text from per-cell characters and styles, one span per run of equal style (a redraw
    has a few thousand cells: per-cell spans would dominate its time)."""
    t = Text()
    i = 0
    while i < len(cells):
        k = i
        while k < len(cells) and styles[k] == styles[i]:
            k += 1
        t.append("".join(cells[i:k]), style=styles[i] or None)
        i = k
    return t


def centred_bar(value: float, scale: float, width: int, marks: tuple[float, ...] = (),
                limit: float | None = None) -> Text:
    """A bar from the centre of `width` cells spanning [-scale, scale]; beyond +-limit red."""
    half = width // 2
    cells = [" "] * width
    styles = [""] * width

    def cell(v: float) -> int:
        return max(0, min(width - 1, half + int(round(v / scale * half))))
    end = cell(value)
    lo, hi = sorted((half, end))
    for i in range(lo, hi + 1):
        cells[i] = "█"
        beyond = limit is not None and abs((i - half) / half * scale) > limit + 1e-9
        styles[i] = RED_HEX if beyond else BLUE_HEX
    cells[half] = "│" if cells[half] == " " else cells[half]
    for m in marks:
        i = cell(m)
        cells[i] = "┃"
        styles[i] = "bold white"
    return _runs(cells, styles)


def torque_bar(dyn: float, static: float, pos: float, neg: float, scale: float, width: int) -> Text:
    """One DOF: the available band [neg, pos] in grey, dynamic torque as a bar (blue, red
    beyond strength), static torque as a white mark."""
    half = width // 2
    cells: list[str] = []
    styles: list[str | None] = []

    def val(i: int) -> float:
        return (i - half + 0.5 * np.sign(i - half)) / half * scale if i != half else 0.0
    end = half + int(round(max(-1.0, min(1.0, dyn / scale)) * half))
    lo, hi = sorted((half, end))
    smark = half + int(round(max(-1.0, min(1.0, static / scale)) * half))
    for i in range(width):
        v = val(i)
        inside = neg <= v <= pos
        if lo <= i <= hi and i != half or (i == half and end == half):
            ch, st = "█", (BLUE_HEX if inside or i == half else RED_HEX)
        else:
            ch, st = (" " if i != half else "│"), None
        if i == smark:   # the static torque: a white mark, over the bar where they overlap
            if ch == "█":
                cells.append("┃")
                styles.append(f"bold white on {st}")
                continue
            ch, st = "┃", "bold white"
        cells.append(ch)
        styles.append((f"{st} on {BAND}" if st else f"on {BAND}") if inside else st)
    return _runs(cells, styles)


def _scale(values, floor: float) -> float:
    v = [abs(x) for x in values if x is not None and math.isfinite(x)]
    return max([floor] + v) * 1.05


@dataclass
class Figure:
    """Character canvas for the stick figures and the plan view."""
    width: int
    height: int

    def __post_init__(self) -> None:
        self.cells = [[" "] * self.width for _ in range(self.height)]
        self.styles: list[list[str | None]] = [[None] * self.width for _ in range(self.height)]

    def put(self, c: int, r: int, ch: str, style: str | None = None) -> None:
        if 0 <= r < self.height and 0 <= c < self.width:
            self.cells[r][c] = ch
            self.styles[r][c] = style

    def line(self, a: tuple[int, int], b: tuple[int, int], ch: str = "·", style: str | None = "grey70") -> None:
        n = max(abs(b[0] - a[0]), abs(b[1] - a[1]), 1)
        for k in range(n + 1):
            self.put(round(a[0] + (b[0] - a[0]) * k / n), round(a[1] + (b[1] - a[1]) * k / n), ch, style)

    def text(self) -> Text:
        t = Text()
        for r in range(self.height):
            t.append_text(_runs(self.cells[r], self.styles[r]))
            if r < self.height - 1:
                t.append("\n")
        return t


class RobotView:
    """Stick figures from the firmware's kinematics (stride.core.CoreModel.fk)."""

    def __init__(self, robot, core) -> None:
        self.robot = robot
        self.core = core
        self.parent = [b.parent for b in robot.bodies]
        self.joint_body = [robot.bodies.index(j.body) for j in robot.joints]
        self.q_rest = np.array([j.q_rest for j in robot.joints])
        self.weight = 9.81 * robot.total_mass

    def pose(self, snap: dict) -> tuple[list, np.ndarray, np.ndarray]:
        """World body positions and rotations, the base placed so that the stance sole
        (the one carrying more vertical reaction, else the lower one) lies on its latest
        footprint (or the standing stance about the origin)."""
        q = self.q_rest.copy()
        for j, v in snap["position"].items():
            if 0 <= j < len(q):
                q[j] = v
        bodies, com, soles = self.core.fk(np.eye(3), np.zeros(3), q)
        rea = snap["reaction"]
        if rea and any(s in rea for s in (0, 1)):
            side = max((0, 1), key=lambda s: rea.get(s, (0, 0, -1e9))[2])
        else:
            side = 0 if soles[0][1][2] <= soles[1][1][2] else 1
        w = self.robot.gait["step_width"]
        fp = snap["feet"].get(side, (0.0, w / 2 if side == 0 else -w / 2, 0.0))
        Rs, ps = soles[side]
        yaw = fp[2] - math.atan2(Rs[1, 0], Rs[0, 0])
        c, s = math.cos(yaw), math.sin(yaw)
        Rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        shift = np.array([fp[0], fp[1], 0.0]) - Rz @ ps
        P = [Rz @ p + shift for _, p in bodies]
        R = [Rz @ Rb for Rb, _ in bodies]
        return P, np.array(R), np.array([fp[0], fp[1], fp[2]])

    def views(self, snap: dict, width: int = 30, height: int = 14) -> Text:
        P, R, fp = self.pose(snap)
        P = np.array(P)
        yaw = fp[2]
        c, s = math.cos(-yaw), math.sin(-yaw)
        # robot-heading frame: forward u, left v, up z
        rel = P - P[0] * np.array([1.0, 1.0, 0.0])
        u = c * rel[:, 0] - s * rel[:, 1]
        v = s * rel[:, 0] + c * rel[:, 1]
        z = P[:, 2]
        hmax = max(0.2, float(z.max()) * 1.15)
        m_per_row = hmax / (height - 1)
        m_per_col = m_per_row / 2.0    # terminal cells are about twice as tall as wide
        out = []
        origin = P[0] * np.array([1.0, 1.0, 0.0])
        # seen from the robot's right its forward axis runs to the right; seen from ahead, its left does
        project = (("side (from the right)", u, np.array([c, -s, 0.0])),
                   ("front (from ahead)", v, np.array([s, c, 0.0])))
        for name, horiz, axis in project:
            fig = Figure(width, height)

            def px(h: float, zz: float) -> tuple[int, int]:
                return (int(round(width / 2 + h / m_per_col)), int(round(height - 1 - zz / m_per_row)))

            def hz(w_: np.ndarray) -> float:
                return float(axis @ (w_ - origin))
            for col in range(width):
                fig.put(col, height - 1, "─", "grey50")
            for b, p in enumerate(self.parent):
                if p >= 0:
                    fig.line(px(horiz[p], z[p]), px(horiz[b], z[b]))
            for j, b in enumerate(self.joint_body):
                tq = snap["torque"].get(j)
                ratio = tq[2] if tq else 0.0
                col = hex_colour(torque_colour(ratio))
                fig.put(*px(horiz[b], z[b]), "●", col)
            for load in snap["loads"].values():
                b = load["link"]
                if not 0 <= b < len(P):
                    continue
                w = P[b] + R[b] @ np.asarray(load["offset"])
                e = load_edge(load["mass"])
                cx, cy = px(hz(w), w[2])
                nc, nr = max(1, int(round(e / m_per_col))), max(1, int(round(e / m_per_row)))
                for dr in range(nr):
                    for dc in range(nc):
                        fig.put(cx - nc // 2 + dc, cy - nr // 2 + dr, "■", "dark_orange")
            for force in snap["forces"].values():
                b = force["link"]
                if not 0 <= b < len(P):
                    continue
                a = P[b] + R[b] @ np.asarray(force["point"])
                f = np.asarray(force["force"], float)
                n = float(np.linalg.norm(f))
                if n < 1e-9:
                    continue
                tip = a + f / n * hmax * (0.3 + 3.0 * n / self.weight)
                pa, pt = px(hz(a), a[2]), px(hz(tip), tip[2])
                if pa == pt:   # along the line of sight
                    fig.put(*pa, "⊙", "bold magenta")
                    continue
                fig.line(pa, pt, "─" if abs(pt[1] - pa[1]) < abs(pt[0] - pa[0]) else "│", "magenta")
                d = (pt[0] - pa[0], pt[1] - pa[1])
                head = (">" if d[0] > 0 else "<") if abs(d[0]) >= abs(d[1]) else ("v" if d[1] > 0 else "^")
                fig.put(*pt, head, "bold magenta")
            out.append((name, fig))
        t = Text()
        t.append(f"{out[0][0]:<{width}s}  {out[1][0]:<{width}s}\n", style="bold")
        a, b = out[0][1].text().split("\n"), out[1][1].text().split("\n")
        for k, (ra, rb) in enumerate(zip(a, b)):
            t.append_text(ra)
            t.append("  ")
            t.append_text(rb)
            if k < len(a) - 1:
                t.append("\n")
        return t


def plan_view(snap: dict, width: int = 62, height: int = 12) -> Text:
    """Footprints on the floor, heading up the screen = +x: requested '+', landed L / R."""
    pts = [p[1:3] for p in snap["landed"]] + [p[1:3] for p in snap["requested"]]
    fig = Figure(width, height)
    if not pts:
        return Text("no footprints yet", style="grey50")
    a = np.array(pts)
    lo, hi = a.min(axis=0) - 0.05, a.max(axis=0) + 0.05
    span = max((hi[0] - lo[0]) / (width - 1), (hi[1] - lo[1]) / ((height - 1) * 2), 1e-3)

    def px(x: float, y: float) -> tuple[int, int]:
        return int(round((x - lo[0]) / span)), int(round((hi[1] - y) / span / 2))
    for f, x, y, _ in snap["requested"]:
        fig.put(*px(x, y), "+", hex_colour((0.95, 0.55, 0.05)))
    for f, x, y, _ in snap["landed"]:
        fig.put(*px(x, y), "L" if f == 0 else "R", BLUE_HEX)
    return fig.text()


# --- the whole screen -----------------------------------------------------------------------------

def render(snap: dict, robot, view: RobotView | None = None, friction: float = 0.9, bar: int = 31,
           render_hz: float | None = None) -> Group:
    names = robot.joint_names
    hb = snap["heartbeat"]
    head = Text()
    if hb:
        from ..link import catalogue as cat

        head.append(f"state {cat.state_name(int(hb['state']))}  steps {int(hb['step_count'])}  "
                    f"queue {int(hb['queue_depth'])}  worst ratio {hb['worst_ratio']:.2f}  "
                    f"torque {'on' if int(hb['torque_on']) else 'off'}", style="bold")
        errs = cat.error_names(int(hb["errors"]))
        if errs:
            head.append("  errors: " + ", ".join(errs), style=RED_HEX)
    else:
        head.append("waiting for the board's heartbeat", style="grey50")
    head.append("   torque bars: grey = strength band, ┃ = static torque, red = beyond strength\n", style="grey50")
    head.append(f"t {snap['t']:.2f} s  frames {snap['frames']}" +
                (f"  display {render_hz:.0f} Hz" if render_hz else ""), style="grey50")

    # balance and reaction
    bal = snap["balance"]
    rea = snap["reaction"]
    bscale = _scale([v for b in bal.values() for v in b[:3]], 0.05)
    weight = 9.81 * (robot.total_mass + sum(ld["mass"] for ld in snap["loads"].values()))
    fscale = _scale([v for f in rea.values() for v in f[:2]] + [friction * f[2] for f in rea.values()], 0.05 * weight)
    bt = Table(box=None, show_header=True, pad_edge=False, expand=False)
    bt.add_column("leg")
    bt.add_column("")
    bt.add_column(f"balance ±{bscale:.2f} N·m")
    bt.add_column("")
    bt.add_column(f"reaction ±{fscale:.1f} N (┃ friction μ={friction:g}), fz 0..{weight:.0f} N")
    for leg in (0, 1):
        b = bal.get(leg)
        f = rea.get(leg)
        sup = " (support)" if b and b[3] else ""
        for k, key in enumerate(("x", "y", "z")):
            label = f"{LEG_NAMES[leg]}{sup}" if k == 0 else ""
            bb = centred_bar(b[k], bscale, bar) if b else Text("-")
            bv = f"b{key} {b[k]:+7.3f}" if b else ""
            if f is None:
                fb, fv = Text("-"), ""
            elif k < 2:
                lim = friction * max(0.0, f[2])
                fb = centred_bar(f[k], fscale, bar, marks=(-lim, lim), limit=lim)
                fv = f"f{key} {f[k]:+7.2f}"
            else:
                fb = centred_bar(f[2], weight * 1.05, bar)
                fv = f"fz {f[2]:+7.2f}"
            bt.add_row(label, bv, bb, fv, fb)

    # torque panels per leg
    tq, st = snap["torque"], snap["strength"]
    panels = []
    legs = [robot.legs["left"], robot.legs["right"]]
    others = [j for j in range(len(names)) if j not in legs[0] + legs[1]]
    for title, joints in (("left leg", legs[0]), ("right leg", legs[1]), ("waist and arms", others)):
        vals = [abs(x) for j in joints for x in (tq.get(j, (0, 0, 0))[:2] + st.get(j, (0, 0)))]
        scale = _scale(vals, 0.1)
        tt = Table(box=None, show_header=False, pad_edge=False)
        for _ in range(4):
            tt.add_column()
        for j in joints:
            d, s_, r = tq.get(j, (0.0, 0.0, 0.0))
            pos, neg = st.get(j, (math.nan, math.nan))
            bar_t = torque_bar(d, s_, pos if math.isfinite(pos) else 0.0, neg if math.isfinite(neg) else 0.0,
                               scale, bar)
            over = (math.isfinite(pos) and d > pos) or (math.isfinite(neg) and d < neg)
            recent = snap["t"] - snap["violation"].get(j, -math.inf) <= VIOLATION_SHOWN
            style = RED_HEX if over or recent else None
            tt.add_row(Text(names[j][:NAME], style=style), bar_t, Text(f"{d:+6.2f}", style=style),
                       Text(f"{r:4.2f}", style=hex_colour(torque_colour(r))))
        panels.append(Panel(tt, title=f"{title}: ±{scale:.1f} N·m",
                            title_align="left", expand=False))

    figs = []
    if view is not None:
        figs.append(Panel(view.views(snap), title="robot (white→blue torque, red beyond strength)",
                          title_align="left", expand=False))
    figs.append(Panel(plan_view(snap), title="footprints: + requested, L/R landed", title_align="left",
                      expand=False))
    from rich.columns import Columns

    extra = []
    if snap.get("correction"):
        k = snap["correction"]
        extra.append(Text(f"balance correction: pelvis x {k['pelvis_x'] * 1000:+.1f} mm, y {k['pelvis_y'] * 1000:+.1f} mm; "
                          f"torso roll {math.degrees(k['torso_roll']):+.1f}°, pitch {math.degrees(k['torso_pitch']):+.1f}°"))
    if snap["comfort"]:
        c = snap["comfort"]
        extra.append(Text(f"comfort after step {int(c['step'])}: step length {c['step_length']:.3f} m, foot angle "
                          f"{c['foot_angle']:.3f} rad, width {c['lateral_width']:.3f} m, pelvis "
                          f"{c['pelvis_height']:.3f} m, violations {int(c['violations'])}"))
    return Group(head, Panel(bt, title="balance and reaction per leg", title_align="left", expand=False),
                 Columns(panels if others else panels[:2]), Columns(figs), *extra)


class Dashboard:
    """Draws `state` at `hz` until stop(); the link thread never waits for it."""

    def __init__(self, state: LiveState, robot, view: RobotView | None, friction: float = 0.9,
                 hz: float = 10.0) -> None:
        self.state, self.robot, self.view, self.friction, self.hz = state, robot, view, friction, hz
        self.renders = 0
        self.measured_hz: float | None = None

    def frame(self) -> Group:
        return render(self.state.snapshot(), self.robot, self.view, self.friction, render_hz=self.measured_hz)

    def run(self, console, until) -> None:
        from rich.live import Live

        period = 1.0 / self.hz
        t0 = time.monotonic()
        with Live(self.frame(), console=console, auto_refresh=False, screen=console.is_terminal,
                  transient=False) as live:
            nxt = time.monotonic()
            while not until():
                live.update(self.frame(), refresh=True)
                self.renders += 1
                el = time.monotonic() - t0
                if el > 0.5:
                    self.measured_hz = self.renders / el
                nxt += period
                time.sleep(max(0.0, nxt - time.monotonic()))
