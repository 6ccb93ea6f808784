"""A study scene's MCAP: the board and the plant's truth (:class:`McapTrace`), and beside
them ``/truth/gravity``, the effective gravity in the spoon's frame, and ``/truth/food``,
what the food's hold and the load come to."""
from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING

from firmware_model.scenes.mcap_trace import McapTrace, object_schema

from .arm import SpoonGravity

if TYPE_CHECKING:  # pragma: no cover
    from firmware_model.sim.simulator import Simulator

GRAVITY_TOPIC, FOOD_TOPIC = "/truth/gravity", "/truth/food"
GRAVITY_SCHEMA = object_schema(
    "kirispoon.SpoonGravity",
    "the effective gravity (g less the arm's acceleration) in the spoon's frame",
    {"out": "along the axis out of the opening [m/s^2]",
     "side_x": "in the rim's plane, along the pull [m/s^2]",
     "side_y": "in the rim's plane, along the ribbons [m/s^2]",
     "tilt": "from the axis into the bowl [rad]", "pitch": "the arm's pitch [rad]"})
FOOD_SCHEMA = object_schema(
    "kirispoon.FoodState",
    "the food in the spoon: what it still holds and how near it came to losing it",
    {"held": "kg of an item, or m^3 of a scoop, still held",
     "hold_margin": "least ratio of holding to needed so far"}, booleans=("dropped",))


class StudyTrace(McapTrace):
    """:class:`McapTrace` with the carry's two topics."""

    def __init__(self, path: Path | str, scene: str):
        super().__init__(path, scene)
        for name, sch in ((GRAVITY_TOPIC, GRAVITY_SCHEMA), (FOOD_TOPIC, FOOD_SCHEMA)):
            self._channels[name] = self._channel(name, sch)
            self.counts[name] = 0

    def study(self, sim: "Simulator", g: SpoonGravity, watch, pitch: float) -> None:
        """The carry's state at this millisecond."""
        stamp = round(sim.time * 1e9)
        self._write(GRAVITY_TOPIC, stamp, json.dumps(
            {"out": g.out, "side_x": g.side_x, "side_y": g.side_y, "tilt": g.tilt,
             "pitch": pitch}).encode())
        margin = watch.hold_margin
        self._write(FOOD_TOPIC, stamp, json.dumps(
            {"held": watch.held, "hold_margin": margin if margin < 1e300 else 1e300,
             "dropped": watch.dropped_at is not None}).encode())
