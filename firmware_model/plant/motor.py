"""Brushed DC motor: electrical and mechanical parameters, and the electrical step."""
from __future__ import annotations

import math
from dataclasses import dataclass

from ..kernels import kinetic_friction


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

    def friction_torque(self, speed: float) -> float:
        """Coulomb plus viscous torque (N*m) opposing a non-zero ``speed`` (rad/s)."""
        return kinetic_friction(self.coulomb, self.viscous, speed)

    def kick(self, speed: float, torque: float, dt: float) -> float:
        """The shaft speed (rad/s) after ``dt`` s of ``torque`` (N*m) from ``speed``, with
        stick-slip: a shaft at rest stays there while static friction can hold the torque,
        and friction stops a slowing shaft at 0 instead of reversing it."""
        if speed == 0.0:  # at the zero already
            return self.through_zero(speed, torque, dt)
        friction = kinetic_friction(self.coulomb, self.viscous, speed)
        new = speed + dt * (torque - friction) / self.inertia
        if (new > 0.0) != (speed > 0.0):
            return self.through_zero(speed, torque, dt)
        return new

    def through_zero(self, speed: float, torque: float, dt: float) -> float:
        """The speed after ``dt`` for a shaft that reaches 0 within it: stuck if static
        friction holds ``torque``, else reversed, with friction turned round at the zero
        (applying the old direction's friction for the whole ``dt`` would over-drive the
        reversal by up to ``2 coulomb dt / J``); from rest, friction opposes the torque that
        breaks the shaft loose."""
        if abs(torque) <= self.coulomb:
            return 0.0
        to_zero = speed * self.inertia / (self.friction_torque(speed) - torque)
        return (dt - to_zero) * (torque - math.copysign(self.coulomb, torque)) / self.inertia

