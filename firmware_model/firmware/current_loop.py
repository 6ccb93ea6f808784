"""Current loop at the PWM rate: PI with back-EMF feedforward, limits, I2t, overcurrent trip."""
from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import NamedTuple

from protocol.enums import Fault

from .. import hot_state as role
from ..kernels import current_pi, thermal_rise
from .config import BoardConfig

#: V. The duty is the voltage over the supply, and the supply reads at least this: a dead
#: supply (0 V) would divide by zero
MIN_SUPPLY = 0.1


class CurrentLoopError(enum.IntFlag):
    """Faults this part raises (values are the wire's :class:`~protocol.enums.Fault` bits)."""

    NONE = 0
    OVERCURRENT = int(Fault.OVERCURRENT)  #: |i| above the comparator trip: bridge off at once
    OVERTEMP = int(Fault.OVERTEMP)        #: I2t estimate above its fault level


class ThermalHot(NamedTuple):
    """:class:`ThermalModel`'s hot state."""

    rise: float


class CurrentLoopHot(NamedTuple):
    """:class:`CurrentLoop`'s hot state."""

    limit: float
    integrator: float
    clamped: bool


@dataclass
class ThermalModel:
    """First-order winding temperature rise from ``R i^2`` (I2t).

    ``resistance_thermal`` 60 K/W and ``time_constant`` 15 s, typical of a micro motor's
    winding-to-ambient path. Foldback scales the current limit from 1 at ``foldback_start``
    to 0 at ``foldback_end`` (K); ``fault_level`` latches OVERTEMP.
    """

    resistance_thermal: float = role.config(60.0)
    time_constant: float = role.config(15.0)
    foldback_start: float = role.config(60.0)
    foldback_end: float = role.config(80.0)
    fault_level: float = role.config(75.0)
    rise: float = role.hot(0.0)  #: K over ambient

    def hot(self) -> ThermalHot:
        return ThermalHot(self.rise)

    def load_hot(self, *, rise: float) -> None:
        """Load the fields of a :class:`ThermalHot`."""
        self.rise = rise

    def update(self, power: float, dt: float) -> float:
        """Advance by ``dt`` with ``power`` (W) in the winding; return the rise (K)."""
        self.rise = thermal_rise(self.rise, power, self.resistance_thermal,
                                 self.time_constant, dt)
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

    config: BoardConfig = role.config()
    kp: float = role.config(3.0)
    ki: float = role.config(2.4e4)
    limit: float = role.hot(1.0)            #: A, set by the firmware every depth tick
    thermal: ThermalModel = role.config(default_factory=ThermalModel)  #: (its own record)
    integrator: float = role.hot(0.0)       #: V
    zero_code: float = role.config(float(1 << 11))  #: ADC code at zero current, calibrated at boot
    clamped: bool = role.hot(False)         #: the last command was past the limit
    errors: CurrentLoopError = role.config(CurrentLoopError.NONE)

    def hot(self) -> CurrentLoopHot:
        return CurrentLoopHot(self.limit, self.integrator, self.clamped)

    def load_hot(self, *, limit: float, integrator: float, clamped: bool) -> None:
        """Load the fields of a :class:`CurrentLoopHot`."""
        self.limit, self.integrator, self.clamped = limit, integrator, clamped

    def reset(self) -> None:
        self.integrator = 0.0

    def set_gains(self, kp: float, ki: float) -> None:
        """The PI's gains: ``kp`` V/A, ``ki`` V/(A s)."""
        self.kp, self.ki = kp, ki

    def set_limit(self, limit: float) -> None:
        """The current limit (A) the next periods clamp the command to."""
        self.limit = limit

    def set_zero(self, code: float) -> None:
        """The ADC code at zero current, as calibrated at boot."""
        self.zero_code = code

    def clear_errors(self) -> None:
        """A fault cleared: the loop's latched errors go."""
        self.errors = CurrentLoopError.NONE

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
        duty, self.integrator = current_pi(
            i_ref, i_meas, self.integrator, self.kp, self.ki * dt, c.ke * speed_est,
            c.resistance * i_ref, supply if supply > MIN_SUPPLY else MIN_SUPPLY)
        return duty
