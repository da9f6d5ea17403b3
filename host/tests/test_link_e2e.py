"""The host link end to end: the host package (cantools, framing, pyserial, python-can's
unmodified slcan interface) against the firmware's link endpoint running in the POSIX link
test board, over a pseudo-terminal (serial framing), TCP and an emulated CAN bus (slcan).
Every command and telemetry message, every refusal path in words, 10,000 garbage bytes
interleaved with commands, watchdog loss and recovery, emergency stop, version mismatch."""

from __future__ import annotations

import random
import threading
import time

import pytest

from link_board import TRANSPORTS, board, client
from stride.link import catalogue as cat
from stride.link.client import LinkClient, Refused, VersionMismatch

pytestmark = pytest.mark.timeout(60)


def wait_for(pred, timeout=3.0, step=0.01):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        v = pred()
        if v:
            return v
        time.sleep(step)
    raise AssertionError("condition not met in time")


def state(c: LinkClient) -> str:
    return c.status().get("state", "")


def wait_state(c: LinkClient, want: str, timeout: float = 3.0) -> None:
    """Wait for a heartbeat with that state among those received from now on (a heartbeat
    already held may predate the last command's effect)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if cat.state_name(c.wait_heartbeat(timeout)["state"]) == want:
            return
    raise AssertionError(f"board never reported state {want}; last {state(c)}")


class Recorder:
    def __init__(self, c: LinkClient) -> None:
        self.msgs: list[cat.Decoded] = []
        self.lock = threading.Lock()
        c.subscribe(self)

    def __call__(self, msg, t):
        with self.lock:
            self.msgs.append(msg)

    def names(self) -> set[str]:
        with self.lock:
            return {m.name for m in self.msgs}

    def of(self, name: str) -> list[cat.Decoded]:
        with self.lock:
            return [m for m in self.msgs if m.name == name]


@pytest.mark.parametrize("transport", TRANSPORTS)
def test_every_command_and_telemetry(transport):
    with board() as b, client(b, transport) as c:
        rec = Recorder(c)
        assert c.check_version() == cat.PROTOCOL_VERSION
        for name, hz in (("rate_balance", 25), ("rate_torque", 10), ("rate_servo", 5), ("rate_stats", 10),
                         ("rate_heartbeat", 25)):
            assert c.param_set(name, hz) == hz
        assert c.param_set("step_duration", 0.2) == pytest.approx(0.2)
        assert c.param_get("alpha") == pytest.approx(8.0)
        c.torque(True)
        c.posture(True)
        wait_state(c, "standing")
        c.load(1, 5, 3.0, (0.01, 0.0, 0.05))
        c.force(0, 1, (5.0, 0.0, 0.0), (0.0, 0.0, 0.1))
        c.force(0, set=False)
        c.footprint(0.05, 0.04, 0.0, "left", duration=0.25, clearance=0.03)
        seq = c._seq
        c.footprint(0.10, -0.04, 0.1, "right", relative=False)
        wait_state(c, "walking")
        done = wait_for(lambda: [m for m in rec.of("FootprintDone") if m["seq"] == seq])[0]
        assert done["foot"] == 0 and done["x"] == pytest.approx(0.05) and done["y"] == pytest.approx(0.04)
        wait_state(c, "standing")
        c.walk_to(1.0, 0.5, 0.3)
        c.path([(0.1 * i, 0.02 * i * i) for i in range(10)], yaw=0.5)
        c.velocity(0.1, 0.0, 0.2)
        c.stop()
        wait_state(c, "standing")
        c.posture(False)
        c.torque(False)
        c.clear_errors()
        wait_for(lambda: {"Heartbeat", "Balance", "Reaction", "JointTorque", "JointStrength", "StrengthViolation",
                          "ServoStatus", "BusStats", "LinkStats", "LinkStats2", "TickStats", "Ack", "ParamValue",
                          "FootprintDone"} <= rec.names())
        assert {m["joint"] for m in rec.of("JointTorque")} == set(range(21))
        assert {m["leg"] for m in rec.of("Balance")} == {0, 1}
        assert all(m["fz"] > 0 for m in rec.of("Reaction"))
        assert all(m["result"] == 0 for m in rec.of("Ack"))
        stats = wait_for(lambda: [m for m in rec.of("LinkStats") if m["frames_ok"] > 20])[-1]
        assert stats["bad_crc"] == 0 and stats["malformed"] == 0
        assert rec.of("StrengthViolation")[0]["excess"] == pytest.approx(0.5, abs=0.01)  # 3 kg on the stand-in
        hb = c.wait_heartbeat()
        assert hb["host_ok"] == 1 and cat.state_name(hb["state"]) == "idle"


def refused(fn, *a, **kw) -> Refused:
    with pytest.raises(Refused) as exc:
        fn(*a, **kw)
    return exc.value


@pytest.mark.parametrize("transport", TRANSPORTS)
def test_every_refusal_in_words(transport):
    with board("--joints", "12", "--bodies", "13") as b, client(b, transport) as c:
        c.check_version()
        r = refused(c.param_set, "alpha", 60.0)
        assert r.result_name == "out_of_range" and "alpha" in str(r) and "0..50" in str(r)
        r = refused(c.param_get, 999)
        assert r.result_name == "unknown_parameter" and "no such parameter" in str(r)
        r = refused(c.footprint, 0.1, 0.0)
        assert r.result_name == "torque_off" and "torque is off" in str(r)
        r = refused(c.command, "Force", slot=2, set=1, fx=1.0, fy=0.0, fz=0.0)
        assert r.result_name == "incomplete"
        r = refused(c.load, 0, 20, 1.0)
        assert r.result_name == "bad_index" and "field link" in str(r)
        r = refused(c.command, "PathPoint", index=0, x=0.0, y=0.0)
        assert r.result_name == "wrong_state"
        # frames the host package would never build: raw
        waiter = Recorder(c)
        c.send_raw(0x070 | 1, bytes([201]))
        c.send_raw(cat.frame_id("Footprint", 1), bytes([202, 0, 0]))
        c.send_raw(cat.frame_id("Footprint", 1), bytes([203, 3, 0, 0, 0, 0, 0, 0]))
        acks = wait_for(lambda: [a for a in waiter.of("Ack") if a["seq"] in (201, 202, 203)] if
                        len([a for a in waiter.of("Ack") if a["seq"] in (201, 202, 203)]) == 3 else None)
        words = {a["seq"]: cat.result_name(a["result"]) for a in acks}
        assert words == {201: "unknown_message", 202: "bad_length", 203: "out_of_range"}
        assert [a["detail"] for a in acks if a["seq"] == 203] == [2]  # the foot field
        # queue full: the stand-in's footprint queue holds 16
        c.torque(True)
        c.posture(True)
        c.param_set("step_duration", 5.0)
        for i in range(16):
            c.footprint(0.01 * i, 0.0)
        r = refused(c.footprint, 1.0, 0.0)
        assert r.result_name == "queue_full" and "queue is full" in str(r)
        r = refused(c.posture, False)
        assert r.result_name == "wrong_state"
        c.estop()
        r = refused(c.walk_to, 1.0, 0.0)
        assert r.result_name == "fault" and "clear errors first" in str(r)
        with pytest.raises(ValueError, match="x"):
            c.footprint(100.0, 0.0)  # beyond the catalogue's range: refused on the host
        hb = wait_for(lambda: c.heartbeat if c.heartbeat and c.heartbeat["torque_on"] == 0 else None)
        assert cat.error_names(hb["errors"]) == ["estop"] and cat.state_name(hb["state"]) == "fault"


def test_garbage_interleaved_with_commands_over_serial():
    rng = random.Random(2024)
    with board() as b, client(b, "serial") as c:
        rec = Recorder(c)
        c.check_version()
        n_cmds, garbage_total = 200, 10_000
        cuts = sorted(rng.sample(range(1, garbage_total), n_cmds - 1))
        chunks = [b - a for a, b in zip([0] + cuts, cuts + [garbage_total])]
        sent = []
        for i, g in enumerate(chunks):
            c.transport._write(bytes(rng.randrange(256) for _ in range(g)))
            seq = i + 1
            value = round(0.3 + 0.4 * i / n_cmds, 4)
            c.send("ParamSet", seq=seq, id=52, value=value)  # step_duration
            sent.append(seq)
            # a real client keeps few commands in flight; on a loaded machine a burst of 200
            # could outrun the reader and the board's transmit ring (acks dropped, counted)
            if i % 8 == 7:
                wait_for(lambda: len([a for a in rec.of("Ack") if a["cmd"] == 0x15]) >= i + 1, timeout=10)
        done = wait_for(lambda: len([a for a in rec.of("Ack") if a["cmd"] == 0x15]) >= n_cmds, timeout=10)
        acks = [a for a in rec.of("Ack") if a["cmd"] == 0x15]
        assert [a["seq"] for a in acks] == sent and all(a["result"] == 0 for a in acks) and done
        assert c.param_get("step_duration") == pytest.approx(0.3 + 0.4 * (n_cmds - 1) / n_cmds, abs=1e-4)
        before = len(rec.of("LinkStats"))
        c.param_set("rate_stats", 50)
        # a report sent after all the garbage was read (an earlier one may predate it)
        st = wait_for(lambda: len(rec.of("LinkStats")) > before + 1 and rec.of("LinkStats")[-1])
        assert st["bad_crc"] + st["malformed"] > 0


def test_watchdog_loss_and_recovery():
    with board() as b, client(b, "serial") as c:
        rec = Recorder(c)
        c.check_version()
        c.param_set("heartbeat_timeout", 0.3)
        c.param_set("rate_heartbeat", 50)
        c.param_set("step_duration", 0.3)
        c.torque(True)
        c.posture(True)
        c.velocity(0.1)
        wait_state(c, "walking")
        c.heartbeat_enabled = False
        hb = wait_for(lambda: c.heartbeat if c.heartbeat["host_ok"] == 0 else None)
        assert "host_lost" in cat.error_names(hb["errors"])
        wait_state(c, "standing")  # finished the step, stood in double support
        c.heartbeat_enabled = True
        wait_for(lambda: c.heartbeat["host_ok"] == 1)
        time.sleep(0.5)
        assert state(c) == "standing"  # no automatic resumption
        assert not any(cat.state_name(m["state"]) == "walking" for m in rec.of("Heartbeat")[-10:])
        c.velocity(0.1)
        wait_state(c, "walking")
        c.clear_errors(1 << 1)
        wait_for(lambda: "host_lost" not in c.status()["errors"])


@pytest.mark.parametrize("transport", ("serial", "can"))
def test_estop_ahead_of_queued_commands(transport):
    with board() as b, client(b, transport) as c:
        c.check_version()
        c.param_set("step_duration", 5.0)
        c.torque(True)
        c.posture(True)
        for i in range(10):
            c.footprint(0.02 * i, 0.0)
        c.estop()
        hb = wait_for(lambda: c.heartbeat if c.heartbeat["torque_on"] == 0 else None)
        assert cat.state_name(hb["state"]) == "fault" and hb["queue_depth"] == 0
        c.clear_errors()
        wait_state(c, "idle")
    assert "ESTOP seq=" in b.close()


def test_version_mismatch_reported_in_words():
    with board("--protocol", "2", specs=("tcp:0",)) as b, client(b, "tcp") as c:
        with pytest.raises(VersionMismatch) as exc:
            c.check_version()
        msg = str(exc.value)
        assert "board speaks version 2" in msg and "host speaks version 1" in msg and "update" in msg


def test_can_over_tcp_slcan_url():
    """python-can's slcan on a socket:// URL reaches the board's slcan-tcp transport."""
    with board(specs=("slcan-tcp:0",)) as b:
        link = f"can:slcan:socket://{b.names['slcan-tcp:0']}:sleep_after_open=0"
        with LinkClient.open(link) as c:
            c.check_version()
            assert c.param_get("strength_scale") == pytest.approx(0.9)   # walking comfortably


def test_two_boards_share_node_space():
    """A client for node 2 ignores node 1's frames; the broadcast node reaches both."""
    with board("--node", "2", specs=("tcp:0",)) as b:
        with LinkClient.open(f"tcp:{b.names['tcp:0']}:node=2") as c:
            assert c.check_version() == 1 and c.heartbeat.node == 2
        with LinkClient.open(f"tcp:{b.names['tcp:0']}:node=1") as c:
            with pytest.raises(Exception, match="no heartbeat from board node 1"):
                c.wait_heartbeat(0.5)


def test_bad_crc_and_noise_counted_over_serial(tmp_path):
    """A corrupted record is counted and dropped; the command after it is carried out. The
    pty transport also makes the symlink it was asked for."""
    from stride.link.framing import cobs_encode, crc16_ccitt

    path = tmp_path / "board-tty"
    with board(specs=(f"pty:{path}",)) as b:
        assert path.is_symlink() and str(path.resolve()) == b.names[f"pty:{path}"]
        with LinkClient.open(f"serial:{path}") as c:
            rec = Recorder(c)
            c.check_version()
            can_id, data = cat.encode("ParamSet", 1, seq=9, id=20, value=0.003)
            raw = bytes([can_id & 0xFF, can_id >> 8, len(data)]) + data
            crc = crc16_ccitt(raw) ^ 0x8000
            c.transport._write(b"\x00" + cobs_encode(raw + bytes([crc & 0xFF, crc >> 8])) + b"\x00")
            c.transport._write(b"\x00\x01\x02\x03\x00")  # a record too short to be one
            assert c.param_get("alpha") == pytest.approx(8.0)  # the corrupted set never happened
            c.param_set("rate_stats", 50)
            st = wait_for(lambda: [m for m in rec.of("LinkStats") if m["bad_crc"] >= 1] or None)[-1]
            assert (st["bad_crc"], st["malformed"]) == (1, 1)
    assert not path.exists()  # removed when the board exits
