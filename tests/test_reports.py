"""``kirispoon report`` produces the documented JSON (quick runs)."""
from __future__ import annotations

import json
import subprocess
import sys

import pytest

from firmware_model.firmware.detector_registry import REGISTRY



def _report(which: str) -> dict:
    out = subprocess.run([sys.executable, "-m", "host_driver.cli", "report", which, "--quick",
                          "--json"], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


@pytest.mark.long
def test_speed_report_rows_and_headline():
    r = _report("speed")
    assert set(r["headline"]) == {"realtime_factor", "depth_error_m", "vs_solve_ivp",
                                  "reduced_order"}
    # the reduced order is a row, within its bounds of the reference, and faster
    (reduced,) = r["headline"]["reduced_order"]
    assert reduced["scene"] == "step-depth" and reduced["within_tolerance"]
    assert reduced["speed_vs_default"] > 0.0  # (how much faster is the benchmark's, not a test's)
    assert r["targets"]["reduced_speedup"] == 3.0
    assert r["targets"]["compiled_default_vs_pure_default"] == 3.0
    assert "realtime_factor" not in r["targets"]  # (the withdrawn 50x)
    # the compiled build beside the pure modules, the same runs bit for bit
    builds = r["builds"]
    assert builds["same_results"] and {row["build"] for row in builds["rows"]} == \
        ({"compiled", "pure"} if builds["compiled"] else {"pure"})
    # every fidelity's error is closed loop against the full-fidelity reference run: leaving
    # friction out costs something, and the default's own plant error rides beside it
    errs = {row["variant"]: row for row in r["rows"]
            if row["component"] == "simulation step-depth"}
    assert errs["no_friction"]["error"] > 10 * errs["default"]["error"] > 0.0
    assert 0.0 < errs["default"]["replay_depth_error_m"] <= 1e-6
    keys = {"component", "variant", "speed", "speed_unit", "error", "error_unit", "reference"}
    assert r["rows"] and all(keys <= set(row) for row in r["rows"])
    comps = {row["component"] for row in r["rows"]}
    assert {"sheet model", "simulation step-depth", "feedforward", "link codec",
            "link round trip"} <= comps
    ff = {row["variant"]: row["error"] for row in r["rows"] if row["component"] == "feedforward"}
    assert ff["on"] * 3 <= ff["off"]
    sim = {row["variant"]: row for row in r["rows"]
           if row["component"] == "simulation step-depth"}
    # the reference agrees with solve_ivp (Radau, rtol 1e-10) to well under a micrometre
    assert sim["reference vs Radau"]["pull_error_m"] < 1e-7
    # the per-part path is the fused cycle's trajectory, bit for bit (compared in the report)
    assert sim["per-part path"]["bit_identical"] is True
    # the default is within the tolerance the report flags against: 1 um of shaped depth
    assert 0.0 < r["headline"]["depth_error_m"] <= 1e-6
    assert r["headline"]["vs_solve_ivp"] > 1.0 and r["vs_solve_ivp_setting"]
    # a default outside 1 um / 1 mN is flagged, and only then
    assert bool(r["flags"]) == (not sim["default"]["within_tolerance"])
    assert r["sweep"]["same_results"] and r["sweep"]["workers"] >= 1
    sweep_rows = {row["variant"] for row in r["rows"] if row["component"] == "sweep"}
    assert "1 worker" in sweep_rows and len(sweep_rows) == len(r["sweep"]["runs_per_s"])
    # where a simulated ms goes: each timed part costs something, and the 10 kHz cycle alone
    # (no depth task, no link) is measured beside the whole scene's millisecond. Which of two
    # separate wall-clock timings is smaller is the benchmark's to print, not a test's to
    # assert: on a loaded machine (CI's pytest -n) the two runs see different loads.
    b = r["budget"]
    timed = [row for row in b["rows"] if not row["part"].startswith("10 kHz")]
    assert timed and all(row["us_per_ms"] > 0 for row in timed)
    assert b["ten_khz_alone_us_per_ms"] > 0 and b["us_per_ms"] > 0


@pytest.mark.long
def test_reliability_report_counts():
    r = _report("reliability")
    for fidelity in ("reduced", "default"):  # the quick form: 4 of each
        truth = r[f"truth_sequences_{fidelity}"]
        assert truth["clean"] and truth["sequences"] >= 4, truth
        assert truth["steps"] > truth["sequences"]
    lossy = r["lossy_link"]
    assert lossy["acked"] + lossy["timed_out"] == lossy["commands"]
    assert lossy["duplicate_executions"] == 0
    assert lossy["longest_call_s"] <= lossy["call_timeout_s"] + 0.05
    fuzz = r["wire_fuzz_pty"]
    assert fuzz["board_alive"] and fuzz["state_unchanged"] and fuzz["tension_hard_limit_N"] == 5.0
    per = r["persistence"]
    assert per["bootable_after_cut"] == per["cut_points"]
    assert r["wire_fuzz_slcan"]["board_alive"] and r["wire_fuzz_slcan"]["answers_after"]
    assert r["soak"]["telemetry_gaps"] == 0
    assert r["soak_pty"]["telemetry_gaps"] == 0 and r["soak_pty"]["latency_s"]["p99"] < 0.05
    can_ = r["lossy_can_link"]
    assert can_["duplicate_executions"] == 0 and can_["acked"] + can_["timed_out"] == 300
    matrix = r["move_matrix"]
    assert matrix["clean"] and matrix["moves"] == matrix["runs"] * 3 * 2  # (2 depths: 2 pairs)
    fed = r["feeding_sessions"]  # (the quick form: 2 sessions of 3 bites)
    assert fed["clean"] and fed["bites"] == 6 and fed["moves"] >= 3 * 6, fed
    margins = {row["detector"]: row for row in r["detector_margins"]}
    assert list(margins) == [spec.detector.value for spec in REGISTRY]
    for row in margins.values():  # every detector came short of its threshold, and found
        assert row["debounced"] <= row["peak"] < 1.0, row  # its fault
        assert row["margin"] == 1.0 - row["debounced"], row
        assert all(0.0 < s <= 0.1 for s in row["latency_s"].values()), row
    table = {row["case"]: row for row in r["bad_input"]}
    assert table["set_depth(nan)"]["error"] == "InvalidArgument"
    assert table["set_param(tension_hard_limit, 9 N)"]["error"] == "InvalidArgument"
    assert table["set_depth while faulted"]["error"].startswith("CommandRejected")
    assert table["status() after disconnect"]["error"] == "NotConnected"
    assert not any(row["changed"] for row in r["bad_input"])


def test_progress_writes_a_line_per_step_to_a_pipe_and_rewrites_one_on_a_terminal():
    import io

    from hil_stubs.progress import Progress

    class Terminal(io.StringIO):
        def isatty(self):
            return True

    for stream, in_place in ((io.StringIO(), False), (Terminal(), True)):
        with Progress("sweep", 3, stream=stream) as prog:
            for what in ("a", "b", "c"):
                prog.step(what)
        text = stream.getvalue()
        assert text.count("\n") == (1 if in_place else 4), text
        assert ("\r" in text) == in_place
        assert "sweep: 3/3 done" in text
