"""The live ROS 2 bridge: ``kirispoon ros2-bridge`` in its own process on a simulator behind
a pty, and a cyclonedds reader and writer here, on a domain of this test's own."""
from __future__ import annotations

import math
import os
import subprocess
import sys
import time

import pytest
from cyclonedds.core import Policy, Qos, ReadCondition, SampleState, ViewState, InstanceState
from cyclonedds.core import WaitSet
from cyclonedds.domain import DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

from host_driver import ros2_dds as dds
from protocol import ros2
from sim_process import sim_process

QOS = Qos(Policy.Reliability.Reliable(duration(milliseconds=100)),
          Policy.History.KeepLast(10), Policy.Durability.Volatile)


class Node:
    """What a ROS 2 node on the domain sees: the bridge's topics, and a writer of depth
    commands, under ROS 2's DDS names and QoS."""

    def __init__(self, domain: int):
        self.dp = DomainParticipant(domain)
        self.readers = {name: DataReader(self.dp, Topic(self.dp, dds.dds_topic(name), cls),
                                         qos=QOS)
                        for name, cls in (("/kirispoon/joint_states", dds.JointState),
                                          ("/kirispoon/depth", dds.Float64),
                                          ("/kirispoon/diagnostics", dds.DiagnosticArray))}
        self.command = DataWriter(self.dp, Topic(self.dp, dds.dds_topic(ros2.DEPTH_COMMAND),
                                                 dds.Float64), qos=QOS)
        self.waitset = WaitSet(self.dp)
        for reader in self.readers.values():
            self.waitset.attach(ReadCondition(reader, SampleState.Any | ViewState.Any
                                              | InstanceState.Any))
        self.got: dict[str, list] = {name: [] for name in self.readers}

    def until(self, done, timeout: float) -> bool:
        """Take what arrives (blocking on the DDS waitset, not a sleep) until ``done()``."""
        end = time.monotonic() + timeout
        while not done():
            left = end - time.monotonic()
            if left <= 0:
                return False
            self.waitset.wait(duration(milliseconds=int(min(left, 0.2) * 1000) + 1))
            for name, reader in self.readers.items():
                self.got[name] += reader.take(N=100)
        return True

    def state(self) -> str | None:
        diags = self.got["/kirispoon/diagnostics"]
        return diags[-1].status[0].message if diags else None


def test_a_node_on_the_domain_sees_the_spoon_as_a_joint_and_moves_it():
    domain = 100 + os.getpid() % 100  # (a domain of this test's own)
    with sim_process("--serial") as (target, _):
        bridge = subprocess.Popen([sys.executable, "-m", "host_driver.cli", "ros2-bridge",
                                   target, "--domain", str(domain), "--seconds", "10"],
                                  stderr=subprocess.PIPE, text=True)
        try:
            node = Node(domain)
            # (each topic arrives on its own: READY may come before the first joint state)
            assert node.until(lambda: node.state() == "READY" and
                              bool(node.got["/kirispoon/joint_states"]), 20.0), node.got
            joint = node.got["/kirispoon/joint_states"][-1]
            assert list(joint.name) == [ros2.JOINT] and math.isfinite(joint.position[0])
            # a refused command changes nothing; a good one moves the spoon there
            node.command.write(dds.Float64(math.nan))
            node.command.write(dds.Float64(5e-3))
            assert node.until(lambda: node.state() == "HOLDING" and abs(
                node.got["/kirispoon/depth"][-1].data - 5e-3) < 0.1e-3, 10.0), \
                node.got["/kirispoon/depth"][-3:]
            assert node.got["/kirispoon/joint_states"][-1].position[0] > 1e-3
            diag = node.got["/kirispoon/diagnostics"][-1].status[0]
            assert diag.level == ros2.OK and diag.hardware_id == target
        finally:
            err = bridge.communicate(timeout=30)[1]
    assert bridge.returncode == 0, err
    assert "depth_command nan refused: InvalidArgument" in err
    assert "2 depth commands taken" in err


def test_without_cyclonedds_the_bridge_names_its_extra(monkeypatch):
    import builtins
    from host_driver.ros2_bridge import BridgeUnavailable, Ros2Bridge
    real = builtins.__import__

    def no_dds(name, *args, **kwargs):
        if name.startswith("cyclonedds"):
            raise ImportError(name)
        return real(name, *args, **kwargs)
    monkeypatch.setattr(builtins, "__import__", no_dds)
    with pytest.raises(BridgeUnavailable, match=r"kiri-spoon\[ros2\]"):
        Ros2Bridge(None)  # type: ignore[arg-type]
