"""The bowl the sheet makes, and how much of a heap of grains it holds under a tilt.

The sheet's model (MODEL.md) gives, at each pull, the boundary ``lx`` by ``ly`` and the
depth ``lz``, and each ribbon's depth in proportion to its rest length: ``lz sqrt(1 - s^2)``
for the ribbon at ``s = 2x/lx``. Each ribbon is taken as a parabola across its span (the
paper's catenary, within a few per cent at these depths), so the bowl below the rim plane is

    depth(x, y) = lz sqrt(1 - s^2) (1 - y^2 / Y_s^2),   Y_s = (ly/2) sqrt(1 - s^2),

whose volume is ``(4/9) lx ly lz`` in closed form.

A heap of grains stands on the rim at its angle of repose ``theta``: the highest surface it can
keep rises from every rim point at no more than ``tan theta`` per metre of horizontal distance
(the sand-pile bound: the surface over a point is the least, over the rim, of the rim's height
plus ``tan theta`` times the distance). Under an effective gravity tilted ``beta`` from the
bowl's axis, the rim's far side drops and the heap keeps what that bound leaves; a bowl filled
level to its rim spills first at ``beta = theta``. Evaluated on a grid (:data:`GRID` points
across, :data:`RIM` points round the rim): ``tests/test_study.py`` holds it to the closed forms
(the bowl's volume, a cone on a round rim, the onset).
"""
from __future__ import annotations

import functools
import math
from typing import NamedTuple

import numpy as np

from firmware_model.sheet.kirigami import Sheet

GRID = 31  #: grid points across each axis of the rim
RIM = 96  #: points round the rim
TILT_STEP = math.radians(0.25)  #: rad: the tilts a capacity is evaluated at


class Bowl(NamedTuple):
    """A bowl's rim ``lx`` by ``ly`` (m, full axes; x along the pull) and its depth ``lz`` (m)."""

    lx: float
    ly: float
    lz: float

    @classmethod
    def of_sheet(cls, sheet: Sheet, dx: float) -> "Bowl":
        """The sheet's bowl at pull ``dx`` (m)."""
        g = sheet.geometry(min(max(dx, 0.0), sheet.model_top))
        return cls(float(g.lx), float(g.ly), float(g.lz))

    @property
    def volume(self) -> float:
        """m^3 below the rim plane: ``(4/9) lx ly lz``."""
        return 4.0 / 9.0 * self.lx * self.ly * self.lz

    def depth_at(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """m below the rim plane at (x, y) (0 outside the rim)."""
        s = np.clip(2.0 * x / self.lx, -1.0, 1.0)
        root = np.sqrt(1.0 - s * s)
        half = 0.5 * self.ly * root
        inside = np.abs(y) < half
        safe = np.where(inside, half, 1.0)
        return np.where(inside, self.lz * root * (1.0 - (y / safe) ** 2), 0.0)

    def chord_slope(self, direction: float) -> float:
        """The mean slope from the deepest point to the rim along ``direction`` (rad from
        +x): ``lz / R`` with ``R`` the rim's radius there."""
        a, b = self.lx / 2.0, self.ly / 2.0
        c, s = math.cos(direction), math.sin(direction)
        return self.lz * math.hypot(c / a, s / b)

    def capacity(self, repose: float, tilt: float = 0.0, direction: float = 0.0) -> float:
        """m^3 of grains of angle of repose ``repose`` (rad) the bowl keeps with the effective
        gravity tilted ``tilt`` (rad) from its axis, toward ``direction`` (rad from +x in the
        rim's plane): the heap included."""
        # (on steps of TILT_STEP, rounded up: never more than it keeps; the shape to 1 um)
        step = TILT_STEP
        return _capacity(round(self.lx, 6), round(self.ly, 6), round(self.lz, 6),
                         round(repose, 6), math.ceil(tilt / step - 1e-9) * step,
                         round(direction, 4))


@functools.lru_cache(maxsize=4096)
def _capacity(lx: float, ly: float, lz: float, repose: float, tilt: float,
              direction: float) -> float:
    a, b = lx / 2.0, ly / 2.0
    u = (np.arange(GRID) + 0.5) / GRID * 2.0 - 1.0
    gx, gy = np.meshgrid(u * a, u * b, indexing="ij")
    inside = (gx / a) ** 2 + (gy / b) ** 2 < 1.0
    px, py = gx[inside], gy[inside]
    cell = (2.0 * a / GRID) * (2.0 * b / GRID)
    phi = 2.0 * math.pi * np.arange(RIM) / RIM
    qx, qy = a * np.cos(phi), b * np.sin(phi)
    ux, uy = math.cos(direction), math.sin(direction)
    cb, sb = math.cos(tilt), math.sin(tilt)
    # world height of a point of the rim's plane: the side gravity leans toward is lower
    def world(x, y):
        return -(x * ux + y * uy) * sb
    along = (px[:, None] - qx[None, :]) * ux + (py[:, None] - qy[None, :]) * uy
    across = (px[:, None] - qx[None, :]) * -uy + (py[:, None] - qy[None, :]) * ux
    horizontal = np.sqrt((along * cb) ** 2 + across ** 2)
    surface = np.min(world(qx, qy)[None, :] + math.tan(repose) * horizontal, axis=1)
    # along the bowl's axis through each point: from its floor up to that surface
    top = (surface + (px * ux + py * uy) * sb) / cb
    floor = -Bowl(lx, ly, lz).depth_at(px, py)
    return float(np.sum(np.clip(top - floor, 0.0, None)) * cell)
