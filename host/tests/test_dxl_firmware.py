"""The firmware's servo bus driver (POSIX build, stride_dxl_probe) against
`stride mock-servos` over a pseudo-terminal: boot sequence and its refusals, a thousand
read/write cycles, unit conversion with direction and offset, and every injected fault
(drop, corrupt, latency, hardware error, silent ID) handled as issue 5 specifies."""

from __future__ import annotations

import math
import re
import subprocess
import time
from pathlib import Path

import pytest

from stride import native
from stride.dxl.control_table import POSITION_UNIT
from stride.dxl.testing import MockServos

pytestmark = pytest.mark.timeout(180)

PROBE = native.posix_dir() / "stride_dxl_probe"
REF = Path(__file__).resolve().parents[2] / "models" / "ref_biped"
# A Python mock on a PTY answers in about a millisecond; the reply margin leaves room for a
# loaded machine (other test runs on the same 2 cores), so no assertion here hangs on timing.
MARGIN_US = "100000"
LATE_MS = 300        # injected latency beyond any reply timeout


class Probe:
    def __init__(self, port: str, *args: str) -> None:
        if not PROBE.exists():
            pytest.fail(f"{PROBE} missing: run `make build`")
        self.proc = subprocess.Popen([str(PROBE), "--port", port, "--baud", "2000000", "--margin-us", MARGIN_US, *args],
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                     text=True, bufsize=1)
        first = self.proc.stdout.readline()
        if not first.startswith("READY"):
            err = self.proc.stderr.read()
            self.close()
            raise AssertionError(f"probe did not start: {first!r} {err}")

    def cmd(self, line: str) -> str:
        self.proc.stdin.write(line + "\n")
        self.proc.stdin.flush()
        return self.proc.stdout.readline().strip()

    def fields(self, line: str) -> dict[str, str]:
        return dict(re.findall(r"(\w+)=(\S+)", self.cmd(line)))

    def status(self) -> list[dict[str, str]]:
        self.proc.stdin.write("status\n")
        self.proc.stdin.flush()
        rows = []
        while (line := self.proc.stdout.readline().strip()) != "END":
            rows.append(dict(re.findall(r"(\w+)=(\S+)", line)))
        return rows

    def close(self) -> None:
        try:
            self.proc.stdin.write("quit\n")
            self.proc.stdin.close()
            self.proc.wait(timeout=5)
        except (OSError, subprocess.TimeoutExpired):
            self.proc.kill()
            self.proc.wait()
        for f in (self.proc.stdout, self.proc.stderr):
            f.close()


@pytest.fixture
def robot():
    """The reference robot's 21 servos on the mock, the probe configured from the compiled model."""
    with MockServos("--model", str(REF), "--seed", "5") as mock:
        probe = Probe(mock.path, "--model", "default")
        try:
            yield mock, probe
        finally:
            probe.close()


def booted(robot):
    mock, probe = robot
    assert probe.cmd("boot") == "BOOT ready faults=0x00000000"
    assert probe.cmd("torque on") == "TORQUE on"
    return mock, probe


def test_boot_configures_every_servo(robot):
    mock, probe = booted(robot)
    for dxl_id in (1, 4, 16, 21):
        assert mock.get(dxl_id, "Return Delay Time") == 0
        assert mock.get(dxl_id, "Operating Mode") == 3
        assert mock.get(dxl_id, "Status Return Level") == 2
        # SYNC_WRITE has no reply: the probe reports it sent, the mock may still be reading it
        deadline = time.monotonic() + 2.0
        while mock.get(dxl_id, "Torque Enable") != 1 and time.monotonic() < deadline:
            time.sleep(0.01)
        assert mock.get(dxl_id, "Torque Enable") == 1
        lo, hi = mock.get(dxl_id, "Min Position Limit"), mock.get(dxl_id, "Max Position Limit")
        assert 0 <= lo <= 2048 <= hi <= 4095 and lo < hi     # joint limits around the zero pose
        # the gain the model's stiffness (compliance compensation) was computed from, also on
        # the XL430s (21: an arm), whose factory default is 640
        assert mock.get(dxl_id, "Position P Gain") == 800
    rows = probe.status()
    assert [int(r["model"]) for r in rows].count(1120) == 2 and [int(r["model"]) for r in rows].count(1060) == 6


def test_boot_sets_the_position_gain_the_model_gives(tmp_path):
    """A joint's p_gain in robot.yaml reaches its servo: the model's stiffness (which the
    compliance compensation divides by) is computed from it, and the driver writes it."""
    import shutil

    import yaml

    from stride.model import load_robot
    from stride.model.compiler import pack

    d = tmp_path / "bot"
    shutil.copytree(REF, d)
    doc = yaml.safe_load((d / "robot.yaml").read_text())
    doc["servos"]["l_knee"]["p_gain"] = 1600
    (d / "robot.yaml").write_text(yaml.safe_dump(doc))
    robot = load_robot(d)
    knee = next(j for j in robot.joints if j.name == "l_knee")
    other = next(j for j in robot.joints if j.name == "r_knee")
    assert knee.p_gain == 1600 and knee.stiffness == pytest.approx(2.0 * other.stiffness)
    blob = tmp_path / "bot.stridemodel"
    blob.write_bytes(pack(robot))
    with MockServos("--model", str(d), "--seed", "5") as mock:
        probe = Probe(mock.path, "--model", str(blob))
        try:
            assert probe.cmd("boot") == "BOOT ready faults=0x00000000"
            assert mock.get(knee.servo.id, "Position P Gain") == 1600
            assert mock.get(other.servo.id, "Position P Gain") == 800
        finally:
            probe.close()


def test_boot_refuses_missing_servo():
    with MockServos("--ids", "1-20", "--servo", "xm430-w350") as mock:
        args = [a for i in range(1, 22) for a in ("--servo", f"{i}:1020")]
        probe = Probe(mock.path, *args)
        try:
            assert probe.cmd("boot") == "BOOT boot-failed faults=0x00100000 21:missing,"
            assert probe.cmd("cycles 1").startswith("CYCLES n=1 refused=1")   # it will not run
        finally:
            probe.close()


def test_boot_refuses_wrong_model():
    with MockServos("--ids", "1-3", "--servo", "xm430-w350") as mock:
        probe = Probe(mock.path, "--servo", "1:1020", "--servo", "2:1060", "--servo", "3:1020")
        try:
            assert probe.cmd("boot") == "BOOT boot-failed faults=0x00000002 2:model,"
        finally:
            probe.close()


def test_thousand_cycles_track_goals_with_direction_and_offset():
    with MockServos("--ids", "1-3", "--servo", "xm430-w350") as mock:
        probe = Probe(mock.path, "--servo", "1:1020", "--servo", "2:1020:-1:0.1", "--servo", "3:1020:1:-0.2")
        try:
            assert probe.cmd("boot") == "BOOT ready faults=0x00000000"
            probe.cmd("torque on")
            f = probe.fields("cycles 1000 0.3")
            assert (f["cycles"], f["partial"], f["refused"], f["crc"], f["timeouts"]) == ("1000", "0", "0", "0", "0")
            assert f["state"] == "ready"
            for i, q in enumerate((0.5, 0.3, -0.4)):
                probe.cmd(f"goal {i} {q}")
            deadline = time.monotonic() + 10.0                  # until the servos have arrived (wall clock:
            while time.monotonic() < deadline:                  # the mock's servos move in real time)
                probe.cmd("cycles 5")
                rows = probe.status()
                if all(abs(float(r["q"]) - q) < 2e-3 for r, q in zip(rows, (0.5, 0.3, -0.4))):
                    break
            for r, q in zip(rows, (0.5, 0.3, -0.4)):
                assert abs(float(r["q"]) - q) < 2e-3
            # servo angle = direction * q + offset, 0 rad at tick 2048
            for dxl_id, (d, off, q) in {1: (1, 0.0, 0.5), 2: (-1, 0.1, 0.3), 3: (1, -0.2, -0.4)}.items():
                ticks = mock.get(dxl_id, "Present Position")
                assert abs(ticks - (2048 + (d * q + off) / POSITION_UNIT)) <= 2
        finally:
            probe.close()


def test_dropped_replies_are_retried(robot):
    mock, probe = booted(robot)
    probe.cmd("clear-stats")
    mock.control("fault drop 0.05")
    f = probe.fields("cycles 300")
    assert f["state"] == "ready" and f["faults"] == "0x00000000"
    assert int(f["timeouts"]) > 0 and int(f["retries"]) > 0
    assert int(f["cycles"]) + int(f["partial"]) == 300 and int(f["cycles"]) > 250


def test_corrupted_replies_are_counted_and_retried(robot):
    mock, probe = booted(robot)
    probe.cmd("clear-stats")
    mock.control("fault corrupt 0.05")
    f = probe.fields("cycles 300")
    assert f["state"] == "ready" and f["faults"] == "0x00000000"
    assert int(f["crc"]) > 0 and int(f["retries"]) > 0
    assert int(f["cycles"]) > 250
    assert sum(int(r["crc"]) for r in probe.status()) > 0


def test_latency_within_and_beyond_the_timeout(robot):
    mock, probe = booted(robot)
    probe.cmd("clear-stats")
    mock.control("fault latency 3")                         # well inside the reply margin
    f = probe.fields("cycles 50")
    assert (f["cycles"], f["timeouts"], f["state"]) == ("50", "0", "ready")
    mock.control(f"fault latency {LATE_MS}")                # every reply misses its timeout
    probe.cmd("clear-stats")
    f = probe.fields("cycles 8")
    assert int(f["timeouts"]) >= 8 and int(f["retries"]) >= 1 and f["partial"] == "8"
    # late replies that came inside a later window were refused by the sequence tag (they
    # carry an old tag); any that came between transactions were drained as stray
    assert int(f["stale"]) > 0
    assert f["state"] == "fault" and f["faults"] == "0x001fffff"   # all 21 stopped answering in time
    mock.control("fault latency 0")
    for i in range(21):                                     # whoever was flagged comes back after a reboot
        assert probe.cmd(f"reboot {i}").startswith(f"REBOOT {i} ")
    f = probe.fields("cycles 20")
    assert f["state"] == "ready" and f["faults"] == "0x00000000"


def test_hardware_error_faults_and_reboot_clears(robot):
    mock, probe = booted(robot)
    mock.control("fault hwerror 4 overload")
    f = probe.fields("cycles 3")
    assert f["state"] == "fault" and f["faults"] == "0x00000008"
    row = probe.status()[3]
    assert row["id"] == "4" and row["hw"] == "0x20" and int(row["err"], 16) & 0x80 and row["fault"] == "0x10"
    assert mock.get(4, "Torque Enable") == 0                 # the servo shut down
    assert probe.cmd("reboot 3") == "REBOOT 3 ready faults=0x00000000"
    assert probe.status()[3]["hw"] == "0x00"
    assert mock.get(4, "Status Return Level") == 2 and mock.get(4, "Hardware Error Status") == 0
    f = probe.fields("cycles 10")
    assert f["state"] == "ready"


def test_silent_servo_faults_others_keep_running(robot):
    mock, probe = booted(robot)
    mock.control("fault silent 7")
    f = probe.fields("cycles 10")
    assert f["state"] == "fault" and f["faults"] == "0x00000040"
    assert "7:no-reply" in probe.cmd("stats")
    before = [int(r["replies"]) for r in probe.status()]
    probe.fields("cycles 20")                              # the bus goes on without it, no retries left to waste
    after = [int(r["replies"]) for r in probe.status()]
    assert all(a - b == 20 for i, (a, b) in enumerate(zip(after, before)) if i != 6)
    assert after[6] == before[6]
    assert probe.cmd("reboot 6").startswith("REBOOT 6 fault")   # still silent: stays faulted
    mock.control("fault revive 7")
    assert probe.cmd("reboot 6") == "REBOOT 6 ready faults=0x00000000"


def test_sync_and_bulk_read_modes():
    with MockServos("--ids", "1-4", "--servo", "xm430-w350") as mock:
        for mode in ("sync", "bulk", "fast-bulk"):
            probe = Probe(mock.path, "--read", mode, *[a for i in range(1, 5) for a in ("--servo", f"{i}:1020")])
            try:
                assert probe.cmd("boot") == "BOOT ready faults=0x00000000"
                f = probe.fields("cycles 100 0.1")
                assert (f["cycles"], f["partial"], f["timeouts"]) == ("100", "0", "0"), mode
            finally:
                probe.close()


def test_tcp_transport():
    with MockServos("--ids", "1-2", "--tcp", "127.0.0.1:0") as mock:
        assert mock.kind == "TCP"
        probe = Probe(f"tcp:{mock.path}", "--servo", "1:1020", "--servo", "2:1020")
        try:
            assert probe.cmd("boot") == "BOOT ready faults=0x00000000"
            f = probe.fields("cycles 200 0.1")
            assert (f["cycles"], f["partial"]) == ("200", "0")
        finally:
            probe.close()


def test_probe_rejects_bad_configuration():
    r = subprocess.run([str(PROBE), "--port", "/nonexistent/tty", "--servo", "1:1020"], capture_output=True, text=True)
    assert r.returncode == 1 and "cannot open serial port '/nonexistent/tty'" in r.stderr
    r = subprocess.run([str(PROBE), "--port", "/dev/null", "--servo", "1:9999"], capture_output=True, text=True)
    assert r.returncode != 0
    r = subprocess.run([str(PROBE), "--port", "/dev/null", "--baud", "12345", "--servo", "1:1020"],
                       capture_output=True, text=True)
    assert r.returncode == 1 and "unsupported baud rate 12345" in r.stderr
    assert not math.isnan(POSITION_UNIT)
