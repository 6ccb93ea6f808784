"""CAN transport through python-can: any interface and channel (``virtual``, ``slcan``, ...)."""
from __future__ import annotations

from typing import Protocol

import can
import serial

import protocol as p

from ..errors import LinkLost, NoDevice
from .base import LINK_ERRORS, ThreadedLink
from .protocol_buffered import SCHEME as BUFFERED

if __package__ not in serial.protocol_handler_packages:  # makes buffered:// known to pyserial
    serial.protocol_handler_packages.append(__package__)


#: python-can's own, and the port's underneath
_BUS_ERRORS: tuple[type[BaseException], ...] = (can.CanError, *LINK_ERRORS)


class CanBus(Protocol):
    """What the link asks of its bus: python-can's ``BusABC`` has it, and so does a bus
    wrapped to inject faults (:class:`hil_stubs.link_faults.FaultyCanBus`)."""

    def send(self, msg: can.Message, timeout: float | None = None) -> None: ...

    def recv(self, timeout: float | None = None) -> can.Message | None: ...

    def shutdown(self) -> None: ...


class CanLink(ThreadedLink):
    """Frames to and from one node id on a python-can bus."""

    kind = "can"

    def __init__(self, interface: str, channel: str, node_id: int = p.DEFAULT_NODE_ID,
                 bitrate: int = 500_000, **bus_options):
        super().__init__()
        self.node_id = node_id
        self.url = f"can:{interface}:{channel}"
        options = dict(bus_options)
        if interface != "virtual":
            options.setdefault("bitrate", bitrate)
        if interface == "slcan" and "://" not in channel:
            channel = BUFFERED + channel  # python-can reads SLCAN a byte a call: buffer it
        try:
            self.bus: CanBus = can.Bus(interface=interface, channel=channel, **options)
        except (can.CanError, OSError, ValueError, ImportError) as exc:
            raise NoDevice(f"cannot open CAN {interface}:{channel}: {exc}") from None

    def send(self, msg: p.Message) -> None:
        if self.closed:
            raise LinkLost(f"{self.url} is closed")
        can_id, data = p.encode_can(msg, self.node_id)
        frame = can.Message(arbitration_id=can_id, data=data, is_extended_id=False)
        try:
            with self._tx_lock:  # (python-can's slcan writes its ASCII line unlocked)
                self.bus.send(frame)
        except _BUS_ERRORS as exc:
            raise LinkLost(f"{self.url}: {exc}") from exc

    def _read_once(self):
        try:
            frame = self.bus.recv(0.02)
        except _BUS_ERRORS as exc:
            raise LinkLost(f"{self.url}: {exc}") from exc
        if frame is None or frame.is_extended_id or frame.is_remote_frame:
            return ()
        try:
            node, msg = p.decode_can(frame.arbitration_id, bytes(frame.data))
        except p.ProtocolError:
            self.rx_errors += 1
            return ()
        if node != self.node_id or msg.IS_COMMAND:
            return ()  # another node's traffic, or our own commands echoed back
        return (msg,)

    def close(self) -> None:
        super().close()
        try:
            self.bus.shutdown()
        except (can.CanError, OSError):
            pass
