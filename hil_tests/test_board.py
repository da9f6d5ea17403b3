"""The firmware through its host link, on whichever target --target names (see conftest.py).
Each test's name says what it proves. Timeouts are generous: QEMU and real buses are slower
than the POSIX build."""

from __future__ import annotations

import threading
import time

import pytest

from stride.link import catalogue as cat
from stride.link.client import LinkClient, Refused
from stride.link.framing import encode_frame

pytestmark = pytest.mark.timeout(120)

N_JOINTS, N_BODIES, TORSO = 21, 22, 15


class Recorder:
    def __init__(self, c: LinkClient) -> None:
        self.msgs: list[tuple[float, cat.Decoded]] = []
        self.lock = threading.Lock()
        c.subscribe(self)

    def __call__(self, msg: cat.Decoded, t: float) -> None:
        with self.lock:
            self.msgs.append((time.monotonic(), msg))

    def of(self, name: str, since: float = 0.0) -> list[cat.Decoded]:
        with self.lock:
            return [m for t, m in self.msgs if m.name == name and t >= since]


def wait_for(pred, timeout: float = 10.0, what: str = "condition"):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        v = pred()
        if v:
            return v
        time.sleep(0.01)
    raise AssertionError(f"{what} not met within {timeout} s")


def wait_state(c: LinkClient, want: str, timeout: float = 15.0) -> cat.Decoded:
    end = time.monotonic() + timeout
    last = None
    while time.monotonic() < end:
        last = c.wait_heartbeat(3.0)
        if cat.state_name(int(last["state"])) == want:
            return last
    raise AssertionError(f"board never reported {want}; last heartbeat {last and last.signals}")


def refused(fn, *a, **kw) -> str:
    with pytest.raises(Refused) as exc:
        fn(*a, **kw)
    return exc.value.result_name


def booted(c: LinkClient) -> cat.Decoded:
    """Waits out the servo bus boot: the first idle heartbeat."""
    return wait_state(c, "idle", timeout=20)


# ---- safe on hardware -----------------------------------------------------------------------

def test_boot_ends_idle_with_the_protocol_version_and_no_errors(board):
    with board.connect() as c:
        hb = booted(c)
        assert hb["errors"] == 0 and hb["torque_on"] == 0
        assert c.check_version() == cat.PROTOCOL_VERSION


def test_heartbeat_runs_at_the_set_rate_and_the_watchdog_latches_host_loss(board):
    with board.connect() as c:
        booted(c)
        rec = Recorder(c)
        c.param_set("rate_heartbeat", 20)
        t = time.monotonic() + 0.1
        time.sleep(1.1)
        n = len(rec.of("Heartbeat", t))
        assert 10 <= n <= 30, f"{n} heartbeats in 1 s at 20 Hz"
        c.param_set("heartbeat_timeout", 0.3)
        c.heartbeat_enabled = False
        hb = wait_for(lambda: c.heartbeat if c.heartbeat["host_ok"] == 0 else None, what="host_ok 0")
        assert cat.state_name(int(hb["state"])) == "idle"
        c.heartbeat_enabled = True
        wait_for(lambda: c.heartbeat["host_ok"] == 1, what="host_ok 1 again")
        c.clear_errors()
        wait_for(lambda: c.heartbeat["errors"] == 0, what="errors cleared")


def test_servo_scan_reports_every_joint_servo_healthy(board):
    with board.connect() as c:
        booted(c)
        rec = Recorder(c)
        c.param_set("rate_servo", 10)
        c.param_set("rate_stats", 10)
        t = time.monotonic()
        seen = wait_for(lambda: (lambda s: s if len(s) == N_JOINTS else None)(
            {int(m["joint"]): m for m in rec.of("ServoStatus", t)}), timeout=15, what="ServoStatus of every joint")
        assert all(m["hw_error"] == 0 and abs(m["position"]) < 3.2 for m in seen.values())
        if board.emulated:
            assert {int(m["servo_id"]) for m in seen.values()} == set(board.ids())
        bus = wait_for(lambda: [m for m in rec.of("BusStats", t) if m["packets"] > 50], what="BusStats")[-1]
        assert bus["crc_errors"] == 0 and bus["ok"] > 0


def test_every_refusal_is_answered_with_its_reason_and_changes_nothing(board):
    """Torque off, so nothing can move: every command that needs torque or another state is
    refused, bad parameters and indices are refused naming the field, malformed frames get
    unknown_message / bad_length, a burst beyond the command queue gets queue_full."""
    with board.connect() as c:
        rec = Recorder(c)
        booted(c)
        assert refused(c.posture, True) == "torque_off"
        assert refused(c.footprint, 0.04, 0.04, 0.0, "left") == "torque_off"
        assert refused(c.walk_to, 0.2, 0.0) == "torque_off"
        assert refused(c.velocity, 0.05) == "torque_off"
        assert refused(c.path, [(0.0, 0.0), (0.1, 0.02), (0.2, 0.0)]) == "torque_off"  # PathBegin, Points, Commit
        assert refused(c.footprint, 0.04, 0.04, 0.0, "left", duration=0.6) == "torque_off"  # after its timing
        assert refused(c.param_set, "alpha", 60.0) == "out_of_range"
        assert refused(c.param_set, "step_length", 0.2) == "out_of_range"  # beyond this robot's step
        assert refused(c.param_get, 999) == "unknown_parameter"
        assert c.param_get("alpha") == pytest.approx(8.0)
        assert refused(c.load, 0, 200, 1.0) == "bad_index"
        assert refused(c.force, 0, 40, (1.0, 0.0, 0.0)) == "bad_index"
        assert refused(c.command, "Force", slot=2, set=1, fx=1.0, fy=0.0, fz=0.0) == "incomplete"
        assert refused(c.command, "PathPoint", index=0, x=0.0, y=0.0) == "wrong_state"

        def raw_ack(can_id: int, data: bytes) -> str:
            t = time.monotonic()
            c.send_raw(can_id, data)
            a = wait_for(lambda: [a for a in rec.of("Ack", t) if a["cmd"] == can_id >> 4], what="raw ack")[0]
            return cat.result_name(int(a["result"]))

        assert raw_ack((0x07 << 4) | 1, bytes([77, 0])) == "unknown_message"
        assert raw_ack((0x04 << 4) | 1, bytes([78, 0, 0, 0])) == "bad_length"
        if "serial" in board.transports and board.link().startswith(("serial:", "tcp:")):
            t = time.monotonic()
            frames = [encode_frame(*cat.encode("Torque", 1, seq=100 + i, enable=0)) for i in range(20)]
            with c._send_lock:
                c.transport._write(b"".join(frames))
            acks = wait_for(lambda: (lambda a: a if len(a) == 20 else None)(
                [a for a in rec.of("Ack", t) if a["cmd"] == 0x04]), what="20 Torque acks")
            results = {cat.result_name(int(a["result"])) for a in acks}
            assert results == {"ok", "queue_full"}
        hb = c.wait_heartbeat()
        assert hb["torque_on"] == 0 and cat.state_name(int(hb["state"])) == "idle"


def test_loads_and_forces_are_declared_while_idle_and_removed_again(board):
    """Load with its offset, Force with its point: taken with torque off (nothing moves), each
    answered ok, then detached and cleared, so the board is left as it was."""
    with board.connect() as c:
        booted(c)
        assert c.load(0, TORSO, 0.5, (-0.1, 0.0, 0.08))["result"] == 0
        assert c.force(1, TORSO, (0.0, 1.0, 0.0), (0.0, 0.0, 0.05))["result"] == 0
        assert c.load(0, TORSO, 0.0, attach=False)["result"] == 0
        assert c.force(1, TORSO, set=False)["result"] == 0
        hb = c.wait_heartbeat()
        assert hb["torque_on"] == 0 and cat.state_name(int(hb["state"])) == "idle" and int(hb["errors"]) == 0


def test_servo_hardware_error_is_reported_and_latched(board):
    if not board.emulated:
        pytest.skip("needs the mock servos to inject a hardware error")
    with board.connect() as c:
        booted(c)
        rec = Recorder(c)
        c.param_set("rate_servo", 10)
        sid = board.ids()[3]
        board.mock.control(f"fault hwerror {sid} overload")
        hb = wait_for(lambda: c.heartbeat if "servo" in cat.error_names(int(c.heartbeat["errors"])) else None,
                      timeout=10, what="the servo error bit")
        assert cat.state_name(int(hb["state"])) == "fault"
        t = time.monotonic()
        st = wait_for(lambda: [m for m in rec.of("ServoStatus", t) if m["servo_id"] == sid and m["hw_error"]],
                      what="ServoStatus with the hardware error")[0]
        assert int(st["hw_error"]) & 0x20  # overload
        assert refused(c.torque, True) == "fault"


def test_emergency_stop_switches_every_servo_off_and_faults_until_cleared(board, motion):
    with board.connect() as c:
        booted(c)
        c.torque(True)
        if board.emulated:
            wait_for(lambda: all(board.servo(i, "Torque Enable") == 1 for i in board.ids()), what="torque on")
        c.estop()
        if board.emulated:
            wait_for(lambda: all(board.servo(i, "Torque Enable") == 0 for i in board.ids()), what="torque off")
        hb = wait_state(c, "fault")
        assert hb["torque_on"] == 0 and cat.error_names(int(hb["errors"])) == ["estop"]
        assert refused(c.torque, True) == "fault"
        c.clear_errors()
        wait_state(c, "idle")


def test_stands_steps_walks_stops_and_sits(board, motion):
    with board.connect() as c:
        rec = Recorder(c)
        booted(c)
        c.torque(True)
        c.posture(True)
        wait_state(c, "standing", timeout=30)
        t = time.monotonic()
        c.footprint(0.03, 0.04, 0.0, "left")
        seq = c._seq
        wait_for(lambda: [m for m in rec.of("FootprintDone", t) if m["seq"] == seq], timeout=30, what="FootprintDone")
        done = [m for m in rec.of("FootprintDone", t) if m["seq"] == seq][0]
        assert done["outcome"] == 0 and done["x"] == pytest.approx(0.03, abs=3e-3)
        wait_state(c, "standing", timeout=30)
        c.velocity(0.04)
        wait_state(c, "walking")
        c.stop()
        wait_state(c, "standing", timeout=30)
        c.posture(False)
        wait_state(c, "idle", timeout=30)
        c.torque(False)


def test_can_link_carries_the_same_commands(board):
    if "can" not in board.transports:
        pytest.skip(f"no CAN on the {board.kind} target (QEMU's netduinoplus2 has no CAN model: "
                    "CAN is tested on the POSIX target's slcan link)")
    with board.connect("can") as c:
        booted(c)
        assert c.check_version() == cat.PROTOCOL_VERSION
        assert c.param_set("rate_heartbeat", 25) == 25
        assert refused(c.posture, True) == "torque_off"


def test_a_cpu_fault_is_reported_over_the_link_before_and_after_the_reset(request, target_kind):
    """The STM32F4 image's fault handler: a division by zero (crash test mode) must reach the
    host as a CrashReport (usage fault, DIVBYZERO) before the reset, and again once the board
    has rebooted (after_reset = 1), which then runs normally."""
    if target_kind != "qemu":
        pytest.skip("the crash test mode is the STM32F4 image's (run with --target qemu); "
                    "the POSIX build has no fault handler")
    from conftest import QemuTarget
    from stride.qemu import MODE_CRASH

    tgt = QemuTarget(mode=MODE_CRASH)
    try:
        with tgt.connect() as c:
            rec = Recorder(c)
            reports = wait_for(lambda: (lambda r: r if len(r) >= 2 else None)(rec.of("CrashReport")),
                               timeout=30, what="two CrashReports")
            first, again = reports[0], reports[1]
            assert cat.choices("CrashReport", "cause")[int(first["cause"])] == "usage_fault"
            assert int(first["fsr"]) & (1 << 21)  # UFSR DIVBYZERO
            assert first["after_reset"] == 0 and again["after_reset"] == 1
            assert again["pc"] == first["pc"] and again["cause"] == first["cause"]
    finally:
        tgt.close()
