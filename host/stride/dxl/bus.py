"""The emulated Dynamixel bus: servos by ID, the instruction dispatcher (every Protocol
2.0 instruction of the facts note, with Status Return Level, broadcast rules and Return
Delay Time), the motion backend stepping all servos between packets, and fault
injection on the replies. Transport-free: bytes in, timed replies out (server.py puts
it on a pseudo-terminal or TCP)."""

from __future__ import annotations

import struct
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass

import numpy as np

from . import control_table as ct
from . import protocol as P
from .control_table import HW_ERROR_NAMES
from .faults import Faults
from .motion import ArrayMotion, FirstOrderServo, MotionBackend
from .protocol import Err, Inst
from .servo import _LIMIT_ABS, _LIMIT_POSITION, EmulatedServo

CLEAR_MULTI_TURN = bytes((0x01, 0x44, 0x58, 0x4C, 0x22))
_GROUP = frozenset((Inst.SYNC_READ, Inst.FAST_SYNC_READ, Inst.BULK_READ, Inst.FAST_BULK_READ,
                    Inst.SYNC_WRITE, Inst.BULK_WRITE))  # always broadcast


@dataclass
class Reply:
    delay: float   # seconds to wait before sending (Return Delay Time, injected latency)
    data: bytes


_UNSET = object()
_DTYPES = {(1, False): "u1", (1, True): "i1", (2, False): "<u2", (2, True): "<i2", (4, False): "<u4", (4, True): "<i4"}


class _ArrayAdvance:
    """Bus.advance for a backend with the ArrayMotion face: the registers a position servo
    follows (Torque Enable, Goal Position, Homing Offset) gathered from every servo's
    memory at once, one step_arrays call, and the Present registers, Moving and Realtime
    Tick computed as arrays with the very expressions of EmulatedServo.command and
    sync_present (numpy's rint rounds half to even as Python's round does) and written back
    as one slice per servo. Only for plain EmulatedServos whose tables put these registers
    at the same addresses; the bus falls back to the per-servo path otherwise, and after
    any change of its servos (IDs, additions). test_sim_servos holds the two paths to
    byte-identical memory and replies."""

    NAMES = ("Torque Enable", "Goal Position", "Homing Offset", "Moving Threshold", "Realtime Tick", "Moving",
             "Moving Status", "Present PWM", "Present Current", "Present Velocity", "Present Position")

    def __init__(self, bus: "Bus") -> None:
        ids = bus.backend.array_ids()
        servos = [bus.servos.get(i) for i in ids]
        if set(ids) != set(bus.servos) or any(type(s) is not EmulatedServo for s in servos):
            raise ValueError("not every servo is a plain EmulatedServo of the backend")
        layouts = set()
        for s in servos:
            fields = [s.table.field(n if n != "Present Current" or s._has_current else "Present Load") for n in self.NAMES]
            layouts.add(tuple((f.addr, f.size, f.signed) for f in fields))
        if len(layouts) != 1:
            raise ValueError("the servos' tables differ in the registers the array path uses")
        (torque, goal, homing, threshold, tick, moving, mstatus, pwm, cur, vel, pos), = layouts
        # Realtime Tick .. Present Position as four 32-bit words, Homing Offset then Moving Threshold
        out_layout = [(f[0] - tick[0], f[1]) for f in (tick, moving, mstatus, pwm, cur, vel, pos)]
        if torque[1] != 1 or homing[0] + homing[1] != threshold[0] or \
                out_layout != [(0, 2), (2, 1), (3, 1), (4, 2), (6, 2), (8, 4), (12, 4)]:
            raise ValueError("the registers are not laid out as in the X series")
        self.servos = servos
        self.mems = [s.mem for s in servos]
        self.states = [s.state for s in servos]
        self.out = slice(tick[0], pos[0] + pos[1])                     # Realtime Tick .. Present Position
        self.size = self.out.stop - self.out.start
        # every register read here, gathered as one span per servo (one join a call, not one
        # per register) and read as records of one structured dtype: a field per register
        lo = min(homing[0], torque[0], goal[0], mstatus[0], tick[0])
        hi = max(threshold[0] + threshold[1], torque[0] + 1, goal[0] + goal[1], mstatus[0] + 1, self.out.stop)
        self.span = slice(lo, hi)
        self.records = np.dtype({
            "names": ["homing", "threshold", "torque", "goal", "mstatus", "out"],
            "formats": [_DTYPES[homing[1], homing[2]], _DTYPES[threshold[1], threshold[2]], "u1",
                        _DTYPES[goal[1], goal[2]], "u1", f"V{self.size}"],
            "offsets": [homing[0] - lo, threshold[0] - lo, torque[0] - lo, goal[0] - lo, mstatus[0] - lo, tick[0] - lo],
            "itemsize": hi - lo})
        self.present_records = np.dtype({
            "names": ["tick", "moving", "mstatus", "pwm", "current", "velocity", "position"],
            "formats": ["<u2", "u1", "u1", "<u2", "<u2", "<u4", "<u4"], "offsets": [0, 2, 3, 4, 6, 8, 12], "itemsize": 16})
        self.split = struct.Struct(f"{self.size}s" * len(servos)).unpack
        self.tick_mask = (1 << (8 * tick[1])) - 1
        self.has_current = np.array([s._has_current for s in servos])
        self.all_current = bool(self.has_current.all())
        self.units = np.array([[ct.POSITION_UNIT], [ct.VELOCITY_UNIT], [ct.CURRENT_UNIT]])
        self._last: tuple | None = None    # (present arrays, now, homing and threshold, written bytes)

    def advance(self, now: float, dt: float, backend: ArrayMotion) -> None:
        mems = self.mems
        span = self.span
        regs = np.frombuffer(b"".join([m[span] for m in mems]), self.records)
        homing, threshold = regs["homing"], regs["threshold"]
        if dt > 0:
            # EmulatedServo.command: (goal - centre - homing) * unit, in exact integers first
            centre = ct.POSITION_CENTRE + homing.astype(np.int64)
            present = backend.step_arrays(regs["torque"] != 0, (regs["goal"].astype(np.int64) - centre) * ct.POSITION_UNIT, dt)
        else:
            present = backend.step_arrays(None, None, 0.0)
            centre = None
        st = self.states
        if present is not None:   # new states: into the servos' MotionState objects
            values = tuple(present.tolist()) if isinstance(present, np.ndarray) else tuple(a.tolist() for a in present)
            for s, p, v, c, w in zip(st, *values):
                s.position, s.velocity, s.current, s.pwm = p, v, c, w
        else:                     # nothing moved: the states as they are (a pose may have set one)
            values = ([s.position for s in st], [s.velocity for s in st], [s.current for s in st], [s.pwm for s in st])
        inputs = homing.tobytes() + threshold.tobytes()
        last = self._last
        if last is not None and last[0] == values and last[1] == now and last[2] == inputs and \
                regs["out"].tobytes() == last[3]:
            return  # the same bytes would be written again (the read after the goal write)
        if centre is None:
            centre = ct.POSITION_CENTRE + homing.astype(np.int64)
        if not isinstance(present, np.ndarray) or present.shape != (4, len(mems)):
            present = np.array(values, dtype=float)
        # EmulatedServo.sync_present and tick_ms, as arrays: position, velocity and current
        # over their units in one division (row by row, the same quotients), then the
        # registers Realtime Tick, Moving, Moving Status, PWM, Current, Velocity, Position
        # as one record per servo (each integer wrapped to its register's width on
        # assignment, as the register holds it)
        raw = np.rint(present[:3] / self.units).astype(np.int64)
        if not self.all_current:
            raw[2] = np.where(self.has_current, raw[2],
                              np.rint(np.minimum(np.maximum(present[2], -1.0), 1.0) / ct.LOAD_UNIT).astype(np.int64))
        vel = raw[1]
        rec = np.empty(len(mems), self.present_records)
        rec["tick"] = (int(now * 1000.0) % 32768) & self.tick_mask
        # Moving compares Present Velocity as the register holds it (wrapped to 32 bits, signed)
        rec["moving"] = np.abs(vel.astype(np.int32).astype(np.int64)) > threshold
        rec["mstatus"] = regs["mstatus"]
        rec["pwm"] = np.rint(present[3] * 885).astype(np.int64)
        rec["current"] = raw[2]
        rec["velocity"] = vel
        rec["position"] = raw[0] + centre
        blob = rec.tobytes()
        o = self.out
        for m, part in zip(mems, self.split(blob)):   # one bytes object per servo, one call
            m[o] = part
        self._last = (values, now, inputs, blob)


def _source_dtype(unpack_from) -> np.dtype:
    """The numpy dtype of a register codec's struct (its unpack_from)."""
    return np.dtype(unpack_from.__self__.format)


class _GroupWrite:
    """SYNC_WRITE of (addr, length) to one list of servos: every servo's write plan
    (servo._write_plan) with the same segments and the same compiled checks, the checks
    as one range per servo (a servo whose data fails one is not written, as
    EmulatedServo.write leaves it), then one slice assignment per segment and servo.
    Valid while the Indirect Address bytes the plans were made from are unchanged (all of
    them compared as one string each time). Raises ValueError for what it does not
    cover (then the per-servo path runs): checks other than range, EEPROM lock, position
    and absolute limits; a write that covers Torque Enable; servos missing or repeated."""

    def __init__(self, bus: "Bus", addr: int, length: int, ids: bytes) -> None:
        servos = [bus.servos.get(i) for i in ids]
        if len(set(ids)) != len(ids) or any(s is None or type(s) is not EmulatedServo for s in servos):
            raise ValueError("servos missing, repeated or not plain")
        plans = [s._write_plan(addr, length) for s in servos]
        p0 = plans[0]
        if any(p.parts != p0.parts or p.key_span != p0.key_span for p in plans):
            raise ValueError("the servos' write plans differ")
        torque_addrs = {s._torque_addr for s in servos}
        if len(torque_addrs) != 1:
            raise ValueError("Torque Enable at different addresses")
        ta = torque_addrs.pop()
        self.torque_addr = ta
        self.mems = [s.mem for s in servos]
        self.key_span = p0.key_span
        self.key = b"".join([bytes(m[p0.key_span]) for m in self.mems])
        self.parts = [(t, o, n) for t, o, n, _ in p0.parts]
        self.stride = length + 1
        self.eeprom = False
        checks = []
        for t, o, n, cs in p0.parts:
            if t <= ta < t + n:
                raise ValueError("the write covers Torque Enable")
            for c in cs:
                if len(c) == 1:
                    raise ValueError("a structural error")
                signed, co, ce, eeprom, lo, hi, limit = c
                dtype = np.dtype({(1, False): "u1", (1, True): "i1", (2, False): "<u2", (2, True): "<i2",
                                  (4, False): "<u4", (4, True): "<i4"}[ce - co, signed])
                if limit is not None and limit[0] not in (_LIMIT_POSITION, _LIMIT_ABS):
                    raise ValueError("a mode or torque rule")
                # each limit source: ("data", offset in the row, dtype) or ("mem", slice, dtype)
                sources = []
                for src in (limit[1:] if limit is not None else ()):
                    in_data, at, unpack_from = src
                    dt = _source_dtype(unpack_from)
                    sources.append(("data", 1 + o + at, dt) if in_data else ("mem", at, dt))
                self.eeprom = self.eeprom or eeprom
                checks.append((1 + o + co, dtype, eeprom, lo, hi, limit[0] if limit is not None else None, sources))
        self.checks = checks
        # the registers the checks read from memory, gathered as one span per servo
        mem_at = [(w, d.itemsize) for *_, sources in checks for src, w, d in sources if src == "mem"]
        self.mem_span = slice(min(w for w, _ in mem_at), max(w + n for w, n in mem_at)) if mem_at else None
        self._regs_raw = b""
        self._regs: dict = {}
        # Every limit a check compares against is in memory (a write that also carried the
        # limit registers would cover Torque Enable): the checks come down to a range per
        # servo and check, kept until those registers (or Torque Enable, for the EEPROM
        # lock) change. The written values are taken out of the packet with one struct
        # call and compared in plain Python, cheaper than numpy for a bus of servos.
        if any(src != "mem" for *_, sources in checks for src, _, _ in sources):
            raise ValueError("a limit from the written data")
        fmt, pos = "", 0
        for at, dtype, *_ in checks:
            if at < pos:
                raise ValueError("checks out of order")
            fmt += "x" * (at - pos) + dtype.char
            pos = at + dtype.itemsize
        self.unpack_rows = struct.Struct("<" + (fmt + "x" * (self.stride - pos)) * len(servos)).unpack
        # the segments' bytes out of the packet in one struct call, as the integers (or
        # strings) that pack_into / an index / a slice put back: cheaper than a slice of the
        # packet and a slice assignment per segment and servo
        fmt, pos, self.writers = "x", 1, []   # x: the row's ID byte
        for t, o, n in self.parts:
            code = {1: "B", 2: "H", 4: "I"}.get(n, f"{n}s")
            fmt += "x" * (1 + o - pos) + code
            pos = 1 + o + n
            self.writers.append((t, 0 if n == 1 else 1 if n in (2, 4) else 2,
                                 struct.Struct("<" + code).pack_into if n in (2, 4) else None))
        self.unpack_parts = struct.Struct("<" + (fmt + "x" * (self.stride - pos)) * len(servos)).unpack
        self.goal_window = [w[1] for w in self.writers] == [1, 0]
        self._ranges_key: tuple | None = None
        self._lows: list[list] = []
        self._highs: list[list] = []

    def current(self) -> bool:
        span = self.key_span
        return b"".join([m[span] for m in self.mems]) == self.key

    def _column(self, rows: np.ndarray, at: int, dtype: np.dtype) -> np.ndarray:
        return np.ascontiguousarray(rows[:, at:at + dtype.itemsize]).view(dtype)[:, 0].astype(np.int64)

    def _limit_registers(self, regs_raw: bytes) -> None:
        if regs_raw != self._regs_raw:   # the limit registers (EEPROM): as arrays once per change
            span = self.mem_span
            regs = np.frombuffer(regs_raw, np.uint8).reshape(len(self.mems), -1)
            self._regs = {(w, d): self._column(regs, w - span.start, d)
                          for *_, sources in self.checks for src, w, d in sources if src == "mem"}
            self._regs_raw = regs_raw

    def _make_ranges(self, torque: bytes) -> None:
        """Per check and servo, the values _run_checks lets through: the static range,
        narrowed by the position limits in position mode or by the absolute limit; empty
        for an EEPROM field while torque is on."""
        inf = float("inf")
        self._lows, self._highs = [], []
        n = len(self.mems)
        for at, dtype, eeprom, lo, hi, kind, sources in self.checks:
            regs = [self._regs[w, d].tolist() for _, w, d in sources]
            lows, highs = [], []
            for k in range(n):
                low, high = (lo, hi) if lo is not None else (-inf, inf)
                if eeprom and torque[k]:
                    low, high = 1, 0
                if kind == _LIMIT_POSITION:
                    mode, min_limit, max_limit = (r[k] for r in regs)
                    if mode == ct.MODE_POSITION:
                        low, high = max(low, min_limit), min(high, max_limit)
                elif kind == _LIMIT_ABS:
                    x = regs[0][k]
                    low, high = max(low, -x), min(high, x)
                lows.append(low)
                highs.append(high)
            self._lows.append(lows)
            self._highs.append(highs)

    def _refused_ranges(self, body: bytes, mems: list) -> set[int] | None:
        span = self.mem_span
        regs_raw = b"".join([m[span] for m in mems]) if span is not None else b""
        ta = self.torque_addr
        torque = bytes([m[ta] for m in mems]) if self.eeprom else b""
        key = (regs_raw, torque)
        if key != self._ranges_key:
            if span is not None:
                self._limit_registers(regs_raw)
            self._make_ranges(torque)
            self._ranges_key = key
        vals = self.unpack_rows(body)
        nc = len(self.checks)
        refused: set[int] | None = None
        for ci in range(nc):
            column, lows, highs = vals[ci::nc], self._lows[ci], self._highs[ci]
            if not all([low <= v <= high for v, low, high in zip(column, lows, highs)]):
                refused = (refused or set()) | {k for k, (v, low, high) in enumerate(zip(column, lows, highs))
                                                if not low <= v <= high}
        return refused

    def write(self, body: bytes) -> None:
        mems = self.mems
        refused = self._refused_ranges(body, mems) if self.checks else None
        vals = self.unpack_parts(body)
        writers = self.writers
        if not refused and self.goal_window:   # the firmware's goal window: goal (4 bytes) + tag
            (t0, _, put), (t1, _, _) = writers
            it = iter(vals)
            for m, goal, tag in zip(mems, it, it):
                put(m, t0, goal)
                m[t1] = tag
            return
        np_ = len(writers)
        for k, m in enumerate(mems):
            if refused and k in refused:
                continue
            for j, (t, kind, put) in enumerate(writers):
                v = vals[k * np_ + j]
                if kind == 0:
                    m[t] = v
                elif kind == 1:
                    put(m, t, v)
                else:
                    m[t:t + len(v)] = v


class _GroupRead:
    """FAST_SYNC_READ of (addr, length) from one list of servos: every servo's read plan
    the same runs of memory (one itemgetter for all), kept while the Indirect Address bytes
    are unchanged. The per-servo path runs when a servo is silent or answers no reads."""

    def __init__(self, bus: "Bus", addr: int, length: int, ids: bytes) -> None:
        servos = [bus.servos.get(i) for i in ids]
        if any(s is None or type(s) is not EmulatedServo for s in servos) or \
                length < 1 or addr < 0 or addr + length > ct.TABLE_SIZE:
            raise ValueError("servos missing or not plain, or a read error")
        for s in servos:
            s.read(addr, length)   # builds the plans
        plans = [s._plans[(addr, length, False)] for s in servos]
        p0 = plans[0]
        if any(p.parts != p0.parts or p.key_span != p0.key_span for p in plans):
            raise ValueError("the servos' read plans differ")
        tables = {s.table for s in servos}
        codecs = [t.codecs for t in tables]
        self.srl, self.rdt, self.hw = (
            {c[name][2] for c in codecs} for name in ("Status Return Level", "Return Delay Time", "Hardware Error Status"))
        if len(self.srl) != 1 or len(self.rdt) != 1 or len(self.hw) != 1:
            raise ValueError("the tables differ")
        self.srl, self.rdt, self.hw = self.srl.pop(), self.rdt.pop(), self.hw.pop()
        self.id_bytes = bytes(ids)
        self.length = length
        self.idset = set(ids)
        self.mems = [s.mem for s in servos]
        self.key_span = p0.key_span
        self.key = b"".join([bytes(m[p0.key_span]) for m in self.mems])
        self.fetch = p0.fetch
        self.single = len(p0.parts) == 1

    def current(self) -> bool:
        span = self.key_span
        return b"".join([m[span] for m in self.mems]) == self.key

    def answered(self, silent: set[int]) -> bool:
        """Every servo answers (none silent, none at Status Return Level 0)."""
        srl = self.srl
        return (not silent or not self.idset & silent) and min([m[srl] for m in self.mems]) >= 1

    def reply(self) -> tuple[bytes, float]:
        """The fast reply (P.fast_status's bytes) and its delay (the servos' Return Delay Times)."""
        fetch, hw, rdt, mems = self.fetch, self.hw, self.rdt, self.mems
        if self.single:
            block = b"".join([fetch(m) for m in mems])
        else:
            block = b"".join([b"".join(fetch(m)) for m in mems])
        errs = bytes([0x80 if m[hw] else 0 for m in mems])   # ALERT while a hardware error stands
        delay = 0.0
        for m in mems:
            delay += m[rdt] * 2e-6   # as the per-servo loop adds them
        return P.fast_status_block(self.id_bytes, errs, block, self.length), delay


class CycleClock:
    """Bus time that moves on `period` seconds at each control cycle's goal write (a SYNC_WRITE
    at the first addressed servo's Goal Position, or at its Indirect Data 1, where the driver's
    sequence check maps the goal), not with the wall clock. A board in lockstep under an
    emulator takes whatever wall time the emulator needs for a tick; with this clock its servos
    move as they would at its tick rate, and the same commands give the same motion every run."""

    def __init__(self, period: float) -> None:
        if not period > 0.0:
            raise ValueError(f"cycle clock period {period} s must be positive")
        self.period = period
        self.t = 0.0
        self.cycles = 0

    def __call__(self) -> float:
        return self.t

    def goal_write(self, servo: EmulatedServo | None, addr: int) -> None:
        """A SYNC_WRITE at addr reached servo (its first ID): one cycle on when it is a goal write."""
        if servo is None:
            return
        table = servo.table
        goals = [table.field(n).addr for n in ("Goal Position", "Indirect Data 1") if table.has(n)]
        if addr in goals:
            self.t += self.period
            self.cycles += 1


class Bus:
    def __init__(self, servos: Iterable[EmulatedServo], backend: MotionBackend | None = None,
                 clock: Callable[[], float] = time.monotonic, faults: Faults | None = None) -> None:
        self.servos: dict[int, EmulatedServo] = {}
        self.backend = backend or FirstOrderServo()
        self.clock = clock
        self.faults = faults or Faults()
        self.decoder = P.Decoder()
        self.t_last = clock()
        self.instructions = 0
        self.version = 0   # counts changes of self.servos (the array path is made for one set)
        self._array: _ArrayAdvance | None = None
        self._array_version = -1   # the version self._array was decided for
        self._groups: dict[tuple, _GroupWrite | _GroupRead | None] = {}   # (inst, addr, length, ids) -> path
        self._groups_version = 0
        for s in servos:
            self.add(s)

    def add(self, servo: EmulatedServo) -> None:
        if servo.id in self.servos:
            raise ValueError(f"two servos with ID {servo.id} on the bus")
        self.servos[servo.id] = servo
        self.version += 1
        self.backend.attach(servo.id, servo.spec, servo.state)

    def _array_path(self) -> _ArrayAdvance | None:
        """The array path for the servos as they are now, or None (decided once per change)."""
        if self._array_version != self.version:
            self._array = None
            self._array_version = self.version
            if isinstance(self.backend, ArrayMotion):
                try:
                    self._array = _ArrayAdvance(self)
                except ValueError:
                    pass
        return self._array

    # --- time ---------------------------------------------------------------------------
    def advance(self) -> None:
        now = self.clock()
        dt = min(max(now - self.t_last, 0.0), 0.5)
        self.t_last = now
        array = self._array if self._array_version == self.version else self._array_path()
        if array is not None:
            array.advance(now, dt, self.backend)  # type: ignore[arg-type]
            return
        servos = self.servos
        cmds = {sid: s.command() for sid, s in servos.items()}
        states = self.backend.step(cmds, dt)
        for sid, s in servos.items():
            st = states.get(sid)
            own = s.state
            if st is not None and st is not own:  # a backend may hand back the servo's own state
                own.position, own.velocity = st.position, st.velocity
                own.current, own.pwm = st.current, st.pwm
            s.refresh(now)

    # --- faults -------------------------------------------------------------------------
    def raise_hardware_error(self, dxl_id: int, kind: str) -> None:
        servo = self._servo(dxl_id)
        try:
            bits = HW_ERROR_NAMES[kind.lower()]
        except KeyError:
            raise ValueError(f"unknown hardware error '{kind}' (known: {', '.join(sorted(HW_ERROR_NAMES))})") from None
        servo.raise_hardware_error(bits)

    def _servo(self, dxl_id: int) -> EmulatedServo:
        if dxl_id not in self.servos:
            raise ValueError(f"no servo with ID {dxl_id} on the bus (IDs: {sorted(self.servos)})")
        return self.servos[dxl_id]

    def set_position(self, dxl_id: int, angle: float) -> None:
        """Put a servo's output at `angle` (rad, servo frame), at rest."""
        s = self._servo(dxl_id)
        s.state.position, s.state.velocity = angle, 0.0
        st = getattr(self.backend, "states", {}).get(dxl_id)
        if st is not None:
            st.position, st.velocity = angle, 0.0
        s.sync_present()
        if not s.get("Torque Enable"):
            s.set("Goal Position", s.get("Present Position"))

    # --- bytes in, replies out ----------------------------------------------------------
    def receive(self, data: bytes) -> list[Reply]:
        self.decoder.feed(data)
        out: list[Reply] = []
        for pkt in self.decoder.packets():
            if pkt.is_status:
                continue  # another device's reply (or our own echo): not for servos
            self.instructions += 1
            out += self.handle(pkt)
        while self.decoder.bad_crc_ids:
            bad_id = self.decoder.bad_crc_ids.pop(0)
            s = self.servos.get(bad_id)
            if s is not None and s.get("Status Return Level") == 2:
                out += self._emit([(s, P.status(s.id, Err.CRC | s.alert))])
        return out

    def _emit(self, items: list[tuple[EmulatedServo | None, bytes]]) -> list[Reply]:
        """Replies to one request, in order: each after its servo's Return Delay Time; an
        injected latency delays the first (so the whole sequence), once per request."""
        out = []
        latency = self.faults.latency
        for servo, data in items:
            if servo is not None and servo.id in self.faults.silent:
                continue
            delay = (servo.get("Return Delay Time") * 2e-6 if servo is not None else 0.0) + latency
            latency = 0.0
            wire = self.faults.apply(data)
            if wire is not None:
                out.append(Reply(delay, wire))
        return out

    def _status(self, s: EmulatedServo, err: int, params: bytes = b"") -> tuple[EmulatedServo, bytes]:
        return s, P.status(s.id, (err & 0x7F) | s.alert, params)

    def handle(self, pkt: P.Packet) -> list[Reply]:
        if isinstance(self.clock, CycleClock) and pkt.inst == Inst.SYNC_WRITE and len(pkt.params) >= 5:
            # the cycle's time passes before its goals land: the servos move under the last ones
            self.clock.goal_write(self.servos.get(pkt.params[4]), pkt.params[0] | pkt.params[1] << 8)
        self.advance()
        inst, params = pkt.inst, pkt.params
        broadcast = pkt.id == P.BROADCAST_ID
        if not broadcast and pkt.id not in self.servos:
            return []
        if inst in _GROUP:
            if not broadcast:
                return self._emit([self._status(self.servos[pkt.id], Err.INSTRUCTION)])
            return self._group(inst, params)
        targets = [self.servos[k] for k in sorted(self.servos)] if broadcast else [self.servos[pkt.id]]
        if inst == Inst.PING:
            return self._emit([self._status(s, Err.NONE, struct.pack("<HB", s.table.model_number, s.table.firmware))
                               for s in targets])
        replies: list[tuple[EmulatedServo, bytes]] = []
        for s in targets:
            level = s.get("Status Return Level")  # the level in force when the packet came
            err, data = self._single(s, inst, params, broadcast)
            if broadcast or err is None:
                continue
            if inst == Inst.READ and level >= 1 or level == 2:
                replies.append(self._status(s, err, data))
        out = self._emit(replies)
        for s in targets:  # deferred effects that must follow the reply
            pending = getattr(s, "_after_reply", None)
            if pending:
                pending()
                s._after_reply = None  # type: ignore[attr-defined]
        return out

    def _single(self, s: EmulatedServo, inst: int, params: bytes, broadcast: bool) -> tuple[int | None, bytes]:
        if inst == Inst.READ:
            if len(params) != 4:
                return Err.DATA_LENGTH, b""
            addr, length = struct.unpack("<HH", params)
            return s.read(addr, length)
        if inst in (Inst.WRITE, Inst.REG_WRITE):
            if len(params) < 3:
                return Err.DATA_LENGTH, b""
            addr = params[0] | (params[1] << 8)
            data = params[2:]
            if inst == Inst.REG_WRITE:
                return s.reg_write(addr, data), b""
            old_id = s.id
            err = s.check_write(addr, data)
            if err:
                return err, b""
            if addr <= 7 < addr + len(data) and data[7 - addr] != old_id:
                new_id = data[7 - addr]
                if new_id in self.servos:
                    return Err.DATA_RANGE, b""
                # reply from the old ID, then answer to the new one
                s._after_reply = lambda: self._apply_id_change(s, addr, data, old_id)  # type: ignore[attr-defined]
                return Err.NONE, b""
            s.apply_write(addr, data)
            return Err.NONE, b""
        if inst == Inst.ACTION:
            err = s.action()
            return (None if broadcast else err), b""
        if inst == Inst.REBOOT:
            s._after_reply = s.reboot  # type: ignore[attr-defined]
            return Err.NONE, b""
        if inst == Inst.FACTORY_RESET:
            if len(params) != 1:
                return Err.DATA_LENGTH, b""
            if broadcast and params[0] == 0xFF:
                return Err.ACCESS, b""
            if params[0] not in (0xFF, 0x01, 0x02):
                return Err.DATA_RANGE, b""
            if s.get("Torque Enable"):
                return Err.ACCESS, b""
            old_id = s.id
            opt = params[0]
            s._after_reply = lambda: self._apply_reset(s, opt, old_id)  # type: ignore[attr-defined]
            return Err.NONE, b""
        if inst == Inst.CLEAR:
            if params != CLEAR_MULTI_TURN:
                return Err.DATA_RANGE, b""
            err = s.clear_multi_turn()
            if not err:
                self.set_position(s.id, s.state.position)  # the backend keeps the state too
            return err, b""
        return Err.INSTRUCTION, b""

    def _apply_id_change(self, s: EmulatedServo, addr: int, data: bytes, old_id: int) -> None:
        s.apply_write(addr, data)
        del self.servos[old_id]
        self.servos[s.id] = s
        self.version += 1
        self.backend.rename(old_id, s.id)
        if old_id in self.faults.silent:
            self.faults.silent.discard(old_id)
            self.faults.silent.add(s.id)

    def _apply_reset(self, s: EmulatedServo, option: int, old_id: int) -> None:
        s.factory_reset(option)
        if s.id != old_id:
            if s.id in self.servos:
                s.set("ID", old_id)  # two servos cannot share an ID in the emulator
                return
            del self.servos[old_id]
            self.servos[s.id] = s
            self.version += 1
            self.backend.rename(old_id, s.id)

    # --- group instructions (always broadcast) ------------------------------------------
    def _group(self, inst: int, params: bytes) -> list[Reply]:
        if inst in (Inst.SYNC_READ, Inst.FAST_SYNC_READ):
            if len(params) < 5:
                return []
            addr, length = struct.unpack("<HH", params[:4])
            if inst == Inst.FAST_SYNC_READ:   # the array path first: it needs no item list
                group = self._group_path(_GroupRead, inst, addr, length, params[4:])
                if group is not None and group.answered(self.faults.silent):
                    data, delay = group.reply()
                    wire = self.faults.apply(data)
                    return [] if wire is None else [Reply(delay + self.faults.latency, wire)]
            items = [(i, addr, length) for i in params[4:]]
        elif inst in (Inst.BULK_READ, Inst.FAST_BULK_READ):
            if len(params) % 5 or not params:
                return []
            items = [struct.unpack("<BHH", params[k:k + 5]) for k in range(0, len(params), 5)]
        elif inst == Inst.SYNC_WRITE:
            if len(params) < 4:
                return []
            addr, length = struct.unpack("<HH", params[:4])
            body = params[4:]
            if length == 0 or len(body) % (length + 1):
                return []
            group = self._group_path(_GroupWrite, inst, addr, length, body[::length + 1])
            if group is not None:
                group.write(body)
                return []
            for k in range(0, len(body), length + 1):
                s = self.servos.get(body[k])
                if s is not None:
                    s.write(addr, body[k + 1:k + 1 + length])
            return []
        else:  # BULK_WRITE
            k = 0
            while k + 5 <= len(params):
                dxl_id, addr, length = struct.unpack("<BHH", params[k:k + 5])
                data = params[k + 5:k + 5 + length]
                k += 5 + length
                s = self.servos.get(dxl_id)
                if s is not None and len(data) == length:
                    s.write(addr, data)
            return []
        if inst in (Inst.SYNC_READ, Inst.BULK_READ):
            replies: list[tuple[EmulatedServo, bytes]] = []
            for dxl_id, addr, length in items:
                s = self.servos.get(dxl_id)
                if s is None or s.get("Status Return Level") < 1:
                    continue
                err, data = s.read(addr, length)
                replies.append(self._status(s, err, data))
            return self._emit(replies)
        # fast reads: one packet, each servo appends its segment in turn; a servo that does
        # not answer ends the chain (the ones after it wait for it), so the packet is short
        parts: list[tuple[int, int, bytes]] = []
        delay = 0.0
        broken = False
        servos, silent = self.servos, self.faults.silent
        for dxl_id, addr, length in items:
            s = servos.get(dxl_id)
            if s is None or dxl_id in silent or s.get("Status Return Level") < 1:
                broken = True
                break
            err, data = s.read(addr, length)
            if err:
                data = bytes(length)
            parts.append((dxl_id, (err & 0x7F) | s.alert, data))
            delay += s.get("Return Delay Time") * 2e-6
        if not parts:
            return []
        full = P.fast_status(parts + [(i, 0, bytes(n)) for (i, _, n) in items[len(parts):]])
        if broken:
            cut = 8 + sum(len(d) + 4 for _, _, d in parts)
            full = full[:cut]
        wire = self.faults.apply(full)
        if wire is None:
            return []
        return [Reply(delay + self.faults.latency, wire)]

    def _group_path(self, cls, inst: int, addr: int, length: int, ids: bytes):
        """The array path of a group instruction to these servos (made on first use, made
        again when the plans it was made from went stale, forgotten when the bus's servos
        change), or None where it does not apply."""
        if self._groups_version != self.version:
            self._groups.clear()
            self._groups_version = self.version
        key = (inst, addr, length, bytes(ids))
        group = self._groups.get(key, _UNSET)
        if group is _UNSET or (group is not None and not group.current()):
            if len(self._groups) >= 64:
                self._groups.clear()
            try:
                group = cls(self, addr, length, ids)
            except ValueError:
                group = None
            self._groups[key] = group
        return group

    # --- run-time control lines ---------------------------------------------------------
    def control(self, line: str) -> str:
        """Apply one control line (the mock's stdin protocol); returns the answer line.

        fault drop SHARE | fault corrupt SHARE | fault latency MS | fault silent ID |
        fault revive ID | fault hwerror ID KIND | fault clear | fault seed N |
        get ID FIELD | set ID FIELD VALUE | pose ID RAD | ids | stats"""
        words = line.split()
        if not words:
            return "ERR empty control line"
        try:
            if words[0] == "fault" and len(words) >= 2:
                what, args = words[1], words[2:]
                f = self.faults
                if what in ("drop", "corrupt") and len(args) == 1:
                    v = float(args[0])
                    old = getattr(f, what)
                    setattr(f, what, v)
                    try:
                        f.check()
                    except ValueError:
                        setattr(f, what, old)
                        raise
                elif what == "latency" and len(args) == 1:
                    v = float(args[0]) / 1000.0
                    if v < 0:
                        raise ValueError(f"latency {args[0]} ms must not be negative")
                    f.latency = v
                elif what == "silent" and len(args) == 1:
                    f.silent.add(self._servo(int(args[0])).id)
                elif what == "revive" and len(args) == 1:
                    f.silent.discard(int(args[0]))
                elif what == "hwerror" and len(args) == 2:
                    self.raise_hardware_error(int(args[0]), args[1])
                elif what == "clear" and not args:
                    f.clear()
                elif what == "seed" and len(args) == 1:
                    f.reseed(int(args[0]))
                else:
                    return f"ERR bad fault command '{line.strip()}'"
                return f"OK {line.strip()}"
            if words[0] == "get" and len(words) >= 3:
                self.advance()
                s = self._servo(int(words[1]))
                return f"OK {s.get(' '.join(words[2:]))}"
            if words[0] == "set" and len(words) >= 4:
                s = self._servo(int(words[1]))
                s.set(" ".join(words[2:-1]), int(words[-1]))
                return "OK"
            if words[0] == "pose" and len(words) == 3:
                # move a servo's output by hand (servo angle, rad): as when a robot is posed for calibration
                s = self._servo(int(words[1]))
                self.set_position(s.id, float(words[2]))
                return "OK"
            if words[0] == "ids":
                return "OK " + " ".join(str(i) for i in sorted(self.servos))
            if words[0] == "stats":
                return (f"OK instructions={self.instructions} crc_errors={self.decoder.crc_errors} "
                        f"dropped={self.faults.dropped} corrupted={self.faults.corrupted}")
        except (ValueError, KeyError) as exc:
            return f"ERR {exc}"
        return f"ERR unknown control line '{line.strip()}'"
