"""Magnetic quadrature encoder on the motor shaft, with a 16-bit hardware counter."""
from __future__ import annotations

import random
from dataclasses import dataclass
from typing import NamedTuple

from .. import hot_state as role
from ..kernels import encoder_counter


class EncoderCounterHot(NamedTuple):
    """:class:`Encoder`'s hot state: the counter's value at its last read."""

    counter: int


@dataclass
class Encoder:
    """12 CPR magnetic encoder decoded x4: 48 counts per motor revolution (MODEL.md).

    ``counts(angle)`` quantises the motor angle (floor, as a quadrature counter does) into a
    counter that wraps at 16 bits. ``noise_counts`` adds seeded jitter of +-1 count with that
    probability per read (a hall edge chattering near a transition); ``lost`` freezes the
    counter, as a disconnected cable does.
    """

    cpr: int = role.config(12)
    quadrature: int = role.config(4)
    bits: int = role.config(16)
    noise_counts: float = role.config(0.0)
    lost: bool = role.config(False)
    seed: int = role.config(0)
    #: the counter's value at the last read (a lost encoder keeps showing it)
    counter: int = role.hot(0, init=False, repr=False)
    _rng: random.Random = role.config(None, init=False, repr=False)

    def hot(self) -> EncoderCounterHot:
        return EncoderCounterHot(self.counter)

    def load_hot(self, *, counter: int) -> None:
        """Load the fields of an :class:`EncoderCounterHot`."""
        self.counter = counter

    def __post_init__(self) -> None:
        self.counter = 0  # (a compiled dataclass leaves a field with init=False unset)
        self._rng = random.Random(self.seed)

    @property
    def counts_per_rev(self) -> int:
        return self.cpr * self.quadrature

    def counts(self, motor_angle: float) -> int:
        """The raw counter (0 .. 2**bits - 1) for ``motor_angle`` (rad)."""
        if self.lost:
            return self.counter
        c = encoder_counter(motor_angle, self.counts_per_rev, self.bits)
        if self.noise_counts and self._rng.random() < self.noise_counts:
            # (a count either side, wrapped as the counter wraps)
            c = (c + (1 if self._rng.random() < 0.5 else -1)) & ((1 << self.bits) - 1)
        self.counter = c
        return self.counter
