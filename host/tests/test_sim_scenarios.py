"""Shipped scenarios walked by the real firmware in MuJoCo (lockstep), judged by the
referee from MuJoCo's contacts: no fall, every requested step completed and landed, and
the landed footprints within the issue's 2 cm / 3 degrees of the requested ones.

Every scenario runs with the shipped defaults (load-60, beyond the servos, is refused:
test_balance_comfort): placement feedback on (`placement_corr` 1: each step is
aimed from the measured landing of the last, docs/simulation.md "Placement") and the
double-stance split at the soles (`sole_split` 1, docs/dynamics.md)."""

from __future__ import annotations

import pytest

from stride.sim import scenarios
from stride.sim.session import Session

WALKS = ["straight", "backward", "arc", "s-curve", "turn-in-place", "lateral", "mixed", "wind", "carry", "carry-arc",
         "load-15", "load-30", "load-45"]


def _session(name, robot, placement: float | None = None, **params: float) -> Session:
    lines = scenarios.script(name, robot)
    if placement is not None:
        params["placement_corr"] = placement
    # right after "torque on", before anything moves
    lines = lines[:1] + [f"param {k} {v}" for k, v in params.items()] + lines[1:]
    return Session(robot, lines, name=name)


@pytest.mark.parametrize("name", WALKS)
def test_scenario_walks(name, ref_robot):
    with _session(name, ref_robot) as s:
        summary = s.run()
    assert not summary["fell"], summary
    assert summary["steps_completed"] == summary["steps_requested"] > 0, summary
    assert summary["steps_landed"] >= summary["steps_completed"], summary
    assert summary["footprint_error_m"] <= 0.02, summary
    assert summary["footprint_error_deg"] <= 3.0, summary
    assert summary["zmp_inside_ratio"] >= 0.95, summary
    assert summary["goal_writes"] > 100 and summary["goal_violations"] == 0, summary


def test_placement_feedback_reduces_drift(ref_robot):
    """Without the feedback the 2 mm each straight step lands long add up (about 2.4 cm
    after 12 steps); with it the error stays under 1 cm."""
    errs = {}
    for gain in (0.0, 1.0):
        with _session("straight", ref_robot, gain) as s:
            summary = s.run()
        assert not summary["fell"], summary
        errs[gain] = summary["footprint_error_m"]
    assert errs[1.0] < 0.01 < errs[0.0], errs


def test_feedback_is_read_at_its_rate_and_before_every_landing(ref_robot):
    """Goals go out every tick; the servos' positions are read at feedback_rate (50 Hz by
    default: every 4th cycle at 200 Hz) and on the cycle before each step lands, where
    placement feedback measures the landing. With feedback_rate at the control rate every
    cycle reads. The walk is the same either way, to the bit: every landing is measured from
    the same read, and nothing else the robot does reads the positions."""
    rate = ref_robot.gait["control_rate_hz"]
    runs, gaps = {}, {}
    for hz in (50.0, rate):
        with _session("straight", ref_robot, feedback_rate=hz) as s:
            runs[hz] = s.run()
            after = s.runner.goal_audit.read_after  # goal writes before each read
            gaps[hz] = [b - a for a, b in zip(after, after[1:])]
        assert not runs[hz]["fell"], runs[hz]
    full, default = runs[rate], runs[50.0]
    every = round(rate / 50.0)
    assert max(gaps[50.0]) == every and min(gaps[50.0]) >= 1, gaps[50.0]
    # (the cycles before the parameter lands read at the default rate)
    assert full["feedback_reads"] >= full["goal_writes"] - 2 * every, full
    writes, reads, steps = default["goal_writes"], default["feedback_reads"], default["steps_completed"]
    assert writes > 500 and steps > 5, default
    assert writes / every <= reads <= writes / every + steps + 3, default
    for k in default:
        if k not in ("feedback_reads", "wall_seconds", "realtime_factor"):
            assert default[k] == full[k], (k, default[k], full[k])
    assert default["footprint_error_m"] < 0.01, default


# Other robots of the class (conftest's variants): the short armless one and the one with an
# offset knee (no waist, no arms). The tall heavy variant and the one without a waist are
# left out: docs/simulation.md says what they do.
VARIANT_WALKS = [(v, n) for v in ("short_no_arms", "knee_offset") for n in ("straight", "turn-in-place", "carry")]


@pytest.mark.parametrize("variant_name,name", VARIANT_WALKS)
def test_scenario_walks_on_other_robots(variant_name, name, tmp_path_factory):
    from conftest import VARIANTS
    from model_variants import make_variant

    from stride.model import load_robot

    path = make_variant(tmp_path_factory.mktemp(variant_name), name=variant_name, **VARIANTS[variant_name])
    robot = load_robot(path)
    with _session(name, robot) as s:
        summary = s.run()
    assert not summary["fell"], summary
    assert summary["steps_completed"] == summary["steps_requested"] > 0, summary
    assert summary["footprint_error_m"] <= 0.02, summary
    assert summary["footprint_error_deg"] <= 3.0, summary


def test_the_backpack_sits_5_cm_behind_the_torso(ref_robot, tmp_path):
    """The load-N scenarios' backpack: its centre 5 cm behind the back of the torso's box, at
    the box's mid height (the reference torso box spans x -0.055 .. 0.035 m, centre z 0.08 m);
    a torso without box geometry gets it 5 cm behind its centre of mass."""
    import re
    import shutil

    from stride.model import load_robot

    assert scenarios.backpack_position(ref_robot) == pytest.approx((-0.105, 0.0, 0.08), abs=1e-9)
    lines = [ln for ln in scenarios.script("load-30", ref_robot) if "load" in ln]
    assert lines[0].endswith("-0.1050 0.0000 0.0800") and lines[1].endswith("--offset -0.1050 0.0000 0.0800"), lines
    # the same robot with its torso drawn as a cylinder: no box to measure
    d = tmp_path / "cyl"
    shutil.copytree(ref_robot.path, d)
    urdf = next(d.glob("*.urdf"))
    text = urdf.read_text()
    torso = re.search(r'<link name="torso">.*?</link>', text, re.S).group(0)
    urdf.write_text(text.replace(torso, re.sub(r'<box size="[^"]*"/>', '<cylinder radius="0.05" length="0.16"/>', torso)))
    robot = load_robot(d)
    com = robot.bodies[robot.torso_body].inertial.com
    assert scenarios.backpack_position(robot) == pytest.approx((com[0] - 0.05, 0.0, com[2]), abs=1e-9)
