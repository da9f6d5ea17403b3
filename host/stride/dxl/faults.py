"""Fault injection of the mock servo bus: drop a share of replies, corrupt bytes, add
latency, make IDs silent (hardware errors are raised on the servo itself, see
EmulatedServo.raise_hardware_error). Seeded, so a test sees the same faults every run;
switchable at start (command-line flags) and at run time (control lines on stdin)."""

from __future__ import annotations

import random
from dataclasses import dataclass, field


@dataclass
class Faults:
    drop: float = 0.0          # probability a status packet is not sent
    corrupt: float = 0.0       # probability one byte of a status packet is altered
    latency: float = 0.0       # seconds added before every reply
    silent: set[int] = field(default_factory=set)
    seed: int = 0
    dropped: int = 0
    corrupted: int = 0

    def __post_init__(self) -> None:
        self.check()
        self.rng = random.Random(self.seed)

    def check(self) -> None:
        for name in ("drop", "corrupt"):
            v = getattr(self, name)
            if not 0.0 <= v <= 1.0:
                raise ValueError(f"fault {name} share {v} must be within 0..1")
        if self.latency < 0:
            raise ValueError(f"fault latency {self.latency} s must not be negative")

    def reseed(self, seed: int) -> None:
        self.seed = seed
        self.rng = random.Random(seed)

    def clear(self) -> None:
        self.drop = self.corrupt = self.latency = 0.0
        self.silent.clear()

    def apply(self, reply: bytes) -> bytes | None:
        """The reply as it goes on the wire, or None when dropped."""
        if self.drop and self.rng.random() < self.drop:
            self.dropped += 1
            return None
        if self.corrupt and self.rng.random() < self.corrupt:
            self.corrupted += 1
            b = bytearray(reply)
            i = self.rng.randrange(len(b))
            b[i] ^= self.rng.randrange(1, 256)
            return bytes(b)
        return reply
