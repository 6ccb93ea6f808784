"""What every transport gives the client: send messages, deliver received ones, wait."""
from __future__ import annotations

import math
import numbers
import threading
import time
from abc import ABC, abstractmethod
from typing import Callable

import protocol as p

from ..errors import InvalidArgument, LinkLost


#: What a port or bus raises when it is gone: pyserial's SerialException is an OSError, and
#: pyserial raises TypeError/AttributeError when another thread closes the port under a
#: read or write (the heartbeat racing a disconnect); each becomes :class:`LinkLost`
LINK_ERRORS: tuple[type[BaseException], ...] = (OSError, ValueError, TypeError, AttributeError)


class Link(ABC):
    """A connection to one board. Subclasses move bytes or frames; the client owns meaning.

    ``start(deliver)`` begins delivering every decoded message (and link errors, as
    exceptions) to ``deliver``, from an I/O thread or, for a virtual-time link, from
    :meth:`wait`. :meth:`wait` blocks until ``ready()`` or ``timeout`` seconds, on the link's
    own clock (the wall clock, or simulated time for the embedded simulator).
    """

    kind = "link"
    virtual_time = False
    #: called after each stretch of simulated time a virtual-time link runs (the client's
    #: heartbeat there); a link on the wall clock never calls it (the client then runs a
    #: heartbeat thread)
    tick_hook: Callable[[], None] | None = None

    def __init__(self) -> None:
        self._deliver: Callable[[p.Message | Exception], None] | None = None
        self._cond = threading.Condition()
        #: one frame on the wire at a time: the heartbeat thread sends beside the caller's,
        #: and a write the port takes in parts would interleave two frames
        self._tx_lock = threading.Lock()
        self.rx_errors = 0
        self.closed = False

    def start(self, deliver: Callable[[p.Message | Exception], None]) -> None:
        self._deliver = deliver

    @abstractmethod
    def send(self, msg: p.Message) -> None:
        """Encode and transmit ``msg``; raises :class:`LinkLost` if the port is gone."""

    def close(self) -> None:
        self.closed = True
        self.notify()

    def now(self) -> float:
        """The link's clock (s)."""
        return time.monotonic()

    def notify(self) -> None:
        with self._cond:
            self._cond.notify_all()

    def wait(self, ready: Callable[[], bool], timeout: float) -> bool:
        end = time.monotonic() + timeout
        with self._cond:
            while not ready():
                left = end - time.monotonic()
                if left <= 0 or self.closed:
                    return ready()
                self._cond.wait(min(left, 0.05))
        return True

    def step(self, seconds: float) -> None:
        """Let ``seconds`` (>= 0) pass on the link's clock while it delivers what arrives:
        the host waits on the wall clock; a virtual-time link runs the board that long."""
        if not (isinstance(seconds, numbers.Real) and 0.0 <= seconds < math.inf):
            raise InvalidArgument(f"step takes a finite duration >= 0 s, not {seconds!r}")
        self.wait(lambda: self.closed, float(seconds))

    def _emit(self, items) -> None:
        """Deliver ``items`` (messages, link errors), then wake the waiters once: a reply
        group of five frames costs the caller one wake-up, not five."""
        if self._deliver is not None:
            for item in items:
                self._deliver(item)
        self.notify()


class ThreadedLink(Link):
    """A link whose receive side runs in one daemon I/O thread calling :meth:`_read_once`."""

    def start(self, deliver) -> None:
        super().start(deliver)
        self._thread = threading.Thread(target=self._run, name=f"kirispoon-{self.kind}-rx",
                                        daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self.closed:
            try:
                items = self._read_once()
                if items:
                    self._emit(items)
            except LinkLost as exc:
                if not self.closed:
                    self._emit((exc,))
                self.closed = True
                return

    @abstractmethod
    def _read_once(self):
        """Block briefly (<= 50 ms) and return the messages/errors that arrived."""
