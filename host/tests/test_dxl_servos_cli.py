"""`stride servos` (dynamixel-sdk underneath) against `stride mock-servos`: every
subcommand, the checks against the robot's servo list, and bad input."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import pytest
import yaml

from stride.cli import main
from stride.dxl.config import load_servo_map
from stride.dxl.testing import MockServos

pytestmark = pytest.mark.timeout(120)

BENCH = """\
name: bench   # three servos on the bench, before assembly
servos:
  a: {id: 1, model: xm430-w350, offset: 0.0, direction: 1}   # hip
  b: {id: 2, model: xl430-w250, offset: 0.0, direction: -1}
  c: {id: 3, model: xm540-w270, offset: 0.0, direction: 1}
"""


@pytest.fixture
def bench(tmp_path):
    (tmp_path / "robot.yaml").write_text(BENCH)
    with MockServos("--model", str(tmp_path)) as mock:
        yield mock, tmp_path


def servos(mock, *args, model=None):
    argv = ["servos", "--port", mock.path, "--baud", "1000000"]
    if model is not None:
        argv += ["--model", str(model)]
    return main(argv + list(args))


def test_scan_matches_model(bench, capsys):
    mock, d = bench
    assert servos(mock, "scan", model=d) == 0
    out = capsys.readouterr().out
    assert "3 servo(s)" in out and "xl430-w250" in out and "matches the robot's servo list" in out


def test_scan_reports_mismatches(bench, tmp_path_factory, capsys):
    mock, _ = bench
    other = tmp_path_factory.mktemp("other")
    (other / "robot.yaml").write_text(BENCH.replace("id: 3, model: xm540-w270", "id: 4, model: xm540-w270")
                                      .replace("id: 2, model: xl430-w250", "id: 2, model: xm430-w350"))
    assert servos(mock, "scan", model=other) == 1
    out = capsys.readouterr().out
    assert "c: ID 4 (xm540-w270) did not answer" in out
    assert "b: ID 2 is a xl430-w250, the model expects xm430-w350" in out
    assert "ID 3 (xm540-w270) is not in the robot's servo list" in out


def test_set_id(bench, capsys):
    mock, _ = bench
    assert servos(mock, "set-id", "3", "9") == 0
    assert mock.control("ids") == "1 2 9"
    assert servos(mock, "set-id", "9", "1") == 2               # taken
    assert "ID 1 is already used by a xm430-w350" in capsys.readouterr().err
    assert servos(mock, "set-id", "5", "6") == 2               # nobody there
    assert "no servo answers at ID 5" in capsys.readouterr().err
    assert servos(mock, "set-id", "9", "3") == 0


def test_set_baud(bench, capsys):
    mock, _ = bench
    assert servos(mock, "set-baud", "2", "2000000") == 0
    assert mock.get(2, "Baud Rate") == 4
    assert servos(mock, "set-baud", "2", "12345") == 2
    assert "baud 12345 is not a Dynamixel rate" in capsys.readouterr().err


def test_status(bench, capsys):
    mock, d = bench
    mock.control("pose 1 0.5")
    mock.control("fault hwerror 3 overheat")
    assert servos(mock, "status", model=d) == 0
    out = capsys.readouterr().out.splitlines()
    assert len(out) == 3
    assert "xm430-w350" in out[0]
    assert abs(float(re.search(r"angle (\S+) rad", out[0]).group(1)) - 0.5) < 2e-3
    assert "load" in out[1] and "current" in out[0]            # XL430 reports load, not current
    assert "hw-error overheat" in out[2]
    assert servos(mock, "status", "1", "7") == 1
    assert "ID   7 does not answer" in capsys.readouterr().out


def test_calibrate_writes_offsets_into_yaml(bench, capsys):
    mock, d = bench
    for dxl_id, angle in ((1, 0.25), (2, -0.5), (3, 0.0)):
        mock.control(f"pose {dxl_id} {angle}")
    assert servos(mock, "calibrate", "--dry-run", model=d) == 0
    assert yaml.safe_load((d / "robot.yaml").read_text())["servos"]["a"]["offset"] == 0.0
    assert servos(mock, "calibrate", model=d) == 0
    text = (d / "robot.yaml").read_text()
    assert "# hip" in text and "# three servos on the bench" in text    # comments kept
    got = {e.joint: e.offset for e in load_servo_map(d)}
    assert abs(got["a"] - 0.25) < 2e-3 and abs(got["b"] + 0.5) < 2e-3 and abs(got["c"]) < 2e-3
    assert {e.joint: e.direction for e in load_servo_map(d)} == {"a": 1, "b": -1, "c": 1}


def test_calibrate_refuses_when_a_servo_is_silent(bench, capsys):
    mock, d = bench
    mock.control("fault silent 2")
    before = (d / "robot.yaml").read_text()
    assert servos(mock, "calibrate", model=d) == 2
    assert "not answering: b (ID 2); nothing written" in capsys.readouterr().err
    assert (d / "robot.yaml").read_text() == before


def test_calibrate_reference_robot_yaml(tmp_path, capsys):
    ref = Path(__file__).resolve().parents[2] / "models" / "ref_biped"
    d = tmp_path / "ref"
    shutil.copytree(ref, d)
    with MockServos("--model", str(d)) as mock:
        mock.control("pose 4 0.1")                              # l_knee
        assert servos(mock, "calibrate", model=d) == 0
    got = {e.joint: e.offset for e in load_servo_map(d)}
    assert abs(got["l_knee"] - 0.1) < 2e-3 and abs(got["r_knee"]) < 2e-3


def test_bad_port_and_baud(capsys):
    assert main(["servos", "--port", "/nonexistent/ttyUSB9", "scan"]) == 2
    assert "cannot open serial port '/nonexistent/ttyUSB9'" in capsys.readouterr().err
    assert main(["servos", "--port", "/dev/null", "--baud", "1234", "scan"]) == 2
    assert "baud 1234 is not one the adapter can use" in capsys.readouterr().err
