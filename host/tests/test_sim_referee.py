"""Which measured landing measures which step (sim.landings.match_landings): the foot's last
landing before its next step, so a foot set down twice in one step does not shift every
later step of that foot."""

from __future__ import annotations

from stride.sim.landings import match_landings


def _walk(n: int, period: float = 1.3) -> tuple[list, list]:
    """n alternating steps, each reported 0.02 s after its foot settled."""
    steps, lands = [], []
    for k in range(n):
        t = 4.0 + 0.5 * period * k
        lands.append((t, k % 2))
        steps.append((t + 0.02, k % 2))
    return steps, lands


def test_each_step_gets_its_own_landing():
    steps, lands = _walk(8)
    assert match_landings(steps, lands) == list(range(8))


def test_a_double_touch_down_is_measured_where_the_foot_finally_stood():
    steps, lands = _walk(10)
    # step 4 (left): set down early, lifted, set down again 0.26 s later
    lands.insert(4, (lands[4][0] - 0.26, 0))
    m = match_landings(steps, lands)
    assert m[4] == 5                     # the second touch-down, not the first
    assert m[6] == 7 and m[8] == 9       # later left steps keep their own landings
    assert sorted(i for i in m if i is not None) == [i for i in range(11) if i != 4]


def test_a_report_before_its_landing_and_a_step_that_never_landed():
    steps, lands = _walk(6)
    lands[2] = (steps[2][0] + 0.01, 0)   # the settle seen just after FootprintDone
    del lands[3]                         # step 3 (right) never settled
    m = match_landings(steps, lands)
    assert m[2] == 2 and m[3] is None and m[5] == 4
