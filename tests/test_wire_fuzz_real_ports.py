"""Wire fuzz over the real ports of ``kirispoon sim``: the board never dies, never changes
state on an invalid frame, and answers correctly afterwards."""
from __future__ import annotations

from hil_stubs.reports.bench_reliability import slcan_fuzz, soak, wire_fuzz


def test_1e5_random_and_mutated_frames_over_a_pty():
    r = wire_fuzz(100_000)
    assert r["board_alive"] and r["state_unchanged"]
    assert r["tension_hard_limit_N"] == 5.0 and r["rx_errors"] > 90_000


def test_random_lines_and_frames_over_slcan():
    r = slcan_fuzz(100_000)
    assert r["board_alive"] and r["answers_after"] and r["tension_hard_limit_N"] == 5.0
    # a random frame that happens to be valid arms the watchdog, and the fuzzer then falls
    # silent: WATCHDOG is the documented answer; nothing else may latch
    assert r["faults_after"] in ("NONE", "WATCHDOG")


def test_soak_telemetry_and_commands_on_simulated_time():
    r = soak(20.0)
    assert r["telemetry_gaps"] == 0 and r["commands"] == 2000
    assert r["memory_growth_bytes"] < 2_000_000  # peak RSS after warm-up: bounded queues
    assert r["latency_board_s"]["max"] <= 0.002
