"""What the bench code needs of each instrument; real and simulated ones implement these."""
from __future__ import annotations

from abc import ABC, abstractmethod


class Stage(ABC):
    """A lead-screw stage pulling the sheet's free end. Positions in metres from home."""

    @abstractmethod
    def move_to(self, position: float) -> None:
        """Move and wait until the stage is still at ``position`` (m)."""

    @abstractmethod
    def position(self) -> float:
        """Where the stage reports it is (m)."""


class LoadCell(ABC):
    """A load cell in line with the pull. Newtons."""

    @abstractmethod
    def read(self, samples: int = 10) -> float:
        """Mean of ``samples`` readings (N), after the tare."""

    @abstractmethod
    def tare(self, samples: int = 20) -> None:
        """Take the present load as zero."""


class DimensionGauge(ABC):
    """Calipers, a camera or a depth gauge: the sheet's ``(lx, ly, lz)`` in metres."""

    @abstractmethod
    def measure(self) -> tuple[float, float, float]:
        """Length along the pull, width along the ribbons, depth of the bowl (m)."""


class PowerSwitch(ABC):
    """Switches the board under test's supply."""

    @abstractmethod
    def off(self) -> None: ...

    @abstractmethod
    def on(self) -> None: ...

    def cycle(self) -> None:
        self.off()
        self.on()
