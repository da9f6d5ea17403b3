"""Control tables of the Dynamixel X-series models the mock emulates, written from the
ROBOTIS e-manual pages (XM430-W350, XL430-W250, XM540-W270; XM430-W210 and XM540-W150
share their sibling's layout). Each field: address, size, access, area
(EEPROM below address 64, RAM from 64), default and range. Units are in UNITS."""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass

EEPROM_END = 64  # addresses below are EEPROM: writable only while Torque Enable is 0
TABLE_SIZE = 662  # last indirect data byte is 661

# Unit of one count of the X series (e-manual): rad, rad/s, A, V, fraction of full PWM.
POSITION_UNIT = 2.0 * math.pi / 4096.0
VELOCITY_UNIT = 0.229 * 2.0 * math.pi / 60.0
CURRENT_UNIT = 2.69e-3
VOLTAGE_UNIT = 0.1
PWM_UNIT = 0.113e-2
LOAD_UNIT = 0.1e-2
POSITION_CENTRE = 2048  # tick at which the servo angle is 0 rad

# Hardware Error Status (70) bits
HW_VOLTAGE = 0x01
HW_OVERHEAT = 0x04
HW_ENCODER = 0x08
HW_SHOCK = 0x10
HW_OVERLOAD = 0x20
HW_ERROR_NAMES = {"voltage": HW_VOLTAGE, "overheat": HW_OVERHEAT, "overheating": HW_OVERHEAT,
                  "encoder": HW_ENCODER, "shock": HW_SHOCK, "overload": HW_OVERLOAD}

BAUD_RATES = {0: 9600, 1: 57600, 2: 115200, 3: 1_000_000, 4: 2_000_000, 5: 3_000_000,
              6: 4_000_000, 7: 4_500_000}

MODE_CURRENT, MODE_VELOCITY, MODE_POSITION, MODE_EXT_POSITION, MODE_CURRENT_POSITION, MODE_PWM = 0, 1, 3, 4, 5, 16


_STRUCTS = {(n, signed): struct.Struct("<" + (c.lower() if signed else c))
            for n, c in ((1, "B"), (2, "H"), (4, "I")) for signed in (False, True)}


@dataclass(frozen=True)
class Field:
    name: str
    addr: int
    size: int
    writable: bool
    default: int | None = 0     # None: set at run time (goals follow present state)
    lo: int | None = None        # static range, inclusive; None = any value of its size
    hi: int | None = None
    signed: bool = False

    @property
    def eeprom(self) -> bool:
        return self.addr < EEPROM_END

    @property
    def end(self) -> int:
        return self.addr + self.size


@dataclass(frozen=True)
class ControlTable:
    model: str
    model_number: int
    fields: tuple[Field, ...]
    operating_modes: tuple[int, ...]
    has_current: bool
    firmware: int = 46

    def __post_init__(self) -> None:
        by_name = {f.name: f for f in self.fields}
        by_addr: dict[int, Field] = {}
        for f in self.fields:
            for a in range(f.addr, f.end):
                if a in by_addr:
                    raise ValueError(f"{self.model}: {f.name} overlaps {by_addr[a].name} at {a}")
                by_addr[a] = f
        object.__setattr__(self, "_by_name", by_name)
        object.__setattr__(self, "_by_addr", by_addr)
        for f in self.fields:
            if f.size not in (1, 2, 4):
                raise ValueError(f"{self.model}: {f.name} is {f.size} bytes (fields are 1, 2 or 4)")
        # name -> (unpack_from, pack_into of the unsigned form, addr, end, mask): the mock's
        # register access without Field property look-ups (it is on every control tick)
        codecs = {f.name: (_STRUCTS[f.size, f.signed].unpack_from, _STRUCTS[f.size, False].pack_into,
                           f.addr, f.end, (1 << (8 * f.size)) - 1) for f in self.fields}
        object.__setattr__(self, "codecs", codecs)
        # (addr, length) -> compiled checks of a direct write (EmulatedServo._check_direct);
        # they depend on the layout only, so servos of one model share them
        object.__setattr__(self, "write_checks", {})

    def field(self, name: str) -> Field:
        try:
            return self._by_name[name]  # type: ignore[attr-defined]
        except KeyError:
            raise KeyError(f"{self.model} has no control-table field '{name}'") from None

    def has(self, name: str) -> bool:
        return name in self._by_name  # type: ignore[attr-defined]

    def at(self, addr: int) -> Field | None:
        return self._by_addr.get(addr)  # type: ignore[attr-defined]


class FieldGroup:
    """Fields in ascending address order, read with one struct call (the bytes between
    them skipped); `runs` are the contiguous runs among them, each with a pack_into of the
    unsigned forms and the masks that wrap a value to its size as EmulatedServo.set does.
    For the mock's per-tick register traffic."""

    def __init__(self, table: ControlTable, names: list[str]) -> None:
        fields = [table.field(n) for n in names]
        for a, b in zip(fields, fields[1:]):
            if b.addr < a.end:
                raise ValueError(f"{table.model}: field group not in address order at {b.name}")
        self.fields = fields
        self.addr = fields[0].addr
        self.end = fields[-1].end
        fmt, pos = "<", self.addr
        for f in fields:
            fmt += ("x" * (f.addr - pos)) + _STRUCTS[f.size, f.signed].format[1:]
            pos = f.end
        self.unpack_from = struct.Struct(fmt).unpack_from
        # contiguous runs for writing: (pack_into, addr, first index, end index, masks)
        runs: list[tuple] = []
        k = 0
        while k < len(fields):
            j = k + 1
            while j < len(fields) and fields[j].addr == fields[j - 1].end:
                j += 1
            fmt = "<" + "".join(_STRUCTS[f.size, False].format[1:] for f in fields[k:j])
            runs.append((struct.Struct(fmt).pack_into, fields[k].addr, k, j,
                         tuple((1 << (8 * f.size)) - 1 for f in fields[k:j])))
            k = j
        self.runs = runs

    def read(self, mem: bytearray) -> tuple[int, ...]:
        return self.unpack_from(mem, self.addr)


def _common(temp_limit: int, vmax: int, vmin: int, vrange: tuple[int, int], vel_limit: int,
            current_limit: int | None, gains: tuple[int, int, int, int, int],
            drive_mode_hi: int, external_ports: bool) -> tuple[Field, ...]:
    F = Field
    fs = [
        F("Model Number", 0, 2, False, None),
        F("Model Information", 2, 4, False, 0),
        F("Firmware Version", 6, 1, False, None),
        F("ID", 7, 1, True, 1, 0, 252),
        F("Baud Rate", 8, 1, True, 1, 0, 7),
        F("Return Delay Time", 9, 1, True, 250, 0, 254),
        F("Drive Mode", 10, 1, True, 0, 0, drive_mode_hi),
        F("Operating Mode", 11, 1, True, 3, 0, 16),
        F("Secondary ID", 12, 1, True, 255, 0, 255),
        F("Protocol Type", 13, 1, True, 2, 1, 2),
        F("Homing Offset", 20, 4, True, 0, -1044479, 1044479, signed=True),
        F("Moving Threshold", 24, 4, True, 10, 0, 1023),
        F("Temperature Limit", 31, 1, True, temp_limit, 0, 100),
        F("Max Voltage Limit", 32, 2, True, vmax, *vrange),
        F("Min Voltage Limit", 34, 2, True, vmin, *vrange),
        F("PWM Limit", 36, 2, True, 885, 0, 885),
        F("Velocity Limit", 44, 4, True, vel_limit, 0, 1023),
        F("Max Position Limit", 48, 4, True, 4095, 0, 4095),
        F("Min Position Limit", 52, 4, True, 0, 0, 4095),
        F("Shutdown", 63, 1, True, 0x34, 0, 0xFF),
        F("Torque Enable", 64, 1, True, 0, 0, 1),
        F("LED", 65, 1, True, 0, 0, 1),
        F("Status Return Level", 68, 1, True, 2, 0, 2),
        F("Registered Instruction", 69, 1, False, 0),
        F("Hardware Error Status", 70, 1, False, 0),
        F("Velocity I Gain", 76, 2, True, gains[0], 0, 16383),
        F("Velocity P Gain", 78, 2, True, gains[1], 0, 16383),
        F("Position D Gain", 80, 2, True, gains[2], 0, 16383),
        F("Position I Gain", 82, 2, True, gains[3], 0, 16383),
        F("Position P Gain", 84, 2, True, gains[4], 0, 16383),
        F("Feedforward 2nd Gain", 88, 2, True, 0, 0, 16383),
        F("Feedforward 1st Gain", 90, 2, True, 0, 0, 16383),
        F("Bus Watchdog", 98, 1, True, 0, 0, 127),
        F("Goal PWM", 100, 2, True, 0, -885, 885, signed=True),
        F("Goal Velocity", 104, 4, True, 0, -1023, 1023, signed=True),
        F("Profile Acceleration", 108, 4, True, 0, 0, 32767),
        F("Profile Velocity", 112, 4, True, 0, 0, 32767),
        F("Goal Position", 116, 4, True, None, -1048575, 1048575, signed=True),
        F("Realtime Tick", 120, 2, False, 0),
        F("Moving", 122, 1, False, 0),
        F("Moving Status", 123, 1, False, 0),
        F("Present PWM", 124, 2, False, 0, signed=True),
        F("Present Velocity", 128, 4, False, 0, signed=True),
        F("Present Position", 132, 4, False, None, signed=True),
        F("Velocity Trajectory", 136, 4, False, 0, signed=True),
        F("Position Trajectory", 140, 4, False, 0, signed=True),
        F("Present Input Voltage", 144, 2, False, 120),
        F("Present Temperature", 146, 1, False, 30),
    ]
    if current_limit is not None:
        fs.append(F("Current Limit", 38, 2, True, current_limit, 0, current_limit))
        fs.append(F("Goal Current", 102, 2, True, 0, -current_limit, current_limit, signed=True))
        fs.append(F("Present Current", 126, 2, False, 0, signed=True))
    else:
        fs.append(F("Present Load", 126, 2, False, 0, signed=True))
    if external_ports:
        for k in range(3):
            fs.append(F(f"External Port Mode {k + 1}", 56 + k, 1, True, 3, 0, 3))
            fs.append(F(f"External Port Data {k + 1}", 152 + 2 * k, 2, True, 0, 0, 4095))
    for k in range(28):
        fs.append(F(f"Indirect Address {k + 1}", 168 + 2 * k, 2, True, 224 + k, 64, 661))
        fs.append(F(f"Indirect Data {k + 1}", 224 + k, 1, True, 0))
    for k in range(28):
        fs.append(F(f"Indirect Address {k + 29}", 578 + 2 * k, 2, True, 634 + k, 64, 661))
        fs.append(F(f"Indirect Data {k + 29}", 634 + k, 1, True, 0))
    return tuple(fs)


XM430_W350 = ControlTable(
    "xm430-w350", 1020,
    _common(80, 160, 95, (95, 160), 200, 1193, (1920, 100, 0, 0, 800), 5, False),
    (0, 1, 3, 4, 5, 16), True)
XL430_W250 = ControlTable(
    "xl430-w250", 1060,
    _common(72, 140, 60, (60, 140), 265, None, (1000, 100, 4000, 0, 640), 13, False),
    (1, 3, 4, 16), False)
XM540_W270 = ControlTable(
    "xm540-w270", 1120,
    _common(80, 160, 95, (95, 160), 128, 2047, (1920, 100, 0, 0, 800), 5, True),
    (0, 1, 3, 4, 5, 16), True)

# Models with the same layout, units and limits as one above (they differ in gear ratio,
# so in strength; the model number is what a client sees). XH430 is not among them: its
# current unit is not 2.69 mA.
_ALIASES = {
    "xm430-w210": (XM430_W350, 1030),
    "xm540-w150": (XM540_W270, 1130),
}

TABLES: dict[str, ControlTable] = {t.model: t for t in (XM430_W350, XL430_W250, XM540_W270)}
for _name, (_base, _num) in _ALIASES.items():
    TABLES[_name] = ControlTable(_name, _num, _base.fields, _base.operating_modes, _base.has_current)
BY_MODEL_NUMBER: dict[int, ControlTable] = {t.model_number: t for t in TABLES.values()}


def table(model: str | int) -> ControlTable:
    """Control table by model name (`xm430-w350`) or model number (1020)."""
    if isinstance(model, int):
        if model not in BY_MODEL_NUMBER:
            raise KeyError(f"no control table for model number {model} "
                           f"(known: {', '.join(str(n) for n in sorted(BY_MODEL_NUMBER))})")
        return BY_MODEL_NUMBER[model]
    key = model.strip().lower()
    if key not in TABLES:
        raise KeyError(f"no control table for servo model '{model}' (known: {', '.join(sorted(TABLES))})")
    return TABLES[key]
