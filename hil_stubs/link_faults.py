"""Link fault injection: drop, corrupt, delay or duplicate what crosses a link.

:class:`FaultProfile` says how often; :class:`FaultyBoard` applies it to the embedded
simulator's byte stream in both directions (simulated time, for long runs),
:class:`FaultyCanBus` to a python-can bus's frames, and
:class:`SerialFaultProxy` sits between a host and a real serial port (a pty the host opens,
forwarding to the board's port), for tests over real transports. Every decision is seeded.
"""
from __future__ import annotations

import os
import random
import select
import threading
import tty
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import serial

if TYPE_CHECKING:  # pragma: no cover
    import can

    from host_driver.transports.can_link import CanBus


@dataclass
class FaultProfile:
    """Per-frame and per-byte fault rates; ``cut`` drops everything (an unplugged link)."""

    corrupt_byte: float = 0.0
    drop_frame: float = 0.0
    duplicate_frame: float = 0.0
    delay_frame: float = 0.0   #: probability that a frame is held back behind the next one
    cut: bool = False
    seed: int = 0
    counts: dict = field(default_factory=lambda: {"frames": 0, "dropped": 0, "corrupted": 0,
                                                  "duplicated": 0, "delayed": 0})

    def __post_init__(self) -> None:
        self._rng = random.Random(self.seed)
        self._held: list[bytes] = []

    def apply(self, chunk: bytes) -> list[bytes]:
        """The chunks that come out for one chunk (frame) going in."""
        self.counts["frames"] += 1
        if self.cut or self._rng.random() < self.drop_frame:
            self.counts["dropped"] += 1
            return []
        data = bytearray(chunk)
        hit = False
        for i in range(len(data)):
            if self._rng.random() < self.corrupt_byte:
                data[i] ^= 1 << self._rng.randrange(8)
                hit = True
        self.counts["corrupted"] += hit
        out = [bytes(data)]
        if self._rng.random() < self.duplicate_frame:
            self.counts["duplicated"] += 1
            out.append(bytes(data))
        if self._rng.random() < self.delay_frame:  # reorder: this one goes out after the next
            self.counts["delayed"] += 1
            self._held += out
            return []
        released, self._held = out + self._held, []  # the held frames follow this one
        return released

    def apply_frame(self, frame):
        """The same decisions for a CAN frame ``(arbitration_id, data)``. A corrupted CAN
        frame never reaches software: the controller's 15-bit CRC rejects it (and a real bus
        would retransmit it), so corruption here is a loss of that frame."""
        can_id, data = frame
        before = self.counts["corrupted"]
        out = self.apply(bytes(data))
        if self.counts["corrupted"] != before:
            return []
        return [(can_id, d) for d in out]


class FaultyBoard:
    """Wraps an embedded board (``write/read/step/time``) with a profile each way."""

    def __init__(self, board, to_board: FaultProfile, from_board: FaultProfile):
        self.board, self.to_board, self.from_board = board, to_board, from_board

    @property
    def simulator(self):
        return self.board.simulator

    @property
    def time(self) -> float:
        return self.board.time

    @property
    def period(self) -> float:
        return self.board.period

    def write(self, data: bytes) -> None:
        for chunk in self.to_board.apply(data):
            self.board.write(chunk)

    def read(self) -> list[bytes]:
        out = []
        for chunk in self.board.read():
            out += self.from_board.apply(chunk)
        return out

    def step(self, seconds: float, until_sent: bool = False) -> None:
        self.board.step(seconds, until_sent)


class FaultyCanBus:
    """Wraps a python-can bus (the host's side) so frames each way pass through a profile."""

    def __init__(self, bus: "CanBus", to_board: FaultProfile, from_board: FaultProfile):
        self.bus, self.to_board, self.from_board = bus, to_board, from_board
        self._pending: list["can.Message"] = []

    def send(self, msg: "can.Message", timeout: float | None = None) -> None:
        import can
        for can_id, data in self.to_board.apply_frame((msg.arbitration_id, bytes(msg.data))):
            self.bus.send(can.Message(arbitration_id=can_id, data=data, is_extended_id=False),
                          timeout)

    def recv(self, timeout: float | None = None) -> "can.Message | None":
        import can
        while not self._pending:
            msg = self.bus.recv(timeout)
            if msg is None:
                return None
            self._pending += [can.Message(arbitration_id=i, data=d, is_extended_id=False)
                              for i, d in self.from_board.apply_frame(
                                  (msg.arbitration_id, bytes(msg.data)))]
        return self._pending.pop(0)

    def shutdown(self) -> None:
        self.bus.shutdown()


class SerialFaultProxy:
    """A pty for the host, forwarding to ``target`` (a pyserial URL) through two profiles.

    ``name`` is the device the host opens. Bytes are forwarded in the chunks they arrive in,
    so a drop or duplicate affects a whole chunk (usually one frame at these rates).
    """

    def __init__(self, target: str, to_board: FaultProfile, from_board: FaultProfile):
        self.master, self._slave = os.openpty()
        tty.setraw(self._slave)
        tty.setraw(self.master)
        self.name = os.ttyname(self._slave)
        self.port = serial.serial_for_url(target, timeout=0)
        self.to_board, self.from_board = to_board, from_board
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            r, _, _ = select.select([self.master, self.port.fileno()], [], [], 0.05)
            if self.master in r:
                try:
                    data = os.read(self.master, 4096)
                except OSError:
                    data = b""
                for chunk in self.to_board.apply(data) if data else []:
                    self.port.write(chunk)
            if self.port.fileno() in r:
                data = self.port.read(4096)
                for chunk in self.from_board.apply(data) if data else []:
                    try:
                        os.write(self.master, chunk)
                    except OSError:
                        pass

    def close(self) -> None:
        self._stop.set()
        self._thread.join(2)
        self.port.close()
        for fd in (self.master, self._slave):
            try:
                os.close(fd)
            except OSError:
                pass
