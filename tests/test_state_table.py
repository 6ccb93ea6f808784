"""The one state table (:mod:`firmware_model.firmware.state_table`): every row driven on a
simulated board by what takes it in use, nothing changing the state or the mode outside it,
and SPEC's table and diagram generated from it."""
from __future__ import annotations

import ast
import pathlib

import pytest

import host_driver as hd
from firmware_model.errors import IllegalTransition
from firmware_model.firmware import fault_actions, grip, state_table
from firmware_model.firmware.axis import Firmware
from firmware_model.firmware.modes import Mode
from firmware_model.firmware.state_table import PAIRS, RESET, ROWS, TABLE, Event
from firmware_model.plant import FOODS
from firmware_source import FIRMWARE, assignment_targets
from hil_stubs.reports.truth_sequences import board_with_monitor
from protocol.enums import Fault, State

SPEC = pathlib.Path(__file__).parents[1] / "protocol" / "SPEC.md"


class Rows:
    """The rows a board's firmware takes, read off its bounded record after each step."""

    def __init__(self, board) -> None:
        self.fw = board.simulator.firmware
        self.taken: set[Event] = set()
        self.pairs: set[tuple[State, Mode]] = {(self.fw.state, self.fw.mode)}

    def read(self) -> None:
        for event, before, after in self.fw.transitions:
            assert ROWS[event].allows(*before) and ROWS[event].after(*before) == after
            self.taken.add(event)
            self.pairs |= {before, after}
        self.fw.transitions.clear()


def _run(spoon, rows: Rows, *steps) -> None:
    for step in steps:
        step()
        rows.read()


def test_every_row_is_driven_and_every_pair_is_reached():
    """A board driven through what a user and the plant do (moves, a close and a grip on
    a grape, stops, a disable, a jam, the link lost mid-move and at rest, clears) takes
    every row of the table, each from a (state, mode) it lists, and is found in every pair
    the table reaches, under the truth monitor (but where a fault is raised as its sensor
    does: said at the step)."""
    board, monitor = board_with_monitor(fidelity="reduced", food=None)
    sim = board.simulator
    plant = sim.plant
    rows = Rows(board)
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        rows.read()
        limit = spoon.depth_limit

        def moved_and_stopped():
            spoon.set_depth(0.6 * limit, wait=False)
            spoon.link.step(0.05)
            spoon.stop()
            spoon.link.step(0.3)

        def close_on_a_grape():
            spoon.set_depth(0.0)
            plant.food = FOODS["grape"]
            spoon.close()

        def deeper_into_the_grip_then_stop():
            spoon.set_depth(min(limit, spoon.status().depth + 0.5e-3), wait=False)
            spoon.link.step(0.05)
            spoon.stop()
            spoon.link.step(0.3)

        def food_out_a_close_on_nothing_and_home():
            spoon.open()
            plant.food = None
            spoon.close()  # (nothing met: it arrives at close_depth)
            spoon.home()

        def watchdog_in_a_hold_then_a_grip_in_it():
            spoon.set_depth(0.6 * limit, wait=False)
            spoon.link.step(0.05)
            spoon.status()
            board.step(0.6)  # (the host silent: WATCHDOG, a capped hold mid-move)
            assert (sim.firmware.state, sim.firmware.mode) == (State.FAULT, Mode.POSITION)
            rows.read()
            # A capped hold pressed by what the sheet model does not know grips it (the
            # obstacle test's own call); at the factory registers no study food presses a
            # hold under the hold cap past the test's margin (0.5 N of the 0.8 N needed, a
            # grape met 30 ms into the hold), so the grip is entered as that test does,
            # the monitor detached (it would say, rightly, that nothing is at the sheet).
            # Nothing holds it short: it is at its target, and holds by position again.
            board.on_tick = None
            grip.start_grip(sim.firmware, sim.firmware.dx_meas)
            rows.read()
            board.step(0.01)
            rows.read()
            assert (sim.firmware.state, sim.firmware.mode) == (State.FAULT, Mode.POSITION)
            spoon.clear_faults()
            spoon.home()  # (a home forgets the contact the monitor did not see)
            board.on_tick = monitor

        def watchdog_at_rest():
            spoon.set_depth(0.3 * limit)
            spoon.disable()
            board.step(0.5)
            spoon.clear_faults()

        def a_jam():
            spoon.set_depth(0.0)
            plant.load.jam_at = plant.state.dx + 2e-3
            spoon.set_param("impact_envelope", 0)  # (met slower, a jam is a grip's contact)
            spoon.set_depth(limit, wait=False)
            spoon.link.step(1.0)
            assert spoon.status().faults & Fault.JAM
            plant.load.jam_at = None
            spoon.clear_faults()  # (READY, and still braked till the next command)
            spoon.set_param("impact_envelope", 1)
            spoon.home()

        def a_string_break_then_disable():
            spoon.set_depth(0.5 * limit)
            plant.string.broken = True
            spoon.set_depth(0.8 * limit, wait=False)  # (pulling on nothing)
            spoon.link.step(0.5)
            assert spoon.status().faults & Fault.STRING_BREAK
            spoon.disable()  # (braked: it coasts)
            plant.string.broken = False  # a new string, fitted 1 mm slack
            plant.string_offset = -plant.pulley_position - 1e-3
            monitor.home_void = True
            spoon.clear_faults()
            spoon.home()

        def a_calibration_and_a_home():
            spoon.set_depth(0.4 * limit)
            assert spoon.calibrate().samples > 0  # (from a hold: MOVING, then READY)
            spoon.home()

        def an_overcurrent():
            # (the bridge's comparator raises it, past 1.8 A, which no move reaches: the
            # fault is raised as the comparator does, its action the row under test, the
            # monitor detached as it would rightly see no cause)
            board.on_tick = None
            fault_actions.raise_fault(sim.firmware, Fault.OVERCURRENT)
            rows.read()
            spoon.link.step(0.05)
            spoon.clear_faults()
            board.on_tick = monitor
            spoon.home()

        _run(spoon, rows, lambda: spoon.set_depth(0.5 * limit), moved_and_stopped,
             close_on_a_grape, deeper_into_the_grip_then_stop,
             food_out_a_close_on_nothing_and_home,
             watchdog_in_a_hold_then_a_grip_in_it, watchdog_at_rest, a_jam,
             a_string_break_then_disable, a_calibration_and_a_home, an_overcurrent)
    assert rows.taken == set(Event), sorted(e.name for e in set(Event) - rows.taken)
    assert rows.pairs == PAIRS, (rows.pairs ^ PAIRS)
    assert monitor.ticks > 0


def test_a_row_taken_from_a_pair_it_does_not_list_changes_nothing():
    """A grip with the motor off, or a close while homing, is a firmware defect: it raises
    and the board stays as it was."""
    fw = Firmware()
    assert (fw.state, fw.mode) == RESET
    with pytest.raises(IllegalTransition, match="contact from \\(BOOT, OFF\\)"):
        fw.enter(Event.CONTACT)
    assert (fw.state, fw.mode) == RESET
    fw.enter(Event.HOME)
    with pytest.raises(IllegalTransition, match="close from \\(HOMING, HOMING\\)"):
        fw.enter(Event.CLOSE)
    assert (fw.state, fw.mode) == (State.HOMING, Mode.HOMING)


#: every reachable (state, mode) pair, homed and not (BOOT never has a home)
_PAIRS_HOMED = [(pair, homed) for pair in sorted(PAIRS, key=lambda p: (p[0].name, p[1].name))
                for homed in (False, True) if not (homed and pair[0] is State.BOOT)]


@pytest.mark.parametrize("pair, homed", _PAIRS_HOMED,
                         ids=[f"{p[0].name}-{p[1].name}-{h}" for p, h in _PAIRS_HOMED])
def test_every_fault_takes_a_row_from_every_pair_the_table_reaches(pair, homed):
    """Whatever the board is doing, a fault its sensors raise takes a row: a watchdog
    after a cleared undervoltage (READY, the motor braking) raised IllegalTransition
    (truth sequence seed 8144). Each fault on a fresh board put in ``pair``, homed or
    not."""
    for fault in Fault:
        if fault is Fault.NONE:
            continue
        fw = Firmware()
        fw.state, fw.mode = pair  # (as the rows would have left it)
        fw.homed = homed
        fault_actions.raise_fault(fw, fault)
        if fw.faults.blocking:
            assert fw.state is State.FAULT, (fault, fw.state)
            assert (fw.mode is Mode.POSITION) == (
                homed and fw.faults.action.name == "HOLD_CAPPED" and
                pair[1] not in (Mode.OFF, Mode.BRAKE)), (fault, fw.mode)


def _assignments_to(attr: str, root: pathlib.Path = FIRMWARE) -> list[tuple[str, str, int]]:
    """Every ``<x>.<attr> = ...`` in the firmware's modules: (module, function, line)."""
    return [(module, func, line) for module, func, line, target in assignment_targets(root)
            if isinstance(target, ast.Attribute) and target.attr == attr]


@pytest.mark.parametrize("attr", ["state", "mode"])
def test_nothing_changes_the_state_or_the_mode_outside_the_table(attr):
    """The state and the mode are assigned in two places only: a reset, which builds the
    firmware in (BOOT, OFF), and :meth:`Firmware.enter`, which takes a row."""
    places = {(module, func) for module, func, _ in _assignments_to(attr)}
    assert places == {("axis", "power_up"), ("axis", "enter")}, places


def test_the_search_finds_an_assignment_outside_the_table(tmp_path):
    """The walk above finds a stray write, a tuple target included."""
    (tmp_path / "stray.py").write_text("def f(fw):\n    fw.x, fw.state = 1, 2\n")
    assert _assignments_to("state", tmp_path) == [("stray", "f", 2)]


def test_every_event_has_one_row_and_every_pair_is_named():
    assert [row.event for row in TABLE] == list(Event)
    assert RESET in PAIRS
    assert all(any(row.allows(*pair) for row in TABLE) for pair in PAIRS)


def test_spec_carries_the_table_as_generated():
    """SPEC's *State table* section is ``python -m firmware_model.firmware.state_table``'s
    output, so the diagram cannot drift from what the firmware enforces."""
    assert state_table.markdown() in SPEC.read_text()
