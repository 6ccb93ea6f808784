"""Targets at the edge of a grip: a move to about where a grip holds (a release just short of
it, a pull just into the food), and a close whose target is where the food begins. Each
ended in MoveTimeout: at the target the food still pushed, a position move saw an obstacle
and made a grip, and the grip, pulling for grip_force, passed the target and made a
position move, each tick in turn."""
from __future__ import annotations

import pytest

import host_driver as hd
from firmware_model.plant.food import FOODS
from hil_stubs.reports.truth_sequences import board_with_monitor, contact_depth

#: m of depth a grip met at its target may end short of it: it holds the tension it met
#: there, and the relax pays out until the tension is that (0.13 mm measured)
SHORT_OF_TARGET = 0.2e-3
#: m: targets about a grip's depth, shallower (a release) and deeper (into the food), in
#: steps from 5 um to 0.4 mm (issue 39's band)
AROUND = (-400e-6, -100e-6, -20e-6, -5e-6, 0.0, 5e-6, 20e-6, 100e-6, 400e-6)


def _check_holding(st: hd.Status, target: float) -> None:
    assert st.state is hd.State.HOLDING and st.faults == hd.Fault.NONE, st
    assert target - SHORT_OF_TARGET <= st.depth <= target + 20e-6, (st.depth, target)


def _move_about_a_grip(food: str, offset: float, fidelity: str) -> None:
    """A close on ``food``, then set_depth ``offset`` (m) past the grip's depth: it ends
    HOLDING at the target, or deeper into the food where the grip holds short of it, no
    nearer the food's edge than the grip was."""
    board, monitor = board_with_monitor(food=food, fidelity=fidelity)
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        grip = spoon.close(timeout=6.0).depth
        target = grip + offset
        st = spoon.set_depth(target, timeout=3.0)
        if offset <= 0.0 or not st.contact:
            _check_holding(st, target)
        else:  # (the food holds the grip short of a target inside it)
            assert st.state is hd.State.HOLDING and st.faults == hd.Fault.NONE, st
            assert grip - SHORT_OF_TARGET <= st.depth <= target + 20e-6, (st.depth, target)


@pytest.mark.parametrize("offset", AROUND)
@pytest.mark.parametrize("food", sorted(FOODS))
def test_a_target_about_a_grip_ends_holding(food, offset):
    _move_about_a_grip(food, offset, "reduced")


@pytest.mark.parametrize("past", [-20e-6, 0.0, 5e-6, 20e-6, 50e-6])
@pytest.mark.parametrize("food", sorted(FOODS))
def test_a_close_to_where_the_food_begins_ends_holding(food, past):
    board, monitor = board_with_monitor(food=food, fidelity="reduced")
    touch = contact_depth(board.simulator.plant.load.sheet, FOODS[food])
    assert touch is not None
    target = touch + past
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        spoon.set_param("close_depth", target)
        _check_holding(spoon.close(timeout=3.0), target)


@pytest.mark.parametrize("food, offset", [("cheese", 0.0), ("sausage", -20e-6),
                                          ("grape", -5e-6), ("almond", 100e-6)])
def test_the_edges_of_a_grip_end_holding_on_the_default_fidelity(food, offset):
    _move_about_a_grip(food, offset, "default")
