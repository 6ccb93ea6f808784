"""``kirispoon report speed|reliability``: the measurements, as tables or JSON, with progress.

Speed rows are ``{component, variant, speed, speed_unit, error, error_unit, reference}``; the
headline is ``step-depth`` at its default fidelity.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def add_report_command(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("report", help="speed-against-error or reliability report")
    p.add_argument("which", choices=["speed", "reliability"])
    p.add_argument("--json", action="store_true")
    p.add_argument("--quick", action="store_true", help="smaller runs (under 2 minutes)")
    p.add_argument("--plot", type=Path, help="speed report: log-log speed vs error PNG")
    p.set_defaults(func=_run)


def _run(args) -> int:
    report = speed_report(args.quick) if args.which == "speed" else reliability_report(args.quick)
    if args.plot and args.which == "speed":
        plot_pareto(report["rows"], args.plot)
    if args.json:
        print(json.dumps(report))
    else:
        _print(report)
    return 0


def speed_report(quick: bool) -> dict:
    from . import bench_catenary, bench_link, bench_protocol, bench_simulation
    rows = []
    for r in bench_catenary.measure(n_vector=200_000 if quick else 1_000_000,
                                    n_scalar=5_000 if quick else 20_000,
                                    n_error=100 if quick else 400):
        for kind, speed in (("vector", r["vector_per_s"]), ("scalar", 1e6 / r["scalar_us"])):
            rows.append(dict(component="sheet model", variant=f"{r['method']} {kind}",
                             speed=speed, speed_unit="evals/s", error=r["max_rel_error"],
                             error_unit="relative depth error", reference="mpmath 50 digits"))
    scenes = ("step-depth",) if quick else bench_simulation.SCENES
    sim_rows = bench_simulation.measure(scenes)
    for r in sim_rows:
        rows.append(dict(component=f"simulation {r['scene']}", variant=r["variant"],
                         speed=r["realtime_factor"], speed_unit="sim s / wall s",
                         error=r["depth_error_m"], error_unit="m max depth deviation",
                         tension_error_N=r["tension_error_N"],
                         metric_change=r["metric_change"],
                         reference="same scene, full fidelity, 10x finer plant step"))
    rows += _feedforward_rows()
    for r in bench_protocol.measure_codec(5_000 if quick else 20_000):
        rows.append(dict(component="link codec", variant=r["message"],
                         speed=r["decoded_per_s"], speed_unit="decodes/s", error=0.0,
                         error_unit="(exact)", reference="round trip equality",
                         encode_us=r["encode_us"], decode_us=r["decode_us"]))
    link = bench_link.measure(100 if quick else 500, 0 if quick else 10)
    for kind in ("pty", "slcan"):
        rows.append(dict(component="link round trip", variant=kind,
                         speed=1e3 / link[kind]["median_ms"], speed_unit="requests/s",
                         error=link[kind]["p99_ms"] * 1e-3, error_unit="s p99 latency",
                         reference="status request to ack, paced simulator",
                         median_ms=link[kind]["median_ms"]))
    head = next(r for r in sim_rows if r["scene"] == "step-depth" and r["variant"] == "default")
    return {"headline": {"realtime_factor": head["realtime_factor"],
                         "depth_error_m": head["depth_error_m"], "vs_solve_ivp": None},
            "rows": rows,
            "not_measured": ["solve_ivp cross-check and comparison (not built yet)"],
            "targets": {"realtime_factor": 50.0, "depth_error_m": 1e-6}}


def _feedforward_rows() -> list[dict]:
    import time

    import numpy as np

    from firmware_model.scene_runner import run_scene
    from firmware_model.scenes import Event, Scene
    ramp = Scene("ramp", "closing ramp to 11 mm", 0.5, (Event(0.1, "depth", 11e-3),), ())
    out = []
    for ff in (True, False):
        t0 = time.perf_counter()
        res = run_scene(ramp, feedforward=ff, contact_threshold=2.0)
        wall = time.perf_counter() - t0
        tr = res.trace.arrays()
        m = tr["t"] > 0.1
        rms = float(np.sqrt(np.mean((tr["dx"][m] - tr["dx_ref"][m]) ** 2)))
        out.append(dict(component="feedforward", variant="on" if ff else "off",
                        speed=res.cycles / wall, speed_unit="cycles/s", error=rms,
                        error_unit="m rms pull tracking error", reference="trajectory"))
    return out


def plot_pareto(rows: list[dict], path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5))
    for ax, comp in zip(axes, ("sheet model", "simulation step-depth")):
        pts = [(r["speed"], max(r["error"], 1e-18), r["variant"]) for r in rows
               if r["component"] == comp]
        for s, e, v in pts:
            ax.loglog(s, e, "o")
            ax.annotate(v, (s, e), fontsize=7)
        front, best = [], float("inf")
        for s, e, _ in sorted(pts, key=lambda t: -t[0]):
            if e < best:
                front.append((s, e))
                best = e
        if front:
            ax.loglog(*zip(*front), "k--", label="Pareto front")
        ax.set_xlabel(pts[0][2] and rows[0]["speed_unit"] if comp == "sheet model"
                      else "simulated s per wall s")
        ax.set_ylabel("error")
        ax.set_title(comp)
        ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def reliability_report(quick: bool) -> dict:
    from .bench_reliability import run_all
    return run_all(quick)


def _print(report: dict) -> None:
    if "rows" in report:
        print(f"{'component':24s} {'variant':26s} {'speed':>12s} {'unit':16s} {'error':>10s} unit")
        for r in report["rows"]:
            print(f"{r['component']:24s} {r['variant']:26s} {r['speed']:12.4g} "
                  f"{r['speed_unit']:16s} {r['error']:10.3g} {r['error_unit']}")
        h = report["headline"]
        print(f"headline step-depth: {h['realtime_factor']:.1f}x real time (target 50x), "
              f"depth error {h['depth_error_m'] * 1e6:.2f} um vs reference (target 1 um); "
              f"not measured: {', '.join(report['not_measured'])}")
    else:
        json.dump(report, sys.stdout, indent=2)
        print()
