"""H-bridge: PWM duty in, average terminal voltage out; the supply can sag."""
from __future__ import annotations

from dataclasses import dataclass


@dataclass
class HBridge:
    """A DRV8833-class bridge on a 6 V supply (MODEL.md default actuator).

    ``supply_voltage`` (V) is the nominal supply; ``source_resistance`` (ohm) makes it sag
    with the motor current, as a small battery or a long lead does. ``sag`` (V) is an extra
    drop a scene can set (an undervoltage event). Duty is in [-1, 1]. Average-value model:
    the 20 kHz ripple (up to ~0.15 A peak to peak at 50 % duty) averages out in the torque,
    and a centre-aligned ADC sample, as the firmware takes, reads the average current.
    """

    supply_voltage: float = 6.0
    source_resistance: float = 0.1
    sag: float = 0.0

    def supply(self, current: float) -> float:
        """Supply voltage (V) under a load ``current`` (A), never below 0."""
        v = self.supply_voltage - self.sag - self.source_resistance * abs(current)
        return v if v > 0.0 else 0.0

    def terminal_voltage(self, duty: float, current: float) -> float:
        """Average motor terminal voltage (V) for ``duty`` in [-1, 1] (clamped here)."""
        d = 1.0 if duty > 1.0 else (-1.0 if duty < -1.0 else duty)
        return d * self.supply(current)
