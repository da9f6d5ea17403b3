"""The log figures of `stride plot` (matplotlib, Agg back end, no pyplot state): footprints
requested vs landed, balance vector, ZMP in the support polygon, torque over strength per
joint, comfort adaptation over steps (the paper's figure 7) and the load comparison of
several logs (figure 8). Each function returns the Figure so tests can map data to pixels
(`ax.transData`); `save` writes it at the figure's own dpi (no tight bounding box, so that
mapping holds in the PNG)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Polygon

from .log import OUTCOMES, Log, declared_payload, joint_series, sole_polygon, steps, zmp_track

# Colours shared with the terminal dashboard and the rendered robot.
RED = (0.86, 0.08, 0.08)          # beyond strength, violations, ZMP outside
REQUESTED = (0.95, 0.55, 0.05)    # orange
REACHED = (0.12, 0.42, 0.80)      # blue
MEASURED = (0.10, 0.60, 0.20)     # green
LEG_COLOURS = {0: (0.12, 0.42, 0.80), 1: (0.95, 0.55, 0.05), 2: (0.3, 0.3, 0.3)}
LEG_NAMES = {0: "left", 1: "right", 2: "combined"}
DPI = 100


@dataclass
class RobotInfo:
    """What the figures need from the model (a robot description, or defaults)."""
    joint_names: list[str]
    legs: list[list[int]]
    sole: tuple[float, float]        # length, width (m)
    stance_width: float              # m, between the sole centres standing

    @classmethod
    def from_robot(cls, robot) -> "RobotInfo":
        s = robot.soles["left"]
        return cls(robot.joint_names, [robot.legs["left"], robot.legs["right"]], (s.length, s.width),
                   robot.gait["step_width"])

    def joint_name(self, j: int) -> str:
        return self.joint_names[j] if 0 <= j < len(self.joint_names) else f"joint {j}"


def save(fig: Figure, path: Path) -> Path:
    FigureCanvasAgg(fig)
    fig.savefig(path, dpi=fig.dpi)
    return path


def _fmt_pose(p) -> str:
    return "-" if p is None else f"{p[0] * 1000:+.0f}, {p[1] * 1000:+.0f}, {math.degrees(p[2]):+.0f}"


def footprints(log: Log, info: RobotInfo) -> Figure:
    st = steps(log)
    rows = max(len(st), 1)
    fig = Figure(figsize=(13, max(4.5, 1.2 + 0.24 * rows)), dpi=DPI)
    tab = fig.add_axes((0.01, 0.04, 0.52, 0.88))
    ax = fig.add_axes((0.60, 0.08, 0.38, 0.84))
    tab.axis("off")
    fig.suptitle(f"Footprints, requested vs landed: {log.name}")
    cells = []
    for s in st:
        ref = s.measured or s.reached
        err = "-" if s.requested is None else f"{math.hypot(ref[0] - s.requested[0], ref[1] - s.requested[1]) * 1000:.1f}"
        cells.append([str(s.index), "L" if s.foot == 0 else "R", _fmt_pose(s.requested), _fmt_pose(s.reached),
                      _fmt_pose(s.measured), err, OUTCOMES.get(s.outcome, "?"),
                      ", ".join(info.joint_name(j) for j in s.violations) or "-"])
    if cells:
        t = tab.table(cellText=cells, loc="upper center", cellLoc="center",
                      colLabels=["step", "foot", "requested x,y mm, yaw°", "reached (board)", "measured (sim)",
                                 "err mm", "outcome", "violations"])
        t.auto_set_font_size(False)
        t.set_fontsize(7)
        t.auto_set_column_width(list(range(8)))
        for (r, _), cell in t.get_celld().items():
            if r > 0 and st[r - 1].violations:
                cell.set_text_props(color=RED)
    else:
        tab.text(0.5, 0.5, "no FootprintDone in this log", ha="center")
    L, W = info.sole
    for s in st:
        if s.requested is not None:
            ax.add_patch(Polygon(sole_polygon(*s.requested, L, W), closed=True, fill=False, ec=REQUESTED, lw=1.0,
                                 ls="--"))
        ax.add_patch(Polygon(sole_polygon(*s.reached, L, W), closed=True, fc=REACHED + (0.15,), ec=REACHED, lw=0.8))
    req = np.array([s.requested[:2] for s in st if s.requested is not None]).reshape(-1, 2)
    rea = np.array([s.reached[:2] for s in st]).reshape(-1, 2)
    mea = np.array([s.measured[:2] for s in st if s.measured is not None]).reshape(-1, 2)
    ax.plot(rea[:, 0], rea[:, 1], "o", color=REACHED, ms=6, label="landed (FootprintDone)", zorder=3)
    if len(req):
        ax.plot(req[:, 0], req[:, 1], "s", mfc="none", mec=REQUESTED, mew=1.5, ms=8, label="requested (Footprint)",
                zorder=4)
    if len(mea):
        ax.plot(mea[:, 0], mea[:, 1], "x", color=MEASURED, ms=7, mew=1.5, label="measured (simulation)", zorder=5)
    for s in st:
        ax.annotate(str(s.index), s.reached[:2], xytext=(4, 4), textcoords="offset points", fontsize=7)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(alpha=0.3)
    allp = np.vstack([rea, req, mea]) if len(rea) else np.zeros((1, 2))
    pad = max(L, W)
    ax.set_xlim(allp[:, 0].min() - pad, allp[:, 0].max() + pad)
    ax.set_ylim(allp[:, 1].min() - pad, allp[:, 1].max() + pad)
    ax.legend(loc="best", fontsize=7)
    return fig


def _step_lines(ax, log: Log) -> None:
    for r in log.of("FootprintDone"):
        ax.axvline(r["t"] - log.t0, color="0.8", lw=0.6, zorder=0)


def balance(log: Log) -> Figure:
    corr = log.of("BalanceCorr")
    fig = Figure(figsize=(10, 9 if corr else 7), dpi=DPI)
    axes = fig.subplots(4 if corr else 3, 1, sharex=True)
    fig.suptitle(f"Balance vector (torque at the planned ZMP; 0 = balanced): {log.name}")
    rows = log.of("Balance")
    for leg in (0, 1, 2):
        rr = [r for r in rows if int(r["leg"]) == leg]
        if not rr:
            continue
        t = np.array([r["t"] - log.t0 for r in rr])
        for ax, key in zip(axes, ("bx", "by", "bz")):
            ax.plot(t, [r[key] for r in rr], lw=1, color=LEG_COLOURS[leg], label=LEG_NAMES[leg])
    for ax, key, what in zip(axes, ("bx", "by", "bz"), ("x (roll imbalance)", "y (pitch imbalance)",
                                                      "z (twisting reaction)")):
        ax.set_ylabel(f"{key} N·m\n{what}", fontsize=8)
    if corr:
        ax = axes[3]
        t = [r["t"] - log.t0 for r in corr]
        for key, style in (("pelvis_x", "-"), ("pelvis_y", "--")):
            ax.plot(t, [r[key] * 1000 for r in corr], style, color="k", lw=1, label=f"{key} (mm)")
        for key, style in (("torso_roll", "-"), ("torso_pitch", "--")):
            ax.plot(t, [math.degrees(r[key]) for r in corr], style, color=RED, lw=1, label=f"{key} (deg)")
        ax.set_ylabel("balance control's\ncorrection", fontsize=8)
        ax.legend(loc="upper right", fontsize=7, ncol=4)
    for ax in axes:
        ax.axhline(0, color="k", lw=0.5)
        ax.grid(alpha=0.3)
        _step_lines(ax, log)
    axes[0].legend(loc="upper right", fontsize=7)
    axes[-1].set_xlabel("t (s from the log's first frame); grey lines: steps completed")
    return fig


def zmp(log: Log, info: RobotInfo) -> Figure:
    track = zmp_track(log, info.sole, info.stance_width)
    fig = Figure(figsize=(12, 7), dpi=DPI)
    gs = fig.add_gridspec(2, 2, width_ratios=(1, 1.4))
    plan = fig.add_subplot(gs[:, 0])
    ax_x = fig.add_subplot(gs[0, 1])
    ax_y = fig.add_subplot(gs[1, 1], sharex=ax_x)
    fig.suptitle(f"ZMP and support polygon: {log.name}")
    seen = set()
    for s in track:
        key = tuple(np.round(s.polygon.ravel(), 4))
        if key in seen or len(s.polygon) < 3:
            continue
        seen.add(key)
        plan.add_patch(Polygon(s.polygon, closed=True, fill=False, ec="0.55", lw=0.7))
    ok = [s for s in track if s.zmp is not None]
    if ok:
        z = np.array([s.zmp for s in ok])
        t = np.array([s.t - log.t0 for s in ok])
        inside = np.array([s.inside for s in ok])
        plan.scatter(z[:, 0], z[:, 1], c=t, cmap="viridis", s=4, zorder=3)
        if (~inside).any():
            plan.plot(z[~inside, 0], z[~inside, 1], "o", mfc="none", mec=RED, ms=5, zorder=4,
                      label="outside the support polygon")
            plan.legend(fontsize=7, loc="best")
        lo = np.array([s.polygon.min(axis=0) for s in ok])
        hi = np.array([s.polygon.max(axis=0) for s in ok])
        for ax, k, name in ((ax_x, 0, "x"), (ax_y, 1, "y")):
            ax.fill_between(t, lo[:, k], hi[:, k], color="0.85", step="post", label="support polygon extent")
            ax.plot(t, z[:, k], color="k", lw=1, label="ZMP")
            if (~inside).any():
                ax.plot(t[~inside], z[~inside, k], ".", color=RED, ms=3, label="outside")
            ax.set_ylabel(f"{name} (m)")
            ax.grid(alpha=0.3)
        ax_x.legend(fontsize=7, loc="best")
        share = inside.mean()
        ax_y.set_xlabel(f"t (s from the log's first frame); ZMP inside {share * 100:.0f} % of {len(ok)} samples")
    else:
        plan.text(0.5, 0.5, "no Balance/Reaction telemetry with support", transform=plan.transAxes, ha="center")
    plan.set_aspect("equal", adjustable="datalim")
    plan.autoscale_view()
    plan.set_xlabel("x (m)")
    plan.set_ylabel("y (m)")
    plan.grid(alpha=0.3)
    return fig


def torque(log: Log, info: RobotInfo) -> Figure:
    joints = sorted({int(r["joint"]) for r in log.of("JointTorque")})
    legs = [j for leg in info.legs for j in leg if j in joints]
    others = [j for j in joints if j not in legs]
    order = legs + others
    ncol = max(len(info.legs[0]), 1)
    nrow = max(1, math.ceil(len(order) / ncol))
    fig = Figure(figsize=(2.6 * ncol, 2.0 * nrow + 0.8), dpi=DPI)
    fig.suptitle(f"Required torque over available strength per joint (red: beyond strength): {log.name}")
    viol: dict[int, list[float]] = {}
    for r in log.of("StrengthViolation"):
        viol.setdefault(int(r["joint"]), []).append(r["t"] - log.t0)
    fig.axes_by_joint = {}   # type: ignore[attr-defined]
    for k, j in enumerate(order):
        ax = fig.add_subplot(nrow, ncol, k + 1)
        fig.axes_by_joint[j] = ax   # type: ignore[attr-defined]
        d = joint_series(log, j)
        t = d["t"] - log.t0
        if len(t) == 0:
            continue
        ax.fill_between(t, d["negative"], d["positive"], color="0.9", step="post", lw=0)
        ax.plot(t, d["positive"], color="0.45", lw=0.8, drawstyle="steps-post")
        ax.plot(t, d["negative"], color="0.45", lw=0.8, drawstyle="steps-post")
        ax.plot(t, d["static"], color="0.2", lw=0.8, ls="--", drawstyle="steps-post")
        ax.plot(t, d["dynamic"], color=REACHED, lw=1.0, drawstyle="steps-post")
        over = np.nan_to_num(d["dynamic"] > d["positive"]) | np.nan_to_num(d["dynamic"] < d["negative"])
        if over.any():
            ax.fill_between(t, d["dynamic"], np.clip(d["dynamic"], d["negative"], d["positive"]), where=over,
                            color=RED, step="post", lw=0, interpolate=False)
        for tv in viol.get(j, []):
            ax.axvline(tv, color=RED, lw=1.2)
        bad = over.any() or j in viol
        ax.set_title(info.joint_name(j), fontsize=8, color=RED if bad else "k")
        ax.tick_params(labelsize=6)
        ax.axhline(0, color="k", lw=0.4)
    if order:
        fig.axes[0].set_ylabel("N·m", fontsize=7)
    fig.text(0.01, 0.005, "x: s from the log's first frame; grey band: available (positive/negative strength); "
             "blue: dynamic torque; dashed: static; "
             "red: the part beyond strength, red lines: StrengthViolation", fontsize=7)
    fig.subplots_adjust(hspace=0.55, wspace=0.3, top=0.9, bottom=0.08)
    return fig


COMFORT_KEYS = (("step_length", "step length (m)"), ("foot_angle", "foot angle (rad)"),
                ("lateral_width", "lateral width (m)"), ("pelvis_height", "pelvis height (m)"),
                ("violations", "violation ticks"))


def comfort(logs: list[Log]) -> Figure | None:
    """The paper's figure 7: comfort control's parameters over steps; None without Comfort rows."""
    data = [(lg, lg.of("Comfort")) for lg in logs]
    data = [(lg, rows) for lg, rows in data if rows]
    if not data:
        return None
    fig = Figure(figsize=(9, 9.5), dpi=DPI)
    axes = fig.subplots(len(COMFORT_KEYS), 1, sharex=True)
    fig.suptitle("Comfort adaptation over steps (paper's figure 7)")
    for lg, rows in data:
        k = np.arange(1, len(rows) + 1)
        for ax, (key, label) in zip(axes, COMFORT_KEYS):
            v = [r[key] for r in rows]
            if key == "violations":
                ax.step(k, v, where="mid", label=_label(lg))
            else:
                ax.plot(k, v, "o-", ms=3, label=_label(lg))
            ax.set_ylabel(label, fontsize=8)
            ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    axes[-1].set_xlabel("step (Comfort message at each step end)")
    return fig


def _label(lg: Log) -> str:
    p = declared_payload(lg.rows)
    mass = sum(v["mass"] for v in p.loads.values())
    return f"{lg.name} (load {mass:.2f} kg)" if p.loads else lg.name


def per_step_peak_ratio(lg: Log) -> tuple[np.ndarray, np.ndarray]:
    """Largest JointTorque ratio of any joint within each completed step."""
    ends = [r["t"] for r in lg.of("FootprintDone")]
    peaks = []
    start = -math.inf
    tq = lg.of("JointTorque")
    for e in ends:
        peaks.append(max([r["ratio"] for r in tq if start < r["t"] <= e] or [0.0]))
        start = e
    return np.arange(1, len(peaks) + 1), np.array(peaks)


def loads(logs: list[Log]) -> Figure:
    """The paper's figure 8: the same walk under different loads, side by side."""
    fig = Figure(figsize=(10, 8), dpi=DPI)
    axes = fig.subplots(3, 1, sharex=True)
    fig.suptitle("Load comparison (paper's figure 8)")
    for lg in logs:
        label = _label(lg)
        k, peaks = per_step_peak_ratio(lg)
        axes[0].plot(k, peaks, "o-", ms=3, label=label)
        st = steps(lg)
        com = lg.of("Comfort")
        if com:
            axes[1].plot(np.arange(1, len(com) + 1), [r["violations"] for r in com], "o-", ms=3, label=label)
            axes[2].plot(np.arange(1, len(com) + 1), [r["step_length"] for r in com], "o-", ms=3, label=label)
        else:
            axes[1].plot([s.index for s in st], [len(s.violations) for s in st], "o-", ms=3, label=label)
            axes[2].plot([s.index for s in st][1:], [math.hypot(b.reached[0] - a.reached[0], b.reached[1] - a.reached[1])
                                                     for a, b in zip(st, st[1:])], "o-", ms=3, label=label)
    axes[0].axhline(1.0, color=RED, lw=0.8, ls="--")
    axes[0].set_ylabel("peak torque /\nstrength", fontsize=8)
    axes[1].set_ylabel("violations\n(Comfort ticks, else joints)", fontsize=8)
    axes[2].set_ylabel("step length (m)\n(Comfort, else landed)", fontsize=8)
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    axes[-1].set_xlabel("step")
    return fig


def robot(log: Log, view, max_poses: int = 6) -> Figure:
    """The robot at step ends along the walk (3-D stick figures from the firmware's
    kinematics, as on the dashboard): joints coloured by torque ratio (white -> blue, red
    beyond strength), declared loads as boxes sized by mass, forces as arrows sized by
    magnitude, footprints on the floor (requested dashed, landed filled)."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    from .colour import load_edge, torque_colour
    from .dashboard import LiveState

    state = LiveState()
    snaps = []
    for r in log.rows:
        state.on_row(r)
        if r["msg"] == "FootprintDone":
            snaps.append(state.snapshot())
    if not snaps:
        snaps = [state.snapshot()]
    pick = sorted({round(k * (len(snaps) - 1) / max(1, max_poses - 1)) for k in range(min(max_poses, len(snaps)))})
    fig = Figure(figsize=(11, 7), dpi=DPI)
    ax = fig.add_subplot(projection="3d")
    fig.suptitle(f"The robot at step ends (joints white → blue with torque, red beyond strength): {log.name}")
    L, W = view.robot.soles["left"].length, view.robot.soles["left"].width
    for s in steps(log):
        for pose, style in ((s.requested, dict(fc="none", ec=REQUESTED, ls="--")),
                            (s.reached, dict(fc=REACHED + (0.25,), ec=REACHED))):
            if pose is not None:
                poly = np.c_[sole_polygon(*pose, L, W), np.zeros(4)]
                ax.add_collection3d(Poly3DCollection([poly], lw=0.8, **style))
    pts = []
    fig.joint_colours = []   # type: ignore[attr-defined]
    weight = 9.81 * view.robot.total_mass
    for k in pick:
        snap = snaps[k]
        P, R, _ = view.pose(snap)
        P = np.array(P)
        pts.append(P)
        for b, p in enumerate(view.parent):
            if p >= 0:
                ax.plot(*zip(P[p], P[b]), color="0.45", lw=1.2)
        cols = [torque_colour(snap["torque"].get(j, (0, 0, 0.0))[2]) for j in range(len(view.joint_body))]
        fig.joint_colours.append(cols)   # type: ignore[attr-defined]
        jp = P[view.joint_body]
        ax.scatter(jp[:, 0], jp[:, 1], jp[:, 2], c=cols, edgecolors="0.3", s=22, depthshade=False)
        for load in snap["loads"].values():
            if 0 <= load["link"] < len(P):
                c = P[load["link"]] + R[load["link"]] @ np.asarray(load["offset"])
                e = load_edge(load["mass"])
                ax.bar3d(c[0] - e / 2, c[1] - e / 2, c[2] - e / 2, e, e, e, color=(0.9, 0.5, 0.1), alpha=0.5)
        for force in snap["forces"].values():
            if 0 <= force["link"] < len(P):
                a = P[force["link"]] + R[force["link"]] @ np.asarray(force["point"])
                f = np.asarray(force["force"], float)
                n = float(np.linalg.norm(f))
                if n > 1e-9:
                    d = f / n * float(P[:, 2].max()) * (0.3 + 3.0 * n / weight)
                    ax.quiver(*a, *d, color="m", lw=1.5)
    allp = np.vstack(pts)
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    mid = (lo + hi) / 2
    half = max(hi - lo) / 2 + 0.05
    ax.set_xlim(mid[0] - half, mid[0] + half)
    ax.set_ylim(mid[1] - half, mid[1] + half)
    ax.set_zlim(0, 2 * half)
    ax.set_box_aspect((1, 1, 1))
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.view_init(elev=20, azim=-60)
    return fig
