"""What holds a food in the spoon on the way across: the grip's wedge facing down, the bowl's
shape facing up.

**Facing down (Kiri-Spoon's pick).** The ribbons close on the item at its width and press it
with the squeeze ``N`` from each side. Where they touch sets the contact normal's angle
``alpha`` above the item's equator: the item (radius ``r``) pushed up into the bowl of depth
``d`` meets the rim ``d - r`` below its centre, so ``sin alpha = (d - r) / r``. A load ``F``
pulling it out of the opening is held by the two contacts as a wedge with friction
(``phi = atan mu``)::

    F_hold = 2 N tan(alpha + phi)        (caged, any F, once alpha + phi >= 90 deg)

The load presses the item into contacts below its equator and pulls it from contacts above:
each contact's normal force changes by the load's component along it, ``F sin(alpha) / 2``.
That is the squeeze the sheet, and so the board's grip loop, sees of the carry.

**Facing up (a rigid spoon's pick).** The item sits at the bowl's bottom. It leaves when the
effective gravity tilts past the bowl's mean slope to the rim in that direction (``lz / R``,
:meth:`~.bowl.Bowl.chord_slope`), and past the friction angle as well if it slides rather
than rolls.
"""
from __future__ import annotations

import math

from firmware_model.plant import FoodItem

from .bowl import Bowl


def contact_angle(food: FoodItem, depth: float) -> float:
    """rad of the contact normal above the item's equator, in a bowl ``depth`` m deep."""
    r = food.width / 2.0
    return math.asin(min(max((depth - r) / r, -1.0), 1.0))


def grip_hold(food: FoodItem, squeeze: float, depth: float) -> float:
    """N of outward load the grip holds at ``squeeze`` (N a side) and ``depth`` (m);
    ``math.inf`` when the wedge locks."""
    angle = contact_angle(food, depth) + math.atan(food.friction)
    if squeeze <= 0.0:
        return 0.0
    if angle >= math.pi / 2.0:
        return math.inf
    return max(2.0 * squeeze * math.tan(angle), 0.0)


def load_on_contacts(food: FoodItem, load: float, depth: float) -> float:
    """N each contact's normal force changes by under an outward ``load`` (N)."""
    return load * math.sin(contact_angle(food, depth)) / 2.0


def escape_tilt(food: FoodItem, bowl: Bowl, direction: float) -> float:
    """rad of tilt toward ``direction`` (rad from +x) at which the item leaves a rigid bowl."""
    slope = math.atan(bowl.chord_slope(direction))
    return slope if food.rolls else slope + math.atan(food.friction)
