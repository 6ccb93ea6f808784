"""``kirispoon sim ... --foxglove [HOST:PORT]``: the board's broadcasts and the plant's truth
served live on a Foxglove WebSocket (loopback by default), for the Foxglove app.

Topics are those of an MCAP recording (``kirispoon record``, ``kirispoon scene --mcap``):
``/board/<Message>`` for the status group and the telemetry, one JSON schema per protocol
message (:mod:`protocol.json_schema`), and ``/truth/plant``. The server is
``foxglove-sdk``'s, in the ``viz`` extra; without it :class:`ViewerMissing` names the extra.
"""
from __future__ import annotations

import json
from typing import TYPE_CHECKING

import protocol as p
from protocol.json_schema import as_json, schema

from ..errors import FirmwareModelError
from ..scenes.mcap_trace import TRUTH_SCHEMA, TRUTH_TOPIC, truth_json

if TYPE_CHECKING:  # pragma: no cover
    from ..sim.simulator import Simulator

#: the live view's rate (Hz of simulated time): a plot needs no more, and the server's
#: cycle budget stays the board's
VIEW_RATE = 200.0


class ViewerMissing(FirmwareModelError):
    """A viewer option without the ``viz`` extra installed."""


class LiveView:
    """A Foxglove WebSocket server publishing ``sim``'s state at :data:`VIEW_RATE`."""

    def __init__(self, host: str = "127.0.0.1", port: int = 8765):
        try:
            import foxglove
        except ImportError:
            raise ViewerMissing("the live view needs the viewer extra: "
                                "pip install 'kiri-spoon[viz]'") from None
        self._server = foxglove.start_server(name="kiri-spoon", host=host, port=port)
        self.url = f"ws://{host}:{self._server.port}"
        self._channels = {
            cls: foxglove.Channel(f"/board/{cls.__name__}", schema=schema(cls),
                                  message_encoding="json")
            for cls in (*p.STATUS_GROUP, p.Telemetry)}
        self._truth = foxglove.Channel(TRUTH_TOPIC, schema=TRUTH_SCHEMA,
                                       message_encoding="json")
        self._next = 0.0

    def publish(self, sim: "Simulator") -> None:
        """Publish the state now if a view period has passed (simulated time)."""
        if sim.time < self._next:
            return
        self._next = sim.time + 1.0 / VIEW_RATE
        stamp = round(sim.time * 1e9)
        for msg in (*sim.endpoint.status_group(), sim.endpoint.telemetry_now()):
            self._channels[type(msg)].log(as_json(msg), log_time=stamp)
        self._truth.log(json.dumps(truth_json(sim)).encode(), log_time=stamp)

    def close(self) -> None:
        self._server.stop()
