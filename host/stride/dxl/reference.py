"""The mock bus as first written: every register access by field name, every Indirect
Data byte looked up when it is used, every CRC computed from the packet's start. Slow
(about 1 ms per control tick of the reference robot) and plain, so it is the reference
the fast paths of servo.py, bus.py and protocol.py are held to: tests feed both the same
packets and compare replies and memory byte for byte, and bench_mock times both. Not used
by the mock itself. Keep it as it is: a change of behaviour goes into both."""

from __future__ import annotations

import math
import struct

from . import control_table as ct
from . import protocol as P
from .bus import Bus, Reply
from .control_table import Field
from .motion import MotionCommand
from .protocol import Err, Inst
from .servo import EmulatedServo, _indirect_target


class ReferenceDecoder(P.Decoder):
    crc = staticmethod(P.crc16_bytewise)


class ReferenceServo(EmulatedServo):
    """EmulatedServo with the straightforward register access and READ/WRITE paths."""

    def get(self, name: str) -> int:
        f = self.table.field(name)
        return int.from_bytes(self.mem[f.addr:f.end], "little", signed=f.signed)

    def set(self, name: str, value: int) -> None:
        f = self.table.field(name)
        self.mem[f.addr:f.end] = (int(value) & ((1 << (8 * f.size)) - 1)).to_bytes(f.size, "little")

    def command(self) -> MotionCommand:
        mode = self.get("Operating Mode")
        has_i = self.table.has_current
        return MotionCommand(
            torque_on=bool(self.get("Torque Enable")),
            mode=mode,
            goal_position=self._angle(self.get("Goal Position")),
            goal_velocity=self.get("Goal Velocity") * ct.VELOCITY_UNIT,
            goal_current=self.get("Goal Current") * ct.CURRENT_UNIT if has_i else 0.0,
            goal_pwm=self.get("Goal PWM") / 885.0,
            profile_velocity=self.get("Profile Velocity") * ct.VELOCITY_UNIT,
            profile_acceleration=self.get("Profile Acceleration") * 214.577 * 2 * math.pi / 3600.0,
            velocity_limit=self.get("Velocity Limit") * ct.VELOCITY_UNIT,
            current_limit=self.get("Current Limit") * ct.CURRENT_UNIT if has_i else math.inf,
        )

    def sync_present(self) -> None:
        st = self.state
        self.set("Present Position", self._ticks(st.position))
        self.set("Present Velocity", int(round(st.velocity / ct.VELOCITY_UNIT)))
        if self.table.has_current:
            self.set("Present Current", int(round(st.current / ct.CURRENT_UNIT)))
        else:
            self.set("Present Load", int(round(max(-1.0, min(1.0, st.current)) / ct.LOAD_UNIT)))
        self.set("Present PWM", int(round(st.pwm * 885)))
        self.set("Moving", int(abs(self.get("Present Velocity")) > self.get("Moving Threshold")))

    def tick_ms(self, now: float) -> None:
        self.set("Realtime Tick", int(now * 1000.0) % 32768)

    def read(self, addr: int, length: int) -> tuple[int, bytes]:
        if length < 1 or addr < 0 or addr + length > ct.TABLE_SIZE:
            return Err.ACCESS, b""
        out = bytearray(self.mem[addr:addr + length])
        for i in range(length):
            tgt = _indirect_target(addr + i, self.mem)
            if tgt is not None and 0 <= tgt < ct.TABLE_SIZE:
                out[i] = self.mem[tgt]
        return Err.NONE, bytes(out)

    def _segments(self, addr: int, data: bytes) -> list[tuple[int, bytes]]:
        """The write as it lands: direct bytes as they are, Indirect Data bytes moved to the
        addresses their Indirect Address holds, runs of consecutive targets kept together
        (an indirect byte that stands for itself, the default, stays a plain byte)."""
        segs: list[tuple[int, bytearray]] = []
        for i, b in enumerate(data):
            a = addr + i
            tgt = _indirect_target(a, self.mem)
            t = a if tgt is None or not 64 <= tgt < ct.TABLE_SIZE else tgt
            indirect_self = tgt is not None and t == a
            if segs and segs[-1][0] + len(segs[-1][1]) == t and not indirect_self and \
                    _indirect_target(segs[-1][0], self.mem) is None:
                segs[-1][1].append(b)
            else:
                segs.append((t, bytearray((b,))))
        return [(a, bytes(d)) for a, d in segs]

    def check_write(self, addr: int, data: bytes) -> int:
        """Validate a WRITE without applying it: the first error number, or 0. Indirect Data
        takes the size, range and access of the address it stands for (e-manual)."""
        if not data or addr < 0 or addr + len(data) > ct.TABLE_SIZE:
            return Err.ACCESS
        for seg_addr, seg in self._segments(addr, data):
            err = self._check_direct(seg_addr, seg)
            if err:
                return err
        return Err.NONE

    def _check_direct(self, addr: int, data: bytes) -> int:
        end = addr + len(data)
        a = addr
        torque = self.get("Torque Enable")
        while a < end:
            f = self.table.at(a)
            if f is None or not f.writable:
                return Err.ACCESS
            if f.addr != a or f.end > end:
                return Err.DATA_LENGTH
            if f.eeprom and torque:
                return Err.ACCESS
            v = int.from_bytes(data[a - addr:f.end - addr], "little", signed=f.signed)
            if f.lo is not None and not f.lo <= v <= f.hi:  # type: ignore[operator]
                return Err.DATA_RANGE
            lim = self._limit_error(f, v, addr, data)
            if lim:
                return lim
            a = f.end
        return Err.NONE

    def _value_in(self, name: str, addr: int, data: bytes) -> int:
        """The value a field will have after this write (the written one if covered)."""
        f = self.table.field(name)
        if addr <= f.addr and f.end <= addr + len(data):
            return int.from_bytes(data[f.addr - addr:f.end - addr], "little", signed=f.signed)
        return self.get(name)

    def _limit_error(self, f: Field, v: int, addr: int, data: bytes) -> int:
        if f.name == "Goal Position" and self._value_in("Operating Mode", addr, data) in (ct.MODE_POSITION,):
            if not self._value_in("Min Position Limit", addr, data) <= v <= self._value_in("Max Position Limit", addr, data):
                return Err.DATA_LIMIT
        elif f.name == "Goal Velocity" and abs(v) > self._value_in("Velocity Limit", addr, data):
            return Err.DATA_LIMIT
        elif f.name == "Goal Current" and abs(v) > self._value_in("Current Limit", addr, data):
            return Err.DATA_LIMIT
        elif f.name == "Goal PWM" and abs(v) > self._value_in("PWM Limit", addr, data):
            return Err.DATA_LIMIT
        elif f.name == "Operating Mode" and v not in self.table.operating_modes:
            return Err.DATA_RANGE
        elif f.name == "Torque Enable" and v and self.get("Hardware Error Status"):
            return Err.RESULT_FAIL  # torque stays off until REBOOT clears the error
        return Err.NONE

    def write(self, addr: int, data: bytes) -> int:
        err = self.check_write(addr, data)
        if err:
            return err
        self.apply_write(addr, data)
        return Err.NONE

    def apply_write(self, addr: int, data: bytes) -> None:
        was_torque = self.get("Torque Enable")
        goal_written = False
        for seg_addr, seg in self._segments(addr, data):
            self.mem[seg_addr:seg_addr + len(seg)] = seg
            goal_written = goal_written or seg_addr <= 116 < seg_addr + len(seg)
        if not was_torque and self.get("Torque Enable") and not goal_written:
            # the servo holds where it is until a goal arrives
            self.set("Goal Position", self.get("Present Position"))



class ReferenceBus(Bus):
    """Bus with the straightforward per-tick paths (use it with ReferenceServo)."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.decoder = ReferenceDecoder()

    def advance(self) -> None:
        now = self.clock()
        dt = min(max(now - self.t_last, 0.0), 0.5)
        self.t_last = now
        cmds = {sid: s.command() for sid, s in self.servos.items()}
        states = self.backend.step(cmds, dt)
        for sid, s in self.servos.items():
            st = states.get(sid)
            if st is not None:
                s.state.position, s.state.velocity = st.position, st.velocity
                s.state.current, s.state.pwm = st.current, st.pwm
            s.sync_present()
            s.tick_ms(now)

    def handle(self, pkt: P.Packet) -> list[Reply]:
        self.advance()
        inst, params = pkt.inst, pkt.params
        if pkt.id == P.BROADCAST_ID:
            targets = [self.servos[k] for k in sorted(self.servos)]
        elif pkt.id in self.servos:
            targets = [self.servos[pkt.id]]
        else:
            return []
        if inst in (Inst.SYNC_READ, Inst.FAST_SYNC_READ, Inst.BULK_READ, Inst.FAST_BULK_READ,
                    Inst.SYNC_WRITE, Inst.BULK_WRITE):
            if pkt.id != P.BROADCAST_ID:
                return self._emit([self._status(targets[0], Err.INSTRUCTION)])
            return self._group(inst, params)
        if inst == Inst.PING:
            return self._emit([self._status(s, Err.NONE, struct.pack("<HB", s.table.model_number, s.table.firmware))
                               for s in targets])
        replies: list[tuple[EmulatedServo, bytes]] = []
        broadcast = pkt.id == P.BROADCAST_ID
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

    def _group(self, inst: int, params: bytes) -> list[Reply]:
        if inst in (Inst.SYNC_READ, Inst.FAST_SYNC_READ):
            if len(params) < 5:
                return []
            addr, length = struct.unpack("<HH", params[:4])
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
        lengths = []
        delay = 0.0
        broken = False
        for dxl_id, addr, length in items:
            s = self.servos.get(dxl_id)
            lengths.append(length)
            if s is None or dxl_id in self.faults.silent or s.get("Status Return Level") < 1:
                broken = True
                break
            err, data = s.read(addr, length)
            if err:
                data = bytes(length)
            parts.append((dxl_id, (err & 0x7F) | s.alert, data))
            delay += s.get("Return Delay Time") * 2e-6
        if not parts:
            return []
        full = P.fast_status_reference(parts + [(i, 0, bytes(n)) for (i, _, n) in items[len(parts):]])
        if broken:
            cut = 8 + sum(len(d) + 4 for _, _, d in parts)
            full = full[:cut]
        wire = self.faults.apply(full)
        if wire is None:
            return []
        return [Reply(delay + self.faults.latency, wire)]
