"""Encoder decoding: 16-bit counter -> extended count -> pulley -> string -> pull ``dx``."""
from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import NamedTuple

from protocol.enums import Fault

from .. import hot_state as role
from ..kernels import kinetic_friction, pll_step
from .config import BoardConfig
from .tension_observer import STILL_SPEED

#: counts/s of shaft speed, by the back-EMF, above which still counts mean a frozen encoder
FROZEN_EMF_RATE = 500.0
#: s of still counts at that speed before ENCODER latches
FROZEN_TRIP = 5e-3


def back_emf_speed(c: BoardConfig, duty: float, supply: float, current: float) -> float:
    """The motor shaft's speed (rad/s) the back-EMF gives: the applied voltage
    (``duty`` x ``supply`` V) less the winding's drop at ``current`` (A), over ``ke``. What
    the PLL takes beside the counts, and what tells a frozen counter from a still shaft."""
    return (duty * supply - c.resistance * current) / c.ke


def pll_net_force(c: BoardConfig, current: float, load: float, speed: float) -> float:
    """The net force (N, at the string) the measured ``current`` (A) gives against the
    model's ``load`` (N) at pull ``speed`` (m/s): the PLL's predicted acceleration is this
    over the reflected mass, so its speed does not lag a speed change. Moving, less the gear
    friction the way it turns and the viscous drag; at rest inside the stiction band, none
    (nothing accelerates); at rest beyond it, what the friction leaves."""
    net = c.force_per_amp * current - load
    if abs(speed) > STILL_SPEED:
        return net - kinetic_friction(c.friction_force, c.viscous_force_per_speed, speed)
    if abs(net) <= c.friction_force:
        return 0.0
    return net - math.copysign(c.friction_force, net)


class EncoderError(enum.IntFlag):
    NONE = 0
    FROZEN = int(Fault.ENCODER)  #: counts frozen while the back-EMF says the shaft turns


class EncoderHot(NamedTuple):
    """:class:`EncoderDecoder`'s hot state."""

    extended_count: int
    last_raw: int | None
    pos_est: float
    vel_est: float
    frozen_time: float


@dataclass
class EncoderDecoder:
    """Unwraps the hardware counter and tracks position and speed with a PLL (as ODrive does).

    ``pll_bandwidth`` (rad/s) 800: the speed estimate's bandwidth at 10 kHz; it smooths the
    6.5 um count steps that a plain difference turns into 65 mm/s of noise per count per ms.
    ``home_offset`` (m) is set by homing: ``dx = string wound - stretch + home_offset``.
    """

    config: BoardConfig = role.config()
    pll_bandwidth: float = role.config(800.0)
    extended_count: int = role.hot(0)          #: the count, extended (unwrapped)
    last_raw: int | None = role.hot(None)      #: the counter's last read (None before the first)
    pos_est: float = role.hot(0.0)             #: counts, PLL estimate
    vel_est: float = role.hot(0.0)             #: counts/s, PLL estimate
    home_offset: float = role.config(0.0)      #: m, set by homing
    frozen_time: float = role.hot(0.0)         #: s the counts have been still at speed
    errors: EncoderError = role.config(EncoderError.NONE)

    def hot(self) -> EncoderHot:
        return EncoderHot(self.extended_count, self.last_raw, self.pos_est, self.vel_est,
                          self.frozen_time)

    def load_hot(self, *, extended_count: int, last_raw: int | None, pos_est: float,
                 vel_est: float, frozen_time: float) -> None:
        """Load the fields of an :class:`EncoderHot` (``load_hot(**record._asdict())``)."""
        self.extended_count, self.last_raw, self.pos_est, self.vel_est, self.frozen_time = \
            extended_count, last_raw, pos_est, vel_est, frozen_time

    def update(self, raw: int, emf_speed: float, accel_ref: float = 0.0) -> None:
        """Take one counter read (0..65535), the back-EMF speed estimate (rad/s) and the
        predicted pulley acceleration (m/s^2, from the current and the load model), fed
        forward so the PLL does not lag a speed change (a plain type-2 PLL trails a
        4 m/s^2 ramp by ~6 mm/s)."""
        c = self.config
        dt = 1.0 / c.pwm_rate
        if self.last_raw is None:
            self.last_raw = raw
            self.pos_est = float(self.extended_count)
        delta = (raw - self.last_raw + 0x8000) % 0x10000 - 0x8000
        self.last_raw = raw
        self.extended_count += delta
        self.pos_est, self.vel_est = pll_step(
            self.pos_est, self.vel_est, self.extended_count, accel_ref, dt, c.counts_to_pulley,
            2.0 * self.pll_bandwidth * dt, self.pll_bandwidth ** 2 * dt)
        # frozen counts for 5 ms while the motor's EMF implies more than 500 counts/s
        emf_counts = abs(emf_speed) * c.counts_per_motor_rev / (2.0 * math.pi)
        if delta == 0 and emf_counts > FROZEN_EMF_RATE:
            self.frozen_time += dt
            if self.frozen_time > FROZEN_TRIP:
                self.errors |= EncoderError.FROZEN
        else:
            self.frozen_time = 0.0

    @property
    def pulley_position(self) -> float:
        """String wound (m) since boot, PLL-smoothed."""
        return self.pos_est * self.config.counts_to_pulley

    @property
    def pulley_speed(self) -> float:
        """String winding speed (m/s)."""
        return self.vel_est * self.config.counts_to_pulley

    @property
    def motor_speed(self) -> float:
        """Motor shaft speed (rad/s)."""
        return self.vel_est * 2.0 * math.pi / self.config.counts_per_motor_rev

    def pull(self, tension: float) -> float:
        """Sheet pull ``dx`` (m): wound string minus its stretch at ``tension`` (N)."""
        c = self.config  # (pulley_position, inline: the depth task asks twice a tick)
        return self.pos_est * c.counts_to_pulley - tension / c.string_stiffness + \
            self.home_offset

    def set_home_offset(self, offset: float) -> None:
        """The home found: ``dx = string wound - stretch + offset`` (m)."""
        self.home_offset = offset

    def clear_errors(self) -> None:
        """A fault cleared: the decoder's latched errors go."""
        self.errors = EncoderError.NONE

    def set_home(self, dx_here: float, tension: float) -> None:
        """Declare that the sheet is at pull ``dx_here`` now, at ``tension``."""
        self.home_offset = dx_here - (self.pulley_position
                                      - tension / self.config.string_stiffness)
