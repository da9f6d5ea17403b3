"""The firmware's derivative estimators on encoder data: a 12-bit encoder (4096 ticks per
turn) reading a smooth joint motion. The raw backward second difference of the measured
angle is as noisy as the facts note says (about 11 rad/s^2 RMS at 100 Hz, 1,100 at 1 kHz,
growing as 1/dt^2); the encoder estimator (integer tick differences, causal quadratic fit
over ~30-40 ms) brings it to a few rad/s^2, lag included."""

from __future__ import annotations

import numpy as np
import pytest

from stride.core import pose_to12
from stride.dynamics import derivatives_measured, derivatives_series

RAD_PER_TICK = 2 * np.pi / 4096


@pytest.mark.parametrize("rate,window,raw_range,fit_max", [
    (100, 4, (8.0, 14.0), 6.0),
    (200, 8, (30.0, 55.0), 4.5),
    (1000, 32, (900.0, 1400.0), 3.0),
])
def test_encoder_estimator_against_raw_second_difference(rate, window, raw_range, fit_max) -> None:
    rng = np.random.default_rng(rate)
    dt = 1.0 / rate
    t = np.arange(int(4 * rate)) * dt
    w = 2 * np.pi * 0.7
    phase = rng.uniform(0, 2 * np.pi, 3)
    q = 1.0 + 0.5 * np.sin(w * t[:, None] + phase)           # three joints
    qdd_true = -w * w * (q - 1.0)
    qd_true = 0.5 * w * np.cos(w * t[:, None] + phase)
    ticks = np.round(q / RAD_PER_TICK).astype(np.int64) + 2048
    qd, qdd = derivatives_measured(dt, ticks, [RAD_PER_TICK] * 3, window)
    base = np.array([pose_to12(np.eye(3), np.zeros(3))] * len(t))
    _, raw, _ = derivatives_series(t, ticks * RAD_PER_TICK, base)
    k = slice(window + 2, None)
    rms_raw = float(np.sqrt(np.mean((raw[k] - qdd_true[k]) ** 2)))
    rms_fit = float(np.sqrt(np.mean((qdd[k] - qdd_true[k]) ** 2)))
    assert raw_range[0] < rms_raw < raw_range[1]
    assert rms_fit < fit_max
    assert float(np.sqrt(np.mean((qd[k] - qd_true[k]) ** 2))) < 0.1


def test_encoder_estimator_rejects_bad_window() -> None:
    ticks = np.zeros((5, 1), dtype=np.int64)
    with pytest.raises(ValueError):
        derivatives_measured(0.005, ticks, [RAD_PER_TICK], 2)
    with pytest.raises(ValueError):
        derivatives_measured(0.005, ticks, [RAD_PER_TICK], 33)
