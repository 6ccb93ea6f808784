"""pyserial URL handler ``buffered://PATH``: a serial port that reads everything waiting at once.

python-can's ``slcan`` interface reads its adapter one byte per ``read(1)``, and pyserial's
``read(1)`` is a ``select`` and a ``read`` system call each: a status reply (five frames, ~110
ASCII bytes) costs the host ~220 system calls and most of a millisecond. This port answers
``read(n)`` from a buffer that one system call fills with all that waits, so the same reply costs
a few calls (``python -m hil_stubs.reports.bench_link``: SLCAN round trip). Registered with pyserial
(``serial.protocol_handler_packages``) when :mod:`host_driver.transports.can_link` is imported;
:class:`~host_driver.transports.can_link.CanLink` hands python-can ``buffered://`` + the
device path for an ``slcan`` channel that is a plain path.
"""
from __future__ import annotations

import serial

SCHEME = "buffered://"


class BufferedSerial(serial.Serial):
    """The platform's pyserial port with a receive buffer in front of ``read``."""

    def __init__(self, *args, **kwargs) -> None:
        self._rx = bytearray()
        super().__init__(*args, **kwargs)

    @property
    def in_waiting(self) -> int:
        """Bytes readable now: the buffer's and the OS's."""
        return len(self._rx) + super().in_waiting

    def read(self, size: int = 1) -> bytes:
        """Up to ``size`` bytes, waiting at most the port's timeout for what is missing."""
        rx = self._rx
        if len(rx) < size:  # one call takes the missing bytes and all else waiting
            rx += super().read(max(size - len(rx), super().in_waiting))
        out = bytes(rx[:size])
        del rx[:size]
        return out

    def reset_input_buffer(self) -> None:
        self._rx.clear()
        super().reset_input_buffer()


def serial_class_for_url(url: str) -> tuple[str, type[serial.Serial]]:
    """pyserial's hook: the device path inside ``buffered://PATH``, and the port class."""
    if not url.lower().startswith(SCHEME):
        raise serial.SerialException(f"expected {SCHEME}PATH, got {url!r}")
    return url[len(SCHEME):], BufferedSerial
