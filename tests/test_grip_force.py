"""grip_force over its whole range: the true squeeze once settled, and what status says of it.

A settled grip held the impact's squeeze (0.5-0.6 N, kept by the gear's static friction)
whatever grip_force asked below it, and status reported the setting. The grip now pays the
excess out after it settles (:mod:`firmware_model.firmware.grip`).
"""
from __future__ import annotations

import pytest

import host_driver as hd
from firmware_model.plant.food import FOODS
from hil_stubs.reports.truth_sequences import board_with_monitor
from protocol import params as regmap

#: N: the true squeeze against grip_force once settled (issue 39's bound)
HONOURED = 0.15
#: N: status's grip_force against the true squeeze
REPORTED = 0.1
GRIPS = (regmap.BY_NAME["grip_force"].minimum, 0.1, 0.3, 0.6, 1.0,
         regmap.BY_NAME["grip_force"].maximum)


def _settled_grip(food: str, grip: float, fidelity: str):
    board, monitor = board_with_monitor(food=food, fidelity=fidelity)
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        spoon.set_param("grip_force", grip)
        spoon.close(timeout=6.0)
        spoon.link.step(0.5)
        return spoon.status(), board.simulator.plant.state.squeeze


@pytest.mark.parametrize("grip", GRIPS)
@pytest.mark.parametrize("food", sorted(FOODS))
def test_the_settled_squeeze_is_the_grip_force_or_the_tension_limit_is_named(food, grip):
    st, squeeze = _settled_grip(food, grip, "reduced")
    assert st.state is hd.State.HOLDING and st.faults == hd.Fault.NONE, st
    if st.active_limit is hd.ActiveLimit.TENSION:  # the factory 4 N holds it short
        assert squeeze < grip + HONOURED
    else:
        assert st.active_limit is hd.ActiveLimit.GRIP, st
        assert abs(squeeze - grip) <= HONOURED, (squeeze, grip)
    assert abs(st.grip_force - squeeze) <= REPORTED, (st.grip_force, squeeze)


@pytest.mark.parametrize("food, grip", [("grape", 0.0), ("almond", 0.3), ("cheese", 3.0)])
def test_the_grip_force_is_honoured_on_the_default_fidelity_too(food, grip):
    st, squeeze = _settled_grip(food, grip, "default")
    assert abs(st.grip_force - squeeze) <= REPORTED, (st.grip_force, squeeze)
    if st.active_limit is hd.ActiveLimit.GRIP:
        assert abs(squeeze - grip) <= HONOURED, (squeeze, grip)
    else:
        assert st.active_limit is hd.ActiveLimit.TENSION and squeeze < grip
