"""While not homed the board says it does not know its pull: in-band, as NaN.

Telemetry read depth 0 while homing's reel-in buckled the sheet 3.5 mm deep, and status too:
a plot showed a flat sheet that was not flat. The pull means nothing until the home is found.
"""
from __future__ import annotations

import math

import host_driver as hd
from firmware_model.serve.embedded_board import open_board
from protocol.enums import State


def test_depth_and_pull_are_not_known_until_homed_and_true_after():
    board = open_board(fidelity="reduced")
    plant = board.simulator.plant
    with hd.connect("sim:", board=board) as spoon:
        booting = spoon.status()
        assert booting.state is State.BOOT and math.isnan(booting.tension)
        spoon.set_telemetry_rate(200)
        deepest, unknown_samples = 0.0, 0
        for sample in spoon.telemetry(timeout=0.05):
            st = spoon.status()
            if st.homed:
                break
            assert st.state in (State.BOOT, State.HOMING), st
            assert math.isnan(st.depth) and math.isnan(st.dx) and math.isnan(st.target_depth)
            assert math.isnan(sample.depth)
            unknown_samples += 1
            deepest = max(deepest, float(plant.load.sheet.depth(max(plant.state.dx, 0.0))))
        # (the reel-in buckles the sheet while the board knows no depth)
        assert unknown_samples > 10 and deepest > 1e-3, (unknown_samples, deepest)
        st = spoon.wait_ready()
        assert math.isfinite(st.depth) and math.isfinite(st.dx) and math.isfinite(st.tension)
        assert abs(st.dx - plant.state.dx) < 50e-6
        sample = next(iter(spoon.telemetry(timeout=0.05)))
        assert math.isfinite(sample.depth) and math.isfinite(sample.tension)
