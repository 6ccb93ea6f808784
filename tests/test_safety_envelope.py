"""The hard limits hold for whatever a host sends, inside the speeds the physics allows.

Random command scripts (moves, shapes, stop, home, disable, clear, live writes of the current,
tension, grip, speed and acceleration parameters) on every study food, on simulated time, with
heartbeats. Approach speeds stay at or below ``close_speed`` (0.015 m/s), the speed the firmware
closes on food at: a stiff contact at speed v adds about v sqrt(k m) of tension before any
controller can act (the rotor's momentum; the ``jam`` scene: 17 N at the 0.12 m/s speed limit;
fuzzing found 10.3 N into an almond at 0.12 m/s, 5.6 N at 0.03 m/s deep in the stroke).
"""
from __future__ import annotations

from hypothesis import HealthCheck, example, given, settings, strategies as st

import protocol as p
from firmware_model.plant import FOODS, Plant
from firmware_model.sim.simulator import Simulator
from protocol import params as regmap

HARD_TENSION = regmap.lookup("tension_hard_limit").default
SAFE_SPEED = 0.015  #: m/s, the default close_speed


def _set(name: str, lo: float, hi: float):
    pid = regmap.BY_NAME[name].id
    return st.floats(lo, hi).map(lambda v: lambda seq: p.SetParam(seq, pid, v))


_COMMANDS = st.one_of(
    st.tuples(st.floats(0.0, 0.0125), st.floats(0.001, SAFE_SPEED)).map(
        lambda a: lambda seq: p.SetDepth(seq, *a)),
    st.tuples(st.floats(0.0, 0.0135), st.floats(0.001, SAFE_SPEED)).map(
        lambda a: lambda seq: p.SetDisplacement(seq, *a)),
    st.sampled_from([p.Open, p.Close, p.Stop, p.Home, p.Disable, p.ClearFaults]),
    _set("current_limit", 0.3, 1.2), _set("tension_limit", 0.0, 5.0),
    _set("grip_force", 0.0, 2.0), _set("speed_limit", 0.001, SAFE_SPEED),
    _set("accel_limit", 0.1, 10.0),
)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(script=st.lists(st.tuples(_COMMANDS, st.integers(50, 4000)), min_size=1, max_size=8),
       food=st.sampled_from([None, *sorted(FOODS)]))
@example(script=[(lambda seq: p.SetParam(seq, regmap.BY_NAME["tension_limit"].id, 5.0), 50),
                 (lambda seq: p.SetParam(seq, regmap.BY_NAME["grip_force"].id, 2.0), 50),
                 (lambda seq: p.SetDepth(seq, 0.0115, SAFE_SPEED), 4000),  # the cap, deep
                 (lambda seq: p.SetDepth(seq, 0.0115, SAFE_SPEED), 4000)],  # in stiff food
         food="almond")
@example(script=[(lambda seq: p.SetDisplacement(seq, 0.0135, SAFE_SPEED), 4000)], food=None)
def test_no_script_exceeds_the_hard_limits(script, food):
    sim = Simulator(plant=Plant(food=FOODS[food] if food else None))
    assert sim.run_until(lambda s: s.firmware.state is p.State.READY, 5.0)
    fw = sim.firmware
    peak = {"tension": 0.0, "current": 0.0, "beyond_stroke": -1.0}

    def record(s: Simulator) -> None:
        st_ = s.plant.state
        peak["tension"] = max(peak["tension"], st_.tension)
        peak["current"] = max(peak["current"], abs(st_.current))
        peak["beyond_stroke"] = max(peak["beyond_stroke"], st_.dx - fw.stroke_limit)

    for seq, (command, cycles) in enumerate(script, start=1):
        sim.host_send(p.encode(command(seq)))
        while cycles > 0:  # a heartbeat every 0.1 s: the watchdog is not what is tested
            sim.step(min(cycles, 1000), on_tick=record)
            sim.host_send(p.encode(p.Heartbeat(0)))
            cycles -= 1000
    assert peak["tension"] <= 1.05 * HARD_TENSION
    assert peak["current"] <= fw.config.overcurrent_trip
    assert peak["beyond_stroke"] <= 0.5e-3  # STROKE_LIMIT latches past +0.5 mm
