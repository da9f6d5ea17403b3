"""Fault injection and safety audits for the lockstep simulation (docs/reliability.md).

GoalAudit watches every goal-position SYNC_WRITE the firmware sends to the mock bus and
checks each servo's goal, decoded back to a joint angle, against the joint's limits, on the
wire, where it matters. (A non-finite target cannot be told from the wire alone: on x86 a
NaN would become the centre tick, 0 rad, inside most limits. The firmware's own gate and the
driver catch those; cmocka and the fuzzers test them.) It keeps the last goals (to
check that a faulted controller holds them) and a list of violations; SimRunner attaches one
to every run, and the scenario tests assert it stays empty.

FaultPlan schedules faults during a run (servo silent, hardware error, host heartbeat loss)
at a simulated time or when a condition first holds (e.g. after the 3rd step), through the
runner's on_tick hooks, and records when each fired."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

from ..dxl import protocol as P
from ..dxl import control_table as ct
from ..model.spec import RobotDescription

GOAL_POSITION = 116
INDIRECT_DATA = 224      # the driver's sequence-checked goal window (Indirect Data 1)
TOLERANCE = 1.5 * ct.POSITION_UNIT   # a goal is rounded to ticks


@dataclass
class Violation:
    time: float
    joint: int
    servo_id: int
    q: float
    lower: float
    upper: float


class GoalAudit:
    def __init__(self, robot: RobotDescription, clock: Callable[[], float]) -> None:
        self.clock = clock
        self.by_id = {j.servo.id: j for j in robot.joints}
        self.writes = 0
        self.violations: list[Violation] = []
        self.last: dict[int, float] = {}          # joint index -> last goal, rad
        self.history: list[tuple[float, dict[int, float]]] = []   # (time, goals) when keep_history
        self.keep_history = False

    def __call__(self, pkt: P.Packet) -> None:
        if pkt.inst != P.Inst.SYNC_WRITE or len(pkt.params) < 4:
            return
        addr = pkt.params[0] | (pkt.params[1] << 8)
        size = pkt.params[2] | (pkt.params[3] << 8)
        if addr not in (GOAL_POSITION, INDIRECT_DATA) or size < 4:
            return
        self.writes += 1
        goals: dict[int, float] = {}
        body = pkt.params[4:]
        for k in range(0, len(body) - size + 1, 1 + size):
            sid = body[k]
            ticks = int.from_bytes(body[k + 1:k + 5], "little", signed=True)
            j = self.by_id.get(sid)
            if j is None:
                continue
            angle = (ticks - ct.POSITION_CENTRE) * ct.POSITION_UNIT
            q = (angle - j.servo.offset) / j.servo.direction
            goals[j.index] = q
            lo, hi = j.body.joint.lower, j.body.joint.upper
            if not (math.isfinite(q) and lo - TOLERANCE <= q <= hi + TOLERANCE):
                self.violations.append(Violation(self.clock(), j.index, sid, q, lo, hi))
        self.last.update(goals)
        if self.keep_history:
            self.history.append((self.clock(), goals))


@dataclass
class FaultPlan:
    """Faults to fire during a run: (when, what) pairs; `when` is a simulated time (s) or a
    predicate of the runner; `what` acts on the runner (see silence, overload, host_silent)."""
    events: list[tuple[float | Callable, Callable]] = field(default_factory=list)
    fired: list[tuple[float, str]] = field(default_factory=list)

    def at(self, when: float | Callable, what: Callable, name: str = "") -> "FaultPlan":
        what.__dict__.setdefault("fault_name", name or getattr(what, "__name__", "fault"))
        self.events.append((when, what))
        return self

    def __call__(self, runner) -> None:
        for item in list(self.events):
            when, what = item
            due = runner.sim_time >= when if isinstance(when, (int, float)) else when(runner)
            if due:
                what(runner)
                self.fired.append((runner.sim_time, what.fault_name))
                self.events.remove(item)


def silence(servo_id: int) -> Callable:
    def f(runner) -> None:
        runner.faults.silent.add(servo_id)
    f.fault_name = f"servo {servo_id} silent"
    return f


def hardware_error(servo_id: int, kind: str = "overload") -> Callable:
    def f(runner) -> None:
        runner.bus.raise_hardware_error(servo_id, kind)
    f.fault_name = f"servo {servo_id} {kind}"
    return f


def host_silent(runner) -> None:
    runner.host_heartbeats = False
host_silent.fault_name = "host heartbeats stop"   # noqa: E305
