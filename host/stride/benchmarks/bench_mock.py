"""The mock servo bus per control tick, as the simulation drives it: the firmware's
SYNC_WRITE (goal position + sequence tag through Indirect Data 224, 21 servos) and its
FAST_SYNC_READ (11 bytes from Indirect Data 228), decoded, executed and answered by a Bus
of the reference robot's servos with the firmware's indirect mapping and a trivial motion
backend (so the figure is the mock's own cost). The straightforward reference path
(stride.dxl.reference) and the fast one in the same run, microseconds per tick and the
ratio. Prints figures; asserts nothing."""

from __future__ import annotations

import struct
import time
from collections.abc import Mapping
from pathlib import Path

from ..dxl import protocol as P
from ..dxl.bus import Bus
from ..dxl.config import load_servo_map
from ..dxl.control_table import table
from ..dxl.motion import MotionBackend, MotionCommand, MotionState
from ..dxl.reference import ReferenceBus, ReferenceServo
from ..dxl.servo import EmulatedServo
from ..servo_data import ServoSpec

REF = Path(__file__).resolve().parents[3] / "models" / "ref_biped"
PERIOD = 0.005             # s: the reference robot's 200 Hz control tick
FEEDBACK = 126             # Present Current/Load, where the firmware's read window starts
# Measured at the start of this work (commit 2661d15, before the fast paths) on the 2-core
# development machine with this benchmark: the reference path below reproduces it.
BEFORE_US = 939.0


class Follow(MotionBackend):
    """Each servo halves the distance to its goal per step: motion without physics cost."""

    def __init__(self) -> None:
        self.states: dict[int, MotionState] = {}

    def attach(self, servo_id: int, spec: ServoSpec, initial: MotionState) -> None:
        self.states[servo_id] = MotionState(initial.position)

    def detach(self, servo_id: int) -> None:
        self.states.pop(servo_id, None)

    def step(self, commands: Mapping[int, MotionCommand], dt: float) -> Mapping[int, MotionState]:
        if dt > 0:
            for sid, cmd in commands.items():
                st = self.states[sid]
                v = (cmd.goal_position - st.position) * 0.5 / dt
                st.position += v * dt
                st.velocity = v
        return self.states


def firmware_packets(ids: list[int], tag: int) -> tuple[bytes, bytes]:
    """One tick's instruction packets as stride_dxl.c sends them with sequence_check."""
    goals = {i: struct.pack("<iB", 2048 + 16 * k + tag, tag) for k, i in enumerate(ids)}
    return (P.instruction(P.BROADCAST_ID, P.Inst.SYNC_WRITE, P.sync_write_params(224, 5, goals)),
            P.instruction(P.BROADCAST_ID, P.Inst.FAST_SYNC_READ, P.sync_read_params(228, 11, ids)))


def make_bus(reference: bool) -> tuple[Bus, list[int], list[float]]:
    """A bus of the reference robot's servos, booted as the firmware boots them."""
    servo = ReferenceServo if reference else EmulatedServo
    entries = load_servo_map(REF)
    now = [0.0]
    cls = ReferenceBus if reference else Bus
    bus = cls([servo(e.id, table(e.model)) for e in entries], backend=Follow(), clock=lambda: now[0])
    mapping = b"".join(struct.pack("<H", 116 + k if k < 4 else 228 if k == 4 else FEEDBACK + k - 5) for k in range(15))
    for e in entries:
        bus.receive(P.instruction(e.id, P.Inst.WRITE, P.write_params(168, mapping)))
        bus.receive(P.instruction(e.id, P.Inst.WRITE, P.write_params(64, b"\x01")))
    return bus, [e.id for e in entries], now


def us_per_tick(reference: bool, ticks: int) -> float:
    bus, ids, now = make_bus(reference)
    packets = [firmware_packets(ids, tag) for tag in range(256)]

    def run(n: int) -> None:
        for k in range(n):
            write, read = packets[k & 0xFF]
            now[0] += PERIOD
            bus.receive(write)
            (reply,) = bus.receive(read)

    run(20)  # plans and caches built, as after the firmware's first tick
    best = float("inf")
    for _ in range(3):
        t0 = time.perf_counter()
        run(ticks)
        best = min(best, (time.perf_counter() - t0) / ticks * 1e6)
    return best


def run() -> None:
    n = len(load_servo_map(REF))
    ref = us_per_tick(True, 100)
    fast = us_per_tick(False, 1000)
    print(f"mock bus, {n} servos, SYNC_WRITE 224/5 + FAST_SYNC_READ 228/11 per tick (best of 3):")
    print(f"  before (measured at the start, commit 2661d15): {BEFORE_US:8.1f} us/tick")
    print(f"  reference path (stride.dxl.reference):          {ref:8.1f} us/tick")
    print(f"  fast path (stride.dxl.bus/servo):                {fast:8.1f} us/tick   "
          f"{ref / fast:5.1f}x faster than the reference")
    print(f"  share of a {PERIOD * 1e3:.0f} ms tick at 20x real time ({PERIOD / 20 * 1e6:.0f} us): "
          f"{fast / (PERIOD / 20 * 1e6) * 100:.0f} %")
