"""The robot commands shared by `stride console` and the one-shot `stride walk-to`, `stride
step`, ... sub-commands: one argparse definition (its help carries the units) and one
function per command, taking an open LinkClient. Results print as words; refusals raise
client.Refused, which the callers turn into messages and exit codes."""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from dataclasses import dataclass

from . import catalogue as cat
from . import params as ptable
from .client import LinkClient


@dataclass
class Operation:
    name: str
    help: str
    add_args: Callable[[argparse.ArgumentParser], None]
    run: Callable[[LinkClient, argparse.Namespace], str]


def _point(text: str) -> tuple[float, float]:
    try:
        x, y = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a point X,Y (metres)") from None
    return x, y


def _on_off(text: str) -> bool:
    if text.lower() in ("on", "1", "true", "yes"):
        return True
    if text.lower() in ("off", "0", "false", "no"):
        return False
    raise argparse.ArgumentTypeError(f"'{text}' is not on/off")


def _fmt(v: float) -> str:
    return f"{v:.6g}"


# ---- argument definitions ----
def _a_walk_to(p):
    p.add_argument("x", type=float, help="goal x (m, odometry frame unless --relative)")
    p.add_argument("y", type=float, help="goal y (m)")
    p.add_argument("yaw", type=float, nargs="?", default=0.0, help="final heading (rad, default 0)")
    p.add_argument("--relative", action="store_true", help="goal relative to the current pose")


def _a_step(p):
    p.add_argument("x", type=float, help="sole centre x (m)")
    p.add_argument("y", type=float, help="sole centre y (m)")
    p.add_argument("heading", type=float, nargs="?", default=0.0, help="sole heading about z (rad, default 0)")
    p.add_argument("--foot", choices=["left", "right", "auto"], default="auto", help="which foot (default: alternate)")
    p.add_argument("--relative", action="store_true", help="relative to the previous footprint")
    p.add_argument("--duration", type=float, help="step duration (s, 0..10; default: parameter step_duration)")
    p.add_argument("--clearance", type=float, help="swing foot clearance (m, 0..0.2)")
    p.add_argument("--double-support", type=float, help="double support time (s, 0..5)")


def _a_path(p):
    p.add_argument("points", type=_point, nargs="+", metavar="X,Y", help="spline control points (m), 2..32")
    p.add_argument("--yaw", type=float, help="final heading (rad)")
    p.add_argument("--relative", action="store_true", help="points relative to the current pose")


def _a_velocity(p):
    p.add_argument("vx", type=float, help="forward speed (m/s, -1..1)")
    p.add_argument("vy", type=float, nargs="?", default=0.0, help="lateral speed (m/s, -1..1)")
    p.add_argument("wz", type=float, nargs="?", default=0.0, help="turn rate (rad/s, -2..2)")


def _a_none(p):
    pass


def _a_torque(p):
    p.add_argument("state", type=_on_off, help="on or off")


def _a_clear(p):
    p.add_argument("mask", type=lambda s: int(s, 0), nargs="?", default=0xFFFF,
                   help="error bits to clear (default all): " + ", ".join(f"{1 << b:#x} {n}" for b, n in cat.ERROR_BITS.items()))


def _a_load(p):
    p.add_argument("slot", type=int, help="load slot 0..3")
    p.add_argument("body", type=int, nargs="?", default=0, metavar="LINK_INDEX", help="body index carrying it (0 = base)")
    p.add_argument("mass", type=float, nargs="?", default=0.0, help="mass (kg, 0..50)")
    p.add_argument("--offset", type=float, nargs=3, default=(0.0, 0.0, 0.0), metavar=("X", "Y", "Z"),
                   help="centre of mass in the link frame (m)")
    p.add_argument("--detach", action="store_true", help="remove the slot's load")


def _a_force(p):
    p.add_argument("slot", type=int, help="force slot 0..3")
    p.add_argument("body", type=int, nargs="?", default=0, metavar="LINK_INDEX", help="body index it acts on (0 = base)")
    p.add_argument("force", type=float, nargs="*", default=[], metavar="F", help="fx fy fz (N, world axes)")
    p.add_argument("--point", type=float, nargs=3, default=(0.0, 0.0, 0.0), metavar=("X", "Y", "Z"),
                   help="application point in the link frame (m)")
    p.add_argument("--clear", action="store_true", help="remove the slot's force")


def _a_param(p):
    p.add_argument("name", nargs="?", help="parameter name or ID (omit to list all)")
    p.add_argument("value", type=float, nargs="?", help="new value (the parameter's SI unit)")


# ---- runners ----
def _r_walk_to(c, a):
    c.walk_to(a.x, a.y, a.yaw, a.relative)
    return f"walking to x={_fmt(a.x)} m y={_fmt(a.y)} m yaw={_fmt(a.yaw)} rad"


def _r_step(c, a):
    c.footprint(a.x, a.y, a.heading, a.foot, a.relative, a.duration, a.clearance, a.double_support)
    return f"footprint queued: {a.foot} x={_fmt(a.x)} m y={_fmt(a.y)} m heading={_fmt(a.heading)} rad"


def _r_path(c, a):
    if not 2 <= len(a.points) <= 32:
        raise ValueError(f"a path needs 2..32 points, got {len(a.points)}")
    c.path(a.points, a.yaw, a.relative)
    return f"path of {len(a.points)} points accepted"


def _r_velocity(c, a):
    c.velocity(a.vx, a.vy, a.wz)
    return f"walking at vx={_fmt(a.vx)} m/s vy={_fmt(a.vy)} m/s wz={_fmt(a.wz)} rad/s"


def _r_stop(c, a):
    c.stop()
    return "stopping: finishing the current step, then standing"


def _r_estop(c, a):
    c.estop()
    return "EMERGENCY STOP: servo torque off; clear-errors to recover"


def _r_stand(c, a):
    c.posture(True)
    return "standing up"


def _r_sit(c, a):
    c.posture(False)
    return "sitting down"


def _r_torque(c, a):
    c.torque(a.state)
    return f"torque {'on' if a.state else 'off'}"


def _r_clear(c, a):
    c.clear_errors(a.mask)
    return f"errors cleared (mask {a.mask:#06x})"


def _r_load(c, a):
    if a.detach:
        c.load(a.slot, a.body, 0.0, attach=False)
        return f"load slot {a.slot} detached"
    c.load(a.slot, a.body, a.mass, tuple(a.offset))
    return f"load slot {a.slot}: {_fmt(a.mass)} kg on link {a.body} at {tuple(a.offset)} m"


def _r_force(c, a):
    if a.clear:
        c.force(a.slot, set=False)
        return f"force slot {a.slot} cleared"
    if len(a.force) != 3:
        raise ValueError("force needs three components fx fy fz (N)")
    c.force(a.slot, a.body, tuple(a.force), tuple(a.point))
    return f"force slot {a.slot}: {tuple(a.force)} N on link {a.body} at {tuple(a.point)} m"


def _r_param(c, a):
    if a.name is None:
        rows = []
        for p in ptable.table():
            rows.append(f"{p.id:3d} {p.name:<18s} {_fmt(c.param_get(p.id)):>12s} {p.unit:<10s} [{p.min:g} .. {p.max:g}]")
        return "\n".join(rows)
    try:
        p = ptable.lookup(a.name)
    except KeyError as exc:
        raise ValueError(str(exc.args[0])) from None
    if a.value is None:
        return f"{p.name} = {_fmt(c.param_get(p.id))} {p.unit}"
    if math.isnan(a.value):
        raise ValueError("value is not a number")
    v = c.param_set(p.id, a.value)
    return f"{p.name} = {_fmt(v)} {p.unit}"


def status_line(c: LinkClient) -> str:
    s = c.status()
    if not s:
        return "no heartbeat yet"
    errs = ",".join(s["errors"]) or "none"
    return (f"{s['state']} steps={s['step_count']} queue={s['queue_depth']} worst={s['worst_ratio']:.2f} "
            f"torque={'on' if s['torque_on'] else 'off'} errors={errs}" + ("" if s["host_ok"] else " host-lost"))


def _r_status(c, a):
    c.wait_heartbeat()
    lines = [status_line(c), f"protocol {c.status()['protocol']} on {c.transport.description}, node {c.node}"]
    ls, ls2 = c.latest.get(("LinkStats",)), c.latest.get(("LinkStats2",))
    if ls and ls2:
        lines.append("link: " + " ".join(f"{k}={int(v)}" for k, v in {**ls.signals, **ls2.signals}.items()))
    return "\n".join(lines)


OPERATIONS = [
    Operation("walk-to", "walk to a goal pose (x, y in m; yaw in rad)", _a_walk_to, _r_walk_to),
    Operation("step", "queue one footprint (x, y in m; heading in rad)", _a_step, _r_step),
    Operation("path", "walk along a spline through points X,Y (m)", _a_path, _r_path),
    Operation("velocity", "walk at a body velocity (m/s, m/s, rad/s) until told otherwise", _a_velocity, _r_velocity),
    Operation("stop", "finish the current step and stand", _a_none, _r_stop),
    Operation("estop", "emergency stop: servo torque off within one control tick", _a_none, _r_estop),
    Operation("stand", "stand up", _a_none, _r_stand),
    Operation("sit", "sit down", _a_none, _r_sit),
    Operation("torque", "servo torque on or off", _a_torque, _r_torque),
    Operation("clear-errors", "clear latched error bits", _a_clear, _r_clear),
    Operation("load", "attach (or --detach) a load: slot, link, mass (kg), --offset (m)", _a_load, _r_load),
    Operation("force", "set (or --clear) an external force: slot, link, fx fy fz (N), --point (m)", _a_force, _r_force),
    Operation("param", "get or set a parameter by name (no name: list all with units and ranges)", _a_param, _r_param),
    Operation("status", "board state, errors and link counters", _a_none, _r_status),
]
BY_NAME = {op.name: op for op in OPERATIONS}
