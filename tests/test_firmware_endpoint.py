"""The board's endpoint: nacks, bad frames, retries, hard limits, persistence."""
from __future__ import annotations

import math

import pytest

import protocol as p
from firmware_model.firmware.param_store import SLOT_SIZE, Flash, ParamStore, encode_image
from firmware_model.sim.simulator import Simulator
from protocol import params as regmap


class Host:
    """A minimal in-test host on the simulator's serial link (real frames, simulated time)."""

    def __init__(self, sim: Simulator):
        self.sim = sim
        self.deframer = p.Deframer()
        self.seq = 0

    def request(self, cls, *args, seq=None, raw: bytes | None = None):
        if seq is None:
            self.seq = self.seq % 255 + 1
            seq = self.seq
        self.sim.host_send(raw if raw is not None else p.encode(cls(seq, *args)))
        replies = []
        for _ in range(20):
            self.sim.run_for(1e-3)
            for chunk in self.sim.host_receive():
                replies += [m for m in self.deframer.feed(chunk) if isinstance(m, p.Message)]
            mine = [m for m in replies if getattr(m, "seq", None) == seq and
                    isinstance(m, (p.Ack, p.Nack, p.ParamValue, p.IdentifyReply))]
            if mine:
                return mine[0]
        return None


@pytest.fixture
def sim():
    s = Simulator()
    s.run_until(lambda x: x.firmware.state is p.State.READY, 3.0)
    return s


def test_motion_before_homing_is_nacked_not_homed():
    s = Simulator()
    s.run_for(0.05)
    assert s.firmware.state is p.State.HOMING
    reply = Host(s).request(p.SetDepth, 0.005, 0.0)
    assert reply == p.Nack(1, p.SetDepth.ID, p.NackReason.NOT_HOMED)


def test_out_of_range_depth_is_nacked_and_changes_nothing(sim):
    h = Host(sim)
    before = sim.firmware.depth_loop.trajectory.target
    reply = h.request(p.SetDepth, sim.firmware.depth_limit + 1e-4, 0.0)
    assert isinstance(reply, p.Nack) and reply.reason is p.NackReason.OUT_OF_RANGE
    assert sim.firmware.state is p.State.READY
    assert sim.firmware.depth_loop.trajectory.target == before


def test_nan_on_the_wire_is_nacked_invalid_value(sim):
    import struct
    payload = struct.pack("<BfH", 9, math.nan, 0)
    reply = Host(sim).request(None, seq=9, raw=p.encode_raw(p.SetDepth.ID, payload))
    assert reply == p.Nack(9, p.SetDepth.ID, p.NackReason.INVALID_VALUE)
    assert sim.firmware.state is p.State.READY


def test_hard_limits_are_never_writable(sim):
    h = Host(sim)
    for name in ("tension_hard_limit", "current_hard_limit", "stroke_hard_fraction"):
        pid = regmap.lookup(name).id
        reply = h.request(p.SetParam, pid, 50.0)
        assert isinstance(reply, p.Nack) and reply.reason is p.NackReason.HARD_LIMIT
        assert sim.firmware.store.values[pid] == regmap.lookup(name).default
    reply = h.request(p.SetParam, regmap.lookup("current_limit").id, 5.0)
    assert reply.reason is p.NackReason.OUT_OF_RANGE
    assert sim.firmware.current_limit() <= regmap.lookup("current_hard_limit").default


def test_read_only_and_unknown_params(sim):
    h = Host(sim)
    assert h.request(p.SetParam, regmap.lookup("uptime").id, 1.0).reason is \
        p.NackReason.READ_ONLY
    assert h.request(p.GetParam, 0x7777).reason is p.NackReason.UNKNOWN_PARAM
    assert h.request(p.GetParam, regmap.lookup("grip_force").id).value == \
        pytest.approx(regmap.lookup("grip_force").default)


def test_version_mismatch_gets_a_clear_nack(sim):
    h = Host(sim)
    assert h.request(p.Identify, 7) == p.Nack(1, p.Identify.ID, p.NackReason.BAD_VERSION)
    frame = p.encode(p.Home(42), version=9)
    assert h.request(None, seq=42, raw=frame) == p.Nack(42, p.Home.ID, p.NackReason.BAD_VERSION)
    assert sim.firmware.state is p.State.READY


def test_garbage_and_corrupt_frames_change_nothing(sim):
    h = Host(sim)
    state = (sim.firmware.state, dict(sim.firmware.store.values))
    good = bytearray(p.encode(p.SetDepth(5, 0.006, 0.0)))
    good[3] ^= 0x10  # corrupt one bit: the CRC catches it
    sim.host_send(b"\x01\x02garbage\x00" + bytes(good) + bytes(range(1, 200)) + b"\x00")
    sim.run_for(0.01)
    assert sim.firmware.state is state[0]
    counters = {regmap.BY_NAME[n].id for n in ("rx_frames", "rx_errors", "uptime")}
    assert {k: v for k, v in sim.firmware.store.values.items() if k not in counters} == \
        {k: v for k, v in state[1].items() if k not in counters}  # no parameter moved
    assert sim.endpoint.rx_errors >= 3
    assert h.request(p.Identify, p.PROTOCOL_VERSION).node_id == 1  # still answers


@pytest.mark.pure_modules
def test_a_retried_command_executes_once(sim):
    h = Host(sim)
    first = h.request(p.SetParam, regmap.lookup("grip_force").id, 0.4, seq=77)
    executed = sim.endpoint.rx_frames
    calls = []
    original = sim.endpoint._execute
    sim.endpoint._execute = lambda m: (calls.append(m), original(m))
    again = h.request(p.SetParam, regmap.lookup("grip_force").id, 0.4, seq=77)
    assert again == first and calls == [] and sim.endpoint.rx_frames == executed + 1


def test_clear_faults_refuses_while_the_cause_is_present(sim):
    sim.plant.hbridge.sag = 2.0  # supply at 4 V, below the 4.5 V threshold
    sim.run_for(0.02)
    assert p.Fault.UNDERVOLTAGE in sim.firmware.faults.latched
    h = Host(sim)
    assert h.request(p.ClearFaults).reason is p.NackReason.CAUSE_PRESENT
    sim.plant.hbridge.sag = 0.0
    sim.run_for(0.01)
    assert isinstance(h.request(p.ClearFaults), p.Ack)
    assert sim.firmware.faults.latched == p.Fault.NONE


def test_params_survive_a_power_cycle(tmp_path):
    flash_file = tmp_path / "flash.bin"
    s = Simulator(flash=Flash(flash_file))
    s.run_until(lambda x: x.firmware.state is p.State.READY, 3.0)
    h = Host(s)
    assert h.request(p.SetParam, regmap.lookup("open_depth").id, 4.5e-3).value == \
        pytest.approx(4.5e-3)
    assert isinstance(h.request(p.SaveParams), p.Ack)
    s2 = Simulator(flash=Flash(flash_file))  # a new process reading the same flash file
    assert s2.firmware.p("open_depth") == pytest.approx(4.5e-3)
    assert p.Fault.PARAMS_CORRUPT not in s2.firmware.faults.latched


def test_power_loss_at_every_byte_of_a_save_leaves_a_bootable_image():
    store = ParamStore(Flash())
    store.boot()
    store.values[regmap.lookup("grip_force").id] = 0.3
    store.save()
    image_len = len(encode_image({q.id: 0.0 for q in regmap.PARAMS
                                  if q.access is regmap.Access.RW}, 1))
    for cut in range(0, image_len + 1):
        flash = Flash(data=bytearray(store.flash.data))
        trial = ParamStore(flash)
        assert trial.boot()
        trial.values[regmap.lookup("grip_force").id] = 0.9
        trial.save(stop_after=cut)
        after = ParamStore(flash)
        assert after.boot(), cut  # bootable, never corrupt
        assert after.get("grip_force") in (pytest.approx(0.3), pytest.approx(0.9)), cut
        if cut >= image_len:
            assert after.get("grip_force") == pytest.approx(0.9)
    assert image_len < SLOT_SIZE + 1


def test_corrupt_image_means_defaults_plus_params_corrupt():
    flash = Flash()
    store = ParamStore(flash)
    store.boot()
    store.values[regmap.lookup("grip_force").id] = 0.3
    store.save()
    flash.data[10] ^= 0xFF  # flip a byte inside the only image
    s = Simulator(flash=flash)
    assert p.Fault.PARAMS_CORRUPT in s.firmware.faults.latched
    assert s.firmware.p("grip_force") == regmap.lookup("grip_force").default
    s.run_until(lambda x: x.firmware.homed, 3.0)
    assert s.firmware.state is not p.State.FAULT  # a warning: it still homes and moves


def test_a_hold_reports_the_strings_tension_not_the_braking_current():
    """Opening fast from a grip into a shallow hold: the rotor brakes into it, and the
    current then is braking, not tension. HOLDING comes once it is at rest, and the status
    reads the string's tension there (the plant's, to 30 mN)."""
    from firmware_model.plant import FOODS, Plant

    s = Simulator(plant=Plant(food=FOODS["grape"]))
    s.run_until(lambda x: x.firmware.state is p.State.READY, 3.0)
    host = Host(s)
    assert isinstance(host.request(p.Open), p.Ack)
    s.run_for(0.1)
    assert isinstance(host.request(p.Close), p.Ack)
    for _ in range(15):  # closing at close_speed until the grip takes hold
        if s.run_until(lambda x: x.firmware.contact, 0.1):
            break
        s.host_send(p.encode(p.Heartbeat(0)))  # keep the watchdog fed
    assert s.firmware.contact
    s.run_for(0.1)
    assert isinstance(host.request(p.SetDepth, 2e-3, 0.0), p.Ack)
    assert s.run_until(lambda x: x.firmware.state is p.State.HOLDING, 0.5)
    fw, truth = s.firmware, s.plant.state.tension
    assert abs(fw.encoder.pulley_speed) < fw.detectors.config.rest_speed  # arrived at rest
    assert fw.reported_tension == pytest.approx(truth, abs=0.03)


def test_moving_tension_follows_the_string_through_starts_and_stops():
    """While moving, the status tension is the model less the momentum observer's residual:
    it sees the rotor's real acceleration (the planned one, through a low-pass, was off by
    0.4 N at the median and 1.1 N at p90 over these moves)."""
    import numpy as np

    s = Simulator()
    s.run_until(lambda x: x.firmware.state is p.State.READY, 3.0)
    fw, errors = s.firmware, []
    for seq, depth in enumerate((8e-3, 2e-3, 6e-3, 10e-3, 3e-3), start=1):
        s.host_send(p.encode(p.SetDepth(seq, depth, 0.0)))
        for _ in range(200):
            s.run_for(1e-3)
            if fw.state is p.State.MOVING:
                errors.append(abs(fw.reported_tension - s.plant.state.tension))
    assert len(errors) > 300
    assert np.median(errors) < 0.12 and np.percentile(errors, 90) < 0.4


def test_the_motor_never_pulls_more_than_static_friction_leaves_room_for(sim):
    """Standing still, the same motor pull leaves the string anywhere in pull +- friction
    (0.6 N): after an overshoot backdrives the rotor, friction turns round and adds to the
    tension. So the pull stops at hard limit - friction, whatever tension is asked for."""
    from firmware_model.firmware.grip import static_pull
    from firmware_model.firmware.motion import tension_current_cap
    fw = sim.firmware
    hard, ff = regmap.lookup("tension_hard_limit").default, fw.config.friction_force
    assert static_pull(fw, 1.0) == pytest.approx(1.0 + ff)  # far from the limit: as asked
    assert static_pull(fw, hard) + ff <= hard  # at the limit: room for reversed friction
    fw.store.values[regmap.BY_NAME["tension_limit"].id] = hard
    fw.apply_params()
    assert tension_current_cap(fw) * fw.config.force_per_amp + ff <= hard + 1e-12
