"""The robot arm's carry, as the spoon feels it: the effective gravity in the spoon's frame.

A carry is the paper's table crossing (Sec. 6: a UR5 carries the utensil to a container
across the table, about 0.5 m): a minimum-jerk move of ``distance`` along the spoon's long
axis (the pull's, x) in ``duration``, a lift of ``lift`` and back down on the way
(``(1 - cos 2 pi tau) / 2``: zero speed at both ends), and a pitch excursion of ``pitch``
and back (``sin^2 pi tau``), the orientation change a user makes on the way. The food feels
``g - a``: gravity less the arm's acceleration (the pitch's own angular acceleration at a
spoon ~0.1 m from the wrist, ~0.1 m/s^2, is left out: an eighth of the carry's).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

GRAVITY = 9.80665  #: m/s^2, standard


class SpoonGravity(NamedTuple):
    """The effective gravity in the spoon's frame (m/s^2): ``out`` along the axis out of the
    bowl's opening (positive pulls the food out: +g for a still spoon facing down, -g facing
    up), ``side_x`` and ``side_y`` in the rim's plane (x along the pull, y along the ribbons)."""

    out: float
    side_x: float
    side_y: float

    @property
    def tilt(self) -> float:
        """rad between the effective gravity and the axis into the bowl (0: level, still)."""
        return math.atan2(math.hypot(self.side_x, self.side_y), -self.out)

    @property
    def magnitude(self) -> float:
        return math.sqrt(self.out * self.out + self.side_x * self.side_x +
                         self.side_y * self.side_y)


@dataclass(frozen=True)
class Carry:
    """One carry: ``distance`` (m) in ``duration`` (s), ``lift`` (m) up and back, ``pitch``
    (rad) out and back; ``facing_down`` (a pick: the opening toward the plate)."""

    distance: float = 0.5
    duration: float = 2.0
    lift: float = 0.1
    pitch: float = math.radians(15.0)
    facing_down: bool = True

    def position(self, t: float) -> tuple[float, float]:
        """(x, z) in m of the spoon, ``t`` s from the carry's start (clamped to it)."""
        tau = min(max(t / self.duration, 0.0), 1.0)
        x = self.distance * tau ** 3 * (10.0 - 15.0 * tau + 6.0 * tau * tau)
        return x, self.lift * (1.0 - math.cos(2.0 * math.pi * tau)) / 2.0

    def acceleration(self, t: float) -> tuple[float, float]:
        """(a_x, a_z) in m/s^2 in the world, ``t`` s from the carry's start (0 outside)."""
        if not 0.0 <= t <= self.duration:
            return 0.0, 0.0
        tau, T = t / self.duration, self.duration
        a_x = self.distance / T ** 2 * (60.0 * tau - 180.0 * tau ** 2 + 120.0 * tau ** 3)
        a_z = self.lift * 2.0 * math.pi ** 2 / T ** 2 * math.cos(2.0 * math.pi * tau)
        return a_x, a_z

    def pitch_at(self, t: float) -> float:
        """rad of pitch (about y), ``t`` s from the carry's start."""
        tau = min(max(t / self.duration, 0.0), 1.0)
        return self.pitch * math.sin(math.pi * tau) ** 2

    @property
    def peak_acceleration(self) -> float:
        """m/s^2 of the minimum-jerk move's peak: ``10 / sqrt 3 * D / T^2``."""
        return 10.0 / math.sqrt(3.0) * self.distance / self.duration ** 2

    def gravity(self, t: float) -> SpoonGravity:
        """The effective gravity ``g - a`` in the spoon's frame at ``t`` s."""
        a_x, a_z = self.acceleration(t)
        g_x, g_z = -a_x, -GRAVITY - a_z  # (world: x along the carry, z up)
        theta = self.pitch_at(t)
        c, s = math.cos(theta), math.sin(theta)
        # the spoon's axes pitched by theta about y: x' = (c, -s), z' = (s, c) in (x, z)
        along_x, along_z = c * g_x - s * g_z, s * g_x + c * g_z
        if self.facing_down:  # the opening looks along -z'
            return SpoonGravity(-along_z, along_x, 0.0)
        return SpoonGravity(along_z, along_x, 0.0)


#: the carry a lab's robot makes by default: 0.5 m in 2 s (peak 0.72 m/s^2)
DEFAULT_CARRY = Carry()
