"""Homes from a sheet left pulled in or coasting open, and a PID-only open, against the
plant's truth.

The release's slack test and the obstacle test at rest (``docs/DECISIONS.md``) are read off
the tension estimate, which subtracts only the plan's acceleration. Each case here is one
where the rotor's own acceleration was in the estimate; the board's belief and reports are
compared with the plant's state.
"""
from __future__ import annotations

import pytest

import host_driver as hd
from firmware_model.firmware.config import BoardConfig
from firmware_model.firmware.detectors import DetectorConfig
from firmware_model.firmware.modes import Mode
from firmware_model.sim.truth import BELIEF_AT_REST
from hil_stubs.reports.home_survey import home_error, survey, table
from hil_stubs.reports.truth_sequences import board_with_monitor


def _held_true(spoon: hd.KiriSpoon, board) -> None:
    """HOLDING, and the belief and the reported depth are the plant's pull and depth."""
    st = spoon.status()
    fw, plant = board.simulator.firmware, board.simulator.plant
    assert st.state is hd.State.HOLDING and st.faults == hd.Fault.NONE, st
    assert abs(fw.dx_meas - plant.state.dx) <= BELIEF_AT_REST, (fw.dx_meas, plant.state.dx)
    assert abs(st.depth - plant.load.sheet.depth(plant.state.dx)) <= 2 * BELIEF_AT_REST


@pytest.mark.parametrize("fidelity", ["reduced", "default"])
@pytest.mark.parametrize("sheet", list("ABCDE"))
def test_a_home_after_a_move_cut_short_is_true(sheet, fidelity):
    """A move cut short 55 ms in (the sheet pulled in and still moving), then home(): the
    release must not read the rotor catching up its pay-out as a slack string."""
    board, _ = board_with_monitor(fidelity=fidelity, sheet=sheet)
    with hd.connect("sim:", board=board, reply_timeout=0.05) as spoon:
        spoon.wait_ready()
        with pytest.raises(hd.MoveTimeout):
            spoon.set_depth(0.7 * spoon.depth_limit, timeout=0.055)
        spoon.link.step(0.1)
        spoon.stop()
        spoon.disable()
        spoon.home(timeout=6.0)
        spoon.set_depth(2e-3, timeout=3.0)
        spoon.link.step(0.3)
        _held_true(spoon, board)


def _home_share() -> float:
    """m of the belief's budget at rest a home may take: the rest is a press a position hold
    does not feel, up to the obstacle band (the friction and ``break_hold_margin`` above the
    model), stretching the string by as much past the model's stretch."""
    board, detectors = BoardConfig(), DetectorConfig()
    band = board.friction_force + detectors.break_hold_margin
    return BELIEF_AT_REST - band / board.string_stiffness


@pytest.mark.parametrize("fidelity", ["reduced", "default"])
@pytest.mark.parametrize("sheet", list("ABCDE"))
def test_a_boot_on_a_sheet_coasting_open_homes_within_its_share(sheet, fidelity):
    """A reboot 150 ms into a deep move: the sheet springs open against the gear,
    back-driving the rotor, while the board boots and homes. The home's reel-in then starts
    on a rotor still settling onto its speed, whose acceleration the slack baseline's zero
    must take out, and the soft sheets turn a zero's error into the most home."""
    assert abs(home_error(sheet, fidelity, "coast 150", monitor=True)) <= _home_share()


def test_a_pid_only_open_on_sheet_b_grips_nothing():
    """Feedforward off, the envelope opted out: the PID alone opens sheet B to 17.5 mm,
    overshoots and is run back; at rest it holds by position, with nothing in the spoon."""
    board, _ = board_with_monitor(fidelity="default", sheet="B")
    with hd.connect("sim:", board=board, reply_timeout=0.05) as spoon:
        spoon.wait_ready()
        for name, value in (("open_depth", 17.5e-3), ("impact_envelope", 0.0),
                            ("feedforward", 0.0)):
            spoon.set_param(name, value)
        spoon.open(timeout=3.0)
        spoon.link.step(0.3)
        plant = board.simulator.plant
        assert plant.state.squeeze == 0.0 and board.simulator.firmware.mode is Mode.POSITION
        _held_true(spoon, board)


def test_the_home_survey_tabulates_what_it_measured():
    errors = survey(("C",), ("reduced",), ("boot", "hold 2"), jobs=1, progress=False)
    assert set(errors) == {("C", "reduced", "boot"), ("C", "reduced", "hold 2")}
    text = table(errors)
    row = next(line for line in text.splitlines() if line.startswith("| C | reduced |"))
    assert row == "| C | reduced | " + " | ".join(
        f"{errors[('C', 'reduced', k)] * 1e6:+.1f}" for k in ("boot", "hold 2")) + " |"
    assert f"over {len(errors)} homes" in text
