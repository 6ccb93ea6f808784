"""The moves a user makes at the defaults, held to the plant: the trajectory's end, releases
out of a hold, a stop on held food, and every detector still finding its real fault.

Found with the driver's defaults (issue #28): ``set_depth(11e-3)`` then ``set_depth(6.7e-3)``
latched STRING_BREAK with the string intact. The trajectory arrived with up to 24 mm/s of
speed left at 0.12 m/s and snapped to rest (a 24 m/s^2 step against its 4 m/s^2 limit); the
rotor overshot the release's target by 0.1 mm, and braking back through 2 mm/s its 5 ms
tension estimate read 0.18 N against the true 1.0 N, which the hold's break test took for a
broken string.
"""
from __future__ import annotations

import pytest
from hypothesis import given, settings, strategies as st

import host_driver as hd
from firmware_model.firmware.detector_registry import Detector
from hil_stubs.reports.detector_latency import string_break
from hil_stubs.reports.truth_sequences import TruthMachine, assert_holding_at, board_with_monitor
from firmware_model.firmware import grip
from firmware_model.firmware.modes import MODE
from firmware_model.firmware.trajectory import Trajectory
from firmware_model.sim.truth import BELIEF_MOVING, true_pull
from protocol.enums import Fault, State

DT = 1e-3  #: s, the depth tick the trajectory steps at


def _run(x0: float, target: float, v_max: float, a_max: float, v0: float = 0.0):
    tr = Trajectory(x=x0, v=v0, target=target, v_max=v_max, a_max=a_max)
    steps, passed = [], 0.0
    while not tr.done:
        v = tr.v
        tr.step(DT)
        steps.append((tr.v - v) / DT)
        if (tr.x - target) * (x0 - target) < 0.0:
            passed = max(passed, abs(tr.x - target))
        assert len(steps) < 200_000
    return steps, passed


@settings(max_examples=300, deadline=None)
@given(x0=st.floats(0.0, 13.6e-3), target=st.floats(0.0, 13.6e-3),
       v_max=st.floats(1e-4, 0.25), a_max=st.floats(0.2, 50.0))
def test_a_move_from_rest_ends_at_its_target_within_its_acceleration_limit(x0, target, v_max,
                                                                          a_max):
    """Every move the register map allows, from rest: never past the target, and no step
    changes the speed by more than ``a_max dt`` (the last one included)."""
    steps, passed = _run(x0, target, v_max, a_max)
    assert passed == 0.0
    assert max((abs(a) for a in steps), default=0.0) <= a_max * (1.0 + 1e-9)


def test_a_target_moved_inside_the_braking_distance_is_passed_and_returned_to():
    """A new target closer than the plan can stop: it runs on at the limit and comes back,
    never snapping (the old rule stopped a 0.12 m/s plan in one tick)."""
    tr = Trajectory(v_max=0.12, a_max=4.0, target=10e-3)
    for _ in range(40):
        tr.step(DT)
    tr.target = tr.x + 0.5e-3  # (its braking distance is 1.8 mm)
    accelerations = []
    while not tr.done:
        v = tr.v
        tr.step(DT)
        accelerations.append(abs(tr.v - v) / DT)
    assert max(accelerations) <= 4.0 * (1.0 + 1e-9)


def test_brake_stops_where_full_deceleration_ends():
    tr = Trajectory(v_max=0.12, a_max=4.0, target=10e-3)
    for _ in range(40):
        tr.step(DT)
    x, v = tr.x, tr.v
    tr.brake()
    assert tr.target == pytest.approx(x + v * v / 8.0)
    steps, _ = _run(tr.x, tr.target, tr.v_max, tr.a_max, v0=tr.v)
    assert max(abs(a) for a in steps) <= 4.0 * (1.0 + 1e-9)


@pytest.mark.parametrize("fidelity", ["reduced", "default"])
@pytest.mark.parametrize("first, then", [(11e-3, 6.7e-3), (11e-3, 8e-3), (8e-3, 6.7e-3)])
def test_a_release_at_the_default_speed_holds_true(fidelity, first, then):
    """The issue's moves, at the default speed (no speed passed), under the truth monitor."""
    board, monitor = board_with_monitor(fidelity=fidelity)
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        spoon.set_depth(first)
        spoon.set_depth(then)
        assert_holding_at(spoon, board, then)


@pytest.mark.parametrize("food, then", [(None, 10e-3), ("grape", 6.7e-3), ("cheese", 8e-3),
                                        ("sausage", 6.7e-3), ("almond", 8e-3)])
def test_close_then_set_depth_at_the_defaults_holds_true(food, then):
    board, monitor = board_with_monitor(food=food, fidelity="reduced")
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        spoon.close()
        st_ = spoon.set_depth(then)
        assert st_.state is State.HOLDING and not st_.faults, st_
    assert monitor.worst_rest_error <= 50e-6


def test_a_stop_pulling_in_on_food_the_grip_held_grips_again():
    """Found by the move matrix: from a grip on a sausage, a move a little deeper stopped
    20 ms in, before its contact showed; the position hold took the stretch from the sheet
    model with 0.86 N of squeeze on the food, and the belief was 53 um off."""
    board, monitor = board_with_monitor(food="sausage", fidelity="reduced")
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        held = spoon.set_depth(spoon.depth_limit, speed=0.015)
        assert held.contact
        spoon.set_depth(held.depth + 0.1e-3, speed=0.015, wait=False)
        spoon.link.step(0.02)
        spoon.stop()
        spoon.link.step(0.3)
        st_ = spoon.status()
        assert st_.state is State.HOLDING and st_.contact, st_
    assert monitor.worst_rest_error <= 50e-6



@pytest.mark.parametrize("fidelity", ["reduced", "default"])
def test_a_stop_after_the_food_is_taken_from_a_grip_is_no_contact(fidelity):
    """Seed 28 of the 10 000 (and seed 62 before it): a close on an almond, the almond taken
    away, then a stop: the grip had crept on to its target, but the pull it last held the
    food at was kept, and the stop declared contact with nothing at the sheet."""
    board, monitor = board_with_monitor(food="almond", fidelity=fidelity)
    plant = board.simulator.plant
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        assert spoon.close().contact
        plant.food = None
        spoon.link.step(0.1)
        spoon.stop()
        spoon.link.step(0.3)
        st_ = spoon.status()
        assert st_.state is State.HOLDING and not st_.contact, st_
        assert monitor.worst_rest_error <= 50e-6  # (a contact with no cause raises at once)


def _release_a_gripped_jam_and_take_it_away(spoon: hd.KiriSpoon, board, beyond: float):
    """A pull that grips a jam 0.56 mm in, a move to ``beyond`` (m) past the pull the board
    believes the grip holds at, then the jam gone (seed 91 of the 10 000); the move's
    status. (Relative to the grip's pull, not to the home: the geometry stays the case's
    whatever the home's few um of error.)"""
    plant = board.simulator.plant
    spoon.wait_ready()
    plant.load.jam_at = plant.state.dx + 0.559e-3
    assert spoon.set_depth(7.8e-3).contact  # (the grip holds the jam)
    st_ = spoon.set_displacement(board.simulator.firmware.dx_meas + beyond)
    plant.load.jam_at = None
    return st_


@pytest.mark.parametrize("fidelity", ["reduced", "default"])
def test_a_stop_in_a_hold_released_from_a_grip_is_no_contact(fidelity):
    """Seed 91 of the 10 000 on round 5's firmware: a pull gripped a jam 0.56 mm in, a move
    to 14 um past the pull the grip held at released it (a hold by position, nothing
    pressing), the
    jam was taken away, and a stop in that hold gripped again: contact with nothing there.
    A stop grips on what a grip held only while a move runs."""
    board, monitor = board_with_monitor(fidelity=fidelity)
    with hd.connect("sim:", board=board) as spoon:
        st_ = _release_a_gripped_jam_and_take_it_away(spoon, board, 14e-6)
        assert st_.state is State.HOLDING and not st_.contact, st_
        spoon.link.step(0.1)
        spoon.stop()
        spoon.link.step(0.3)
        st_ = spoon.status()
        assert st_.state is State.HOLDING and not st_.contact and not st_.faults, st_
        assert monitor.worst_rest_error <= 50e-6  # (a contact with no cause raises at once)


def test_a_stop_of_a_slow_pull_past_where_a_grip_held_is_no_contact():
    """Seed 91 again, on the fix above: the grip's jam taken away, the hold released 60 um,
    then a pull at 0.1 mm/s went on 0.34 mm past the grip's pull with no contact, and a stop
    gripped on what was no longer there. A stop grips on it only within the distance the
    pull covers while contact shows (24 ms at its speed) past the food_open_margin."""
    board, monitor = board_with_monitor(fidelity="reduced")
    fw = board.simulator.firmware
    with hd.connect("sim:", board=board) as spoon:
        _release_a_gripped_jam_and_take_it_away(spoon, board, -60e-6)
        assert fw.grip_state.food_pull is not None  # (not opened past it: the board keeps the food)
        spoon.set_displacement(5e-3, speed=0.1e-3, wait=False)
        spoon.link.step(4.0)
        assert fw.dx_meas > fw.grip_state.food_pull + 0.3e-3
        spoon.stop()
        spoon.link.step(0.3)
        st_ = spoon.status()
        assert st_.state is State.HOLDING and not st_.contact and not st_.faults, st_


@pytest.mark.parametrize("lost_for", [0.003, 0.006, 0.009, 0.015])
def test_a_close_whose_encoder_drops_out_briefly_may_read_as_contact(lost_for):
    """Found by the suite's sequences: the counts of a close at 15 mm/s froze for 15 ms (too
    briefly for ENCODER) and the board read the stalled counts as contact; the monitor
    holds a contact to its cause, and a frozen encoder is one (the counts of a rotor stopped
    by food look the same). What it may not do: latch a fault without its cause, or believe
    a wrong pull at rest once the counts are back."""
    board, monitor = board_with_monitor(fidelity="reduced")
    plant = board.simulator.plant
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        spoon.close(wait=False)
        spoon.link.step(0.2)
        plant.encoder.lost = True
        spoon.link.step(lost_for)
        plant.encoder.lost = False
        spoon.link.step(3.0)  # (a grip with nothing to hold creeps on to the target)
        st_ = spoon.status()
        assert (st_.state, st_.faults) in ((State.HOLDING, Fault.NONE),
                                           (State.FAULT, Fault.ENCODER)), st_
    assert monitor.worst_rest_error <= 50e-6

def test_the_limits_the_driver_reads_are_moves_the_board_takes():
    """``spoon.stroke_limit`` as read over the wire is the float32 nearest the board's limit,
    13.574936 mm rounded up: the board refused it as OUT_OF_RANGE. It takes its limit as the
    wire carries it, and moves to the limit itself."""
    board, monitor = board_with_monitor(fidelity="reduced")
    fw = board.simulator.firmware
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        assert spoon.stroke_limit > fw.stroke_limit  # (the case: the float32 is above)
        spoon.set_displacement(spoon.stroke_limit, wait=False)
        assert fw.depth_loop.trajectory.target == fw.stroke_limit
        spoon.set_depth(spoon.depth_limit, wait=False)
        assert fw.depth_loop.trajectory.target <= fw.stroke_limit
        with pytest.raises(hd.InvalidArgument):
            spoon.set_displacement(spoon.stroke_limit * (1.0 + 1e-6))


def test_a_pull_that_meets_food_as_its_plan_ends_grips_it():
    """Found this session: a pull to 11.63 mm at 0.243 m/s met an almond at 11.55 mm while its
    plan braked, too late for contact (which looks only while the plan moves). The rotor
    stalled on the almond, and the PLL, predicting motion from the current the model did
    not explain, read 1.2-1.8 mm/s of a rotor that was still: the obstacle test never saw
    it at rest, and the move stayed MOVING for good (the driver's wait timed out) with the
    belief 70 um off. At rest is also counts still for the settling time."""
    board, monitor = board_with_monitor(food="almond", fidelity="reduced")
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        st_ = spoon.set_displacement(11.633e-3, speed=0.243)
        assert st_.state is State.HOLDING and st_.contact and not st_.faults, st_
        spoon.link.step(0.3)
        st_ = spoon.status()
    plant = board.simulator.plant  # on the almond truly, and believed where the sheet is
    assert plant.state.squeeze > 0.0
    assert abs(st_.dx - true_pull(plant)) <= 50e-6 + 6.5e-6, (st_.dx, true_pull(plant))
    assert monitor.worst_rest_error <= 50e-6, monitor.worst_rest_error


@pytest.mark.parametrize("food", ["grape", "cheese", "sausage", "almond"])
@pytest.mark.parametrize("deeper", [0.13e-3, 1e-3])
def test_a_move_deeper_into_the_food_the_grip_holds_stays_a_grip(food, deeper):
    """Found by the 10 000 truth sequences (seeds 136 and 194): from a grip on a grape, a move
    a little deeper at the default speed became a position move, whose stretch came from the
    sheet model at once, 1.5 N short of the squeeze: the belief jumped 57 um ahead of the
    sheet and the move "arrived" 54 um short of its target, past the belief's 50 um."""
    board, monitor = board_with_monitor(food=food, fidelity="reduced")
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        held = spoon.set_displacement(spoon.stroke_limit)
        assert held.contact, held
        st_ = spoon.set_displacement(held.dx + deeper)
        assert st_.state is State.HOLDING and st_.contact and not st_.faults, st_
        spoon.link.step(0.3)
        st_ = spoon.status()
    plant = board.simulator.plant  # the food truly squeezed, where the board says it holds
    assert plant.state.squeeze > 0.0
    assert abs(st_.dx - true_pull(plant)) <= 50e-6 + 6.5e-6, (st_.dx, true_pull(plant))
    assert monitor.worst_rest_error <= 50e-6, monitor.worst_rest_error


@pytest.mark.parametrize("fidelity", ["reduced", "default"])
@pytest.mark.parametrize("food", ["grape", "cheese", "sausage", "almond"])
def test_a_stop_of_a_move_deeper_into_a_grip_keeps_the_grip_s_tension(food, fidelity):
    """Found by the dense move matrix (sheet E, default fidelity, a sausage): from a grip
    short of the depth limit, a move deeper stopped 20 ms in. The approach's pull rose
    two frictions under a rotor static friction held, and the tension read as that pull
    plus the friction (the way it had last slipped, out) was 1.2 N over the true 2.2 N: the
    hold at rest believed its pull 52 um short. Until the rotor slips in, the string keeps
    the tension the grip had."""
    board, monitor = board_with_monitor(food=food, fidelity=fidelity)
    plant, fw = board.simulator.plant, board.simulator.firmware
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        assert spoon.set_depth(spoon.depth_limit).contact  # (held short of it, on the food)
        spoon.set_depth(spoon.depth_limit, wait=False)  # (deeper than the grip holds)
        spoon.link.step(0.02)
        spoon.stop()
        spoon.link.step(0.3)
        st_ = spoon.status()
        assert st_.state is State.HOLDING and st_.contact and not st_.faults, st_
        assert abs(fw.dx_meas - plant.state.dx) <= 20e-6, (fw.dx_meas, plant.state.dx)
        assert abs(st_.tension - plant.state.tension) <= 0.2, (st_.tension, plant.state.tension)


@pytest.mark.parametrize("food", ["grape", "cheese", "sausage", "almond"])
def test_a_watchdog_hold_on_a_strong_grip_clears_where_the_cap_left_it(food):
    """Found by the 10 000 (seed 76): a grip at 2.6 N whose host fell silent tripped the
    watchdog; its capped position hold (1.5 N) let the food push the rotor back out, and
    clearing the fault let the PID pull it straight back in, at 20 mm/s outside any move, to
    1.1 N of squeeze on a grape held by position: the belief, on the model's stretch, 73 um
    short of the sheet. The hold now stays where the cap left it."""
    board, monitor = board_with_monitor(food=food, fidelity="reduced")
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        spoon.set_param("grip_force", 2.6)
        assert spoon.close().contact
        board.step(0.8)  # (beside the link: no heartbeat)
        assert spoon.status().faults == Fault.WATCHDOG
        capped = board.simulator.plant.state.dx
        spoon.clear_faults()
        spoon.link.step(0.5)
        st_ = spoon.status()
    plant = board.simulator.plant
    assert st_.state is State.HOLDING and not st_.faults, st_
    assert abs(plant.state.dx - capped) < 20e-6, (plant.state.dx, capped)
    assert abs(st_.dx - true_pull(plant)) <= 50e-6, (st_.dx, true_pull(plant))
    assert monitor.worst_rest_error <= 50e-6, monitor.worst_rest_error


def test_a_move_the_watchdog_cuts_short_on_food_becomes_a_grip():
    """Seed 76's other shrunk case, replayed: a move toward 6 mm on a grape whose host fell
    silent (its reply waited 0.19 s) ended pressed on the grape at 3.3 N under the
    watchdog's cap, never felt as contact, held by position; cleared, a HOLDING whose belief
    was 73 um short. The obstacle test now looks in the capped hold too, and the grip holds
    it (the monitor checks every tick)."""
    machine = TruthMachine76()
    machine.start(food="grape")
    try:
        machine.home()
        machine.write_limit(fraction=7.495037832617594e-135, name="grip_force")
        machine.write_limit(fraction=0.8735577247530413, name="grip_force")
        machine.home()
        machine.console_line(line="depth 12.0")
        machine.host_silent(silence=0.82431118510253)
        for silence in (None, 0.6, None):
            machine.home() if silence is None else machine.host_silent(silence=silence)
        machine.write_limit(fraction=0.5568356122480608, name="hold_tension_limit")
        machine.host_silent(silence=1.2408969943630441)
        machine.home()
        machine.set_depth(depth=0.006012689293149019, speed=None, timeout=0.19208394387512406)
        machine.host_silent(silence=1.1497223492122655)
        fw, plant = machine.sim.firmware, machine.sim.plant
        assert fw.faults.latched == Fault.WATCHDOG and plant.state.squeeze > 0.5
        assert fw.mode is MODE.GRIP  # (the capped hold found what presses)
        machine.console_line(line="open")
        machine.command(cmd="clear_faults", timeout=None)
        machine.host_silent(silence=0.6)
        assert abs(fw.dx_meas - true_pull(plant)) <= 50e-6
        assert machine.monitor.worst_rest_error <= 50e-6
    finally:
        machine.teardown()


def test_a_grip_found_in_a_watchdog_hold_that_creeps_to_its_target_stays_held():
    """The 10 000 on an earlier firmware (seed 42): a jam 0.2 mm ahead of a hold at 0 mm,
    two opens pressing on it, the host silent: the watchdog's capped hold found the jam and
    gripped it; the jam taken away, the grip crept to its target and started a move, FAULT
    -> MOVING: the firmware raised IllegalTransition out of the simulator. A settled grip
    now pays the impact's excess out, and that sequence no longer leaves the capped hold
    anything to find, so the grip is made here as the capped hold makes one (its obstacle
    test, on food it finds): on a grape, in the watchdog's FAULT. The grape taken away, the
    grip creeps to its target and holds there by position until the fault is cleared."""
    machine = TruthMachine76()
    machine.start(food="grape")
    try:
        # (a cap above the sheet's 2.2 N at the grape, so that the grip can pull in)
        machine.spoon.set_param("hold_tension_limit", 3.0)
        machine.command(cmd="close", timeout=3.0)
        machine.host_silent(silence=0.7)
        fw = machine.sim.firmware
        assert fw.faults.latched == Fault.WATCHDOG and fw.state is State.FAULT
        grip.start_grip(fw, fw.dx_meas + 0.3e-3)  # (the capped hold's grip on what it finds)
        machine.sim.plant.food = None
        machine.host_silent(silence=0.5)
        assert fw.state is State.FAULT and fw.mode is MODE.POSITION
        machine.recover(depth=0.005723126903471588)
        assert fw.state is State.HOLDING and not fw.faults.latched
    finally:
        machine.teardown()


class TruthMachine76(TruthMachine):
    fidelity = "reduced"


@pytest.mark.parametrize("current", [1.0, 1.19, 0.3])
def test_a_plan_accelerates_only_as_fast_as_the_drive_can_follow(current):
    """``accel_limit`` is the host's; the plan takes at most what the current limit gives the
    rotor past the sheet at the stroke limit and friction (``accel_current_share`` of it),
    and at least ``least_accel``. Found by the 10 000: at 34 m/s^2 a release from 12 mm left
    the rotor behind, then ahead (-151 mm/s against -112), a STRING_BREAK (seed 196); 6.8
    m/s^2 written mid-move came to 0.94 of contact's threshold (seed 91)."""
    board, monitor = board_with_monitor(fidelity="reduced")
    fw = board.simulator.firmware
    c = fw.config
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        spoon.set_param("current_limit", current)
        spoon.set_param("accel_limit", 50.0)
        drive = c.accel_current_share * (current * c.force_per_amp - fw.feedforward.sheet_force(
            fw.stroke_limit) - c.friction_force) / c.reflected_mass
        assert fw.depth_loop.trajectory.a_max == pytest.approx(max(drive, c.least_accel))
        assert spoon.get_param("accel_limit") == 50.0  # (the register keeps what was written)
        spoon.set_displacement(12.0e-3)
        spoon.set_depth(6.2e-3, speed=0.112)
        assert_holding_at(spoon, board, 6.2e-3)
        spoon.set_param("accel_limit", 1e-3)
        spoon.set_depth(8e-3, wait=False)
        spoon.link.step(0.3)
        spoon.set_param("accel_limit", 6.82)  # (mid-move)
        st_ = spoon.set_depth(8e-3)
        assert not st_.contact and not st_.faults, st_
    margins = monitor.margins
    assert margins.debounced[Detector.CONTACT] < 0.7, margins.where[Detector.CONTACT]
    assert margins.debounced[Detector.STRING_BREAK] < 0.7, margins.where[Detector.STRING_BREAK]
    assert fw.depth_loop.trajectory.a_max <= 6.82


@pytest.mark.parametrize("case", ["hold", "pull", "release", "capped"])
def test_a_real_break_still_latches_within_100_ms(case):
    """The fix keeps real breaks found: in a hold, while pulling at the default speed (it
    took 590 ms before: the impact envelope's easing counted as a planned acceleration, and
    the moving test never looked), while releasing at the default speed, and under a
    tension-limit cap (measured: 13, 12, 25 and 13 ms)."""
    assert string_break(case) <= 0.1


@pytest.mark.pure_modules
def test_the_monitor_holds_every_reported_depth_to_the_plant(monkeypatch):
    """The depths the host receives (status and telemetry) are checked against the truth: a
    board that reported 1 mm more than it believes is caught."""
    from firmware_model.firmware.axis import Firmware
    from firmware_model.sim.truth import TruthViolation
    board, monitor = board_with_monitor(fidelity="reduced")
    with hd.connect("sim:", board=board) as spoon:
        spoon.set_telemetry_rate(1000)  # the boot homing streams: unhomed, depth 0, HOMED clear
        spoon.wait_ready()
        spoon.set_depth(5e-3)
        true_belief = Firmware.depth_est.fget
        monkeypatch.setattr(Firmware, "depth_est",
                            property(lambda fw: true_belief(fw) + 1e-3))
        with pytest.raises(TruthViolation, match="reported a depth"):
            spoon.status()


@pytest.mark.parametrize("depth", [6e-3, 9e-3, 11.5e-3])
def test_a_hold_its_tension_limit_cannot_carry_is_no_string_break(depth):
    """Found by the margins of the truth sequences: a 0 N tension limit written during a hold
    lets the sheet back-drive the rotor, and the hold's break test came to 0.95 of its
    threshold (at 9 mm) with the string intact. A capped hold tells a break only by a rotor
    pulling in."""
    board, monitor = board_with_monitor(fidelity="reduced")
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        spoon.set_depth(depth)
        spoon.set_param("tension_limit", 0.0)
        spoon.link.step(1.0)
        st_ = spoon.status()
        assert st_.faults == 0
    plant = board.simulator.plant  # the string is there, pulling, where the board says
    assert not plant.string.broken and plant.state.tension > 0.0
    assert abs(st_.dx - true_pull(plant)) <= BELIEF_MOVING
    assert monitor.margins.peaks[Detector.STRING_BREAK] < 0.5


def test_a_release_its_current_limit_cannot_brake_is_no_string_break():
    """Found by the truth sequences (seed 19): accel_limit written near its top and
    current_limit to 0.21 A, a release from 12.7 mm at the default speed ran out to 172 mm/s
    against its plan's 120, and the residual read the intact string as gone. At either
    current limit the plan is not in control, and only a rotor pulling in tells a break."""
    board, monitor = board_with_monitor(fidelity="reduced")
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        spoon.set_displacement(12.66e-3)
        spoon.set_param("accel_limit", 49.9995)  # (the register map's top: 50 m/s^2)
        spoon.set_param("current_limit", 0.206)
        spoon.set_displacement(2.2e-5)
        assert spoon.status().faults == 0


def _homing_with_baseline(values: list[float]):
    from firmware_model.firmware.config import BoardConfig
    from firmware_model.firmware.homing import Homing
    from firmware_model.sheet.kirigami import DEFAULT_SHEET
    homing = Homing(BoardConfig())
    homing.start(Trajectory(), 0.0, DEFAULT_SHEET, 5e-3)
    homing._baseline = list(values)
    homing._baseline_first, homing._baseline_end = 40, 40 + len(values)
    return homing


@pytest.mark.parametrize("values, unsteady", [
    ([0.005] * 170, False),                       # flat: the estimate's own zero
    ([0.005] * 85 + [0.03] * 85, True),           # rising: the string went taut inside it
    ([0.067] * 85 + [0.028] * 85, True),          # falling: a transient's end (seed 106)
    ([0.005] * 18, True),                         # the rotor tracked the reel only late
])
def test_homing_pays_out_again_on_an_unsteady_or_short_baseline(values, unsteady):
    assert _homing_with_baseline(values)._baseline_unsteady() is unsteady


def test_contact_waits_for_a_rotor_that_has_stopped_running_ahead_of_the_plan():
    """An acceleration limit the rotor cannot follow (50 m/s^2: the plan is at 16 mm/s in one
    tick) leaves it catching up for 50 ms, overshooting to 21.8 mm/s; read as settled, its
    pull-back came to 0.87 of contact's threshold in one tick with nothing at the sheet
    (0.74 now: the count-rate ripple of the steady pull that follows)."""
    board, monitor = board_with_monitor(fidelity="reduced")
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        spoon.set_param("accel_limit", 50.0)
        spoon.set_depth(9e-3, speed=16e-3, timeout=3.0)
        assert not board.simulator.firmware.contact
        assert_holding_at(spoon, board, 9e-3)
    assert monitor.margins.peaks[Detector.CONTACT] < 0.8, monitor.margins.where[Detector.CONTACT]
