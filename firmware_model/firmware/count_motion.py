"""The encoder counter's motion as the depth task watches it, once a tick: how long it has
been still (a move from rest waits for still counts; at rest is also still counts for the
settling time), how far the back-EMF says the shaft wound meanwhile (counts' worth with a
still counter is a frozen encoder), and how long since it last moved outward (a rotor the
string pulled out has a string)."""
from __future__ import annotations

from dataclasses import dataclass


@dataclass
class CountMotion:
    """The tracker's own state; :meth:`update` is its one step, once a depth tick."""

    last_count: int = 0  #: the encoder count at the last depth tick
    #: m the back-EMF says was wound since the count last moved, signed (in +)
    emf_travel: float = 0.0
    count_still: int = 0  #: depth ticks since the count last moved
    since_paid_out: int = 0  #: depth ticks since the count last moved outward

    def update(self, count: int, emf_travel: float) -> None:
        """A depth tick: the extended ``count`` now, and ``emf_travel`` (m, + winding in)
        the back-EMF says the shaft wound over the tick."""
        self.since_paid_out = 0 if count < self.last_count else self.since_paid_out + 1
        if count != self.last_count:
            self.last_count, self.emf_travel, self.count_still = count, 0.0, 0
            return
        self.count_still += 1
        self.emf_travel += emf_travel

    def emf_disagrees(self, travel: float, error_speed: float, depth_rate: float) -> bool:
        """The back-EMF says the shaft wound more than ``travel`` (m) beyond its own error
        (``error_speed``, m/s, over the time the count has been still at ``depth_rate``
        ticks/s) since the counter last moved: the counts have frozen. Signed, so that the
        estimate's noise about a stalled shaft cancels rather than adds up."""
        return abs(self.emf_travel) > travel + error_speed * self.count_still / depth_rate
