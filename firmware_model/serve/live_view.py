"""``kirispoon sim ... --foxglove [HOST:PORT]``: the board's broadcasts and the plant's truth
served live on a Foxglove WebSocket (loopback by default), for the Foxglove app.

Topics are those of an MCAP recording (``kirispoon record``, ``kirispoon scene --mcap``):
``/board/<Message>`` for the status group and the telemetry, one JSON schema per protocol
message (:mod:`protocol.foxglove_live`), and ``/truth/plant``. Without the ``viz`` extra
:class:`protocol.foxglove_live.ViewerMissing` names it.
"""
from __future__ import annotations

import json
from typing import TYPE_CHECKING

from protocol.foxglove_live import FoxgloveServer

from ..scenes.mcap_trace import TRUTH_SCHEMA, TRUTH_TOPIC, truth_json

if TYPE_CHECKING:  # pragma: no cover
    from ..sim.simulator import Simulator

#: the live view's rate (Hz of simulated time): a plot needs no more, and the server's
#: cycle budget stays the board's
VIEW_RATE = 200.0


class LiveView:
    """A Foxglove WebSocket server publishing ``sim``'s state at :data:`VIEW_RATE`."""

    def __init__(self, host: str, port: int):
        self._server = FoxgloveServer(host, port)
        self.url = self._server.url
        self._truth = self._server.channel(TRUTH_TOPIC, TRUTH_SCHEMA)
        self._next = 0.0

    def publish(self, sim: "Simulator") -> None:
        """Publish the state now if a view period has passed (simulated time)."""
        if sim.time < self._next:
            return
        self._next = sim.time + 1.0 / VIEW_RATE
        stamp = round(sim.time * 1e9)
        for msg in (*sim.endpoint.status_group(), sim.endpoint.telemetry_now()):
            self._server.log(msg, stamp)
        self._truth.log(json.dumps(truth_json(sim)).encode(), log_time=stamp)

    def close(self) -> None:
        self._server.close()
