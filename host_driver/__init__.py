"""Host driver for the Kiri-Spoon: ``connect(target)`` returns a :class:`KiriSpoon`.

The same calls work over pyserial (``/dev/ttyACM0``, ``socket://host:port``), python-can
(``can:slcan:/dev/ttyACM0``, ``can:virtual:bus``) and the embedded simulator (``sim:``).
"""
from __future__ import annotations

from protocol import __version__
from protocol.enums import ActiveLimit, Fault, NackReason, State

from .calibration import Calibration
from .client import DeviceInfo, KiriSpoon, Status, TelemetrySample
from .errors import (CalibrationError, CommandRejected, DeviceFault, InvalidArgument,
                     KiriSpoonError, LinkLost, LinkTimeout, MoveTimeout, NoDevice, NotConnected,
                     ProtocolMismatch)
from .transports.target import open_link, parse_target

_CLIENT_OPTIONS = ("reply_timeout", "retries", "heartbeat_period")


def connect(target: str, **options) -> KiriSpoon:
    """Open ``target``, check the protocol version and identify the board.

    Options: ``reply_timeout`` (s, per attempt, default 0.1), ``retries`` (3),
    ``heartbeat_period`` (s, 0.1); anything else goes to the transport (``baudrate``,
    ``node``, ``bitrate``; for ``sim:``, ``food``, ``sheet``, ``fidelity``, ``board``). Raises
    :class:`NoDevice` within ``retries * reply_timeout`` when nothing answers.
    """
    client_opts = {k: options.pop(k) for k in _CLIENT_OPTIONS if k in options}
    link = open_link(target, **options)
    board = getattr(link, "board", None)

    def reopen():
        if board is not None:  # the embedded simulator: reattach to the same board
            return open_link(target, board=board)
        return open_link(target, **options)

    spoon = KiriSpoon(link, reconnect=reopen, **client_opts)
    spoon.handshake()
    return spoon


__all__ = ["ActiveLimit", "Calibration", "CalibrationError", "CommandRejected", "DeviceFault", "DeviceInfo", "Fault",
           "InvalidArgument", "KiriSpoon", "KiriSpoonError", "LinkLost", "LinkTimeout",
           "MoveTimeout", "NackReason", "NoDevice", "NotConnected", "ProtocolMismatch", "State",
           "Status", "TelemetrySample", "connect", "parse_target"]
