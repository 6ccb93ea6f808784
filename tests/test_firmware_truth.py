"""The board's belief held to the plant's truth: named sequences, and random ones.

Every sequence here runs the host driver over ``sim:`` with
:class:`firmware_model.sim.truth.TruthMonitor` checking the plant at every 1 ms tick (belief within 50 um at rest, faults only with their cause,
tension within the hard limit). The sequences of issue #14 each end HOLDING at the asked depth
with the belief within 50 um and no fault.
"""
from __future__ import annotations

import dataclasses
import os

import pytest
import host_driver as hd
from hil_stubs.reports.truth_sequences import (SAFE_SPEED, STEPS, TruthMachine, assert_holding_at,
                                        board_with_monitor, contact_depth, run_batch,
                                        run_sequences)
from firmware_model.firmware.detector_registry import Detector
from firmware_model.firmware.modes import Mode
from firmware_model.sim.truth import BELIEF_AT_REST, pull_belief_error
from protocol.enums import Fault, State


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
    board, monitor = board_with_monitor(food="grape" if "food" in name else None)
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        SEQUENCES[name](spoon, board)
        spoon.home()  # wherever the sequence left it (a reboot homes by itself)
        spoon.set_depth(6e-3, speed=SAFE_SPEED)
        assert_holding_at(spoon, board, 6e-3)
    assert monitor.ticks > 1000 and monitor.worst_rest_error <= BELIEF_AT_REST


def test_parameter_writes_during_the_boot_homing_leave_it_alone():
    """A host that writes its settings while the board homes (found on a loaded CI machine:
    the write reset the trajectory's acceleration to the moves' 4 m/s^2 mid-homing, and the
    reel-in's reversal outran the rotor: JAM)."""
    board, monitor = board_with_monitor(food="grape")
    fw = board.simulator.firmware
    with hd.connect("sim:", board=board) as spoon:
        writes = 0
        while fw.state in (State.BOOT, State.HOMING) and not fw.homed:
            spoon.set_param("watchdog_timeout", 1.0 + 0.01 * writes)
            writes += 1
            spoon.link.step(0.005)
        assert writes > 50
        spoon.wait_ready()
        assert abs(pull_belief_error(board.simulator)) <= BELIEF_AT_REST
        spoon.set_depth(6e-3, speed=SAFE_SPEED)
        assert_holding_at(spoon, board, 6e-3)


@pytest.mark.parametrize("width", [23.5e-3, 24e-3])
def test_a_grip_at_a_low_tension_limit_is_no_jam_nor_a_rigid_jam_met_inside_the_envelope(width):
    """A food wide enough to meet the sheet where its force is below a 1 N limit (and short
    of the depth limit that limit leaves): the grip stands at the cap, its pull the cap + the
    gear friction. The jam test reads what is known of the tension held still (the pull less
    the friction): the grip holds, TENSION names the limit. A rigid jam met under the same
    limit, short of the depth limit, is met inside the impact envelope, under the jam
    test's level, and gripped, as at the factory limit; with the envelope opted out, the
    impact passes that level and latches JAM."""
    board, monitor = board_with_monitor(food="sausage")
    sim = board.simulator
    sim.plant.food = dataclasses.replace(sim.plant.food, width=width)
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        spoon.set_param("tension_limit", 1.0)
        st = spoon.close()
        assert st.state is State.HOLDING and st.contact and not st.faults
        assert st.active_limit is hd.ActiveLimit.TENSION
        assert sim.plant.state.squeeze > 0.0
        spoon.open()
        sim.plant.food = None
        sim.plant.load.jam_at = 0.5 * sim.firmware.reach_limit
        st = spoon.set_depth(spoon.get_param("depth_limit"))
        assert st.state is State.HOLDING and st.contact and not st.faults, st
        assert monitor.peak_tension < 1.5 * 1.0, monitor.peak_tension
        spoon.open()
        spoon.set_param("impact_envelope", 0)
        with pytest.raises(hd.DeviceFault) as err:
            spoon.set_depth(spoon.get_param("depth_limit"))
        assert err.value.names == ["JAM"]


@pytest.mark.parametrize("food", ["cheese", "sausage", "grape"])
@pytest.mark.parametrize("limit", [2.0, 1.0])
def test_a_tension_limit_lowered_in_a_grip_is_no_jam(limit, food):
    """The 10 000's jam margin, 0.88 (seed 139): a grip on cheese at grip_force 2.6 N held
    the factory 4 N cap, and tension_limit was written lower. The tension the grip held
    before read against the new limit: 2 N or less latched JAM. The grip comes down to the
    new limit and says so; the truth monitor holds the rest. On every food that fits a 4 N
    grip: a reference that followed the estimate of a still rotor, or the dip of one
    starting to pay out, latched JAM on the grape and the sausage."""
    board, monitor = board_with_monitor(food=food, fidelity="reduced")
    plant = board.simulator.plant
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        spoon.set_param("grip_force", 2.6)
        assert spoon.close().contact
        held = plant.state.tension
        assert held > 1.5 * 2.0  # (past the JAM level of a 2 N limit)
        spoon.set_param("tension_limit", limit)
        spoon.link.step(1.0)
        st = spoon.status()
        assert st.state is State.HOLDING and not st.faults, st
        assert st.active_limit is hd.ActiveLimit.TENSION
        assert plant.state.tension < held


@pytest.mark.parametrize("limit", [2.39, 2.6])
def test_an_impact_inside_the_envelope_stays_under_a_lowered_limit_s_jam_level(limit):
    """Campaign 170000's jam margin, 0.96 (seed 170060, reduced, sheet C): ``tension_limit``
    written 2.39 N, and a move to just past where the almond begins, 18.2 mm of pull. The
    impact envelope let the pull meet it at 10.5 mm/s, the speed whose impact stays inside
    the hard limit: 4.24 N true, past the jam test's 3.59 N, which the estimate's lag read
    at 0.96 of it. The envelope keeps an impact under that level too: gripped, 3.57 N true
    at 2.39 N (the impact model ``v sqrt(k m)`` is within 0.5 % of the plant's peak), and
    the estimate at 0.79 of the level."""
    board, monitor = board_with_monitor(food="almond", fidelity="reduced", sheet="C")
    plant = board.simulator.plant
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        spoon.set_param("tension_limit", limit)
        touch = contact_depth(plant.load.sheet, plant.food)
        spoon.set_depth(touch + 0.27e-3, timeout=5.0)
        st = spoon.status()
        assert st.contact and not st.faults, st
        assert plant.state.squeeze > 0.0
    assert monitor.peak_tension < 1.5 * limit, monitor.peak_tension
    assert monitor.margins.debounced[Detector.JAM] < 0.85, monitor.margins.debounced


def test_a_limit_lowered_after_a_grip_s_approach_reads_against_what_is_left():
    """Campaign 100000's jam margin, 0.94 (seed 100098, reduced, sheet D): a grip on a
    grape, and ``tension_limit`` written 0 N once it held. The jam reference came down on
    the approach's last moving estimates, 1 N under the 2.76 N the string held, and the
    paying-out rotor's estimate then read 0.93 of 1.5x that. Read against what the
    estimate says after the limit fell, the margin stays under 0.75 (0.71 measured)."""
    board, monitor = board_with_monitor(food="grape", fidelity="reduced", sheet="D")
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        spoon.set_depth(11.71875e-3)
        assert spoon.status().contact
        spoon.set_param("tension_limit", 0.0)
        spoon.link.step(1.0)
        assert not spoon.status().faults
    assert monitor.margins.debounced[Detector.JAM] < 0.75, monitor.margins.debounced


def test_a_grip_whose_current_limit_comes_back_reads_the_braked_rotor_s_tension():
    """Campaign 120000's failure (seed 120176, reduced, sheet C): a grip on an almond at
    the depth limit, ``current_limit`` written 0 A (the sheet springs open, back-driving the
    rotor out at 72 mm/s) and then its maximum. The grip's 1.2 A braked the rotor, which
    the low-pass estimate (it subtracts only a planned acceleration, and a grip plans
    none) took for 7.6 N on a true 0.31 N: a false JAM, and 283 um of believed stretch
    moving, 432 um once it crept. The momentum observer sees the rotor's acceleration; the
    belief stays within 80 um of the plant's pull throughout (the monitor checks every
    tick; 53 um measured, as the rotor creeps to rest). And the grip, settled on the almond
    and pushed 14 mm open, approaches it again (it held the open sheet, HOLDING and
    reporting contact with nothing in the bowl)."""
    board, monitor = board_with_monitor(food="almond", fidelity="reduced", sheet="C")
    sim = board.simulator
    worst = 0.0

    def track(s):
        nonlocal worst
        monitor(s)
        if s.firmware.homed and s.firmware.state is not State.HOMING:
            worst = max(worst, abs(pull_belief_error(s)))

    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        spoon.set_depth(spoon.depth_limit)
        assert spoon.status().contact
        worst = 0.0
        board.on_tick = track
        spoon.set_param("current_limit", 0.0)
        spoon.link.step(0.25)
        assert sim.plant.state.dx < 10e-3  # (the sheet sprang open past the almond)
        spoon.set_param("current_limit", spoon.describe_param("current_limit").maximum)
        spoon.link.step(4.0)
        # the grip, pushed open, approached again, and holds the almond again: truly
        status = spoon.status()
        assert not status.faults and status.state is State.HOLDING and status.contact
        assert sim.plant.state.squeeze > 0.0, sim.plant.state
    assert worst < 80e-6, worst


def test_a_tension_limit_written_to_0_n_is_no_jam():
    """Found by the 10 000 sequences: with the limit at its 0 N minimum, the sheet's own pull
    (0.17 N at 1 mm) read as a jam (past 1.5 x the limit) and JAM latched."""
    board, monitor = board_with_monitor()
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        spoon.set_param("tension_limit", 0.0)
        spoon.home()
        try:
            spoon.close()
        except hd.KiriSpoonError as exc:  # (it may not get there: the limit is the user's)
            assert not isinstance(exc, hd.DeviceFault), exc
        assert Fault.JAM not in spoon.status().faults
        assert board.simulator.plant.state.tension <= 0.6 + 1e-3  # the friction band


@pytest.mark.parametrize("limit, within", [(0.3, 0.15), (0.8, 0.05), (1.2, 0.05)])
def test_a_string_break_during_a_move_its_tension_limit_caps_latches_at_once(limit, within):
    """A move capped by its tension limit below what the sheet needs stalls MOVING, the
    rotor slowing onto the sheet's pull: no STRING_BREAK while the string holds (sequence
    27 of the 10 000 latched one at a 0 N limit). When the string does break there, the cap
    drives the freed rotor past ``break_capped_speed`` and the fault latches within
    ``within`` s (130, 14 and 14 ms measured), with its cause in the plant (the monitor).
    (Under 0.3 N the impact envelope keeps an impact under the jam test's level: the plan
    and the rejoin's cap are 1.2 and 2 mm/s, the freed rotor is held near 4-5 mm/s, and
    the break shows in 130 ms, where it showed in 47 ms at the hard limit's envelope.)"""
    board, monitor = board_with_monitor(fidelity="reduced")
    sim = board.simulator
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        spoon.set_depth(4e-3, speed=0.01, timeout=2.0)
        spoon.set_depth(9e-3, speed=0.01, wait=False)
        # (lowered under the running move, which keeps its target: the cap stalls it short)
        spoon.set_param("tension_limit", limit)
        spoon.link.step(0.5)
        st_ = spoon.status()
        assert st_.state is State.MOVING and st_.faults == Fault.NONE, st_
        sim.plant.string.broken = True
        broke_at = sim.time
        spoon.link.step(within)
        assert Fault.STRING_BREAK in sim.firmware.faults.latched, sim.time - broke_at


def test_a_jam_met_short_of_the_target_is_contact_and_the_belief_stays_true():
    """Found by the 10 000 sequences: a jam 70 um short of open's target stopped the move
    without a contact, the board "arrived" by a stretch computed from the sheet model alone
    (1.3 N short of the true tension) and held 59 um off the truth."""
    board, monitor = board_with_monitor()
    sim = board.simulator
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        target = sim.firmware.sheet.dx_for_depth(spoon.get_param("open_depth"))
        sim.plant.load.jam_at = target - 70e-6
        st_ = spoon.open()
        assert st_.state is State.HOLDING and st_.contact, st_
        assert abs(pull_belief_error(sim)) <= BELIEF_AT_REST
        assert monitor.worst_rest_error <= BELIEF_AT_REST


@pytest.mark.parametrize("fidelity", ["default", "reduced"])
@pytest.mark.parametrize("speed", [2e-3, 5.859375e-3, 6.364e-3, 7e-3])
def test_a_free_pull_at_a_count_rate_near_the_tick_rate_is_no_contact(speed, fidelity):
    """Found by the sequences with the monitor's contact check: at 5.9 mm/s (0.9 counts per
    1 ms tick) the PLL's count-rate ripple, read once a tick, aliased into a 0.16 N swing
    of the momentum residual, and a pull with nothing in the spoon gripped at 0.3 mm. The
    reduced order did the same at 6.4 mm/s while its observer took the PLL's speed at the
    ticks' ends only."""
    board, monitor = board_with_monitor(fidelity=fidelity)
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        spoon.set_depth(7.8125e-3, speed=speed, timeout=6.0)
        assert not board.simulator.firmware.contact  # (the monitor raises on one, too)
        assert_holding_at(spoon, board, 7.8125e-3)


#: shrunk failures of the random sequences, as hypothesis printed them, with the fidelity
#: that found them: each is a bug fixed, and stays so
SHRUNK = {
    # a move started while one count edge of the rotor creeping to rest after homing rang
    # the PLL: its decay read as 0.55 N of pull-back, and the board gripped nothing
    "86001": ("default", """start(food=None); encoder_lost(); encoder_lost(); encoder_lost();
        encoder_lost(); reboot(); host_silent(silence=1.2732603850564699); reboot();
        set_depth(depth=0.0, speed=0.001); recover(depth=0.005)"""),
    # a power cut mid-move: the board boots on a rotor back-driven at 30 mm/s, the release
    # ends on an estimate its unplanned acceleration pulled to 0 with the sheet still 0.7 mm
    # in, and the string went taut inside the "surely slack" baseline: 160 um of home
    "51": ("reduced", """start(food=None); command(cmd='open'); command(cmd='close');
        reboot(); set_depth(depth=0.01, speed=0.004885591923787088);
        power_cycle(off=0.1765510936160084);
        set_depth(depth=0.0, speed=0.0026092342536900705); recover(depth=0.002)"""),
    # contact read off a rotor not pulling in: a slow move paying out reversed onto a pull
    # (58), and a move the current limit of 0 left coasting backward (198)
    "58": ("reduced", """start(food='sausage'); set_displacement(dx=0.0069247388823827525,
        speed=0.013826179643858509); set_displacement(dx=0.0, speed=0.001);
        set_displacement(dx=0.0, speed=0.001);
        set_displacement(dx=0.0031681165180827606, speed=0.001);
        set_displacement(dx=0.0051772113380906225, speed=0.001);
        set_displacement(dx=0.001136510173457658, speed=0.004280770608200762);
        set_displacement(dx=2.220446049250313e-16, speed=0.010146152090325555);
        set_displacement(dx=0.0, speed=0.001); set_displacement(dx=0.0, speed=0.001);
        set_displacement(dx=0.0, speed=0.001); set_displacement(dx=0.0, speed=0.001);
        set_displacement(dx=0.0, speed=0.001); set_displacement(dx=0.0, speed=0.001);
        set_displacement(dx=0.0, speed=0.001); set_displacement(dx=0.0, speed=0.001);
        set_displacement(dx=0.0, speed=0.001);
        set_displacement(dx=8.128371640088355e-193, speed=0.01468329815460133);
        set_displacement(dx=0.004544824361397655, speed=0.013);
        set_displacement(dx=5e-324, speed=0.002237857539174355);
        set_displacement(dx=0.007970326926399325, speed=0.013951420700301673);
        set_displacement(dx=0.0021933743255538, speed=0.006809704493200561);
        set_displacement(dx=0.0, speed=0.001); set_displacement(dx=0.010516792516520733,
        speed=0.001); recover(depth=0.004)"""),
    "198": ("reduced", """start(food=None);
        set_depth(depth=0.001647096544056315, speed=0.009076479495790431);
        write_limit(fraction=0.0, name='grip_force');
        set_depth(depth=0.008993628910286272, speed=0.004633546762985219);
        set_depth(depth=0.0, speed=0.001);
        set_depth(depth=0.008448511488926717, speed=0.01387435375136467);
        write_limit(fraction=0.0, name='current_limit');
        set_depth(depth=0.011499999999999998, speed=0.005234853167162492);
        recover(depth=0.004)"""),
    # a stop while pressing on a jam the move met too slowly to show as contact: the
    # position hold took the stretch from the sheet model, 108 um off the truth
    "96": ("reduced", """start(food=None); recover(depth=0.0015368187955820953);
        jam(beyond=0.0008); command(cmd='open'); command(cmd='stop')"""),
    # a move a 0 N tension limit capped, slowing onto the sheet's pull: the estimate (the
    # plan's acceleration, not the rotor's) read 0 N and the PLL's ring at 1-2 mm/s the
    # residual 0.58 N, so the moving test read an intact string as broken
    "27": ("reduced", """start(food=None); write_limit(fraction=0.0, name='grip_force');
        home(); home(); home(); host_silent(silence=0.6); home();
        recover(depth=0.007705242155677153); jam(beyond=0.0005481769357223161);
        write_limit(fraction=0.0, name='tension_limit');
        set_displacement(dx=0.007790385680720541, speed=0.010545834314075884);
        set_depth(depth=0.0, speed=0.003411111873931683);
        set_depth(depth=0.005326143249575135, speed=0.01449494980688032);
        recover(depth=0.004)"""),
    # the same, after homings from HOLDING and a string break: set_depth straight after
    "1006": ("reduced", """start(food=None); home(); home();
        recover(depth=0.0023985339228587152); encoder_lost(); encoder_lost(); encoder_lost();
        recover(depth=0.0005000000000000001); jam(beyond=0.0036803327584338137);
        string_break(); supply_sag(sag=2.208573122456641);
        set_depth(depth=0.00785193367112913, speed=0.010773736796797197); home();
        set_depth(depth=0.0, speed=0.012872064028517774); home();
        recover(depth=0.003267626016257921)"""),
    # a power cut in a hold after a new string was fitted: the board homes on a rotor
    # back-driven at 35 mm/s; the capped drive caught it up through the plan's speed, its
    # own acceleration read -0.43 N with the string taut at 0.2 N, the release called that
    # slack, and the baseline caught the string going taut: a home 60 um off
    "17": ("reduced", """start(food=None); string_break(); supply_sag(sag=0.0);
        recover(depth=0.008094071966593732); power_cycle(off=0.17147185332270348);
        set_depth(depth=0.0, speed=None, timeout=None)"""),
    # reboots in a 0.12 m/s release: homing starts on a rotor paying out at 120 mm/s, and
    # the reel-in's baseline caught the end of its transient, 0.07 N in its first half:
    # a home 260 um off
    "106": ("default", """start(food=None); set_depth(depth=0.01054, speed=None, timeout=1.244);
        set_depth(depth=0.01074, speed=None, timeout=0.333); reboot(); reboot();
        set_depth(depth=0.0, speed=None, timeout=0.461);
        set_depth(depth=0.0, speed=0.0101, timeout=None);
        set_depth(depth=0.00389, speed=None, timeout=None); reboot();
        set_depth(depth=0.01211, speed=0.2459, timeout=None);
        set_depth(depth=0.0, speed=None, timeout=0.05); reboot(); reboot(); reboot(); reboot();
        set_depth(depth=0.0, speed=None, timeout=None)"""),
    # a new string fitted while the boot homing opens from the home it has found (that home
    # was the old string's): the belief is unchecked until a homing searches anew, where
    # the monitor took the homing already under way for one and read its home 1.6 mm off
    "6088": ("reduced", """start(food=None, sheet='A'); recover(depth=0.0005);
        power_cycle(off=0.8716960123760121); host_silent(silence=1.19325922656069);
        string_break(); recover(depth=0.008644721574408867)"""),
    # a broken string paid out at the slowest plan: the rotor stalls in the gear's
    # stiction for 300 ms, and the back-EMF's own drift over that time, summed unsigned,
    # passed the frozen-counter travel: ENCODER for a break
    "20088": ("default", """start(food=None, sheet='A'); recover(depth=0.005859375);
        string_break(); set_depth(depth=0.0, speed=0.00010000000000000002, timeout=None);
        recover(depth=0.005)"""),
    # a sweep on the registers' gains: with the depth loop's integrator written to 0 (and
    # the current limit to 0, overtaken moves before) sheet E's ky came 0.22 N/m off,
    # against a stated 0.21
    "30085": ("reduced", """start(food=None, sheet='E');
        overtaken(commands=[('set_depth', 0.0, 0.005859375), ('set_depth', 1.0, 0.25),
                            ('close', 0.0, 0.125), ('depth_ki', 0.0, 0.25)]);
        write_limit(fraction=0.0, name='current_limit'); calibrate(save=False);
        recover(depth=0.005)"""),
    # a home read on the registers' gains: sheet B with depth_kp and depth_ki written near
    # their tops and the feedforward off homed 67 um off (a jam and a grape in the spoon,
    # neither touched at rest)
    "30017": ("default", """start(food=None, sheet='B'); set_depth(depth=0.0, speed=None, timeout=None);
        overtaken(commands=[('stop', 0.0, 0.25), ('open_depth', 0.890625, 0.25),
                            ('impact_envelope', 0.0, 0.25)]);
        overtaken(commands=[('feedforward', 0.0, 0.25), ('open', 0.0, 0.125),
                            ('current_kp', 0.25, 0.25)]);
        overtaken(commands=[('sheet_lx0', 0.8494587537731277, 0.18168254336964682),
                            ('stop', 0.8141411015286024, 0.1329552417109226)]);
        overtaken(commands=[('close_depth', 0.9999999999999999, 0.1275863436237489),
                            ('depth_ki', 0.7035631438244508, 0.03344695231031126),
                            ('impact_envelope', 0.5282074408164844, 0.0926678082515306),
                            ('depth_kp', 0.9038252078071112, 0.24999999999999997)]);
        edge_target(edge='depth_limit', offset=0.0, speed=None);
        jam(beyond=0.005656478806998542); food(food='grape'); reflash(sheet='B');
        reflash(sheet='B')"""),
    # a PID-only drive (feedforward 0) that overshot an ended plan, was run back by the
    # sheet and turned round within one count: still by its counts, its filtered estimate
    # still carried the backward leg's friction, and the board gripped a free sheet
    "30017b": ("default", """start(food=None, sheet='B'); food(food=None);
        overtaken(commands=[('stop', 0.0, 0.25), ('open_depth', 0.890625, 0.25),
                            ('impact_envelope', 0.0, 0.25)]);
        overtaken(commands=[('feedforward', 0.0, 0.25), ('open', 0.0, 0.25)])"""),
    # a hold arrived at 20.00 um of depth from its target, its belief settling 11 nm of
    # pull further after the arrival tick: the status read 20.02 um (the check's window is
    # the board's, and a hundredth of a count of pull for that settling)
    "31018": ("reduced", """start(food=None, sheet='E'); console_line(line='depth 6.1');
        overtaken(commands=[('accel_limit', 0.38341798656061055, 0.16859467932678862),
                            ('hold_tension_limit', 0.0, 0.0625),
                            ('hold_tension_limit', 0.0, 0.0625)]);
        set_displacement(dx=0.0018940527499488873, speed=None, timeout=None);
        reflash(sheet=None); set_displacement(dx=0.002997872635299858, speed=None, timeout=None);
        encoder_lost(); reflash(sheet=None); recover(depth=0.009999999999999998);
        console_line(line='depth 0.1'); edge_target(edge='grip', offset=-2e-05, speed=None);
        string_break(); recover(depth=0.0017735374633417763)"""),
    # a re-home from a move cut short on the soft sheet C: the release's rotor, still
    # catching up the pay-out, read its own acceleration as slack under a sheet pulled in
    # 1.3 mm, the baseline took up tension, and the home came 63 um off (64 um on the
    # default fidelity)
    "32027": ("reduced", """start(food=None, sheet='C');
        set_depth(depth=0.0078125, speed=None, timeout=0.0546875); recover(depth=0.0078125)"""),
    "32027d": ("default", """start(food=None, sheet='C');
        set_depth(depth=0.0078125, speed=None, timeout=0.0546875); recover(depth=0.0078125)"""),
    # a home from a sheet coasting open at 66 mm/s, against a release that took a braking
    # rotor's lagging deceleration out of the estimate: 0.256 N read as slack under a sheet
    # at 0.12 N, and the home came 109 um off
    "40137": ("reduced", """start(food=None, sheet='B');
        set_depth(depth=0.010808048202398888, speed=None, timeout=None); encoder_lost();
        set_depth(depth=0.0, speed=None, timeout=None);
        write_limit(fraction=0.0, name='current_limit');
        write_limit(fraction=0.0, name='current_limit'); reflash(sheet=None);
        recover(depth=0.0078125)"""),
    # reboots on a sheet C the gear let coast open: the last home, from a rotor back-driven
    # at 51 mm/s, took the rotor's acceleration out of the baseline's zero on 10 ms speed
    # windows (-1.7 mN of zero, 34 um of home); a hold pressed on a grape below the
    # obstacle band then added its unfelt stretch, and it held 53 um off
    "50083": ("reduced", "start(food='grape', sheet='C'); edge_target(edge='food', offset=0.0, "
              "speed=None); " + "reboot(); " * 24
              + "edge_target(edge='food', offset=9.325145063156329e-05, speed=None)"),
    # a stop 10 ms after a move out arrived on its outward overshoot: the PID pulling the
    # rotor back drew more than the model, the friction and the margin, and the stop read
    # that instant's drive as a press
    "60132": ("reduced", """start(food=None, sheet='D'); console_line(line='depth 7.2');
        edge_target(edge='grip', offset=-0.00016393632168351232, speed=None);
        console_line(line='stop'); recover(depth=0.005)"""),
    # a grip on an almond held what it had at its own target (a set_depth to the grip's
    # depth); the almond taken away, its pull still pulled the sheet in, past the target
    # to the stroke limit: STROKE_LIMIT, whose cause stayed (clear_faults CAUSE_PRESENT)
    "80122": ("reduced", """start(food=None, sheet='C'); food(food='almond');
        set_depth(depth=0.0, speed=None, timeout=None); calibrate(save=False); home();
        edge_target(edge='depth_limit', offset=0.0, speed=None);
        edge_target(edge='grip', offset=0.0, speed=None); recover(depth=0.0078125)"""),
    # a close paying out at 15 mm/s on a counter frozen for 1.4 s under a 0 N limit: the
    # gear held the shaft, then the PID drove it out 28 um; the back-EMF's sum since the
    # last count carried 67 um of drift it allowed 251 um for, and STRING_BREAK latched
    # where the counts had frozen
    "80074": ("reduced", """start(food=None, sheet='A');
        set_depth(depth=0.0, speed=None, timeout=None);
        overtaken(commands=[('set_depth', 1.0, 0.25), ('tension_limit', 0.0, 0.25)]);
        encoder_lost(); console_line(line='close'); recover(depth=0.005)"""),
    # a grip on an almond whose current limit went to 0 A and back: the sheet ran the rotor
    # out, the grip's 1.2 A braked it, and the low-pass read the braking as 7.6 N on 0.31 N
    # (283 um of believed stretch; a false JAM next)
    "120176": ("reduced", """start(food='almond', sheet='C');
        overtaken(commands=[('set_depth', 0.0, 0.25), ('set_depth', 1.0, 0.25)]);
        overtaken(commands=[('current_limit', 0.0, 0.25), ('current_limit', 1.0, 0.25)]);
        recover(depth=0.005)"""),
    # a close begun on a rotor the sheet ran out at 115 mm/s (disable() mid-open): the PLL's
    # speed rang through the turn, and 3 ms after it the pull-back read 0.18 N, past the
    # settled contact level: the board gripped nothing
    "130143": ("reduced", """start(food=None, sheet='B');
        set_depth(depth=0.0, speed=None, timeout=None);
        set_displacement(dx=0.00911221567886352, speed=None, timeout=None);
        command(cmd='open', timeout=0.06733995849087801); command(cmd='disable', timeout=None);
        command(cmd='close', timeout=None); recover(depth=0.005)"""),
    # a stop while the plan still braked a pay-out at 4 m/s^2, the rotor all but still: the
    # drive's 8.5 N, 7.7 N of it the plan's deceleration, read as pressed against something
    # the sheet model does not know, and the board gripped nothing
    "150083": ("reduced", """start(food=None, sheet='A');
        overtaken(commands=[('set_displacement', 0.40234375, 0.25),
                            ('set_displacement', 0.24609375, 0.035938597564186096),
                            ('stop', 0.0, 0.25)]);
        recover(depth=0.005)"""),
}


@pytest.mark.parametrize("seed", sorted(SHRUNK))
def test_shrunk_failures_of_the_random_sequences_stay_fixed(seed):
    fidelity, steps = SHRUNK[seed]
    machine = type("Replay", (TruthMachine,), {"fidelity": fidelity})()
    try:
        for step in steps.split(";"):
            eval(f"machine.{step.strip()}", {"machine": machine})  # (the monitor checks)
    finally:
        machine.teardown()
    # (each ends at rest, most after recover(): HOLDING, the belief within 50 um of the truth)
    assert machine.monitor.ticks > 3000 and not machine.sim.firmware.faults.latched
    assert abs(pull_belief_error(machine.sim)) <= BELIEF_AT_REST


@pytest.mark.parametrize("plant, registers, fault", [
    ("B", "E", Fault.SHEET_MISMATCH), ("E", "C", Fault.JAM), ("E", "D", Fault.NONE)])
def test_a_board_described_for_another_sheet_finds_out_or_keeps_its_hard_limits(
        plant, registers, fault):
    """A sheet's four registers written for another of the paper's sheets (the truth
    sequences' ``reflash``): homing names a misdescription it measures, SHEET_MISMATCH, or
    JAM where the registers name a far softer sheet; E's and D's differ too little for it
    (7 % in homing's travel: calibration's) and the board moves on D's model, the monitor
    holding it to its hard limits and its faults' causes. Written back for the plant's own
    sheet, the board homes and holds true again."""
    machine = type("Reflash", (TruthMachine,), {"fidelity": "reduced"})()
    try:
        machine.start(food="grape", sheet=plant)
        machine.reflash(sheet=registers)
        assert machine.spoon.status().faults == fault and machine.monitor.misdescribed
        machine.set_depth(0.9 * machine.spoon.depth_limit, None)
        machine.command("close")
        machine.spoon.clear_faults()
        machine.reflash(sheet=None)
        assert not machine.monitor.misdescribed
        machine.spoon.set_depth(3e-3)
        assert_holding_at(machine.spoon, machine.board, 3e-3)
    finally:
        machine.teardown()


@pytest.mark.parametrize("off", [0.12, 0.14, 0.18, 0.20])
def test_homing_after_a_power_cut_mid_close_is_true_within_half_the_rest_bound(off):
    """Power cut during close() for ``off`` s: the rotor is still spinning down when the
    board boots and homes. The slack baseline's mean then carried the rotor's deceleration
    (``m a``) into the estimate's zero: 64, 30, 27 and -20 um of home at these cuts, which
    with a grip's own stretch error breached the 50 um bound. Taking the acceleration out
    leaves at most 17 um here (-23..+17 um over 96 cuts of 20-480 ms: SPEC.md); the
    bound is half the rest bound, the other half a grip's stretch."""
    board, monitor = board_with_monitor(food=None)
    sim = board.simulator
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        spoon.close()
        sim.power_off()
        board.step(off)
        sim.power_on()
        spoon.wait_ready()
        assert abs(pull_belief_error(sim)) <= BELIEF_AT_REST / 2


def test_stop_while_gripping_keeps_the_grip_and_the_belief_true():
    """Found by the sequences on the reduced order: a stop while gripping a cheese switched
    the hold to position control, whose stretch comes from the sheet model alone; the
    cheese's 1.9 N more left the belief 73 um off the truth."""
    board, monitor = board_with_monitor(food="cheese")
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        assert spoon.close().contact
        spoon.stop()
        board.step(0.1)
        st = spoon.status()
        assert st.state is State.HOLDING and st.contact and st.grip_force > 0.3, st
        assert abs(pull_belief_error(board.simulator)) <= BELIEF_AT_REST
    assert monitor.worst_rest_error <= BELIEF_AT_REST


def test_homing_from_a_slack_string_finds_the_sheet():
    board, monitor = board_with_monitor()
    sim = board.simulator
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        spoon.set_depth(4e-3)
        sim.plant.string_offset -= 5e-3  # the pulley has paid out 5 mm past the sheet
        monitor.home_void = True
        spoon.home()
        assert abs(pull_belief_error(sim)) <= BELIEF_AT_REST
        spoon.set_depth(6e-3, speed=SAFE_SPEED)
        assert_holding_at(spoon, board, 6e-3)


@pytest.mark.parametrize("jam_at", [0.5e-3, 1.0e-3])
def test_homing_into_a_jam_ends_in_jam_never_ready(jam_at):
    board, monitor = board_with_monitor()
    sim = board.simulator
    sim.plant.load.jam_at = jam_at
    with hd.connect("sim:", board=board) as spoon:
        with pytest.raises(hd.DeviceFault) as err:
            spoon.wait_ready()
        assert err.value.names == ["JAM"]
        assert not sim.firmware.homed


def test_homing_with_a_broken_string_ends_in_string_slack():
    board, monitor = board_with_monitor()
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
    board, monitor = board_with_monitor()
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
        assert_holding_at(spoon, board, 7e-3)


def test_a_jam_is_gripped_and_the_next_move_is_true_once_it_is_gone():
    board, monitor = board_with_monitor()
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
        assert_holding_at(spoon, board, 7e-3)


#: the suite's 200 random sequences, in parts pytest-xdist spreads over both cores (as one
#: test they were the suite's critical path: 186 of its 317 s under load)
SEQUENCE_PARTS = 4


@pytest.mark.long
@pytest.mark.parametrize("part", range(SEQUENCE_PARTS))
def test_200_random_sequences_hold_to_the_truth(part):
    """200 random sequences of 30 commands and events each (hil_stubs.reports.truth_sequences),
    the plant's truth checked every tick, a quarter in each part; seeded (hypothesis seeds
    1000-1007, two batches of 25 a part), so the suite runs the same ones every time
    (``kirispoon report reliability`` draws 11 000 new ones). They check the firmware's
    1 kHz logic (homing, detectors, faults, recovery), not its 10 kHz behaviour, so they run
    on the reduced order: half the time (the named sequences and the regression tests above
    keep the default)."""
    # one process when pytest-xdist already runs the suite on both cores: two more would
    # starve the paced simulators the other worker's tests talk to in real time
    workers = 1 if os.environ.get("PYTEST_XDIST_WORKER") else 2
    per_part, batch = 200 // SEQUENCE_PARTS, 25
    r = run_sequences(per_part, batch=batch, workers=workers,
                      seed=1000 + part * (per_part // batch), progress=False,
                      fidelity="reduced")
    assert r["clean"], r["failures"][0]["reproduction"]
    assert r["complete"] >= per_part and r["steps"] >= per_part * STEPS, r


def test_the_random_sequences_draw_what_users_call():
    """The omitted speed and timeout (the defaults), the register map's whole speed range and
    console lines: 10 000 sequences drawn at 1-15 mm/s never tried the default speed."""
    from hypothesis import find
    from hil_stubs.reports.truth_sequences import SPEEDS, TIMEOUTS
    from protocol import params as regmap
    speed = regmap.lookup("speed_limit")
    assert find(SPEEDS, lambda v: v is None) is None
    assert find(SPEEDS, lambda v: v is not None and v >= speed.maximum) == speed.maximum
    assert find(SPEEDS, lambda v: v is not None and v <= speed.minimum) == speed.minimum
    assert find(TIMEOUTS, lambda t: t is None) is None
    # every paper sheet, and every register a user may write, the sheet's own included
    # (and all four at once, for another sheet or the plant's own)
    from hil_stubs.reports.truth_sequences import SHEETS, SHEET_REGISTERS, WRITABLE
    from firmware_model.sheet.kirigami import SHEETS as PAPER
    assert {find(SHEETS, lambda s, n=n: s == n) for n in PAPER} == set(PAPER)
    assert set(WRITABLE) == {par.name for par in regmap.PARAMS
                             if par.access is regmap.Access.RW}
    assert set(SHEET_REGISTERS) == {name for name in WRITABLE if name.startswith("sheet_")}


def test_a_grip_whose_string_breaks_names_the_break_not_the_stroke():
    """A grip held at a jam on sheet A; the string breaks and the grip reels in with
    nothing pulling back until the wound length passes the stroke: STRING_BREAK (the
    estimate far below the sheet's force there), not a STROKE_LIMIT the plant's pull does
    not have (truth sequences seed 9037)."""
    machine = type("BrokenGrip", (TruthMachine,), {"fidelity": "default"})()
    try:
        machine.start(food=None, sheet="A")
        machine.encoder_lost()
        machine.recover(depth=7.8125e-3)
        machine.jam(beyond=3.90625e-3)
        machine.edge_target(edge="depth_limit", offset=0.0, speed=None)
        assert machine.sim.firmware.mode is Mode.GRIP
        machine.string_break()
        machine.edge_target(edge="grip", offset=0.0, speed=None)
        assert machine.spoon.status().faults == Fault.STRING_BREAK
    finally:
        machine.teardown()


def test_a_failing_batch_goes_straight_to_one_shrunk_reproduction(monkeypatch):
    """A batch whose sequences fail reports the failure once, shrunk to its shortest steps,
    with hypothesis's blob to replay it."""
    def planted(self, *args, **kwargs):
        raise AssertionError("planted: home() never returns well")
    monkeypatch.setattr(hd.KiriSpoon, "home", planted)
    out = run_batch((20, 3, "reduced"))
    failure = out["failure"]
    assert failure is not None and failure.count("planted: home() never returns well") == 1
    assert "state.home()" in failure and "@reproduce_failure" in failure
    # (the shrunk steps: the board started, then the rule that fails; nothing between)
    steps = [line for line in failure.splitlines() if line.startswith("state.")
             and "link_alive" not in line and "teardown" not in line]
    assert len(steps) == 2 and steps[0].startswith("state.start("), steps
