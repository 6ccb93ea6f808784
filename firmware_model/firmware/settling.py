"""How settled the depth task's estimates are, counted in depth ticks: since the plan last
accelerated (or the rotor last ran ahead of a moving plan), since it last accelerated past
the break test's ``quiet_accel``, and how long a move from rest has waited for still
counts. The detectors' thresholds and gates read these."""
from __future__ import annotations

from dataclasses import dataclass

from .tension_observer import STILL_SPEED


@dataclass
class Settling:
    """The settling counts' own state; :meth:`tick` is their step, once a depth tick."""

    #: depth ticks since the plan last accelerated, or the rotor last ran ahead of a moving
    #: plan (a PID catching up; a rotor behind the plan may be meeting something, which is
    #: what contact is there to see, and a plan at rest has no ahead)
    quiet_ticks: int = 0
    #: depth ticks since the plan last accelerated past ``quiet_accel`` (the break test's)
    steady_ticks: int = 0
    #: depth ticks a move from rest has waited for still counts, or None: not waiting
    start_wait: int | None = None
    #: depth ticks the rotor has turned one way, faster than the momentum observer's
    #: standstill, since it last did not (the observer restarts at a standstill, and a
    #: rotor reversing passes through one), and which way: +1, -1, or 0 not turning
    turning_ticks: int = 0
    turning_way: float = 0.0

    def unsettle(self) -> None:
        """Something the estimates must settle from anew (a new move, a hold, a grip's
        braking): the settling counts start over."""
        self.quiet_ticks = self.steady_ticks = self.turning_ticks = 0

    def start_move(self, from_rest: bool) -> None:
        """A move starts: from rest it waits for still counts first."""
        self.start_wait = 0 if from_rest else None

    def waited(self, moving: bool, count_still: int, still_ticks: int,
               wait_ticks: int) -> bool:
        """A tick of a move's wait for still counts: True once the plan may advance (the
        move is no longer waiting: the counts were still for ``still_ticks``, or it waited
        ``wait_ticks``, or it is not moving)."""
        if self.start_wait is not None:
            if not moving or count_still >= still_ticks or self.start_wait >= wait_ticks:
                self.start_wait = None
            else:
                self.start_wait += 1
        return self.start_wait is None

    def tick(self, accel: float, speed: float, ahead: bool, quiet_accel: float,
             rotor_speed: float) -> None:
        """The plan's acceleration ``accel`` (m/s^2) and speed ``speed`` (m/s) this tick,
        ``ahead`` the rotor running ahead of it, and the break test's ``quiet_accel``; the
        rotor's measured ``rotor_speed`` (m/s)."""
        self.quiet_ticks = self.quiet_ticks + 1 \
            if accel == 0.0 and (speed == 0.0 or not ahead) else 0
        self.steady_ticks = self.steady_ticks + 1 \
            if -quiet_accel <= accel <= quiet_accel else 0
        way = 1.0 if rotor_speed > STILL_SPEED else (-1.0 if rotor_speed < -STILL_SPEED else 0.0)
        self.turning_ticks = self.turning_ticks + 1 \
            if way != 0.0 and way == self.turning_way else 0
        self.turning_way = way
