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
