"""The MuJoCo world built from a robot description: servos hold a standing pose without
falling, the feet carry the robot's weight, and the measured centre of pressure lies under
the centre of mass (a referee check of the world itself, before any firmware drives it)."""

from __future__ import annotations

import numpy as np
import pytest

from stride.commands.demo import standing_pose
from stride.sim.world import SimWorld


def stand(robot, core, seconds=1.5):
    q, _ = standing_pose(robot, core, robot.gait["pelvis_height"])
    w = SimWorld(robot)
    w.reset(q)
    for _ in range(int(seconds / 0.005)):
        w.set_targets(q)
        w.step(0.005)
    return w, q


def test_reference_robot_stands_on_its_soles(ref_robot, ref_core):
    w, q = stand(ref_robot, ref_core)
    assert not w.fallen()
    assert abs(w.pelvis_height() - w.standing_height) < 0.01
    feet = w.foot_contacts()
    assert all(f.in_contact for f in feet)
    total = sum(f.force[2] for f in feet)
    assert total == pytest.approx(ref_robot.total_mass * 9.81, rel=0.02)
    # centre of pressure of both feet together under the centre of mass
    cop = sum(f.cop * f.force[2] for f in feet) / total
    com = w.data.subtree_com[w.root_body][:2]
    assert np.linalg.norm(cop - com) < 0.005
    # the sim's servos hold the pose: joint errors small
    assert np.abs(w.joint_positions() - q).max() < 0.05


def test_variant_stands_and_pushed_robot_falls(variant):
    robot, core = variant
    w, q = stand(robot, core, seconds=1.0)
    assert not w.fallen()
    # a hard shove on the pelvis topples it: the fall detector sees it
    w.apply_force(robot.bodies[0].name, [0.0, 40.0 * robot.total_mass, 0.0])
    for _ in range(40):
        w.set_targets(q)
        w.step(0.005)
    w.clear_forces()
    for _ in range(300):
        w.set_targets(q)
        w.step(0.005)
    assert w.fallen()


def test_referee_float_paths_equal_the_world_arrays(ref_robot, ref_core):
    """foot_loads / sole_xy_yaw / sole_corners (the referee's per-tick floats) give what
    foot_contacts / sole_pose / sole_rectangle give, through standing, a foot lifting off
    and a fall."""
    w, q = stand(ref_robot, ref_core, seconds=0.3)
    w.apply_force(ref_robot.bodies[0].name, [0.0, 25.0 * ref_robot.total_mass, 0.0])
    seen = set()
    for k in range(300):
        if k == 30:
            w.clear_forces()
        w.set_targets(q)
        w.step(0.005)
        fz, cop = w.foot_loads()
        for side, f in enumerate(w.foot_contacts()):
            assert fz[side] == pytest.approx(f.force[2], rel=1e-9, abs=1e-9)
            assert (cop[side] is None) == (f.cop is None)
            if f.cop is not None:
                assert cop[side] == pytest.approx(tuple(f.cop), abs=1e-9)
            seen.add((side, f.in_contact))
            p, yaw = w.sole_pose(side)
            assert w.sole_xy_yaw(side) == pytest.approx((*p, yaw), abs=1e-12)
            assert np.array(w.sole_corners(side)) == pytest.approx(w.sole_rectangle(side), abs=1e-12)
    assert {(0, True), (0, False), (1, True)} <= seen  # both loaded and airborne feet were compared


def test_polygon_margin_is_the_signed_distance_to_the_border():
    from stride.sim.referee import polygon_margin

    sole = [(0.05, 0.03), (-0.05, 0.03), (-0.05, -0.03), (0.05, -0.03)]   # 10 x 6 cm
    for poly in (sole, sole[::-1]):                                         # either way round
        assert polygon_margin((0.0, 0.0), poly) == pytest.approx(0.03)
        assert polygon_margin((0.04, 0.0), poly) == pytest.approx(0.01)
        assert polygon_margin((0.05, 0.01), poly) == pytest.approx(0.0, abs=1e-12)   # on the toe edge
        assert polygon_margin((0.0, -0.035), poly) == pytest.approx(-0.005)          # outside
