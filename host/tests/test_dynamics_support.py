"""Support states through the firmware code: the double-stance shares (sum one, follow the
centre of mass projection), the support polygon, and torques continuous when a foot that
carries nothing is lifted and set down again during a quasi-static weight shift."""

from __future__ import annotations

import numpy as np
import pytest

from dyn_reference import REF_DIR, Model, sway_motion
from stride.core import pose_to12
from stride.dynamics import BaseMotion, derivatives_series


@pytest.fixture(scope="module")
def ref() -> Model:
    return Model(REF_DIR)


def stand(m: Model):
    t, Rs, ps, q = sway_motion(m, 1, 0.005, amp_y=0.0)
    return Rs[0], ps[0], q[0]


def test_shares_follow_the_com_projection(ref: Model) -> None:
    R, p, q = stand(ref)
    _, _, soles = ref.core.fk(R, p, q)
    yl, yr = soles[0][1][1], soles[1][1][1]
    x = soles[0][1][0]
    prev = None
    for y in np.linspace(yr - 0.05, yl + 0.05, 101):
        sh = ref.dyn.support_shares(R, p, q, "both", [x, y, 0.2])
        assert abs(sh.sum() - 1.0) < 1e-6 and sh.min() >= 0.0
        if y >= yl:
            assert sh[0] == 1.0           # at or beyond the left sole's centre: left carries all
        elif y <= yr:
            assert sh[1] == 1.0
        else:                              # between: the lever rule between the sole centres
            expect = (y - yr) / (yl - yr)
            assert abs(sh[0] - expect) < 1e-5
        if prev is not None:
            assert sh[0] >= prev - 1e-7    # monotonic from right to left
        prev = sh[0]
    for sup, want in (("left", [1, 0]), ("right", [0, 1]), ("none", [0, 0])):
        assert np.array_equal(ref.dyn.support_shares(R, p, q, sup, [x, 0.0, 0.2]), want)


def test_support_polygon_and_zmp_margin(ref: Model) -> None:
    R, p, q = stand(ref)
    _, _, soles = ref.core.fk(R, p, q)
    s = ref.robot.soles["left"]
    both = ref.dyn.support_polygon(R, p, q, "both")
    left = ref.dyn.support_polygon(R, p, q, "left")
    assert len(left) == 4 and len(both) == 4  # two aligned rectangles: their hull is one rectangle
    area = 0.5 * abs(np.dot(both[:, 0], np.roll(both[:, 1], 1)) - np.dot(both[:, 1], np.roll(both[:, 0], 1)))
    width = soles[0][1][1] - soles[1][1][1] + s.width
    assert abs(area - s.length * width) < 1e-6
    res = ref.dyn.tick(R, p, q, support="both")
    assert res.zmp_valid and res.zmp_margin > 0.0
    # a standing robot whose ZMP is judged against the left sole alone: outside (it is between the feet)
    res_l = ref.dyn.tick(R, p, q, support="left")
    assert res_l.zmp_margin < 0.0
    assert abs(-res_l.zmp_margin - (soles[0][1][1] - s.width / 2 - res_l.zmp[1])) < 1e-4


def test_torques_continuous_across_support_changes(ref: Model) -> None:
    """Shift the weight over the left sole's centre, lift the right foot, set it down, shift
    back. At each change of support the torques computed under the old and the new label
    agree, and the step in torque across the change is no larger than the steps around it."""
    dt = 0.005
    T = 400
    lift = (1, 0.75, 1.25)
    t, Rs, ps, q = sway_motion(ref, T, dt, amp_y=0.05, freq=0.25, lift=lift)
    base12 = np.array([pose_to12(Rs[k], ps[k]) for k in range(T)])
    qd, qdd, mo = derivatives_series(t, q, base12)
    support = ["left" if lift[1] < tk < lift[2] else "both" for tk in t]
    taus, changes = [], []
    for k in range(T):
        res = ref.dyn.tick(Rs[k], ps[k], q[k], qd[k], qdd[k], base=BaseMotion.from12(mo[k]), support=support[k])
        taus.append(res.tau)
        if k and support[k] != support[k - 1]:
            other = ref.dyn.tick(Rs[k], ps[k], q[k], qd[k], qdd[k], base=BaseMotion.from12(mo[k]),
                                 support=support[k - 1])
            assert res.share[0] == 1.0 and other.share[0] == 1.0  # the centre of mass is past the left sole's centre
            assert np.allclose(res.tau, other.tau, atol=1e-5)
            assert np.allclose(res.tau_static, other.tau_static, atol=1e-5)
            changes.append(k)
    assert len(changes) == 2
    taus = np.array(taus)
    steps = np.abs(np.diff(taus, axis=0)).max(axis=1)
    for k in changes:
        around = max(steps[k - 3:k - 1].max(), steps[k + 1:k + 3].max())
        assert steps[k - 1] <= 2.0 * around + 1e-4, (k, steps[k - 3:k + 3])


def _hull(pts: np.ndarray) -> np.ndarray:
    """Andrew's monotone chain, counter-clockwise (an independent restatement)."""
    pts = sorted(map(tuple, pts))

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    lower, upper = [], []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


def test_support_polygon_of_turned_feet(ref: Model) -> None:
    """A foot turned out (hip yaw) and pushed forward: the hull of both soles' corners."""
    R, p, q = stand(ref)
    q = q.copy()
    q[ref.core.legs[1][0]] = -0.4
    q[ref.core.legs[0][2]] -= 0.2
    _, _, soles = ref.core.fk(R, p, q)
    corners = []
    for side, name in ((0, "left"), (1, "right")):
        Rs, ps = soles[side]
        s = ref.robot.soles[name]
        for x in (-s.length / 2, s.length / 2):
            for y in (-s.width / 2, s.width / 2):
                corners.append((ps + Rs @ np.array([x, y, 0.0]))[:2])
    want = _hull(np.array(corners))
    got = ref.dyn.support_polygon(R, p, q, "both")
    assert len(got) == len(want) >= 6
    # same vertices (up to where the cycle starts), counter-clockwise
    k = int(np.argmin(np.linalg.norm(want - got[0], axis=1)))
    assert np.allclose(np.roll(want, -k, axis=0), got, atol=1e-5)
    # the ZMP of the robot standing still is inside; its margin is the distance to the nearest edge
    res = ref.dyn.tick(R, p, q, support="both")
    dists = []
    for i in range(len(want)):
        e = want[(i + 1) % len(want)] - want[i]
        v = res.zmp - want[i]
        dists.append((e[0] * v[1] - e[1] * v[0]) / np.linalg.norm(e))
    assert min(dists) > 0 and abs(res.zmp_margin - min(dists)) < 1e-5


def test_support_polygon_of_one_sole_is_its_hull(ref: Model) -> None:
    """One supporting sole, turned and tilted by the leg joints: its polygon is the hull of
    its four corners, counter-clockwise (up to where the cycle starts: with the sole square to
    the axes, which corner has the lowest x is a matter of rounding)."""
    rng = np.random.default_rng(7)
    R0, p, q0 = stand(ref)
    for trial in range(40):
        q = q0.copy()
        for side in (0, 1):
            yaw, roll = ref.core.legs[side][0], ref.core.legs[side][5]
            q[yaw] = rng.uniform(-0.6, 0.6)
            q[roll] += rng.uniform(-0.2, 0.2)
        if trial == 0:
            q[ref.core.legs[0][0]] = q[ref.core.legs[1][0]] = 0.0   # soles square to the axes: ties in x
        _, _, soles = ref.core.fk(R0, p, q)
        for side, name in ((0, "left"), (1, "right")):
            Rs, ps = soles[side]
            s = ref.robot.soles[name]
            corners = [(ps + Rs @ np.array([x, y, 0.0]))[:2] for x in (-s.length / 2, s.length / 2)
                       for y in (-s.width / 2, s.width / 2)]
            want = _hull(np.array(corners))
            got = ref.dyn.support_polygon(R0, p, q, name)
            assert len(got) == len(want) == 4
            k = int(np.argmin(np.linalg.norm(want - got[0], axis=1)))
            assert np.allclose(np.roll(want, -k, axis=0), got, atol=1e-6), (trial, name, got, want)
