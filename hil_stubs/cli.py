"""``kirispoon bench``: the paper's validation on simulated (default) or real instruments."""
from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path


def add_bench_command(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bench", help="the paper's validation bench: pull, fit kx ky, LOOCV")
    p.add_argument("--sheet", default="E", help="sheet A..E (default E)")
    p.add_argument("--all", action="store_true", help="every sheet A..E")
    p.add_argument("--json", action="store_true", help="print the results as JSON (SI)")
    p.add_argument("--csv", type=Path, help="write the raw bench data (mm, N)")
    p.add_argument("--plot", type=Path, help="write the paper's Fig. validate (a)-(d)")
    p.add_argument("--config", type=Path, help="real instruments: JSON with stage/load_cell")
    p.add_argument("--step-mm", type=float, default=2.5, help="pull step (paper: 2.5-5 mm)")
    p.add_argument("--seed", type=int, default=0)
    p.set_defaults(func=_run_bench)


def _instruments(args, sheet):
    if args.config is None:
        from .bench_sheet import BenchSheet
        from .simulated import SimCalipers, SimLoadCell, SimStage, SimulatedBench
        bench = SimulatedBench(BenchSheet(sheet), seed=args.seed * 31 + ord(sheet.name))
        return SimStage(bench), SimLoadCell(bench), SimCalipers(bench)
    from .grbl import GrblStage
    from .hx711 import Hx711LoadCell
    cfg = json.loads(args.config.read_text())
    stage = GrblStage(cfg["stage"]["port"], **{k: v for k, v in cfg["stage"].items()
                                              if k != "port"})
    cell = Hx711LoadCell(cfg["load_cell"]["port"], **{k: v for k, v in cfg["load_cell"].items()
                                                      if k != "port"})
    return stage, cell, None


def _run_bench(args) -> int:
    from firmware_model.sheet.kirigami import SHEETS
    from .bench import analyse, default_steps, plot_validation, run_bench
    from .progress import Progress
    names = sorted(SHEETS) if args.all else [args.sheet.upper()]
    results = []
    for name in names:
        sheet = SHEETS[name]
        stage, cell, gauge = _instruments(args, sheet)
        steps = default_steps(sheet, args.step_mm * 1e-3)
        with Progress(f"bench sheet {name}", len(steps)) as prog:
            data = run_bench(sheet, stage, cell, gauge, steps, prog)
        results.append((sheet, data, analyse(sheet, data)))
    if args.csv:
        with open(args.csv, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["sheet", "dx_mm", "lx_mm", "ly_mm", "lz_mm", "force_N"])
            for sheet, d, _ in results:
                for row in zip(d.dx, d.lx, d.ly, d.lz, d.force):
                    w.writerow([sheet.name] + [f"{v * 1e3:.4f}" for v in row[:4]] +
                               [f"{row[4]:.4f}"])
    if args.plot:
        plot_validation(results, args.plot)
    out = [r.as_json() for _, _, r in results]
    if args.json:
        print(json.dumps(out[0] if len(out) == 1 else out))
    else:
        _print_results(out)
    return 0


def _print_results(out: list[dict]) -> None:
    """The fit's table, one row per sheet (``analyse(...).as_json()`` rows)."""
    print(f"{'sheet':5s} {'kx N/m':>9s} {'(table)':>8s} {'ky N/m':>8s} {'(table)':>8s} "
          f"{'LOOCV N':>8s} {'width MAE mm':>12s} {'R2':>6s} {'depth MAE mm':>12s} {'R2':>6s}")

    def cell(value, width: int, scale: float = 1.0, digits: int = 2) -> str:
        # real instruments measure no width or depth (no gauge): those cells say so
        return f"{'-':>{width}s}" if value is None else f"{value * scale:{width}.{digits}f}"

    for r in out:
        print(f"{r['sheet']:5s} {r['kx']:9.2f} {r['table_kx']:8.2f} {r['ky']:8.2f} "
              f"{r['table_ky']:8.2f} {r['loocv_mae']:8.3f} {cell(r['width_mae'], 12, 1e3)} "
              f"{cell(r['width_r2'], 6, 1, 3)} {cell(r['depth_mae'], 12, 1e3)} "
              f"{cell(r['depth_r2'], 6, 1, 3)}")
    worst = max(r["loocv_mae"] for r in out)
    print(f"worst LOOCV MAE {worst:.3f} N (paper: at most 0.86 N)")
