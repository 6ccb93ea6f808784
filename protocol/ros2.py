"""The board's messages as standard ROS 2 messages, and an MCAP log of them with the ``ros2``
profile (``ros2msg`` schemas, CDR messages) that ROS 2's tools replay: ``ros2 bag play``,
rosbags, PlotJuggler's ROS 2 plugin, Foxglove.

Topics, in ROS 2's naming:

* ``/kirispoon/joint_states``: ``sensor_msgs/msg/JointState`` of one joint,
  :data:`JOINT`, the pull: position the believed pull ``dx`` (m), velocity its rate between
  two status samples (m/s; the wire carries no speed), effort the tension estimate (N);
* ``/kirispoon/depth``: ``std_msgs/msg/Float64``, the believed depth (m);
* ``/kirispoon/diagnostics``: ``diagnostic_msgs/msg/DiagnosticArray`` of one status, the
  board's: its level from the state (OK; WARN homing or not homed; ERROR faulted), the
  state's name as its message, and the state, faults, active limit, flags, grip force,
  winding's temperature rise and target depth as key-values;
* ``/kirispoon/depth_command`` (the live bridge's, taken): ``std_msgs/msg/Float64``, a depth
  (m) to move to;
* for a scene, the plant's truth beside them: ``/truth/joint_states`` (the true pull, its
  rate and the true tension) and ``/truth/depth``.

An unknown value (a board not homed) is NaN, as on the wire. Times are the log's clock
(ns), as ``header.stamp``.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from .enums import State, StatusFlag
from .messages import Message, StatusCounts, StatusEffort, StatusMotion, StatusState

JOINT = "kirispoon_pull"  #: the joint's name in every JointState
PROFILE = "ros2"  #: the MCAP profile ROS 2's tools look for
FRAME = "kirispoon"  #: ``header.frame_id``

_TIME = "int32 sec\nuint32 nanosec\n"
_HEADER = "builtin_interfaces/Time stamp\nstring frame_id\n"
_SEP = "=" * 80 + "\n"


def _with(definition: str, *deps: tuple[str, str]) -> str:
    """A message definition with its dependencies, in the concatenated form ROS 2 bags
    store (``MSG: pkg/Type`` after a line of ``=``)."""
    return definition + "".join(f"{_SEP}MSG: {name}\n{text}" for name, text in deps)


#: each ROS 2 type this log writes, with its definition (the standard ones, verbatim in
#: their fields)
MSGDEFS: dict[str, str] = {
    "sensor_msgs/msg/JointState": _with(
        "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\n"
        "float64[] effort\n", ("std_msgs/Header", _HEADER), ("builtin_interfaces/Time", _TIME)),
    "std_msgs/msg/Float64": "float64 data\n",
    "diagnostic_msgs/msg/DiagnosticArray": _with(
        "std_msgs/Header header\nDiagnosticStatus[] status\n",
        ("diagnostic_msgs/DiagnosticStatus",
         "byte OK=0\nbyte WARN=1\nbyte ERROR=2\nbyte STALE=3\nbyte level\nstring name\n"
         "string message\nstring hardware_id\nKeyValue[] values\n"),
        ("diagnostic_msgs/KeyValue", "string key\nstring value\n"),
        ("std_msgs/Header", _HEADER), ("builtin_interfaces/Time", _TIME)),
}

#: the topic the bridge takes a depth command on (m), ``std_msgs/msg/Float64``
DEPTH_COMMAND = "/kirispoon/depth_command"
#: topic: its ROS 2 type
TOPICS: dict[str, str] = {
    "/kirispoon/joint_states": "sensor_msgs/msg/JointState",
    "/kirispoon/depth": "std_msgs/msg/Float64",
    "/kirispoon/diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
    "/truth/joint_states": "sensor_msgs/msg/JointState",
    "/truth/depth": "std_msgs/msg/Float64",
}

OK, WARN, ERROR = 0, 1, 2  #: DiagnosticStatus levels


def header(stamp_ns: int) -> dict:
    """A ``std_msgs/Header`` at ``stamp_ns``."""
    return {"stamp": {"sec": stamp_ns // 1_000_000_000, "nanosec": stamp_ns % 1_000_000_000},
            "frame_id": FRAME}


def joint_state(stamp_ns: int, position: float, velocity: float, effort: float) -> dict:
    """The pull as a ``sensor_msgs/msg/JointState`` (m, m/s, N)."""
    return {"header": header(stamp_ns), "name": [JOINT], "position": [position],
            "velocity": [velocity], "effort": [effort]}


def diagnostics(stamp_ns: int, state: StatusState, counts: StatusCounts | None,
                hardware_id: str) -> dict:
    """The board's status as a ``diagnostic_msgs/msg/DiagnosticArray`` of one status."""
    level = ERROR if state.state is State.FAULT else \
        WARN if state.state in (State.BOOT, State.HOMING) or \
        not state.flags & StatusFlag.HOMED else OK
    values = {"state": state.state.name, "faults": _names(state.faults),
              "active_limit": state.active_limit.name, "flags": _names(state.flags),
              "grip_force_N": repr(state.grip_force),
              "temperature_rise_K": repr(state.temperature_rise)}
    if counts is not None:
        values["target_depth_m"] = repr(counts.target_depth)
    return {"header": header(stamp_ns), "status": [{
        "level": level, "name": "kirispoon: board", "message": state.state.name,
        "hardware_id": hardware_id,
        "values": [{"key": k, "value": v} for k, v in values.items()]}]}


def _names(flags: Any) -> str:
    """A flag value's member names joined by ``|`` (NONE where none is set)."""
    names = [m.name for m in type(flags) if m.value and flags & m == m and m.name]
    return "|".join(names) if names else "NONE"


class PullRate:
    """A pull's rate (m/s) between one sample and the last (0 for the first): the wire
    carries no speed, so the joint's velocity is its position's difference."""

    def __init__(self) -> None:
        self._last: tuple[int, float] | None = None

    def __call__(self, stamp_ns: int, pull: float) -> float:
        last, self._last = self._last, (stamp_ns, pull)
        if last is None or stamp_ns <= last[0]:
            return 0.0
        return (pull - last[1]) / ((stamp_ns - last[0]) * 1e-9)


def status_samples(messages: list[Message], stamp_ns: int, rate: PullRate,
                   hardware_id: str) -> dict[str, dict]:
    """A status group (any of its four messages) as ROS 2 messages by topic: the joint
    state (StatusMotion, with StatusEffort's tension), the depth (StatusMotion) and the
    diagnostics (StatusState, with StatusCounts)."""
    group = {type(m): m for m in messages}
    motion, effort = group.get(StatusMotion), group.get(StatusEffort)
    out: dict[str, dict] = {}
    if isinstance(motion, StatusMotion):
        tension = effort.tension if isinstance(effort, StatusEffort) else math.nan
        out["/kirispoon/joint_states"] = joint_state(stamp_ns, motion.dx,
                                                     rate(stamp_ns, motion.dx), tension)
        out["/kirispoon/depth"] = {"data": motion.depth}
    state, counts = group.get(StatusState), group.get(StatusCounts)
    if isinstance(state, StatusState):
        out["/kirispoon/diagnostics"] = diagnostics(
            stamp_ns, state, counts if isinstance(counts, StatusCounts) else None, hardware_id)
    return out


class Ros2Log:
    """An MCAP file with the ``ros2`` profile: call :meth:`status` with each status group
    (any of its four messages), :meth:`depth` with a depth alone (telemetry's), and for a
    scene :meth:`truth`; then :meth:`close`. Counts what it wrote per topic."""

    def __init__(self, path: Path | str, hardware_id: str):
        """``hardware_id``: the diagnostics' (the target, or the scene)."""
        from mcap_ros2.writer import Writer  # (mcap-ros2-support: CDR and ros2msg)
        self.path = Path(path)
        self._file = self.path.open("wb")
        self._writer = Writer(self._file)
        self._schemas = {name: self._writer.register_msgdef(name, text)
                         for name, text in MSGDEFS.items()}
        self.hardware_id = hardware_id
        self.counts = dict.fromkeys(TOPICS, 0)
        self._board_rate, self._truth_rate = PullRate(), PullRate()

    def _write(self, topic: str, message: dict, stamp_ns: int) -> None:
        self._writer.write_message(topic, self._schemas[TOPICS[topic]], message,
                                   log_time=stamp_ns, publish_time=stamp_ns,
                                   sequence=self.counts[topic])
        self.counts[topic] += 1

    def status(self, messages: list[Message], stamp_ns: int) -> None:
        """A status group (:func:`status_samples`)."""
        for name, message in status_samples(messages, stamp_ns, self._board_rate,
                                            self.hardware_id).items():
            self._write(name, message, stamp_ns)

    def depth(self, depth: float, stamp_ns: int) -> None:
        """The believed depth (m)."""
        self._write("/kirispoon/depth", {"data": depth}, stamp_ns)

    def truth(self, dx: float, tension: float, depth: float, stamp_ns: int) -> None:
        """The plant's own pull (m), tension (N) and depth (m); the velocity is the true
        pull's rate between samples, as the board's is its belief's."""
        self._write("/truth/joint_states", joint_state(
            stamp_ns, dx, self._truth_rate(stamp_ns, dx), tension), stamp_ns)
        self._write("/truth/depth", {"data": depth}, stamp_ns)

    def close(self) -> None:
        self._writer.finish()
        self._file.close()
