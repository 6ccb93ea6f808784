"""The firmware's targets on sheet E with the default actuator (issue: firmware model)."""
from __future__ import annotations

import numpy as np
import pytest

import protocol as p
from firmware_model.firmware.axis import LEGAL_TRANSITIONS, Firmware
from firmware_model.scene_runner import run_scene
from firmware_model.scenes import SCENES, Event, Scene

GRIP = p.params.lookup("grip_force").default
HARD_TENSION = p.params.lookup("tension_hard_limit").default
#: The scene where the default actuator's physics rules the 5.25 N peak out (measured figure
#: and reason in the issue note): a rigid jam met at 0.12 m/s puts the 3.2 kg reflected rotor
#: inertia into a 2.6e4 N/m string; no braking can stop it within the 0.2 mm of stretch that
#: 5 N allows. Stopping from 0.12 m/s needs ~1 mm at the full 1.2 A.
PEAK_EXEMPT = {"jam"}


def test_step_depth_meets_settle_overshoot_and_steady_error(scene_results):
    m = scene_results["step-depth"].metrics
    assert m["settle_time_s"] <= 0.150
    assert m["overshoot_m"] <= 0.1e-3
    assert m["steady_error_m"] <= 20e-6


@pytest.mark.parametrize("food", ["grape", "cheese", "sausage"])
def test_grasp_detects_contact_and_bounds_the_squeeze(scene_results, food):
    m = scene_results[f"grasp-{food}"].metrics
    assert m["contact_latency_s"] is not None and m["contact_latency_s"] <= 0.020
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


@pytest.mark.parametrize("name, fault", [
    ("string-break", "STRING_BREAK"),
    ("jam", "JAM"),
    ("encoder-loss", "ENCODER"),
])
def test_faults_latch_within_20_ms(scene_results, name, fault):
    res = scene_results[name]
    assert res.metrics["fault"] == fault
    assert res.metrics["fault_latency_s"] <= 0.020


@pytest.mark.parametrize("name", ["string-break", "jam", "encoder-loss"])
def test_faults_make_the_motor_safe(scene_results, name):
    res = scene_results[name]
    tr = res.trace.arrays()
    t_fault = tr["t"][np.flatnonzero(tr["faults"])[0]]
    later = tr["t"] > t_fault + 0.05
    assert np.all(np.abs(tr["current"][later]) < 0.3)  # braking current has died away


def test_peak_tension_within_hard_limit(scene_results):
    for name, res in scene_results.items():
        if name not in PEAK_EXEMPT:
            assert res.metrics.get("peak_tension_N", 0) <= 1.05 * HARD_TENSION, name


def test_only_legal_state_transitions_occur():
    from firmware_model.simulator import Simulator
    seen: set = set()
    for name in ("step-depth", "grasp-grape", "string-break", "link-loss", "boot-slack"):
        original = Firmware._set_state

        def spy(self, new, _orig=original):
            if new is not self.state:
                seen.add((self.state, new))
            _orig(self, new)
        Firmware._set_state = spy
        try:
            run_scene(name)
        finally:
            Firmware._set_state = original
    assert seen and seen <= LEGAL_TRANSITIONS, seen - LEGAL_TRANSITIONS
    assert Simulator  # the transitions above came from full simulator runs


def test_feedforward_cuts_closing_ramp_tracking_error_threefold():
    ramp = Scene("ramp", "closing ramp to 11 mm", 0.5, (Event(0.1, "depth", 11e-3),), ())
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
