"""Food held in the spoon: a unilateral spring that resists the width closing on it."""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class FoodItem:
    """An item of ``width`` (m) across the ribbons and compressive ``stiffness`` (N/m).

    It pushes back with ``k*(width - ly)`` once the sheet's width ``ly`` closes below its
    width; through the four-bar linkage that costs ``k*(width - ly)*lx/ly`` of pull (virtual
    work: ``F_x dlx = F_y (-dly)``). That squeeze is the "damage" the user study asked about.
    """

    name: str
    width: float
    stiffness: float
    source: str = ""

    def squeeze(self, ly: float) -> float:
        """Squeeze force (N) on the item at sheet width ``ly`` (m)."""
        gap = self.width - ly
        return self.stiffness * gap if gap > 0.0 else 0.0


#: The study's foods (paper Sec. 6). Sizes are typical retail items; stiffness is the
#: small-strain slope of a whole-item compression test, k ~ E*A/h:
FOODS: dict[str, FoodItem] = {f.name: f for f in (
    FoodItem("grape", 18e-3, 1.5e3,
             "table grape, 18 mm; berry compression ~3 N at 2 mm (texture-analyser firmness)"),
    FoodItem("cheese", 15e-3, 3.0e3,
             "cheddar cube, 15 mm; E ~ 0.2 MPa, k = E*A/h = 0.2e6*2.25e-4/0.015"),
    FoodItem("sausage", 20e-3, 1.5e3,
             "cooked sausage slice, 20 mm x 10 mm; E ~ 0.1-0.2 MPa on a 10 mm contact"),
    FoodItem("almond", 13e-3, 2.0e4,
             "almond kernel, 13 mm wide; E ~ 10 MPa on a ~2 mm contact: nearly rigid"),
)}
