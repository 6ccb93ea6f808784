"""The gain registers' ranges against the loops' linear models and against the plant."""
from __future__ import annotations

import itertools

import pytest

from hil_stubs.reports import loop_stability as ls
from hil_stubs.reports.register_sweep import run_writes
from protocol import params as regmap


def test_every_gain_range_keeps_3_db_from_the_models_boundary():
    """Each end of each gain's range, the other gains of its loop anywhere in their ranges
    (every corner) and the sheet at either stiffness, lies GAIN_MARGIN inside the
    boundary where the loop's closed poles leave the unit circle."""
    rows = ls.table()
    assert {r["register"] for r in rows} == set(itertools.chain(*ls.LOOPS.values()))
    short = [r for r in rows if r["margin"] < ls.GAIN_MARGIN]
    assert not short, short


@pytest.mark.parametrize("gains", [
    # the values that latched ENCODER or JAM without its cause on the plant, the others at
    # the factory: the model must call each unstable, or it proves nothing about the ranges
    {"current_kp": 15.0}, {"current_ki": 1.5e5}, {"depth_ki": 5e4}, {"depth_kd": 1.0},
    {"current_kp": 0.0, "current_ki": 7e4},
])
def test_the_model_calls_unstable_what_failed_on_the_plant(gains):
    loop = "current" if "current_kp" in gains or "current_ki" in gains else "depth"
    full = {n: gains.get(n, ls.factory(n)) for n in ls.LOOPS[loop]}
    assert ls.radius(full) > 1.0
    assert ls.radius({n: ls.factory(n) for n in ls.LOOPS[loop]}) < 1.0


def _box_corners(loop: str) -> list[dict[str, float]]:
    names = ls.LOOPS[loop]
    ends = [(float(regmap.BY_NAME[n].minimum), float(regmap.BY_NAME[n].maximum))
            for n in names]
    return [dict(zip(names, c)) for c in itertools.product(*ends)]


@pytest.mark.parametrize("writes", _box_corners("current") + _box_corners("depth"),
                         ids=lambda w: ",".join(f"{k}={v:g}" for k, v in w.items()))
def test_every_corner_of_the_gain_box_runs_the_routine_true(writes):
    """The gains written together at a corner of their box, then home and the sweep's
    routine on a grape, under the truth monitor: the model's linear margin says nothing of
    the slack baseline homing reads (a depth_kp of 300 with depth_kd 9 hunts there and homes
    into JAM), so the corners run on the plant."""
    outcome = run_writes(writes, "grape", "reduced")
    assert outcome.kind == "ok", outcome
