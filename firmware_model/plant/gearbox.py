"""Spur gearbox between motor shaft and pulley."""
from __future__ import annotations

from dataclasses import dataclass


@dataclass
class Gearbox:
    """``ratio`` 100:1 and ``efficiency`` 0.6 (MODEL.md; Pololu lists ~60 % for 100:1 micro
    metal gearboxes at rated load). ``backlash`` (rad at the output) is a dead band in which
    the output does not follow the motor; 0 by default, a scene may set ~1 deg.

    Efficiency is modelled as a fixed factor on the torque the load reflects to the motor
    (``T r / (N eta)``): right when the motor drives the load, conservative when the sheet
    back-drives it (a real spur train back-drives with similar losses).
    """

    ratio: float = 100.0
    efficiency: float = 0.6
    backlash: float = 0.0
