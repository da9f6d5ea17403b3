"""`stride plan`: motion CSV and steps CSV formats, footprints and path files, refusals
(exit 1, reason per footprint, nothing written), bad input (exit 2 naming line and column),
and a variant robot built in a temporary folder."""

from __future__ import annotations

import csv
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from gait_variant_models import REF, write_variant  # noqa: E402

from stride.cli import main  # noqa: E402
from stride.model import load_robot  # noqa: E402

ROBOT = load_robot(REF)
RATE = ROBOT.gait["control_rate_hz"]
W = ROBOT.gait["step_width"]
L = ROBOT.gait["step_length"]


def read_csv(path: Path) -> tuple[list[str], list[list[str]]]:
    with path.open() as fh:
        rows = list(csv.reader(fh))
    return rows[0], rows[1:]


def motion_array(path: Path) -> tuple[list[str], np.ndarray]:
    head, rows = read_csv(path)
    return head, np.array([[float(v) for v in r] for r in rows])


def test_walk_to_motion_format(tmp_path, capsys):
    out, steps = tmp_path / "m.csv", tmp_path / "s.csv"
    rc = main(["plan", "--model", str(REF), "--walk-to", "0.4", "0.1", "0.3", "--out", str(out), "--footprints-out", str(steps)])
    assert rc == 0, capsys.readouterr().err
    head, M = motion_array(out)
    assert head == ["t", "base_x", "base_y", "base_z", "base_qw", "base_qx", "base_qy", "base_qz",
                    *ROBOT.joint_names, "contact_left", "contact_right"]
    assert np.allclose(np.diff(M[:, 0]), 1.0 / RATE, atol=2e-6) and M[0, 0] == 0.0
    q = M[:, 4:8]
    assert np.allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-5) and np.all(q[:, 0] >= 0)
    contacts = M[:, -2:]
    assert set(np.unique(contacts)) <= {0.0, 1.0}
    assert np.all(contacts.sum(axis=1) >= 1)               # never both feet in the air
    assert np.any(contacts.sum(axis=1) == 1)               # single support happened
    lo = np.array([j.body.joint.lower for j in ROBOT.joints])
    hi = np.array([j.body.joint.upper for j in ROBOT.joints])
    qj = M[:, 8:8 + len(lo)]
    assert np.all(qj >= lo - 1e-6) and np.all(qj <= hi + 1e-6)
    # ends standing over the goal, heading the goal's
    assert abs(M[-1, 1] - 0.4) < 1e-3 and abs(M[-1, 2] - 0.1) < 1e-3
    qw, qz = M[-1, 4], M[-1, 7]
    assert abs(2 * np.arctan2(qz, qw) - 0.3) < np.deg2rad(0.5)
    sh, srows = read_csv(steps)
    assert sh == ["sequence", "foot", "x", "y", "yaw", "primitive"]
    assert len(srows) >= 6
    assert {r[1] for r in srows} <= {"left", "right"}
    assert {r[5] for r in srows} <= {"curved_first", "curved_later", "curved_ending", "forward", "backward",
                                      "lateral_left", "lateral_right", "turn"}
    last2 = np.array([[float(v) for v in r[2:5]] for r in srows[-2:]])
    assert np.allclose(last2[:, :2].mean(axis=0), [0.4, 0.1], atol=1e-3)


def test_footprints_file_taken_as_given(tmp_path, capsys):
    fp = tmp_path / "steps.csv"
    rows = [("left", L, W / 2, 0.0), ("right", 2 * L, -W / 2, 0.0), ("left", 2 * L, W / 2 + 0.02, 0.0),
            ("right", 2 * L, -W / 2 + 0.02, 0.0), ("left", 1.5 * L, W / 2 + 0.02, 0.0), ("right", 1.5 * L, -W / 2 + 0.02, 0.0)]
    fp.write_text("# forward, sideways, back\nfoot,x,y,yaw,seq\n" +
                  "".join(f"{f},{x},{y},{yaw},{10 + i}\n" for i, (f, x, y, yaw) in enumerate(rows)))
    out, steps = tmp_path / "m.csv", tmp_path / "s.csv"
    rc = main(["plan", "--model", str(REF), "--footprints", str(fp), "--out", str(out), "--footprints-out", str(steps)])
    assert rc == 0, capsys.readouterr().err
    _, srows = read_csv(steps)
    assert [int(r[0]) for r in srows] == list(range(10, 16))
    for r, (f, x, y, yaw) in zip(srows, rows):
        assert r[1] == f
        assert abs(float(r[2]) - x) < 1e-5 and abs(float(r[3]) - y) < 1e-5 and abs(float(r[4]) - yaw) < 1e-5
    assert "lateral_left" in {r[5] for r in srows}


def test_refused_footprints_exit_nonzero_with_reasons(tmp_path, capsys):
    fp = tmp_path / "steps.csv"
    fp.write_text(f"foot,x,y,yaw\nleft,{L},{W / 2},0\nright,{L + 0.5},{-W / 2},0\nright,{L},0.1,0\n")
    out, steps = tmp_path / "m.csv", tmp_path / "s.csv"
    rc = main(["plan", "--model", str(REF), "--footprints", str(fp), "--out", str(out), "--footprints-out", str(steps)])
    err = capsys.readouterr().err
    assert rc == 1
    assert "line 3 (seq 1): too_far" in err
    assert "line 4 (seq 2): crossing" in err
    assert "line 2" not in err
    assert not out.exists() and not steps.exists()
    assert not list(tmp_path.glob(".*tmp"))


@pytest.mark.parametrize("text, message", [
    ("foot,x,y\nleft,0,0\n", "missing column 'yaw'"),
    ("foot,x,y,yaw\nleft,0.05,abc,0\n", ":2: column y: 'abc' is not a number"),
    ("foot,x,y,yaw\nboth,0.05,0.03,0\n", ":2: column foot"),
    ("foot,x,y,yaw,speed\nleft,0,0,0,1\n", "unknown column 'speed'"),
    ("foot,x,y,yaw\nleft,0,0\n", ":2: 3 values"),
])
def test_bad_footprints_file(tmp_path, capsys, text, message):
    fp = tmp_path / "f.csv"
    fp.write_text(text)
    rc = main(["plan", "--model", str(REF), "--footprints", str(fp), "--out", str(tmp_path / "m.csv")])
    assert rc == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "m.csv").exists()


def test_bad_path_and_arguments(tmp_path, capsys):
    p = tmp_path / "p.csv"
    p.write_text("x,y\n0,0\n")
    assert main(["plan", "--model", str(REF), "--path", str(p), "--out", str(tmp_path / "m.csv")]) == 2
    assert "at least 2 control points" in capsys.readouterr().err
    p.write_text("x,y\n0,0\n0.1,0\n0.1,0\n")
    assert main(["plan", "--model", str(REF), "--path", str(p), "--out", str(tmp_path / "m.csv")]) == 2
    assert "--path" in capsys.readouterr().err
    assert main(["plan", "--model", str(REF), "--velocity", "0.1", "0", "0", "--out", str(tmp_path / "m.csv")]) == 2
    assert "--duration" in capsys.readouterr().err
    assert main(["plan", "--model", str(REF), "--walk-to", "1", "0", "0", "--set", "step_length=5",
                 "--out", str(tmp_path / "m.csv")]) == 2
    assert "step_length" in capsys.readouterr().err
    assert not (tmp_path / "m.csv").exists()


def test_path_file_and_straight_equivalence(tmp_path, capsys):
    t = [0.0, 0.07, 0.15, 0.21, 0.3, 0.36, 0.45, 0.5]
    p = tmp_path / "p.csv"
    p.write_text("x,y\n" + "".join(f"{v},0\n" for v in t))
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    assert main(["plan", "--model", str(REF), "--path", str(p), "--out", str(a)]) == 0
    assert main(["plan", "--model", str(REF), "--walk-to", "0.5", "0", "0", "--out", str(b)]) == 0
    _, A = motion_array(a)
    _, B = motion_array(b)
    assert A.shape == B.shape and np.max(np.abs(A - B)) < 1e-5
    curved = tmp_path / "c.csv"
    curved.write_text("x,y\n0,0\n0.15,0\n0.3,0.05\n0.4,0.15\n0.45,0.3\n0.45,0.45\n0.4,0.6\n0.3,0.7\n")
    assert main(["plan", "--model", str(REF), "--path", str(curved), "--out", str(a)]) == 0
    _, C = motion_array(a)
    assert abs(C[-1, 1] - 0.3) < 1e-3 and abs(C[-1, 2] - 0.7) < 1e-3
    capsys.readouterr()


def test_velocity_from_rest_on_a_variant_robot(tmp_path, capsys):
    folder = write_variant(tmp_path / "bare", thigh=0.13, shank=0.12, mass_scale=1.2, rate_hz=125.0)
    out, steps = tmp_path / "m.csv", tmp_path / "s.csv"
    rc = main(["plan", "--model", str(folder), "--velocity", "0.06", "0.0", "0.2", "--duration", "3",
               "--from-rest", "--out", str(out), "--footprints-out", str(steps)])
    assert rc == 0, capsys.readouterr().err
    robot = load_robot(folder)
    head, M = motion_array(out)
    assert head[8:-2] == robot.joint_names and "waist_pitch" not in head
    assert np.allclose(np.diff(M[:, 0]), 1.0 / 125.0, atol=2e-6)
    rest = np.array([j.q_rest for j in robot.joints])
    assert np.allclose(M[0, 8:-2], rest, atol=1e-5) and np.allclose(M[-1, 8:-2], rest, atol=1e-5)
    _, srows = read_csv(steps)
    assert len(srows) >= 4 and srows[-1][0] == "-1"  # the closing step the stop added
