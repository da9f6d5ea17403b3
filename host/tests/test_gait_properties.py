"""Property tests of the firmware gait generator (through the Python binding) over seeded
random footprint sequences, random spline paths and random velocity walks, on the reference
robot and on variant robots built in a temporary folder (other leg lengths and masses, no
waist, no arms, another control rate). The footprints reached are checked against an
independent forward kinematics (Pinocchio, from the URDF) of the generated motion."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from gait_variant_models import REF, write_variant  # noqa: E402

from stride.core import CoreModel  # noqa: E402
from stride.gait import Gait  # noqa: E402
from stride.model import compiler, load_robot  # noqa: E402

MM = 1e-3
HALF_DEG = np.deg2rad(0.5)
REASONS = {"too_far", "crossing", "collision", "unreachable", "joint_limits", "bad_number"}


class Robot:
    """A model loaded three ways: description, firmware model, Pinocchio (free-flyer)."""

    def __init__(self, folder: Path):
        self.desc = load_robot(folder)
        self.core = CoreModel(compiler.pack(self.desc))
        self.pin = pin.buildModelFromUrdf(str(folder / self.desc.raw["urdf"]), pin.JointModelFreeFlyer())
        self.data = self.pin.createData()
        self.lower = np.array([j.body.joint.lower for j in self.desc.joints])
        self.upper = np.array([j.body.joint.upper for j in self.desc.joints])
        self.vel = np.array([j.body.joint.velocity for j in self.desc.joints])
        self.q_idx = [self.pin.joints[self.pin.getJointId(n)].idx_q for n in self.desc.joint_names]
        feet = self.desc.raw["feet"]
        self.foot_link = [self.desc.bodies[self.desc.legs[s][5] + 1].name for s in ("left", "right")]
        self.sole_center = [np.array(feet[s]["center"], dtype=float) for s in ("left", "right")]

    def soles_pinocchio(self, base: np.ndarray, q: np.ndarray) -> list[np.ndarray]:
        """World (x, y, z, yaw) of both sole centres for one generated tick."""
        R, p = base[:9].reshape(3, 3), base[9:12]
        qf = np.zeros(self.pin.nq)
        qf[0:3] = p
        qf[3:7] = pin.Quaternion(R).coeffs()  # x, y, z, w
        for k, iq in enumerate(self.q_idx):
            qf[iq] = q[k]
        pin.forwardKinematics(self.pin, self.data, qf)
        pin.updateFramePlacements(self.pin, self.data)
        out = []
        for s in range(2):
            M = self.data.oMf[self.pin.getFrameId(self.foot_link[s])]
            c = M.act(self.sole_center[s])
            out.append(np.array([c[0], c[1], c[2], np.arctan2(M.rotation[1, 0], M.rotation[0, 0])]))
        return out


@pytest.fixture(scope="module")
def robots(tmp_path_factory) -> dict[str, Robot]:
    tmp = tmp_path_factory.mktemp("gait_models")
    return {
        "ref": Robot(REF),
        "long_heavy_bare": Robot(write_variant(tmp / "v1", thigh=0.15, shank=0.14, mass_scale=1.6, rate_hz=100.0)),
        "short_light_waist": Robot(write_variant(tmp / "v2", thigh=0.09, shank=0.095, mass_scale=0.7, waist=True,
                                                 arms=False, rate_hz=250.0, name="v2")),
    }


def wrap(a):
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def check_motion(rb: Robot, g: Gait, r, speed_margin: float = 1.0) -> None:
    """Limits, continuity (speed within the servo limit, bounded acceleration), planted soles."""
    assert np.all(r.q >= rb.lower - 1e-6) and np.all(r.q <= rb.upper + 1e-6), "joint target beyond a limit"
    dq = np.diff(r.q, axis=0) * g.rate
    # steps are slowed to 80 % of the servo speed (the nominal motion stays under the limit);
    # micro parameters moving add their own rate
    assert np.all(np.abs(dq) <= rb.vel * speed_margin), f"joint speed {np.max(np.abs(dq) / rb.vel):.3f} x limit"
    # continuity: within one tick no joint's speed changes by more than 40 % of its limit
    # (a jump in a target would show as a velocity step of that size)
    ddq = np.abs(np.diff(r.q, n=2, axis=0)) * g.rate ** 2
    bound = 0.4 * rb.vel * g.rate
    assert np.all(ddq <= bound), f"joint acceleration {np.max(ddq / bound):.2f} x the continuity bound"
    for s, sole in ((0, r.sole_left), (1, r.sole_right)):
        down = (r.support & (1 << s)) != 0
        assert np.all(np.abs(sole[down, 11]) < 1e-4), "supporting sole off the floor"
        assert np.all(sole[:, 11] > -1e-4), "sole under the floor"


def check_events(rb: Robot, g: Gait, r, requested: dict[int, tuple[float, float, float]] | None = None,
                 ev: list | None = None) -> list:
    ev = g.events() if ev is None else ev
    done = [e for e in ev if e.kind == "step_done"]
    assert not [e for e in ev if e.kind == "ik_hold"], "IK failure mid-step"
    for e in ev:
        if e.kind == "rejected":
            assert e.status in REASONS
    for e in done:
        req = requested.get(e.seq, e.requested) if requested is not None and e.seq != 0xFFFFFFFF else e.requested
        assert abs(e.achieved[0] - req[0]) < MM and abs(e.achieved[1] - req[1]) < MM
        assert abs(wrap(e.achieved[2] - req[2])) < HALF_DEG
        # independent FK of the generated motion at the step's last tick
        i = int(np.searchsorted(r.tick, e.tick))
        assert r.tick[i] == e.tick
        foot = 0 if e.foot == "left" else 1
        sole = rb.soles_pinocchio(r.base[i], r.q[i])[foot]
        assert np.hypot(sole[0] - req[0], sole[1] - req[1]) < MM, f"Pinocchio sole off by {np.hypot(sole[0]-req[0], sole[1]-req[1])}"
        assert abs(sole[2]) < MM
        assert abs(wrap(sole[3] - req[2])) < HALF_DEG
    return done


def feet_side_by_side(g: Gait) -> None:
    f = g.feet()
    left, right = f[0], f[1]
    c, s = np.cos(right[2]), np.sin(right[2])
    d = left[:2] - right[:2]
    rel = np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1]])
    w = g.params[g.param_index("step_width")]
    assert abs(rel[0]) < MM and abs(rel[1] - w) < MM and abs(wrap(left[2] - right[2])) < HALF_DEG


ROBOTS = ["ref", "long_heavy_bare", "short_light_waist"]


@pytest.mark.parametrize("name", ROBOTS)
@pytest.mark.parametrize("seed", range(4))
def test_random_footprint_sequences(robots, name, seed):
    rb = robots[name]
    rng = np.random.default_rng(1000 + seed)
    g = Gait(rb.core)
    L = rb.desc.gait["max_step_length"]
    w = g.params[g.param_index("step_width")]
    feet = g.feet()[:2].copy()
    last = 1
    requested, refused = {}, 0
    for k in range(16):
        f = 1 - last if rng.random() < 0.9 else last
        st = feet[1 - f]
        sg = 1.0 if f == 0 else -1.0
        # mostly feasible, some beyond reach, a few crossing or colliding
        dx = rng.uniform(-0.6, 1.1) * L
        dy = sg * (w + rng.uniform(-0.3, 0.8) * L)
        dyaw = sg * rng.uniform(-0.4, 1.1) * rb.desc.gait["max_step_turn"]
        c, s = np.cos(st[2]), np.sin(st[2])
        x, y, yaw = st[0] + c * dx - s * dy, st[1] + s * dx + c * dy, st[2] + dyaw
        res = g.push(x, y, yaw, "left" if f == 0 else "right", seq=k,
                     duration=float(rng.choice([0.0, 0.6, 0.9])))
        if res == "ok":
            feet[f] = [x, y, wrap(yaw)]
            last = f
            requested[k] = (x, y, yaw)
        else:
            assert res in REASONS, res
            refused += 1
    # micro parameters: smooth oscillations from zero, within their ranges
    n = int(60 * g.rate)
    rows = []
    t = 0
    freq = rng.uniform(0.2, 0.5, size=9)
    amp = rng.uniform(0.0, 0.25, size=9)
    while not g.idle and t < n:
        for i in range(9):
            info = g.info[i]
            g.params[i] = amp[i] * info.hi * np.sin(2 * np.pi * freq[i] * t / g.rate)
        r = g.run(1)
        rows.append(r)
        t += len(r)
    assert g.idle
    r = _concat(rows, rb, g)
    check_motion(rb, g, r, speed_margin=1.25)  # the micro parameters move too
    ev = g.events()
    done = check_events(rb, g, r, requested, ev=ev)
    # every accepted footprint, once, in order: reached, or refused when due with a reason (its
    # check from rest no longer held for the motion actually leading into it)
    late = [e for e in ev if e.kind == "rejected"]
    assert sorted([e.seq for e in done] + [e.seq for e in late]) == sorted(requested)
    assert [e.seq for e in done] == sorted(e.seq for e in done)
    assert len(late) <= max(2, len(requested) // 3)
    assert len(requested) + refused == 16


def _concat(rows, rb: Robot, g: Gait):
    from stride.gait import Ticks
    return Ticks(np.vstack([x.rows for x in rows]), rb.core.n_joints, g.rate)


def random_path(rng: np.random.Generator, n: int, seg: float) -> np.ndarray:
    pts = [np.zeros(2)]
    heading = 0.0
    for _ in range(n - 1):
        heading += rng.uniform(-0.7, 0.7)
        pts.append(pts[-1] + seg * rng.uniform(0.8, 1.6) * np.array([np.cos(heading), np.sin(heading)]))
    return np.array(pts)


@pytest.mark.parametrize("name", ROBOTS)
@pytest.mark.parametrize("seed", range(3))
def test_random_paths(robots, name, seed):
    rb = robots[name]
    rng = np.random.default_rng(2000 + seed)
    g = Gait(rb.core)
    pts = random_path(rng, int(rng.integers(8, 13)), 2.0 * rb.desc.gait["step_length"])
    assert g.follow_path(pts) == "ok"
    r = g.run(int(300 * g.rate), until_idle=2)
    assert g.idle
    check_motion(rb, g, r)
    ev = g.events()
    assert not [e for e in ev if e.kind in ("plan_failed", "rejected")], "a path must be split into feasible steps"
    done = check_events(rb, g, r, ev=ev)
    assert len(done) >= 4
    f = g.feet()
    mid = (f[0, :2] + f[1, :2]) / 2
    assert np.linalg.norm(mid - pts[-1]) < MM
    feet_side_by_side(g)


@pytest.mark.parametrize("name", ["ref", "long_heavy_bare"])
def test_straight_path_equals_straight_walk(robots, name):
    """Curved-path locomotion on a straight line is the straight-line walk, tick for tick."""
    rb = robots[name]
    heading = 0.4
    t = np.array([0.0, 0.05, 0.13, 0.2, 0.31, 0.38, 0.47, 0.55, 0.62]) * 1.5
    pts = np.stack([np.cos(heading) * t, np.sin(heading) * t], axis=1)
    a = Gait(rb.core, origin=(0.0, 0.0, heading))
    b = Gait(rb.core, origin=(0.0, 0.0, heading))
    assert a.walk_to(pts[-1, 0], pts[-1, 1], heading) == "ok"
    assert b.follow_path(pts) == "ok"
    ra = a.run(int(120 * a.rate), until_idle=2)
    rb_ = b.run(int(120 * b.rate), until_idle=2)
    assert len(ra) == len(rb_)
    assert np.max(np.abs(ra.q - rb_.q)) < 1e-4
    assert np.max(np.abs(ra.base - rb_.base)) < 1e-5
    sa = [(e.foot, e.primitive, *np.round(e.requested, 5)) for e in a.events() if e.kind == "step_done"]
    sb = [(e.foot, e.primitive, *np.round(e.requested, 5)) for e in b.events() if e.kind == "step_done"]
    assert sa == sb and len(sa) > 5
    # and it is straight: every footprint half a width off the line, heading along it
    n = np.array([-np.sin(heading), np.cos(heading)])
    w = a.params[a.param_index("step_width")]
    for foot, _, x, y, yaw in sa:
        assert abs(np.dot([x, y], n) - (0.5 if foot == "left" else -0.5) * w) < 1e-5
        assert abs(wrap(yaw - heading)) < 1e-5


@pytest.mark.parametrize("name", ROBOTS)
@pytest.mark.parametrize("seed", range(3))
def test_velocity_walk_then_stop(robots, name, seed):
    rb = robots[name]
    rng = np.random.default_rng(3000 + seed)
    g = Gait(rb.core)
    L, T = rb.desc.gait["step_length"], rb.desc.gait["step_duration"]
    v = (rng.uniform(-0.5, 1.2) * L / T, rng.uniform(-0.4, 0.4) * L / T, rng.uniform(-0.5, 0.5))
    assert g.walk_velocity(*v) == "ok"
    r1 = g.run(int(rng.uniform(2.0, 6.0) * g.rate))
    g.stop()
    r2 = g.run(int(30 * g.rate), until_idle=2)
    assert g.idle and g.mode == "standing"
    r = _concat([r1, r2], rb, g)
    check_motion(rb, g, r)
    check_events(rb, g, r)
    feet_side_by_side(g)


def test_variant_has_no_waist_torso_goes_to_pelvis(robots):
    rb = robots["long_heavy_bare"]
    assert rb.core.waist == [-1, -1, -1] and rb.core.arms == [[], []]
    g = Gait(rb.core)
    g.run(2)
    g.params[g.param_index("torso_pitch")] = 0.2
    r = g.run(1)
    R = r.base[0, :9].reshape(3, 3)
    assert abs(np.arcsin(-R[2, 0]) - 0.2) < 1e-4  # pelvis pitched by the torso rotation
    soles = rb.soles_pinocchio(r.base[0], r.q[0])
    f = g.feet()
    for s in range(2):
        assert np.hypot(*(soles[s][:2] - f[s, :2])) < MM  # the feet did not move


def test_shared_variant_models(variant):
    """The foundation's variant robots (longer/shorter legs, no arms, no waist, a mirrored
    knee axis, a knee offset): footprints, a path and a velocity walk with a stop."""
    robot, _ = variant
    rbs = {"v": Robot(robot.path)}
    test_random_footprint_sequences(rbs, "v", 7)
    test_random_paths(rbs, "v", 7)
    test_velocity_walk_then_stop(rbs, "v", 7)
    test_straight_path_equals_straight_walk(rbs, "v")


def point_mass_zmp_excess(rb: Robot, r, rate: float) -> tuple[float, float]:
    """Share of single-support ticks whose point-mass ZMP (Pinocchio whole-body CoM,
    ZMP = c_xy - c_z / g * c''_xy) lies on the stance sole, and the worst excess (m)."""
    com = []
    for i in range(len(r)):
        R, p = r.base[i, :9].reshape(3, 3), r.base[i, 9:12]
        qf = np.zeros(rb.pin.nq)
        qf[:3] = p
        qf[3:7] = pin.Quaternion(R).coeffs()
        for k, iq in enumerate(rb.q_idx):
            qf[iq] = r.q[i, k]
        com.append(pin.centerOfMass(rb.pin, rb.data, qf))
    c = np.array(com)
    acc = (c[2:] - 2 * c[1:-1] + c[:-2]) * rate ** 2
    zmp = c[1:-1, :2] - (c[1:-1, 2:3] / 9.81) * acc[:, :2]
    inside, worst = [], 0.0
    for i, s in enumerate(r.support[1:-1]):
        if s not in (1, 2):
            continue
        side = "left" if s == 1 else "right"
        sole = (r.sole_left if s == 1 else r.sole_right)[i + 1]
        d = sole[:9].reshape(3, 3).T @ np.r_[zmp[i] - sole[9:11], 0.0]
        ex = max(abs(d[0]) - rb.desc.soles[side].length / 2, abs(d[1]) - rb.desc.soles[side].width / 2)
        inside.append(ex <= 0.0)
        worst = max(worst, ex)
    return float(np.mean(inside)), worst


@pytest.mark.parametrize("name", ROBOTS)
def test_nominal_walk_is_dynamically_plausible(robots, name):
    """The nominal motion alone (before any balance correction) keeps the point-mass ZMP of the
    whole body on the stance sole through single support of a straight walk: the sway and the
    weight shifts are scaled from the robot's height and step time."""
    rb = robots[name]
    g = Gait(rb.core)
    assert g.walk_to(12 * rb.desc.gait["step_length"], 0.0, 0.0) == "ok"
    r = g.run(int(60 * g.rate), until_idle=2)
    share, worst = point_mass_zmp_excess(rb, r, g.rate)
    assert share > 0.98 and worst < 0.05 * rb.desc.soles["left"].width, (share, worst)


def test_nominal_walk_plausible_on_shared_variants(variant):
    robot, _ = variant
    rb = Robot(robot.path)
    g = Gait(rb.core)
    assert g.walk_to(12 * rb.desc.gait["step_length"], 0.0, 0.0) == "ok"
    r = g.run(int(60 * g.rate), until_idle=2)
    share, worst = point_mass_zmp_excess(rb, r, g.rate)
    assert share > 0.98 and worst < 0.05 * rb.desc.soles["left"].width, (share, worst)
