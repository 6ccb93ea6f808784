"""Food held in the spoon: a unilateral spring that resists the width closing on it, and the
study's bowl foods, which the spoon scoops as a heap.

Every number carries its source or the estimate it rests on (``docs/STUDY.md`` gives the
reasoning; the user study is the paper's Sec. 6).
"""
from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class FoodItem:
    """An item of ``width`` (m) across the ribbons and compressive ``stiffness`` (N/m).

    It pushes back with ``k*(width - ly)`` once the sheet's width ``ly`` closes below its
    width; through the four-bar linkage that costs ``k*(width - ly)*lx/ly`` of pull (virtual
    work: ``F_x dlx = F_y (-dly)``). That squeeze is the "damage" the user study asked about.
    A carry needs three more: ``mass`` (kg), the static ``friction`` coefficient against the
    PET sheet, and ``crush`` (N), the squeeze that damages it; ``rolls`` says whether it
    rolls (a sphere) or slides (a cube, a slice, a kernel) out of a rigid spoon.
    """

    name: str
    width: float
    stiffness: float
    source: str = ""
    mass: float = 0.0
    friction: float = 0.0
    crush: float = math.inf
    rolls: bool = False

    def squeeze(self, ly: float) -> float:
        """Squeeze force (N) on the item at sheet width ``ly`` (m)."""
        gap = self.width - ly
        return self.stiffness * gap if gap > 0.0 else 0.0


#: The study's foods (paper Sec. 6). Sizes are typical retail items; stiffness is the
#: small-strain slope of a whole-item compression test, k ~ E*A/h; mass is the item's volume
#: at its density; ``crush`` is the failure stress under one 1 mm ribbon across the item
#: (sheet E's ribbon width times the item's width); friction is the static coefficient of a
#: moist food surface on a smooth polymer. Estimates, each stated in ``docs/STUDY.md``:
FOODS: dict[str, FoodItem] = {f.name: f for f in (
    FoodItem("grape", 18e-3, 1.5e3,
             "table grape, 18 mm; berry compression ~3 N at 2 mm (texture-analyser firmness)",
             mass=3.2e-3, friction=0.35, crush=4.5, rolls=True),
    FoodItem("cheese", 15e-3, 3.0e3,
             "cheddar cube, 15 mm; E ~ 0.2 MPa, k = E*A/h = 0.2e6*2.25e-4/0.015",
             mass=3.7e-3, friction=0.5, crush=3.0),
    FoodItem("sausage", 20e-3, 1.5e3,
             "cooked sausage slice, 20 mm x 10 mm; E ~ 0.1-0.2 MPa on a 10 mm contact",
             mass=3.1e-3, friction=0.3, crush=3.0),
    FoodItem("almond", 13e-3, 2.0e4,
             "almond kernel, 13 mm wide; E ~ 10 MPa on a ~2 mm contact: nearly rigid",
             mass=1.2e-3, friction=0.35, crush=40.0),
)}


@dataclass(frozen=True)
class BulkFood:
    """A food scooped as a heap of grains: ``bulk_density`` (kg/m^3, grains and the air
    between them), ``repose`` (rad), the steepest slope its heap stands at, and ``grain``
    (m), a grain's typical size."""

    name: str
    bulk_density: float
    repose: float
    grain: float
    source: str = ""


#: The study's bowl foods (paper Sec. 6: black beans, uncooked pasta, skittles, almonds),
#: each estimated in ``docs/STUDY.md``.
BULK_FOODS: dict[str, BulkFood] = {f.name: f for f in (
    BulkFood("beans", 800.0, math.radians(25.0), 9e-3,
             "dry black beans: bulk density 750-850 kg/m^3, angle of repose 20-30 deg"),
    BulkFood("pasta", 400.0, math.radians(35.0), 12e-3,
             "uncooked short pasta: bulk density 350-450 kg/m^3; the pieces interlock, "
             "repose 30-40 deg"),
    BulkFood("skittles", 850.0, math.radians(23.0), 12e-3,
             "sugar-shelled lentils, 1.1 g, solid ~1.45 g/cm^3 at ~0.58 packing; smooth "
             "shells roll: repose 20-26 deg"),
    BulkFood("almonds", 600.0, math.radians(32.0), 20e-3,
             "almond kernels: bulk density 550-650 kg/m^3, repose 28-35 deg"),
)}
