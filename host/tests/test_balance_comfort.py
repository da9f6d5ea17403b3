"""Balance and comfort control (firmware/core/stride_balance, stride_comfort), run through the
board's own control tick (stride.controller binds stride_controller) and, end to end, in the
MuJoCo simulation with the real firmware:
- balance: a declared push is answered by moving the centre of mass into it until the ZMP the
  motion needs is back on the planned one, inside the pelvis limits; alpha = beta = 0 leaves
  the pose alone; in MuJoCo the 45 % backpack knocks the robot over without balance control
  and not with it;
- comfort: a heavy backpack makes violations that shorten the step and raise the pelvis step by
  step, which relax back once the load is gone; a load beyond the servos stops the walk in double
  stance with the strength error bit."""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest

from stride.controller import Controller, ControllerError
from stride.link import catalogue as cat
from stride.sim.scenarios import backpack_position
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


def test_a_push_on_a_forearm_reaches_its_joints_mid_walk(ref_robot, ref_core):
    """A force on a body the tick otherwise leaves unposed (a forearm: the arms need only their
    joints' cos and sin, stride_dyn_kin_need) acts, from the next tick of a walk, on the joints
    between it and the pelvis, and on no joint of the other arm."""
    twins = [standing(ref_core, strength_scale=0.85) for _ in range(2)]
    for c in twins:
        c.walk_to(1.0, 0.0, 0.0)
        c.tick(60)
    assert all(c.row()["mode"] == 3 for c in twins)  # walking
    names = ref_robot.joint_names
    elbow, shoulder, other = (names.index(n) for n in ("r_elbow", "r_shoulder_pitch", "l_elbow"))
    twins[1].force(0, elbow + 1, (5.0, 0.0, 0.0), point=(0.0, 0.0, -0.05))
    for c in twins:
        c.tick(1)
    d = twins[1].row()["tau"] - twins[0].row()["tau"]
    assert abs(d[elbow]) > 0.02 and abs(d[shoulder]) > 0.02, d
    assert d[other] == 0.0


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
    # it holds that bend while the push lasts, and straightens once the push is gone
    c.tick(400)
    assert c.row()["torso_roll"] == pytest.approx(d["torso_roll"], abs=0.01)
    c.force(0, ref_robot.torso_body, (0.0, 0.0, 0.0), set=False)
    c.tick(1200)
    assert abs(c.row()["torso_roll"]) < 0.2 * abs(d["torso_roll"]) and abs(c.row()["pelvis_y"]) < 0.005, c.row()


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


def test_comfort_adapts_to_a_heavy_backpack_and_relaxes_after(ref_robot, ref_core):
    """The board's own tick with a 45 % backpack, walking comfortably (the default
    strength_scale 0.9): the first steps overload joints; comfort shortens the next steps and
    raises the pelvis (and narrows them for roll joints); once the load is gone the user's
    values come back. At the servos' full continuous strength the same walk overloads
    nothing, so comfort leaves it alone."""
    full = standing(ref_core, strength_scale=1.0)
    full.load(0, ref_robot.torso_body, 0.45 * ref_robot.total_mass, backpack_position(ref_robot))
    full.tick(20)
    L, W = ref_robot.gait["step_length"], ref_robot.gait["step_width"]
    H0 = ref_robot.gait["pelvis_height"]
    ends = walk(full, ref_robot, 12 * L)
    assert all(e["last_viol"] == 0 for e in ends) and ends[-1]["step_length"] == pytest.approx(L), ends[-1]
    c = standing(ref_core)
    m = 0.45 * ref_robot.total_mass
    c.load(0, ref_robot.torso_body, m, backpack_position(ref_robot))
    ends = walk(c, ref_robot, 12 * L)
    assert any(e["last_viol"] > 0 for e in ends[1:4]), "the load should overload some joint at first"
    last = ends[-1]
    assert last["step_length"] < L - 1e-4 and last["pelvis_height"] > H0 + 1e-4 and last["width"] < W - 1e-4, last
    assert not last["gave_up"]
    # the load goes away: back to the user's step, step by step
    c.load(0, 0, 0.0, attach=False)
    c.tick(20)
    more = walk(c, ref_robot, ends[-1]["base_x"] + 14 * L)
    last = more[-1]
    assert last["width"] == pytest.approx(W, abs=5e-4)
    assert last["step_length"] == pytest.approx(L, abs=5e-4)
    assert last["pelvis_height"] == pytest.approx(H0, abs=5e-4)


def test_comfort_clears_the_backpack_walk_like_the_papers_figure_7(ref_robot, ref_core):
    """Walking comfortably (the defaults) with the 45 % backpack: the first steps overload the
    stance hip roll (the motion, and the pose held still); comfort shortens the step, raises
    the pelvis (a straighter knee), narrows the step, leans the trunk over the stance hip and
    sways the pelvis further over the stance foot, and from the sixth step on no step
    violates, the walk's stopping step included."""
    c = standing(ref_core)
    c.load(0, ref_robot.torso_body, 0.45 * ref_robot.total_mass, backpack_position(ref_robot))
    c.tick(20)
    L, H0 = ref_robot.gait["step_length"], ref_robot.gait["pelvis_height"]
    ends = walk(c, ref_robot, 12 * L)
    viol = [e["last_viol"] for e in ends[1:]]          # ends[k] closes step k (ends[0]: the walk began)
    assert viol[0] > 0 and len(viol) > 8, viol
    assert all(v == 0 for v in viol[5:]), viol
    last = ends[-1]
    assert last["step_length"] <= 0.85 * L and last["pelvis_height"] >= H0 + 0.002, last
    assert 0.0 < last["lean"] <= 0.08 and not last["gave_up"]
    assert 1.0 < last["sway_scale"] <= 1.12 + 1e-6, last["sway_scale"]


def test_a_pose_that_could_not_be_held_still_is_a_violation(ref_robot, ref_core):
    """The strength check counts the motion's torque against the strength at its speed and,
    as the paper's static bar, the same pose held still against the strength at rest: with a
    backpack the stance hip roll of a comfortable walk's single support is relieved by the
    swing's dynamics, but the held pose is over, and that violates."""
    c = standing(ref_core)
    c.load(0, ref_robot.torso_body, 0.45 * ref_robot.total_mass, backpack_position(ref_robot))
    c.tick(20)
    c.walk_to(12 * ref_robot.gait["step_length"], 0.0, 0.0)
    held_only = 0
    for _ in range(3000):
        c.tick()
        d = c.row()
        if d["mode"] != 3 or d["steps_ended"] > 2:
            continue
        tau, ts = d["tau"], d["tau_static"]
        over_motion = np.abs(tau) > np.where(tau >= 0, d["avail_pos"], d["avail_neg"])
        if d["nviol"] > 0 and not over_motion.any():
            held_only += 1
            j = int(d["worst_joint"])
            assert abs(ts[j]) > abs(tau[j]), (j, ts[j], tau[j])
    assert held_only > 10


def test_the_sway_is_sized_for_the_declared_load(ref_robot, ref_core):
    """A declared load changes how much of the centre of mass moves with the pelvis (a
    backpack on the torso moves with it), so the gait sizes its sideways sway for the loaded
    body from the next step it plans; taking the load off gives the bare body's sizing back."""
    c = standing(ref_core)
    bare = c.row()["com_share"]
    assert 0.5 < bare < 1.5, bare
    last = bare
    for share in (0.15, 0.45):   # the reference robot: 0.80 bare, 0.83 and 0.86 loaded
        c.load(0, ref_robot.torso_body, share * ref_robot.total_mass, backpack_position(ref_robot))
        loaded = c.row()["com_share"]
        assert loaded > last + 0.01, (share, last, loaded)
        last = loaded
    c.load(0, ref_robot.torso_body, 0.0, attach=False)
    assert c.row()["com_share"] == pytest.approx(bare, abs=1e-6)


def test_a_load_is_judged_before_the_next_tick(ref_robot, ref_core):
    """A walk asked for right after a load is declared (no tick in between, as when both
    commands come in one link read) is checked against that load."""
    c = standing(ref_core)
    c.load(0, ref_robot.torso_body, 0.6 * ref_robot.total_mass, backpack_position(ref_robot))
    assert c.row()["overload"] > 0.9
    with pytest.raises(ControllerError, match="code 7"):            # STRIDE_CTL_OVERLOADED
        c.walk_to(0.5, 0.0, 0.0)
    c.load(0, 0, 0.0, attach=False)
    assert c.row()["overload"] < 0.7
    c.walk_to(0.5, 0.0, 0.0)


WALKING = 3


def first_step_tick(c: Controller, max_ticks: int = 2000) -> tuple[int, list[dict]]:
    rows = []
    for k in range(max_ticks):
        c.tick()
        rows.append(c.row())
        if rows[-1]["mode"] == WALKING:
            return k, rows
    raise AssertionError("the walk never began")


def test_a_walk_reads_as_walking_from_the_tick_it_is_taken(ref_robot, ref_core):
    """While the planner lays the first footprints down (and, with a new load, while the
    first step waits for balance), the board already reads walking, though no step has
    begun: standing with an empty queue then only ever means nothing is left to do, which is
    what a host waits for (a QEMU run of carry-arc ended before its first step when a
    heartbeat fell in that gap). A stop then, and the walk's end, read standing again."""
    STANDING = 2
    for load in (False, True):
        c = standing(ref_core)
        if load:
            c.load(0, ref_robot.torso_body, 0.1 * ref_robot.total_mass, backpack_position(ref_robot))
        assert c.row()["state"] == STANDING
        c.walk_to(0.12, 0.0, 0.0)
        k, rows = first_step_tick(c)
        assert k >= 5, k                                        # the gap: planning (and settling)
        assert [r["state"] for r in rows] == [WALKING] * len(rows), [r["state"] for r in rows]
        for _ in range(3000):
            c.tick()
            if c.row()["state"] == STANDING:
                break
        assert c.row()["state"] == STANDING and c.row()["mode"] == STANDING and c.row()["steps"] > 0
    c = standing(ref_core)
    c.walk_to(0.3, 0.0, 0.0)
    c.tick(2)
    assert c.row()["state"] == WALKING and c.row()["mode"] == STANDING
    c.stop()
    c.tick(2)
    assert c.row()["state"] == STANDING


def test_a_walk_waits_for_balance_to_settle_on_a_new_load(ref_robot, ref_core):
    """A walk asked for right after the 45 % backpack is declared begins only once balance has
    moved the body onto it: the ZMP error balance acts on within 30 % of the sole's half
    length. Without a load, or with balance control off, nothing waits; for a load balance can
    never cancel (a push beyond the pelvis and torso limits), at most 3 s."""
    half = 0.5 * max(ref_robot.soles["left"].length, ref_robot.soles["left"].width)
    c = standing(ref_core)
    c.walk_to(0.3, 0.0, 0.0)
    k_bare, rows = first_step_tick(c)
    assert not any(r["hold_start"] for r in rows), k_bare            # only planning and the checks ahead

    c = standing(ref_core)
    c.load(0, ref_robot.torso_body, 0.45 * ref_robot.total_mass, backpack_position(ref_robot))
    c.walk_to(0.3, 0.0, 0.0)
    k, rows = first_step_tick(c)
    assert k_bare + 20 < k < 600, (k_bare, k)                         # 0.1 s .. 3 s at 200 Hz
    assert rows[0]["settle_err"] > 0.3 * half and rows[0]["hold_start"] == 1, rows[0]
    assert rows[-2]["settle_err"] <= 0.3 * half + 1e-6, rows[-2]
    assert rows[-1]["pelvis_x"] > 0.01                                # leaning into the backpack
    assert rows[-1]["torso_pitch"] > 0.05

    # balance control off: nothing would move, so nothing waits
    c = standing(ref_core, alpha=0.0, beta=0.0)
    c.load(0, ref_robot.torso_body, 0.45 * ref_robot.total_mass, backpack_position(ref_robot))
    c.walk_to(0.3, 0.0, 0.0)
    k_off, rows = first_step_tick(c)
    assert k_off <= k_bare + 1 and not any(r["hold_start"] for r in rows), (k_bare, k_off)

    c = standing(ref_core)
    w = ref_robot.total_mass * 9.81
    # 13 % of the weight, forwards: beyond what the pelvis and the torso's lean back can cancel
    # standing (14 % is more than the ankles can hold: refused as overloaded)
    c.force(0, ref_robot.torso_body, (0.13 * w, 0.0, 0.0))
    c.walk_to(0.3, 0.0, 0.0)
    k, rows = first_step_tick(c)
    assert all(r["settle_err"] > 0.3 * half for r in rows[:-1])
    assert rows[-1]["pelvis_x"] < -0.015 and rows[-1]["torso_pitch"] < -0.3     # leaning back into it
    assert 595 <= k <= 600 + k_bare, (k_bare, k)


def test_comfort_stops_in_double_stance_when_the_load_is_beyond_the_servos(ref_robot, ref_core):
    """Four times the robot's mass, the pre-walk check raised out of the way (overload_limit
    10): comfort reaches its limits with the servos near stall and stops the walk."""
    c = standing(ref_core, overload_limit=10.0)
    c.load(0, ref_robot.torso_body, 4.0 * ref_robot.total_mass, backpack_position(ref_robot))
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


@pytest.mark.parametrize("name", ["load-30", "load-45"])
def test_balance_control_keeps_the_loaded_robot_up(name, ref_robot):
    """Issue 7's claim: the backpack 5 cm behind the torso (load-30; load-45 too). With
    balance control switched off (alpha = beta = 0) the robot falls, or its measured ZMP
    leaves the sole for more than 20 % of single support; with it, it walks every step with
    the ZMP inside for at least 95 %. (`wind` alone no longer falls without it since each
    foot's double-stance share acts under its own sole: test_wind_is_met_by_leaning_into_it;
    nor does `carry`, the box in a lighter wind, since the sway is sized for the loaded body:
    docs/balance-comfort.md.)"""
    off, _ = run(name, ref_robot, ["param alpha 0", "param beta 0"])
    on, rows = run(name, ref_robot)
    assert off["fell"] or off["zmp_inside_ratio"] < 0.8, off
    assert not on["fell"], on
    assert on["steps_completed"] == on["steps_requested"] > 0, on
    assert on["zmp_inside_ratio"] >= 0.95, on
    # it walks leaning into the backpack: pelvis forward and torso bent forward
    corr = [s for _, n, s in rows if n == "BalanceCorr"]
    assert corr and corr[-1]["pelvis_x"] > 0.01 and corr[-1]["torso_pitch"] > 0.1, corr[-1]


def test_stride_sim_switches_balance_off_and_sets_parameters(capsys):
    """`stride sim --no-balance` is the run the balance claims compare against: the 45 %
    backpack falls without balance control, from the command line. Bad --param values are
    refused before anything runs, naming the parameter and what is wrong."""
    from stride.cli import main as stride_main

    assert stride_main(["sim", "--scenario", "load-45", "--no-balance", "--param", "strength_scale=1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["fell"] and out["zmp_inside_ratio"] < 0.9, out
    for bad, pattern in ((["--param", "alfa=1"], r"unknown parameter 'alfa'"),
                         (["--param", "alpha=99"], r"alpha: 99 is outside \[0, 50\]"),
                         (["--param", "alpha"], r"'alpha': expected NAME=VALUE"),
                         (["--param", "beta=fast"], r"beta: 'fast' is not a number"),
                         (["--no-comfort", "--realtime"], r"apply to lockstep runs")):
        assert stride_main(["sim", "--scenario", "straight", *bad]) == 2, bad
        captured = capsys.readouterr()
        assert re.search(pattern, captured.err), (bad, captured.err)
        assert captured.out == "", bad


def test_comfort_clears_the_backpack_walk_in_mujoco_like_figure_7(ref_robot):
    """The same in MuJoCo with the real firmware and the scenario's defaults (walking
    comfortably): with the 45 % backpack the first steps violate, none does from the sixth
    step to the end (the stopping step included), the steps get visibly shorter and the knee
    straighter (a higher pelvis), and the robot does not fall."""
    out, rows = run("load-45", ref_robot)
    assert not out["fell"] and out["steps_completed"] == out["steps_requested"] > 5, out
    v = out["violation_steps"]
    assert v and min(v) == 1 and max(v) <= 5, out
    # the same per step in the summary (figure 7 as data): the first step's violations
    # changed the steps after the next one (that one was planned and checked during the first)
    steps = {c["step"]: c for c in out["comfort_steps"]}
    L, H0, W = ref_robot.gait["step_length"], ref_robot.gait["pelvis_height"], ref_robot.gait["step_width"]
    assert steps[1]["violations"] > 0 and steps[1]["step_length"] == pytest.approx(L), steps
    assert all(steps[k]["violations"] == 0 for k in range(6, out["steps_requested"] + 1) if k in steps), steps
    last = steps[max(steps)]
    assert last["step_length"] <= 0.85 * L and last["pelvis_height"] >= H0 + 0.002, last
    assert last["lateral_width"] < W - 0.002, last
    assert out["final"]["step_length"] == pytest.approx(last["step_length"]), out["final"]


def test_wind_is_met_by_leaning_into_it(ref_robot):
    out, rows = run("wind", ref_robot)
    corr = [s for _, n, s in rows if n == "BalanceCorr"]
    assert min(s["pelvis_y"] for s in corr) < -0.003               # the push is +y: lean to -y


def test_carry_walks_to_the_end(ref_robot):
    out, rows = run("carry", ref_robot)
    assert not out["fell"], out
    assert out["steps_completed"] == out["steps_requested"] == 12, out


def test_load_table_like_the_papers_figure_8(ref_robot):
    """load-15 .. load-60 each walk to the end, or stop safely standing with the reason; the
    heavier the backpack (behind the torso), the more the torso bends forward; each finished
    step reports comfort's parameters."""
    runs = {}
    for name in ("load-15", "load-30", "load-45", "load-60"):
        out, rows = run(name, ref_robot)
        runs[name] = out
        assert not out["fell"], out
        if out["refused"]:
            assert "overloaded" in out["refused"]["reason"] and out["final_state"] == "standing", out
            # the refusal names the servo that needs the most, and how much of its strength
            m = re.search(r"most loaded: (\w+), (\d+) % of its servo's strength", out["refused"]["reason"])
            legs = {j.name for j in ref_robot.joints if j.name.startswith(("l_", "r_")) and "sh" not in j.name
                    and "elbow" not in j.name}
            assert m and m.group(1) in legs and int(m.group(2)) > 90, out["refused"]
        else:
            assert out["steps_completed"] == out["steps_requested"] > 0, out
            comfort = [s for _, n, s in rows if n == "Comfort"]
            done = [s for _, n, s in rows if n == "FootprintDone" and int(s["outcome"]) == 0]
            assert len(comfort) >= len(done)
            assert all(math.isfinite(s["pelvis_height"]) and s["pelvis_height"] > 0 for s in comfort)
    walked = [runs[n] for n in ("load-15", "load-30", "load-45") if not runs[n]["refused"]]
    assert len(walked) == 3
    bends = [r["final"]["torso_bend"] for r in walked]
    assert bends[0] < bends[1] < bends[2], bends
    assert runs["load-45"]["final"]["step_length"] <= runs["load-15"]["final"]["step_length"]


def test_an_overloaded_refusal_names_the_joint():
    """The board's overloaded refusal carries the most loaded leg joint (index + 1, low byte)
    and its share of the servo's strength (percent, high byte); the client names the joint
    when it knows the robot's joints, else gives its index."""
    from stride.link import catalogue as cat
    from stride.link.client import LinkClient

    code = next(i for i in range(64) if cat.result_name(i) == "overloaded")
    detail = (135 << 8) | (7 + 1)
    names = [f"j{i}" for i in range(21)]
    assert LinkClient._field("WalkTo", code, detail, names) == "most loaded: j7, 135 % of its servo's strength on one foot"
    assert LinkClient._field("WalkTo", code, detail) == "most loaded: joint 7, 135 % of its servo's strength on one foot"
    assert LinkClient._field("WalkTo", code, 0, names) is None


@pytest.mark.parametrize("variant_name", ["short_no_arms", "knee_offset"])
def test_the_heaviest_backpack_never_topples_other_robots(variant_name, tmp_path_factory):
    """Figure 8's heaviest load on two other robots of the class, whose servos can carry it:
    they walk it to the end (or stop safely with the reason), never fall. With the sway sized
    for the bare body both fell sideways over the stance foot's outer edge."""
    from conftest import VARIANTS
    from model_variants import make_variant

    from stride.model import load_robot

    robot = load_robot(make_variant(tmp_path_factory.mktemp(variant_name), name=variant_name,
                                    **VARIANTS[variant_name]))
    out, _ = run("load-60", robot)
    assert not out["fell"], out
    if out["refused"]:
        assert out["final_state"] == "standing", out
    else:
        assert out["steps_completed"] == out["steps_requested"] > 0, out
        assert out["zmp_inside_ratio"] >= 0.9, out


def test_a_push_declared_mid_walk_acts_at_once_and_comfort_only_at_step_boundaries(ref_robot, ref_core):
    c = standing(ref_core)
    L = ref_robot.gait["step_length"]
    c.walk_to(10 * L, 0.0, 0.0)
    c.tick(150)
    before = c.row()
    assert before["mode"] == 3                                   # walking
    c.force(0, ref_robot.torso_body, (0.0, 0.05 * ref_robot.total_mass * 9.81, 0.0))
    c.load(1, ref_robot.torso_body, 0.45 * ref_robot.total_mass, backpack_position(ref_robot))
    seen, meta_changes = [], []
    last = (before["step_length"], before["width"], before["pelvis_height"], before["steps_ended"])
    for _ in range(300):
        c.tick()
        d = c.row()
        seen.append(d)
        now = (d["step_length"], d["width"], d["pelvis_height"], d["steps_ended"])
        if now[:3] != last[:3]:
            # decided when a step ended, in force from the first tick of the next one
            meta_changes.append(d["phase"] < 0.02 or d["mode"] != 3)
        last = now
    # balance: the correction moves within a tenth of a second of the push
    k = int(0.1 * ref_robot.gait["control_rate_hz"])
    assert abs(seen[k]["pelvis_y"] - before["pelvis_y"]) > 1e-4 or abs(seen[k]["pelvis_x"] - before["pelvis_x"]) > 1e-4
    # comfort: the next step's parameters change only as a step begins
    assert meta_changes and all(meta_changes)


def test_comfort_changes_never_force_a_whole_step_check_into_one_tick(ref_robot, ref_core):
    """Comfort changes the next step's parameters; the gait checks each step ahead a few
    samples a tick, so a change must come when a step begins, never late in one (else the
    check is unfinished when the step is due and one tick does it all: ~1.3 M instructions
    on the board, an overrun). Walking comfortably (the default), so that the backpack makes
    violations."""
    c = standing(ref_core)
    c.load(0, ref_robot.torso_body, 0.45 * ref_robot.total_mass, backpack_position(ref_robot))
    c.tick(20)
    s0, ik0 = c.row()["sync_checks"], c.row()["ik_solves"]
    ends = walk(c, ref_robot, 20 * ref_robot.gait["step_length"])
    d = c.row()
    assert any(e["last_viol"] > 0 for e in ends)                     # comfort had work to do
    assert d["sync_checks"] == s0
    assert d["ik_solves"] > ik0
