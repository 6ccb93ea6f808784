"""The firmware's targets on sheet E with the default actuator (issue: firmware model)."""
from __future__ import annotations

import numpy as np
import pytest

import protocol as p
from firmware_model.scene_runner import run_scene
from firmware_model.scenes import SCENES, Event, Scene

GRIP = p.params.lookup("grip_force").default
HARD_TENSION = p.params.lookup("tension_hard_limit").default
def test_step_depth_meets_settle_overshoot_and_steady_error(scene_results):
    """0 -> 8 mm inside the impact envelope (12-20 mm/s over the stroke): within 0.8 s."""
    m = scene_results["step-depth"].metrics
    assert m["settle_time_s"] <= 0.8
    assert m["overshoot_m"] <= 0.1e-3
    assert m["steady_error_m"] <= 20e-6


@pytest.mark.parametrize("food", ["grape", "cheese", "sausage"])
def test_grasp_detects_contact_and_bounds_the_squeeze(scene_results, food):
    m = scene_results[f"grasp-{food}"].metrics
    # (the envelope closes at 13-15 mm/s here: the pull-back past the contact threshold takes
    # 9-21 ms to build at that speed, and two ticks to confirm)
    assert m["contact_latency_s"] is not None and m["contact_latency_s"] <= 0.025
    assert 0.0 < m["squeeze_N"] <= 1.1 * GRIP


def test_every_food_is_contacted(scene_results):
    for food in ("grape", "cheese", "sausage", "almond"):
        m = scene_results[f"grasp-{food}"].metrics
        assert m["contact_latency_s"] is not None, food
        assert m["squeeze_N"] > 0, food


def test_link_loss_trips_the_watchdog_within_timeout_plus_one_cycle(scene_results):
    m = scene_results["link-loss"].metrics
    timeout = p.params.lookup("watchdog_timeout").default
    assert m["fault"] == "WATCHDOG"
    assert timeout < m["fault_latency_s"] <= timeout + 1e-3 + 1e-9


def test_watchdog_holds_shape_with_capped_tension(scene_results):
    tr = scene_results["link-loss"].trace.arrays()
    after = tr["t"] > 1.2
    assert np.all(tr["state"][after] == p.State.FAULT)
    assert np.all(tr["tension"][after] <= p.params.lookup("hold_tension_limit").default + 0.05)
    assert np.all(np.abs(np.diff(tr["dx"][after])) < 1e-5)  # still holding, not relaxing


@pytest.fixture(scope="module")
def fast_jam():
    """The jam scene with the impact envelope switched off (the opt-in fast path)."""
    return run_scene("jam", impact_envelope=0.0)


@pytest.mark.parametrize("name, fault", [
    ("string-break", "STRING_BREAK"),
    ("fast jam", "JAM"),
    ("encoder-loss", "ENCODER"),
])
def test_faults_latch_within_20_ms(scene_results, fast_jam, name, fault):
    res = fast_jam if name == "fast jam" else scene_results[name]
    assert res.metrics["fault"] == fault
    # (20 ticks, which the float difference of two times makes 0.020000000000000018)
    assert res.metrics["fault_latency_s"] <= 0.020 + 1e-9


def test_the_opt_in_fast_path_risks_what_spec_states(fast_jam):
    """Past the envelope a rigid jam takes the rotor's momentum: protocol/SPEC.md states
    15.4 N at the drive's pulling ceiling (0.095 m/s on sheet E)."""
    assert 14.0 <= fast_jam.metrics["peak_tension_N"] <= 17.0


def test_a_jam_inside_the_envelope_is_gripped_within_the_hard_limit(scene_results):
    res = scene_results["jam"]
    tr = res.trace.arrays()
    assert res.metrics["fault"] is None and tr["contact"][-1]
    assert res.metrics["peak_tension_N"] <= 1.05 * HARD_TENSION
    assert abs(tr["dx"][-1] - 4e-3) < 0.1e-3  # held against the jam


def test_the_jam_sweep_holds_the_hard_limit_everywhere_in_the_stroke(scene_results):
    m = scene_results["jam-sweep"].metrics
    assert len(m["jam_peaks_N"]) == 5 and m["fault"] is None
    assert max(m["jam_peaks_N"]) <= 1.05 * HARD_TENSION


@pytest.mark.parametrize("food", ["grape", "cheese", "sausage", "almond"])
def test_set_depth_onto_food_holds_the_limits(scene_results, food):
    """set_depth to close_depth at the default speed: the tension within the hard limit, the
    squeeze within 1.5 N; a close peaks within the grip force + 0.3 N."""
    m = scene_results[f"depth-into-{food}"].metrics
    assert m["peak_tension_N"] <= 1.05 * HARD_TENSION
    assert 0.0 < m["squeeze_N"] <= 1.5
    assert scene_results[f"grasp-{food}"].metrics["squeeze_N"] <= GRIP + 0.3


@pytest.mark.parametrize("name", ["string-break", "encoder-loss"])
def test_faults_make_the_motor_safe(scene_results, name):
    res = scene_results[name]
    tr = res.trace.arrays()
    t_fault = tr["t"][np.flatnonzero(tr["faults"])[0]]
    later = tr["t"] > t_fault + 0.05
    assert np.all(np.abs(tr["current"][later]) < 0.3)  # braking current has died away


def test_peak_tension_within_hard_limit(scene_results):
    for name, res in scene_results.items():
        assert res.metrics.get("peak_tension_N", 0) <= 1.05 * HARD_TENSION, name


def test_feedforward_cuts_closing_ramp_tracking_error_threefold():
    ramp = Scene("ramp", "closing ramp to 11 mm", 1.3, (Event(0.1, "depth", 11e-3),), ())
    rms = {}
    for ff in (True, False):
        res = run_scene(ramp, feedforward=ff, contact_threshold=2.0)
        tr = res.trace.arrays()
        moving = tr["t"] > 0.1
        rms[ff] = float(np.sqrt(np.mean((tr["dx"][moving] - tr["dx_ref"][moving]) ** 2)))
        # without the feedforward the PID overshoots and settles back: no fault for that
        # (the still-hold string-break check once read the settling rotor as a broken string)
        assert not any(tr["faults"]), (ff, res.event_times)
        assert tr["state"][-1] == int(p.State.HOLDING)
    assert rms[True] * 3 <= rms[False], rms


def test_same_scene_and_seed_are_bit_identical():
    a = run_scene("step-depth", seed=3).trace.arrays()
    b = run_scene("step-depth", seed=3).trace.arrays()
    for k in a:
        assert np.array_equal(a[k], b[k]), k


def test_scene_list_has_the_required_scenes():
    required = {"bench-pull", "step-depth", "open-close", "grasp-grape", "grasp-cheese",
                "grasp-sausage", "grasp-almond", "link-loss", "string-break", "jam",
                "encoder-loss", "boot-slack"}
    assert required <= set(SCENES)
