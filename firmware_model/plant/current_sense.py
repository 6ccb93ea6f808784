"""Motor current sense: shunt amplifier into a 12-bit ADC."""
from __future__ import annotations

import random
from dataclasses import dataclass, field

from ..kernels import adc_code


@dataclass
class CurrentSense:
    """A bidirectional shunt amplifier centred at mid-scale (INA181-class into a 12-bit ADC).

    ``full_scale`` +-2.5 A over ``bits`` 12 gives 1.22 mA per code. ``offset`` (A) is the
    amplifier's offset error, ``noise`` (A rms) seeded Gaussian noise. The firmware reads the
    code and converts it with its own calibration (it does not know ``offset``).
    """

    full_scale: float = 2.5
    bits: int = 12
    offset: float = 0.0
    noise: float = 0.0
    seed: int = 1
    _rng: random.Random = field(init=False, repr=False)  # (seeded in __post_init__)

    def __post_init__(self) -> None:
        self._rng = random.Random(self.seed)

    @property
    def lsb(self) -> float:
        """Amperes per ADC code."""
        return 2.0 * self.full_scale / (1 << self.bits)

    def read(self, current: float) -> int:
        """ADC code (0 .. 2**bits - 1) for the true ``current`` (A)."""
        i = current + self.offset
        if self.noise:
            i += self._rng.gauss(0.0, self.noise)
        return adc_code(i, self.lsb, self.bits)
