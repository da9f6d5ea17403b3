"""Data of the Dynamixel X-series servos Stride supports: model numbers and strength.

Strength figures are ROBOTIS e-manual values (stall torque and no-load speed at the
rated supply); `../shared/notes/facts.md` holds the checked ones for XM430-W350 and
XL430-W250. The model compiler turns them into each joint's available-torque line; the
mock servo bus uses the model numbers and current units."""

from __future__ import annotations

import math
from dataclasses import dataclass

RPM = 2.0 * math.pi / 60.0
DEFAULT_P_GAIN = 800.0   # Position P Gain (addr 84) factory default of the X series


@dataclass(frozen=True)
class ServoSpec:
    name: str
    model_number: int
    stall_torque: float          # N.m at `voltage`
    noload_speed: float          # rad/s at `voltage`
    stall_current: float         # A at `voltage` (0 where the servo cannot sense current)
    voltage: float               # V the two figures above are given at
    mass: float                  # kg
    has_current_sensing: bool = True

    def position_stiffness(self, p_gain: float = DEFAULT_P_GAIN, voltage: float | None = None) -> float:
        """N.m/rad of the servo's position loop: the X series' P term gives full PWM (885)
        at 885 / (P/128) ticks of error, where the servo gives its stall torque."""
        stall = self.stall_torque * ((voltage or self.voltage) / self.voltage)
        full_pwm_error = 885.0 / (p_gain / 128.0) * (2.0 * math.pi / 4096.0)
        return stall / full_pwm_error

    @property
    def torque_per_amp(self) -> float:
        """Approximate torque constant at the output (stall torque / stall current)."""
        return self.stall_torque / self.stall_current if self.stall_current > 0 else 0.0


SERVOS: dict[str, ServoSpec] = {
    s.name: s
    for s in (
        ServoSpec("xm430-w350", 1020, 4.1, 46 * RPM, 2.3, 12.0, 0.082),
        ServoSpec("xm430-w210", 1030, 3.0, 77 * RPM, 2.3, 12.0, 0.082),
        ServoSpec("xh430-w350", 1000, 3.4, 46 * RPM, 1.3, 12.0, 0.082),
        ServoSpec("xl430-w250", 1060, 1.5, 61 * RPM, 1.4, 12.0, 0.0572, has_current_sensing=False),
        ServoSpec("xm540-w270", 1120, 10.6, 30 * RPM, 4.4, 12.0, 0.165),
        ServoSpec("xm540-w150", 1130, 7.3, 53 * RPM, 4.4, 12.0, 0.165),
    )
}

BY_MODEL_NUMBER: dict[int, ServoSpec] = {s.model_number: s for s in SERVOS.values()}


def servo(name: str) -> ServoSpec:
    key = name.strip().lower()
    if key not in SERVOS:
        raise KeyError(f"unknown servo model '{name}' (known: {', '.join(sorted(SERVOS))})")
    return SERVOS[key]
