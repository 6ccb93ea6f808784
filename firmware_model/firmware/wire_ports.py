"""The board's own link peripherals, as firmware sees them: its UART (a streaming COBS
deframer in, frames out) and its CAN controller (frames for its node id in, frames out).
The operating system's ports that carry them to a host are in :mod:`firmware_model.serve`."""
from __future__ import annotations

from typing import Iterable

import protocol as p


class SerialBoardPort:
    """The board's UART: a streaming deframer in, COBS frames out."""

    kind = "serial"

    def __init__(self) -> None:
        self.deframer = p.Deframer()

    def parse(self, chunk: bytes) -> Iterable[p.Message | p.ProtocolError]:
        return self.deframer.feed(chunk)

    def encode(self, msg: p.Message) -> bytes:
        return p.encode(msg)


class CanBoardPort:
    """The board's CAN controller: frames for its node id in, frames out."""

    kind = "can"

    def __init__(self, node_id: int) -> None:
        self.node_id = node_id

    def parse(self, frame: tuple[int, bytes]) -> Iterable[p.Message | p.ProtocolError]:
        can_id, data = frame
        try:
            node, msg = p.decode_can(can_id, data)
        except p.ProtocolError as exc:
            if (can_id >> p.can.MSG_BITS) == self.node_id:
                yield exc
            return
        if node == self.node_id:
            yield msg

    def encode(self, msg: p.Message) -> tuple[int, bytes]:
        return p.encode_can(msg, self.node_id)
