"""The board's belief held to the plant's truth: named sequences, and random ones.

Every sequence here runs the host driver over ``sim:`` with :class:`TruthMonitor` checking
the plant at every 1 ms tick (belief within 50 um at rest, faults only with their cause,
tension within the hard limit). The sequences of issue #14 each end HOLDING at the asked depth
with the belief within 50 um and no fault.
"""
from __future__ import annotations

import math

import pytest
from hypothesis import HealthCheck, settings, strategies as st
from hypothesis.stateful import RuleBasedStateMachine, initialize, invariant, precondition, rule

import host_driver as hd
from firmware_model.embedded import open_board
from firmware_model.plant import FOODS
from firmware_model.truth import pull_belief_error, true_pull
from protocol.enums import Fault, State

from truth_monitor import BELIEF_AT_REST, TruthMonitor

SAFE_SPEED = 0.015  #: m/s: approach speed whose impact stays inside the hard limit


def _board(food: str | None = None):
    board = open_board(food=food)
    return board, TruthMonitor(board)


def _assert_holding_at(spoon: hd.KiriSpoon, board, depth: float) -> None:
    """HOLDING at ``depth`` (m) by the board's arrival rule, and truly there."""
    sim = board.simulator
    fw = sim.firmware
    st_ = spoon.status()
    assert st_.state is State.HOLDING and st_.faults == Fault.NONE, st_
    target, count = fw.sheet.dx_for_depth(depth), fw.config.counts_to_pulley
    window = max(fw.detectors.config.arrival_depth,  # or one count of pull either side
                 fw.depth_at(target + count) - fw.depth_at(target),
                 fw.depth_at(target) - fw.depth_at(target - count))
    assert abs(st_.depth - depth) <= window + 1e-9, (st_.depth, depth)
    assert abs(pull_belief_error(sim)) <= BELIEF_AT_REST, pull_belief_error(sim)


def _hold_then(action):
    def sequence(spoon, board):
        spoon.set_depth(8e-3, speed=SAFE_SPEED)
        action(spoon, board)
    return sequence


def _power_cycle(spoon, board):
    sim = board.simulator
    sim.power_off()
    board.step(0.3)
    sim.power_on()


def _watchdog_in_homing(spoon, board):
    board.simulator.firmware.start_homing()  # (as a Home command does)
    board.step(0.2)
    board.step(0.7)  # the host falls silent: no heartbeat reaches the board
    assert Fault.WATCHDOG in spoon.status().faults
    spoon.clear_faults()


SEQUENCES = {
    "set_depth then home": _hold_then(lambda s, b: s.home()),
    "reboot during a hold": _hold_then(lambda s, b: s.reboot()),
    "power cycle during a hold": _hold_then(_power_cycle),
    "coast then home": _hold_then(lambda s, b: (s.disable(), b.step(0.3), s.home())),
    "open then home": lambda s, b: (s.open(), s.home()),
    "home from MOVING": lambda s, b: (s.set_depth(10e-3, wait=False, speed=SAFE_SPEED),
                                      b.step(0.1), s.home()),
    "home with food in the spoon": lambda s, b: (s.close(), s.home()),
    "silent host during boot homing": _watchdog_in_homing,
}


@pytest.mark.parametrize("name", sorted(SEQUENCES))
def test_named_sequences_end_holding_with_the_belief_true(name):
    board, monitor = _board(food="grape" if "food" in name else None)
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        SEQUENCES[name](spoon, board)
        spoon.home()  # wherever the sequence left it (a reboot homes by itself)
        spoon.set_depth(6e-3, speed=SAFE_SPEED)
        _assert_holding_at(spoon, board, 6e-3)
    assert monitor.ticks > 1000 and monitor.worst_rest_error <= BELIEF_AT_REST


def test_homing_from_a_slack_string_finds_the_sheet():
    board, monitor = _board()
    sim = board.simulator
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        spoon.set_depth(4e-3)
        sim.plant.string_offset -= 5e-3  # the pulley has paid out 5 mm past the sheet
        monitor.home_void = True
        spoon.home()
        assert abs(pull_belief_error(sim)) <= BELIEF_AT_REST
        spoon.set_depth(6e-3, speed=SAFE_SPEED)
        _assert_holding_at(spoon, board, 6e-3)


@pytest.mark.parametrize("jam_at", [0.5e-3, 1.0e-3])
def test_homing_into_a_jam_ends_in_jam_never_ready(jam_at):
    board, monitor = _board()
    sim = board.simulator
    sim.plant.load.jam_at = jam_at
    with hd.connect("sim:", board=board) as spoon:
        with pytest.raises(hd.DeviceFault) as err:
            spoon.wait_ready()
        assert err.value.names == ["JAM"]
        assert not sim.firmware.homed


def test_homing_with_a_broken_string_ends_in_string_slack():
    board, monitor = _board()
    board.simulator.plant.string.broken = True
    with hd.connect("sim:", board=board) as spoon:
        with pytest.raises(hd.DeviceFault) as err:
            spoon.wait_ready(timeout=15.0)
        assert err.value.names == ["STRING_SLACK"]


@pytest.mark.parametrize("name", ["string_break", "encoder", "undervoltage"])
def test_recovery_after_a_fault_reaches_the_asked_depth(name):
    """A fault whose cause is then removed: clear, home, move, and it is there."""
    cause, remove = {
        "string_break": (lambda p: setattr(p.string, "broken", True),
                         lambda p: setattr(p.string, "broken", False)),
        "encoder": (lambda p: setattr(p.encoder, "lost", True),
                    lambda p: setattr(p.encoder, "lost", False)),
        "undervoltage": (lambda p: setattr(p.hbridge, "sag", 2.0),
                         lambda p: setattr(p.hbridge, "sag", 0.0)),
    }[name]
    board, monitor = _board()
    plant = board.simulator.plant
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        spoon.set_depth(5e-3, speed=SAFE_SPEED)
        cause(plant)
        with pytest.raises(hd.DeviceFault) as err:
            spoon.set_depth(10e-3, speed=SAFE_SPEED)
            spoon.link.step(0.5)
            spoon.set_depth(3e-3, speed=SAFE_SPEED)
        assert err.value.names == [{"string_break": "STRING_BREAK", "encoder": "ENCODER",
                                    "undervoltage": "UNDERVOLTAGE"}[name]]
        remove(plant)
        spoon.link.step(0.05)  # (the board reads its sensors again)
        spoon.clear_faults()
        spoon.home()
        spoon.set_depth(7e-3, speed=SAFE_SPEED)
        _assert_holding_at(spoon, board, 7e-3)


def test_a_jam_is_gripped_and_the_next_move_is_true_once_it_is_gone():
    board, monitor = _board()
    plant = board.simulator.plant
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        spoon.set_depth(5e-3, speed=SAFE_SPEED)
        plant.load.jam_at = plant.state.dx + 0.5e-3
        st_ = spoon.set_depth(10e-3, speed=SAFE_SPEED)
        assert st_.contact and st_.state is State.HOLDING
        assert abs(plant.state.dx - plant.load.jam_at) < 0.1e-3  # held against it
        plant.load.jam_at = None
        spoon.set_depth(7e-3, speed=SAFE_SPEED)
        _assert_holding_at(spoon, board, 7e-3)


class TruthMachine(RuleBasedStateMachine):
    """Random host commands and plant events; :class:`TruthMonitor` checks every tick."""

    @initialize(food=st.sampled_from([None, *sorted(FOODS)]))
    def start(self, food):
        self.board, self.monitor = _board(food=food)
        self.sim = self.board.simulator
        self.spoon = hd.connect("sim:", board=self.board, reply_timeout=0.05)
        self.spoon.wait_ready()

    def teardown(self):
        self.spoon.disconnect()

    def _call(self, fn, *args):
        """A command returns, or raises a named driver error: anything else fails."""
        try:
            return fn(*args)
        except hd.KiriSpoonError as exc:
            assert type(exc).__name__ and str(exc)
            return None

    # --- host commands ------------------------------------------------------------------
    @rule(depth=st.floats(0.0, 11.5e-3), speed=st.floats(1e-3, SAFE_SPEED))
    def set_depth(self, depth, speed):
        self._call(lambda: self.spoon.set_depth(depth, speed=speed, timeout=1.5))

    @rule(dx=st.floats(0.0, 13e-3), speed=st.floats(1e-3, SAFE_SPEED))
    def set_displacement(self, dx, speed):
        self._call(lambda: self.spoon.set_displacement(dx, speed=speed, timeout=1.5))

    @rule(cmd=st.sampled_from(["open", "close", "stop", "disable", "clear_faults", "status"]))
    def command(self, cmd):
        self._call(getattr(self.spoon, cmd))

    @rule()
    def home(self):
        self._call(lambda: self.spoon.home(timeout=6.0))

    @rule()
    def reboot(self):
        self._call(self.spoon.reboot)

    @rule(name=st.sampled_from(["grip_force", "tension_limit", "hold_tension_limit",
                                "current_limit", "accel_limit", "watchdog_timeout"]),
          fraction=st.floats(0.0, 1.0))
    def write_limit(self, name, fraction):
        from protocol import params as regmap
        par = regmap.lookup(name)
        self._call(self.spoon.set_param, name,
                   par.minimum + fraction * (par.maximum - par.minimum))

    # --- plant and link events ----------------------------------------------------------
    @rule(off=st.floats(0.001, 1.0))
    def power_cycle(self, off):
        self.sim.power_off()
        self.board.step(off)
        self.sim.power_on()

    @rule(silence=st.floats(0.6, 1.5))
    def host_silent(self, silence):
        self.board.step(silence)  # stepped beside the link: no heartbeat goes out

    @rule()
    def string_break(self):
        self.sim.plant.string.broken = True

    @rule()
    def encoder_lost(self):
        self.sim.plant.encoder.lost = True

    @rule(beyond=st.floats(0.2e-3, 8e-3))
    def jam(self, beyond):
        plant = self.sim.plant
        plant.load.jam_at = min(true_pull(plant), plant.state.dx) + beyond

    @rule(food=st.sampled_from([None, *sorted(FOODS)]))
    def food(self, food):
        plant = self.sim.plant
        item = FOODS[food] if food else None
        if item is None or plant.load.sheet.width(max(plant.state.dx, 0.0)) > item.width:
            plant.food = item  # (nothing is pushed into a spoon already closed on it)

    @rule(sag=st.floats(0.0, 2.5))
    def supply_sag(self, sag):
        self.sim.plant.hbridge.sag = sag

    @rule(depth=st.floats(0.5e-3, 10e-3))
    def recover(self, depth):
        """Take every cause away; then clear, home and a move reach the asked depth."""
        plant = self.sim.plant
        if plant.string.broken:  # a new string, fitted 1 mm slack where the pulley is now
            plant.string_offset = -plant.pulley_position - 1e-3
            self.monitor.home_void = True
        plant.string.broken = plant.encoder.lost = False
        plant.load.jam_at = None
        plant.hbridge.sag = 0.0
        plant.food = None
        self.spoon.link.step(0.05)  # (the board reads its sensors again)
        self.spoon.clear_faults()
        self._call(self.spoon.stop)  # (a slow move may still run; not homed: refused)
        self.spoon.load_defaults()  # (a written limit may make any move slow)
        self.spoon.home(timeout=6.0)
        self.spoon.set_depth(depth, speed=SAFE_SPEED, timeout=2.0)
        _assert_holding_at(self.spoon, self.board, depth)

    @invariant()
    def link_alive(self):
        assert not self.spoon.link.closed


TestTruthMachine = TruthMachine.TestCase
TestTruthMachine.settings = settings(max_examples=200, stateful_step_count=30, deadline=None,
                                     suppress_health_check=[HealthCheck.too_slow])
