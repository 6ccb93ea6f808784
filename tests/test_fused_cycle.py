"""The fused default-fidelity cycle against its reference, the per-part path: bit for bit."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings, strategies as st

import protocol as p
from firmware_model.sim import fused_cycle
from firmware_model.plant import (FOODS, CurrentSense, Encoder, Fidelity, Plant,
                                  SheetLoad)
from firmware_model.scene_runner import run_scene
from firmware_model.scenes import SCENES
from firmware_model.sim.simulator import Simulator


def _snapshot(sim: Simulator) -> tuple:
    """Everything either path writes: every part's hot record (what the fused cycle carries),
    and what the depth task writes beside them (state, plan, estimates, the link's queue)."""
    fw = sim.firmware
    tr, cl = fw.depth_loop.trajectory, fw.current_loop
    records = (sim.plant.hot(), sim.plant.encoder.hot(), fw.hot(), fw.encoder.hot(),
               fw.observer.hot(), fw.momentum.hot(), cl.hot(), cl.thermal.hot())
    return records + (sim.cycle, fw.state, fw.mode, fw.i_ref, fw.dx_meas, fw.tension_est,
                      fw.contact, fw.faults.latched, fw.encoder.home_offset, tr.x, tr.v, tr.a,
                      tr.target, fw.depth_loop.integrator, tuple(sim.from_board))


@pytest.mark.parametrize("name", sorted(SCENES))
def test_every_scene_is_bit_identical_both_ways(scene_results, name):
    fused = scene_results[name]
    reference = run_scene(name, fused=False)
    assert fused.cycles == reference.cycles
    assert fused.metrics == reference.metrics
    a, b = fused.trace.arrays(), reference.trace.arrays()
    for key in a:
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)


_COMMANDS = st.sampled_from([
    lambda seq: p.SetDepth(seq, 6e-3, 0.0), lambda seq: p.SetDepth(seq, 11e-3, 0.05),
    lambda seq: p.SetDisplacement(seq, 2e-3, 0.0), p.Open, p.Close, p.Stop, p.Disable,
    p.Heartbeat, p.ClearFaults, p.Home, p.Reboot, p.RequestStatus,
    lambda seq: p.SetParam(seq, p.params.BY_NAME["current_limit"].id, 0.4),
    lambda seq: p.SetParam(seq, p.params.BY_NAME["telemetry_rate"].id, 1000.0),
])


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(script=st.lists(st.tuples(_COMMANDS, st.integers(1, 900),
                                 st.sampled_from(["none", "sag", "hot", "jam", "break"])),
                       min_size=1, max_size=8),
       food=st.sampled_from([None, "grape", "almond"]), noisy=st.booleans())
@example(script=[(lambda seq: p.SetDepth(seq, 6e-3, 0.0), 799, "none"),  # homing into a jam:
                 (lambda seq: p.SetDepth(seq, 11e-3, 0.05), 375, "none"),  # a sample past the
                 (p.Home, 306, "jam")], food=None, noisy=False)  # stroke crashed homing once
@example(script=[(p.Reboot, 10, "none")], food=None, noisy=False)  # BOOT cycles read sensors
def test_random_scripts_are_bit_identical_both_ways(script, food, noisy):
    """Commands, odd step sizes, a sagging supply, a hot winding (thermal foldback and
    OVERTEMP run through the parts' methods), a jam and a string break, on both paths side by side, with
    ideal or noisy sensors."""
    sims = [Simulator(plant=Plant(food=FOODS[food] if food else None,
                                  fidelity=Fidelity(sensor_noise=noisy),
                                  encoder=Encoder(noise_counts=0.05, seed=3),
                                  current_sense=CurrentSense(noise=3e-3, offset=2e-3, seed=4)),
                      fused=fused)
            for fused in (True, False)]
    for sim in sims:
        sim.run_until(lambda s: s.firmware.state is p.State.READY, 5.0)
    assert fused_cycle.eligible(sims[0])
    for seq, (command, cycles, event) in enumerate(script, start=1):
        for sim in sims:
            sim.host_send(p.encode(command(seq & 0xFF)))
            if event == "sag":
                sim.plant.hbridge.sag = 1.0
            elif event == "hot":
                sim.firmware.current_loop.thermal.rise = 74.99
            elif event == "jam":
                sim.plant.load.jam_at = 3e-3
            elif event == "break":
                sim.plant.string.broken = True
            sim.step(cycles)
        assert _snapshot(sims[0]) == _snapshot(sims[1])


@pytest.mark.parametrize("name, fid", [("step-depth", Fidelity(substeps=3)),
                                       ("grasp-almond", Fidelity(substeps=3)),
                                       ("step-depth", Fidelity(sensor_noise=True)),
                                       ("grasp-grape", Fidelity(sensor_noise=True)),
                                       ("boot-slack", Fidelity(sensor_noise=True))])
def test_substeps_and_noisy_sensors_are_bit_identical_both_ways(name, fid):
    """The fused cycle also runs the plant in substeps (the report's reference uses 10), and
    reads noisy sensors once a cycle, as the parts do: the same seeded draws in the same
    order (an overcurrent or BOOT cycle handed to the parts takes the reading with it)."""
    a, b = run_scene(name, fidelity=fid), run_scene(name, fidelity=fid, fused=False)
    assert a.metrics == b.metrics
    for key, values in a.trace.arrays().items():
        np.testing.assert_array_equal(values, b.trace.arrays()[key], err_msg=key)


@pytest.mark.parametrize("fidelity", [Fidelity(electrical="quasi_static"),
                                      Fidelity(string="rigid")])
def test_other_fidelities_take_the_per_part_path(fidelity):
    plant = Plant(fidelity=fidelity, encoder=Encoder(noise_counts=0.05),
                  current_sense=CurrentSense(noise=3e-3))
    assert not fused_cycle.eligible(Simulator(plant=plant))


def test_a_lost_encoder_hands_over_to_the_parts_a_broken_string_does_not():
    """A broken string is the slack string's arithmetic (the fused cycle runs it: the
    truth sequences spent 60 % of their time there); a lost encoder freezes the counter,
    which only the part models."""
    sim = Simulator(plant=Plant(load=SheetLoad()))
    assert fused_cycle.eligible(sim)
    sim.plant.string.broken = True
    assert fused_cycle.eligible(sim)
    sim.plant.string.broken = False
    sim.plant.encoder.lost = True
    assert not fused_cycle.eligible(sim)


@pytest.mark.parametrize("path", ["parts", "fused", "reduced"])
def test_a_step_until_sent_stops_at_the_first_tick_the_board_sent_something(path):
    """``Simulator.step(until_sent=True)``, the link's wait for a reply, on each of the
    three paths: it stops at the first depth tick at which the board has queued a frame for
    the host, the tick a twin stepped one tick at a time first shows one, and leaves every
    part as that twin has it."""
    def board() -> Simulator:
        fidelity = Fidelity(rate="depth") if path == "reduced" else Fidelity()
        sim = Simulator(plant=Plant(load=SheetLoad(), fidelity=fidelity),
                        fused=path != "parts")
        sim.step(2 * sim.config.pwm_rate)  # (booted and homed: READY)
        sim.host_receive()
        sim.host_send(p.encode(p.RequestStatus(7)))
        return sim
    stopped, twin = board(), board()
    decim = stopped.config.decimation
    start = stopped.cycle
    stopped.step(100 * decim, until_sent=True)
    while not twin.from_board:
        twin.step(decim)
    assert stopped.from_board and stopped.cycle % decim == 0
    assert start < stopped.cycle < start + 100 * decim
    assert _snapshot(stopped) == _snapshot(twin)
    stopped.step(10 * decim)  # (and without it, the step runs its whole length)
    assert stopped.cycle == twin.cycle + 10 * decim
