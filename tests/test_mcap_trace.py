"""``kirispoon scene NAME --mcap FILE``: the run read back with ``mcap`` has every topic at
the depth-tick rate, without gaps, and the scene trace's own values."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from mcap.reader import make_reader

import protocol as p
from firmware_model.scene_runner import run_scene
from firmware_model.scenes.mcap_trace import TRUTH_TOPIC, McapTrace
from host_driver.layout_plot import LAYOUT, PlotError, plot_layout
from protocol.json_schema import schema, topic


def _read(path):
    topics: dict[str, list] = {}
    schemas = {}
    with open(path, "rb") as f:
        for record_schema, channel, message in make_reader(f).iter_messages():
            topics.setdefault(channel.topic, []).append(
                (message.log_time, json.loads(message.data)))
            schemas[channel.topic] = json.loads(record_schema.data)
    return topics, schemas


def test_a_scene_recorded_as_mcap_reads_back_whole_and_true(tmp_path):
    path = tmp_path / "grasp.mcap"
    trace = McapTrace(path, "grasp-grape")
    try:
        result = run_scene("grasp-grape", observe=trace)
    finally:
        trace.close()
    topics, schemas = _read(path)
    arrays = result.trace.arrays()
    ticks = arrays["t"].size
    expected = {topic(cls) for cls in p.STATUS_GROUP} | {TRUTH_TOPIC}
    assert set(topics) == expected
    for name, rows in topics.items():
        stamps = [t for t, _ in rows]
        assert len(rows) == ticks, name  # the scene's duration at 1 kHz
        gaps = {b - a for a, b in zip(stamps, stamps[1:])}
        assert gaps == {1_000_000}, (name, sorted(gaps)[:5])  # one each ms, none missing
    truth = [row for _, row in topics[TRUTH_TOPIC]]
    assert [r["dx"] for r in truth] == list(arrays["dx"])
    assert [r["tension"] for r in truth] == list(arrays["tension"])
    assert [r["squeeze"] for r in truth] == list(arrays["squeeze"])
    states = [row["state"] for _, row in topics[topic(p.StatusState)]]
    assert states == [str(p.State(s)) for s in arrays["state"]]
    # one schema per protocol message, from its fields
    motion = schemas[topic(p.StatusMotion)]
    assert motion["title"] == "kirispoon.StatusMotion"
    assert set(motion["properties"]) == {f.name for f in p.StatusMotion.FIELDS}
    # the belief and the truth side by side: the board's depth tracks the plant's
    belief = [row["depth"] for _, row in topics[topic(p.StatusMotion)]]
    true_depth = [r["depth"] for r in truth]
    assert max(abs(a - b) for a, b in zip(belief[-100:], true_depth[-100:])) < 100e-6


def test_the_scene_command_writes_mcap(tmp_path):
    out = subprocess.run([sys.executable, "-m", "host_driver.cli", "scene", "step-depth",
                          "--mcap", str(tmp_path / "s.mcap")], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    assert "wrote" in out.stderr and (tmp_path / "s.mcap").stat().st_size > 10_000
    topics, _ = _read(tmp_path / "s.mcap")
    assert len(topics[TRUTH_TOPIC]) == len(topics[topic(p.StatusCounts)]) > 1000


def test_plot_mcap_draws_every_path_of_the_layout_a_file_has(tmp_path):
    path = tmp_path / "grasp.mcap"
    trace = McapTrace(path, "step-depth")
    try:
        run_scene("step-depth", observe=trace)
    finally:
        trace.close()
    layout = json.loads(LAYOUT.read_text())["configById"]
    paths = {path["value"] for panel in layout.values() for path in panel["paths"]}
    drawn = plot_layout(path, tmp_path / "layout.png")
    # a scene has no telemetry topic (the status group is its 1 kHz trace): all but that
    assert set(drawn) == {x for x in paths if not x.startswith(topic(p.Telemetry))}
    assert (tmp_path / "layout.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_plot_mcap_names_a_file_it_cannot_read(tmp_path):
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"not an mcap file at all")
    out = subprocess.run([sys.executable, "-m", "host_driver.cli", "plot-mcap", str(bad),
                          "--out", str(tmp_path / "x.png")], capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 1 and "cannot read" in out.stderr, out.stderr
    with pytest.raises(PlotError):
        plot_layout(bad, tmp_path / "x.png")
    assert not (tmp_path / "x.png").exists()


def test_the_shipped_foxglove_layout_plots_topics_and_fields_that_exist():
    """Every path the layout plots names a topic a recording or the live view has, and a
    field of its schema (the protocol table's, or the truth's)."""
    from firmware_model.scenes.mcap_trace import TRUTH_SCHEMA
    layout = json.loads((Path(p.__file__).parent / "foxglove_layout.json").read_text())
    fields = {topic(cls): set(schema(cls)["properties"])
              for cls in (*p.STATUS_GROUP, p.Telemetry)}
    fields[TRUTH_TOPIC] = set(TRUTH_SCHEMA["properties"])
    paths = [path["value"] for panel in layout["configById"].values()
             for path in panel["paths"]]
    assert len(paths) >= 10
    for path in paths:
        name, _, field = path.partition(".")
        assert field in fields[name], path
    plotted = {path.partition(".")[2] for path in paths}
    assert {"depth", "target_depth", "tension", "current", "squeeze", "state",
            "faults"} <= plotted
    # each path carries what Foxglove's panel types require of it (a Plot path: value,
    # enabled, timestampMethod), and the layout tree names only panels it configures
    for key, panel in layout["configById"].items():
        needed = {"value", "timestampMethod"} | ({"enabled"} if key.startswith("Plot!") else set())
        assert all(needed <= set(path) for path in panel["paths"]), key

    def leaves(node):
        return [node] if isinstance(node, str) else leaves(node["first"]) + leaves(node["second"])
    assert sorted(leaves(layout["layout"])) == sorted(layout["configById"])
