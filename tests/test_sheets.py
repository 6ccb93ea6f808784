"""Every paper sheet on a board flashed for it, and a board told another sheet's registers."""
from __future__ import annotations

import dataclasses

import pytest

import host_driver as hd
from firmware_model.plant.food import FOODS
from firmware_model.sheet.kirigami import SHEETS
from firmware_model.sim.truth import BELIEF_AT_REST, home_travel_ratio, pull_belief_error
from hil_stubs.reports.truth_sequences import assert_holding_at, board_with_monitor
from protocol.enums import Fault, State

FIDELITIES = ("reduced", "default")


@pytest.mark.parametrize("fidelity", FIDELITIES)
@pytest.mark.parametrize("name", sorted(SHEETS))
def test_each_sheet_homes_true_and_moves_over_its_whole_depth_limit(name, fidelity):
    """Boot homing within 50 um of the true pull (7.6-25.7 um measured), then every ordered
    pair of the depths 0, half and all of ``depth_limit`` ends HOLDING and true, under the
    truth monitor."""
    board, monitor = board_with_monitor(fidelity=fidelity, sheet=name)
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        assert spoon.info.sheet == name
        assert abs(pull_belief_error(board.simulator)) < BELIEF_AT_REST
        deepest = spoon.depth_limit
        depths = (0.0, 0.5 * deepest, deepest)
        for start in depths:
            for end in depths:
                if start != end:
                    spoon.set_depth(start, timeout=6.0)
                    spoon.set_depth(end, timeout=6.0)
                    assert_holding_at(spoon, board, end)
    assert monitor.ticks > 0


#: fractions of a sheet's depth limit a home starts from, held there (0.31 of C's limit is
#: where the release ends soonest on its soft force curve, with 0.65 mm of pull left)
REHOME_FROM = (0.1, 0.31, 0.55, 0.8, 1.0)


@pytest.mark.parametrize("name, fidelity", [(name, "reduced") for name in sorted(SHEETS)]
                         + [("C", "default")])  # (the softest sheet on both fidelities)
def test_each_sheet_rehomes_true_from_a_hold_at_any_depth(name, fidelity):
    """``home()`` from a hold anywhere over the sheet's depth limit finds the home within
    50 um of the true pull, under the truth monitor: the release pays out the registers'
    sheet's whole stroke before it may call a jam, and the slackening leaves the reel-in's
    baseline slack on the softest sheet (C), where a fixed pay-out did not."""
    board, monitor = board_with_monitor(fidelity=fidelity, sheet=name)
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        for fraction in REHOME_FROM:
            spoon.set_depth(fraction * spoon.depth_limit, timeout=6.0)
            st = spoon.home(timeout=6.0)
            assert st is not None and st.state is State.READY and st.faults == Fault.NONE, st
            assert abs(pull_belief_error(board.simulator)) < BELIEF_AT_REST, fraction
            # what it reports, against the plant: the pull, and the sheet flat at the home
            plant = board.simulator.plant
            assert abs(spoon.status().dx - plant.state.dx) < BELIEF_AT_REST, fraction
            assert plant.state.dx < BELIEF_AT_REST and plant.state.tension < 0.1, fraction
    assert monitor.ticks > 0


@pytest.mark.parametrize("fidelity", FIDELITIES)
@pytest.mark.parametrize("name", sorted(SHEETS))
def test_each_sheet_closes_on_a_grape_and_releases_it(name, fidelity):
    """A close as deep as the sheet goes grips the grape where it fits (C, D and E: the
    47 mm sheets A and B, under the factory 4 N, close no narrower than 36.5 and 20.4 mm,
    and hold it loose), and an open lets it go, true throughout."""
    board, monitor = board_with_monitor(food="grape", fidelity=fidelity, sheet=name)
    sim = board.simulator
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        narrowest = sim.plant.load.sheet.load_terms(sim.firmware.reach_limit)[2]
        spoon.set_param("close_depth", spoon.depth_limit)
        st = spoon.close(timeout=6.0)
        assert st.state is State.HOLDING and st.faults == Fault.NONE, st
        assert (sim.plant.state.squeeze > 0.0) == (FOODS["grape"].width > narrowest)
        st = spoon.open(timeout=6.0)
        assert st.state is State.HOLDING and sim.plant.state.squeeze == 0.0


def _registers_of(spoon: hd.KiriSpoon, sheet) -> None:
    for field in ("lx0", "ly0", "kx", "ky"):
        spoon.set_param(f"sheet_{field}", getattr(sheet, field))


@pytest.mark.parametrize("told", ["A", "B", "C", "kx 1000", "ly0 5 mm"])
def test_homing_on_registers_that_name_another_sheet_ends_in_a_named_fault(told):
    """Sheet E's plant homed on sheet A's, B's or C's registers, or on a stiffness no sheet
    has, was 0.5-1.3 mm off and every move after it untrue; the reel-in's travel over the
    taut tensions tells: SHEET_MISMATCH (JAM where the registers' sheet is so much softer
    that the real one reads as rigid), unhomed, with its cause in the plant (the monitor)."""
    E = SHEETS["E"]
    sheet = SHEETS.get(told) or dataclasses.replace(E, **(
        {"kx": 1000.0} if told == "kx 1000" else {"ly0": 5e-3}))
    board, monitor = board_with_monitor(fidelity="reduced")
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        _registers_of(spoon, sheet)
        with pytest.raises(hd.DeviceFault) as err:
            spoon.home(timeout=6.0)
        ratio = home_travel_ratio(E, sheet)
        assert err.value.names == (["JAM"] if ratio < 0.5 else ["SHEET_MISMATCH"]), ratio
        assert not board.simulator.firmware.homed
        _registers_of(spoon, E)  # told the truth, it homes true again
        spoon.clear_faults()
        spoon.home(timeout=6.0)
        assert abs(pull_belief_error(board.simulator)) < BELIEF_AT_REST
