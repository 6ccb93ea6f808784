"""A scene's whole run as an MCAP file, on simulated time: the board's belief and, on topics
of their own, the plant's truth, so a viewer (Foxglove) shows where the firmware is wrong
about the sheet.

* ``/board/<Message>``: the board's status group every depth tick (``StatusState``,
  ``StatusMotion``, ``StatusEffort``, ``StatusCounts``), one topic and one JSON schema per
  protocol message (:mod:`protocol.json_schema`);
* ``/truth/plant``: the plant's own pull, depth, tension, squeeze on the food and current.

Log times are the simulator's (ns since it started); the writer is the ``mcap`` package's.
With ``profile="ros2"`` the same run is written as standard ROS 2 messages
(:mod:`protocol.ros2`: the pull as a JointState, the depth, the status as diagnostics, and
the plant's truth on ``/truth/...``) for ROS 2's tools.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING

from mcap.writer import Writer

import protocol as p
from protocol.json_schema import as_json, schema, topic
from protocol.ros2 import Ros2Log

from ..errors import SceneError

if TYPE_CHECKING:  # pragma: no cover
    from ..sim.simulator import Simulator

TRUTH_TOPIC = "/truth/plant"
def object_schema(title: str, description: str, numbers: dict[str, str],
                  booleans: tuple[str, ...] = ()) -> dict:
    """A JSON schema of an object of ``numbers`` (name: description with its unit) and
    ``booleans``, every one required, in that order."""
    properties: dict[str, dict] = {name: {"type": "number", "description": text}
                                   for name, text in numbers.items()}
    properties.update({name: {"type": "boolean"} for name in booleans})
    return {"title": title, "type": "object", "description": description,
            "properties": properties, "required": list(properties)}


TRUTH_SCHEMA = object_schema(
    "kirispoon.PlantTruth", "the simulated plant's own state (what the board estimates)",
    {"dx": "true pull [m]", "depth": "true depth of the sheet [m]",
     "tension": "true string tension [N]", "squeeze": "squeeze on the food [N]",
     "current": "true motor current [A]"})


def truth_json(sim: "Simulator") -> dict:
    """The plant's own state, as :data:`TRUTH_SCHEMA` describes it."""
    s = sim.plant.state
    top = sim.sheet.model_top
    depth = float(sim.sheet.depth(min(max(s.dx, 0.0), top)))
    return {"dx": s.dx, "depth": depth, "tension": s.tension, "squeeze": s.squeeze,
            "current": s.current}


#: the profiles a trace is written in: JSON schemas (Foxglove), or ROS 2's
PROFILES = ("json", "ros2")


class Ros2Trace:
    """:class:`McapTrace`'s run in the ``ros2`` profile (:class:`protocol.ros2.Ros2Log`)."""

    def __init__(self, path: Path | str, scene: str):
        self.path = Path(path)
        self._log = Ros2Log(path, hardware_id=f"kirispoon scene {scene}")
        self.counts = self._log.counts

    def __call__(self, sim: "Simulator") -> None:
        stamp = round(sim.time * 1e9)
        self._log.status(list(sim.endpoint.status_group()), stamp)
        truth = truth_json(sim)
        self._log.truth(truth["dx"], truth["tension"], truth["depth"], stamp)

    def close(self) -> None:
        self._log.close()


def open_trace(path: Path | str, scene: str, profile: str = "json") -> "McapTrace | Ros2Trace":
    """A trace of ``scene`` to ``path`` in ``profile`` (one of :data:`PROFILES`)."""
    if profile not in PROFILES:
        raise SceneError(f"profile must be one of {', '.join(PROFILES)}, not {profile!r}")
    return Ros2Trace(path, scene) if profile == "ros2" else McapTrace(path, scene)


class McapTrace:
    """Writes the run to ``path`` as it goes: call it at every depth tick
    (``run_scene(observe=...)``), then :meth:`close`. Counts what it wrote per topic."""

    def __init__(self, path: Path | str, scene: str):
        self.path = Path(path)
        self._file = self.path.open("wb")
        self._writer = Writer(self._file)
        self._writer.start(profile="", library="kiri-spoon")
        self._channels = {}
        for cls in p.STATUS_GROUP:
            self._channels[topic(cls)] = self._channel(topic(cls), schema(cls))
        self._channels[TRUTH_TOPIC] = self._channel(TRUTH_TOPIC, TRUTH_SCHEMA)
        self._writer.add_metadata("kirispoon", {"scene": scene,
                                                "protocol": str(p.PROTOCOL_VERSION)})
        self.counts = dict.fromkeys(self._channels, 0)

    def _channel(self, topic: str, json_schema: dict) -> int:
        sid = self._writer.register_schema(json_schema["title"], "jsonschema",
                                           json.dumps(json_schema).encode())
        return self._writer.register_channel(topic, "json", sid)

    def _write(self, topic: str, stamp: int, data: bytes) -> None:
        self._writer.add_message(self._channels[topic], log_time=stamp, data=data,
                                 publish_time=stamp, sequence=self.counts[topic])
        self.counts[topic] += 1

    def __call__(self, sim: "Simulator") -> None:
        stamp = round(sim.time * 1e9)
        for msg in sim.endpoint.status_group():
            self._write(topic(type(msg)), stamp, as_json(msg))
        self._write(TRUTH_TOPIC, stamp, json.dumps(truth_json(sim)).encode())

    def close(self) -> None:
        self._writer.finish()
        self._file.close()
