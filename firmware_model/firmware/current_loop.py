"""Current loop at the PWM rate: PI with back-EMF feedforward, limits, I2t, overcurrent trip."""
from __future__ import annotations

import enum
from dataclasses import dataclass, field

from protocol.enums import Fault

from .config import BoardConfig


class CurrentLoopError(enum.IntFlag):
    """Faults this part raises (values are the wire's :class:`~protocol.enums.Fault` bits)."""

    NONE = 0
    OVERCURRENT = int(Fault.OVERCURRENT)  #: |i| above the comparator trip: bridge off at once
    OVERTEMP = int(Fault.OVERTEMP)        #: I2t estimate above its fault level


@dataclass
class ThermalModel:
    """First-order winding temperature rise from ``R i^2`` (I2t).

    ``resistance_thermal`` 60 K/W and ``time_constant`` 15 s, typical of a micro motor's
    winding-to-ambient path. Foldback scales the current limit from 1 at ``foldback_start``
    to 0 at ``foldback_end`` (K); ``fault_level`` latches OVERTEMP.
    """

    resistance_thermal: float = 60.0
    time_constant: float = 15.0
    foldback_start: float = 60.0
    foldback_end: float = 80.0
    fault_level: float = 75.0
    rise: float = 0.0

    def update(self, power: float, dt: float) -> float:
        """Advance by ``dt`` with ``power`` (W) in the winding; return the rise (K)."""
        self.rise += dt * (power * self.resistance_thermal - self.rise) / self.time_constant
        return self.rise

    def foldback(self) -> float:
        """Factor in [0, 1] applied to the current limit."""
        if self.rise <= self.foldback_start:
            return 1.0
        span = self.foldback_end - self.foldback_start
        return max(0.0, 1.0 - (self.rise - self.foldback_start) / span)


@dataclass
class CurrentLoop:
    """PI on the measured current plus ``R i_ref + ke w`` feedforward, duty clamped to the
    supply, with anti-windup (the integrator holds while the duty is saturated).

    ``kp`` (V/A) and ``ki`` (V/(A*s)): defaults place the loop at ~1 kHz for R = 4 ohm,
    L = 0.5 mH (``kp = L*w``, ``ki = R*w``). The command is clamped to ``limit`` (A, already
    the lesser of the current limit, the hard limit and the thermal foldback).
    """

    config: BoardConfig
    kp: float = 3.0
    ki: float = 2.4e4
    limit: float = 1.0
    thermal: ThermalModel = field(default_factory=ThermalModel)
    integrator: float = 0.0
    zero_code: float = float(1 << 11)  #: ADC code at zero current, calibrated at boot
    clamped: bool = False
    errors: CurrentLoopError = CurrentLoopError.NONE

    def reset(self) -> None:
        self.integrator = 0.0

    def adc_to_amps(self, code: int) -> float:
        """Measured current (A) from the ADC code, less the zero calibrated at boot."""
        c = self.config
        return (code - self.zero_code) * (2.0 * c.adc_full_scale / (1 << c.adc_bits))

    def update(self, i_ref: float, i_meas: float, speed_est: float, supply: float) -> float:
        """One PWM period: return the duty in [-1, 1] that drives ``i_ref`` (A).

        Checks the overcurrent trip first; on a trip it latches and returns 0.
        """
        c = self.config
        dt = 1.0 / c.pwm_rate
        if abs(i_meas) > c.overcurrent_trip:
            self.errors |= CurrentLoopError.OVERCURRENT
            self.integrator = 0.0
            return 0.0
        self.thermal.update(c.resistance * i_meas * i_meas, dt)
        if self.thermal.rise >= self.thermal.fault_level:
            self.errors |= CurrentLoopError.OVERTEMP
        lim = self.limit * self.thermal.foldback()
        self.clamped = abs(i_ref) > lim
        i_ref = lim if i_ref > lim else (-lim if i_ref < -lim else i_ref)
        err = i_ref - i_meas
        v = self.kp * err + self.integrator + c.ke * speed_est + c.resistance * i_ref
        vmax = supply if supply > 0.1 else 0.1
        duty = v / vmax
        if -1.0 < duty < 1.0 or (duty >= 1.0) != (err > 0.0):
            self.integrator += self.ki * dt * err  # integrate only when not winding up
        return 1.0 if duty > 1.0 else (-1.0 if duty < -1.0 else duty)
