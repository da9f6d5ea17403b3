"""`stride analyze`: the CSV contract (columns in and out, errors naming row and column),
contact inference, the JSON summary, and the numbers against Pinocchio's rnea with
numpy's own derivatives of the same motion."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yaml

from dyn_reference import REF_DIR, Model, make_variant, sway_motion, write_motion_csv
from stride import cli
from stride.commands.analyze import GRF_COLS
from stride.dynamics import BaseMotion

DT = 0.005


@pytest.fixture(scope="module")
def ref() -> Model:
    return Model(REF_DIR)


def read_out(path: Path) -> tuple[list[str], list[dict[str, str]]]:
    with path.open(newline="") as f:
        r = csv.DictReader(f)
        return list(r.fieldnames or []), list(r)


def run_cli(args: list[str], capsys) -> tuple[int, str, str]:
    rc = cli.main(["analyze", *args])
    out, err = capsys.readouterr()
    return rc, out, err


def numpy_derivatives(t, x, central: bool):
    """Independent double-precision 3-point derivatives (uniform steps)."""
    dt = t[1] - t[0]
    d1, d2 = np.zeros_like(x), np.zeros_like(x)
    T = len(t)
    for r in range(T):
        if central and 0 < r < T - 1:
            d1[r] = (x[r + 1] - x[r - 1]) / (2 * dt)
            d2[r] = (x[r + 1] - 2 * x[r] + x[r - 1]) / dt ** 2
        elif central and r == T - 1 or (not central and r >= 2):
            d1[r] = (3 * x[r] - 4 * x[r - 1] + x[r - 2]) / (2 * dt)
            d2[r] = (x[r] - 2 * x[r - 1] + x[r - 2]) / dt ** 2
        elif r == 0:
            d1[r] = (-3 * x[0] + 4 * x[1] - x[2]) / (2 * dt)
            d2[r] = (x[0] - 2 * x[1] + x[2]) / dt ** 2
        else:  # backward, row 1: central over the first three samples
            d1[r] = (x[2] - x[0]) / (2 * dt)
            d2[r] = (x[0] - 2 * x[1] + x[2]) / dt ** 2
    return d1, d2


@pytest.mark.parametrize("deriv", ["backward", "central"])
def test_sway_with_a_lifted_foot_matches_pinocchio(ref: Model, tmp_path: Path, capsys, deriv: str) -> None:
    T = 300
    t, Rs, ps, q = sway_motion(ref, T, DT, amp_y=0.02, freq=0.8, lift=(1, 0.5, 1.1), arm_amp=0.3)
    motion = write_motion_csv(tmp_path / "sway.csv", ref, t, Rs, ps, q)
    out = tmp_path / "result.csv"
    rc, _, err = run_cli(["--model", str(REF_DIR), "--motion", str(motion), "--out", str(out),
                          "--derivatives", deriv], capsys)
    assert rc == 0, err
    header, rows = read_out(out)
    names = ref.names
    assert header == (["t"] + [f"tau:{j}" for j in names] + [f"tau_static:{j}" for j in names] + list(GRF_COLS)
                      + ["zmp_x", "zmp_y", "support"] + [f"violation:{j}" for j in names])
    assert len(rows) == T
    central = deriv == "central"
    qd, qdd = numpy_derivatives(t, q, central)
    P = np.array(ps)
    v, a = numpy_derivatives(t, P, central)
    n_single = 0
    for r, row in enumerate(rows):
        base = BaseMotion(np.zeros(3), v[r], np.zeros(3), a[r])
        qp, vp, ap = ref.pin_state(Rs[r], ps[r], q[r], qd[r], qdd[r], base)
        pin.forwardKinematics(ref.pin, ref.data, qp)
        tau_free = pin.rnea(ref.pin, ref.data, qp, vp, ap)
        ground = ref.base_world_wrench(tau_free, Rs[r], ps[r])
        got = np.array([float(row[c]) for c in GRF_COLS])
        assert np.allclose(got, ground, atol=2e-3, rtol=1e-4), (r, got, ground)
        f, nmo = ground[:3], ground[3:]
        zmp = np.array([(-nmo[1]) / f[2], nmo[0] / f[2]])  # floor at z = 0
        assert abs(float(row["zmp_x"]) - zmp[0]) < 2e-4 and abs(float(row["zmp_y"]) - zmp[1]) < 2e-4
        # contact inferred from the raised foot (2 cm peak, 5 mm threshold)
        rise = 0.02 * np.sin(np.pi * (t[r] - 0.5) / 0.6) ** 4 if 0.5 < t[r] < 1.1 else 0.0
        if abs(rise - 0.005) > 1e-4:  # away from the threshold itself
            assert row["support"] == ("left" if rise > 0.005 else "both"), (r, t[r], row["support"])
        if row["support"] == "left":
            n_single += 1
            fext = [pin.Force.Zero() for _ in range(ref.pin.njoints)]
            fext[ref.foot_jid[0]] = ref.foot_force(0, ground)
            tau = pin.rnea(ref.pin, ref.data, qp, vp, ap, fext)[ref.iv]
            mine = np.array([float(row[f"tau:{j}"]) for j in names])
            assert np.allclose(mine, tau, atol=3e-3, rtol=1e-4), (r, np.abs(mine - tau).max())
    assert n_single > 50


def test_still_pose_static_equals_dynamic(ref: Model, tmp_path: Path, capsys) -> None:
    t, Rs, ps, q = sway_motion(ref, 5, DT, amp_y=0.0)
    motion = write_motion_csv(tmp_path / "still.csv", ref, t, Rs, ps, q)
    out = tmp_path / "r.csv"
    rc, stdout, err = run_cli(["--model", str(REF_DIR), "--motion", str(motion), "--out", str(out), "--json"],
                              capsys)
    assert rc == 0, err
    summary = json.loads(stdout)
    _, rows = read_out(out)
    _, com, _ = ref.core.fk(Rs[0], ps[0], q[0])
    mg = ref.core.total_mass * 9.81
    for row in rows:
        for j in ref.names:
            assert abs(float(row[f"tau:{j}"]) - float(row[f"tau_static:{j}"])) < 1e-4
        assert abs(float(row["grf_fz"]) - mg) < 1e-3 and abs(float(row["grf_fx"])) < 1e-4
        assert abs(float(row["zmp_x"]) - com[0]) < 1e-5 and abs(float(row["zmp_y"]) - com[1]) < 1e-5
        assert row["support"] == "both"
    assert summary["rows"] == 5 and summary["violation_frames"] == 0
    assert summary["zmp_outside_support_frames"] == 0
    assert summary["support_frames"]["both"] == 5


def test_contact_columns_and_violations_in_summary(tmp_path: Path, capsys) -> None:
    """A variant whose left knee is weak (strength override): the summary counts the frames
    with violations, names the knee, and the given contact columns decide the support."""
    folder = make_variant(tmp_path / "weak")
    doc = yaml.safe_load((folder / "robot.yaml").read_text())
    doc["strength"]["joints"] = {"l_knee": {"pos": [0.05, 0, 0], "neg": [0.05, 0, 0], "speed0": 5.0}}
    (folder / "robot.yaml").write_text(yaml.safe_dump(doc))
    m = Model(folder)
    T = 40
    t, Rs, ps, q = sway_motion(m, T, DT, amp_y=0.01, freq=1.0)
    contact = np.array([[1, 1] if k < 20 else ([1, 0] if k < 36 else [0, 0]) for k in range(T)])
    motion = write_motion_csv(tmp_path / "m.csv", m, t, Rs, ps, q, contact=contact)
    out = tmp_path / "r.csv"
    rc, stdout, err = run_cli(["--model", str(folder), "--motion", str(motion), "--out", str(out), "--json"], capsys)
    assert rc == 0, err
    s = json.loads(stdout)
    _, rows = read_out(out)
    assert [r["support"] for r in rows] == ["both"] * 20 + ["left"] * 16 + ["none"] * 4
    assert s["support_frames"] == {"left": 16, "right": 0, "both": 20, "none": 4}
    # nothing supports: no ZMP, and the torques are those of the robot hanging free
    assert all(r["zmp_x"] == "nan" and r["zmp_y"] == "nan" for r in rows[36:])
    assert all(r["zmp_x"] != "nan" for r in rows[:36])
    knee = [int(r["violation:l_knee"]) for r in rows]
    assert s["violation_frames"] == sum(knee) > 0 and list(s["violations"]) == ["l_knee"]
    assert s["contact"] == "given"
    peak = s["peak_torque"]["l_knee"]["tau"]
    col = [float(r["tau:l_knee"]) for r in rows]
    assert abs(abs(peak) - max(abs(c) for c in col)) < 1e-5
    # the knee torque beyond 0.05 N.m is exactly what is flagged
    assert all((abs(c) > 0.05) == bool(k) for c, k in zip(col, knee))


def _good_rows(ref: Model) -> tuple[list[str], list[list[str]]]:
    t, Rs, ps, q = sway_motion(ref, 4, DT, amp_y=0.0)
    header = ["t", "base_x", "base_y", "base_z", "base_qw", "base_qx", "base_qy", "base_qz"] + ref.names
    rows = [[repr(float(x)) for x in [t[k], *ps[k], 1.0, 0.0, 0.0, 0.0, *q[k]]] for k in range(4)]
    return header, rows


@pytest.mark.parametrize("case,expect", [
    ("unknown_column", ["column 9", "'wheel'", "unknown column"]),
    ("missing_joint", ["missing column 'l_knee'"]),
    ("time_not_increasing", ["row 3", "column 't'"]),
    ("nan", ["row 2", "column 'l_knee'", "finite"]),
    ("not_a_number", ["row 4", "column 'base_y'", "'abc'"]),
    ("quaternion", ["row 1", "base_qw", "norm"]),
    ("too_few_rows", ["2 data rows", "at least 3"]),
    ("short_row", ["row 2", "fields"]),
])
def test_bad_input_names_row_and_column(ref: Model, tmp_path: Path, capsys, case: str, expect: list[str]) -> None:
    header, rows = _good_rows(ref)
    ki = header.index("l_knee")
    if case == "unknown_column":
        header.insert(8, "wheel")
        for r in rows:
            r.insert(8, "0")
    elif case == "missing_joint":
        del header[ki]
        for r in rows:
            del r[ki]
    elif case == "time_not_increasing":
        rows[2][0] = rows[1][0]
    elif case == "nan":
        rows[1][ki] = "nan"
    elif case == "not_a_number":
        rows[3][2] = "abc"
    elif case == "quaternion":
        rows[0][4] = "0.9"
    elif case == "too_few_rows":
        rows = rows[:2]
    elif case == "short_row":
        rows[1] = rows[1][:-1]
    motion = tmp_path / "bad.csv"
    motion.write_text("\n".join(",".join(x) for x in [header] + rows) + "\n")
    out = tmp_path / "never.csv"
    rc, _, err = run_cli(["--model", str(REF_DIR), "--motion", str(motion), "--out", str(out)], capsys)
    assert rc == 2
    assert err.count("\n") == 1 and "bad.csv" in err
    for e in expect:
        assert e in err, err
    assert not out.exists() and not list(tmp_path.glob(".never.csv*"))


def test_derivative_stencils_match_numpy(ref: Model) -> None:
    """The firmware's series stencils (uneven steps too) against double-precision numpy."""
    from stride.core import pose_to12
    from stride.dynamics import derivatives_series, derivatives_streaming
    rng = np.random.default_rng(3)
    t = np.cumsum(rng.uniform(0.004, 0.006, 50))
    x = np.stack([np.sin(3 * t + k) for k in range(ref.n)], axis=1)
    base = np.array([pose_to12(pin.rpy.rpyToMatrix(0.2 * np.sin(2 * tk), 0.1 * tk, 0.3 * np.cos(tk)),
                               np.array([tk, 0.1 * np.sin(tk), 0.3])) for tk in t])
    qd, qdd, mo = derivatives_series(t, x, base, central=True)
    # exact derivatives of the quadratic through the three samples, evaluated in double
    for r in range(1, len(t) - 1):
        ts, xs = t[r - 1:r + 2], x[r - 1:r + 2]
        for j in (0, 5, ref.n - 1):
            c = np.polyfit(ts - t[r], xs[:, j], 2)
            assert abs(qd[r, j] - c[1]) < 2e-3 and abs(qdd[r, j] - 2 * c[0]) < 0.5
    # angular velocity against the analytic one of the rpy curve (finite-difference of R)
    r = 25
    eps = 1e-6
    R0 = base[r, :9].reshape(3, 3)
    Rp = pin.rpy.rpyToMatrix(0.2 * np.sin(2 * (t[r] + eps)), 0.1 * (t[r] + eps), 0.3 * np.cos(t[r] + eps))
    w = pin.log3(Rp @ R0.T) / eps
    assert np.allclose(mo[r, 0:3], w, atol=5e-3)
    # the streaming estimator equals the series stencil on uniform steps
    tu = np.arange(40) * 0.005
    xu = np.stack([np.sin(3 * tu + k) for k in range(ref.n)], axis=1)
    bu = np.array([pose_to12(np.eye(3), np.array([0.0, 0.0, 0.3 + 0.01 * np.sin(tk)])) for tk in tu])
    s1, s2, sm = derivatives_streaming(0.005, xu, bu)
    b1, b2, bm = derivatives_series(tu, xu, bu, central=False)
    assert np.allclose(s1[2:], b1[2:], atol=1e-3) and np.allclose(s2[2:], b2[2:], atol=0.2)
    assert np.allclose(sm[2:], bm[2:], atol=0.05)
