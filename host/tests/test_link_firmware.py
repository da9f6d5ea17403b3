"""The host link end to end against the real POSIX firmware (build/host/ports/posix/stride_fw:
firmware/app + the controller + the Dynamixel driver) with `stride mock-servos --model
models/ref_biped` (real time, first-order servos) on its servo bus, and LinkClient (threaded)
as the host, over a pseudo-terminal (serial framing) and over an emulated CAN bus (python-can's
unmodified slcan interface on the firmware's slcan-pty link).

Covered: boot (booting -> idle), every command (torque, posture, footprint with timing,
walk-to, path, velocity, stop, estop, load, force, param get/set, clear errors), every
board->host message seen with plausible values, every refusal the firmware has (torque off,
wrong state, fault, out of range, unknown parameter, bad index, link queue full, footprint
queue full, unreachable footprint, unknown message, bad length, incomplete), emergency stop
(Torque Enable 0 in the servos), watchdog loss and recovery, and 10,000 garbage bytes
interleaved with commands. The echo-board tests (test_link_e2e.py) cover the link layer
alone; these the firmware behind it."""

from __future__ import annotations

import random
import subprocess
import threading
import time
from pathlib import Path

import pytest

from stride import native
from stride.dxl.testing import MockServos
from stride.link import catalogue as cat
from stride.link.client import LinkClient, LinkTimeout, Refused
from stride.link.framing import encode_frame
from stride.procs import link_spec, start_firmware_on_mock, stop

pytestmark = pytest.mark.timeout(60)

REPO = Path(__file__).resolve().parents[2]
REF = REPO / "models" / "ref_biped"
FW = native.posix_firmware()
N_JOINTS, N_BODIES, TORSO, MASS, G = 21, 22, 15, 3.5, 9.81
TRANSPORTS = ("serial", "can")


class Firmware:
    """mock-servos + stride_fw on the mock's PTY, with a pty and an slcan-pty host link."""

    def __init__(self) -> None:
        if not FW.exists():
            pytest.fail(f"{FW} missing: run `make build`")
        self.mock = MockServos("--model", str(REF), "--seed", "3")
        self.mock.__enter__()
        self.proc: subprocess.Popen[str] | None = None
        try:
            self.proc, self.names = start_firmware_on_mock(str(FW), self.mock.path)
            self.ids = [int(i) for i in self.mock.control("ids").split()]
        except BaseException:
            self.close()
            raise

    def link(self, transport: str) -> str:
        return link_spec(self.names, transport)

    def torque_enable(self) -> list[int]:
        """Torque Enable of every servo on the mock (control lines are served between bus packets)."""
        return [self.mock.get(i, "Torque Enable") for i in self.ids]

    def close(self) -> str:
        err = stop(self.proc)
        self.proc = None
        self.mock.close()
        return err


@pytest.fixture
def fw():
    f = Firmware()
    try:
        yield f
    finally:
        code = f.proc.poll() if f.proc else None
        err = f.close()
        # in a failing test's report: whether the board had died (a crash is a bug; a
        # stalled machine is not) and what it wrote on stderr
        print(f"stride_fw {'exited ' + str(code) if code is not None else 'still running'} at teardown; "
              f"stderr: {err[-2000:]!r}")


class Recorder:
    def __init__(self, c: LinkClient) -> None:
        self.msgs: list[tuple[float, cat.Decoded]] = []
        self.lock = threading.Lock()
        c.subscribe(self)

    def __call__(self, msg: cat.Decoded, t: float) -> None:
        with self.lock:
            self.msgs.append((time.monotonic(), msg))

    def names(self) -> set[str]:
        with self.lock:
            return {m.name for _, m in self.msgs}

    def of(self, name: str, since: float = 0.0) -> list[cat.Decoded]:
        with self.lock:
            return [m for t, m in self.msgs if m.name == name and t >= since]


def wait_for(pred, timeout: float = 5.0, step: float = 0.01, what: str = "condition"):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        v = pred()
        if v:
            return v
        time.sleep(step)
    raise AssertionError(f"{what} not met within {timeout} s")


def wait_state(c: LinkClient, want: str, timeout: float = 6.0) -> cat.Decoded:
    """The first heartbeat from now on that reports `want`. A gap in the heartbeats counts
    against the whole timeout, not as a failure by itself: on a loaded machine the host's
    slcan reader can fall behind and the board, which never blocks on the link, drops
    frames (seen once in a full `make test`: 2 s without a heartbeat during stand-up)."""
    end = time.monotonic() + timeout
    gaps = 0
    while time.monotonic() < end:
        try:
            last = c.wait_heartbeat(min(2.0, max(0.05, end - time.monotonic())))
        except LinkTimeout:
            gaps += 1
            continue
        if cat.state_name(int(last["state"])) == want:
            return last
    raise AssertionError(f"board never reported {want} within {timeout} s ({gaps} heartbeat gaps of 2 s); "
                         f"last heartbeat {c.status()}")


def refused(fn, *a, **kw) -> Refused:
    with pytest.raises(Refused) as exc:
        fn(*a, **kw)
    return exc.value


def connect(fw: Firmware, transport: str) -> LinkClient:
    return LinkClient.open(fw.link(transport), ack_timeout=2.0)


def boot(c: LinkClient) -> list[str]:
    """Heartbeat states from the first one until idle."""
    seen = []
    end = time.monotonic() + 5.0
    while time.monotonic() < end:
        s = cat.state_name(int(c.wait_heartbeat(2.0)["state"]))
        if not seen or seen[-1] != s:
            seen.append(s)
        if s == "idle":
            return seen
    raise AssertionError(f"no idle after boot: {seen}; last heartbeat {c.status()}")


def stand(c: LinkClient) -> None:
    c.torque(True)
    c.posture(True)
    # room for a stalled machine beyond the stand-up itself (once in a full `make test`: 6 s
    # without a heartbeat during stand-up; the fixture now says whether the board had died)
    wait_state(c, "standing", timeout=12.0)


def total_fz(rec: Recorder, since: float) -> float:
    """Sum of both legs' reaction fz from one Balance/Reaction report issued after `since`."""
    def both():
        r = rec.of("Reaction", since)
        legs = {}
        for m in r:
            legs[int(m["leg"])] = float(m["fz"])
            if len(legs) == 2 and int(m["leg"]) == 1:
                return legs
        return None
    legs = wait_for(both, what="a Reaction report of both legs")
    return legs[0] + legs[1]


def done_after(rec: Recorder, since: float, timeout: float = 4.0) -> cat.Decoded:
    return wait_for(lambda: (rec.of("FootprintDone", since) or [None])[0], timeout=timeout, what="a FootprintDone")


@pytest.mark.parametrize("transport", TRANSPORTS)
def test_every_command_and_telemetry(fw, transport):
    with connect(fw, transport) as c:
        rec = Recorder(c)
        states = boot(c)
        # booting while the bus boots (ping, configure 21 servos), then idle; the boot may be
        # over before the host's first heartbeat arrives (a loaded machine, an slcan adapter
        # that sends nothing before python-can opens it), so booting is not required
        assert states in (["booting", "idle"], ["idle"])
        assert c.check_version() == cat.PROTOCOL_VERSION
        for name, hz in (("rate_balance", 20), ("rate_torque", 10), ("rate_servo", 5), ("rate_stats", 5),
                         ("rate_heartbeat", 20)):
            assert c.param_set(name, hz) == hz
        assert c.param_get("alpha") == pytest.approx(8.0)
        assert c.param_get("heartbeat_timeout") == pytest.approx(0.5)
        assert fw.torque_enable() == [0] * N_JOINTS

        # torque on: every servo's Torque Enable goes to 1; stand up
        c.torque(True)
        wait_for(lambda: fw.torque_enable() == [1] * N_JOINTS, what="Torque Enable 1 on every servo")
        c.posture(True)
        hb = wait_state(c, "standing")
        assert hb["torque_on"] == 1 and hb["host_ok"] == 1 and hb["errors"] == 0
        t_stood = time.monotonic()

        # standing: reactions carry the robot's weight, balance per leg, torques per joint
        t = time.monotonic()
        assert total_fz(rec, t) == pytest.approx(MASS * G, rel=0.05)

        # a load on the torso adds its weight; an upward force takes its share off; both go
        c.load(0, TORSO, 1.0, (0.0, 0.0, 0.05))
        t = time.monotonic() + 0.06
        assert total_fz(rec, t) == pytest.approx((MASS + 1.0) * G, rel=0.05)
        c.force(1, TORSO, (0.0, 0.0, 15.0), (0.0, 0.0, 0.0))
        t = time.monotonic() + 0.06
        assert total_fz(rec, t) == pytest.approx((MASS + 1.0) * G - 15.0, rel=0.05)
        c.force(1, set=False)
        c.load(0, TORSO, 0.0, attach=False)
        t = time.monotonic() + 0.06
        assert total_fz(rec, t) == pytest.approx(MASS * G, rel=0.05)

        # strength: a tenth of the servos' torque cannot hold the stance -> a violation report
        t = time.monotonic()
        assert c.param_set("strength_scale", 0.1) == pytest.approx(0.1)
        v = wait_for(lambda: (rec.of("StrengthViolation", t) or [None])[0], what="a StrengthViolation")
        assert 0 <= v["joint"] < N_JOINTS and v["excess"] > 0 and v["count"] >= 1
        c.param_set("strength_scale", 1.0)

        # two footprints, one with its own timing: each done where it was asked
        c.param_set("step_duration", 0.4)
        t = time.monotonic()
        c.footprint(0.04, 0.04, 0.0, "left", duration=0.5, clearance=0.02)
        seq_l = c._seq
        c.footprint(0.04, -0.04, 0.0, "right")
        seq_r = c._seq
        wait_state(c, "walking")
        done = wait_for(lambda: [m for m in rec.of("FootprintDone", t) if m["seq"] == seq_r], timeout=6,
                        what="FootprintDone of the second footprint")[0]
        first = [m for m in rec.of("FootprintDone", t) if m["seq"] == seq_l][0]
        assert (first["foot"], first["outcome"]) == (0, 0)
        assert first["x"] == pytest.approx(0.04, abs=2e-3) and first["y"] == pytest.approx(0.04, abs=2e-3)
        assert (done["foot"], done["outcome"]) == (1, 0)
        assert done["x"] == pytest.approx(0.04, abs=2e-3) and done["y"] == pytest.approx(-0.04, abs=2e-3)
        hb = wait_state(c, "standing")
        assert hb["step_count"] >= 2 and hb["queue_depth"] == 0

        # walk-to (relative), path of 10 points (relative): walk, then stop ends them
        steps = int(hb["step_count"])
        t = time.monotonic()
        c.walk_to(0.06, 0.0, 0.0, relative=True)
        seq_walk = c._seq
        wait_state(c, "walking")
        hb = wait_state(c, "standing", timeout=10)
        assert hb["step_count"] >= steps + 2
        # the planned steps report the WalkTo's seq, ending side by side 6 cm further on
        walked = rec.of("FootprintDone", t)
        assert len(walked) >= 2 and {int(m["seq"]) for m in walked} == {seq_walk}
        assert {int(m["foot"]) for m in walked} == {0, 1} and all(m["outcome"] == 0 for m in walked)
        assert walked[-1]["x"] == pytest.approx(0.04 + 0.06, abs=0.01) and walked[-2]["x"] == pytest.approx(0.10, abs=0.01)
        t = time.monotonic()
        c.path([(0.03 * i, 0.002 * i * i) for i in range(10)], relative=True)
        seq_path = c._seq  # the PathCommit's
        wait_state(c, "walking")
        assert done_after(rec, t)["seq"] == seq_path
        c.stop()
        hb = wait_state(c, "standing", timeout=6)
        assert hb["queue_depth"] == 0

        # walk velocity, then stop
        t = time.monotonic()
        c.velocity(0.05, 0.0, 0.1)
        seq_vel = c._seq
        wait_state(c, "walking")
        assert done_after(rec, t)["seq"] == seq_vel
        c.stop()
        wait_state(c, "standing", timeout=6)

        # sit down, torque off: every servo's Torque Enable goes to 0
        c.posture(False)
        wait_state(c, "idle", timeout=8)
        c.torque(False)
        wait_for(lambda: fw.torque_enable() == [0] * N_JOINTS, what="Torque Enable 0 on every servo")
        c.clear_errors()
        hb = c.wait_heartbeat()
        assert hb["torque_on"] == 0 and cat.state_name(int(hb["state"])) == "idle"

        # every board->host message, with plausible values
        want = {"Heartbeat", "Ack", "ParamValue", "FootprintDone", "Balance", "Reaction", "JointTorque",
                "JointStrength", "StrengthViolation", "ServoStatus", "BusStats", "LinkStats", "LinkStats2", "TickStats"}
        assert want <= rec.names()
        assert {cat.message(n).frame_id >> 4 for n in want} == set(range(0x20, 0x2E))
        assert {m["joint"] for m in rec.of("JointTorque")} == set(range(N_JOINTS))
        assert {m["joint"] for m in rec.of("JointStrength")} == set(range(N_JOINTS))
        # (with torque off the servos give nothing: the controller reports 0 until torque is on)
        bad = [m.signals for m in rec.of("JointStrength", t_stood) if not (m["positive"] > 0 and m["negative"] > 0)]
        assert not bad, bad[:10]
        assert all(0 <= m["ratio"] <= 2.55 for m in rec.of("JointTorque"))
        assert {m["leg"] for m in rec.of("Balance")} == {0, 1} and {m["leg"] for m in rec.of("Reaction")} == {0, 1}
        servos = rec.of("ServoStatus")
        assert {m["joint"] for m in servos} == set(range(N_JOINTS))
        assert {m["servo_id"] for m in servos} == set(fw.ids) and all(m["hw_error"] == 0 for m in servos)
        assert all(abs(m["position"]) < 3.2 for m in servos)
        bus = rec.of("BusStats")[-1]
        # a Python mock on a shared 2-core machine may miss the odd reply window (retried)
        assert bus["packets"] > 100 and bus["ok"] > 50 and bus["timeouts"] < 0.01 * bus["packets"]
        assert bus["crc_errors"] == 0
        ls = rec.of("LinkStats")[-1]
        assert ls["frames_ok"] > 30 and ls["bad_crc"] == 0 and ls["malformed"] == 0 and ls["unknown_id"] == 0
        ls2 = rec.of("LinkStats2")[-1]
        assert ls2["tx_overruns"] == 0 and ls2["queue_full"] == 0 and ls2["bad_length"] == 0
        tick = rec.of("TickStats")[-1]
        # (how long a tick takes is a benchmark's business, not this test's: the sanitizer
        # build on a busy machine takes over the 5 ms now and then)
        assert 0 < tick["compute"] <= tick["compute_max"]
        assert all(a["result"] == 0 for a in rec.of("Ack"))
        assert [a["seq"] for a in rec.of("ParamValue")][:1] and all(p["id"] > 0 for p in rec.of("ParamValue"))


@pytest.mark.parametrize("transport", TRANSPORTS)
def test_estop_while_walking(fw, transport):
    with connect(fw, transport) as c:
        rec = Recorder(c)
        boot(c)
        c.param_set("rate_heartbeat", 50)
        stand(c)
        assert fw.torque_enable() == [1] * N_JOINTS
        c.velocity(0.05)
        wait_state(c, "walking")
        # the firmware takes the estop at its next tick and the torque-off write takes that
        # tick's bus slot: measured here from the host's send to the first servo reading
        # Torque Enable 0 (about 6-8 ms at 200 Hz on this machine; the bound leaves room for
        # a loaded one, and would catch an estop that waits for the step to end, ~0.8 s)
        t = time.monotonic()
        c.send("Estop", seq=200)
        wait_for(lambda: fw.mock.get(fw.ids[0], "Torque Enable") == 0, timeout=1.0, step=0.0, what="torque off")
        latency = time.monotonic() - t
        assert latency < 0.1, f"estop took {latency * 1000:.1f} ms to reach the servos"
        assert fw.torque_enable() == [0] * N_JOINTS
        ack = wait_for(lambda: [a for a in rec.of("Ack", t) if a["cmd"] == 0x01], what="estop ack")[0]
        assert (ack["seq"], ack["result"]) == (200, 0)
        # the next heartbeat reports it
        hb = c.wait_heartbeat()
        assert cat.state_name(int(hb["state"])) == "fault" and hb["torque_on"] == 0
        assert cat.error_names(int(hb["errors"])) == ["estop"]
        # faulted: moving and torque are refused until the errors are cleared
        assert refused(c.torque, True).result_name == "fault"
        assert refused(c.posture, True).result_name == "fault"
        assert refused(c.velocity, 0.05).result_name == "fault"
        c.clear_errors()
        hb = wait_state(c, "idle")
        assert hb["errors"] == 0 and hb["torque_on"] == 0
        stand(c)
        assert fw.torque_enable() == [1] * N_JOINTS


def test_watchdog_loss_and_recovery(fw):
    with connect(fw, "serial") as c:
        boot(c)
        c.param_set("heartbeat_timeout", 0.3)
        c.param_set("rate_heartbeat", 50)
        stand(c)
        c.velocity(0.05)
        wait_state(c, "walking")
        c.heartbeat_enabled = False
        hb = wait_for(lambda: c.heartbeat if c.heartbeat["host_ok"] == 0 else None, what="host_ok 0")
        assert "host_lost" in cat.error_names(int(hb["errors"]))
        hb = wait_state(c, "standing", timeout=5)  # finished the step, stands in double support
        steps = int(hb["step_count"])
        c.heartbeat_enabled = True
        wait_for(lambda: c.heartbeat["host_ok"] == 1, what="host_ok 1")
        time.sleep(1.0)
        hb = c.wait_heartbeat()
        assert cat.state_name(int(hb["state"])) == "standing" and hb["step_count"] == steps  # no resumption
        assert "host_lost" in cat.error_names(int(hb["errors"]))  # latched until cleared
        c.velocity(0.05)  # a new command walks again
        wait_state(c, "walking")
        c.clear_errors(1 << 1)
        wait_for(lambda: "host_lost" not in c.status()["errors"], what="host_lost cleared")
        c.stop()
        wait_state(c, "standing", timeout=6)


def test_every_refusal_path(fw):
    with connect(fw, "serial") as c:
        rec = Recorder(c)
        boot(c)
        # torque off: nothing moves
        assert refused(c.posture, True).result_name == "torque_off"
        assert refused(c.footprint, 0.04, 0.04, 0.0, "left").result_name == "torque_off"
        assert refused(c.walk_to, 0.2, 0.0).result_name == "torque_off"
        c.torque(True)
        # wrong state: walking needs standing; a path point needs a PathBegin; sitting needs standing
        assert refused(c.footprint, 0.04, 0.04, 0.0, "left").result_name == "wrong_state"
        assert refused(c.velocity, 0.05).result_name == "wrong_state"
        assert refused(c.posture, False).result_name == "wrong_state"
        assert refused(c.command, "PathPoint", index=0, x=0.0, y=0.0).result_name == "wrong_state"
        def raw_ack(can_id: int, data: bytes) -> cat.Decoded:
            t = time.monotonic()
            c.send_raw(can_id, data)
            return wait_for(lambda: [a for a in rec.of("Ack", t) if a["cmd"] == can_id >> 4], what="raw ack")[0]

        # parameters: out of range, unknown
        r = refused(c.param_set, "alpha", 60.0)
        assert r.result_name == "out_of_range" and "alpha" in str(r) and "0..50" in str(r)
        # inside the table's range (0..0.30 m) but beyond this robot's maximum step (0.08 m)
        assert refused(c.param_set, "step_length", 0.2).result_name == "out_of_range"
        assert refused(c.param_set, "step_duration", 4.5).result_name == "out_of_range"  # gait: 4 s at most
        assert c.param_get("step_length") == pytest.approx(0.05)
        assert c.param_set("step_length", 0.06) == pytest.approx(0.06)
        assert refused(c.param_get, 999).result_name == "unknown_parameter"
        assert refused(c.param_set, 999, 1.0).result_name == "unknown_parameter"
        assert c.param_get("alpha") == pytest.approx(8.0)  # unchanged
        # out of range fields, bad index, incomplete, unknown message, bad length
        # values the host's encoder would refuse, sent raw: the board refuses them too, naming the field
        foot3 = cat.message("Footprint").encode({"seq": 79, "foot": 3, "frame": 0, "x": 0.0, "y": 0.0, "heading": 0.0},
                                                strict=False)
        a = raw_ack((0x08 << 4) | 1, foot3)
        assert cat.result_name(int(a["result"])) == "out_of_range" and a["detail"] == 2
        assert refused(c.load, 0, 200, 1.0).result_name == "bad_index"
        assert refused(c.load, 0, N_BODIES, 1.0).result_name == "bad_index"
        assert refused(c.force, 0, 40, (1.0, 0.0, 0.0)).result_name == "bad_index"
        assert refused(c.command, "Force", slot=2, set=1, fx=1.0, fy=0.0, fz=0.0).result_name == "incomplete"
        c.command("PathBegin", count=3, frame=0, has_yaw=0, yaw=0.0)
        c.command("PathPoint", index=0, x=0.0, y=0.0)
        r = refused(c.command, "PathCommit", count=3)
        assert r.result_name == "incomplete" and r.detail == 2
        assert refused(c.command, "PathPoint", index=5, x=0.0, y=0.0).result_name == "out_of_range"

        assert cat.result_name(int(raw_ack((0x07 << 4) | 1, bytes([77, 0]))["result"])) == "unknown_message"
        assert cat.result_name(int(raw_ack((0x04 << 4) | 1, bytes([78, 1, 0, 0]))["result"])) == "bad_length"

        # the link's command queue: a burst of more commands than fit between two ticks
        t = time.monotonic()
        frames = [encode_frame(*cat.encode("Torque", 1, seq=100 + i, enable=1)) for i in range(20)]
        with c._send_lock:
            c.transport._write(b"".join(frames))
        acks = wait_for(lambda: (lambda a: a if len(a) == 20 else None)(
            [a for a in rec.of("Ack", t) if a["cmd"] == 0x04]), what="20 Torque acks")
        results = [cat.result_name(int(a["result"])) for a in acks]
        assert "queue_full" in results and "ok" in results and set(results) <= {"ok", "queue_full"}
        assert sorted(int(a["seq"]) for a in acks) == list(range(100, 120))

        # stand; unreachable footprints; the footprint queue (32) full
        c.posture(True)
        wait_state(c, "standing")
        r = refused(c.footprint, 0.6, 0.04, 0.0, "left")
        assert r.result_name == "unreachable"
        assert refused(c.footprint, 0.0, 0.5, 0.0, "right").result_name == "unreachable"
        c.param_set("step_duration", 2.0)  # slow steps: the queue stays full while we fill it
        t = time.monotonic()
        results, seqs = [], []
        for i in range(40):
            foot = "left" if i % 2 == 0 else "right"
            try:
                c.footprint(0.0, 0.04 if i % 2 == 0 else -0.04, 0.0, foot)
                results.append("ok")
                seqs.append(c._seq)
            except Refused as exc:
                results.append(exc.result_name)
        assert results[:30] == ["ok"] * 30 and "queue_full" in results[30:]
        assert set(results) <= {"ok", "queue_full"}
        hb = c.wait_heartbeat()
        assert hb["queue_depth"] >= 30
        # stop drops what was queued, each reported cancelled (outcome 2) in order; the step
        # under way is finished (done, outcome 0): nothing accepted is lost or reordered
        c.stop()
        cancelled = wait_for(lambda: (lambda d: d if len(d) >= len(seqs) - 2 else None)(
            [int(m["seq"]) for m in rec.of("FootprintDone", t) if m["outcome"] == 2]), what="cancellations")
        assert cancelled == seqs[len(seqs) - len(cancelled):]
        c.param_set("rate_stats", 20)
        t2 = time.monotonic() + 0.01
        st = wait_for(lambda: (rec.of("LinkStats2", t2) or [None])[-1], what="LinkStats2")
        assert st["refused"] >= 20 and st["queue_full"] >= 1 and st["bad_length"] == 1


def test_garbage_interleaved_with_commands_over_serial(fw):
    rng = random.Random(8)
    with connect(fw, "serial") as c:
        rec = Recorder(c)
        boot(c)
        c.torque(True)
        n_cmds, garbage_total = 200, 10_000
        cuts = sorted(rng.sample(range(1, garbage_total), n_cmds - 1))
        chunks = [b - a for a, b in zip([0] + cuts, cuts + [garbage_total])]
        t = time.monotonic()
        sent = []
        for i, g in enumerate(chunks):
            seq = i % 256
            # a mix of commands the link answers at once and ones the controller answers in its tick
            kind = i % 4
            if kind == 0:
                frame = cat.encode("ParamSet", 1, seq=seq, id=52, value=round(0.3 + 0.4 * i / n_cmds, 4))
            elif kind == 1:
                frame = cat.encode("ParamGet", 1, seq=seq, id=20)
            elif kind == 2:
                frame = cat.encode("Torque", 1, seq=seq, enable=1)
            else:
                frame = cat.encode("LoadOffset", 1, seq=seq, slot=1, x=0.001 * i, y=0.0, z=0.0)
            with c._send_lock:
                c.transport._write(bytes(rng.randrange(256) for _ in range(g)) + encode_frame(*frame))
            sent.append((frame[0] >> 4, seq))
            if i % 8 == 7:  # a few commands in flight, as a real host keeps
                wait_for(lambda: len(rec.of("Ack", t)) >= i + 1, timeout=10, what=f"acks up to {i}")
        wait_for(lambda: len(rec.of("Ack", t)) >= n_cmds, timeout=10, what="every ack")
        acks = rec.of("Ack", t)
        got = [(int(a["cmd"]), int(a["seq"])) for a in acks]
        assert sorted(got) == sorted(sent) and all(a["result"] == 0 for a in acks)
        # the link answers parameter and staging commands on arrival, the controller the rest
        # in its tick: each stream in the order sent
        for cmd in {k for k, _ in sent}:
            assert [x for x in got if x[0] == cmd] == [x for x in sent if x[0] == cmd]
        assert c.param_get("step_duration") == pytest.approx(0.3 + 0.4 * 196 / n_cmds, abs=1e-4)
        c.param_set("rate_stats", 50)
        t2 = time.monotonic() + 0.05
        st = wait_for(lambda: (rec.of("LinkStats", t2) or [None])[0], what="LinkStats after the garbage")
        assert st["bad_crc"] + st["malformed"] > 0
        hb = c.wait_heartbeat()
        assert cat.state_name(int(hb["state"])) == "idle" and hb["errors"] == 0 and hb["torque_on"] == 1
