"""Writes the fuzz targets' seed corpora (firmware/fuzz/corpus/<target>/) from real traffic:
host link frames and command sessions encoded with the host's own codec (the DBC), status
packets and fast sync read replies from the mock bus's protocol module, model blobs from the
model compiler (the reference robot and two variants), parameter sets from the firmware's
parameter table. Deterministic: the same files every run (a test checks the committed
corpora are current). Run with the project's venv:  .venv/bin/python firmware/fuzz/make_seeds.py"""

from __future__ import annotations

import hashlib
import math
import shutil
import struct
import sys
import tempfile
from pathlib import Path

from stride.dxl import protocol as P
from stride.link import catalogue as cat
from stride.link.framing import encode_frame
from stride.model import load_robot
from stride.model.compiler import pack

FUZZ = Path(__file__).resolve().parent
REPO = FUZZ.parents[1]
REF = REPO / "models" / "ref_biped"
NODE = 1
TICK_OP = 0xBF            # fuzz_link_app: 64 ticks
POSITION_CENTRE, RAD_PER_TICK = 2048, 2 * math.pi / 4096


def frame(name: str, **signals) -> tuple[int, bytes]:
    return cat.encode(name, NODE, **signals)


def can_record(can_id: int, data: bytes) -> bytes:
    """fuzz_link_app's CAN frame record: op, ID LE, DLC, 8 data bytes."""
    return bytes([0x00, can_id & 0xFF, can_id >> 8, len(data)]) + data.ljust(8, b"\x00")


def serial_records(wire: bytes) -> bytes:
    """fuzz_link_app's serial records: up to 64 bytes each."""
    out = bytearray()
    for i in range(0, len(wire), 64):
        chunk = wire[i:i + 64]
        out += bytes([0x40 | (len(chunk) - 1)]) + chunk
    return bytes(out)


def session(robot, serial: bool) -> list[tuple[int, bytes] | int]:
    """A host session: heartbeat, torque on, stand, walk by footprints, walk-to, a path, a
    velocity, parameters, loads and forces, stop, estop, clear. Integers are tick records."""
    L, w = robot.gait["step_length"], robot.gait["step_width"] / 2
    hb = lambda s: frame("HostHeartbeat", seq=s, protocol=cat.PROTOCOL_VERSION)  # noqa: E731
    out: list = [hb(1), frame("Torque", seq=2, enable=1), frame("Posture", seq=3, posture=1)]
    out += [TICK_OP, hb(4), TICK_OP, hb(5), TICK_OP, hb(6), TICK_OP]
    for i in range(1, 5):
        left = i % 2 == 1
        out.append(frame("Footprint", seq=10 + i, foot=0 if left else 1, frame=0, x=i * L, y=w if left else -w, heading=0))
    out.append(frame("FootprintTiming", seq=15, duration=0.9, clearance=0.03, double_support=0.2))
    out.append(frame("Footprint", seq=15, foot=2, frame=1, x=L, y=0, heading=0.1))
    for k in range(8):
        out += [hb(20 + k), TICK_OP]
    out.append(frame("WalkTo", seq=30, frame=1, x=3 * L, y=0.02, yaw=0.3))
    out += [hb(31), TICK_OP, hb(32), TICK_OP]
    pts = [(0.1 * i, 0.03 * math.sin(i)) for i in range(5)]
    out.append(frame("PathBegin", seq=40, count=len(pts), frame=1, has_yaw=1, yaw=0.2))
    out += [frame("PathPoint", seq=40, index=i, x=x, y=y) for i, (x, y) in enumerate(pts)]
    out.append(frame("PathCommit", seq=40, count=len(pts)))
    out += [hb(41), TICK_OP]
    out.append(frame("WalkVelocity", seq=50, vx=0.05, vy=0.0, wz=0.1))
    out += [hb(51), TICK_OP]
    out.append(frame("ParamSet", seq=60, id=10, value=0.9 * L))
    out.append(frame("ParamGet", seq=61, id=10))
    out.append(frame("LoadOffset", seq=62, slot=0, x=-0.05, y=0, z=0.08))
    out.append(frame("Load", seq=62, slot=0, attach=1, link=robot.torso_body, mass=0.3))
    out.append(frame("ForcePoint", seq=63, slot=1, link=robot.torso_body, px=0, py=0, pz=0.05))
    out.append(frame("Force", seq=63, slot=1, set=1, fx=0, fy=1.0, fz=0))
    out += [hb(64), TICK_OP, frame("Stop", seq=70), hb(71), TICK_OP]
    out += [frame("Estop", seq=80), TICK_OP, frame("ClearErrors", seq=81, mask=0xFFFF), TICK_OP]
    return out


def link_app_seed(robot, serial: bool) -> bytes:
    out = bytearray()
    for item in session(robot, serial):
        if isinstance(item, int):
            out.append(item)
        elif serial:
            out += serial_records(encode_frame(*item))
        else:
            out += can_record(*item)
    return bytes(out)


def link_frame_seeds(robot) -> list[bytes]:
    frames = [f for f in session(robot, True) if not isinstance(f, int)]
    wire = b"".join(encode_frame(*f) for f in frames)
    noisy = bytearray()
    for i, f in enumerate(frames[:12]):
        noisy += encode_frame(*f) + bytes([0x55, 0x00, 0xFF, i])[: i % 4]
    return [wire, bytes(noisy), encode_frame(0x7FF, bytes(8)), encode_frame(0x000, b"")]


def gait_seeds(robot) -> list[bytes]:
    L, w = robot.gait["step_length"], robot.gait["step_width"] / 2
    f = lambda *v: struct.pack("<%df" % len(v), *v)  # noqa: E731
    steps = bytearray()
    for i in range(1, 5):
        left = i % 2 == 1
        steps += bytes([0, i, 0 if left else 1]) + f(i * L, w if left else -w, 0.0, 0.0, 0.0)
    steps += bytes([0x9F]) * 6
    walk = bytes([1]) + f(3 * L, 0.0, 0.5) + bytes([0x9F]) * 8 + bytes([4, 0x9F])
    path = bytes([2, 5]) + b"".join(f(0.1 * i, 0.02 * i * i) for i in range(5)) + bytes([0x9F]) * 8
    vel = bytes([3]) + f(0.05, 0.01, 0.1) + bytes([0x9F]) * 6 + bytes([4, 0x9F, 0x9F])
    params = bytes([7, 9]) + f(0.8 * L) + bytes([0]) + bytes([1, 0]) + f(L, w, 0.0, 0.0, 0.0) + bytes([0x9F, 5, 0x9F, 6, 0x9F])
    bad = bytes([0, 1, 0]) + f(float("nan"), w, 0, 0, 0) + bytes([1]) + f(float("inf"), 0, 0) + bytes([0x9F])
    return [bytes(steps), walk, path, vel, params, bad]


def param_seeds(robot) -> list[bytes]:
    import ctypes

    from stride.native import lib
    out = bytearray()
    # every parameter of the table (IDs 1..60 probed through the firmware's own lookup)
    lib().stride_param_index_of.restype = ctypes.c_int
    ids = [i for i in range(0, 64) if lib().stride_param_index_of(ctypes.c_uint16(i)) >= 0]
    for k, pid in enumerate(ids):
        for v in (0.0, 0.05, 1.0, -1.0, 1e9, float("nan")):
            out += bytes([(k % 4) << 1]) + struct.pack("<Hf", pid, v)
    out += bytes([1]) + struct.pack("<Hf", 10, 0.0) + bytes([0x40]) + struct.pack("<Hf", 999, 1.0)
    return [bytes(out), bytes([0x20]) + struct.pack("<Hf", 10, 0.9 * robot.gait["step_length"])]


def status_seeds(robot) -> list[bytes]:
    ids = [j.servo.id for j in robot.joints]
    parts = [(i, 0, bytes([1]) + struct.pack("<hii", 5, -3, 2048 + i)) for i in ids]
    fast = P.fast_status(parts)
    alert = P.fast_status([(i, 0x80 if k == 2 else 0, d) for k, (i, _, d) in enumerate(parts)])
    ping = b"".join(P.status(i, 0, struct.pack("<HB", 1020, 52)) for i in ids[:4])
    read = P.status(ids[0], 0, bytes(range(0xF0, 0x100)) + b"\xff\xff\xfd")   # needs stuffing
    err = P.status(ids[1], 0x84) + P.status(ids[2], 0x07)
    return [bytes([len(ids), 11, 255]) + fast, bytes([len(ids), 11, 7]) + alert,
            bytes([0, 0, 3]) + ping + b"\xff\x00\x12" + read + err, bytes([len(ids), 11, 0]) + fast[:-3] + fast]


def dxl_bus_seeds(robot) -> list[bytes]:
    """Cycles of fuzz_dxl_bus without a real boot: each cycle's drain read gets nothing (0),
    the fast sync read reply comes in chunks of up to 255 bytes with this cycle's tag."""
    ids = [j.servo.id for j in robot.joints]
    seeds = []
    for mode, cycles in ((0, 12), (2, 8), (6, 8)):
        out = bytearray([mode])
        for c in range(1, cycles + 1):
            data = [(i, 0, bytes([c & 0xFF]) + struct.pack("<hii", 0, 0, POSITION_CENTRE + 10 * c)) for i in ids]
            reply = P.fast_status(data)
            out.append(0)
            for k in range(0, len(reply), 255):
                chunk = reply[k:k + 255]
                out += bytes([len(chunk)]) + chunk
        seeds.append(bytes(out))
    return seeds


def model_blobs() -> list[bytes]:
    sys.path.insert(0, str(REPO / "host" / "tests"))
    from model_variants import make_variant
    blobs = [pack(load_robot(REF))]
    with tempfile.TemporaryDirectory() as tmp:
        for name, kw in (("no_waist", dict(waist=False, arms=False)), ("long_heavy", dict(leg_scale=1.3, mass_scale=1.4))):
            blobs.append(pack(load_robot(make_variant(Path(tmp) / name, name=name, **kw))))
    return blobs


def seeds() -> dict[str, list[bytes]]:
    robot = load_robot(REF)
    blobs = model_blobs()
    return {
        "fuzz_link_frame": link_frame_seeds(robot),
        "fuzz_link_app": [link_app_seed(robot, False), link_app_seed(robot, True)],
        "fuzz_gait": gait_seeds(robot),
        "fuzz_params": param_seeds(robot),
        "fuzz_dxl_status": status_seeds(robot),
        "fuzz_dxl_bus": dxl_bus_seeds(robot),
        "fuzz_model": [b"\x00" + b for b in blobs] + [b"\x01" + b[16:] for b in blobs] + [b"\x00" + blobs[0][:40]],
        "fuzz_model_file": blobs + [blobs[0][:-1], blobs[0] + b"\x00", bytes(16385)],
    }


def write(root: Path) -> None:
    for target, items in seeds().items():
        d = root / target
        shutil.rmtree(d, ignore_errors=True)
        d.mkdir(parents=True)
        for data in items:
            (d / hashlib.sha1(data).hexdigest()).write_bytes(data)


if __name__ == "__main__":
    write(Path(sys.argv[1]) if len(sys.argv) > 1 else FUZZ / "corpus")
