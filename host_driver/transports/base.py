"""What every transport gives the client: send messages, deliver received ones, wait."""
from __future__ import annotations

import threading
import time
from abc import ABC, abstractmethod
from typing import Callable

import protocol as p

from ..errors import LinkLost


class Link(ABC):
    """A connection to one board. Subclasses move bytes or frames; the client owns meaning.

    ``start(deliver)`` begins delivering every decoded message (and link errors, as
    exceptions) to ``deliver``, from an I/O thread or, for a virtual-time link, from
    :meth:`wait`. :meth:`wait` blocks until ``ready()`` or ``timeout`` seconds, on the link's
    own clock (the wall clock, or simulated time for the embedded simulator).
    """

    kind = "link"
    virtual_time = False

    def __init__(self) -> None:
        self._deliver: Callable[[p.Message | Exception], None] | None = None
        self._cond = threading.Condition()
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

    def reply_received(self) -> None:
        """The client has the reply it waited for (a link that polls for it may stop)."""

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

    def _emit(self, items) -> None:
        """Deliver ``items`` (messages, link errors), then wake the waiters once: a reply
        group of five frames costs the caller one wake-up, not five."""
        if self._deliver is not None:
            for item in items:
                self._deliver(item)
        self.notify()


class ThreadedLink(Link):
    """A link whose receive side runs in one daemon I/O thread calling :meth:`_read_once`.

    ``poll_after_send`` (s, default 2 ms): after a request, until its reply is in or that
    long has passed, the I/O thread polls the port instead of sleeping on it. A thread woken
    from sleep runs its first tens of microseconds of Python several times slower, which was
    a third of a 0.5 ms round trip over a pty; polling takes it out, at the cost of a busy
    core while a call is in flight (all the time, for a 500 Hz caller). 0 turns it off.
    """

    poll_after_send = 2e-3
    _poll_until = 0.0

    def _expect_reply(self, msg: p.Message) -> None:
        """Called by :meth:`send`: a request (not a heartbeat) starts the polling window."""
        if self.poll_after_send > 0.0 and not isinstance(msg, p.Heartbeat):
            self._poll_until = time.perf_counter() + self.poll_after_send

    def reply_received(self) -> None:
        self._poll_until = 0.0

    def start(self, deliver) -> None:
        super().start(deliver)
        self._thread = threading.Thread(target=self._run, name=f"kirispoon-{self.kind}-rx",
                                        daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self.closed:
            try:
                polling = time.perf_counter() < self._poll_until
                items = self._read_once(0.0 if polling else 0.02)
                if items:
                    self._emit(items)
                elif polling:
                    time.sleep(0)  # hand the interpreter lock round: the caller may want it
            except LinkLost as exc:
                if not self.closed:
                    self._emit((exc,))
                self.closed = True
                return

    @abstractmethod
    def _read_once(self, timeout: float):
        """Wait up to ``timeout`` s (0: just look) and return the messages that arrived."""
