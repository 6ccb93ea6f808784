"""Brushed DC motor: electrical and mechanical parameters, and the electrical step."""
from __future__ import annotations

import math
from dataclasses import dataclass

from ..kernels import shaft_kick


@dataclass
class DCMotor:
    """N20-class micro gearmotor at the motor shaft (MODEL.md defaults).

    ``resistance`` (ohm) 4, ``inductance`` (H) 0.5e-3, ``kt`` (N*m/A) = ``ke`` (V*s/rad) 1.5e-3,
    ``inertia`` (kg*m^2) 8e-9. Friction: ``coulomb`` 5e-5 N*m and ``viscous`` 1.0e-8
    N*m*s/rad; together they draw the ~60 mA no-load current that N20 datasheets list at 6 V
    (Pololu 100:1 micro metal gearmotor: 0.06 A no-load, ~1.5 A stall), which also puts the
    no-load speed near 3800 rad/s and a full 14 mm stroke near 70 ms (MODEL.md).
    """

    resistance: float = 4.0
    inductance: float = 0.5e-3
    kt: float = 1.5e-3
    ke: float = 1.5e-3
    inertia: float = 8e-9
    coulomb: float = 5e-5
    viscous: float = 1.0e-8

    @property
    def electrical_time_constant(self) -> float:
        """``L/R`` in seconds."""
        return self.inductance / self.resistance

    def current_decay(self, dt: float) -> float:
        """``exp(-R dt / L)``: the exact zero-order-hold step of the R-L circuit.

        With the speed held over the step, ``i' = i_inf + (i - i_inf) * decay`` and
        ``i_inf = (v - ke*w)/R`` is exact for any ``dt``, where explicit Euler goes unstable
        once ``dt > 2 L/R`` (0.25 ms here: only just above the 0.1 ms cycle).
        """
        return math.exp(-dt / self.electrical_time_constant)

    def kick(self, speed: float, torque: float, dt: float) -> float:
        """The shaft speed (rad/s) after ``dt`` s of ``torque`` (N*m) from ``speed``, with
        stick-slip (:func:`firmware_model.kernels.shaft_kick`)."""
        return shaft_kick(speed, torque, dt, self.coulomb, self.viscous, self.inertia)
