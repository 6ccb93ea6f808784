"""CAN mapping: classic CAN, 11-bit ids, ``arbitration_id = node_id << 6 | msg_id``.

* ``node_id`` 0..31 (5 bits), ``msg_id`` 1..63 (6 bits); the default node is 1, so message
  ``0x06`` (set_depth) to the default node is ``0x046``.
* The data field is the message payload of :mod:`protocol.messages` (at most 8 bytes), the same
  bytes as inside a serial frame. CAN's own CRC and framing replace COBS and CRC-16; the
  protocol version is checked by the identify exchange.
"""
from __future__ import annotations

from .errors import ProtocolError
from .messages import Message, decode_payload, encode_payload

DEFAULT_NODE_ID = 1
NODE_BITS = 5
MSG_BITS = 6
MAX_NODE_ID = (1 << NODE_BITS) - 1


def arbitration_id(node_id: int, msg_id: int) -> int:
    """11-bit CAN id of message ``msg_id`` for node ``node_id``."""
    if not 0 <= node_id <= MAX_NODE_ID:
        raise ProtocolError(f"node_id {node_id} outside [0, {MAX_NODE_ID}]")
    if not 0 < msg_id < (1 << MSG_BITS):
        raise ProtocolError(f"msg_id {msg_id} outside [1, {(1 << MSG_BITS) - 1}]")
    return node_id << MSG_BITS | msg_id


def split_id(can_id: int) -> tuple[int, int]:
    """``(node_id, msg_id)`` of an 11-bit id; raises :class:`ProtocolError` if it is wider."""
    if not 0 <= can_id < 1 << (NODE_BITS + MSG_BITS):
        raise ProtocolError(f"CAN id {can_id:#x} is not an 11-bit id of this protocol")
    return can_id >> MSG_BITS, can_id & ((1 << MSG_BITS) - 1)


def encode_can(msg: Message, node_id: int = DEFAULT_NODE_ID) -> tuple[int, bytes]:
    """``(arbitration_id, data)`` for ``msg``; fields validated."""
    return arbitration_id(node_id, msg.ID), encode_payload(msg)


def decode_can(can_id: int, data: bytes) -> tuple[int, Message]:
    """``(node_id, message)`` from a received frame; raises :class:`ProtocolError`."""
    node_id, msg_id = split_id(can_id)
    return node_id, decode_payload(msg_id, bytes(data))
