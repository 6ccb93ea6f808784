"""``kirispoon record``: a board's telemetry and status as MCAP over a real pty, with no
telemetry gap at 1 kHz, and a readable file when the link dies mid-run."""
from __future__ import annotations

import json
import signal
import subprocess
import sys
import threading

import pytest
from mcap.reader import make_reader

import host_driver as hd
from host_driver.layout_plot import plot_layout
from host_driver.record import record
from sim_process import sim_process


def _read(path):
    topics: dict[str, list] = {}
    with open(path, "rb") as f:
        for _, channel, message in make_reader(f).iter_messages():
            topics.setdefault(channel.topic, []).append(json.loads(message.data))
    return topics


def test_record_over_a_pty_has_no_telemetry_gap_at_1_khz(tmp_path):
    out = tmp_path / "run.mcap"
    with sim_process("--serial") as (target, _):
        summary = record(target, out, rate=1000, seconds=10.0, progress=False)
    assert summary["ended"] == "time" and summary["telemetry_gaps"] == 0, summary
    topics = _read(out)
    counters = [row["counter"] for row in topics["/board/Telemetry"]]
    assert len(counters) >= 9500  # 1 kHz for 10 s
    assert all((b - a) & 0xFFFF == 1 for a, b in zip(counters, counters[1:]))  # none lost
    for name in ("StatusState", "StatusMotion", "StatusEffort", "StatusCounts"):
        assert 80 <= len(topics[f"/board/{name}"]) <= 120  # 10 Hz
    assert {row["state"] for row in topics["/board/StatusState"]} <= {
        str(s) for s in hd.State}


@pytest.mark.parametrize("port", [("--tcp", "127.0.0.1:0"), ("--slcan",)],
                         ids=["socket", "slcan"])
def test_record_works_over_a_socket_and_over_slcan(tmp_path, port):
    """The same recording over the other transports: TCP (``socket://``) and python-can's
    SLCAN on a pty; 200 Hz, which SLCAN's ASCII frames carry with room to spare."""
    out = tmp_path / "run.mcap"
    with sim_process(*port) as (target, _):
        summary = record(target, out, rate=200, seconds=2.0, progress=False)
    assert summary["ended"] == "time" and summary["telemetry_gaps"] == 0, summary
    topics = _read(out)
    counters = [row["counter"] for row in topics["/board/Telemetry"]]
    assert 360 <= len(counters) <= 440  # 200 Hz for 2 s
    assert all((b - a) & 0xFFFF == 1 for a, b in zip(counters, counters[1:]))
    assert 15 <= len(topics["/board/StatusMotion"]) <= 25  # 10 Hz


def test_a_link_killed_mid_record_leaves_a_readable_file(tmp_path):
    out = tmp_path / "cut.mcap"
    with sim_process("--serial") as (target, proc):
        threading.Timer(1.5, proc.kill).start()  # the board dies mid-run
        summary = record(target, out, rate=500, seconds=20.0, progress=False)
    assert summary["ended"] != "time" and summary["seconds"] < 10.0, summary
    topics = _read(out)  # (the reader checks the file's summary and end magic)
    assert len(topics["/board/Telemetry"]) > 200


def test_record_on_the_embedded_simulator_runs_on_simulated_time(tmp_path):
    out = tmp_path / "sim.mcap"
    summary = record("sim:", out, rate=1000, seconds=0.5, progress=False)
    assert summary["ended"] == "time" and summary["telemetry_gaps"] == 0
    stamps = []
    with open(out, "rb") as f:
        for _, channel, message in make_reader(f).iter_messages(topics=["/board/Telemetry"]):
            stamps.append(message.log_time)
    assert len(stamps) >= 500
    assert {b - a for a, b in zip(stamps, stamps[1:])} == {1_000_000}  # 1 kHz, simulated


def test_a_recording_of_a_board_plots_without_the_simulators_truth(tmp_path):
    out = tmp_path / "sim.mcap"
    record("sim:", out, rate=200, seconds=0.5, progress=False)
    drawn = plot_layout(out, tmp_path / "layout.png")
    assert "/board/Telemetry.current" in drawn and "/board/StatusMotion.depth" in drawn
    assert not [path for path in drawn if path.startswith("/truth/")]  # no truth recorded


def test_ctrl_c_ends_a_recording_cleanly_with_a_readable_file(tmp_path):
    """``kirispoon record`` until Ctrl-C: SIGINT once it reports progress; it exits 0, says
    it was interrupted, and the file reads back whole."""
    out = tmp_path / "run.mcap"
    proc = subprocess.Popen([sys.executable, "-m", "host_driver.cli", "record", "sim:",
                             "--out", str(out), "--rate", "200"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stderr.readline().startswith("record:")  # the first progress line
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=20)
    finally:
        proc.kill()
    assert proc.returncode == 0, err
    assert "(interrupted)" in err
    assert len(_read(out)["/board/Telemetry"]) > 0
