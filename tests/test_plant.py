"""Plant: parts, unilateral string, sensors, and stability on the hard cases."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from firmware_model.plant import (FOODS, CurrentSense, DCMotor, Encoder, Fidelity, Plant,
                                  SheetLoad, String)


def _energy_bound(plant: Plant) -> tuple[float, float]:
    """What a 6 V supply can put into the plant, from its own parameters: ``(J, N)``.

    The rotor at the ideal no-load speed ``V/ke`` (friction only lowers it), the inductor at
    the stall current ``V/R``, and the string holding twice the stall pull (a step's
    overshoot) add up to the energy; all of it in the string is the largest tension."""
    m, g, r = plant.motor, plant.gearbox, plant.pulley.radius
    v = plant.hbridge.supply_voltage
    w_nl, i_stall = v / m.ke, v / m.resistance
    f_stall = m.kt * i_stall * g.ratio * g.efficiency / r
    k = plant.string.stiffness
    energy = 0.5 * m.inertia * w_nl ** 2 + 0.5 * m.inductance * i_stall ** 2 + \
        (2.0 * f_stall) ** 2 / (2.0 * k)
    return energy, math.sqrt(2.0 * k * energy)


def _drive(plant: Plant, duty_fn, cycles: int, tensions: list | None = None) -> list[float]:
    energies = []
    for k in range(cycles):
        d, on = duty_fn(k)
        plant.step(d, on)
        s = plant.state
        for v in (s.current, s.speed, s.angle, s.dx, s.tension):
            assert math.isfinite(v)
        assert s.tension >= 0.0 and s.dx >= 0.0
        energies.append(plant.energy())
        if tensions is not None:
            tensions.append(s.tension)
    return energies


def test_string_goes_exactly_slack_when_paying_out_fast():
    plant = Plant()
    _drive(plant, lambda k: (0.4, True), 400)     # pull in
    assert plant.state.tension > 0
    slack = []
    for _ in range(400):                           # pay out at full reverse
        plant.step(-1.0, True)
        slack.append(plant.state.tension)
        assert plant.state.tension >= 0.0
    assert slack[-1] == 0.0 and plant.state.speed < 0  # slack: exactly zero, not negative
    assert plant.pulley_position - plant.state.dx + plant.string_offset < 0


def test_broken_string_relaxes_the_sheet():
    plant = Plant()
    _drive(plant, lambda k: (0.4, True), 400)
    plant.string.broken = True
    _drive(plant, lambda k: (0.4, True), 200)
    assert plant.state.tension == 0.0 and plant.state.dx < 1e-6


def test_encoder_wraps_at_16_bits_and_freezes_when_lost():
    enc = Encoder()
    per_count = 2 * math.pi / enc.counts_per_rev
    assert enc.counts(65535.5 * per_count) == 65535
    assert enc.counts(65536.5 * per_count) == 0
    assert enc.counts(-0.5 * per_count) == 65535
    enc.lost = True
    assert enc.counts(100.5 * per_count) == 65535


def test_current_sense_quantises_and_saturates():
    cs = CurrentSense()
    assert cs.read(0.0) == 2048
    assert cs.read(cs.lsb) == 2049
    assert cs.read(100.0) == 4095 and cs.read(-100.0) == 0


def test_food_squeezes_only_below_its_width():
    grape = FOODS["grape"]
    assert grape.squeeze(grape.width + 1e-3) == 0.0
    assert grape.squeeze(grape.width - 1e-3) == pytest.approx(grape.stiffness * 1e-3, rel=1e-12)


def test_electrical_step_is_exact_for_constant_speed():
    """The zero-order-hold R-L step against an independent integration of L di/dt = v - R i
    - ke w (scipy's Radau at rtol 1e-12), for steps short and long against L/R."""
    from scipy.integrate import solve_ivp
    m = DCMotor()
    v, w, i0 = 3.0, 500.0, 0.2
    for dt in (1e-5, 1e-4, 1e-3):
        i_inf = (v - m.ke * w) / m.resistance
        stepped = i_inf + (i0 - i_inf) * m.current_decay(dt)
        ref = solve_ivp(lambda t, i: (v - m.resistance * i - m.ke * w) / m.inductance,
                        (0.0, dt), [i0], method="Radau", rtol=1e-12, atol=1e-15).y[0, -1]
        assert stepped == pytest.approx(ref, rel=1e-9, abs=1e-12)


@settings(max_examples=25, deadline=None)
@given(k=st.floats(1e4, 1e6), inductance=st.floats(1e-6, 1e-3),
       offset=st.floats(-3e-3, 0.0), duty=st.floats(-1.0, 1.0))
def test_stable_on_stiff_strings_small_inductance_and_slack_impacts(k, inductance, offset, duty):
    plant = Plant(string=String(stiffness=k), motor=DCMotor(inductance=inductance),
                  string_offset=offset)
    # reel in hard through the slack (an impact when it goes taut), then reverse, then coast
    tensions = []
    e = _drive(plant, lambda c: (abs(duty) if c < 1500 else -abs(duty), c < 2500), 3000,
               tensions)
    energy, tension = _energy_bound(plant)
    assert max(e) <= energy  # no more than the supply can put in: no blow-up
    assert max(tensions) <= tension


@settings(max_examples=10, deadline=None)
@given(jam=st.floats(1e-3, 10e-3))
def test_jammed_sheet_at_full_duty_is_stable(jam):
    plant = Plant(load=SheetLoad(jam_at=jam))
    e = _drive(plant, lambda c: (1.0, True), 3000)
    assert plant.state.dx < jam + 1e-3
    assert max(e) <= _energy_bound(plant)[0]


def test_an_hour_of_simulated_time_stays_bounded():
    # a coarse 10 ms step: every integrator here is stable for it (exact electrical step,
    # implicit string, w_n*dt = 0.9 on the shaft), and one hour is then 360 000 steps
    plant = Plant(dt=1e-2)
    rng = np.random.default_rng(0)
    duties = rng.uniform(-0.3, 0.5, 3600)
    e = _drive(plant, lambda c: (float(duties[c // 100]), True), 360_000)
    assert max(e) <= _energy_bound(plant)[0] and plant.state.dx < plant.load.stop + 1e-3


def test_fidelity_choices_are_validated():
    for bad in ({"electrical": "spice"}, {"string": "rope"}, {"substeps": 0}):
        try:
            Fidelity(**bad)
        except ValueError as exc:
            assert list(bad)[0] in str(exc)
        else:
            raise AssertionError(bad)


def test_quasi_static_and_rigid_fidelity_track_the_full_model():
    def run(fid):
        plant = Plant(fidelity=fid)
        _drive(plant, lambda c: (0.25, True), 1500)
        return plant.state
    full = run(Fidelity())
    for fid in (Fidelity(electrical="quasi_static"), Fidelity(string="rigid")):
        s = run(fid)
        assert abs(s.dx - full.dx) < 0.3e-3, fid


def test_a_kick_through_zero_turns_friction_round_at_the_zero():
    """Constant torque reversing a spinning shaft: one kick lands where the exact piecewise
    solution does (friction opposes the motion on each side of the zero)."""
    m = DCMotor(viscous=0.0)
    w0, torque, dt = 2.0, -4e-4, 1e-4
    accel_before = (torque - m.coulomb) / m.inertia   # still turning forward
    accel_after = (torque + m.coulomb) / m.inertia    # reversed
    t0 = -w0 / accel_before
    assert 0.0 < t0 < dt
    exact = accel_after * (dt - t0)
    assert m.kick(w0, torque, dt) == pytest.approx(exact, rel=1e-12)
    assert m.kick(0.1, 0.5 * m.coulomb, dt) == 0.0     # static friction catches it instead


def test_a_string_drawn_taut_only_at_the_steps_very_end_stays_slack():
    """A slack string whose stretch reaches zero a rounding error before the step ends (the
    onset's fraction of the step rounds to 1): the step is slack throughout, not a taut
    step of zero length (that divided by zero; the plant-tick property test found it)."""
    plant = Plant()
    s = plant.state
    s.dx = 2.959799246394883e-93
    s.output_angle = s.dx / plant.pulley.radius
    s.angle = s.output_angle * plant.gearbox.ratio
    plant.last_pulley_position = plant.pulley_position - 7.149140868716176e-06
    plant.step_with_current(0.0, 0.0, 1e-3, False)
    assert s.tension == 0.0 and 0.0 <= s.dx <= 2.96e-93
