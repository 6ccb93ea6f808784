"""The link watchdog."""
from __future__ import annotations

from dataclasses import dataclass


@dataclass
class Watchdog:
    """Trips when no *valid* frame has arrived for ``timeout`` seconds.

    It is armed by the first valid frame after boot (a board on the bench with no host does not
    fault), is fed by every valid frame (any message, heartbeat included), and ignores invalid
    ones: garbage cannot keep a dead link alive.
    """

    timeout: float = 0.5
    armed: bool = False
    last_feed: float = 0.0

    def set_timeout(self, seconds: float) -> None:
        """The silence (s) after which the link counts as lost."""
        self.timeout = seconds

    def feed(self, now: float) -> None:
        self.armed = True
        self.last_feed = now

    def expired(self, now: float) -> bool:
        return self.armed and now - self.last_feed > self.timeout
