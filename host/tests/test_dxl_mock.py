"""The servo emulator in process, on a virtual clock: operating modes, profile velocity
and acceleration, torque off, the motion-backend hook (what the simulation plugs MuJoCo
into), fault injection, and the mock's control lines and command-line errors."""

from __future__ import annotations

import math

import pytest

from stride.cli import main
from stride.dxl import protocol as P
from stride.dxl.bus import Bus, CycleClock
from stride.dxl.control_table import POSITION_UNIT, VELOCITY_UNIT, table
from stride.dxl.faults import Faults
from stride.dxl.motion import MotionBackend, MotionState
from stride.dxl.servo import EmulatedServo


class Clock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def make(models=("xm430-w350",), backend=None, faults=None):
    clock = Clock()
    servos = [EmulatedServo(i + 1, table(m)) for i, m in enumerate(models)]
    return Bus(servos, backend=backend, clock=clock, faults=faults), clock


def request(bus, dxl_id, inst, params=b""):
    replies = bus.receive(P.instruction(dxl_id, inst, params))
    d = P.Decoder()
    for r in replies:
        d.feed(r.data)
    return list(d.packets())


def write(bus, dxl_id, addr, value, size):
    (r,) = request(bus, dxl_id, P.Inst.WRITE, P.write_params(addr, P.le(value, size)))
    assert r.error == 0, f"write {addr} refused: {r.error}"


def read(bus, dxl_id, addr, size, signed=True):
    (r,) = request(bus, dxl_id, P.Inst.READ, P.read_params(addr, size))
    return P.from_le(r.params, signed=signed)


def settle(bus, clock, seconds, step=0.01):
    for _ in range(int(round(seconds / step))):
        clock.t += step
        bus.advance()


def test_position_mode_reaches_goal_within_velocity_limits():
    bus, clock = make()
    write(bus, 1, 112, 40, 4)                                  # Profile Velocity 40 * 0.229 rpm
    write(bus, 1, 64, 1, 1)
    write(bus, 1, 116, 2048 + 1024, 4)                         # +pi/2
    settle(bus, clock, 0.5)
    v = read(bus, 1, 128, 4)
    assert 38 <= v <= 40                                       # cruising at the profile velocity
    settle(bus, clock, 3.0)
    assert abs(read(bus, 1, 132, 4) - 3072) <= 2
    assert read(bus, 1, 122, 1) == 0                           # Moving cleared at rest


def test_velocity_mode_and_profile_acceleration():
    bus, clock = make()
    write(bus, 1, 11, 1, 1)                                    # velocity mode
    write(bus, 1, 108, 10, 4)                                  # Profile Acceleration 10 * 214.577 rev/min^2
    write(bus, 1, 64, 1, 1)
    write(bus, 1, 104, 100, 4)                                 # Goal Velocity
    settle(bus, clock, 0.1)
    a = 10 * 214.577 * 2 * math.pi / 3600
    assert abs(read(bus, 1, 128, 4) * VELOCITY_UNIT - a * 0.1) < 0.05   # still ramping
    settle(bus, clock, 2.0)
    assert read(bus, 1, 128, 4) == 100
    p0 = read(bus, 1, 132, 4)
    settle(bus, clock, 1.0)
    moved = (read(bus, 1, 132, 4) - p0) * POSITION_UNIT
    assert abs(moved - 100 * VELOCITY_UNIT) < 0.02


def test_torque_off_holds_no_motion():
    bus, clock = make()
    write(bus, 1, 116, 3000, 4)                                # goal accepted, torque off
    settle(bus, clock, 1.0)
    assert abs(read(bus, 1, 132, 4) - 2048) <= 1


def test_current_sensing_per_model():
    bus, clock = make(("xm430-w350", "xl430-w250"))
    for i in (1, 2):
        write(bus, i, 64, 1, 1)
        write(bus, i, 116, 2048 + 500, 4)
    clock.t += 0.02
    bus.advance()
    assert read(bus, 1, 126, 2) != 0                           # Present Current while accelerating
    assert bus.servos[2].table.has("Present Load") and not bus.servos[2].table.has("Present Current")


class RecordingBackend(MotionBackend):
    """The hook: a backend that moves servos its own way (here: teleports to the goal)."""

    def __init__(self) -> None:
        self.seen: list[tuple[int, float, bool]] = []
        self.state: dict[int, MotionState] = {}

    def attach(self, servo_id, spec, initial):
        self.state[servo_id] = MotionState(initial.position)

    def detach(self, servo_id):
        self.state.pop(servo_id)

    def step(self, commands, dt):
        for sid, cmd in commands.items():
            self.seen.append((sid, cmd.goal_position, cmd.torque_on))
            if cmd.torque_on:
                self.state[sid] = MotionState(cmd.goal_position, 0.0, 0.1)
        return self.state


def test_motion_backend_hook():
    backend = RecordingBackend()
    bus, clock = make(("xm430-w350", "xm540-w270"), backend=backend)
    write(bus, 2, 64, 1, 1)
    write(bus, 2, 116, 2048 + 100, 4)
    clock.t += 0.01
    assert read(bus, 2, 132, 4) == 2048 + 100
    assert read(bus, 2, 126, 2) == round(0.1 / 2.69e-3)
    assert any(sid == 2 and abs(goal - 100 * POSITION_UNIT) < 1e-9 and on for sid, goal, on in backend.seen)


def test_fault_injection_is_seeded():
    def run(seed):
        bus, _ = make(faults=Faults(drop=0.3, seed=seed))
        return [bool(request(bus, 1, P.Inst.PING)) for _ in range(200)]
    a, b = run(1), run(1)
    assert a == b and 0.6 < sum(a) / 200 < 0.8
    bus, _ = make(faults=Faults(corrupt=1.0, seed=2))
    assert request(bus, 1, P.Inst.PING) == []                  # every reply corrupted: nothing decodes


def test_control_lines():
    bus, _ = make(("xm430-w350", "xm430-w350"))
    assert bus.control("fault drop 0.5") == "OK fault drop 0.5"
    assert bus.control("fault drop 2").startswith("ERR fault drop share 2.0 must be within 0..1")
    assert bus.faults.drop == 0.5
    assert bus.control("fault hwerror 2 melting").startswith("ERR unknown hardware error 'melting'")
    assert bus.control("fault silent 9").startswith("ERR no servo with ID 9")
    assert bus.control("fault hwerror 2 voltage").startswith("OK")
    assert bus.servos[2].get("Hardware Error Status") == 0x01
    assert bus.servos[2].get("Torque Enable") == 0
    assert bus.control("nonsense").startswith("ERR unknown control line")
    assert bus.control("ids") == "OK 1 2"


def test_instruction_and_crc_errors():
    bus, _ = make()
    (r,) = request(bus, 1, 0x7E)
    assert r.error == P.Err.INSTRUCTION
    bad = bytearray(P.instruction(1, P.Inst.PING))
    bad[-1] ^= 0x01
    d = P.Decoder()
    for reply in bus.receive(bytes(bad)):
        d.feed(reply.data)
    (r,) = list(d.packets())
    assert r.error == P.Err.CRC
    assert request(bus, P.BROADCAST_ID, P.Inst.READ, P.read_params(132, 4)) == []   # no reply to broadcast READ
    (r,) = request(bus, 1, P.Inst.ACTION)
    assert r.error == P.Err.INSTRUCTION                        # ACTION without REG_WRITE


def test_backend_option():
    from stride.cli import build_parser
    from stride.commands.mock_servos import build_bus
    from stride.dxl.motion import FirstOrderServo

    args = build_parser().parse_args(["mock-servos", "--ids", "1-2", "--backend", "stride.dxl.motion:FirstOrderServo"])
    assert isinstance(build_bus(args).backend, FirstOrderServo)


def test_cli_errors(capsys, tmp_path):
    assert main(["mock-servos"]) == 2
    assert "give either --model PATH or --ids RANGE" in capsys.readouterr().err
    assert main(["mock-servos", "--ids", "1-3", "--drop", "1.5"]) == 2
    assert "fault drop share 1.5 must be within 0..1" in capsys.readouterr().err
    assert main(["mock-servos", "--ids", "1-3", "--hw-error", "4:overload"]) == 2
    assert "no servo with ID 4" in capsys.readouterr().err
    (tmp_path / "robot.yaml").write_text("servos:\n  a: {id: 1, model: xm430-w350}\n  b: {id: 1, model: xm430-w350}\n")
    assert main(["mock-servos", "--model", str(tmp_path)]) == 2
    assert "servos.b: id 1 already used by a" in capsys.readouterr().err
    assert main(["mock-servos", "--model", str(tmp_path / "nowhere")]) == 2
    assert "not found" in capsys.readouterr().err
    assert main(["mock-servos", "--ids", "1", "--backend", "stride.dxl.faults:Faults"]) == 2
    assert "did not give a stride.dxl.motion.MotionBackend" in capsys.readouterr().err
    assert main(["mock-servos", "--ids", "1", "--backend", "nowhere:Thing"]) == 2
    assert "No module named 'nowhere'" in capsys.readouterr().err


def test_indirect_data_inherits_the_target_field():
    bus, clock = make()
    # Indirect Address 1..4 -> Goal Position (116..119), 5 -> LED (65), 6 -> Present Position (132)
    targets = [116, 117, 118, 119, 65, 132]
    for k, t in enumerate(targets):
        write(bus, 1, 168 + 2 * k, t, 2)
    write(bus, 1, 224, 2048 + 300, 4)                       # four indirect bytes = one Goal Position
    assert read(bus, 1, 116, 4) == 2048 + 300
    (r,) = request(bus, 1, P.Inst.WRITE, P.write_params(224, P.le(5, 2)))
    assert r.error == P.Err.DATA_LENGTH                      # half a Goal Position
    write(bus, 1, 48, 3000, 4)                               # Max Position Limit
    (r,) = request(bus, 1, P.Inst.WRITE, P.write_params(224, P.le(3500, 4)))
    assert r.error == P.Err.DATA_LIMIT                       # the limit applies through the indirect byte
    (r,) = request(bus, 1, P.Inst.WRITE, P.write_params(228, bytes((2,))))
    assert r.error == P.Err.DATA_RANGE                       # LED is 0..1
    (r,) = request(bus, 1, P.Inst.WRITE, P.write_params(229, bytes((0,))))
    assert r.error == P.Err.ACCESS                           # Present Position is read-only
    write(bus, 1, 228, 1, 1)
    assert read(bus, 1, 65, 1) == 1
    assert read(bus, 1, 229, 1) == read(bus, 1, 132, 1)
    (r,) = request(bus, 1, P.Inst.WRITE, P.write_params(168, P.le(20, 2)))
    assert r.error == P.Err.DATA_RANGE                       # EEPROM cannot be mapped


def test_cycle_clock_moves_a_period_per_goal_write():
    """--cycle-clock: the bus's time moves one period at each cycle's goal write (SYNC_WRITE at
    Goal Position, or at Indirect Data 1 where the driver's sequence check maps it), at nothing
    else; the servos then move as under a clock stepped by hand the same way."""
    period = 0.005
    clock = CycleClock(period)
    servos = [EmulatedServo(i, table("xm430-w350")) for i in (1, 2)]
    bus = Bus(servos, clock=clock)
    ref, hand = make(("xm430-w350", "xm430-w350"))
    for b in (bus, ref):
        request(b, P.BROADCAST_ID, P.Inst.SYNC_WRITE, P.sync_write_params(64, 1, {1: b"\x01", 2: b"\x01"}))
    assert clock.t == 0.0 and clock.cycles == 0                # torque on: not a goal write
    goals = {1: P.le(2048 + 600, 4), 2: P.le(2048 - 400, 4)}
    for k in range(40):
        for b in (bus, ref):
            if b is ref:
                hand.t += period
            request(b, P.BROADCAST_ID, P.Inst.SYNC_WRITE, P.sync_write_params(116, 4, goals))
            request(b, P.BROADCAST_ID, P.Inst.FAST_SYNC_READ, P.sync_read_params(132, 4, [1, 2]))
    assert clock.cycles == 40 and clock.t == pytest.approx(40 * period)
    for i in (1, 2):
        assert read(bus, i, 132, 4) == read(ref, i, 132, 4)
        assert read(bus, i, 128, 4) == read(ref, i, 128, 4)
    assert read(bus, 1, 132, 4) > 2048 + 100                 # it moved towards its goal
    # through the sequence check's window: Indirect Data 1 is the goal
    for i in (1, 2):
        for k, t in enumerate((116, 117, 118, 119)):
            write(bus, i, 168 + 2 * k, t, 2)
    request(bus, P.BROADCAST_ID, P.Inst.SYNC_WRITE, P.sync_write_params(224, 4, goals))
    assert clock.cycles == 41
    with pytest.raises(ValueError, match="period 0 s must be positive"):
        CycleClock(0)


def test_cycle_clock_option_errors(capsys):
    assert main(["mock-servos", "--ids", "1", "--cycle-clock", "0"]) == 2
    assert "--cycle-clock 0.0 must be a positive number of seconds" in capsys.readouterr().err
    assert main(["mock-servos", "--ids", "1", "--cycle-clock", "nan"]) == 2
    assert "--cycle-clock nan must be a positive number of seconds" in capsys.readouterr().err
