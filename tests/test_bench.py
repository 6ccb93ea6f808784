"""The simulated bench reproduces the paper's validation; GRBL and HX711 drivers vs fakes."""
from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from firmware_model.kirigami import SHEETS
from hil_stubs import InstrumentError
from hil_stubs.bench import analyse, default_steps, run_bench
from hil_stubs.bench_sheet import BenchSheet
from hil_stubs.fake_devices import FakeGrbl, FakeHx711
from hil_stubs.grbl import GrblStage
from hil_stubs.hx711 import Hx711LoadCell
from hil_stubs.simulated import SimCalipers, SimLoadCell, SimStage, SimulatedBench


def _simulated(sheet, seed=0):
    bench = SimulatedBench(BenchSheet(sheet), seed=seed)
    return SimStage(bench), SimLoadCell(bench), SimCalipers(bench)


@pytest.mark.parametrize("name", sorted(SHEETS))
def test_bench_fits_near_table_one_with_loocv_under_the_papers_bound(name):
    sheet = SHEETS[name]
    res = analyse(sheet, run_bench(sheet, *_simulated(sheet, seed=ord(name)),
                                   default_steps(sheet)))
    assert res.kx == pytest.approx(sheet.kx, rel=0.05)
    assert res.ky == pytest.approx(sheet.ky, rel=0.35)  # ky is weakly identified (see note)
    assert res.loocv_mae < 0.86


def test_width_error_grows_at_large_pull_as_in_the_paper():
    sheet = SHEETS["E"]
    data = run_bench(sheet, *_simulated(sheet), default_steps(sheet))
    err = data.ly - sheet.width(data.dx)
    assert err[-1] > 3 * abs(err[0]) and err[-1] > 1e-3
    res = analyse(sheet, data)
    assert 0.5e-3 < res.width_mae < 3e-3 and 0.8 < res.width_r2 < 0.97
    assert res.depth_mae < 1.5e-3 and res.depth_r2 > 0.9


def test_kirispoon_bench_json():
    out = subprocess.run([sys.executable, "-m", "host_driver.cli", "bench", "--sheet", "E",
                          "--json"], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    r = json.loads(out.stdout)
    for key in ("sheet", "kx", "ky", "loocv_mae", "width_mae", "width_r2", "depth_mae",
                "depth_r2"):
        assert key in r
    assert r["sheet"] == "E" and r["loocv_mae"] < 0.86


def test_grbl_driver_against_a_fake_grbl():
    fake = FakeGrbl().start()
    try:
        stage = GrblStage(fake.name, feed_mm_min=3000.0, timeout=5.0)
        stage.move_to(2.5e-3)
        assert stage.position() == pytest.approx(2.5e-3, abs=1e-6)
        with pytest.raises(InstrumentError, match="error:15"):
            stage.move_to(0.2)  # beyond the fake's 50 mm travel
        with pytest.raises(InstrumentError, match="error:20"):
            stage.command("M999")
        stage.close()
    finally:
        fake.close()


def test_hx711_driver_against_a_fake_board():
    load = {"f": 0.0}
    fake = FakeHx711(lambda: load["f"], noise_grams=2.0).start()
    try:
        cell = Hx711LoadCell(fake.name)
        cell.tare(samples=10)
        load["f"] = 1.5
        assert cell.read(samples=20) == pytest.approx(1.5, abs=0.02)
        cell.close()
    finally:
        fake.close()


def test_the_same_bench_code_on_fake_real_instruments():
    sheet = SHEETS["E"]
    grbl = FakeGrbl().start()
    hx = FakeHx711(lambda: sheet.force(min(grbl.pos * 1e-3, sheet.dx_max * 0.99)),
                   noise_grams=2.0).start()
    try:
        stage = GrblStage(grbl.name, feed_mm_min=6000.0, timeout=5.0)
        cell = Hx711LoadCell(hx.name)
        data = run_bench(sheet, stage, cell, None, np.array([2.5e-3, 5e-3, 7.5e-3, 10e-3]))
        res = analyse(sheet, data)
        assert res.kx == pytest.approx(sheet.kx, rel=0.1) and res.width_mae is None
        assert res.loocv_mae < 0.1
    finally:
        grbl.close()
        hx.close()
