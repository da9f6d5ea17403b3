"""The required ground wrench and ZMP against MuJoCo's contact forces (centre of pressure
from mj_contactForce) for the robot standing still and swaying slowly on a floor; and the
double-stance split along that sway: shares sum to one, follow the centre of mass (the lever
rule between the sole centres) and predict the normal force MuJoCo's floor puts under each
foot."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from dyn_reference import REF_DIR, Model, sway_motion
from mujoco_scene import Scene
from stride.dynamics import BaseMotion


@pytest.fixture(scope="module")
def ref() -> Model:
    return Model(REF_DIR)


def our_tick(m: Model, st, support: str = "both"):
    R, p, q, qd, qdd, w, v, dw, a = st
    return m.dyn.tick(R, p, q, qd, qdd, base=BaseMotion(w, v, dw, a), support=support)


def expected_left_share(m: Model, st, com) -> float:
    """The share rule restated: the centre of mass projected on the line from the right
    sole centre to the left one, the lever rule between the centres, 0 / 1 beyond."""
    R, p, q = st[0], st[1], st[2]
    _, _, soles = m.core.fk(R, p, q)
    (Rl, pl), (Rr, pr) = soles
    e = (pl - pr)[:2]
    u = float(np.dot(com[:2] - pr[:2], e)) / float(np.dot(e, e))
    return float(np.clip(u, 0.0, 1.0))


def mujoco_left_share(m: Model, sc: Scene, st) -> float:
    """The share of the floor's normal force MuJoCo puts under the left sole (each contact
    counted to the nearer sole centre)."""
    _, _, soles = m.core.fk(st[0], st[1], st[2])
    (_, pl), (_, pr) = soles
    left = total = 0.0
    for pos, fn in sc.contact_points():
        total += fn
        if np.linalg.norm(pos[:2] - pl[:2]) < np.linalg.norm(pos[:2] - pr[:2]):
            left += fn
    return left / total


def test_standing_still_on_mujoco_floor(ref: Model) -> None:
    sc = Scene(REF_DIR / "robot.urdf", ref.robot)
    t, Rs, ps, q = sway_motion(ref, 1, 0.005, amp_y=0.0)
    sc.set_pose(Rs[0], ps[0] + np.array([0, 0, 5e-4]), q[0])
    for _ in range(2500):  # 2.5 s to settle
        mujoco.mj_step(sc.model, sc.data)
    mujoco.mj_forward(sc.model, sc.data)
    st = sc.state()
    res = our_tick(ref, st)
    mj, ncon = sc.contact_wrench()
    assert ncon >= 8  # four corners per sole
    mg = ref.core.total_mass * 9.81
    assert abs(mj[2] - mg) < 1e-3 * mg
    assert np.allclose(res.ground, mj, atol=2e-3 * mg * 0.01 + 1e-3, rtol=1e-3), (res.ground, mj)
    cop = Scene.cop(mj, res.floor_z)
    assert np.allclose(res.zmp, cop, atol=2e-4), (res.zmp, cop)
    # standing still: the ZMP is under the centre of mass, well inside both soles
    assert np.allclose(res.zmp, res.com[:2], atol=1e-3)
    assert res.zmp_margin > 0.01
    assert np.allclose(res.tau, res.tau_static, atol=5e-3)


def test_slow_sway_on_mujoco_floor(ref: Model) -> None:
    """Position servos track a 0.5 Hz, 1.5 cm sideways sway (feet kept flat by the leg IK).
    At 100 instants our required wrench from MuJoCo's state (q, qd, qdd) equals the
    floor's contact wrench and our ZMP its centre of pressure; with the backward stencil
    on the sampled motion instead of MuJoCo's qacc the ZMP is off by under 3 mm RMS (the
servos ring a little; the causal stencil lags by a tick)."""
    sc = Scene(REF_DIR / "robot.urdf", ref.robot)
    dt_ctrl = 0.005
    T = 800
    t, Rs, ps, q = sway_motion(ref, T, dt_ctrl, amp_y=0.015, freq=0.5)
    sc.set_pose(Rs[0], ps[0] + np.array([0, 0, 5e-4]), q[0])
    for _ in range(800):
        mujoco.mj_step(sc.model, sc.data)
    steps = int(round(dt_ctrl / sc.model.opt.timestep))
    from stride.core import pose_to12
    from stride.dynamics import derivatives_series
    hist_t, hist_q, hist_b = [], [], []
    worst_f, worst_zmp = 0.0, 0.0
    est_err: list[float] = []
    shares = []
    for k in range(T):
        sc.data.ctrl[sc.act] = q[k]
        for _ in range(steps):
            mujoco.mj_step(sc.model, sc.data)
        mujoco.mj_forward(sc.model, sc.data)
        st = sc.state()
        hist_t.append(k * dt_ctrl)
        hist_q.append(st[2])
        hist_b.append(pose_to12(st[0], st[1]))
        if k < 200 or k % 6:
            continue
        res = our_tick(ref, st)
        mj, _ = sc.contact_wrench()
        scale = ref.core.total_mass * 9.81
        worst_f = max(worst_f, float(np.abs(res.ground[:3] - mj[:3]).max() / scale))
        assert np.allclose(res.ground[:3], mj[:3], atol=2e-3 * scale), (k, res.ground, mj)
        assert np.allclose(res.ground[3:], mj[3:], atol=2e-3 * scale * 0.1), (k, res.ground, mj)
        cop = Scene.cop(mj, res.floor_z)
        worst_zmp = max(worst_zmp, float(np.abs(res.zmp - cop).max()))
        assert np.allclose(res.zmp, cop, atol=1e-3), (k, res.zmp, cop)
        shares.append((res.share[0], res.share[1], expected_left_share(ref, st, res.com), mujoco_left_share(ref, sc, st)))
        # the same instant with the firmware's causal estimator on the sampled trajectory
        qd, qdd, mo = derivatives_series(np.array(hist_t[-3:]), np.array(hist_q[-3:]), np.array(hist_b[-3:]))
        est = ref.dyn.tick(st[0], st[1], st[2], qd[-1], qdd[-1], base=BaseMotion.from12(mo[-1]), support="both")
        est_err.append(float(np.abs(est.zmp - cop).max()))
    # the sway carries the centre of mass a third of the way to each sole centre; the shares
    # sum to one, follow its projection, and predict how MuJoCo's floor loads each foot
    # (position servos in a closed chain: their stiffness, not only the weight, decides,
    # and they ring a little). The paper's rule, all on one foot while the centre of mass is
    # over its sole, is 0.39 off MuJoCo here; the lever rule 0.11
    shares = np.array(shares)
    assert np.allclose(shares[:, 0] + shares[:, 1], 1.0, atol=1e-6)
    assert np.allclose(shares[:, 0], shares[:, 2], atol=1e-4)
    assert shares[:, 0].min() < 0.4 and shares[:, 0].max() > 0.6
    mj_err = float(np.sqrt(np.mean(np.square(shares[:, 0] - shares[:, 3]))))
    assert mj_err < 0.15, mj_err
    rms = float(np.sqrt(np.mean(np.square(est_err))))
    assert rms < 3e-3 and max(est_err) < 1e-2
    print(f"worst force error {worst_f:.2e} mg, ZMP {worst_zmp * 1e3:.3f} mm; left share {mj_err:.3f} RMS off MuJoCo; "
          f"with the backward stencil {rms * 1e3:.2f} mm RMS, {max(est_err) * 1e3:.2f} mm max")
