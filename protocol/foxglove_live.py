"""The protocol's messages served live on a Foxglove WebSocket (loopback by default).

One channel per message class, on the topics and under the JSON schemas of the MCAP
recordings (:mod:`.json_schema`), so a layout made on a recording works on the live view.
Both ends use it: ``kirispoon sim --foxglove`` (the board's broadcasts and the plant's truth)
and the console's ``watch --foxglove`` (what the host receives). The server is
``foxglove-sdk``'s, in the ``viz`` extra; without it :class:`ViewerMissing` names the extra.
"""
from __future__ import annotations

from collections.abc import Iterable

from .errors import ProtocolError
from .json_schema import as_json, schema, topic
from .messages import STATUS_GROUP, Message, Telemetry

#: the live view's default address: Foxglove's own default port, on loopback
DEFAULT_ADDRESS = ("127.0.0.1", 8765)


class ViewerMissing(ProtocolError):
    """A live view asked for without the ``viz`` extra installed."""


def parse_address(text: str) -> tuple[str, int]:
    """``HOST:PORT`` or ``:PORT`` (loopback) as ``(host, port)``; port 0 picks a free one."""
    host, _, port = text.rpartition(":")
    try:
        return host or DEFAULT_ADDRESS[0], int(port)
    except ValueError:
        raise ProtocolError(f"a live view's address is HOST:PORT, got {text!r}") from None


class FoxgloveServer:
    """A Foxglove WebSocket server with a JSON channel for each message class in
    ``classes`` (the status group and telemetry by default)."""

    def __init__(self, host: str = DEFAULT_ADDRESS[0], port: int = DEFAULT_ADDRESS[1],
                 classes: Iterable[type[Message]] = (*STATUS_GROUP, Telemetry)):
        try:
            import foxglove
        except ImportError:
            raise ViewerMissing("the live view needs the viewer extra: "
                                "pip install 'kiri-spoon[viz]'") from None
        self._foxglove = foxglove
        self._server = foxglove.start_server(name="kiri-spoon", host=host, port=port)
        self.url = f"ws://{host}:{self._server.port}"
        self._channels = {cls: self.channel(topic(cls), schema(cls)) for cls in classes}

    def channel(self, name: str, json_schema: dict):
        """Another JSON channel on topic ``name`` (its ``log(bytes, log_time=ns)`` sends)."""
        return self._foxglove.Channel(name, schema=json_schema, message_encoding="json")

    def log(self, msg: Message, stamp_ns: int) -> None:
        """Send ``msg`` at ``stamp_ns`` (ns of the sender's clock)."""
        self._channels[type(msg)].log(as_json(msg), log_time=stamp_ns)

    def close(self) -> None:
        self._server.stop()
