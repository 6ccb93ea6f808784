"""``kirispoon ros2-bridge TARGET``: the board on a ROS 2 domain, live, over DDS.

It publishes, at ``--rate`` Hz from the board's status, the topics of the ROS 2 logs
(:mod:`protocol.ros2`) under ROS 2's DDS names (``rt/kirispoon/joint_states``, types
``sensor_msgs::msg::dds_::JointState_`` and so on, :mod:`.ros2_dds`), and takes a depth
command (m) on ``/kirispoon/depth_command`` (``std_msgs/msg/Float64``): each one a
``set_depth`` that does not wait, so a newer command overtakes an older one as on the
console. A command the driver refuses (NaN, past the depth limit, a faulted board) is said
on stderr and changes nothing. QoS is ROS 2's default for these: reliable, volatile, the
last 10. A ROS 2 node on the same domain (``ROS_DOMAIN_ID``), with rmw_cyclonedds or another
RMW that speaks standard DDS, sees the spoon as it sees a joint.

Needs the ``ros2`` extra (cyclonedds, Eclipse Cyclone DDS's Python binding).
"""
from __future__ import annotations

import sys
import time
from typing import Any

from protocol import ros2

from .client import KiriSpoon
from .errors import KiriSpoonError


#: the topics the bridge publishes (the logs' board topics)
PUBLISHED = ("/kirispoon/joint_states", "/kirispoon/depth", "/kirispoon/diagnostics")


class BridgeUnavailable(KiriSpoonError):
    """The ``ros2`` extra (cyclonedds) is not installed."""


class Ros2Bridge:
    """The board ``spoon`` on DDS domain ``domain``: :meth:`publish` once a period,
    :meth:`take_commands` between, or :meth:`run` for both."""

    def __init__(self, spoon: KiriSpoon, domain: int = 0, hardware_id: str = "kirispoon"):
        try:
            from cyclonedds.core import Policy, Qos
            from cyclonedds.domain import DomainParticipant
            from cyclonedds.pub import DataWriter
            from cyclonedds.sub import DataReader
            from cyclonedds.topic import Topic
            from cyclonedds.util import duration
            from . import ros2_dds
        except ImportError as exc:
            raise BridgeUnavailable("the ROS 2 bridge needs cyclonedds: pip install "
                                    "'kiri-spoon[ros2]'") from exc
        self.spoon, self.hardware_id, self._dds = spoon, hardware_id, ros2_dds
        self._participant: Any = DomainParticipant(domain)
        qos = Qos(Policy.Reliability.Reliable(duration(milliseconds=100)),
                  Policy.History.KeepLast(10), Policy.Durability.Volatile)
        types = {"sensor_msgs/msg/JointState": ros2_dds.JointState,
                 "std_msgs/msg/Float64": ros2_dds.Float64,
                 "diagnostic_msgs/msg/DiagnosticArray": ros2_dds.DiagnosticArray}
        self._writers: dict[str, Any] = {
            name: DataWriter(self._participant, Topic(self._participant,
                                                      ros2_dds.dds_topic(name),
                                                      types[ros2.TOPICS[name]]), qos=qos)
            for name in PUBLISHED}
        self._commands: Any = DataReader(self._participant, Topic(
            self._participant, ros2_dds.dds_topic(ros2.DEPTH_COMMAND), ros2_dds.Float64),
            qos=qos)
        self._rate = ros2.PullRate()
        self.published = 0  #: status samples published
        self.commands: list[tuple[float, str]] = []  #: each depth command and its outcome

    def publish(self) -> None:
        """The board's status now, on every topic, stamped with the system clock (ROS
        time, as a node's ``now()``)."""
        stamp = time.time_ns()
        samples = ros2.status_samples(self.spoon.status().messages(), stamp, self._rate,
                                      self.hardware_id)
        dds = self._dds
        for name, sample in samples.items():
            message = dds.joint_state(sample) if name == "/kirispoon/joint_states" else \
                dds.diagnostic_array(sample) if name == "/kirispoon/diagnostics" else \
                dds.Float64(sample["data"])
            self._writers[name].write(message)
        self.published += 1

    def take_commands(self) -> None:
        """Each depth command that arrived, in order: a ``set_depth`` that does not wait."""
        for sample in self._commands.take(N=32):
            depth = float(sample.data)
            try:
                self.spoon.set_depth(depth, wait=False)
                outcome = "sent"
            except KiriSpoonError as exc:
                outcome = f"refused: {type(exc).__name__}: {exc}"
                print(f"ros2-bridge: depth_command {depth!r} {outcome}", file=sys.stderr)
            self.commands.append((depth, outcome))

    def run(self, rate: float = 100.0, seconds: float | None = None) -> None:
        """Publish at ``rate`` Hz and take commands between, for ``seconds`` s of the link's
        clock (None: until Ctrl-C or the link fails)."""
        period = 1.0 / rate
        link = self.spoon.link
        start = link.now()
        while seconds is None or link.now() - start < seconds:
            t0 = link.now()
            self.publish()
            self.take_commands()
            link.step(max(0.0, period - (link.now() - t0)))

    def close(self) -> None:
        """Leave the domain: the participant's readers and writers go with it."""
        self._writers.clear()
        self._commands = None
        self._participant = None


def main(target: str, rate: float, domain: int, seconds: float | None) -> int:
    """The command: connect, bridge until ``seconds`` or Ctrl-C, say what was done."""
    from . import connect
    t0 = time.monotonic()
    try:
        with connect(target) as spoon:
            spoon.wait_ready()
            bridge = Ros2Bridge(spoon, domain, hardware_id=target)
            print(f"ros2-bridge: {target} on DDS domain {domain}: "
                  + ", ".join(PUBLISHED) + f"; commands on {ros2.DEPTH_COMMAND}",
                  file=sys.stderr, flush=True)
            try:
                bridge.run(rate, seconds)
            except KeyboardInterrupt:
                pass
            finally:
                bridge.close()
    except KiriSpoonError as exc:
        print(f"ros2-bridge: {exc}", file=sys.stderr)
        return 2
    print(f"ros2-bridge: {bridge.published} status samples published, "
          f"{len(bridge.commands)} depth commands taken in {time.monotonic() - t0:.1f} s",
          file=sys.stderr)
    return 0
