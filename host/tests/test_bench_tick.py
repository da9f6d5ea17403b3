"""The control-tick bench driver (firmware/bench/bench_tick.c, run by `make bench`) runs the
reference robot's loaded walk and reports stage figures that add up: no timing is asserted,
only that the stages it times in place are the tick's parts and that the load made balance
and comfort control act."""

from __future__ import annotations

import pytest

from stride.benchtools import bench_exe, run_figures
from stride.benchmarks.bench_tick import STAGES


@pytest.fixture(scope="module")
def figures():
    try:
        exe = bench_exe("bench_tick")
    except FileNotFoundError as exc:
        pytest.fail(str(exc))
    return run_figures([str(exe), "walk", "800", "0.45"])


def test_walks_loaded_and_balance_and_comfort_act(figures):
    assert figures["ticks"] == 800 and figures["state"] == 3 and figures["errors"] == 0  # still walking
    assert figures["steps"] >= 3
    # the load shows in the strength check, comfort adapts a step, balance moves the pelvis
    assert figures["violation_ticks"] > 0
    assert min(figures["comfort_len_scale_min"], figures["comfort_width_scale_min"]) < 1.0
    assert figures["balance_pelvis_max_m"] > 0.001


def test_stages_are_parts_of_the_tick(figures):
    for s in STAGES:
        assert figures["ns_" + s] > 0, s
    parts = sum(figures["ns_" + s] for s in STAGES if s != "tick")
    assert parts == pytest.approx(figures["ns_tick"], rel=0.01)
    assert figures["ns_gait"] < figures["ns_tick"] and figures["ns_balance"] < figures["ns_tick"]

