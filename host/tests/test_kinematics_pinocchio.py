"""The firmware's kinematics (through the Python binding) against Pinocchio loading the
same URDF: FK of every link and the whole-body centre of mass on 1,000 random
configurations, and the leg IK round trips, on the reference robot and on variants."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from stride.core import CoreModel


def pin_model(robot):
    model = pin.buildModelFromUrdf(str(robot.path / robot.raw["urdf"]), pin.JointModelFreeFlyer())
    return model, model.createData()


def random_state(robot, rng):
    q = np.array([rng.uniform(j.body.joint.lower, j.body.joint.upper) for j in robot.joints])
    quat = rng.normal(size=4)
    quat /= np.linalg.norm(quat)
    return q, quat, rng.uniform(-1.0, 1.0, 3)


def check_fk(robot, core: CoreModel, n: int, seed: int) -> None:
    model, data = pin_model(robot)
    rng = np.random.default_rng(seed)
    idx_q = [model.joints[model.getJointId(j.name)].idx_q for j in robot.joints]
    jid = [model.getJointId(j.name) for j in robot.joints]
    worst_p = worst_R = worst_c = 0.0
    for _ in range(n):
        q, quat, base_p = random_state(robot, rng)
        qp = np.zeros(model.nq)
        qp[:3] = base_p
        qp[3:7] = [quat[1], quat[2], quat[3], quat[0]]   # Pinocchio: x y z w
        qp[idx_q] = q
        pin.forwardKinematics(model, data, qp)
        com_ref = pin.centerOfMass(model, data, qp)
        R_base = pin.Quaternion(*quat).toRotationMatrix()  # w x y z
        bodies, com, _ = core.fk(R_base, base_p, q)
        for i, k in enumerate(jid):
            M = data.oMi[k]
            worst_p = max(worst_p, np.abs(M.translation - bodies[i + 1][1]).max())
            worst_R = max(worst_R, np.abs(M.rotation - bodies[i + 1][0]).max())
        worst_c = max(worst_c, np.abs(com_ref - com).max())
    assert worst_p < 1e-5, f"link position differs from Pinocchio by {worst_p:.2e} m"
    assert worst_R < 1e-5, f"link rotation differs from Pinocchio by {worst_R:.2e}"
    assert worst_c < 1e-5, f"centre of mass differs from Pinocchio by {worst_c:.2e} m"
    assert abs(core.total_mass - pin.computeTotalMass(model)) < 1e-5


def test_fk_and_com_match_pinocchio_reference(ref_robot, ref_core):
    check_fk(ref_robot, ref_core, 1000, seed=1)


def test_fk_and_com_match_pinocchio_variants(variant):
    robot, core = variant
    check_fk(robot, core, 200, seed=2)


def rot_err(Ra: np.ndarray, Rb: np.ndarray) -> float:
    return float(np.linalg.norm(pin.log3(Ra @ Rb.T)))


def check_ik(robot, core: CoreModel, n: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    limits = [[(robot.joints[j].body.joint.lower, robot.joints[j].body.joint.upper) for j in leg] for leg in core.legs]
    knee_sign = [np.sign(sum(lim[3])) for lim in limits]   # the knee bends towards its larger limit
    worst_p = worst_R = worst_q = 0.0
    checked_q = 0
    for it in range(n):
        side = it % 2
        q6 = np.array([rng.uniform(lo, hi) for lo, hi in limits[side]])
        R, p = core.leg_fk(side, q6)
        status, sol = core.leg_ik(side, R, p)
        assert status == "ok", f"reachable target (from q={q6.round(3)}) reported {status}"
        R2, p2 = core.leg_fk(side, sol)
        worst_p = max(worst_p, np.abs(p2 - p).max())
        worst_R = max(worst_R, rot_err(R2, R))
        for k, (lo, hi) in enumerate(limits[side]):
            assert lo - 1e-6 <= sol[k] <= hi + 1e-6, f"joint {k} target {sol[k]} outside [{lo}, {hi}]"
        # away from the singular straight knee (and the wrist-like ankle/hip alignments),
        # the solution is the configuration the target came from
        if knee_sign[side] * q6[3] > 0.25 and abs(q6[1]) < 1.2 and abs(q6[5]) < 1.2:
            worst_q = max(worst_q, np.abs(sol - q6).max())
            checked_q += 1
    assert worst_p < 1e-5, f"FK(IK(T)) position error {worst_p:.2e} m"
    assert worst_R < 1e-4, f"FK(IK(T)) rotation error {worst_R:.2e} rad"
    assert checked_q > n // 3
    assert worst_q < 1e-4, f"IK(FK(q)) differs from q by {worst_q:.2e} rad"


def test_leg_ik_round_trips_reference(ref_robot, ref_core):
    check_ik(ref_robot, ref_core, 2000, seed=3)


def test_leg_ik_round_trips_variants(variant):
    robot, core = variant
    check_ik(robot, core, 600, seed=4)


def test_unreachable_targets_are_flagged(ref_core):
    R, p = ref_core.leg_fk(0, np.zeros(6))
    for dz in (-0.01, -0.1, -1.0):
        status, sol = ref_core.leg_ik(0, R, p + np.array([0.0, 0.0, dz]))
        assert status == "unreachable" and sol is None
    status, sol = ref_core.leg_ik(1, R, p + np.array([0.5, 0.0, 0.0]))
    assert status == "unreachable"
    status, _ = ref_core.leg_ik(0, R, np.array([np.nan, 0.0, 0.0]))
    assert status == "bad_input"


def test_random_targets_never_return_garbage(ref_core):
    """Arbitrary poses near the leg: either an accurate in-limit solution or a reason."""
    rng = np.random.default_rng(5)
    R0, p0 = ref_core.leg_fk(0, np.zeros(6))
    reasons = set()
    for _ in range(1000):
        p = p0 + rng.uniform(-0.15, 0.15, 3)
        R = pin.exp3(rng.normal(scale=0.8, size=3)) @ R0
        status, sol = ref_core.leg_ik(0, R, p)
        reasons.add(status)
        if status == "ok":
            R2, p2 = ref_core.leg_fk(0, sol)
            assert np.abs(p2 - p).max() < 1e-5 and rot_err(R2, R) < 1e-4
        else:
            assert sol is None
    assert "ok" in reasons and "unreachable" in reasons
