"""What the firmware knows of its hardware: nominal constants compiled into the image.

These are the board's *beliefs*, set from datasheets; the plant may differ from them (that is
what the ADC offset, friction and string-stiffness scenes exercise).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from ..errors import ConfigError
from .detectors import DetectorConfig
from .calibration import CalibrationConfig
from .homing_config import HomingConfig


@dataclass(frozen=True)
class BoardConfig:
    """Rates in Hz, SI units elsewhere."""

    pwm_rate: int = 10_000           #: current loop and PWM update rate
    depth_rate: int = 1_000          #: depth loop, trajectory and message rate
    kt: float = 1.5e-3               #: N*m/A
    ke: float = 1.5e-3               #: V*s/rad
    resistance: float = 4.0          #: ohm
    inductance: float = 0.5e-3       #: H
    rotor_inertia: float = 8e-9      #: kg*m^2
    coulomb: float = 5e-5            #: N*m, friction estimate at the motor
    viscous: float = 1.0e-8          #: N*m*s/rad
    gear_ratio: float = 100.0
    gear_efficiency: float = 0.6
    pulley_radius: float = 5e-3      #: m
    counts_per_motor_rev: int = 48   #: 12 CPR x4
    string_stiffness: float = 2.6e4  #: N/m, for stretch compensation
    sheet_viscosity: float = 0.2     #: N*s/m
    adc_full_scale: float = 2.5      #: A, current sense +- full scale
    adc_bits: int = 12
    overcurrent_trip: float = 1.8    #: A, 1.5x the current hard limit: a hardware comparator
    undervoltage: float = 4.5        #: V
    #: A per m/s of a grip's rotor speed past its creep speed: 1.1 kN s/m at the string, which
    #: brakes the 1.9 kg rotor's impact on food with a 1.8 ms time constant, stable at the
    #: 1 ms depth tick (0.56 of the speed taken out a tick)
    grip_damping: float = 60.0
    #: The share of what the current limit gives past the sheet's force at the stroke limit
    #: and the gear friction that a plan's acceleration may take: the rest is the PID's to
    #: correct with. A plan the drive cannot follow leaves the rotor behind, and the PID,
    #: wound up, then throws it ahead (34 m/s^2 on a release from 12 mm: -151 mm/s against
    #: a plan of -112, whose residual read as a STRING_BREAK; 6.8 m/s^2 written mid-move,
    #: 0.94 of contact's threshold). 0.6 of the factory 1 A is 4.4 m/s^2, above the factory
    #: ``accel_limit`` of 4
    accel_current_share: float = 0.6
    #: m/s^2: the least a plan accelerates at whatever the current limit (one too low to
    #: move the sheet at the stroke limit leaves a slow plan, not none)
    least_accel: float = 0.5
    #: N: how far under the tension a move can pull (the tension cap's or the current
    #: limit's) the sheet's own force must stay at the deepest pull a command may ask for,
    #: so that the depth loop still has something to arrive and hold with
    reach_margin: float = 0.2
    homing: HomingConfig = field(default_factory=HomingConfig)
    calibration: CalibrationConfig = field(default_factory=CalibrationConfig)
    detectors: DetectorConfig = field(default_factory=DetectorConfig)

    # derived constants, computed once (the control loops read them every cycle)
    decimation: int = field(init=False)               #: PWM cycles per depth tick (10)
    counts_to_pulley: float = field(init=False)        #: m of string per count (~6.5 um)
    force_per_amp: float = field(init=False)           #: N of tension per A: kt N eta / r
    reflected_mass: float = field(init=False)          #: kg at the string: J N^2 eta / r^2
    viscous_force_per_speed: float = field(init=False)  #: N per m/s of viscous friction
    friction_force: float = field(init=False)          #: N of Coulomb friction at the string

    def __post_init__(self) -> None:
        n, r, eta = self.gear_ratio, self.pulley_radius, self.gear_efficiency
        if self.pwm_rate % self.depth_rate:
            raise ConfigError(f"pwm_rate {self.pwm_rate} Hz must be a multiple of depth_rate "
                              f"{self.depth_rate} Hz")
        # (object: a float-typed dict would hold the int decimation as a float, compiled)
        derived: dict[str, object] = {
            "decimation": self.pwm_rate // self.depth_rate,
            "counts_to_pulley": 2.0 * math.pi * r / (self.counts_per_motor_rev * n),
            "force_per_amp": self.kt * n * eta / r,
            "reflected_mass": self.rotor_inertia * n * n * eta / (r * r),
            "viscous_force_per_speed": self.viscous * (n / r) ** 2 * eta,
            "friction_force": self.coulomb * n * eta / r,
        }
        for name, value in derived.items():
            object.__setattr__(self, name, value)
