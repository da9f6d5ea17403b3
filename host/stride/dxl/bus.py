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

from . import protocol as P
from .control_table import HW_ERROR_NAMES
from .faults import Faults
from .motion import FirstOrderServo, MotionBackend
from .protocol import Err, Inst
from .servo import EmulatedServo

CLEAR_MULTI_TURN = bytes((0x01, 0x44, 0x58, 0x4C, 0x22))
_GROUP = frozenset((Inst.SYNC_READ, Inst.FAST_SYNC_READ, Inst.BULK_READ, Inst.FAST_BULK_READ,
                    Inst.SYNC_WRITE, Inst.BULK_WRITE))  # always broadcast


@dataclass
class Reply:
    delay: float   # seconds to wait before sending (Return Delay Time, injected latency)
    data: bytes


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
        for s in servos:
            self.add(s)

    def add(self, servo: EmulatedServo) -> None:
        if servo.id in self.servos:
            raise ValueError(f"two servos with ID {servo.id} on the bus")
        self.servos[servo.id] = servo
        self.backend.attach(servo.id, servo.spec, servo.state)

    # --- time ---------------------------------------------------------------------------
    def advance(self) -> None:
        now = self.clock()
        dt = min(max(now - self.t_last, 0.0), 0.5)
        self.t_last = now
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
            self.backend.rename(old_id, s.id)

    # --- group instructions (always broadcast) ------------------------------------------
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
