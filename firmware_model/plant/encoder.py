"""Magnetic quadrature encoder on the motor shaft, with a 16-bit hardware counter."""
from __future__ import annotations

import math
import random
from dataclasses import dataclass, field


@dataclass
class Encoder:
    """12 CPR magnetic encoder decoded x4: 48 counts per motor revolution (MODEL.md).

    ``counts(angle)`` quantises the motor angle (floor, as a quadrature counter does) into a
    counter that wraps at 16 bits. ``noise_counts`` adds seeded jitter of +-1 count with that
    probability per read (a hall edge chattering near a transition); ``lost`` freezes the
    counter, as a disconnected cable does.
    """

    cpr: int = 12
    quadrature: int = 4
    bits: int = 16
    noise_counts: float = 0.0
    lost: bool = False
    seed: int = 0
    _frozen: int = field(default=0, init=False, repr=False)
    _rng: random.Random = field(default=None, init=False, repr=False)

    def __post_init__(self) -> None:
        self._rng = random.Random(self.seed)

    @property
    def counts_per_rev(self) -> int:
        return self.cpr * self.quadrature

    def counts(self, motor_angle: float) -> int:
        """The raw counter (0 .. 2**bits - 1) for ``motor_angle`` (rad)."""
        if self.lost:
            return self._frozen
        c = math.floor(motor_angle * self.counts_per_rev / (2.0 * math.pi))
        if self.noise_counts and self._rng.random() < self.noise_counts:
            c += 1 if self._rng.random() < 0.5 else -1
        self._frozen = c & ((1 << self.bits) - 1)
        return self._frozen
