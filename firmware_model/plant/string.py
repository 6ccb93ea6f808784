"""The string: a unilateral spring-damper that can go slack and can break."""
from __future__ import annotations

from dataclasses import dataclass


@dataclass
class String:
    """Braided UHMWPE line (MODEL.md): ``stiffness`` 2.6e4 N/m over the ~40 mm free length,
    ``damping`` 5 N*s/m (lightly damped: a damping ratio ``c / (2 sqrt(k m))`` ~0.011
    against the reflected mass).

    Tension is ``k*s + c*ds/dt`` for stretch ``s > 0`` and exactly 0 otherwise (slack); the
    damping never makes a taut string push. ``broken`` makes it 0 for good.
    """

    stiffness: float = 2.6e4
    damping: float = 5.0
    broken: bool = False

    def tension(self, stretch: float, stretch_rate: float) -> float:
        """Tension (N) for ``stretch`` (m) and its rate (m/s); never negative."""
        if self.broken or stretch <= 0.0:
            return 0.0
        t = self.stiffness * stretch + self.damping * stretch_rate
        return t if t > 0.0 else 0.0
