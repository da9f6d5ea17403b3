"""One emulated Dynamixel X-series servo: its control table memory (EEPROM kept across
REBOOT, RAM reset), the access rules of READ/WRITE (read-only and undefined addresses,
partial fields, ranges and limits, EEPROM locked while torque is on), REG_WRITE/ACTION,
REBOOT, FACTORY_RESET, CLEAR, and Hardware Error Status with torque-off on shutdown.
Motion itself is the bus's backend's job: the servo turns registers into a MotionCommand
and a MotionState back into registers."""

from __future__ import annotations

import math

from ..servo_data import BY_MODEL_NUMBER as SPECS_BY_NUMBER, ServoSpec
from . import control_table as ct
from .control_table import ControlTable, Field
from .motion import MotionCommand, MotionState
from .protocol import ALERT, Err

INDIRECT_DATA = [(224, 168), (634, 578)]  # (first data address, first address address), 28 each


def _indirect_target(addr: int, mem: bytearray) -> int | None:
    for data0, addr0 in INDIRECT_DATA:
        if data0 <= addr < data0 + 28:
            k = addr - data0
            a = addr0 + 2 * k
            return mem[a] | (mem[a + 1] << 8)
    return None


class EmulatedServo:
    def __init__(self, dxl_id: int, table: ControlTable, position: float = 0.0) -> None:
        if not 0 <= dxl_id <= 252:
            raise ValueError(f"servo ID {dxl_id} out of range 0..252")
        self.table = table
        self.spec: ServoSpec = SPECS_BY_NUMBER.get(table.model_number) or SPECS_BY_NUMBER[1020]
        self.mem = bytearray(ct.TABLE_SIZE)
        self.registered: tuple[int, bytes] | None = None
        self.state = MotionState(position=position)
        self._factory_defaults()
        self.set("ID", dxl_id)
        self._power_on()

    # --- register access (no rules: for the emulator itself and tests) -------------------
    def get(self, name: str) -> int:
        f = self.table.field(name)
        return int.from_bytes(self.mem[f.addr:f.end], "little", signed=f.signed)

    def set(self, name: str, value: int) -> None:
        f = self.table.field(name)
        self.mem[f.addr:f.end] = (int(value) & ((1 << (8 * f.size)) - 1)).to_bytes(f.size, "little")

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
