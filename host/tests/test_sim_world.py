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


def test_physics_step_of_a_tick_matches_one_millisecond_steps(ref_robot):
    """The world steps its physics at 2.5 ms (two steps a 5 ms tick: sim/world.py
    physics_timestep) for speed. A real walk's servo targets and torque limits, recorded per
    tick from the firmware walking `straight`, replayed open loop at 2.5 ms and at 1 ms: the
    two stay together over the whole walk (an integration error would grow and show)."""
    import mujoco

    from stride.sim import scenarios
    from stride.sim.session import scenario_session
    from stride.sim.world import physics_timestep

    assert physics_timestep(0.005) == 0.0025
    assert physics_timestep(0.004) == 0.002 and physics_timestep(0.01) == 0.0025 and physics_timestep(0.001) == 0.001
    inputs = []
    with scenario_session("straight", ref_robot) as s:
        w, step = s.world, s.world.step

        def recorded(dt):
            step(dt)
            inputs.append((w.data.ctrl.copy(), w.model.actuator_forcerange.copy()))
        w.step = recorded
        assert not s.run()["fell"]
    assert w.model.opt.timestep == 0.0025

    def replay(timestep):
        world = SimWorld(ref_robot, timestep=timestep,
                         extra_bodies=scenarios.world_loads(scenarios.script("straight", ref_robot)))
        world.reset(np.array([j.q_rest for j in ref_robot.joints]))
        m, d = world.model, world.data
        rows = []
        for ctrl, forcerange in inputs:
            d.ctrl[:], m.actuator_forcerange[:] = ctrl, forcerange
            mujoco.mj_step(m, d, nstep=int(round(0.005 / timestep)))
            rows.append(np.r_[d.qpos[:3], world.joint_positions(), world.joint_torques(), world.foot_loads()[0]])
        return np.array(rows)

    fine, coarse = replay(0.001), replay(0.0025)
    n = len(ref_robot.joints)
    err = np.abs(coarse - fine)
    assert len(inputs) > 2000 and fine[-1, 0] > 0.4          # it walked (pelvis x, m)
    assert err[:, :3].max() < 0.002                           # pelvis within 2 mm
    assert np.degrees(err[:, 3:3 + n].max()) < 0.3            # joints within 0.3 degree
    rms = lambda a: float(np.sqrt((a ** 2).mean()))  # noqa: E731
    assert rms(err[:, 3 + n:3 + 2 * n]) < 0.1 * rms(fine[:, 3 + n:3 + 2 * n])   # servo torques
    assert rms(err[:, -2:]) < 0.03 * rms(fine[:, -2:])                         # foot normal forces


def test_polygon_margin_is_the_signed_distance_to_the_border():
    from stride.sim.referee import polygon_margin

    sole = [(0.05, 0.03), (-0.05, 0.03), (-0.05, -0.03), (0.05, -0.03)]   # 10 x 6 cm
    for poly in (sole, sole[::-1]):                                         # either way round
        assert polygon_margin((0.0, 0.0), poly) == pytest.approx(0.03)
        assert polygon_margin((0.04, 0.0), poly) == pytest.approx(0.01)
        assert polygon_margin((0.05, 0.01), poly) == pytest.approx(0.0, abs=1e-12)   # on the toe edge
        assert polygon_margin((0.0, -0.035), poly) == pytest.approx(-0.005)          # outside
