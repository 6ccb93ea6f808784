"""The standard ROS 2 types the bridge speaks, as DDS types with ROS 2's names.

ROS 2 runs on DDS: a topic ``/kirispoon/depth`` is the DDS topic ``rt/kirispoon/depth``,
and a type ``std_msgs/msg/Float64`` is the DDS type ``std_msgs::msg::dds_::Float64_`` (ROS
2's name mangling). Declared here with cyclonedds's IDL classes (the ``ros2`` extra), their
fields as ROS 2 defines them, so a ROS 2 node on the same domain (with rmw_cyclonedds, or
any RMW that speaks standard DDS) matches them. (No postponed annotations here:
cyclonedds reads each field's type from its evaluated annotation.)
"""

from dataclasses import dataclass
from typing import TYPE_CHECKING

import cyclonedds.idl.types as t
from cyclonedds.idl import IdlStruct

if TYPE_CHECKING:  # (a sequence is a list of its elements; at run time, cyclonedds's marker)
    Seq = list
else:
    Seq = t.sequence


def dds_topic(topic: str) -> str:
    """The DDS topic of ROS 2 topic ``topic``: ``rt`` and the name."""
    return f"rt{topic}"


@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    """A time since the epoch: ``sec`` s and ``nanosec`` ns."""

    sec: t.int32
    nanosec: t.uint32


@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    """A message's stamp and the frame its values are in."""

    stamp: Time
    frame_id: str


@dataclass
class Float64(IdlStruct, typename="std_msgs::msg::dds_::Float64_"):
    """One value: a depth (m) here."""

    data: t.float64


@dataclass
class JointState(IdlStruct, typename="sensor_msgs::msg::dds_::JointState_"):
    """Joints by name, each with position (m), velocity (m/s) and effort (N)."""

    header: Header
    name: Seq[str]
    position: Seq[t.float64]
    velocity: Seq[t.float64]
    effort: Seq[t.float64]


@dataclass
class KeyValue(IdlStruct, typename="diagnostic_msgs::msg::dds_::KeyValue_"):
    """One named value of a diagnostic status, as text."""

    key: str
    value: str


@dataclass
class DiagnosticStatus(IdlStruct, typename="diagnostic_msgs::msg::dds_::DiagnosticStatus_"):
    """A component's level (0 OK, 1 WARN, 2 ERROR, 3 STALE), message and values."""

    level: t.byte
    name: str
    message: str
    hardware_id: str
    values: Seq[KeyValue]


@dataclass
class DiagnosticArray(IdlStruct, typename="diagnostic_msgs::msg::dds_::DiagnosticArray_"):
    """The statuses of a system's components at one time."""

    header: Header
    status: Seq[DiagnosticStatus]


def header(d: dict) -> Header:
    return Header(Time(d["stamp"]["sec"], d["stamp"]["nanosec"]), d["frame_id"])


def joint_state(d: dict) -> JointState:
    """A :func:`protocol.ros2.joint_state` dict as its DDS sample."""
    return JointState(header(d["header"]), list(d["name"]), list(d["position"]),
                      list(d["velocity"]), list(d["effort"]))


def diagnostic_array(d: dict) -> DiagnosticArray:
    """A :func:`protocol.ros2.diagnostics` dict as its DDS sample."""
    return DiagnosticArray(header(d["header"]), [
        DiagnosticStatus(s["level"], s["name"], s["message"], s["hardware_id"],
                         [KeyValue(kv["key"], kv["value"]) for kv in s["values"]])
        for s in d["status"]])
