"""One emulated Dynamixel X-series servo: its control table memory (EEPROM kept across
REBOOT, RAM reset), the access rules of READ/WRITE (read-only and undefined addresses,
partial fields, ranges and limits, EEPROM locked while torque is on), REG_WRITE/ACTION,
REBOOT, FACTORY_RESET, CLEAR, and Hardware Error Status with torque-off on shutdown.
Motion itself is the bus's backend's job: the servo turns registers into a MotionCommand
and a MotionState back into registers.

The bus calls into every servo several times per control tick, so the hot paths work
from what does not change between ticks: register codecs per control table, READ/WRITE
plans through Indirect Data (kept while the Indirect Address bytes they were made from
are unchanged, which is checked on every use), the field checks of a write per (address,
length), the last MotionCommand while its registers are unchanged. reference.py keeps the
straightforward versions; tests hold the two to byte-identical results."""

from __future__ import annotations

import math
from operator import itemgetter

from ..servo_data import BY_MODEL_NUMBER as SPECS_BY_NUMBER, ServoSpec
from . import control_table as ct
from .control_table import ControlTable, Field, FieldGroup
from .motion import MotionCommand, MotionState
from .protocol import ALERT, Err

INDIRECT_DATA = [(224, 168), (634, 578)]  # (first data address, first address address), 28 each


def _indirect_target(addr: int, mem: bytearray, consulted: list[int] | None = None) -> int | None:
    """The address Indirect Data `addr` stands for, or None when `addr` is not Indirect
    Data. `consulted` collects the Indirect Address bytes read (what a plan depends on)."""
    for data0, addr0 in INDIRECT_DATA:
        if data0 <= addr < data0 + 28:
            k = addr - data0
            a = addr0 + 2 * k
            if consulted is not None:
                consulted += (a, a + 1)
            return mem[a] | (mem[a + 1] << 8)
    return None


# Units as module constants: the per-tick conversions read them without attribute look-ups.
_POSITION_UNIT, _VELOCITY_UNIT = ct.POSITION_UNIT, ct.VELOCITY_UNIT
_CURRENT_UNIT, _LOAD_UNIT, _POSITION_CENTRE = ct.CURRENT_UNIT, ct.LOAD_UNIT, ct.POSITION_CENTRE

# Plans kept per servo (a controller uses a handful of (addr, length) pairs).
_MAX_PLANS = 256

# Limit rules of writes checked against other registers (_limit_rule, _run_checks).
_LIMIT_POSITION, _LIMIT_ABS, _LIMIT_MODE, _LIMIT_TORQUE = range(4)
_ABS_LIMITS = {"Goal Velocity": "Velocity Limit", "Goal Current": "Current Limit", "Goal PWM": "PWM Limit"}


class _Plan:
    """How a READ or WRITE of (addr, length) maps onto memory through Indirect Data, as
    the straightforward per-byte walk finds it, kept until the Indirect Address bytes it
    read change: `mem[key_span] == key`, tested on every use, is the whole validity check
    (so a change of the map by whatever path is seen; the span covers the few Indirect
    Address bytes the walk read, 10 for the firmware's goal window). `parts`: (address,
    offset in the request, length) runs: for a read, where each run of the reply comes
    from; for a write, the segments, with their compiled checks as a fourth element."""

    __slots__ = ("key_span", "key", "parts", "fetch")

    def __init__(self, mem: bytearray, consulted: list[int], parts: list[tuple]) -> None:
        self.key_span = slice(min(consulted, default=0), max(consulted, default=-1) + 1)
        self.key = bytes(mem[self.key_span])
        self.parts = tuple(parts)
        # reads: mem -> the runs' bytes (one bytearray, or a tuple of them to join)
        self.fetch = itemgetter(*[slice(a, a + n) for a, _, n, *_ in parts])


class EmulatedServo:
    def __init__(self, dxl_id: int, table: ControlTable, position: float = 0.0) -> None:
        if not 0 <= dxl_id <= 252:
            raise ValueError(f"servo ID {dxl_id} out of range 0..252")
        self.table = table
        self.spec: ServoSpec = SPECS_BY_NUMBER.get(table.model_number) or SPECS_BY_NUMBER[1020]
        self.mem = bytearray(ct.TABLE_SIZE)
        self.registered: tuple[int, bytes] | None = None
        self.state = MotionState(position=position)
        self._codecs = table.codecs
        self._plans: dict[tuple[int, int, bool], _Plan] = {}  # (addr, length, is_write)
        self._checks = table.write_checks
        has_i = table.has_current
        self._command_fields = FieldGroup(table, [
            "Operating Mode", "Homing Offset", *(["Current Limit"] if has_i else []), "Velocity Limit",
            "Torque Enable", "Goal PWM", *(["Goal Current"] if has_i else []), "Goal Velocity",
            "Profile Acceleration", "Profile Velocity", "Goal Position"])
        self._command_key = b""  # the command fields' bytes when _command was built
        self._command: MotionCommand | None = None
        self._present_fields = FieldGroup(table, [
            "Present PWM", "Present Current" if has_i else "Present Load", "Present Velocity", "Present Position"])
        tick_moving = FieldGroup(table, ["Realtime Tick", "Moving"])
        if len(self._present_fields.runs) != 1 or len(tick_moving.runs) != 1:
            raise ValueError(f"{table.model}: Present registers not contiguous as in the X series")
        self._present_run = self._present_fields.runs[0]  # one pack for the four
        self._tick_moving_run = tick_moving.runs[0]
        self._torque_addr = table.field("Torque Enable").addr  # one unsigned byte: mem[a] is its value
        self._has_current = has_i
        self._present_inputs = FieldGroup(table, ["Homing Offset", "Moving Threshold"])
        self._moving = table.codecs["Moving"]
        self._realtime_tick = table.codecs["Realtime Tick"]
        # refresh(): the registers sync_present/tick_ms read, and the span they write
        read_from = [table.codecs[f.name] for f in self._present_inputs.fields]
        wrote = [table.codecs[f.name] for f in tick_moving.fields] + \
            [table.codecs[f.name] for f in self._present_fields.fields]
        self._refresh_in = slice(min(c[2] for c in read_from), max(c[3] for c in read_from))
        self._refresh_out = slice(min(c[2] for c in wrote), max(c[3] for c in wrote))
        self._refresh_key: tuple = ()
        self._refresh_read = self._refresh_wrote = bytearray()
        self._factory_defaults()
        self.set("ID", dxl_id)
        self._power_on()

    # --- register access (no rules: for the emulator itself and tests) -------------------
    def get(self, name: str) -> int:
        try:
            unpack_from, _, addr, _, _ = self._codecs[name]
        except KeyError:
            self.table.field(name)  # raises the error that names the table
            raise
        return unpack_from(self.mem, addr)[0]

    def set(self, name: str, value: int) -> None:
        try:
            _, pack_into, addr, _, mask = self._codecs[name]
        except KeyError:
            self.table.field(name)
            raise
        pack_into(self.mem, addr, int(value) & mask)  # two's complement of the size, as a register holds it

    @property
    def id(self) -> int:
        return self.mem[7]

    def _factory_defaults(self, keep_id: bool = False, keep_baud: bool = False) -> None:
        dxl_id, baud = self.mem[7], self.mem[8]
        for f in self.table.fields:
            if f.eeprom and f.default is not None:
                self.set(f.name, f.default)
        self.set("Model Number", self.table.model_number)
        self.set("Firmware Version", self.table.firmware)
        if keep_id:
            self.mem[7] = dxl_id
        if keep_baud:
            self.mem[8] = baud

    def _power_on(self) -> None:
        """RAM to its initial values (power-up or REBOOT); goal = present position."""
        for f in self.table.fields:
            if not f.eeprom and f.default is not None:
                self.set(f.name, f.default)
        self.registered = None
        self.state.velocity = 0.0
        self.state.current = 0.0
        self.sync_present()
        self.set("Goal Position", self.get("Present Position"))

    # --- unit conversion -----------------------------------------------------------------
    def _ticks(self, angle: float) -> int:
        return int(round(angle / ct.POSITION_UNIT)) + ct.POSITION_CENTRE + self.get("Homing Offset")

    def _angle(self, ticks: int) -> float:
        return (ticks - ct.POSITION_CENTRE - self.get("Homing Offset")) * ct.POSITION_UNIT

    def command(self) -> MotionCommand:
        """The registers as a MotionCommand. Built again only when one of the bytes it is
        made of changed (a read of the bus within one tick asks again with nothing new);
        backends treat commands as read-only, so handing out the same one is safe."""
        g = self._command_fields
        key = self.mem[g.addr:g.end]
        if key == self._command_key and self._command is not None:
            return self._command
        has_i = self._has_current
        if has_i:
            mode, homing, i_lim, v_lim, torque, pwm, i_goal, v_goal, p_acc, p_vel, goal = g.read(self.mem)
        else:
            mode, homing, v_lim, torque, pwm, v_goal, p_acc, p_vel, goal = g.read(self.mem)
            i_lim = i_goal = 0
        # the same expressions, in the same order, as the reference's (bit-identical floats);
        # positional, in MotionCommand's field order: torque_on, mode, goal_position,
        # goal_velocity, goal_current, goal_pwm, profile_velocity, profile_acceleration,
        # velocity_limit, current_limit (keywords cost a third of the construction)
        cmd = MotionCommand(
            bool(torque),
            mode,
            (goal - _POSITION_CENTRE - homing) * _POSITION_UNIT,
            v_goal * _VELOCITY_UNIT,
            i_goal * _CURRENT_UNIT if has_i else 0.0,
            pwm / 885.0,
            p_vel * _VELOCITY_UNIT,
            p_acc * 214.577 * 2 * math.pi / 3600.0,
            v_lim * _VELOCITY_UNIT,
            i_lim * _CURRENT_UNIT if has_i else math.inf,
        )
        self._command_key = bytes(key)
        self._command = cmd
        return cmd

    def sync_present(self, now: float | None = None) -> None:
        """MotionState -> Present PWM, Current/Load, Velocity, Position and Moving (and,
        given `now`, Realtime Tick as tick_ms does): the values the reference sets field
        by field, with one pack per contiguous run of registers."""
        st = self.state
        mem = self.mem
        homing, threshold = self._present_inputs.read(mem)
        ticks = int(round(st.position / _POSITION_UNIT)) + _POSITION_CENTRE + homing  # as _ticks()
        velocity = int(round(st.velocity / _VELOCITY_UNIT))
        if self._has_current:
            current = int(round(st.current / _CURRENT_UNIT))
        else:
            current = int(round(max(-1.0, min(1.0, st.current)) / _LOAD_UNIT))
        pwm = int(round(st.pwm * 885))
        pack_into, addr, _, _, (m_pwm, m_cur, m_vel, m_pos) = self._present_run
        pack_into(mem, addr, pwm & m_pwm, current & m_cur, velocity & m_vel, ticks & m_pos)
        # Moving compares Present Velocity as the register holds it (wrapped, signed)
        v = velocity & m_vel
        if v > m_vel >> 1:
            v -= m_vel + 1
        moving = int(abs(v) > threshold)
        if now is None:
            _, pack_into, m_addr, _, _ = self._moving
            pack_into(mem, m_addr, moving)
        else:
            pack_into, addr, _, _, (m_tick, _) = self._tick_moving_run
            pack_into(mem, addr, (int(now * 1000.0) % 32768) & m_tick, moving)

    def refresh(self, now: float) -> None:
        """sync_present() then tick_ms(now): what the bus does to every servo each packet.
        Skipped when what they read (motion state, now, Homing Offset, Moving Threshold)
        is as it was last time and what they wrote is still there, since they would write
        the same bytes: the read that follows the goal write at the same instant (dt 0)
        costs a comparison per servo instead of the conversions."""
        st = self.state
        mem = self.mem
        key = (st.position, st.velocity, st.current, st.pwm, now)
        if key == self._refresh_key and mem[self._refresh_in] == self._refresh_read \
                and mem[self._refresh_out] == self._refresh_wrote:
            return
        self.sync_present(now)
        self._refresh_key = key
        self._refresh_read = mem[self._refresh_in]  # slices of a bytearray are copies
        self._refresh_wrote = mem[self._refresh_out]

    def tick_ms(self, now: float) -> None:
        _, pack_into, addr, _, mask = self._realtime_tick
        pack_into(self.mem, addr, (int(now * 1000.0) % 32768) & mask)

    # --- errors --------------------------------------------------------------------------
    @property
    def alert(self) -> int:
        return ALERT if self.get("Hardware Error Status") else 0

    def raise_hardware_error(self, bits: int) -> None:
        """Set Hardware Error Status bits; torque goes off when Shutdown covers them."""
        self.set("Hardware Error Status", self.get("Hardware Error Status") | bits)
        if bits & self.get("Shutdown"):
            self.set("Torque Enable", 0)

    # --- protocol operations (return an error number per the e-manual) -------------------
    def read(self, addr: int, length: int) -> tuple[int, bytes]:
        if length < 1 or addr < 0 or addr + length > ct.TABLE_SIZE:
            return Err.ACCESS, b""
        mem = self.mem
        plan = self._plans.get((addr, length, False))
        if plan is None or mem[plan.key_span] != plan.key:
            plan = self._remember((addr, length, False), self._read_plan(addr, length))
        if len(plan.parts) == 1:
            return Err.NONE, bytes(plan.fetch(mem))
        return Err.NONE, b"".join(plan.fetch(mem))

    def _read_plan(self, addr: int, length: int) -> _Plan:
        """The reference read's per-byte walk (reference.ReferenceServo.read), recorded:
        the source address of each byte, merged into runs."""
        consulted: list[int] = []
        parts: list[list[int]] = []
        for i in range(length):
            src = addr + i
            tgt = _indirect_target(src, self.mem, consulted)
            if tgt is not None and 0 <= tgt < ct.TABLE_SIZE:
                src = tgt
            if parts and parts[-1][0] + parts[-1][2] == src:
                parts[-1][2] += 1
            else:
                parts.append([src, i, 1])
        return _Plan(self.mem, consulted, [tuple(p) for p in parts])  # type: ignore[misc]

    def _segments(self, addr: int, data: bytes) -> list[tuple[int, bytes]]:
        """The write as it lands: direct bytes as they are, Indirect Data bytes moved to the
        addresses their Indirect Address holds, runs of consecutive targets kept together
        (an indirect byte that stands for itself, the default, stays a plain byte). From a
        plan kept per (addr, length) while the Indirect Address bytes it read stay as they
        were (reference.ReferenceServo._segments walks the bytes every time)."""
        return [(t, data[o:o + n]) for t, o, n, _ in self._write_plan(addr, len(data)).parts]

    def _write_plan(self, addr: int, length: int) -> _Plan:
        plan = self._plans.get((addr, length, True))
        if plan is None or self.mem[plan.key_span] != plan.key:
            plan = self._remember((addr, length, True), self._compile_write(addr, length))
        return plan

    def _remember(self, key: tuple[int, int, bool], plan: _Plan) -> _Plan:
        if len(self._plans) >= _MAX_PLANS:
            self._plans.clear()  # a client that reads every (addr, length) there is: start over
        self._plans[key] = plan
        return plan

    def _compile_write(self, addr: int, length: int) -> _Plan:
        """The reference walk (reference.ReferenceServo._segments) over a `length`-byte
        write, recorded as (target, offset, length, checks) segments and the Indirect
        Address bytes it read."""
        consulted: list[int] = []
        mem = self.mem
        segs: list[list[int]] = []
        for i in range(length):
            a = addr + i
            tgt = _indirect_target(a, mem, consulted)
            t = a if tgt is None or not 64 <= tgt < ct.TABLE_SIZE else tgt
            indirect_self = tgt is not None and t == a
            if segs and segs[-1][0] + segs[-1][2] == t and not indirect_self and \
                    _indirect_target(segs[-1][0], mem, consulted) is None:
                segs[-1][2] += 1
            else:
                segs.append([t, i, 1])
        return _Plan(mem, consulted, [(t, o, n, self._checks_for(t, n)) for t, o, n in segs])

    def _checks_for(self, addr: int, length: int) -> tuple[tuple, ...]:
        checks = self._checks.get((addr, length))
        if checks is None:
            if len(self._checks) >= _MAX_PLANS:
                self._checks.clear()
            checks = self._checks[addr, length] = _compile_checks(self.table, addr, length)
        return checks

    def check_write(self, addr: int, data: bytes) -> int:
        """Validate a WRITE without applying it: the first error number, or 0. Indirect Data
        takes the size, range and access of the address it stands for (e-manual)."""
        if not data or addr < 0 or addr + len(data) > ct.TABLE_SIZE:
            return Err.ACCESS
        return self._check_segments(self._segments(addr, data))

    def _check_segments(self, segs: list[tuple[int, bytes]]) -> int:
        for seg_addr, seg in segs:
            err = self._check_direct(seg_addr, seg)
            if err:
                return err
        return Err.NONE

    def _check_direct(self, addr: int, data: bytes) -> int:
        """The reference's _check_direct with the field walk done once per (addr, length) and
        kept in the table (_compile_checks): what is left per write is the data checks."""
        return self._run_checks(self._checks_for(addr, len(data)), addr, data)

    def _run_checks(self, checks: tuple[tuple, ...], addr: int, data: bytes) -> int:
        if not checks:
            return Err.NONE
        mem = self.mem
        torque = mem[self._torque_addr]
        for c in checks:
            if len(c) == 1:
                return c[0]  # structural error (undefined, read-only or partial field)
            signed, o, e, eeprom, lo, hi, limit = c
            if eeprom and torque:
                return Err.ACCESS
            v = int.from_bytes(data[o:e], "little", signed=signed)
            if lo is not None and not lo <= v <= hi:
                return Err.DATA_RANGE
            if limit is None:
                continue
            # the reference's _limit_error, its _value_in look-ups resolved by _limit_rule:
            # each source is (in the written data?, offset there or address, unpack_from)
            kind = limit[0]
            if kind == _LIMIT_POSITION:
                _, (m_in, m_at, m_get), (l_in, l_at, l_get), (h_in, h_at, h_get) = limit
                if m_get(data if m_in else mem, m_at)[0] == ct.MODE_POSITION and \
                        not l_get(data if l_in else mem, l_at)[0] <= v <= h_get(data if h_in else mem, h_at)[0]:
                    return Err.DATA_LIMIT
            elif kind == _LIMIT_ABS:
                _, (x_in, x_at, x_get) = limit
                if abs(v) > x_get(data if x_in else mem, x_at)[0]:
                    return Err.DATA_LIMIT
            elif kind == _LIMIT_MODE:
                if v not in self.table.operating_modes:
                    return Err.DATA_RANGE
            elif v and self.get("Hardware Error Status"):  # _LIMIT_TORQUE
                return Err.RESULT_FAIL  # torque stays off until REBOOT clears the error
        return Err.NONE

    def write(self, addr: int, data: bytes) -> int:
        """check_write then apply_write (the same steps, the plan looked up once)."""
        if not data or addr < 0 or addr + len(data) > ct.TABLE_SIZE:
            return Err.ACCESS
        plan = self._write_plan(addr, len(data))
        for t, o, n, checks in plan.parts:
            if checks:
                err = self._run_checks(checks, t, data[o:o + n])
                if err:
                    return err
        mem = self.mem
        torque = self._torque_addr
        was_torque = mem[torque]
        for t, o, n, _ in plan.parts:
            mem[t:t + n] = data[o:o + n]
        if not was_torque and mem[torque] and not any(t <= 116 < t + n for t, _, n, _ in plan.parts):
            self.set("Goal Position", self.get("Present Position"))  # as _apply_segments
        return Err.NONE

    def apply_write(self, addr: int, data: bytes) -> None:
        self._apply_segments(self._segments(addr, data))

    def _apply_segments(self, segs: list[tuple[int, bytes]]) -> None:
        mem = self.mem
        torque = self._torque_addr
        was_torque = mem[torque]
        goal_written = False
        for seg_addr, seg in segs:
            mem[seg_addr:seg_addr + len(seg)] = seg
            goal_written = goal_written or seg_addr <= 116 < seg_addr + len(seg)
        if not was_torque and mem[torque] and not goal_written:
            # the servo holds where it is until a goal arrives
            self.set("Goal Position", self.get("Present Position"))

    def reg_write(self, addr: int, data: bytes) -> int:
        err = self.check_write(addr, data)
        if err:
            return err
        self.registered = (addr, bytes(data))
        self.set("Registered Instruction", 1)
        return Err.NONE

    def action(self) -> int:
        if self.registered is None:
            return Err.INSTRUCTION
        addr, data = self.registered
        self.registered = None
        self.set("Registered Instruction", 0)
        return self.write(addr, data)

    def reboot(self) -> None:
        self._power_on()

    def factory_reset(self, option: int) -> int:
        if option not in (0xFF, 0x01, 0x02):
            return Err.DATA_RANGE
        if self.get("Torque Enable"):
            return Err.ACCESS
        self._factory_defaults(keep_id=option in (0x01, 0x02), keep_baud=option == 0x02)
        self._power_on()
        return Err.NONE

    def clear_multi_turn(self) -> int:
        if abs(self.state.velocity) > 1e-3:
            return Err.RESULT_FAIL
        turn = 2 * math.pi
        self.state.position = math.remainder(self.state.position, turn)
        self.sync_present()
        return Err.NONE


def _compile_checks(table: ControlTable, addr: int, length: int) -> tuple[tuple, ...]:
    """The field walk of the reference's _check_direct over a direct write of `length`
    bytes at `addr`, done once: per field that can refuse a value, (signed, start and end
    in the data, EEPROM, lo, hi, limit rule or None); a structural error (undefined or
    read-only address, partial field) ends the list as a 1-tuple. Fields that accept any
    value are left out: they cannot be the first error."""
    out: list[tuple] = []
    end = addr + length
    a = addr
    while a < end:
        f = table.at(a)
        if f is None or not f.writable:
            out.append((Err.ACCESS,))
            break
        if f.addr != a or f.end > end:
            out.append((Err.DATA_LENGTH,))
            break
        limit = _limit_rule(table, f, addr, length)
        if f.eeprom or f.lo is not None or limit is not None:
            out.append((f.signed, a - addr, f.end - addr, f.eeprom, f.lo, f.hi, limit))
        a = f.end
    return tuple(out)


def _limit_rule(table: ControlTable, f: Field, addr: int, length: int) -> tuple | None:
    """The limit rule of the reference's _limit_error for field f written within a direct
    write of (addr, length), each register it compares against resolved as the
    reference's _value_in would: from the written data when the write covers it, else
    from memory. None for fields without a rule."""
    def source(name: str) -> tuple:
        unpack_from, _, f_addr, f_end, _ = table.codecs[name]
        if addr <= f_addr and f_end <= addr + length:
            return True, f_addr - addr, unpack_from
        return False, f_addr, unpack_from

    if f.name == "Goal Position":
        return _LIMIT_POSITION, source("Operating Mode"), source("Min Position Limit"), source("Max Position Limit")
    if f.name in _ABS_LIMITS:
        return _LIMIT_ABS, source(_ABS_LIMITS[f.name])
    if f.name == "Operating Mode":
        return (_LIMIT_MODE,)
    if f.name == "Torque Enable":
        return (_LIMIT_TORQUE,)
    return None
