"""The embedded simulator as a link, on simulated time.

The simulator is found through the ``kirispoon.embedded`` entry point (``firmware_model``
registers one), so the driver never imports the firmware model. Bytes still pass through
the real serial framing. Waiting steps the simulator instead of sleeping: a call that waits
0.3 s of board time returns as soon as the CPU has simulated it, and every timeout is on
simulated time. It steps the board in chunks of up to 10 ms that end at the board's first
reply, and calls ``tick_hook`` after each (the client's heartbeat, due every 100 ms), so the
board's watchdog is fed as over a real port.

The board steps whole cycles (``board.period`` s each, 0.1 ms): every duration a step or a
wait is given ends at the cycle nearest to it (``link.step(0.10003)`` steps 1000 cycles, and
a remainder under half a cycle is none), so each ends for any non-negative duration.
"""
from __future__ import annotations

import math
import numbers
from importlib.metadata import entry_points
from typing import Callable

import protocol as p

from ..errors import InvalidArgument, LinkLost, NoDevice
from .base import Link

#: s: the longest step between the client's looks (its heartbeat is then sent within 10 ms
#: of due); a step ends early at the board's first reply or broadcast
CHUNK = 0.01


def load_embedded_factory() -> Callable:
    """The registered ``kirispoon.embedded`` factory
    (``firmware_model.serve.embedded_board:open_board``)."""
    found = entry_points(group="kirispoon.embedded")
    for ep in found:
        return ep.load()
    raise NoDevice("no embedded simulator is installed (entry point kirispoon.embedded)")


class EmbeddedLink(Link):
    """A virtual-time link to an in-process board; ``board`` exposes the simulator."""

    kind = "embedded"
    virtual_time = True

    def __init__(self, board=None, **options):
        super().__init__()
        if board is not None and options:
            raise InvalidArgument(f"sim: with a board takes no other options, not "
                                  f"{', '.join(sorted(options))}")
        if board is None:
            factory = load_embedded_factory()
            try:
                board = factory(**options)
            except TypeError as exc:  # an option the simulator does not take
                raise InvalidArgument(f"sim: takes sheet, food, fidelity and board, not "
                                      f"{exc}") from exc
            except ValueError as exc:  # a value it does not take (the simulator says which)
                raise InvalidArgument(f"sim: {exc}") from exc
        self.board = board
        self.url = "sim:"
        self.deframer = p.Deframer()

    def send(self, msg: p.Message) -> None:
        if self.closed:
            raise LinkLost("the embedded simulator link is closed")
        self.board.write(p.encode(msg))

    def now(self) -> float:
        return self.board.time

    def step(self, seconds: float) -> None:
        """Advance the board by ``seconds`` (>= 0), rounded to its nearest whole cycle,
        delivering what it sends as it sends it."""
        end = self._end_after(seconds, "step")
        while self._cycles_to(end) > 0:
            self._advance(end)

    def _end_after(self, seconds: float, what: str) -> float:
        """Board time (s) ``seconds`` from now, at the nearest whole cycle."""
        if not (isinstance(seconds, numbers.Real) and 0.0 <= seconds < math.inf):
            raise InvalidArgument(f"{what} takes a finite duration >= 0 s, not {seconds!r}")
        period = self.board.period
        return self.board.time + round(seconds / period) * period

    def _cycles_to(self, end: float) -> int:
        """Whole board cycles from now to ``end`` (s)."""
        return round((end - self.board.time) / self.board.period)

    def _advance(self, end: float) -> None:
        """Step the board toward ``end`` (s): at most :data:`CHUNK`, and only up to the
        first depth tick at which it has sent something; then deliver that."""
        self.board.step(min(CHUNK, self._cycles_to(end) * self.board.period),
                        until_sent=True)
        for chunk in self.board.read():
            for item in self.deframer.feed(chunk):
                if isinstance(item, p.ProtocolError):
                    self.rx_errors += 1
                elif self._deliver is not None:
                    self._deliver(item)
        if self.tick_hook is not None:
            self.tick_hook()

    def wait(self, ready: Callable[[], bool], timeout: float) -> bool:
        end = self._end_after(timeout, "wait")
        while not ready():
            if self.closed or self._cycles_to(end) <= 0:
                return ready()
            self._advance(end)
        return True
