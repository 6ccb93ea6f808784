"""Errors of the wire protocol: one root, a few meaningful kinds."""
from __future__ import annotations


class ProtocolError(Exception):
    """Root of every protocol error. ``msg_id`` and ``seq`` are set when they could be read.

    A decoder that meets bad bytes raises a subclass of this and nothing else, so a board can
    count it, drop the frame and, when ``seq`` is known, answer with a nack.
    """

    def __init__(self, message: str, *, msg_id: int | None = None, seq: int | None = None):
        super().__init__(message)
        self.msg_id = msg_id
        self.seq = seq


class FrameError(ProtocolError):
    """A serial frame is corrupt: bad COBS, bad CRC, too short or too long."""


class CrcError(FrameError):
    """The frame's CRC-16/CCITT-FALSE does not match its bytes."""


class LengthError(FrameError):
    """A frame or payload has the wrong length for its message (or exceeds the maximum)."""


class VersionError(ProtocolError):
    """The frame carries a protocol version this side does not speak."""

    def __init__(self, message: str, *, version: int, **kw):
        super().__init__(message, **kw)
        self.version = version


class UnknownMessageError(ProtocolError):
    """The message id is not in this protocol version."""


class FieldError(ProtocolError):
    """A field's value is of the wrong type or outside its range; ``field`` names it."""

    def __init__(self, message: str, *, field: str, **kw):
        super().__init__(message, **kw)
        self.field = field
