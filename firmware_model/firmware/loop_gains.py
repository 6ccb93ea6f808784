"""The depth loop's factory gains: what the board's measurements drive on.

Homing and the calibration sweep each read the sheet off the drive's current, within a
current cap of their own; they drive on these gains too, whatever the ``depth_*``
registers say, so that a measurement does not depend on how a user tuned the loop for
moves and holds.
"""
from __future__ import annotations

from protocol import params as regmap

#: (kp A/m, ki A/(m s), kd A s/m): the register map's defaults
FACTORY_GAINS: tuple[float, float, float] = (
    regmap.lookup("depth_kp").default, regmap.lookup("depth_ki").default,
    regmap.lookup("depth_kd").default)
