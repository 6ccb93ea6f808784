"""The encoder counter's motion as the depth task watches it, once a tick: how long it has
been still (a move from rest waits for still counts; at rest is also still counts for the
settling time), how far the back-EMF says the shaft wound meanwhile (counts' worth with a
still counter is a frozen encoder), and how long since it last moved outward (a rotor the
string pulled out has a string)."""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field


@dataclass
class CountMotion:
    """The tracker's own state; :meth:`update` is its one step, once a depth tick."""

    last_count: int = 0  #: the encoder count at the last depth tick
    #: m the back-EMF says was wound since the count last moved, signed (in +)
    emf_travel: float = 0.0
    count_still: int = 0  #: depth ticks since the count last moved
    since_paid_out: int = 0  #: depth ticks since the count last moved outward
    #: depth ticks of back-EMF travel the recent window sums (``emf_window_ticks``)
    window: int = 20
    #: m the back-EMF says each of the still counter's last ``window`` ticks wound
    recent: deque[float] = field(default_factory=deque)
    recent_travel: float = 0.0  #: m, their sum, signed

    def update(self, count: int, emf_travel: float) -> None:
        """A depth tick: the extended ``count`` now, and ``emf_travel`` (m, + winding in)
        the back-EMF says the shaft wound over the tick."""
        self.since_paid_out = 0 if count < self.last_count else self.since_paid_out + 1
        if count != self.last_count:
            self.last_count, self.emf_travel, self.count_still = count, 0.0, 0
            self.recent.clear()
            self.recent_travel = 0.0
            return
        self.count_still += 1
        self.emf_travel += emf_travel
        self.recent.append(emf_travel)
        self.recent_travel += emf_travel
        if len(self.recent) > self.window:
            self.recent_travel -= self.recent.popleft()

    def emf_disagrees(self, travel: float, error_speed: float, depth_rate: float) -> bool:
        """The back-EMF says the shaft wound more than ``travel`` (m) beyond its own error
        (``error_speed``, m/s, over the time summed at ``depth_rate`` ticks/s), since the
        counter last moved or over its last ``window`` ticks: the counts have frozen.
        Signed, so that the estimate's noise about a stalled shaft cancels rather than adds
        up. The window sees a shaft that starts to turn after a long stillness, whose
        travel the sum since the last count drowns in the drift it allows for (a close on
        a counter frozen for 1.4 s: 67 um of drift allowed 251 um, and 28 um of real
        travel read as still: ``docs/DECISIONS.md``)."""
        allowed = travel + error_speed * self.count_still / depth_rate
        recent = travel + error_speed * len(self.recent) / depth_rate
        return abs(self.emf_travel) > allowed or abs(self.recent_travel) > recent
