"""Reliability: a lossy link, the API as a state machine, bad API input."""
from __future__ import annotations

import math

import pytest
from hypothesis import settings, strategies as st
from hypothesis.stateful import RuleBasedStateMachine, initialize, invariant, rule

import host_driver as hd
from benchmarks.bench_reliability import lossy_can_link, lossy_link
from firmware_model.embedded import open_board
from firmware_model.firmware.axis import LEGAL_TRANSITIONS


def test_lossy_link_every_command_once_or_an_error():
    """1 % byte corruption, 1 % frame loss, 0.5 % duplication, both ways, 2000 commands here
    (10 000 in ``kirispoon report reliability``)."""
    r = lossy_link(2000, seed=7)
    # walked in order: an acked command ran exactly once, a failed one at most once, and
    # nothing ran that the host did not send
    assert r["exactly_once"]
    counts = r["faults_injected"]["to_board"]
    assert counts["corrupted"] > 100 and counts["dropped"] > 10 and counts["duplicated"] > 5
    assert r["timed_out"] < 20


class SpoonMachine(RuleBasedStateMachine):
    """Random API calls, link faults, plant faults and power cycles against the model."""

    @initialize()
    def start(self):
        self.board = open_board(food="grape")
        self.spoon = hd.connect("sim:", board=self.board)
        self.spoon.wait_ready()
        self.seen = []
        original = self.board.simulator.firmware._set_state.__func__
        fw_cls = type(self.board.simulator.firmware)
        seen = self.seen

        def spy(fw, new, _orig=original):
            if new is not fw.state:
                seen.append((fw.state, new))
            _orig(fw, new)
        fw_cls._set_state = spy
        self._restore = (fw_cls, original)

    def teardown(self):
        fw_cls, original = self._restore
        fw_cls._set_state = original
        self.spoon.disconnect()

    def _call(self, fn, *args):
        try:
            fn(*args)
        except hd.KiriSpoonError as exc:
            assert type(exc).__name__ and str(exc)

    @rule(depth=st.one_of(st.floats(-0.01, 0.02), st.just(math.nan)))
    def set_depth(self, depth):
        self._call(lambda d: self.spoon.set_depth(d, timeout=1.0), depth)

    @rule()
    def open_close(self):
        self._call(lambda: self.spoon.open(timeout=1.0))
        self._call(lambda: self.spoon.close(timeout=1.5))

    @rule(cmd=st.sampled_from(["stop", "disable", "clear_faults", "home", "status"]))
    def simple(self, cmd):
        self._call(lambda: getattr(self.spoon, cmd)() if cmd != "home"
                   else self.spoon.home(timeout=3.0))

    @rule(name=st.sampled_from(["grip_force", "tension_limit", "tension_hard_limit",
                                "current_limit", "close_depth"]), value=st.floats(-10, 10))
    def set_param(self, name, value):
        self._call(self.spoon.set_param, name, value)

    @rule(fault=st.sampled_from(["string_break", "encoder_lost", "power_cycle", "silence"]))
    def plant_fault(self, fault):
        sim = self.board.simulator
        if fault == "string_break":
            sim.plant.string.broken = True
        elif fault == "encoder_lost":
            sim.plant.encoder.lost = True
        elif fault == "power_cycle":
            sim.power_off()
            sim.run_for(0.05)
            sim.plant.string.broken = False
            sim.plant.encoder.lost = False
            sim.power_on()
        else:
            sim.run_for(0.8)  # the host falls silent: watchdog

    @invariant()
    def within_limits(self):
        sim = self.board.simulator
        assert sim.plant.state.tension <= 5.25 or sim.plant.food is not None
        assert sim.plant.state.current <= 1.8 + 1e-6
        assert set(self.seen) <= LEGAL_TRANSITIONS, set(self.seen) - LEGAL_TRANSITIONS


TestSpoonMachine = SpoonMachine.TestCase
TestSpoonMachine.settings = settings(max_examples=6, stateful_step_count=10, deadline=None)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, -1e-3, 1.0, "x", None, [1]])
def test_bad_api_input_is_named_and_changes_nothing(bad):
    with hd.connect("sim:") as spoon:
        spoon.wait_ready()
        before = spoon.status()
        for call in (spoon.set_depth, spoon.set_displacement):
            with pytest.raises(hd.InvalidArgument):
                call(bad)
        with pytest.raises(hd.InvalidArgument):
            spoon.set_param("grip_force", bad if bad != 1.0 else 99.0)
        after = spoon.status()
        assert after.state is before.state and after.target_depth == before.target_depth
        assert abs(after.dx - before.dx) < 1e-6  # nothing moved (sub-um creep aside)


def test_lossy_can_link_every_command_once_or_an_error():
    """The same faults (plus reordering) on CAN frames, over the in-process virtual bus."""
    r = lossy_can_link(300, seed=1)
    assert r["exactly_once"]
    assert r["faults_injected"]["to_board"]["corrupted"] > 0
