"""The KiriSpoon API on the embedded simulator (virtual time): calls, errors, telemetry."""
from __future__ import annotations

import math

import pytest

import host_driver as hd
import protocol as p
from firmware_model.sim.truth import true_pull
from host_driver.client import BEATS_PER_WATCHDOG
from protocol import params as regmap


@pytest.fixture
def spoon():
    with hd.connect("sim:") as s:
        s.wait_ready()
        yield s


def test_connect_identifies_and_reads_the_depth_limit(spoon):
    assert spoon.info.protocol_version == p.PROTOCOL_VERSION and spoon.info.sheet == "E"
    assert 0.01 < spoon.depth_limit < 0.0134


@pytest.mark.parametrize("name, value", [("sheet_ly0", 40e-3), ("sheet_lx0", 12e-3)])
def test_the_cached_limits_follow_a_sheet_write_and_load_defaults(spoon, name, value):
    """Writing the sheet's size moves the board's stroke and depth limits: the client's copy
    follows, so it neither refuses a depth the board takes nor passes one it refuses. (The
    write voids the home, found on the old sheet: the board, not the client, refuses the
    move, NOT_HOMED.)"""
    before = spoon.depth_limit, spoon.stroke_limit
    spoon.set_param(name, value)
    board = spoon.get_param("depth_limit"), spoon.get_param("stroke_limit")
    assert (spoon.depth_limit, spoon.stroke_limit) == board != before
    with pytest.raises(hd.CommandRejected) as exc:
        spoon.set_depth(spoon.depth_limit * 0.99, timeout=6.0)
    assert exc.value.reason is hd.NackReason.NOT_HOMED
    spoon.load_defaults()
    assert (spoon.depth_limit, spoon.stroke_limit) == before


def test_set_depth_reaches_the_target(spoon):
    st = spoon.set_depth(6e-3)
    assert st.state is hd.State.HOLDING
    assert st.depth == pytest.approx(6e-3, abs=30e-6)
    assert str(st).startswith("HOLDING faults=NONE")


@pytest.mark.parametrize("bad", [math.nan, math.inf, -1e-3, 0.02, "5", None, True])
def test_bad_depth_is_a_named_error_and_sends_nothing(spoon, bad):
    sent = []
    original = spoon.link.send
    spoon.link.send = lambda m: (sent.append(m), original(m))
    with pytest.raises(hd.InvalidArgument) as exc:
        spoon.set_depth(bad)
    assert isinstance(exc.value, hd.KiriSpoonError) and isinstance(exc.value, ValueError)
    assert not [m for m in sent if not isinstance(m, p.Heartbeat)]


def test_open_close_and_grasp_on_a_grape():
    with hd.connect("sim:?food=grape") as s:
        s.wait_ready()
        assert s.open().depth == pytest.approx(regmap.lookup("open_depth").default, abs=0.1e-3)
        st = s.close()
        assert st.contact and st.active_limit is hd.ActiveLimit.GRIP
        squeeze = s.link.board.simulator.plant.state.squeeze
        assert 0 < squeeze <= 1.1 * regmap.lookup("grip_force").default


def test_a_grip_the_tension_limit_holds_short_names_the_tension_limit():
    # grip_force 3 N on a grape asks for more tension than the factory 4 N limit: the grip
    # holds what the limit allows, and says so; the board's grip is the plant's squeeze
    with hd.connect("sim:?food=grape") as s:
        s.wait_ready()
        s.set_param("grip_force", 3.0)
        st = s.close()
        squeeze = s.link.board.simulator.plant.state.squeeze
        assert st.contact and st.active_limit is hd.ActiveLimit.TENSION
        assert squeeze < 2.0 and st.grip_force == pytest.approx(squeeze, abs=0.1)
        s.set_param("grip_force", 0.6)
        assert s.close().active_limit is hd.ActiveLimit.GRIP


def test_parameters_round_trip_and_validate(spoon):
    assert spoon.set_param("grip_force", 0.4) == pytest.approx(0.4)
    assert spoon.get_param("grip_force") == pytest.approx(0.4)
    with pytest.raises(hd.InvalidArgument, match="hard"):
        spoon.set_param("tension_hard_limit", 10.0)
    with pytest.raises(hd.InvalidArgument, match="outside"):
        spoon.set_param("current_limit", 3.0)
    with pytest.raises(hd.InvalidArgument, match="no parameter"):
        spoon.get_param("warp_drive")


@pytest.mark.parametrize("name", [q.name for q in regmap.PARAMS
                                  if q.access is regmap.Access.RW and q.kind is regmap.Kind.FLOAT])
def test_every_register_takes_its_documented_bounds(spoon, name):
    """The register map's minimum and maximum, written as documented, are taken: the wire
    carries float32, and float32(1.2) is 1.2000000477, which the board refused for
    ``current_limit`` (OUT_OF_RANGE) until a bound as the wire rounds it became the bound."""
    par = spoon.describe_param(name)  # (a preset depth's: the board's depth limit)
    restore = spoon.get_param(name)
    assert par.maximum == (spoon.depth_limit if par.bound else regmap.lookup(name).maximum)
    for bound in (par.minimum, par.maximum):
        assert spoon.set_param(name, bound) == pytest.approx(bound, rel=1e-6)
        assert spoon.link.board.simulator.firmware.store.get(name) == pytest.approx(
            bound, rel=1e-7)
    spoon.set_param(name, restore)


@pytest.mark.parametrize("name", ["open_depth", "close_depth"])
def test_a_preset_depth_past_the_depth_limit_is_refused_naming_it(spoon, name):
    """``open_depth`` 25 mm (inside the map's 50 mm) made ``open()`` raise the sheet model's
    domain error out of the simulated firmware: a preset past the depth limit in force is
    refused at the driver naming that limit, and by the board (for any client) as
    OUT_OF_RANGE, nothing applied."""
    fw = spoon.link.board.simulator.firmware
    before = fw.store.get(name)
    over = spoon.depth_limit + 1e-4
    with pytest.raises(hd.InvalidArgument, match="depth_limit of 12.355 mm"):
        spoon.set_param(name, over)
    with pytest.raises(hd.CommandRejected) as exc:  # (past the driver's own check)
        spoon._request(lambda seq: p.SetParam(seq, regmap.lookup(name).id, over), name,
                       p.ParamValue)
    assert exc.value.reason is hd.NackReason.OUT_OF_RANGE
    assert fw.store.get(name) == before


def test_open_is_refused_by_name_when_a_later_limit_leaves_its_depth_out_of_reach(spoon):
    """A tension limit lowered under what the sheet needs at ``open_depth`` takes the depth
    limit below it: ``open()`` is refused naming the limit, the board stays where it is."""
    spoon.set_param("open_depth", 10e-3)
    spoon.set_param("tension_limit", 1.0)
    assert spoon.depth_limit < 10e-3
    with pytest.raises(hd.CommandRejected, match="open_depth is past the depth_limit") as exc:
        spoon.open()
    assert exc.value.reason is hd.NackReason.OUT_OF_RANGE
    assert spoon.status().state is hd.State.READY


def test_faults_surface_as_named_device_faults(spoon):
    spoon.set_depth(8e-3)
    spoon.link.board.simulator.plant.string.broken = True
    spoon.link.step(0.1)
    st = spoon.status()
    assert st.state is hd.State.FAULT and "STRING_BREAK" in str(st.faults)
    with pytest.raises(hd.CommandRejected) as exc:
        spoon.set_depth(4e-3)
    assert exc.value.reason is hd.NackReason.FAULTED and "FAULTED" in str(exc.value)


def test_watchdog_is_fed_while_connected(spoon):
    spoon.link.step(3.0)  # three seconds of board time with only the driver's heartbeats
    assert "WATCHDOG" not in str(spoon.status().faults)


@pytest.mark.parametrize("timeout", [regmap.BY_NAME["watchdog_timeout"].minimum, 0.08, 0.3])
def test_the_heartbeat_keeps_a_short_watchdog_fed(timeout):
    """A watchdog_timeout under the driver's 0.1 s heartbeat (its floor included) latched
    WATCHDOG under a connected, idle driver: the driver beats BEATS_PER_WATCHDOG times in
    whatever timeout the board holds, read at connect and after each write."""
    with hd.connect("sim:") as spoon:
        spoon.wait_ready()
        board = spoon.link.board
        assert spoon.set_param("watchdog_timeout", timeout) == pytest.approx(timeout)
        assert spoon.beat_period == pytest.approx(
            min(spoon.heartbeat_period, timeout / BEATS_PER_WATCHDOG))
        spoon.link.step(2.0)
        assert spoon.status().faults == hd.Fault.NONE
    with hd.connect("sim:", board=board) as again:  # a new driver reads the board's
        assert again.watchdog_timeout == pytest.approx(timeout)
        again.link.step(1.0)
        assert again.status().faults == hd.Fault.NONE


def test_telemetry_iterator_has_no_gaps(spoon):
    samples = []
    for sample in spoon.telemetry(rate=1000):
        samples.append(sample)
        if len(samples) == 500:
            break
    spoon.set_telemetry_rate(0)
    assert [s.gap for s in samples] == [0] * 500
    assert samples[-1].time - samples[0].time == pytest.approx(0.499, abs=2e-3)


def test_telemetry_rate_is_validated(spoon):
    for bad in (-1, 1001, 2.5, "10"):
        with pytest.raises(hd.InvalidArgument):
            spoon.set_telemetry_rate(bad)


def test_reboot_and_reconnect_keep_working(spoon):
    info = spoon.reboot()
    assert info.node_id == 1
    spoon.wait_ready()
    assert spoon.reconnect().protocol_version == p.PROTOCOL_VERSION
    assert spoon.status().homed


def test_disconnected_calls_raise_not_connected():
    s = hd.connect("sim:")
    s.disconnect()
    with pytest.raises(hd.NotConnected):
        s.status()


@pytest.mark.parametrize("seconds, cycles", [(0.10003, 1000), (1e-5, 0), (0.0, 0),
                                             (6e-5, 1), (0.0123456, 123)])
def test_stepping_simulated_time_ends_for_any_duration(seconds, cycles):
    """``link.step`` rounds to the board's nearest whole cycle (0.1 ms): a remainder under
    half a cycle once rounded to no cycle at all and the loop never ended."""
    with hd.connect("sim:", fidelity="reduced") as spoon:
        board = spoon.link.board
        start = board.simulator.cycle
        spoon.link.step(seconds)
        assert board.simulator.cycle - start == cycles


def test_a_wait_ends_at_a_timeout_that_is_no_whole_number_of_cycles():
    with hd.connect("sim:", fidelity="reduced") as spoon:
        board = spoon.link.board
        start = board.simulator.cycle
        assert spoon.link.wait(lambda: False, 0.01234) is False
        assert board.simulator.cycle - start == 123
        assert spoon.link.wait(lambda: False, 3e-5) is False  # (under half a cycle: none)
        assert board.simulator.cycle - start == 123


@pytest.mark.parametrize("bad", [-1e-3, math.nan, math.inf, "0.1", None])
def test_a_step_of_no_duration_is_a_named_error(bad):
    with hd.connect("sim:", fidelity="reduced") as spoon:
        with pytest.raises(hd.InvalidArgument):
            spoon.link.step(bad)


def test_the_motion_builders_are_pure_and_check_what_they_build():
    """``make_set_depth`` / ``make_set_displacement`` build the message a call sends, with
    no link: the bytes on the wire, and the named errors before anything is sent."""
    from host_driver.commands import (DEFAULT_MOTION_TIMEOUT, make_set_depth,
                                      make_set_displacement, motion_timeout)
    msg = make_set_depth(7, 8e-3, 12e-3)
    assert msg == p.SetDepth(7, 8e-3, 0.0)  # (no speed: 0, the board's speed_limit)
    assert p.encode(msg) == p.encode(p.SetDepth(7, 8e-3, 0.0))
    assert make_set_displacement(3, 1e-3, 13e-3, speed=0.02) == \
        p.SetDisplacement(3, 1e-3, 0.02)
    for bad, match in [((7, 13e-3, 12e-3), "outside"), ((7, math.nan, 12e-3), "finite"),
                       ((7, "8", 12e-3), "real number in metres")]:
        with pytest.raises(hd.InvalidArgument, match=match):
            make_set_depth(*bad)
    with pytest.raises(hd.InvalidArgument, match="outside"):
        make_set_displacement(1, 1e-3, 13e-3, speed=1.0)  # (past the register map's 0.25)
    with pytest.raises(hd.InvalidArgument, match="real number in s"):
        motion_timeout("1")
    assert motion_timeout(None) == DEFAULT_MOTION_TIMEOUT


def test_a_move_slower_than_its_timeout_is_a_move_timeout_not_a_link_timeout():
    """A move the speed limit holds past the call's timeout raises :class:`MoveTimeout`
    with the last status, naming the limit, and the plant stands where that status says
    (the link was fine all along; it once raised ``LinkTimeout``)."""
    with hd.connect("sim:", fidelity="reduced") as spoon:
        spoon.wait_ready()
        with pytest.raises(hd.MoveTimeout, match="SPEED") as caught:
            spoon.set_depth(8e-3, speed=1e-3, timeout=1.0)
        assert not isinstance(caught.value, hd.LinkTimeout)
        st = caught.value.status
        assert st.state is hd.State.MOVING and st.active_limit is hd.ActiveLimit.SPEED
        sim = spoon.link.board.simulator
        assert st.depth == pytest.approx(sim.firmware.depth_at(true_pull(sim.plant)),
                                         abs=0.1e-3)


def test_the_depth_limit_follows_the_tension_limit_and_close_holds_there():
    """A ``tension_limit`` below what the sheet needs at the close depth (2.2 N at the
    11 mm preset) kept ``close()`` MOVING at the cap for good: the depth limit is where the
    limits in force can pull the sheet (its force ``reach_margin`` under the tension a
    move can hold), read back by the driver after the write, and ``close()`` holds there,
    truly."""
    with hd.connect("sim:", fidelity="reduced") as spoon:
        spoon.wait_ready()
        factory = spoon.depth_limit
        spoon.set_param("tension_limit", 1.0)
        fw = spoon.link.board.simulator.firmware
        assert spoon.depth_limit == pytest.approx(fw.depth_limit, rel=1e-6)
        assert spoon.depth_limit < factory
        # (1 N + the friction's pull, less the friction moving in, less the margin)
        assert fw.feedforward.sheet_force(fw.reach_limit) == pytest.approx(0.8, abs=1e-6)
        st = spoon.close(timeout=2.0)
        assert st.state is hd.State.HOLDING and not st.faults, st
        sim = spoon.link.board.simulator
        assert st.depth == pytest.approx(spoon.depth_limit, abs=25e-6)
        assert abs(fw.dx_meas - true_pull(sim.plant)) <= 50e-6
        with pytest.raises(hd.InvalidArgument, match="depth"):
            spoon.set_depth(factory)
        spoon.set_param("tension_limit", 4.0)
        assert spoon.depth_limit == pytest.approx(factory, rel=1e-6)
