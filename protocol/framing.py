"""Serial framing: ``COBS(version | msg_id | payload | crc16) 0x00``.

* CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, no reflection, no final xor) over
  ``version | msg_id | payload``, big-endian; check value ``0x29B1`` for ``b"123456789"``.
  Computed by :func:`binascii.crc_hqx` (C). It detects every 1-, 2- and 3-bit error and every
  burst up to 16 bits in a frame this short.
* COBS (the ``cobs`` package) removes every 0x00 from the frame, so 0x00 delimits frames and a
  receiver resynchronises at the next 0x00 after any garbage.
* The largest raw frame is 2 + 8 + 2 = 12 bytes, so the largest encoded frame is
  :data:`MAX_ENCODED` = 13 bytes before the delimiter. :class:`Deframer` never buffers more.
"""
from __future__ import annotations

import binascii
from dataclasses import dataclass
from typing import Iterator

from cobs import cobs

from .errors import CrcError, FrameError, LengthError, ProtocolError, VersionError
from .messages import MAX_PAYLOAD, Message, decode_payload, encode_payload

PROTOCOL_VERSION = 3  #: (the history of each version: protocol/SPEC.md)
CRC_INIT = 0xFFFF
CRC_CHECK = 0x29B1  # crc16(b"123456789"), asserted by the tests
_HEADER = 2
_TRAILER = 2
MIN_RAW = _HEADER + _TRAILER
MAX_RAW = _HEADER + MAX_PAYLOAD + _TRAILER
MAX_ENCODED = MAX_RAW + (MAX_RAW + 253) // 254
DELIMITER = b"\x00"


def crc16(data: bytes) -> int:
    """CRC-16/CCITT-FALSE of ``data``."""
    return binascii.crc_hqx(data, CRC_INIT)


def encode_raw(msg_id: int, payload: bytes, version: int = PROTOCOL_VERSION) -> bytes:
    """One delimited frame from an id and payload (no field validation: see :func:`encode`)."""
    if len(payload) > MAX_PAYLOAD:
        raise LengthError(f"payload of {len(payload)} bytes exceeds {MAX_PAYLOAD}", msg_id=msg_id)
    body = bytes((version & 0xFF, msg_id & 0xFF)) + payload
    return cobs.encode(body + crc16(body).to_bytes(2, "big")) + DELIMITER


def encode(msg: Message, version: int = PROTOCOL_VERSION) -> bytes:
    """Validate ``msg``'s fields and return its delimited serial frame."""
    return encode_raw(msg.ID, encode_payload(msg), version)


def decode_body(encoded: bytes, version: int = PROTOCOL_VERSION) -> Message:
    """Decode one frame's bytes (without the delimiter) into a typed message.

    Raises :class:`FrameError` (COBS, length, CRC), :class:`VersionError`, or the payload
    decoder's errors: always a :class:`ProtocolError`, never anything else.
    """
    return decode_payload(*unframe(encoded, version))


def unframe(encoded: bytes, version: int = PROTOCOL_VERSION) -> tuple[int, bytes]:
    """One frame's message id and payload, its COBS, length, CRC and version checked (the
    errors of :func:`decode_body`), the payload not decoded."""
    if len(encoded) > MAX_ENCODED:
        raise LengthError(f"frame of {len(encoded)} bytes exceeds {MAX_ENCODED}")
    try:
        raw = cobs.decode(encoded)
    except cobs.DecodeError as exc:
        raise FrameError(f"bad COBS: {exc}") from None
    if not MIN_RAW <= len(raw) <= MAX_RAW:
        raise LengthError(f"frame of {len(raw)} raw bytes outside [{MIN_RAW}, {MAX_RAW}]")
    if binascii.crc_hqx(raw, CRC_INIT):  # over body and CRC together: 0 when they agree
        raise CrcError(f"CRC {int.from_bytes(raw[-_TRAILER:], 'big'):#06x} != computed "
                       f"{crc16(raw[:-_TRAILER]):#06x}")
    msg_id, payload = raw[1], raw[_HEADER:-_TRAILER]
    if raw[0] != version:
        raise VersionError(f"protocol version {raw[0]} (this side speaks {version})",
                           version=raw[0], msg_id=msg_id, seq=payload[0] if payload else None)
    return msg_id, payload


@dataclass
class DeframerStats:
    """Counts kept by a :class:`Deframer`."""

    frames: int = 0
    crc_errors: int = 0
    length_errors: int = 0
    other_errors: int = 0

    @property
    def errors(self) -> int:
        return self.crc_errors + self.length_errors + self.other_errors


class Deframer:
    """Streaming receiver: feed bytes in any chunks, get messages and errors out.

    It holds at most :data:`MAX_ENCODED` bytes: an over-long run is dropped and counted as a
    length error, and reception restarts at the next delimiter. ``only``: the message ids
    a reader wants; a good frame of another id is counted and skipped, its payload not
    decoded (a monitor that checks two messages of the board's stream).
    """

    def __init__(self, version: int = PROTOCOL_VERSION, only: frozenset[int] | None = None):
        self.version = version
        self.only = only
        self.stats = DeframerStats()
        self._buf = bytearray()
        self._overflow = False

    @property
    def buffered(self) -> int:
        """Bytes currently held (never more than :data:`MAX_ENCODED`)."""
        return len(self._buf)

    def feed(self, data: bytes) -> Iterator[Message | ProtocolError]:
        """Yield, in order, a message or the :class:`ProtocolError` for each completed frame."""
        *complete, tail = bytes(data).split(DELIMITER)
        for frame in complete:
            if self._buf or self._overflow:  # the frame began in an earlier chunk
                overflow = self._overflow or len(self._buf) + len(frame) > MAX_ENCODED
                frame = bytes(self._buf) + frame
                self._buf.clear()
                self._overflow = False
            else:
                overflow = len(frame) > MAX_ENCODED
            if overflow:
                self.stats.length_errors += 1
                yield LengthError(f"frame longer than {MAX_ENCODED} bytes dropped")
            elif frame:  # (back-to-back delimiters are an idle line, not an error)
                item = self._decode(frame)
                if item is not None:
                    yield item
        if not self._overflow:
            if len(self._buf) + len(tail) > MAX_ENCODED:
                self._overflow = True
                self._buf.clear()
            else:
                self._buf += tail

    def _decode(self, frame: bytes) -> Message | ProtocolError | None:
        try:
            msg_id, payload = unframe(frame, self.version)
            if self.only is not None and msg_id not in self.only:
                self.stats.frames += 1
                return None
            msg = decode_payload(msg_id, payload)
        except CrcError as exc:
            self.stats.crc_errors += 1
            return exc
        except LengthError as exc:
            self.stats.length_errors += 1
            return exc
        except ProtocolError as exc:
            self.stats.other_errors += 1
            return exc
        self.stats.frames += 1
        return msg
