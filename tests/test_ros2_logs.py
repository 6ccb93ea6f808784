"""ROS 2 logs: a scene's and a recording's MCAP with the ``ros2`` profile, read back with
mcap-ros2-support and with rosbags (two CDR decoders), equal to the JSON recording."""
from __future__ import annotations

import math

import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.typesys import Stores, get_typestore

import host_driver as hd
from firmware_model.errors import SceneError
from firmware_model.plant import FIDELITIES
from firmware_model.scenes.mcap_trace import TRUTH_TOPIC, open_trace
from firmware_model.scenes.runner import run_scene
from host_driver.record import record
from protocol import ros2
from protocol.json_schema import topic
import protocol as p
import json

TYPESTORE = get_typestore(Stores.ROS2_HUMBLE)


def _scene(path, profile: str):
    trace = open_trace(path, "grasp-grape", profile)
    try:
        run_scene("grasp-grape", fidelity=FIDELITIES["reduced"], observe=trace)
    finally:
        trace.close()


def _ros2(path) -> dict[str, list]:
    """Every message by topic, decoded by mcap-ros2-support; each checked against rosbags'
    own CDR decoder of the same bytes."""
    out: dict[str, list] = {}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == "ros2"
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            assert (schema.encoding, channel.message_encoding) == ("ros2msg", "cdr")
            assert schema.name == ros2.TOPICS[channel.topic]
            other = TYPESTORE.deserialize_cdr(message.data, schema.name)
            if schema.name == "sensor_msgs/msg/JointState":
                assert list(other.name) == list(decoded.name) == [ros2.JOINT]
                for field in ("position", "velocity", "effort"):
                    assert _same(list(getattr(other, field)), list(getattr(decoded, field)))
                assert other.header.stamp.nanosec == decoded.header.stamp.nanosec
            elif schema.name == "std_msgs/msg/Float64":
                assert _same([other.data], [decoded.data])
            else:
                assert [(kv.key, kv.value) for kv in other.status[0].values] == \
                    [(kv.key, kv.value) for kv in decoded.status[0].values]
            out.setdefault(channel.topic, []).append((message.log_time, decoded))
    return out


def _same(a: list[float], b: list[float]) -> bool:
    return len(a) == len(b) and all(x == y or (math.isnan(x) and math.isnan(y))
                                    for x, y in zip(a, b))


def _json(path) -> dict[str, list]:
    out: dict[str, list] = {}
    with open(path, "rb") as f:
        for _, channel, message in make_reader(f).iter_messages():
            out.setdefault(channel.topic, []).append((message.log_time,
                                                      json.loads(message.data)))
    return out


def test_a_scene_in_the_ros2_profile_carries_the_json_recordings_values(tmp_path):
    """grasp-grape both ways: the pull, the tension, the depth, the state and faults, and
    the plant's truth are the JSON recording's, message for message, at its times."""
    _scene(tmp_path / "run.mcap", "json")
    _scene(tmp_path / "ros2.mcap", "ros2")
    js, rs = _json(tmp_path / "run.mcap"), _ros2(tmp_path / "ros2.mcap")
    motion, effort = js[topic(p.StatusMotion)], js[topic(p.StatusEffort)]
    joints = rs["/kirispoon/joint_states"]
    assert len(joints) == len(motion) > 1000
    for (t, j), (tm, m), (_, e) in zip(joints, motion, effort):
        assert t == tm and _same([j.position[0], j.effort[0]], [_f(m["dx"]), _f(e["tension"])])
    assert [d.data for _, d in rs["/kirispoon/depth"]] == [_f(m["depth"]) for _, m in motion]
    states = [s for _, s in js[topic(p.StatusState)]]
    diags = [d.status[0] for _, d in rs["/kirispoon/diagnostics"]]
    assert [d.message for d in diags] == [s["state"] for s in states]
    assert {d.level for d in diags} <= {ros2.OK, ros2.WARN, ros2.ERROR}
    # the grip: the state a feeding stack waits on, and the active limit it names
    assert "HOLDING" in {d.message for d in diags}
    truth = js[TRUTH_TOPIC]
    tj, td = rs["/truth/joint_states"], rs["/truth/depth"]
    assert [(j.position[0], j.effort[0]) for _, j in tj] == \
        [(t["dx"], t["tension"]) for _, t in truth]
    assert [d.data for _, d in td] == [t["depth"] for _, t in truth]
    # the velocity, each side the pull's rate between samples: the board's belief moves
    # with the truth (within a count's step a tick, 5.4 mm/s at 1 ms) wherever it moves
    speeds = [(b.velocity[0], t.velocity[0]) for (_, b), (_, t) in zip(joints, tj)]
    moving = [(b, t) for b, t in speeds if abs(t) > 5e-3]
    assert len(moving) > 20
    assert sum(abs(b - t) for b, t in moving) / len(moving) < 0.2 * \
        sum(abs(t) for _, t in moving) / len(moving)


def _f(value) -> float:
    """A JSON value as the ROS 2 message carries it (JSON writes an unknown as null)."""
    return math.nan if value is None else float(value)


def test_a_recording_in_the_ros2_profile_is_a_bag_of_standard_messages(tmp_path):
    """``record(..., profile="ros2")`` on the simulator: the depth at the telemetry rate,
    the joint state and the diagnostics at the status rate, each one decodable by rosbags;
    the board homed, so the diagnostics say OK and the depths are known."""
    out = tmp_path / "rec.mcap"
    summary = record("sim:?fidelity=reduced", out, rate=200, seconds=3.0, progress=False,
                     profile="ros2")
    assert summary["ended"] == "time"
    rs = _ros2(out)
    assert set(rs) == {"/kirispoon/joint_states", "/kirispoon/depth", "/kirispoon/diagnostics"}
    assert len(rs["/kirispoon/depth"]) > 5 * len(rs["/kirispoon/joint_states"]) >= 50
    assert all(math.isfinite(d.data) for _, d in rs["/kirispoon/depth"][-10:])
    last = rs["/kirispoon/diagnostics"][-1][1].status[0]
    assert last.level == ros2.OK and last.message == "READY"
    assert dict((kv.key, kv.value) for kv in last.values)["faults"] == "NONE"
    stamps = [t for t, _ in rs["/kirispoon/depth"]]
    assert stamps == sorted(stamps)


def test_an_unknown_profile_is_refused_by_name(tmp_path):
    with pytest.raises(hd.InvalidArgument, match="profile"):
        record("sim:", tmp_path / "x.mcap", seconds=0.1, progress=False, profile="ros1")
    with pytest.raises(SceneError, match="profile"):
        open_trace(tmp_path / "y.mcap", "step-depth", "ros1")


def test_the_command_lines_write_the_ros2_profile(tmp_path):
    from host_driver.cli import main
    assert main(["scene", "step-depth", "--fidelity", "reduced", "--mcap",
                 str(tmp_path / "s.mcap"), "--profile", "ros2"]) == 0
    assert len(_ros2(tmp_path / "s.mcap")["/kirispoon/joint_states"]) > 100
    assert main(["record", "sim:?fidelity=reduced", "--out", str(tmp_path / "r.mcap"),
                 "--seconds", "0.5", "--profile", "ros2"]) == 0
    assert _ros2(tmp_path / "r.mcap")["/kirispoon/depth"]
