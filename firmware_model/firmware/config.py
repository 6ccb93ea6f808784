"""What the firmware knows of its hardware: nominal constants compiled into the image.

These are the board's *beliefs*, set from datasheets; the plant may differ from them (that is
what the ADC offset, friction and string-stiffness scenes exercise).
"""
from __future__ import annotations

import math
from dataclasses import dataclass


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
    homing_speed: float = 4e-3       #: m/s, reel-in speed while homing
    homing_tension: float = 0.08     #: N, tension that marks the string taut
    homing_max_travel: float = 30e-3  #: m of string reeled without tension -> STRING_SLACK

    @property
    def counts_to_pulley(self) -> float:
        """Metres of string per encoder count (~6.5 um)."""
        return 2.0 * math.pi * self.pulley_radius / (self.counts_per_motor_rev * self.gear_ratio)

    @property
    def force_per_amp(self) -> float:
        """Static string tension (N) per ampere of motor current: ``kt N eta / r``."""
        return self.kt * self.gear_ratio * self.gear_efficiency / self.pulley_radius

    @property
    def reflected_mass(self) -> float:
        """Rotor inertia seen at the string (kg): ``J N^2 eta / r^2`` in current terms."""
        return self.rotor_inertia * self.gear_ratio ** 2 * self.gear_efficiency / \
            self.pulley_radius ** 2

    @property
    def viscous_force_per_speed(self) -> float:
        """Viscous motor friction seen at the string (N per m/s of pull speed)."""
        return self.viscous * (self.gear_ratio / self.pulley_radius) ** 2 * self.gear_efficiency

    @property
    def friction_force(self) -> float:
        """Coulomb friction seen at the string (N)."""
        return self.coulomb * self.gear_ratio * self.gear_efficiency / self.pulley_radius
