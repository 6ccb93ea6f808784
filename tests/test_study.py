"""The user study's scenes (issue #32): the carry's physics against closed forms and limits,
and the eight scenes end to end, Kiri-Spoon on the board under the truth monitor."""
from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest
from mcap.reader import make_reader

from firmware_model.plant import BULK_FOODS, FOODS
from firmware_model.scenes.runner import run_scene
from firmware_model.sheet.kirigami import DEFAULT_SHEET
from hil_stubs.errors import StudyError
from hil_stubs.reports.study import grip_report, study_report
from hil_stubs.study.arm import GRAVITY, Carry
from hil_stubs.study.bowl import Bowl
from hil_stubs.study.hold import contact_angle, escape_tilt, grip_hold, load_on_contacts
from hil_stubs.study.scenes import METRICS, STUDY_SCENES, run_study

STILL = Carry(distance=0.0, lift=0.0, pitch=0.0)


def _bowl(depth: float) -> Bowl:
    return Bowl.of_sheet(DEFAULT_SHEET, float(DEFAULT_SHEET.dx_for_depth(depth)))


def test_the_bowl_volume_is_its_closed_form():
    """Grains that stand at no slope fill the bowl level: ``(4/9) lx ly lz``, to the grid's
    resolution."""
    for depth in (1e-3, 3e-3, 8e-3, 11e-3):
        bowl = _bowl(depth)
        assert bowl.capacity(0.0) == pytest.approx(bowl.volume, rel=5e-3)


def test_a_heap_on_a_round_rim_is_a_cone():
    """A flat round rim (no bowl) under grains of repose ``theta``: ``pi R^3 tan(theta) / 3``."""
    for repose in (20.0, 30.0, 40.0):
        theta = math.radians(repose)
        assert Bowl(0.02, 0.02, 0.0).capacity(theta) == pytest.approx(
            math.pi * 0.01 ** 3 * math.tan(theta) / 3.0, rel=5e-3)


@pytest.mark.parametrize("food", sorted(BULK_FOODS))
@pytest.mark.parametrize("direction", [0.0, math.pi / 2])
def test_a_level_filled_bowl_spills_first_at_the_angle_of_repose(food, direction):
    """Filled level to the rim, the bowl keeps it all up to a tilt of ``theta`` and loses
    some past it, along the spoon and across it."""
    theta = BULK_FOODS[food].repose
    bowl = _bowl(3e-3)
    assert bowl.capacity(theta, theta - math.radians(0.3), direction) >= bowl.volume
    assert bowl.capacity(theta, theta + math.radians(0.3), direction) < bowl.volume


def test_deeper_holds_more_until_the_rim_closes():
    """Up to 8 mm every deeper bowl holds more, level and heaped; past ~9.5 mm the rim's
    narrowing outweighs the depth (the sheet wraps what it holds)."""
    depths = [0.5e-3, 1e-3, 2e-3, 3e-3, 4e-3, 6e-3, 8e-3]
    for repose in (0.0, BULK_FOODS["beans"].repose):
        held = [_bowl(d).capacity(repose) for d in depths]
        assert all(b > a for a, b in zip(held, held[1:])), held
    assert _bowl(12e-3).volume < _bowl(9e-3).volume


def test_the_minimum_jerk_carry():
    """It ends where it is sent, at rest, with the closed form's peak acceleration."""
    carry = Carry()
    assert carry.position(carry.duration) == pytest.approx((carry.distance, 0.0), abs=1e-12)
    samples = [carry.acceleration(k * 1e-3)[0] for k in range(2001)]
    assert max(samples) == pytest.approx(carry.peak_acceleration, rel=1e-4)
    assert samples[0] == pytest.approx(0.0, abs=1e-12)
    assert samples[-1] == pytest.approx(0.0, abs=1e-9)
    assert sum(samples) * 1e-3 == pytest.approx(0.0, abs=1e-3)  # (from rest to rest)


def test_a_still_carry_loads_the_grip_with_the_weight_alone():
    """No acceleration, no pitch: the food feels g along the opening's axis, nothing aside."""
    down = STILL.gravity(1.0)
    assert (down.out, down.side_x, down.side_y) == pytest.approx((GRAVITY, 0.0, 0.0))
    up = Carry(distance=0.0, lift=0.0, pitch=0.0, facing_down=False).gravity(1.0)
    assert up.out == pytest.approx(-GRAVITY) and up.tilt == pytest.approx(0.0)
    moving = Carry().gravity(0.3)  # the arm's acceleration tilts it, and adds to it
    assert moving.tilt > 0.0 and moving.magnitude > GRAVITY


def test_zero_grip_holds_nothing_and_the_wedge_holds_in_proportion():
    """No squeeze holds no load (a food facing down drops at its weight); the wedge's hold
    is ``2 N tan(alpha + phi)``, and a contact below the equator presses harder under load."""
    for item in FOODS.values():
        depth = item.width / 2.0
        assert grip_hold(item, 0.0, depth) == 0.0 < item.mass * GRAVITY
        assert grip_hold(item, 0.6, depth) == pytest.approx(1.2 * item.friction)
        assert contact_angle(item, depth) == 0.0 and load_on_contacts(item, 1.0, depth) == 0.0
        assert load_on_contacts(item, 1.0, item.width) == pytest.approx(0.5)
        assert load_on_contacts(item, 1.0, 0.25 * item.width) < 0.0
        assert grip_hold(item, 0.6, 2.0 * item.width) == math.inf  # (the rim below it)


def test_a_rigid_spoon_keeps_a_rolling_item_to_its_slope_and_a_sliding_one_past_it():
    bowl = _bowl(3e-3)
    slope = math.atan(bowl.chord_slope(0.0))
    assert slope == pytest.approx(math.atan(3e-3 / (bowl.lx / 2)))
    assert escape_tilt(FOODS["grape"], bowl, 0.0) == pytest.approx(slope)
    assert escape_tilt(FOODS["cheese"], bowl, 0.0) == pytest.approx(slope + math.atan(0.5))


@pytest.mark.parametrize("utensil", ["kiri", "rigid"])
@pytest.mark.parametrize("name", ["scoop-beans", "carry-grape"])
def test_a_level_still_spoon_spills_nothing(name, utensil):
    m = run_study(name, utensil=utensil,
                  carry=Carry(distance=0.0, lift=0.0, pitch=0.0,
                              facing_down=STUDY_SCENES[name].carry.facing_down)).metrics
    assert m["spilled_g"] == 0.0 and not m["dropped"] and m["carried_g"] > 0.0, m


@pytest.mark.parametrize("name", sorted(STUDY_SCENES))
def test_the_study_scenes_run_true_and_kiri_spoon_spills_no_more(name):
    """Each scene, Kiri-Spoon on the board under the truth monitor (any false fault, belief
    off the plant or limit passed raises): nothing dropped or damaged at the factory
    settings, and it spills no more than the rigid spoon; the rigid spoon's heaped scoop
    spills on the way (it cannot close over it)."""
    kiri = run_study(name).metrics
    rigid = run_study(name, utensil="rigid").metrics
    assert set(METRICS) <= set(kiri) and set(METRICS) <= set(rigid)
    assert kiri["fault"] is None and not kiri["dropped"] and not kiri["damaged"], kiri
    assert kiri["spilled_g"] <= rigid["spilled_g"] + 1e-12
    assert kiri["carried_g"] + kiri["spilled_g"] > 0.0
    if STUDY_SCENES[name].scoop:
        assert rigid["spilled_g"] > 0.0 and kiri["spilled_g"] == 0.0, (kiri, rigid)
    else:
        assert 0.0 < kiri["peak_squeeze_N"] < kiri["crush_N"]
        assert kiri["hold_margin"] is None or kiri["hold_margin"] > 1.0


def test_a_carry_fast_enough_spills_from_kiri_spoon_too():
    """The model can fail: a carry of 0.5 m in 0.4 s pitched 40 deg tilts the effective
    gravity past every bowl food's repose, and Kiri-Spoon, closed, spills."""
    rough = Carry(duration=0.4, pitch=math.radians(40.0), facing_down=False)
    m = run_study("scoop-pasta", carry=rough).metrics
    assert m["spilled_g"] > 0.0 and m["spill_from_s"] is not None and m["hold_margin"] < 1.0


def test_run_scene_and_the_cli_run_a_study_scene(tmp_path):
    out = tmp_path / "carry.mcap"
    assert run_scene("carry-cheese", grip_force=1.0).metrics["peak_squeeze_N"] > \
        run_scene("carry-cheese").metrics["peak_squeeze_N"]
    cli = subprocess.run([sys.executable, "-m", "host_driver.cli", "scene", "scoop-almonds",
                          "--json", "--mcap", str(out)], capture_output=True, text=True,
                         check=True)
    metrics = json.loads(cli.stdout)["metrics"]
    assert set(METRICS) <= set(metrics)
    with out.open("rb") as f:
        topics = {ch.topic for _, ch, _ in make_reader(f).iter_messages()}
    assert {"/truth/gravity", "/truth/food", "/truth/plant"} <= topics


def test_the_reports_give_both_utensils_and_the_grip_window():
    report = grip_report("cheese", progress=False, quick=True)
    assert report["default_inside"] and report["least_carrying_N"] is not None
    assert [r["grip_force_N"] for r in report["rows"]][0] == 0.0
    assert report["greatest_undamaged_N"] >= report["default_N"]
    # the default grip holds at its force; 3 N on cheese is past what the 4 N tension limit
    # carries, and the board says so, the squeeze short of the grip asked for
    held = {r["grip_force_N"]: r for r in report["rows"]}
    assert held[report["default_N"]]["grip_limit"] == "GRIP"
    assert held[3.0]["grip_limit"] == "TENSION" and held[3.0]["peak_squeeze_N"] < 2.0
    assert report["tension_held_from_N"] is not None
    with pytest.raises(StudyError, match="carry foods"):
        grip_report("soup", progress=False)
    study = study_report(progress=False)
    assert {r["utensil"] for r in study["rows"]} == {"kiri", "rigid"}
    assert len(study["rows"]) == 2 * len(STUDY_SCENES)
    assert study["totals"]["kiri"]["spilled_g"] < study["totals"]["rigid"]["spilled_g"]
