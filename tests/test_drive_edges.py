"""Moves at the edges of what the drive and the detectors can follow, held to the plant: an
open at the register map's top speed, a stop opening out of a grip, a pull retargeted at the
drive's own speed, and an opted-out impact on a jam."""
from __future__ import annotations

import contextlib

import pytest

import host_driver as hd
from firmware_model.firmware import motion
from firmware_model.sheet.kirigami import SHEETS
from firmware_model.sim.truth import (BELIEF_AT_REST, BELIEF_MOVING, HARD_TENSION,
                                      belief_moving, pull_belief_error)
from hil_stubs.reports.move_matrix import TOP_SPEED
from hil_stubs.reports.truth_sequences import assert_holding_at, board_with_monitor
from protocol.enums import ActiveLimit, Fault, State, StatusFlag

FIDELITIES = ("reduced", "default")


@pytest.mark.parametrize("fidelity", FIDELITIES)
@pytest.mark.parametrize("name", sorted(SHEETS))
def test_an_open_at_the_top_speed_follows_the_drive(name, fidelity):
    """``set_depth(0, speed=TOP_SPEED)`` from the depth limit ends HOLDING at 0, true, with
    no fault: the plan pays out no faster than the drive follows
    (:func:`.motion.drive_speed`, 117 mm/s at 6 V), where at 0.188 m/s the bridge saturated,
    the current lagged and sheet B latched STRING_BREAK with its string whole."""
    board, monitor = board_with_monitor(fidelity=fidelity, sheet=name)
    fw = board.simulator.firmware
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        spoon.set_depth(spoon.depth_limit, timeout=6.0)
        top = motion.drive_speed(fw, pulling=False)
        assert 0.05 < top < TOP_SPEED
        spoon.set_depth(0.0, speed=TOP_SPEED, wait=False)
        fastest = 0.0
        while fw.state is State.MOVING:
            spoon.link.step(0.001)
            fastest = max(fastest, -fw.depth_loop.trajectory.v)
        assert fastest <= top * 1.001, (fastest, top)
        assert_holding_at(spoon, board, 0.0)
    assert monitor.ticks > 0


@pytest.mark.parametrize("fidelity", FIDELITIES)
@pytest.mark.parametrize("food", ["grape", "sausage"])
def test_a_stop_opening_out_of_a_grip_holds_by_position(food, fidelity):
    """On sheet C (the softest), a pull to the depth limit grips the food; an open at
    15 mm/s stopped 0.3 mm off the food holds by position: no contact, no fault, the plant
    free of the food. The released sheet runs the rotor past the plan, and the PID's braking
    read 0.8 N of tension the model did not explain: the stop gripped nothing and latched
    JAM braking the rotor. (0.3 mm off by the plant's pull, not by a time: the open waits
    for the gripping rotor's counts to be still, and how long depends on when it is sent.)"""
    board, monitor = board_with_monitor(fidelity=fidelity, sheet="C", food=food)
    plant = board.simulator.plant
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        spoon.set_depth(spoon.depth_limit, speed=15e-3, timeout=10.0)
        assert plant.state.squeeze > 0.0  # (gripped: the food is in the spoon)
        gripped_at = plant.state.dx
        spoon.set_depth(0.0, speed=15e-3, wait=False)
        assert spoon.link.wait(lambda: plant.state.dx < gripped_at - 0.3e-3, 0.2)
        assert plant.state.squeeze == 0.0
        spoon.stop()
        spoon.link.step(0.3)
        st = spoon.status()
        assert st.state is State.HOLDING and st.faults == Fault.NONE, st
        assert not st.contact and plant.state.squeeze == 0.0, st
    assert monitor.ticks > 0


@pytest.mark.parametrize("fidelity", FIDELITIES)
@pytest.mark.parametrize("gap", [0.0215, 0.0315, 0.0415])
def test_a_pull_overtaken_at_the_drive_speed_declares_no_contact(gap, fidelity):
    """On sheet A with the envelope opted out, a pull at 0.13 m/s (the drive's 90 mm/s)
    overtaken ``gap`` s later (half a tick off the depth task's, as a host's frame lands) by
    a shallower target runs to it with no contact: contact's thresholds hold for a mean
    over its whole window, where a two-tick mean right after the retarget read one tick's
    ripple as 0.41 N of pull-back (every half-millisecond gap from 21.5 to 44.5 ms but 2)."""
    board, monitor = board_with_monitor(fidelity=fidelity, sheet="A")
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        spoon.set_param("speed_limit", 0.1325)
        spoon.set_param("impact_envelope", 0)
        spoon.set_depth(0.81 * spoon.depth_limit, wait=False)
        spoon.link.step(gap)
        spoon.set_depth(0.71 * spoon.depth_limit, wait=False)
        spoon.link.step(1.0)
        assert_holding_at(spoon, board, 0.71 * spoon.depth_limit)
    assert monitor.ticks > 0


def test_an_opted_out_impact_on_a_jam_latches_jam_and_is_said():
    """With ``impact_envelope`` 0 a pull at the drive's speed into a rigid jam passes the
    hard limit (the opt-out); the board latches JAM with its cause, the monitor says the
    peak, and the belief while the impact lasts is held to the stretch at the tension the
    string carried (:func:`.truth.belief_moving`), not at the hard limit's."""
    board, monitor = board_with_monitor(fidelity="reduced", sheet="A")
    plant, fw = board.simulator.plant, board.simulator.firmware
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        plant.load.jam_at = 0.6 * fw.reach_limit
        spoon.set_param("impact_envelope", 0)
        spoon.set_depth(spoon.depth_limit, wait=False)
        spoon.link.step(1.0)
        st = spoon.status()
        assert st.state is State.FAULT and st.faults == Fault.JAM, st
    assert monitor.opted_out_peak > 1.05 * HARD_TENSION
    assert belief_moving(monitor.opted_out_peak) > BELIEF_MOVING
    assert belief_moving(HARD_TENSION) == BELIEF_MOVING


@contextlib.contextmanager
def _pull_under_way(fidelity: str, sheet: str, fraction: float):
    """A board of ``sheet`` under the truth monitor, 0.3 s into a pull at the default speed
    to ``fraction`` of its depth limit: ``(spoon, board, monitor, target)``."""
    board, monitor = board_with_monitor(fidelity=fidelity, sheet=sheet)
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        target = fraction * spoon.depth_limit
        spoon.set_depth(target, wait=False)
        spoon.link.step(0.3)
        yield spoon, board, monitor, target


@pytest.mark.parametrize("fidelity", FIDELITIES)
def test_an_acceleration_limit_lowered_mid_move_applies_from_the_next_move(fidelity):
    """``accel_limit`` written to its minimum (0.001 m/s^2) while a pull runs: the move in
    progress keeps the deceleration it was planned with and ends HOLDING at its target,
    inside the hard limit; the next move plans at the written limit. Applied at once, the
    pull at 14 mm/s needed 98 mm to brake and ran past its target into the sheet's stiff
    end, 5.4 N past the hard limit (sheet D, truth sequences seed 6021)."""
    with _pull_under_way(fidelity, "D", 0.6) as (spoon, board, monitor, target):
        fw = board.simulator.firmware
        assert fw.state is State.MOVING and fw.depth_loop.trajectory.v > 5e-3
        least = spoon.describe_param("accel_limit").minimum
        spoon.set_param("accel_limit", least)
        spoon.link.step(2.0)
        assert_holding_at(spoon, board, target)
        spoon.set_depth(0.5 * spoon.depth_limit, wait=False)
        spoon.link.step(0.01)
        assert fw.depth_loop.trajectory.a_max == pytest.approx(least)
    assert monitor.peak_tension <= 1.05 * HARD_TENSION


@pytest.mark.parametrize("fidelity", FIDELITIES)
def test_a_current_limit_lowered_mid_move_holds_the_move_named_until_raised(fidelity):
    """``current_limit`` written to 0 A while a pull to 90 % of the depth limit runs: the
    move stays MOVING with CURRENT named as what holds it (what :class:`MoveTimeout`
    reports), true to the plant, the sheet's own force paying the rotor out where friction
    lets it; written back to 1 A, the same move ends HOLDING at its target (sheet A, whose
    force at that pull is the largest of the paper's sheets)."""
    with _pull_under_way(fidelity, "A", 0.9) as (spoon, board, _, target):
        fw = board.simulator.firmware
        spoon.set_param("current_limit", 0.0)
        spoon.link.step(2.0)
        held = spoon.status()
        assert held.state is State.MOVING and held.active_limit is ActiveLimit.CURRENT
        assert held.depth < 0.5 * target and fw.current_loop.limit == 0.0
        # (what it reports, the plant's own: the sheet paid the rotor out)
        assert board.simulator.plant.state.dx < fw.sheet.dx_for_depth(0.5 * target)
        spoon.set_param("current_limit", 1.0)
        spoon.link.step(3.0)
        assert_holding_at(spoon, board, target)


@pytest.mark.parametrize("fidelity", FIDELITIES)
def test_a_rotor_the_current_limit_let_fall_behind_rejoins_inside_the_envelope(fidelity):
    """Sheet D held at its depth limit, then a slow open (0.1 mm/s): ``current_limit``
    written 0 A lets the sheet pay the rotor out to the rest stop while the plan stays near
    the limit. Raised to 0.25 A, the loop drove the rotor back up 13.5 mm at whatever speed
    the current gave, 17.7 mm/s into the sheet's stiff end, where the impact envelope is
    6.7 mm/s: 6.4 N, past the hard limit (truth sequences seed 7076). The rotor now rejoins
    its plan no faster than the envelope at its own pull allows."""
    board, monitor = board_with_monitor(fidelity=fidelity, sheet="D")
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        spoon.set_depth(spoon.depth_limit)
        spoon.set_depth(0.0, speed=1e-4, wait=False)
        spoon.set_param("current_limit", 0.0)
        spoon.link.step(0.3)
        assert board.simulator.plant.state.dx < 1e-3  # (paid out to the rest stop)
        spoon.set_param("current_limit", 0.25)
        spoon.link.step(1.5)
        assert spoon.status().state is State.MOVING
    assert 3.0 < monitor.peak_tension <= HARD_TENSION, monitor.peak_tension


@pytest.mark.parametrize("fidelity", FIDELITIES)
def test_a_stop_while_the_rotor_catches_up_its_plan_is_no_contact(fidelity):
    """A pull with no feedforward, soft loops (the current loop at its least gain) and the
    current limit at 0.3 A, on sheet A: the rotor lags its plan and then catches up, and the
    estimate, less only the plan's acceleration, reads the catching up as tension the sheet
    model does not explain (1.0 N on a free sheet at 0.2 N). A stop then holds by position
    where it is, no contact: a turning rotor is judged pressed by the momentum observer,
    which counts the rotor's own acceleration (truth sequences seed 6040)."""
    board, _ = board_with_monitor(fidelity=fidelity, sheet="A")
    fw = board.simulator.firmware
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        for name, value in (("feedforward", 0), ("current_limit", 0.3), ("depth_kp", 728),
                            ("depth_kd", 5), ("current_ki", 13333.3),
                            ("current_kp", spoon.describe_param("current_kp").minimum)):
            spoon.set_param(name, value)
        spoon.set_depth(0.666 * spoon.depth_limit, wait=False)
        spoon.link.step(0.043)
        assert fw.state is State.MOVING and motion.unexplained_tension(fw), \
            (fw.tension_est, fw.model_tension)
        spoon.stop()
        spoon.link.step(0.5)
        st = spoon.status()
        assert st.state is State.HOLDING and not st.flags & StatusFlag.CONTACT, st
        assert abs(pull_belief_error(board.simulator)) <= BELIEF_AT_REST


@pytest.mark.parametrize("fidelity", FIDELITIES)
@pytest.mark.parametrize("name", sorted(SHEETS))
def test_a_free_pull_at_a_count_a_cycle_is_no_contact(name, fidelity):
    """Pulls with the impact envelope opted out at speeds whose count rate beats with the
    PWM rate below 700 Hz (one count a cycle is 65.45 mm/s): the counts' quantization,
    sampled at 10 kHz, beats slowly and the PLL passes it as motion, up to 0.45 N of
    pull-back over the contact window where outside the band it stays under 0.07 N. Each
    ends HOLDING at the depth limit with no contact (a sausage on sheet C was gripped 13 mm
    before the sheet reached it: truth sequences seed 6180)."""
    for speed in (62e-3, 64.75e-3, 65.45e-3, 65.7e-3):
        board, _ = board_with_monitor(fidelity=fidelity, sheet=name)
        fw = board.simulator.firmware
        with hd.connect("sim:", board=board) as spoon:
            spoon.wait_ready()
            spoon.set_param("impact_envelope", 0)
            spoon.set_depth(spoon.depth_limit, speed=speed, timeout=3.0)
            assert not fw.contact, speed
            assert_holding_at(spoon, board, spoon.depth_limit)


@pytest.mark.parametrize("fidelity", FIDELITIES)
def test_a_pull_at_a_count_a_cycle_still_grips_food(fidelity):
    """The band's higher contact level still finds food: an opted-out pull at 65.45 mm/s
    onto a grape grips it."""
    board, _ = board_with_monitor(fidelity=fidelity, food="grape")
    fw = board.simulator.firmware
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        spoon.set_param("impact_envelope", 0)
        st = spoon.set_depth(spoon.depth_limit, speed=65.45e-3, timeout=3.0)
        assert fw.contact and st.flags & StatusFlag.CONTACT, st


@pytest.mark.parametrize("fidelity", FIDELITIES)
def test_a_stop_of_a_plan_a_0_a_current_limit_holds_still_is_no_contact(fidelity):
    """``current_limit`` 0 A in a hold on sheet A: the sheet pays the rotor out, and a move
    then plans away from a rotor that cannot follow. The estimate, which takes the plan's
    friction and acceleration, reads 1.6 N on a rotor at rest with the sheet free; a stop
    then holds by position, no contact: at rest, what tells an obstacle is the drive's own
    pull past the model and the friction (truth sequences seed 6040, drawn again)."""
    board, _ = board_with_monitor(fidelity=fidelity, sheet="A")
    fw = board.simulator.firmware
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        spoon.set_depth(0.5 * spoon.depth_limit)
        spoon.set_param("current_limit", 0.0)
        spoon.link.step(0.5)
        spoon.set_depth(0.0, wait=False)
        spoon.link.step(0.04)
        assert fw.state is State.MOVING and abs(fw.encoder.pulley_speed) < 1e-3
        assert motion.unexplained_tension(fw), (fw.tension_est, fw.model_tension)
        spoon.stop()
        spoon.link.step(0.5)
        st = spoon.status()
        assert st.state is State.HOLDING and not st.flags & StatusFlag.CONTACT, st
        assert abs(pull_belief_error(board.simulator)) <= BELIEF_AT_REST
