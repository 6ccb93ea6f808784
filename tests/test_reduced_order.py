"""The reduced-order fidelity: its tick's recurrences against the firmware's own parts, and
its scenes against the 10-substep reference run."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from hil_stubs.reports.bench_simulation import (REDUCED_TOLERANCE, closed_loop_error,
                                               reduced_bounds)
from firmware_model.firmware.config import BoardConfig
from firmware_model.firmware.encoder_decoder import EncoderDecoder
from firmware_model.firmware.tension_observer import MomentumObserver
from firmware_model.plant import FIDELITIES, FOODS, Fidelity, Plant, SheetLoad
from firmware_model.scene_runner import run_scene
from firmware_model.scenes import SCENES
from firmware_model.sim.reduced_cycle import TickConstants
from firmware_model.sim.reduced_plant import plant_tick
from firmware_model.sim.simulator import Simulator


@pytest.fixture(scope="module")
def tick():
    return TickConstants(Simulator())


@pytest.mark.parametrize("edges", [(), (3,), (1, 5, 10), (2, 2, 7)])
def test_the_pll_over_a_tick_is_the_firmwares_pll_ten_times(tick, edges):
    """The closed form (held acceleration, a count edge showing from the j-th reading) and
    ten calls of the firmware's own EncoderDecoder.update agree."""
    enc = EncoderDecoder(BoardConfig())
    enc.update(100, 0.0)  # (the first read only sets the counter: the count is 0)
    count0 = enc.extended_count
    enc.pos_est, enc.vel_est, accel = count0 + 0.3, 450.0, 2.5  # counts, counts/s, m/s^2
    pos0, vel0 = enc.pos_est, enc.vel_est
    for j in range(1, tick.n + 1):
        enc.update(100 + sum(1 for e in edges if e <= j), 0.0, accel)
    q = accel / enc.config.counts_to_pulley
    mn, pc, pa = tick.pll_n, tick.pll_count, tick.pll_accel
    pos = mn[0] * pos0 + mn[1] * vel0 + pc[0] * count0 + pa[0] * q
    vel = mn[2] * pos0 + mn[3] * vel0 + pc[1] * count0 + pa[1] * q
    for j in edges:
        pos += tick.pll_step_from[j][0]
        vel += tick.pll_step_from[j][1]
    assert pos == pytest.approx(enc.pos_est, rel=1e-12, abs=1e-9)
    assert vel == pytest.approx(enc.vel_est, rel=1e-12, abs=1e-7)


def test_the_momentum_observer_over_a_tick_is_the_firmwares_ten_times(tick):
    """The closed form (the tick's speeds taken at their mean, the residuals summed on their
    sum), against ten calls of MomentumObserver.update with the speed ramping over the
    tick: the end momentum and the residuals' sum."""
    obs = MomentumObserver(BoardConfig())
    c = obs.config
    v0, v1, current, model = 8e-3, 11e-3, 0.3, 1.2  # m/s, m/s, A, N
    obs.momentum, obs.residual_sum = c.reflected_mass * v0 + 1e-4, 0.0
    p0 = obs.momentum
    obs.residual = obs.gain * (c.reflected_mass * v0 - p0)
    speeds = [v0 + (v1 - v0) * j / tick.n for j in range(tick.n + 1)]
    for v in speeds[1:]:
        # (the firmware's friction is at each period's speed; the closed form's at the end)
        obs.update(current, v, model)
    u = c.force_per_amp * current - (math.copysign(c.friction_force, v1)
                                     + c.viscous_force_per_speed * v1) - model
    drive = u + obs.gain * c.reflected_mass * sum(speeds[:-1]) / tick.n
    p_end = tick.mom_keep * p0 + tick.mom_const * drive
    p_total = tick.mom_sum_keep * p0 + tick.mom_sum_const * drive
    # the viscous friction differs by at most c_v (v1 - v) a period, and the mean speed
    # stands for speeds weighted by beta^k (beta^10 = 0.82): K m dv dt at most
    gap = c.viscous_force_per_speed * (v1 - v0) + \
        obs.gain * c.reflected_mass * (v1 - v0) * 0.2  # N
    assert p_end == pytest.approx(obs.momentum, abs=tick.n * tick.dt * gap)
    residual_sum = obs.gain * (c.reflected_mass * sum(speeds[1:]) - p_total)
    mean_error = abs(residual_sum - obs.residual_sum) / tick.n  # N, the tick's mean residual
    assert mean_error <= obs.gain * tick.n * tick.dt * gap  # (K times the p bound)
    assert abs(obs.residual_sum) > 10 * mean_error  # (something to compare)


def test_the_speed_summed_over_a_tick_is_the_firmwares_pll_ten_times(tick):
    enc = EncoderDecoder(BoardConfig())
    enc.update(100, 0.0)
    count0 = enc.extended_count
    enc.pos_est, enc.vel_est, accel = count0 + 0.3, 450.0, 2.5
    pos0, vel0 = enc.pos_est, enc.vel_est
    edges, total = (2, 7), 0.0
    for j in range(1, tick.n + 1):
        enc.update(100 + sum(1 for e in edges if e <= j), 0.0, accel)
        total += enc.vel_est
    q = accel / enc.config.counts_to_pulley
    vsum = tick.vsum_state[0] * pos0 + tick.vsum_state[1] * vel0 + \
        tick.vsum_count * count0 + tick.vsum_accel * q + sum(tick.vsum_step_from[j]
                                                              for j in edges)
    assert vsum == pytest.approx(total, rel=1e-12)


@pytest.mark.parametrize("scene", ["step-depth", "grasp-grape", "grasp-almond", "bench-pull"])
def test_the_reduced_order_stays_within_its_bounds_of_the_reference(scene):
    """Closed loop, tick by tick from READY, against the 10-substep reference run: 50 um of
    depth where the spoon is shaped, 15 um of pull, and 25 mN of tension where no food is in
    the spoon (on food the tension is its stiffness times the pull apart: the almond's is
    the stiffest; kirispoon report speed times it)."""
    reduced = run_scene(scene, fidelity=FIDELITIES["reduced"])
    reference = run_scene(scene, fidelity=Fidelity(substeps=10))
    errors = closed_loop_error(reduced, reference)
    bounds = reduced_bounds(scene)
    assert bounds.keys() == REDUCED_TOLERANCE.keys() - (
        {"tension_error_N"} if "grasp" in scene else set())
    for name, bound in bounds.items():
        assert errors[name] <= bound, (name, errors)
    assert reduced.trace.arrays()["t"].size == reference.trace.arrays()["t"].size
    for name in ("homing_time_s", "peak_tension_N"):
        assert reduced.metrics[name] == pytest.approx(reference.metrics[name], rel=0.02)


def test_a_reduced_board_answers_over_sim_as_the_default_does():
    import host_driver as hd
    with hd.connect("sim:", fidelity="reduced", food="grape") as spoon:
        spoon.wait_ready()
        st = spoon.close()
        assert st.contact and not st.faults, st
        board = spoon.link.board
        assert board.simulator.plant.fidelity.rate == "depth"
        assert abs(board.simulator.plant.state.squeeze - st.grip_force) < 0.2
    with pytest.raises(hd.InvalidArgument, match="fidelity"):
        hd.connect("sim:", fidelity="fast")


@pytest.mark.parametrize("scene", sorted(SCENES))
def test_every_reduced_scene_is_bit_identical_with_the_parts_plant_step(scene):
    """The fused plant tick against its reference, :meth:`Plant.step_with_current`
    (``fused=False``), on every scene of the reduced order: the same trace, bit for bit."""
    fast = run_scene(scene, fidelity=FIDELITIES["reduced"])
    parts = run_scene(scene, fidelity=FIDELITIES["reduced"], fused=False)
    assert fast.metrics == parts.metrics
    a, b = fast.trace.arrays(), parts.trace.arrays()
    for key in a:
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)


#: m, the pull at which the sheet's width closes on a grape (its squeeze starts there)
GRAPE_CONTACT = 8.7656e-3


@settings(max_examples=300, deadline=None)
@given(food=st.sampled_from([None, "grape"]), broken=st.booleans(),
       offset=st.sampled_from([0.0, -0.4e-3, 0.2e-3]), substeps=st.sampled_from([1, 3]),
       current=st.floats(-1.5, 1.5), enabled=st.booleans(),
       speed=st.sampled_from([0.0, 1.0, -1.0, 30.0, -30.0, 800.0, -800.0]),
       dx=st.one_of(st.floats(0.0, 13e-3),
                    st.floats(GRAPE_CONTACT - 20e-6, GRAPE_CONTACT + 20e-6)),
       stretch=st.floats(-0.1e-3, 0.2e-3), wound=st.floats(-50e-6, 50e-6))
def test_the_plant_tick_is_step_with_current_bit_for_bit(food, broken, offset, substeps,
                                                         current, enabled, speed, dx,
                                                         stretch, wound):
    """From any state (taut or slack, at the food's touch or not, a shaft at rest, slowing
    through zero or fast, a broken string), a tick of the fused plant step and one of the
    parts' leave the same state to the last bit. ``stretch`` (m): the string's, so that most
    draws start taut; ``wound`` (m): the pulley's travel over the last step."""
    plants = []
    for _ in range(2):
        plant = Plant(food=FOODS[food] if food else None, string_offset=offset,
                      load=SheetLoad(), fidelity=Fidelity(rate="depth", substeps=substeps))
        plant.string.broken = broken
        s = plant.state
        s.speed, s.dx = speed, dx
        s.output_angle = (dx - offset + stretch) / plant.pulley.radius
        s.angle = s.output_angle * plant.gearbox.ratio
        s.tension = max(0.0, stretch * plant.string.stiffness)
        plant.last_pulley_position = plant.pulley_position - wound
        plants.append(plant)
    fast, parts = plants
    plant_tick(fast)(current, 0.9 * current, 1e-3, enabled)
    parts.step_with_current(current, 0.9 * current, 1e-3, enabled)
    assert fast.hot() == parts.hot()
