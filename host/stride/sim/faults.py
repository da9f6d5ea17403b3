"""Fault injection and safety audits for the lockstep simulation (docs/reliability.md).

GoalAudit watches every goal-position SYNC_WRITE the firmware sends to the mock bus and
checks each servo's goal, decoded back to a joint angle, against the joint's limits, on the
wire, where it matters. It also counts the feedback reads (a cycle's broadcast reads, a
retry's too) and after how many goal writes each came: the firmware reads at its
feedback_rate. (A non-finite target cannot be told from the wire alone: on x86 a NaN would
become the centre tick, 0 rad, inside most limits. The firmware's own gate and the
driver catch those; cmocka and the fuzzers test them.) It keeps the last goals (to
check that a faulted controller holds them) and a list of violations; SimRunner attaches one
to every run, and the scenario tests assert it stays empty.

FaultPlan schedules faults during a run (servo silent, hardware error, host heartbeat loss)
at a simulated time or when a condition first holds (e.g. after the 3rd step), through the
runner's on_tick hooks, and records when each fired."""

from __future__ import annotations

import math
import struct
from collections.abc import Callable
from dataclasses import dataclass, field

from ..dxl import protocol as P
from ..dxl import control_table as ct
from ..model.spec import RobotDescription

GOAL_POSITION = 116
INDIRECT_DATA = 224      # the driver's sequence-checked goal window (Indirect Data 1)
TOLERANCE = 1.5 * ct.POSITION_UNIT   # a goal is rounded to ticks
FEEDBACK_READS = (P.Inst.FAST_SYNC_READ, P.Inst.SYNC_READ, P.Inst.FAST_BULK_READ, P.Inst.BULK_READ)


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
        self.reads = 0                            # broadcast feedback reads (a cycle's read)
        self.read_after: list[int] = []           # for each read: the goal writes before it
        self.violations: list[Violation] = []
        self.last: dict[int, float] = {}          # joint index -> last goal, rad
        self.history: list[tuple[float, dict[int, float]]] = []   # (time, goals) when keep_history
        self.keep_history = False
        self._unpackers: dict[tuple[int, int], Callable] = {}
        self._plans: dict[tuple[int, ...], tuple] = {}   # servo IDs of a goal write -> per row constants

    def __call__(self, pkt: P.Packet) -> None:
        params = pkt.params
        if pkt.inst in FEEDBACK_READS and pkt.id == P.BROADCAST_ID:
            self.reads += 1
            self.read_after.append(self.writes)
            return
        if pkt.inst != P.Inst.SYNC_WRITE or len(params) < 4:
            return
        addr = params[0] | (params[1] << 8)
        size = params[2] | (params[3] << 8)
        if addr not in (GOAL_POSITION, INDIRECT_DATA) or size < 4:
            return
        self.writes += 1
        body = params[4:]
        goals = self._whole_rows(body, size)
        if goals is None:
            goals = self._rows(body, size)
        self.last.update(goals)
        if self.keep_history:
            self.history.append((self.clock(), goals))

    def _rows(self, body: bytes, size: int) -> dict[int, float]:
        """Row by row: the reference (and the path for malformed bodies and unknown IDs)."""
        goals: dict[int, float] = {}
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
        return goals

    def _whole_rows(self, body: bytes, size: int) -> dict[int, float] | None:
        """_rows for a body of whole rows of known servos (every goal write the firmware
        sends): IDs and goals out of the body in one struct call, the same expressions per
        row; None where it does not apply."""
        n, rest = divmod(len(body), 1 + size)
        if rest or not n:
            return None
        unpack = self._unpackers.get((size, n))
        if unpack is None:
            unpack = self._unpackers[size, n] = struct.Struct("<" + ("Bi" + "x" * (size - 4)) * n).unpack
        vals = unpack(body)
        ids = vals[0::2]
        plan = self._plans.get(ids)
        if plan is None:
            if any(i not in self.by_id for i in ids):
                return None
            js = [self.by_id[i] for i in ids]
            plan = self._plans[ids] = (
                [j.index for j in js], [j.servo.offset for j in js], [j.servo.direction for j in js],
                [j.body.joint.lower - TOLERANCE for j in js], [j.body.joint.upper + TOLERANCE for j in js])
        index, offsets, directions, lows, highs = plan
        centre, unit = ct.POSITION_CENTRE, ct.POSITION_UNIT
        qs = [((t - centre) * unit - o) / d for t, o, d in zip(vals[1::2], offsets, directions)]
        if not all([lo <= q <= hi for q, lo, hi in zip(qs, lows, highs)]):   # (nan fails too)
            for sid, q in zip(ids, qs):
                j = self.by_id[sid]
                lo, hi = j.body.joint.lower, j.body.joint.upper
                if not (math.isfinite(q) and lo - TOLERANCE <= q <= hi + TOLERANCE):
                    self.violations.append(Violation(self.clock(), j.index, sid, q, lo, hi))
        return dict(zip(index, qs))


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
