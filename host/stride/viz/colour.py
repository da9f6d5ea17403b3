"""The torque colouring the paper's users saw, shared by the dashboard, the log figures and
the rendered robot: white at no torque through blue as required torque approaches the
available strength, red beyond it."""

from __future__ import annotations

import math

WHITE = (1.0, 1.0, 1.0)
BLUE = (0.10, 0.30, 1.00)
RED = (0.86, 0.08, 0.08)


def torque_colour(ratio: float) -> tuple[float, float, float]:
    """RGB in 0..1 from |required| / available torque (JointTorque.ratio)."""
    if not math.isfinite(ratio) or ratio < 0:
        ratio = 0.0
    if ratio > 1.0:
        return RED
    return tuple(w + (b - w) * ratio for w, b in zip(WHITE, BLUE))  # type: ignore[return-value]


def hex_colour(rgb: tuple[float, float, float]) -> str:
    return "#" + "".join(f"{round(255 * max(0.0, min(1.0, c))):02x}" for c in rgb)


def load_edge(mass: float, density: float = 1000.0) -> float:
    """Edge (m) of the cube drawn for a load: the cube of water of that mass."""
    return (max(mass, 0.0) / density) ** (1.0 / 3.0)
