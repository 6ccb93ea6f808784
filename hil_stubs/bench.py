"""The paper's validation bench (Sec. 5): pull in steps, record, fit ``kx, ky``, LOOCV.

The same :func:`run_bench` drives simulated instruments or real ones (a GRBL stage and an
HX711 load cell over serial); only the instruments differ.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from firmware_model.sheet.kirigami import Sheet, fit_stiffness, loocv_mae

from .instruments import DimensionGauge, LoadCell, Stage


@dataclass
class BenchData:
    """One row per step, SI: pull (m), ``lx, ly, lz`` (m, NaN without a gauge), force (N)."""

    dx: np.ndarray
    lx: np.ndarray
    ly: np.ndarray
    lz: np.ndarray
    force: np.ndarray


def default_steps(sheet: Sheet, step: float = 2.5e-3, top: float = 0.9) -> np.ndarray:
    """Pulls from one step to ``top * dx_max`` in ``step`` increments (the paper: 2.5-5 mm)."""
    return np.arange(step, top * sheet.dx_max + 1e-12, step)


def run_bench(sheet: Sheet, stage: Stage, cell: LoadCell, gauge: DimensionGauge | None,
              steps: np.ndarray, progress=None) -> BenchData:
    """Tare at rest, then for each pull: move, settle, read the force and the dimensions."""
    stage.move_to(0.0)
    cell.tare()
    rows = []
    for target in steps:
        stage.move_to(float(target))
        f = cell.read()
        lx, ly, lz = gauge.measure() if gauge is not None else (np.nan,) * 3
        rows.append((stage.position(), lx, ly, lz, f))
        if progress is not None:
            progress.step(f"dx {target * 1e3:.1f} mm")
    stage.move_to(0.0)
    a = np.array(rows, dtype=float).T
    return BenchData(*a)


def _r2(measured: np.ndarray, predicted: np.ndarray) -> float:
    ss_res = float(np.sum((measured - predicted) ** 2))
    ss_tot = float(np.sum((measured - measured.mean()) ** 2))
    return 1.0 - ss_res / ss_tot if ss_tot > 0 else float("nan")


@dataclass
class BenchResult:
    sheet: str
    kx: float
    ky: float
    loocv_mae: float
    width_mae: float | None
    width_r2: float | None
    depth_mae: float | None
    depth_r2: float | None
    table_kx: float
    table_ky: float
    points: int

    def as_json(self) -> dict:
        return asdict(self)


def analyse(sheet: Sheet, data: BenchData) -> BenchResult:
    """Fit, LOOCV, and the width/depth errors of the four-bar + catenary model (paper: MAE
    over pulls of at least 5 mm, R^2 over all)."""
    kx, ky = fit_stiffness(sheet, data.dx, data.force)
    loo = loocv_mae(sheet, data.dx, data.force)
    width_mae = width_r2 = depth_mae = depth_r2 = None
    if np.all(np.isfinite(data.ly)):
        ly_model = sheet.width(data.dx)
        lz_model = sheet.depth(data.dx)
        big = data.dx >= 5e-3 - 1e-9
        width_mae = float(np.mean(np.abs(data.ly - ly_model)[big]))
        depth_mae = float(np.mean(np.abs(data.lz - lz_model)[big]))
        width_r2 = _r2(data.ly, ly_model)
        depth_r2 = _r2(data.lz, lz_model)
    return BenchResult(sheet.name, kx, ky, loo, width_mae, width_r2, depth_mae, depth_r2,
                       sheet.kx, sheet.ky, int(data.dx.size))


def plot_validation(results: list[tuple[Sheet, BenchData, BenchResult]], path) -> None:
    """The paper's Fig. ``validate``: (a) width, (b) depth, (c) force against pull for the
    first sheet, measured against the model; (d) LOOCV force MAE for every sheet."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    sheet, data, res = results[0]
    fig, ax = plt.subplots(1, 4, figsize=(15, 3.6))
    dx = np.linspace(0.0, data.dx.max(), 200)
    fitted = Sheet(sheet.name, sheet.material, sheet.thickness, sheet.ribbon_width,
                   sheet.lx0, sheet.ly0, res.kx, res.ky)
    for a, meas, model, label in ((ax[0], data.ly, sheet.width(dx), "width ly [mm]"),
                                  (ax[1], data.lz, sheet.depth(dx), "depth lz [mm]"),
                                  (ax[2], data.force, None, "tensile force Ft [N]")):
        a.plot(data.dx * 1e3, meas * (1e3 if model is not None else 1.0), "o", label="measured")
        if model is not None:
            a.plot(dx * 1e3, model * 1e3, "-", label="model")
        else:
            a.plot(dx * 1e3, fitted.force(dx), "-", label="fitted model")
        a.set_xlabel("pull dx [mm]")
        a.set_ylabel(label)
        a.legend()
    names = [r.sheet for _, _, r in results]
    ax[3].bar(names, [r.loocv_mae for _, _, r in results])
    ax[3].axhline(0.86, color="r", ls="--", label="paper's worst: 0.86 N")
    ax[3].set_ylabel("LOOCV force MAE [N]")
    ax[3].legend()
    fig.suptitle(f"simulated bench, sheet {sheet.name}: kx {res.kx:.1f} N/m, ky {res.ky:.2f} N/m")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
