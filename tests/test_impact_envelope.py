"""The impact envelope's promise at every tension limit, on every sheet: a pull into a rigid
jam anywhere it can reach is met inside the hard limit (the monitor) and gripped, its impact
read clear of the jam test's level (1.5 times the limit, or the sheet's force), never
latched JAM."""
from __future__ import annotations

from hypothesis import assume, example, given, settings, target
from hypothesis import strategies as st

import host_driver as hd
from firmware_model.firmware.detector_registry import Detector
from hil_stubs.reports.truth_sequences import board_with_monitor
from protocol import params as regmap

TENSION_LIMIT = regmap.lookup("tension_limit")


@settings(max_examples=25, deadline=None)
@given(sheet=st.sampled_from("ABCDE"),
       limit=st.floats(TENSION_LIMIT.minimum, TENSION_LIMIT.maximum),
       where=st.floats(0.05, 0.95))
# (found by this test: at the top of tension_limit's range the grip wanted 4.53 N, more
# than its pull can reach under the hard limit, and the PLL, taking that as the load on a
# relaxed 3.2 N pull, read the held rotor creeping out at 0.95 mm/s: MOVING for good)
@example(sheet="E", limit=5.0, where=0.9375)
# (campaign 170000's case, an impact at the hard limit's envelope under a 2.39 N limit,
# read at 0.90 of the level; and one that latched JAM)
@example(sheet="C", limit=2.39, where=0.95)
@example(sheet="E", limit=2.0, where=0.9)
# (a pull from rest under a 0.24 N limit, behind its plan, catching up into a jam 0.1 mm in)
@example(sheet="C", limit=0.23557353378740842, where=0.23557353378740842)
def test_a_rigid_jam_met_under_any_tension_limit_is_gripped_under_the_jam_level(
        sheet, limit, where):
    """``where``: the jam's place, as a share of the pull ``limit`` (N) lets the board reach."""
    board, monitor = board_with_monitor(fidelity="reduced", sheet=sheet)
    sim = board.simulator
    fw = sim.firmware
    # (the monitor's margins leave out a tick with a jam in the plant, which is no ordinary
    # use: the jam test's own statistic is read here, each tick, before the monitor's)
    jam_ratio = [0.0]
    check = board.on_tick
    assert check is not None

    def read_jam_test(sim_):
        jam_ratio[0] = max(jam_ratio[0], fw.detectors.ratios.get(Detector.JAM, 0.0))
        check(sim_)
    board.on_tick = read_jam_test
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        spoon.set_param("tension_limit", limit)
        reach = fw.reach_limit
        # (a limit under what the sheet needs to move at all reaches nothing to meet: the
        # move stalls MOVING, held by TENSION, as protocol/SPEC.md says)
        assume(reach > 0.2e-3)
        jam_at = sim.plant.load.jam_at = where * reach
        st_ = spoon.set_depth(spoon.depth_limit, timeout=60.0)
        sheet_force = fw.feedforward.sheet_force(jam_at)
        level = fw.detectors.jam.level(limit, sheet_force)
        assert st_.state is hd.State.HOLDING and not st_.faults, st_
        # (where the sheet's own force at the jam comes within the contact threshold of the
        # limit, the cap leaves the rotor no pull to press it with: held, not gripped)
        if sheet_force < limit - 2.0 * fw.contact_threshold:
            assert st_.contact, (st_, sheet_force)
    # what the jam test read of the impact stays clear of its level (the code before read
    # 0.90-0.91 of it under 2.39 N on sheet C, and latched JAM under 2.0 N on E and 1.5 N
    # on D: 1.09 and 1.12). (The true peak is the level's business only as far as the
    # plan's speed is the rotor's: a pull starting from rest under a 0.25 N limit
    # overshot the envelope's 3.3 mm/s at 4.6 mm/s into a jam 0.13 mm in, 1.01 N on a
    # 0.75 N level, which the estimate read at 0.77 of it.)
    target(jam_ratio[0], label="jam test's statistic / its level")
    assert jam_ratio[0] < 0.9, (jam_ratio[0], monitor.peak_tension, level)
