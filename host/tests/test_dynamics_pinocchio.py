"""The firmware's inverse dynamics against Pinocchio's rnea on the same URDF: 1,000 random
single-support states with the required ground wrench applied at the stance foot in
Pinocchio as an external force, with and without loads and external forces; the required
ground wrench and ZMP; static torque; the double-stance split; the stance-fixed root motion.
Tolerance: 1e-3 N.m or 1e-4 relative, whichever is larger."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from dyn_reference import REF_DIR, Model, make_variant, random_base, random_state, tol
from stride.dynamics import Payload


@pytest.fixture(scope="module")
def ref() -> Model:
    return Model(REF_DIR)


@pytest.fixture(scope="module")
def legs_only(tmp_path_factory) -> Model:
    return Model(make_variant(tmp_path_factory.mktemp("legs_only")))


def random_payload(m: Model, rng: np.random.Generator):
    """Two or three loads and two forces on random bodies: ours and Pinocchio's version
    (a copy of the model with the inertias added, and the forces as local pin.Force)."""
    pay = Payload(m.core)
    pm = m.pin.copy()
    loads = []
    for _ in range(rng.integers(2, 4)):
        body = int(rng.integers(0, m.n + 1))
        mass = float(rng.uniform(0.05, 1.5))
        pos = rng.uniform(-0.1, 0.1, 3)
        if rng.random() < 0.5:
            pay.attach(body, mass, pos)
            I = np.zeros((3, 3))
        else:
            size = rng.uniform(0.02, 0.15, 3)
            pay.attach_box(body, mass, pos, size)
            I = np.diag(mass / 12.0 * np.array([size[1] ** 2 + size[2] ** 2, size[0] ** 2 + size[2] ** 2,
                                                size[0] ** 2 + size[1] ** 2]))
        jid = m.body_jid(body)
        pm.inertias[jid] = pm.inertias[jid] + pin.Inertia(mass, pos, I)
        loads.append(body)
    forces = []
    for _ in range(2):
        body = int(rng.integers(0, m.n + 1))
        point = rng.uniform(-0.1, 0.1, 3)
        force = rng.uniform(-20, 20, 3)
        frame = "world" if rng.random() < 0.5 else "body"
        pay.force(body, point, force, frame)
        forces.append((body, point, force, frame))
    return pay, pm, forces


def pin_fext(m: Model, pdata, forces, R_of_body) -> list[pin.Force]:
    fext = [pin.Force.Zero() for _ in range(m.pin.njoints)]
    for body, point, force, frame in forces:
        jid = m.body_jid(body)
        f_local = R_of_body(jid).T @ force if frame == "world" else force
        fext[jid] = fext[jid] + pin.Force(f_local, np.cross(point, f_local))
    return fext


def hold_some_still(m: Model, qd: np.ndarray, qdd: np.ndarray, rng: np.random.Generator) -> None:
    """Zero speed and acceleration on a random half of the joints, or on all but the legs:
    a chain off the legs held still (an arm, or its end) is taken as one rigid body."""
    legs = set(m.core.legs[0]) | set(m.core.legs[1])
    held = [j for j in range(m.n) if j not in legs] if rng.random() < 0.5 else \
        [j for j in range(m.n) if rng.random() < 0.5]
    qd[held] = 0.0
    qdd[held] = 0.0


def check_single_support(m: Model, n_states: int, seed: int, with_payload: bool, still: bool = False) -> None:
    rng = np.random.default_rng(seed)
    worst = 0.0
    for k in range(n_states):
        R, p, q, qd, qdd = random_state(m, rng)
        if still:
            hold_some_still(m, qd, qdd, rng)
        side = k % 2
        support = "left" if side == 0 else "right"
        # half the states move the root consistently with the stance foot fixed
        base = m.dyn.base_from_stance(R, p, q, qd, qdd, side) if k % 4 < 2 else random_base(rng)
        pay, pm, forces = random_payload(m, rng) if with_payload else (None, m.pin, [])
        pd = pm.createData()
        qp, vp, ap = m.pin_state(R, p, q, qd, qdd, base)
        pin.forwardKinematics(pm, pd, qp)
        fext = pin_fext(m, pd, forces, lambda j: pd.oMi[j].rotation)
        tau_free = pin.rnea(pm, pd, qp, vp, ap, fext)
        ground = m.base_world_wrench(tau_free, R, p)
        M = pd.oMi[m.foot_jid[side]]
        fext[m.foot_jid[side]] = fext[m.foot_jid[side]] + M.actInv(pin.Force(ground[:3], ground[3:]))
        tau = pin.rnea(pm, pd, qp, vp, ap, fext)
        assert np.abs(tau[:6]).max() < 1e-9 * max(1.0, np.abs(ground).max()) + 1e-9  # the root is in balance
        ref_tau = tau[m.iv]
        res = m.dyn.tick(R, p, q, qd, qdd, base=base, support=support, payload=pay)
        err = np.abs(res.tau - ref_tau)
        assert np.all(err <= tol(ref_tau)), (k, m.names[int(np.argmax(err / tol(ref_tau)))], err.max())
        assert np.all(np.abs(res.ground - ground) <= tol(ground)), (k, res.ground, ground)
        worst = max(worst, float(err.max()))
        # the ZMP of the required wrench on the stance sole's plane
        h = m.sole_z(R, p, q, side)
        f, n = ground[:3], ground[3:]
        if f[2] > 1.0:
            zmp = np.array([(h * f[0] - n[1]) / f[2], (h * f[1] + n[0]) / f[2]])
            assert res.zmp_valid
            assert np.allclose(res.zmp, zmp, atol=1e-4 + 1e-4 * np.abs(zmp).max()), (res.zmp, zmp)
        if k % 4 < 2:  # the stance foot really is at rest: zero classical acceleration
            pin.forwardKinematics(m.pin, m.data, qp, vp, ap)
            fid = m.foot_jid[side]
            assert np.abs(pin.getVelocity(m.pin, m.data, fid).vector).max() < 1e-4
            assert np.abs(pin.getClassicalAcceleration(m.pin, m.data, fid).vector).max() < 2e-3


@pytest.mark.parametrize("with_payload", [False, True], ids=["bare", "loads_forces"])
def test_single_support_torques_match_pinocchio(ref: Model, with_payload: bool) -> None:
    check_single_support(ref, 1000, 11 + with_payload, with_payload)


@pytest.mark.parametrize("with_payload", [False, True], ids=["bare", "loads_forces"])
def test_joints_held_still_match_pinocchio(ref: Model, with_payload: bool) -> None:
    """The arms, or their ends, held still (zero speed and acceleration) while the rest moves:
    the firmware takes such a chain as one rigid body, and the torques must not change."""
    check_single_support(ref, 500, 41 + with_payload, with_payload, still=True)


@pytest.mark.parametrize("with_payload", [False, True], ids=["bare", "loads_forces"])
def test_legs_only_model_matches_pinocchio(legs_only: Model, with_payload: bool) -> None:
    assert legs_only.n == 12 and legs_only.core.waist == [-1, -1, -1]
    check_single_support(legs_only, 300, 21 + with_payload, with_payload)


def test_foundation_variants_match_pinocchio(variant) -> None:
    """The shared variant models (conftest: other lengths and masses, no arms, no waist,
    a flipped knee axis, a knee offset), with loads and forces, and with joints held still."""
    robot, _ = variant
    check_single_support(Model(robot.path), 150, 31, True)
    check_single_support(Model(robot.path), 100, 32, True, still=True)


def test_static_torque_is_rnea_at_rest(ref: Model) -> None:
    rng = np.random.default_rng(5)
    for k in range(200):
        R, p, q, qd, qdd = random_state(ref, rng)
        pay, pm, forces = random_payload(ref, rng)
        pd = pm.createData()
        qp, _, _ = ref.pin_state(R, p, q, qd, qdd, random_base(rng))
        zero = np.zeros(ref.pin.nv)
        pin.forwardKinematics(pm, pd, qp)
        fext = pin_fext(ref, pd, forces, lambda j: pd.oMi[j].rotation)
        ground = ref.base_world_wrench(pin.rnea(pm, pd, qp, zero, zero, fext), R, p)
        side = k % 2
        fext[ref.foot_jid[side]] += pd.oMi[ref.foot_jid[side]].actInv(pin.Force(ground[:3], ground[3:]))
        tau = pin.rnea(pm, pd, qp, zero, zero, fext)[ref.iv]
        res = ref.dyn.tick(R, p, q, qd, qdd, base=random_base(rng), support=("left", "right")[side], payload=pay)
        assert np.all(np.abs(res.tau_static - tau) <= tol(tau))
        # held still, the ground carries the weight and the forces, nothing else
        assert np.allclose(res.ground_static[:3], ground[:3], atol=1e-3)


def test_double_support_split_matches_pinocchio(ref: Model) -> None:
    """Both feet down: each foot carries its share of the required force (lever rule, each
    foot's part at a point of its own sole); Pinocchio with those two external forces
    gives the same torques, and the root is in balance."""
    rng = np.random.default_rng(7)
    for _ in range(300):
        R, p, q, qd, qdd = random_state(ref, rng)
        base = random_base(rng)
        res = ref.dyn.tick(R, p, q, qd, qdd, base=base, support="both")
        assert res.share.min() >= 0.0 and abs(res.share.sum() - 1.0) < 1e-6
        qp, vp, ap = ref.pin_state(R, p, q, qd, qdd, base)
        pin.forwardKinematics(ref.pin, ref.data, qp)
        ground = ref.base_world_wrench(pin.rnea(ref.pin, ref.data, qp, vp, ap), R, p)
        fext = [pin.Force.Zero() for _ in range(ref.pin.njoints)]
        for s in (0, 1):
            assert np.allclose(res.foot[s][:3], res.share[s] * ground[:3], atol=1e-4)
            fext[ref.foot_jid[s]] = ref.foot_force(s, res.foot[s])
        tau = pin.rnea(ref.pin, ref.data, qp, vp, ap, fext)
        assert np.abs(tau[:6]).max() < 1e-6 * max(1.0, np.abs(ground).max())
        assert np.all(np.abs(res.tau - tau[ref.iv]) <= tol(tau[ref.iv]))
        assert np.allclose(res.foot.sum(axis=0), res.ground, atol=1e-4)


def test_balance_vector_is_the_moment_about_the_planned_zmp(ref: Model) -> None:
    """Single support: b = moment of Pinocchio's required ground wrench about the planned
    ZMP (the fake joint); it has no horizontal part when the plan is the real ZMP. Double
    support: the share-weighted average over the two feet's planned points."""
    rng = np.random.default_rng(9)
    for k in range(200):
        R, p, q, qd, qdd = random_state(ref, rng)
        side = k % 2
        base = ref.dyn.base_from_stance(R, p, q, qd, qdd, side)
        qp, vp, ap = ref.pin_state(R, p, q, qd, qdd, base)
        ground = ref.base_world_wrench(pin.rnea(ref.pin, ref.data, qp, vp, ap), R, p)
        f, n = ground[:3], ground[3:]
        _, _, soles = ref.core.fk(R, p, q)
        plan = [soles[s][1] + soles[s][0] @ np.array([rng.uniform(-0.04, 0.04), rng.uniform(-0.02, 0.02), 0.0])
                for s in (0, 1)]
        support = ("left", "right")[side]
        res = ref.dyn.tick(R, p, q, qd, qdd, base=base, support=support, zmp_plan=np.array(plan))
        b = n - np.cross(plan[side], f)
        assert np.allclose(res.balance, b, atol=tol(b).max()), (res.balance, b)
        assert np.allclose(res.balance_foot[side], b, atol=tol(b).max()) and np.allclose(res.balance_foot[1 - side], 0)
        if res.zmp_valid:
            at_zmp = np.array([res.zmp[0], res.zmp[1], res.floor_z])
            planned = np.array(plan)
            planned[side] = at_zmp
            res2 = ref.dyn.tick(R, p, q, qd, qdd, base=base, support=support, zmp_plan=planned)
            assert np.abs(res2.balance[:2]).max() < 2e-3 * max(1.0, np.abs(n).max())
            assert abs(res2.balance[2] - (n - np.cross(at_zmp, f))[2]) < 2e-3
        both = ref.dyn.tick(R, p, q, qd, qdd, base=base, support="both", zmp_plan=np.array(plan))
        want = sum(both.share[s] * (n - np.cross(plan[s], f)) for s in (0, 1))
        assert np.allclose(both.balance, want, atol=tol(want).max())
