"""Balance and comfort control (firmware/core/stride_balance, stride_comfort), run through the
board's own control tick (stride.controller binds stride_controller) and, end to end, in the
MuJoCo simulation with the real firmware:
- balance: a declared push is answered by moving the centre of mass into it until the ZMP the
  motion needs is back on the planned one, inside the pelvis limits; alpha = beta = 0 leaves
  the pose alone; in MuJoCo the lateral wind knocks the robot over without balance control and
  not with it;
- comfort: a heavy backpack makes violations that shorten the step and raise the pelvis step by
  step, which relax back once the load is gone; a load beyond the servos stops the walk in double
  stance with the strength error bit."""

from __future__ import annotations

import math

import numpy as np
import pytest

from stride.controller import Controller
from stride.link import catalogue as cat
from stride.sim.session import scenario_session

STANDING = 2
ERR_STRENGTH = 1 << 4


def standing(core, **params) -> Controller:
    c = Controller(core)
    for k, v in params.items():
        c.set_param(k, v)
    c.torque(True)
    c.stand()
    for _ in range(4000):
        c.tick()
        if c.row()["mode"] == STANDING:
            break
    assert c.row()["mode"] == STANDING
    c.tick(40)
    return c


def test_balance_leans_into_a_declared_push(ref_robot, ref_core):
    leans_into_push(ref_robot, ref_core)


def test_balance_leans_into_a_declared_push_on_variant_models(variant):
    leans_into_push(*variant)


def leans_into_push(robot, core):
    c = standing(core)
    f = 0.04 * robot.total_mass * 9.81
    c.force(0, robot.torso_body, (0.0, f, 0.0))
    c.tick(1)
    b0 = c.row()["bx"]       # the push moves the needed ZMP downwind: b_x = dy F_z > 0
    assert b0 > 0.2 * f * 0.1
    c.tick(int(6.0 * robot.gait["control_rate_hz"]))
    d = c.row()
    assert d["com_y"] < -0.002, d            # the centre of mass moved into the push (-y)
    assert d["pelvis_y"] < 0.0
    assert abs(d["bx"]) < 0.2 * b0, (b0, d["bx"])
    H = -core.leg_fk(0, np.zeros(6))[1][2]
    assert abs(d["pelvis_y"]) <= 0.10 * H / 0.9 + 1e-6   # the paper's 10 cm, scaled to the leg


def test_balance_off_leaves_the_pose(ref_robot, ref_core):
    c = standing(ref_core, alpha=0.0, beta=0.0)
    c.force(0, ref_robot.torso_body, (0.0, 1.5, 0.0))
    c.tick(400)
    d = c.row()
    assert d["pelvis_x"] == d["pelvis_y"] == d["torso_roll"] == d["torso_pitch"] == 0.0
    assert abs(d["zmp_err_y"]) > 0.005


def test_balance_torso_takes_what_the_pelvis_limit_leaves(ref_robot, ref_core):
    c = standing(ref_core, beta=4.0)
    c.force(0, ref_robot.torso_body, (0.0, 0.25 * ref_robot.total_mass * 9.81, 0.0))
    c.tick(1200)
    d = c.row()
    H = -ref_core.leg_fk(0, np.zeros(6))[1][2]
    assert d["pelvis_y"] == pytest.approx(-0.10 * H / 0.9, abs=1e-5)   # at the limit
    assert abs(d["torso_roll"]) > 0.02                                  # the rest went to the torso


def walk(c: Controller, robot, distance: float, max_ticks: int = 20000) -> list[dict]:
    c.walk_to(distance, 0.0, 0.0)
    ends, last = [], -1.0
    for _ in range(max_ticks):
        c.tick()
        d = c.row()
        if d["steps_ended"] != last:
            last = d["steps_ended"]
            ends.append(d)
        if d["mode"] == STANDING and d["steps"] > 0 and len(ends) > 2 and c.row()["steps_ended"] == last:
            if d["base_x"] >= distance - 0.05 or d["gave_up"]:
                break
    return ends


def test_comfort_shortens_steps_under_a_heavy_backpack_and_relaxes_after(ref_robot, ref_core):
    c = standing(ref_core)
    m = 0.45 * ref_robot.total_mass
    c.load(0, ref_robot.torso_body, m, (-0.05, 0.0, 0.08))
    L = ref_robot.gait["step_length"]
    ends = walk(c, ref_robot, 12 * L)
    first = [e for e in ends[1:4]]
    assert any(e["last_viol"] > 0 for e in first), "the load should overload some joint at first"
    scale = [e["len_scale"] for e in ends]
    dz = [e["dz"] for e in ends]
    assert min(scale) < 0.9 and max(dz) > 0.0                   # shorter steps, higher pelvis
    assert all(b <= a + 1e-6 for a, b in zip(scale[:5], scale[1:6]))   # never longer while violating
    assert ends[-1]["step_length"] < 0.9 * L
    assert not ends[-1]["gave_up"]
    # the load goes away: back towards the user's step, step by step
    c.load(0, 0, 0.0, attach=False)
    more = walk(c, ref_robot, ends[-1]["base_x"] + 14 * L)
    assert more[-1]["len_scale"] > min(scale) + 0.1, [e["len_scale"] for e in more]
    assert more[-1]["dz"] < max(dz)


def test_comfort_stops_in_double_stance_when_the_load_is_beyond_the_servos(ref_robot, ref_core):
    c = standing(ref_core)
    c.load(0, ref_robot.torso_body, 2.0 * ref_robot.total_mass, (-0.05, 0.0, 0.08))
    L = ref_robot.gait["step_length"]
    ends = walk(c, ref_robot, 30 * L)
    d = c.row()
    assert d["gave_up"] == 1
    assert int(d["errors"]) & ERR_STRENGTH
    assert d["mode"] == STANDING                                   # stopped, feet side by side
    assert d["base_x"] < 25 * L                                    # well short of the goal


# ---- in MuJoCo, with the real firmware -----------------------------------------------------

def run(name, robot, extra=()):
    with scenario_session(name, robot) as s:
        s.lines = s.lines[:2] + list(extra) + s.lines[2:]
        out = s.run()
        rows = list(s.telemetry.rows)
    return out, rows


def test_wind_falls_without_balance_control_and_walks_with_it(ref_robot):
    off, _ = run("wind", ref_robot, ["param alpha 0", "param beta 0"])
    on, rows = run("wind", ref_robot)
    assert off["fell"], off
    assert not on["fell"], on
    assert on["steps_completed"] == on["steps_requested"] == 12, on
    corr = [s for _, n, s in rows if n == "BalanceCorr"]
    assert corr and min(s["pelvis_y"] for s in corr) < -0.003    # leaning into the wind (+y push)


def test_backpack_walk_reports_comfort_each_step(ref_robot):
    out, rows = run("load-30", ref_robot)
    assert not out["fell"], out
    assert out["steps_completed"] == out["steps_requested"] > 0, out
    assert out["zmp_inside_ratio"] >= 0.95, out
    comfort = [s for _, n, s in rows if n == "Comfort"]
    done = [s for _, n, s in rows if n == "FootprintDone" and int(s["outcome"]) == 0]
    assert len(comfort) >= len(done)
    L = ref_robot.gait["step_length"]
    W = ref_robot.gait["step_width"]
    # the first steps overload the ankle and hip roll joints: comfort narrows the steps (or
    # shortens them, for pitch joints) and the violations shrink step by step
    assert any(s["violations"] > 0 for s in comfort[:4])
    assert min(s["step_length"] for s in comfort) < L - 0.001 or min(s["lateral_width"] for s in comfort) < W - 0.001
    assert max(s["violations"] for s in comfort[-3:]) < max(s["violations"] for s in comfort[:4])
    assert all(math.isfinite(s["pelvis_height"]) and s["pelvis_height"] > 0 for s in comfort)
    assert cat.message("Comfort") is not None
