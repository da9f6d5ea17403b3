"""The firmware's generated codec against cantools, every message of the catalogue:
commands encoded by cantools are decoded by the C endpoint into the same SI values;
telemetry encoded by the C endpoint decodes in cantools to the values it was given. Plus
the framing (C and Python byte-identical), the parameter table (host view = compiled
table), constants shared by the header and the DBC, and the codec's reproducibility."""

from __future__ import annotations

import random
import re
import zlib

import numpy as np
import pytest

from link_native import CLink, c_frame_encode, c_param_table
from stride.link import catalogue as cat
from stride.link import codegen, params
from stride.link.framing import Deframer, cobs_encode, crc16_ccitt, encode_frame
from stride.native import REPO_ROOT

NODE = 5
COVERED: set[str] = set()


def raw_range(sig) -> tuple[int, int]:
    lo = sig.minimum if sig.minimum is not None else (-(1 << (sig.length - 1)) if sig.is_signed else 0) * sig.scale
    hi = sig.maximum if sig.maximum is not None else ((1 << (sig.length - 1)) - 1 if sig.is_signed else (1 << sig.length) - 1) * sig.scale
    return int(np.ceil((lo - sig.offset) / sig.scale - 1e-9)), int(np.floor((hi - sig.offset) / sig.scale + 1e-9))


def random_values(name: str, rng: random.Random, **fixed) -> dict:
    vals = {}
    for sig in cat.message(name).signals:
        if sig.name in fixed:
            vals[sig.name] = fixed[sig.name]
        elif sig.is_float:
            vals[sig.name] = float(np.float32(rng.uniform(-100, 100)))
        else:
            lo, hi = raw_range(sig)
            raw = rng.randint(lo, hi)
            vals[sig.name] = raw * sig.scale + sig.offset if sig.scale != 1 else raw
    return vals


def send(ep: CLink, name: str, **values) -> dict:
    """cantools-encode values into the C endpoint; returns what cantools decodes back."""
    can_id, data = cat.encode(name, NODE, **values)
    ep.rx(can_id, data)
    COVERED.add(name)
    return cat.decode(can_id, data).signals


def f32(x) -> float:
    return float(np.float32(x))


def expect_same(c_values, py_values):
    assert np.allclose(np.asarray(c_values, dtype=np.float64), [f32(v) for v in py_values], rtol=1e-6, atol=1e-7), \
        (c_values, py_values)


def acks(link: CLink) -> list[dict]:
    out = []
    for can_id, data in link.tx_all():
        assert can_id & 0xF == NODE
        d = cat.decode(can_id, data)
        assert d is not None, hex(can_id)
        out.append({"name": d.name, **d.signals})
    return out


SIMPLE = {
    "Torque": ("torque", ["enable"]),
    "ClearErrors": ("clear_errors", ["mask"]),
    "Posture": ("posture", ["posture"]),
    "WalkTo": ("walk_to", ["frame", "x", "y", "yaw"]),
    "WalkVelocity": ("walk_velocity", ["vx", "vy", "wz"]),
    "Estop": ("estop", []),
    "Stop": ("stop", []),
}


@pytest.mark.parametrize("name", sorted(SIMPLE))
def test_command_cantools_to_c(name):
    rng = random.Random(zlib.crc32(name.encode()))
    link = CLink(node=NODE)
    kind, fields = SIMPLE[name]
    for _ in range(200):
        v = send(link, name, **random_values(name, rng))
        got = link.pop()
        assert got is not None and link.pop() is None
        assert got[0] == kind and got[1] == v["seq"] and got[2] == cat.message_type(name)
        expect_same(got[3][:len(fields)], [v[f] for f in fields])
        assert acks(link) == []  # accepted: the controller acks


def test_footprint_with_and_without_timing():
    rng = random.Random(1)
    link = CLink(node=NODE)
    for i in range(300):
        timing = None
        if i % 2:
            timing = send(link, "FootprintTiming", **random_values("FootprintTiming", rng))
            a = acks(link)
            assert a[0]["result"] == 0 and a[0]["seq"] == timing["seq"]
        v = send(link, "Footprint", **random_values("Footprint", rng))
        kind, seq, mtype, out = link.pop()
        assert kind == "footprint" and seq == v["seq"]
        want = [v[k] for k in ("foot", "frame", "x", "y", "heading")]
        want += [timing[k] for k in ("duration", "clearance", "double_support")] if timing else [0, 0, 0]
        expect_same(out[:8], want)


def test_path_of_32_points_arrives_intact():
    rng = random.Random(2)
    link = CLink(node=NODE)
    for count in (2, 8, 17, 32):
        begin = send(link, "PathBegin", **random_values("PathBegin", rng, count=count))
        pts = [send(link, "PathPoint", **random_values("PathPoint", rng, index=i)) for i in reversed(range(count))][::-1]
        send(link, "PathCommit", seq=200, count=count)
        a = acks(link)
        assert [x["result"] for x in a] == [0] * (count + 1)
        kind, seq, _, out = link.pop()
        assert kind == "path" and seq == 200
        expect_same(out[:4], [count, begin["frame"], begin["has_yaw"], begin["yaw"]])
        expect_same(out[4:4 + count], [p["x"] for p in pts])
        expect_same(out[36:36 + count], [p["y"] for p in pts])


def test_load_and_force_staging():
    rng = random.Random(3)
    link = CLink(node=NODE)
    for _ in range(100):
        off = send(link, "LoadOffset", **random_values("LoadOffset", rng))
        load = send(link, "Load", **random_values("Load", rng, slot=off["slot"], link=rng.randint(0, 21)))
        assert [a["result"] for a in acks(link)] == [0]
        kind, seq, _, out = link.pop()
        assert kind == "load" and seq == load["seq"]
        expect_same(out[:7], [load["slot"], load["attach"], load["link"], load["mass"], off["x"], off["y"], off["z"]])
        pt = send(link, "ForcePoint", **random_values("ForcePoint", rng, link=rng.randint(0, 21)))
        force = send(link, "Force", **random_values("Force", rng, slot=pt["slot"]))
        assert [a["result"] for a in acks(link)] == [0]
        kind, seq, _, out = link.pop()
        assert kind == "force" and seq == force["seq"]
        expect_same(out[:9], [pt["slot"], force["set"], pt["link"], force["fx"], force["fy"], force["fz"],
                              pt["px"], pt["py"], pt["pz"]])


def test_parameters_round_trip_every_entry():
    link = CLink(node=NODE)
    for i, p in enumerate(params.table()):
        send(link, "ParamGet", seq=i, id=p.id)
        got = acks(link)
        assert [g["name"] for g in got] == ["ParamValue", "Ack"]
        assert f32(got[0]["value"]) == f32(p.default) and got[0]["id"] == p.id and got[0]["seq"] == i
        assert got[1]["result"] == 0 and got[1]["cmd"] == cat.message_type("ParamGet")
        mid = f32((p.min + p.max) / 2)
        send(link, "ParamSet", seq=i, id=p.id, value=mid)
        got = acks(link)
        assert got[0]["name"] == "ParamValue" and f32(got[0]["value"]) == mid
        send(link, "ParamSet", seq=i, id=p.id, value=p.max + max(1.0, abs(p.max)))
        got = acks(link)
        assert got == [dict(name="Ack", cmd=cat.message_type("ParamSet"), seq=i, result=3, detail=p.id, queue_free=8)]


def test_host_heartbeat_feeds_watchdog():
    link = CLink(node=NODE)
    assert link.host_lost(0)
    can_id, data = cat.encode("HostHeartbeat", NODE, seq=1, protocol=1)
    link.rx(can_id, data, now_ms=10_000)
    COVERED.add("HostHeartbeat")
    assert not link.host_lost(10_500) and link.host_lost(10_501)
    assert acks(link) == []


TELEMETRY = {
    "Heartbeat": ["state", "torque_on", "errors", "queue_depth", "step_count", "worst_ratio"],
    "ParamValue": ["seq", "id", "value"],
    "FootprintDone": ["seq", "foot", "outcome", "x", "y", "heading"],
    "Balance": ["leg", "support", "bx", "by", "bz"],
    "Reaction": ["leg", "fx", "fy", "fz"],
    "JointTorque": ["joint", "dynamic_torque", "static_torque", "ratio"],
    "JointStrength": ["joint", "positive", "negative"],
    "StrengthViolation": ["joint", "step", "excess", "count"],
    "ServoStatus": ["joint", "servo_id", "hw_error", "temperature", "voltage", "position", "fault"],
    "BusStats": ["packets", "ok", "timeouts", "crc_errors"],
    "TickStats": ["compute", "compute_max", "overruns"],
    "BalanceCorr": ["pelvis_x", "pelvis_y", "torso_roll", "torso_pitch"],
    "Comfort": ["step", "violations", "step_length", "foot_angle", "lateral_width", "pelvis_height"],
}


@pytest.mark.parametrize("name", sorted(TELEMETRY))
def test_telemetry_c_to_cantools(name):
    rng = random.Random(zlib.crc32(name.encode()))
    link = CLink(node=NODE)
    args = TELEMETRY[name]
    for _ in range(200):
        v = random_values(name, rng)
        assert link.send(cat.message_type(name), [v[a] for a in args]) == 0
        (can_id, data), = link.tx_all()
        assert can_id == cat.frame_id(name, NODE)
        d = cat.decode(can_id, data)
        assert d.name == name
        for a in args:
            sig = cat.message(name).get_signal_by_name(a)
            assert abs(d[a] - v[a]) <= (1e-6 * abs(v[a]) if sig.is_float else sig.scale * 1e-3), (a, d[a], v[a])
        if name == "Heartbeat":
            assert d["protocol"] == cat.PROTOCOL_VERSION and d["host_ok"] == 0
    COVERED.add(name)


def test_tick_mark_c_to_cantools():
    import ctypes as C

    link = CLink(node=NODE)
    f = link.L.stride_bind_link_send_tick_mark
    f.argtypes = [C.c_void_p, C.c_uint32, C.c_uint32]
    for tick, cycles in ((0, 0), (1, 0), (123456789, 123456700), (2**32 - 1, 2**32 - 2)):
        assert f(link.ptr, tick, cycles) == 0
        (can_id, data), = link.tx_all()
        d = cat.decode(can_id, data)
        assert (d.name, d["tick"], d["cycles"]) == ("TickMark", tick, cycles)
    COVERED.add("TickMark")


def test_crash_report_c_to_cantools():
    """The fault handler's CrashReport (STM32F4 port), from the endpoint's ring and from the
    ring-free encoder the fault handler uses: the same frame."""
    import ctypes as C

    link = CLink(node=NODE)
    send = link.L.stride_link_send_crash_report
    send.argtypes = [C.c_void_p, C.c_uint8, C.c_uint8, C.c_uint32, C.c_uint32]
    for cause, after, fsr, pc in ((4, 0, 1 << 21, 0x08001234), (5, 1, 0, 0), (1, 1, 0xFFFFFF, 2**32 - 2)):
        assert send(link.ptr, cause, after, fsr, pc) == 0
        (can_id, data), = link.tx_all()
        d = cat.decode(can_id, data)
        assert (d.name, d["cause"], d["after_reset"], d["fsr"], d["pc"]) == ("CrashReport", cause, after, fsr, pc)
    assert cat.choices("CrashReport", "cause")[4] == "usage_fault"
    COVERED.add("CrashReport")


def test_ack_and_link_stats():
    link = CLink(node=NODE)
    link.ack(cat.message_type("WalkTo"), 77, 9, 3)
    (can_id, data), = link.tx_all()
    d = cat.decode(can_id, data)
    assert (d.name, d["cmd"], d["seq"], d["result"], d["detail"], d["queue_free"]) == ("Ack", 0x0A, 77, 9, 3, 8)
    assert cat.result_name(d["result"]) == "unreachable"
    # counters: one bad CRC, one malformed, one unknown ID, one bad length, then one good frame
    good = encode_frame(*cat.encode("Stop", NODE, seq=1))
    can_id, data = cat.encode("Stop", NODE, seq=2)
    rec = bytes([can_id & 0xFF, can_id >> 8, len(data)]) + data
    crc = crc16_ccitt(rec) ^ 0x0100
    bad = b"\x00" + cobs_encode(rec + bytes([crc & 0xFF, crc >> 8])) + b"\x00"
    link.rx_bytes(bad + b"\x00\x07\x00" + good)
    link.rx(0x070 | NODE, b"\x01")
    link.rx(cat.frame_id("Torque", NODE), b"\x01")
    link.tx_all()
    link.send(cat.message_type("LinkStats"), [])
    s1, s2 = (cat.decode(*f) for f in link.tx_all())
    assert s1.name == "LinkStats" and s2.name == "LinkStats2"
    assert (s1["frames_ok"], s1["bad_crc"], s1["malformed"], s1["unknown_id"]) == (1, 1, 1, 1)
    assert (s2["refused"], s2["bad_length"], s2["queue_full"], s2["tx_overruns"]) == (3, 1, 0, 0)  # the controller's "unreachable" counts too
    COVERED.update({"Ack", "LinkStats", "LinkStats2"})


def test_every_message_covered():
    """Runs after the tests above (file order): none of the catalogue's messages was skipped."""
    staged = {"FootprintTiming", "Footprint", "PathBegin", "PathPoint", "PathCommit", "LoadOffset", "Load",
              "ForcePoint", "Force", "ParamGet", "ParamSet"}
    assert {m.name for m in cat.database().messages} == COVERED | staged
    assert staged <= COVERED


def test_framing_c_equals_python():
    rng = random.Random(4)
    dec = Deframer()
    for _ in range(2000):
        can_id = rng.randint(0, 0x7FF)
        data = bytes(rng.choice([0, rng.randint(0, 255)]) for _ in range(rng.randint(0, 8)))
        wire = encode_frame(can_id, data)
        assert c_frame_encode(can_id, data) == wire
        assert dec.feed(wire) == [(can_id, data)]
    link = CLink(node=NODE)
    for i in range(50):
        link.send(cat.message_type("Balance"), [i % 3, 1, 0.1 * i, -0.2, 0.0])
    frames = dec.feed(link.tx_serial())
    assert len(frames) == 50 and all(cat.decode(*f).name == "Balance" for f in frames)


def test_parameter_table_host_equals_firmware():
    c_rows = c_param_table()
    py_rows = [(p.id, p.name, p.unit, f32(p.min), f32(p.max), f32(p.default)) for p in params.table()]
    assert [(r[0], r[1], r[2], f32(r[3]), f32(r[4]), f32(r[5])) for r in c_rows] == py_rows
    names = [p.name for p in params.table()]
    for required in ("pelvis_x", "pelvis_y", "pelvis_z", "pelvis_roll", "pelvis_pitch", "pelvis_yaw", "torso_roll",
                     "torso_pitch", "torso_yaw", "step_length", "foot_angle", "lateral_width", "alpha", "beta",
                     "strength_scale", "heartbeat_timeout"):
        assert required in names


def test_header_constants_match_catalogue():
    header = (REPO_ROOT / "firmware" / "drivers" / "stride_link.h").read_text()
    results = {m[1].lower(): int(m[2]) for m in re.finditer(r"STRIDE_RESULT_(\w+) = (\d+)", header)}
    assert results == {v: k for k, v in cat.choices("Ack", "result").items()}
    states = {m[1].lower(): int(m[2]) for m in re.finditer(r"STRIDE_STATE_(\w+) = (\d+)", header)}
    assert states == {v: k for k, v in cat.choices("Heartbeat", "state").items()}
    errors = {m[1].lower(): int(m[2]) for m in re.finditer(r"STRIDE_ERR_(\w+) = 1u << (\d+)", header)}
    assert errors == {v: k for k, v in cat.ERROR_BITS.items()}
    types = {m[1]: int(m[2], 16) for m in re.finditer(r"STRIDE_MSG_(\w+) = 0x([0-9A-F]+)", header) if m[1] != "FIRST_TELEMETRY"}
    want = {re.sub(r"(?<!^)(?=[A-Z])", "_", m.name).upper(): m.frame_id >> 4 for m in cat.database().messages}
    assert {k.replace("LINK_STATS2", "LINK_STATS_2"): v for k, v in types.items()} == \
        {k.replace("STATS2", "STATS_2"): v for k, v in want.items()}
    from link_native import lib
    assert lib().stride_bind_link_protocol_version() == cat.PROTOCOL_VERSION


def test_generated_codec_is_current_and_reproducible():
    fresh = codegen.generate()
    assert fresh == codegen.generate()
    for name, text in fresh.items():
        committed = (codegen.OUT_DIR / name).read_text()
        assert committed == text, f"{name} is stale: run `make link-codegen`"
        assert not re.search(r"\d\d:\d\d:\d\d", text)


def test_protocol_doc_covers_the_catalogue():
    doc = (REPO_ROOT / "docs" / "protocol.md").read_text()
    for m in cat.database().messages:
        assert f"#### {m.name} — type 0x{m.frame_id >> 4:02X}" in doc, m.name
        for s in m.signals:
            assert f"| {s.name} | {s.start}..{s.start + s.length - 1} |" in doc, (m.name, s.name)
    for code, name in cat.choices("Ack", "result").items():
        assert f"| {code} | {name} |" in doc
    for p in params.table():
        assert f"| {p.id} | {p.name} | {p.unit} | {p.min:g} | {p.max:g} | {p.default:g} |" in doc
    for bit, name in cat.ERROR_BITS.items():
        assert f"| {bit} | {name} |" in doc


def test_codec_is_float32_only():
    for name in ("stride_link_msgs.c", "stride_link_msgs.h"):
        text = (codegen.OUT_DIR / name).read_text()
        assert not re.search(r"\(double\)|\bdouble value\b|int64_t", text), name


ARM_MAIN = r"""
#include "stride_link.h"
static stride_link l; static stride_params p;
void _exit(int c) { (void)c; for (;;) {} }
int main(void) {
    stride_params_init(&p, 0); stride_link_init(&l, 1, &p, 21, 22);
    static const uint8_t b[16] = {0, 2, 0x81, 3, 8, 7, 2, 100, 2, 50, 1, 1, 3, 0x33, 0xf3, 0};
    stride_link_rx_bytes(&l, b, sizeof b, 0);
    stride_link_cmd c; while (stride_link_pop(&l, &c)) stride_link_ack(&l, &c, STRIDE_RESULT_OK, 0);
    return (int)stride_link_host_lost(&l, 100);
}
"""


def test_cortex_m4f_image_links_no_double_soft_float(tmp_path):
    """The whole endpoint and codec, kept without --gc-sections, cross-built for a Cortex-M4F:
    no double-precision helper from libgcc may be linked (skipped without the toolchain)."""
    import shutil
    import subprocess

    gcc = shutil.which("arm-none-eabi-gcc")
    if gcc is None:
        pytest.skip("arm-none-eabi-gcc not installed")
    main = tmp_path / "main.c"
    main.write_text(ARM_MAIN)
    fw = REPO_ROOT / "firmware"
    srcs = [main] + [fw / "drivers" / f for f in ("stride_link.c", "stride_link_frame.c", "stride_link_msgs.c")] + \
        [fw / "core" / f for f in ("stride_params.c", "stride_model.c", "stride_kinematics.c", "stride_math.c")]
    elf = tmp_path / "a.elf"
    subprocess.run([gcc, "-std=c11", "-O2", "-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=hard", "-mfpu=fpv4-sp-d16",
                    "-fno-math-errno", "-Wall", "-Wextra", "-Werror", "-Wshadow", "-Wdouble-promotion",
                    f"-I{fw / 'core'}", f"-I{fw / 'drivers'}", *map(str, srcs), "--specs=nosys.specs", "-lm",
                    "-o", str(elf)], check=True, capture_output=True)
    syms = subprocess.run([shutil.which("arm-none-eabi-nm") or "nm", str(elf)], check=True, capture_output=True,
                          text=True).stdout.split()
    doubles = [s for s in syms if re.match(r"__aeabi_(d\w+|[fil]2d|ui2d|ul2d|f2[ui]?lz)$|__\w+df[23i]$", s)]
    assert doubles == []
