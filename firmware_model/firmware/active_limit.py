"""What holds the motion short of its command this depth tick, as status reports it: the
watchdog's hold cap, the current or tension cap, the plan's speed or acceleration limit, or
a grip's force. Each tick starts from the fault action, and the part that drives (the
position step or the grip) names what limited it."""
from __future__ import annotations

from dataclasses import dataclass

from protocol.enums import ActiveLimit

from .modes import LIMIT


@dataclass
class ActiveLimitState:
    """The active limit's own state; the depth task calls :meth:`start_tick`, then one of
    :meth:`position` or :meth:`grip`, once a tick."""

    limit: ActiveLimit = LIMIT.NONE

    def start_tick(self, hold_capped: bool) -> None:
        """A depth tick starts: the watchdog's hold cap (``hold_capped``), or nothing yet."""
        self.limit = LIMIT.HOLD_CAP if hold_capped else LIMIT.NONE

    def position(self, i_ref: float, i_cap: float, i_limit: float, v: float, v_max: float,
                 a: float, a_max: float) -> None:
        """A position step's: the command ``i_ref`` (A) at the cap ``i_cap`` (the tension
        limit's current, or the current limit ``i_limit`` where that is lower), else the
        plan's speed ``v`` at ``v_max`` (m/s), else its acceleration ``a`` at ``a_max``
        (m/s^2, to its last rounding)."""
        if i_ref >= i_cap:
            self.limit = LIMIT.TENSION if i_cap < i_limit else LIMIT.CURRENT
        elif abs(v) >= v_max > 0:
            self.limit = LIMIT.SPEED
        elif abs(a) >= a_max * (1.0 - 1e-9) > 0:
            self.limit = LIMIT.ACCEL

    def grip(self, i: float, i_limit: float, asked: float, want: float,
             tension_limit: float) -> None:
        """A grip step's: the current ``i`` (A) past ``i_limit``, else the grip force
        (``asked`` N of tension is what it holds, ``want``), else the tension limit
        (``tension_limit`` N holds ``want`` short of ``asked``). A grip_force the tension
        limit cannot carry reads TENSION, not GRIP; one the move's target holds short (a
        ceiling) reads none, being where it was sent; the watchdog's cap keeps its name."""
        if self.limit is LIMIT.HOLD_CAP:
            return
        self.limit = LIMIT.CURRENT if abs(i) > i_limit else \
            LIMIT.GRIP if asked <= want else \
            LIMIT.TENSION if tension_limit <= want else LIMIT.NONE
