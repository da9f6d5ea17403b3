"""The mock bus's array path (bus._ArrayAdvance with MujocoServos' ArrayMotion face: all
servos' registers converted as arrays, one step_arrays call) against the per-servo path
(a MotionCommand per servo, MujocoServos.step, sync_present per servo): two identical
MuJoCo worlds, the same packet stream, every reply, every servo's memory and motion state
and the joint state compared after each packet."""

from __future__ import annotations

import random
import struct

import numpy as np

from stride.dxl import protocol as P
from stride.dxl.bus import Bus
from stride.dxl.control_table import table
from stride.dxl.servo import EmulatedServo
from stride.sim.servos import MujocoServos
from stride.sim.world import SimWorld

from test_dxl_fast_paths import _firmware_map  # noqa: E402


class PerServoBus(Bus):
    def _array_path(self):
        return None


def _bus(robot, cls):
    world = SimWorld(robot)
    world.reset(np.array([j.q_rest for j in robot.joints]))
    backend = MujocoServos(world, robot)
    q0 = world.joint_positions()
    servos = [EmulatedServo(j.servo.id, table(j.servo.model), position=backend.servo_angle(j.index, q0[j.index]))
              for j in robot.joints]
    now = [0.0]
    return cls(servos, backend=backend, clock=lambda: now[0]), world, now


def _stream(rng: random.Random, ids: list[int], n: int) -> list[tuple[str, object]]:
    out: list[tuple[str, object]] = []
    for i in ids:
        out.append(("pkt", P.instruction(i, P.Inst.WRITE, P.write_params(168, _firmware_map()))))
    out.append(("pkt", P.instruction(P.BROADCAST_ID, P.Inst.SYNC_WRITE, P.sync_write_params(64, 1, {i: b"\x01" for i in ids}))))
    for k in range(n):
        r = rng.random()
        if r < 0.6:   # a firmware tick: goals + tag through Indirect Data, then the fast read
            goals = {i: struct.pack("<iB", 2048 + rng.randrange(-150, 150), k & 0xFF) for i in ids}
            out.append(("dt", 0.005))
            out.append(("pkt", P.instruction(P.BROADCAST_ID, P.Inst.SYNC_WRITE, P.sync_write_params(224, 5, goals))))
            out.append(("pkt", P.instruction(P.BROADCAST_ID, P.Inst.FAST_SYNC_READ, P.sync_read_params(228, 11, ids))))
        elif r < 0.68:  # torque of some servos off or on
            sel = rng.sample(ids, rng.randrange(1, 6))
            on = rng.choice((b"\x00", b"\x01"))
            out.append(("pkt", P.instruction(P.BROADCAST_ID, P.Inst.SYNC_WRITE, P.sync_write_params(64, 1, {i: on for i in sel}))))
        elif r < 0.74:  # Homing Offset (EEPROM: refused while torque is on) and Moving Threshold
            i = rng.choice(ids)
            addr, data = rng.choice(((20, struct.pack("<i", rng.randrange(-900, 900))), (24, struct.pack("<I", rng.randrange(0, 40)))))
            out.append(("pkt", P.instruction(i, P.Inst.WRITE, P.write_params(addr, data))))
        elif r < 0.84:  # plain reads of the Present registers
            i = rng.choice(ids)
            out.append(("pkt", P.instruction(i, P.Inst.READ, P.read_params(rng.choice((120, 122, 124, 126, 128, 132)), rng.choice((1, 2, 4, 16))))))
        elif r < 0.88:
            out.append(("pose", (rng.choice(ids), rng.uniform(-0.5, 0.5))))
        elif r < 0.92:
            out.append(("pkt", P.instruction(rng.choice(ids), P.Inst.REBOOT)))
        else:
            out.append(("dt", rng.choice((0.0, 0.001, 0.005, 0.013))))
    return out


def test_array_path_equals_per_servo_path(ref_robot):
    fast, wf, nf = _bus(ref_robot, Bus)
    slow, ws, ns = _bus(ref_robot, PerServoBus)
    ids = [j.servo.id for j in ref_robot.joints]
    rng = random.Random(21)
    for k, (kind, what) in enumerate(_stream(rng, ids, 500)):
        if kind == "dt":
            nf[0] += what
            ns[0] += what
            continue
        if kind == "pose":
            assert fast.control(f"pose {what[0]} {what[1]!r}") == slow.control(f"pose {what[0]} {what[1]!r}")
        else:
            a, b = fast.receive(what), slow.receive(what)
            assert [(x.delay, x.data) for x in a] == [(x.delay, x.data) for x in b], f"step {k}: {what.hex()}"
        for sid, s in fast.servos.items():
            t = slow.servos[sid]
            assert s.mem == t.mem, f"step {k}: servo {sid} memory differs at {[i for i in range(len(s.mem)) if s.mem[i] != t.mem[i]]}"
            assert s.state == t.state, f"step {k}: servo {sid}"
        assert np.array_equal(wf.data.qpos, ws.data.qpos) and np.array_equal(wf.data.qvel, ws.data.qvel), f"step {k}"
    assert fast._array is not None and slow._array is None   # the two paths were the ones compared
    assert wf.time > 1.0
