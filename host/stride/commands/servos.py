"""`stride servos`: set up Dynamixel servos before (and after) a robot is assembled, through
a USB adapter such as the U2D2, with the ROBOTIS SDK (dynamixel-sdk): find them (scan),
give them IDs (set-id) and a baud rate (set-baud), look at them (status) and measure the
zero offsets of the robot's joints (calibrate, written into the robot YAML). With --model
every answer is checked against the robot's servo list (IDs and models)."""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass

from ..cli import UserError

BAUD_CODES = {9600: 0, 57600: 1, 115200: 2, 1_000_000: 3, 2_000_000: 4, 3_000_000: 5, 4_000_000: 6, 4_500_000: 7}
SDK_BAUDS = (9600, 57600, 115200, 1_000_000, 2_000_000, 3_000_000, 4_000_000)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("servos", help="scan, set IDs and baud, status and calibration of Dynamixel servos",
                       description=__doc__)
    p.add_argument("--port", required=True, help="serial port of the adapter, e.g. /dev/ttyUSB0 (or a mock's PTY)")
    p.add_argument("--baud", type=int, default=57600, help="bus baud rate (factory default 57600)")
    p.add_argument("--model", help="robot model folder or robot.yaml to check against (and calibrate)")
    act = p.add_subparsers(dest="action", metavar="ACTION", required=True)
    act.add_parser("scan", help="broadcast ping: every servo on the bus")
    s = act.add_parser("set-id", help="change a servo's ID")
    s.add_argument("old", type=int)
    s.add_argument("new", type=int)
    s = act.add_parser("set-baud", help="change a servo's baud rate (it then listens at RATE)")
    s.add_argument("id", type=int)
    s.add_argument("rate", type=int)
    s = act.add_parser("status", help="state of servos (all found, or the IDs given)")
    s.add_argument("ids", type=int, nargs="*")
    s = act.add_parser("calibrate", help="with the robot held in its zero pose, measure each joint's offset into the YAML")
    s.add_argument("--dry-run", action="store_true", help="print the offsets, leave the YAML as it is")
    p.set_defaults(func=run)


@dataclass
class Found:
    id: int
    model_number: int
    firmware: int


class Bus:
    """The SDK's port and packet handler, with errors turned into UserError."""

    def __init__(self, port: str, baud: int) -> None:
        from dynamixel_sdk import PacketHandler, PortHandler

        if baud not in SDK_BAUDS:
            raise UserError(f"baud {baud} is not one the adapter can use ({', '.join(map(str, SDK_BAUDS))})")
        self.port = PortHandler(port)
        try:
            opened = self.port.openPort()
        except Exception as exc:  # pyserial raises its own SerialException
            raise UserError(f"cannot open serial port '{port}': {exc}") from None
        if not opened or not self.port.setBaudRate(baud):
            raise UserError(f"cannot open serial port '{port}' at {baud} baud")
        self.ph = PacketHandler(2.0)

    def close(self) -> None:
        self.port.closePort()

    def _check(self, what: str, comm: int, err: int) -> None:
        from dynamixel_sdk import COMM_SUCCESS

        if comm != COMM_SUCCESS:
            raise UserError(f"{what}: {self.ph.getTxRxResult(comm)}")
        if err & 0x7F:
            raise UserError(f"{what}: servo error {err & 0x7F} ({self.ph.getRxPacketError(err)})")

    def ping(self, dxl_id: int) -> int | None:
        from dynamixel_sdk import COMM_SUCCESS

        model, comm, _ = self.ph.ping(self.port, dxl_id)
        return model if comm == COMM_SUCCESS else None

    def scan(self) -> list[Found]:
        from dynamixel_sdk import COMM_RX_TIMEOUT, COMM_SUCCESS

        found, comm = self.ph.broadcastPing(self.port)
        if comm not in (COMM_SUCCESS, COMM_RX_TIMEOUT):
            raise UserError(f"broadcast ping failed: {self.ph.getTxRxResult(comm)}")
        return [Found(i, v[0], v[1]) for i, v in sorted(found.items())]

    def read(self, dxl_id: int, addr: int, size: int, signed: bool = False) -> int:
        fn = {1: self.ph.read1ByteTxRx, 2: self.ph.read2ByteTxRx, 4: self.ph.read4ByteTxRx}[size]
        value, comm, err = fn(self.port, dxl_id, addr)
        self._check(f"ID {dxl_id}: reading address {addr}", comm, err)
        if signed and value >= 1 << (8 * size - 1):
            value -= 1 << (8 * size)
        return value

    def write(self, dxl_id: int, addr: int, size: int, value: int) -> None:
        fn = {1: self.ph.write1ByteTxRx, 2: self.ph.write2ByteTxRx, 4: self.ph.write4ByteTxRx}[size]
        comm, err = fn(self.port, dxl_id, addr, value)
        self._check(f"ID {dxl_id}: writing address {addr}", comm, err)


def _model_name(number: int) -> str:
    from ..servo_data import BY_MODEL_NUMBER

    spec = BY_MODEL_NUMBER.get(number)
    return spec.name if spec else f"model {number}"


def _expected(args: argparse.Namespace):
    if not args.model:
        return None
    from ..dxl.config import load_servo_map

    try:
        return load_servo_map(args.model)
    except (ValueError, FileNotFoundError, KeyError) as exc:
        raise UserError(str(exc.args[0] if isinstance(exc, KeyError) and exc.args else exc)) from None


def run(args: argparse.Namespace) -> int:
    expected = _expected(args)
    bus = Bus(args.port, args.baud)
    try:
        return {"scan": scan, "set-id": set_id, "set-baud": set_baud, "status": status,
                "calibrate": calibrate}[args.action](bus, args, expected)
    finally:
        bus.close()


def scan(bus: Bus, args: argparse.Namespace, expected) -> int:
    found = bus.scan()
    print(f"{len(found)} servo(s) at {args.baud} baud")
    for f in found:
        print(f"  ID {f.id:3d}  {_model_name(f.model_number):<12s} (model {f.model_number}, firmware {f.firmware})")
    if expected is None:
        return 0
    from ..servo_data import servo as spec_of

    problems = []
    by_id = {f.id: f for f in found}
    for e in expected:
        f = by_id.get(e.id)
        want = spec_of(e.model).model_number
        if f is None:
            problems.append(f"{e.joint}: ID {e.id} ({e.model}) did not answer")
        elif f.model_number != want:
            problems.append(f"{e.joint}: ID {e.id} is a {_model_name(f.model_number)}, the model expects {e.model}")
    known = {e.id for e in expected}
    problems += [f"ID {f.id} ({_model_name(f.model_number)}) is not in the robot's servo list" for f in found
                 if f.id not in known]
    for p in problems:
        print(f"MISMATCH {p}")
    print("matches the robot's servo list" if not problems else f"{len(problems)} mismatch(es)")
    return 1 if problems else 0


def _torque_off(bus: Bus, dxl_id: int) -> None:
    bus.write(dxl_id, 64, 1, 0)


def set_id(bus: Bus, args: argparse.Namespace, expected) -> int:
    old, new = args.old, args.new
    if not 0 <= new <= 252:
        raise UserError(f"new ID {new} is outside 0..252")
    if old == new:
        raise UserError(f"the servo already has ID {old}")
    if bus.ping(old) is None:
        raise UserError(f"no servo answers at ID {old}")
    if (other := bus.ping(new)) is not None:
        raise UserError(f"ID {new} is already used by a {_model_name(other)}")
    _torque_off(bus, old)
    bus.write(old, 7, 1, new)
    if bus.ping(new) is None:
        raise UserError(f"ID {old} took the write but does not answer at ID {new}")
    print(f"ID {old} -> {new}")
    return 0


def set_baud(bus: Bus, args: argparse.Namespace, expected) -> int:
    if args.rate not in BAUD_CODES:
        raise UserError(f"baud {args.rate} is not a Dynamixel rate ({', '.join(map(str, BAUD_CODES))})")
    if bus.ping(args.id) is None:
        raise UserError(f"no servo answers at ID {args.id}")
    _torque_off(bus, args.id)
    bus.write(args.id, 8, 1, BAUD_CODES[args.rate])
    print(f"ID {args.id} now listens at {args.rate} baud (use --baud {args.rate} from now on)")
    return 0


def _status_line(bus: Bus, dxl_id: int) -> str:
    from ..dxl import control_table as ct

    model = bus.read(dxl_id, 0, 2)
    try:
        table = ct.table(model)
        has_current = table.has_current
    except KeyError:
        has_current = True
    pos = bus.read(dxl_id, 132, 4, signed=True)
    vel = bus.read(dxl_id, 128, 4, signed=True)
    cur = bus.read(dxl_id, 126, 2, signed=True)
    effort = f"current {cur * ct.CURRENT_UNIT:+.3f} A" if has_current else f"load {cur * ct.LOAD_UNIT * 100:+.1f} %"
    hw = bus.read(dxl_id, 70, 1)
    hw_text = ",".join(n for n, b in (("voltage", 1), ("overheat", 4), ("encoder", 8), ("shock", 16), ("overload", 32))
                       if hw & b) or "none"
    return (f"ID {dxl_id:3d} {_model_name(model):<11s} fw {bus.read(dxl_id, 6, 1):3d} "
            f"torque {'on ' if bus.read(dxl_id, 64, 1) else 'off'} mode {bus.read(dxl_id, 11, 1):2d} "
            f"angle {(pos - ct.POSITION_CENTRE) * ct.POSITION_UNIT:+.4f} rad "
            f"speed {vel * ct.VELOCITY_UNIT:+.3f} rad/s {effort} "
            f"{bus.read(dxl_id, 144, 2) * ct.VOLTAGE_UNIT:.1f} V {bus.read(dxl_id, 146, 1)} C hw-error {hw_text}")


def status(bus: Bus, args: argparse.Namespace, expected) -> int:
    ids = args.ids or ([e.id for e in expected] if expected else [f.id for f in bus.scan()])
    if not ids:
        raise UserError("no servos found (check --port, --baud and power)")
    missing = 0
    for dxl_id in ids:
        if bus.ping(dxl_id) is None:
            print(f"ID {dxl_id:3d} does not answer")
            missing += 1
            continue
        print(_status_line(bus, dxl_id))
    return 1 if missing else 0


def calibrate(bus: Bus, args: argparse.Namespace, expected) -> int:
    if expected is None:
        raise UserError("calibrate needs --model (the YAML the offsets are written into)")
    from ..dxl import control_table as ct
    from ..dxl.config import update_offsets

    silent = [f"{e.joint} (ID {e.id})" for e in expected if bus.ping(e.id) is None]
    if silent:
        raise UserError(f"not answering: {', '.join(silent)}; nothing written")
    offsets: dict[str, float] = {}
    for e in expected:
        ticks = bus.read(e.id, 132, 4, signed=True)
        angle = (ticks - ct.POSITION_CENTRE) * ct.POSITION_UNIT
        # in the zero pose q = 0, so the servo angle is the offset (servo = direction * q + offset)
        offsets[e.joint] = math.remainder(angle, 2 * math.pi)
        print(f"{e.joint:<20s} ID {e.id:3d} offset {offsets[e.joint]:+.4f} rad")
    if args.dry_run:
        print("dry run: YAML left as it was")
        return 0
    try:
        path = update_offsets(args.model, offsets)
    except ValueError as exc:
        raise UserError(str(exc)) from None
    print(f"offsets written to {path}")
    return 0
