"""Every writable register at the ends of its range, end to end, under the truth monitor.

Each value is written on a fresh board, which then homes and runs an ordinary routine on a
study food (:mod:`hil_stubs.reports.register_sweep`). The food and the fidelity rotate over
the values, so the set covers each food and both fidelities; ``kirispoon``'s register sweep
report runs the whole product (every value on every food and fidelity).
"""
from __future__ import annotations

import pytest
from hypothesis import given, settings, strategies as st, target

import host_driver as hd
from firmware_model.plant.food import FOODS
from firmware_model.serve.embedded_board import open_board
from firmware_model.sheet.kirigami import SHEETS
from firmware_model.sim.truth import BELIEF_AT_REST, pull_belief_error
from hil_stubs.reports.truth_sequences import board_with_monitor
from hil_stubs.reports.register_sweep import run_one, run_writes, swept_registers
from protocol import params as regmap


def _ends() -> list[tuple[str, float, str, str]]:
    foods, fidelities = sorted(FOODS), ("reduced", "default")
    cases = [(par.name, float(v)) for par in swept_registers()
             for v in sorted({par.minimum, par.maximum})]
    return [(name, v, foods[i % len(foods)], fidelities[(i // len(foods)) % 2])
            for i, (name, v) in enumerate(cases)]


@pytest.mark.parametrize("name, value, food, fidelity", _ends(),
                         ids=lambda x: f"{x:g}" if isinstance(x, float) else str(x))
def test_a_register_at_an_end_of_its_range_is_honoured_or_refused_by_name(
        name, value, food, fidelity):
    outcome = run_one(name, value, food, fidelity)
    assert outcome.clean, outcome


def _value_of(par: regmap.Param) -> st.SearchStrategy[float]:
    """Any value of the register's range (both of a bool's)."""
    if par.kind is regmap.Kind.BOOL:
        return st.sampled_from([0.0, 1.0])
    return st.floats(float(par.minimum), float(par.maximum), allow_nan=False)


@settings(max_examples=10, deadline=None, derandomize=True)
@given(data=st.data())
def test_any_value_of_any_register_is_honoured_or_refused_by_name(data):
    """Drawn anywhere in a register's range, not only at its ends, on any study food; the
    search leans toward the values that bring the belief at rest nearest its 50 um."""
    par = data.draw(st.sampled_from(swept_registers()), label="register")
    value = data.draw(_value_of(par), label=par.name)
    food = data.draw(st.sampled_from(sorted(FOODS)), label="food")
    outcome = run_one(par.name, value, food, "reduced")
    target(outcome.belief / BELIEF_AT_REST, label="belief at rest, of its bound")
    assert outcome.clean, outcome


@pytest.mark.parametrize("preset", ["open_depth", "close_depth"])
def test_a_preset_depth_at_the_depth_limit_is_honoured(preset):
    """The bound that depends on the sheet and the tension limit: a preset at exactly the
    board's depth_limit (under a lowered tension limit, where the reach sets it) runs; just
    past it is refused at write time (the other tests of the host API)."""

    board = open_board(fidelity="reduced")
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        spoon.set_param("tension_limit", 2.0)
        limit = spoon.depth_limit
    outcome = run_writes({"tension_limit": 2.0, preset: limit}, "grape", "reduced")
    assert outcome.kind == "ok", outcome


def test_the_sweep_covers_every_writable_register_but_the_links_own():
    swept = {p.name for p in swept_registers()}
    writable = {p.name for p in regmap.PARAMS if p.access is regmap.Access.RW}
    assert writable - swept == {"node_id", "telemetry_rate", "status_rate"}


def test_a_move_the_acceleration_limit_holds_times_out_naming_it():
    """accel_limit at its floor (1 mm/s^2): a 6 mm move takes 4.9 s; the driver's 3 s wait
    ends in a MoveTimeout naming ACCEL, where it named no limit."""
    with hd.connect("sim:") as spoon:
        spoon.wait_ready()
        spoon.set_param("accel_limit", regmap.BY_NAME["accel_limit"].minimum)
        with pytest.raises(hd.MoveTimeout) as exc:
            spoon.set_depth(6e-3, timeout=1.0)
        assert exc.value.status.active_limit is hd.ActiveLimit.ACCEL, exc.value.status
        assert "ACCEL" in str(exc.value)


@pytest.mark.parametrize("fidelity", ["reduced", "default"])
def test_a_home_without_the_feedforward_is_true(fidelity):
    """feedforward 0 homed 44 um off (55-63 um at rest in the routine, past the 50 um): the
    reel-in ran on the integrator alone. Homing keeps the drive's own friction and inertia
    terms, whatever the register; the move after it runs without them."""
    board, monitor = board_with_monitor(fidelity=fidelity)
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        spoon.set_param("feedforward", 0)
        spoon.home(timeout=6.0)
        assert abs(pull_belief_error(board.simulator)) < 20e-6
        st = spoon.set_depth(6e-3, timeout=6.0)
        assert st.state is hd.State.HOLDING
        assert board.simulator.firmware.feedforward.current(1e-3, 0.01, 0.0) == 0.0


@pytest.mark.parametrize("fidelity", ["reduced", "default"])
def test_the_feedforward_toggled_in_a_capped_hold_steps_no_current(fidelity):
    """``feedforward`` written 0, then 1, in the watchdog's capped hold on sheet A at 6.6 mm
    of pull (2.7 N): the command moves less than 5 mA on either write (what the feedforward
    gave moves into the integrator and back), and the hold stays a WATCHDOG fault alone,
    true. Dropped at once, the hold's 0.12 A left the command in one tick: the sheet
    back-drove the rotor while the estimate fell, and the break test latched ENCODER with
    the encoder whole (truth sequences seed 6085)."""
    board, _ = board_with_monitor(fidelity=fidelity, sheet="A")
    fw = board.simulator.firmware
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        spoon.set_displacement(6.56e-3)
        board.step(1.45)  # (beside the link: no heartbeat goes out)
        assert spoon.status().faults == hd.Fault.WATCHDOG
        for enabled in (0, 1):
            before = fw.i_ref
            spoon.set_param("feedforward", enabled)
            spoon.link.step(0.002)
            assert abs(fw.i_ref - before) < 5e-3, (enabled, before, fw.i_ref)
            spoon.link.step(1.0)
            st = spoon.status()
            assert st.state is hd.State.FAULT and st.faults == hd.Fault.WATCHDOG, st


@pytest.mark.parametrize("name", ["sheet_kx", "sheet_ky", "sheet_lx0", "sheet_ly0"])
def test_a_sheet_register_waits_for_the_drive_off_and_then_unhomes(name):
    """A sheet register written while the drive holds the sheet is refused BUSY, nothing
    changed (taken, a hold at 10 mm on sheet E believed its pull 0.05-1.6 mm off, or
    latched STROKE_LIMIT on a geometry it had never homed on); so is load_defaults once the
    sheet registers differ from the factory's. With the drive off a write is taken, and the
    home, found on the old model, is void: moves are refused NOT_HOMED until a home on the
    registers now in force."""
    board, _ = board_with_monitor(fidelity="reduced")
    fw = board.simulator.firmware
    par = regmap.BY_NAME[name]
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        spoon.set_depth(0.8 * spoon.depth_limit)
        factory = spoon.get_param(name)
        with pytest.raises(hd.CommandRejected) as exc:
            spoon.set_param(name, par.maximum)
        assert exc.value.reason is hd.NackReason.BUSY
        assert spoon.get_param(name) == factory and fw.homed
        spoon.disable()
        spoon.set_param(name, 1.001 * factory)  # (another sheet, by a hair)
        assert not fw.homed
        with pytest.raises(hd.CommandRejected) as exc:
            spoon.set_depth(2e-3)
        assert exc.value.reason is hd.NackReason.NOT_HOMED
        spoon.home(timeout=6.0)
        spoon.set_depth(2e-3)
        with pytest.raises(hd.CommandRejected) as exc:
            spoon.load_defaults()
        assert exc.value.reason is hd.NackReason.BUSY
        spoon.disable()
        spoon.load_defaults()
        assert spoon.get_param(name) == factory and not fw.homed
        spoon.home(timeout=6.0)
        spoon.set_depth(6e-3)
        assert abs(pull_belief_error(board.simulator)) <= BELIEF_AT_REST


@pytest.mark.parametrize("sheet", sorted(SHEETS))
def test_a_sheet_written_back_as_it_is_stays_the_same_sheet(sheet):
    """A sheet's own registers written back arrive as their float32 (0.047 m as
    0.04699999839): the same sheet, so the home stands, and load_defaults with the drive
    holding is no change of sheet (it was refused BUSY, as if the registers named another)."""
    board, monitor = board_with_monitor(fidelity="reduced", sheet=sheet)
    fw = board.simulator.firmware
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        spoon.disable()
        for name in ("sheet_lx0", "sheet_ly0", "sheet_kx", "sheet_ky"):
            spoon.set_param(name, spoon.get_param(name))
        assert fw.homed
        spoon.set_depth(0.5 * spoon.depth_limit)
        spoon.load_defaults()
        assert fw.homed and spoon.status().state is hd.State.HOLDING
        assert abs(pull_belief_error(board.simulator)) <= BELIEF_AT_REST
    assert not monitor.misdescribed
