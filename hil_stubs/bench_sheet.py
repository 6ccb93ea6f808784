"""The sheet on the bench: the paper's model plus what the model misses.

The paper (Sec. 5) saw the four-bar model miss the width at large pull: "at high strains, the
boundary ribbon not only bends but also stretches, leading to an increased perimeter and
consequently a greater width". The bench sheet models that as a boundary stretch that adds
``stretch * ly0 * (dx/dx_max)^3`` to the width (0 at rest, ``stretch`` of ``ly0`` at collapse);
the depth follows from the wider boundary through the same catenary, so it comes out shallower.
The force is the model's with the sheet's Table I constants: what the fit should recover.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from firmware_model.sheet import catenary
from firmware_model.sheet.kirigami import Sheet


@dataclass(frozen=True)
class BenchSheet:
    sheet: Sheet
    stretch: float = 0.15  #: width gained at the collapse pull, as a fraction of ly0

    def width(self, dx: float) -> float:
        """The true width (m): the model's plus the boundary stretch."""
        model = self.sheet.width(dx)
        return min(self.sheet.ly0, model + self.stretch * self.sheet.ly0 *
                   (dx / self.sheet.dx_max) ** 3)

    def depth(self, dx: float) -> float:
        """The true central depth (m) over the stretched boundary."""
        ly = self.width(dx)
        excess = max(0.0, self.sheet.ly0 / ly - 1.0)
        u = catenary.shape_parameter(excess)
        return self.sheet.ly0 / 2.0 * math.tanh(u / 2.0)

    def force(self, dx: float) -> float:
        """The true pull force (N)."""
        return self.sheet.force(dx)
