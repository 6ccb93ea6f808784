"""String tension estimate from the motor current, less friction and planned acceleration."""
from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

from .. import hot_state as role
from ..kernels import kinetic_friction
from .config import BoardConfig
from .modes import MODE, Mode

#: m/s of pull within which the rotor counts as still: kinetic friction is not modelled
#: there (static friction takes any force), and the momentum observer restarts
STILL_SPEED = 1e-3
#: m/s of planned speed below which the plan counts as still: friction then opposes the
#: measured speed instead
PLANNED_STILL_SPEED = 1e-4


class ObserverHot(NamedTuple):
    """:class:`TensionObserver`'s hot state."""

    tension: float
    filtered: float


class MomentumHot(NamedTuple):
    """:class:`MomentumObserver`'s hot state."""

    momentum: float
    residual: float
    residual_sum: float


@dataclass
class TensionObserver:
    """``T = LPF_tau[F_motor - F_friction - m a_ref]``.

    ``F_motor`` is the measured current times the force per amp (18 N/A); ``m`` the reflected
    rotor inertia (1.92 kg, :attr:`BoardConfig.reflected_mass`); ``a_ref`` the trajectory's planned acceleration. The planned, not
    the measured, acceleration: differentiating 6.5 um encoder steps at 4 mm/s puts ~1 mm/s of
    speed noise into ``m s v``, i.e. >1 N of tension noise even at tau = 10 ms, while ``a_ref``
    is exact and the PID's corrections are small at the slow speeds where contact and homing
    are detected. In an impact (jam, food) the rotor's unplanned deceleration makes this an
    underestimate, which the jam detector's margin allows for.
    Friction is kinetic (Coulomb plus viscous) and opposes the reference speed (or the measured one if the reference
    is still); within 1 mm/s of standstill it is taken as 0, where static friction makes the
    estimate uncertain by +-0.6 N. ``tau`` 5 ms.
    """

    config: BoardConfig = role.config()
    tau: float = role.config(5e-3)
    tension: float = role.hot(0.0)    #: N, the estimate (never negative)
    filtered: float = role.hot(0.0)   #: N, the low-pass state before the clamp at 0

    def hot(self) -> ObserverHot:
        return ObserverHot(self.tension, self.filtered)

    def load_hot(self, *, tension: float, filtered: float) -> None:
        """Load the fields of an :class:`ObserverHot`."""
        self.tension, self.filtered = tension, filtered

    def reset(self) -> None:
        self.restart(0.0)

    def restart(self, tension: float) -> None:
        """Restart the low-pass from ``tension`` (N), a better estimate than its own."""
        self.filtered = tension
        self.tension = tension if tension > 0.0 else 0.0

    @property
    def unclamped(self) -> float:
        """The estimate before it is clamped at 0 (N): its mean over a slack string is the
        estimate's own zero (homing measures it)."""
        return self.filtered

    def update(self, current: float, speed: float, speed_ref: float, accel_ref: float) -> float:
        """One PWM period: measured ``current`` (A), pulley ``speed`` and ``speed_ref`` (m/s),
        ``accel_ref`` (m/s^2). Returns the estimate (N, never negative)."""
        c = self.config
        v = speed_ref if abs(speed_ref) > PLANNED_STILL_SPEED else speed
        fric = kinetic_friction(c.friction_force, c.viscous_force_per_speed, v) \
            if abs(v) > STILL_SPEED else 0.0
        raw = c.force_per_amp * current - fric - c.reflected_mass * accel_ref
        self.filtered += ((1.0 / c.pwm_rate) / self.tau) * (raw - self.filtered)
        self.tension = self.filtered if self.filtered > 0.0 else 0.0
        return self.tension


def momentum_tracks(homed: bool, mode: Mode) -> bool:
    """Whether the momentum observer runs (else it restarts every period): homed, and in a
    mode whose load the depth task models, a position move, a close or a grip (whose load
    is the tension it holds). A grip needs it as much as a move: a rotor braked off its plan
    (a grip's 1.2 A against a rotor the sheet ran out at 63 mm/s) reads as 7.6 N on the
    low-pass estimate against 0.31 N true."""
    return homed and (mode is MODE.POSITION or mode is MODE.CLOSING or mode is MODE.GRIP)


@dataclass
class MomentumObserver:
    """Unmodelled force on the pull, ``r``: a generalised-momentum observer (De Luca).

    ``r = K (m v - p)``, ``p' = F_motor - F_friction - T_model + r``: ``r`` follows, with time
    constant ``1/K``, the force the model does not explain, without differentiating the
    encoder. With the string intact ``r ~ 0`` (within static friction while still); a broken
    string makes ``r -> +T_model`` (the sheet no longer pulls back); a jam or food makes ``r``
    negative. Within 1 mm/s of standstill static friction can take any force, so there the
    observer restarts (``r = 0``) instead of mistaking stiction for a load: something pulling
    back harder than the sheet shows as soon as the pull moves. ``gain`` K 200 1/s (5 ms).

    The depth task reads :meth:`take_mean`, the residual's mean over the PWM periods since
    its last tick, not the last period's value. The PLL's speed ripples at the count rate
    (~0.25 mm/s at 0.9 counts/ms: ``K m`` makes that 0.15 N), and read once a millisecond a
    ripple near a multiple of 1 kHz aliases to a slow swing that outlasts any debounce (a
    false contact at 5.9 mm/s with no food). The 1 ms mean has its zeros at those
    multiples, and costs half a millisecond of latency.
    """

    config: BoardConfig = role.config()
    gain: float = role.config(200.0)
    momentum: float = role.hot(0.0)   #: kg m/s, the observer's estimate of the pull's momentum
    residual: float = role.hot(0.0)   #: N, the unexplained force
    residual_sum: float = role.hot(0.0)  #: N, the residuals summed since the last take_mean

    def hot(self) -> MomentumHot:
        return MomentumHot(self.momentum, self.residual, self.residual_sum)

    def load_hot(self, *, momentum: float, residual: float, residual_sum: float) -> None:
        """Load the fields of a :class:`MomentumHot`."""
        self.momentum, self.residual, self.residual_sum = momentum, residual, residual_sum

    def reset(self, speed: float) -> None:
        self.momentum = self.config.reflected_mass * speed
        self.residual = 0.0

    def take_mean(self, periods: int) -> float:
        """The residual's mean (N) over the last ``periods`` PWM periods (one depth tick);
        the sum starts over."""
        mean = self.residual_sum / periods
        self.residual_sum = 0.0
        return mean

    def update(self, current: float, speed: float, model_tension: float) -> float:
        """One PWM period; returns ``r`` (N): model tension minus actual, roughly."""
        c = self.config
        if abs(speed) <= STILL_SPEED:  # stuck: static friction takes any force, nothing to learn
            self.reset(speed)
            return self.residual
        fric = kinetic_friction(c.friction_force, c.viscous_force_per_speed, speed)
        self.momentum += (c.force_per_amp * current - fric - model_tension
                          + self.residual) / c.pwm_rate
        self.residual = self.gain * (c.reflected_mass * speed - self.momentum)
        self.residual_sum += self.residual
        return self.residual
