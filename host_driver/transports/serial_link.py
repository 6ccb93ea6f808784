"""Serial transport through pyserial: any device path or URL (``socket://``, ``loop://``)."""
from __future__ import annotations

import serial

import protocol as p

from ..errors import LinkLost, NoDevice
from .base import LINK_ERRORS, ThreadedLink


class SerialLink(ThreadedLink):
    """COBS/CRC frames over a pyserial port. ``baudrate`` matters only on real UARTs."""

    kind = "serial"

    def __init__(self, url: str, baudrate: int = 1_000_000):
        super().__init__()
        self.url = url
        try:
            self.port = serial.serial_for_url(url, baudrate=baudrate, timeout=0.02,
                                              write_timeout=0.5)
        except (serial.SerialException, OSError, ValueError) as exc:
            raise NoDevice(f"cannot open {url}: {exc}") from None
        self.port.reset_input_buffer()
        self.deframer = p.Deframer()

    def send(self, msg: p.Message) -> None:
        if self.closed:
            raise LinkLost(f"{self.url} is closed")
        frame = p.encode(msg)
        try:
            with self._tx_lock:
                self.port.write(frame)
        except LINK_ERRORS as exc:
            raise LinkLost(f"{self.url}: {exc}") from exc

    def _read_once(self):
        try:
            data = self.port.read(max(1, self.port.in_waiting))
            if data and self.port.in_waiting:  # the rest of a reply group, in this batch
                data += self.port.read(self.port.in_waiting)
        except LINK_ERRORS as exc:
            self._release()  # the peer is gone: free the descriptor now, not at GC time
            raise LinkLost(f"{self.url}: {exc}") from exc
        if not data:
            return ()
        out = []
        for item in self.deframer.feed(data):
            if isinstance(item, p.ProtocolError):
                self.rx_errors += 1
            else:
                out.append(item)
        return out

    def _release(self) -> None:
        # pyserial's socket:// close() shuts the socket down and closes it in one try block,
        # so a peer that already went away (shutdown -> ENOTCONN) leaves the socket open;
        # close it ourselves
        sock = getattr(self.port, "_socket", None)
        try:
            self.port.close()
        except (serial.SerialException, OSError, ValueError, AttributeError):
            pass
        if sock is not None:
            sock.close()

    def close(self) -> None:
        super().close()
        self._release()
