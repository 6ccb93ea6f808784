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
    p = sub.add_parser("report", help="speed-against-error, reliability, the user study "
                       "(Kiri-Spoon against a rigid spoon), a food's grip window")
    p.add_argument("which", choices=["speed", "reliability", "campaign", "study", "grip"])
    p.add_argument("--json", action="store_true")
    p.add_argument("--quick", action="store_true", help="smaller runs (under 2 minutes)")
    p.add_argument("--plot", type=Path, help="speed: log-log speed vs error PNG; study: "
                   "carried and spilled mass per food, both utensils (PNG)")
    p.add_argument("--food", default="grape", help="grip: the carry food (grape, cheese, "
                   "sausage, almond)")
    cluster = p.add_argument_group("the campaign (reliability's truth sequences, move matrix "
                                   "and feeding sessions; campaign: those alone)")
    cluster.add_argument("--scheduler", metavar="ADDRESS", help="run its jobs on the dask "
                         "scheduler at ADDRESS (tcp://host:8786; needs kiri-spoon[cluster] "
                         "here and on the workers)")
    cluster.add_argument("--results", type=Path, metavar="FILE", help="keep each job's "
                         "result in FILE as it lands; a rerun with FILE resumes")
    cluster.add_argument("--sequences", type=int, default=2000, metavar="N",
                         help="campaign: truth sequences on the reduced order (default 2000)")
    cluster.add_argument("--default-sequences", type=int, default=0, metavar="N",
                         help="campaign: truth sequences on the default fidelity (default 0)")
    cluster.add_argument("--sessions", type=int, default=100, metavar="N",
                         help="campaign: feeding sessions of --bites bites (default 100)")
    cluster.add_argument("--bites", type=int, default=20, metavar="N")
    cluster.add_argument("--seed", type=int, default=0, help="campaign: the first seed")
    p.set_defaults(func=_run)


def _run(args) -> int:
    if args.which in ("study", "grip"):
        return _run_study(args)
    from ..campaign import CampaignError
    from ..campaign.ledger import LedgerError
    try:
        report = speed_report(args.quick) if args.which == "speed" else \
            campaign_report(args) if args.which == "campaign" else \
            reliability_report(args.quick, args.scheduler, args.results)
    except (CampaignError, LedgerError) as exc:
        print(f"kirispoon report: {exc}", file=sys.stderr)
        return 2
    if args.plot and args.which == "speed":
        plot_pareto(report["rows"], args.plot)
    if args.json:
        print(json.dumps(report))
    else:
        _print(report)
    return 0


def _run_study(args) -> int:
    from . import study
    from ..errors import StudyError
    try:
        if args.which == "grip":
            report = study.grip_report(args.food, quick=args.quick)
        else:
            report = study.study_report()
            if not args.quick:
                report["depths"] = study.depth_report()
    except StudyError as exc:
        print(f"kirispoon report: {exc}", file=sys.stderr)
        return 2
    if args.plot and args.which == "study":
        study.plot_study(report, args.plot)
        print(f"wrote {args.plot}", file=sys.stderr)
    if args.json:
        print(json.dumps(report))
    elif args.which == "grip":
        study.print_grip(report)
    else:
        study.print_study(report)
        if "depths" in report:
            study.print_depths(report["depths"])
    return 0


def speed_report(quick: bool) -> dict:
    from . import (bench_build, bench_catenary, bench_cycle_budget, bench_link,
                   bench_protocol, bench_simulation, bench_sweep)
    rows = []
    for r in bench_catenary.measure(n_vector=200_000 if quick else 1_000_000,
                                    n_scalar=5_000 if quick else 20_000,
                                    n_error=100 if quick else 400):
        for kind, speed in (("vector", r["vector_per_s"]), ("scalar", 1e6 / r["scalar_us"])):
            rows.append(dict(component="sheet model", variant=f"{r['method']} {kind}",
                             speed=speed, speed_unit="evals/s", error=r["max_rel_error"],
                             error_unit="relative depth error", reference="mpmath 50 digits"))
    scenes = ("step-depth",) if quick else bench_simulation.SCENES
    sim = bench_simulation.measure(scenes, window_cycles=300 if quick else 1000)
    for r in sim["rows"]:
        rows.append(dict(component=f"simulation {r['scene']}", variant=r["variant"],
                         speed=r["realtime_factor"], speed_unit="sim s / wall s",
                         error=r["depth_error_m"], error_unit="m max depth error (shaped)",
                         depth_error_raw_m=r["depth_error_raw_m"],
                         replay_depth_error_m=r.get("replay_depth_error_m"),
                         pull_error_m=r["pull_error_m"], tension_error_N=r["tension_error_N"],
                         cycles_per_s=r["cycles_per_s"], within_tolerance=r["within_tolerance"],
                         bit_identical=r.get("bit_identical"),
                         metric_change=r["metric_change"],
                         reference=f"same scene, full fidelity, 10x finer plant step: "
                                   f"{r['reference']}"))
    for c in sim["cross_check"]:
        rows.append(dict(component=f"simulation {c['scene']}", variant="reference vs Radau",
                         speed=1.0 / (c["s_per_cycle"] * 10_000), speed_unit="sim s / wall s",
                         error=c["depth_error_m"], error_unit="m max depth error (shaped)",
                         pull_error_m=c["pull_error_m"], tension_error_N=c["tension_error_N"],
                         reference="solve_ivp Radau rtol 1e-10 on the continuous plant, "
                                   f"{c['window_cycles']} cycles"))
    for u in sim["solve_ivp"]:
        rows.append(dict(component=f"simulation {u['scene']}",
                         variant=f"solve_ivp {u['method']} {u['rtol']:g}",
                         speed=1.0 / (u["s_per_cycle"] * 10_000), speed_unit="sim s / wall s",
                         error=u["depth_error_m"], error_unit="m max depth error (shaped)",
                         tension_error_N=u["tension_error_N"],
                         ratio_to_ours=u["ratio_to_ours"],
                         reference="the reference, plant only, same inputs and window"))
    sweep = bench_sweep.measure(8 if quick else 24)
    for n, runs_per_s in sweep["runs_per_s"].items():  # the process pool's scaling
        rows.append(dict(component="sweep", variant=f"{n} worker{'s' if n > 1 else ''}",
                         speed=runs_per_s, speed_unit="runs/s",
                         error=0.0 if sweep["same_results"] else float("nan"),
                         error_unit="(same metrics as 1 worker)",
                         ratio=runs_per_s / sweep["runs_per_s"][1],
                         reference=f"1 worker: {sweep['runs_per_s'][1]:.2f} runs/s"))
    builds = bench_build.measure(scenes, repeats=1 if quick else 3)
    for b in builds["rows"]:  # the compiled build beside the pure modules, one run
        rows.append(dict(component=f"build {b['scene']}", variant=f"{b['build']} {b['fidelity']}",
                         speed=b["realtime_factor"], speed_unit="sim s / wall s",
                         error=0.0 if b["same_as_pure"] else float("nan"),
                         error_unit="(trace hash equal to the pure build's)",
                         vs_pure_default=b["vs_pure_default"],
                         reference="the pure modules, same scene and fidelity"))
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
    head = next(r for r in sim["rows"]
                if r["scene"] == "step-depth" and r["variant"] == "default")
    reduced = [r for r in sim["rows"] if r["variant"] == "reduced_order"]
    user = bench_simulation.vs_solve_ivp(sim["solve_ivp"], "step-depth")
    flags = [f"{r['scene']} {r['variant']}: depth {r['replay_depth_error_m'] * 1e6:.2f} um, "
             f"tension {r['replay_tension_error_N'] * 1e3:.2f} mN (limits 1 um, 1 mN)"
             for r in sim["rows"] if r["variant"] == "default" and not r["within_tolerance"]]
    return {"headline": {"realtime_factor": head["realtime_factor"],
                         # the plant's own error, its inputs replayed (closed loop: the row)
                         "depth_error_m": head["replay_depth_error_m"],
                         "vs_solve_ivp": user["ratio_to_ours"] if user else None,
                         "reduced_order": [
                             {k: r[k] for k in ("scene", "realtime_factor", "speed_vs_default",
                                                "depth_error_m", "tension_error_N",
                                                "within_tolerance")} for r in reduced]},
            "vs_solve_ivp_setting": f"{user['method']} rtol {user['rtol']:g}" if user else None,
            "rows": rows, "flags": flags, "sweep": sweep, "builds": builds,
            "budget": bench_cycle_budget.measure(repeats=1 if quick else 3, native=not quick),
            "targets": {**bench_build.TARGETS, "depth_error_m": 1e-6,
                        "vs_solve_ivp": 20.0, "sweep_ratio": 1.8,
                        "reduced_speedup": bench_simulation.REDUCED_SPEEDUP,
                        "reduced_error": bench_simulation.REDUCED_TOLERANCE}}


def _feedforward_rows() -> list[dict]:
    import time

    import numpy as np

    from firmware_model.scenes.runner import run_scene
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


#: how each family of points is drawn on the Pareto plot: (marker, colour, label)
_FAMILIES = (("solve_ivp", "s", "tab:gray", "solve_ivp on the plant alone"),
             ("reference vs Radau", "D", "black", "the reference against Radau"),
             ("per-part path", "^", "tab:blue", "per-part path (bit for bit as default)"),
             ("default", "*", "tab:red", "default (10 kHz, fused)"),
             ("reduced_order", "P", "tab:green", "reduced order (1 kHz; error closed loop)"),
             ("", "o", "tab:orange", "other fidelities (every error closed loop)"))


def _family(variant: str) -> tuple[str, str, str]:
    for prefix, marker, colour, label in _FAMILIES:
        if variant.startswith(prefix):
            return marker, colour, label
    raise AssertionError(variant)  # (the empty prefix takes everything)


def plot_pareto(rows: list[dict], path: Path) -> None:
    """Speed against error, log-log: the sheet model's evaluators, and step-depth's
    fidelities (each family its own marker, the default and the reduced order named in the
    legend, every point numbered with its variant in the key below the axes)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    panels = (("sheet model", "evaluations per second", "relative depth error (1)"),
              ("simulation step-depth", "real-time factor (simulated s per wall s)",
               "max depth error where shaped (m)"))
    fig, axes = plt.subplots(1, 2, figsize=(13, 5.8))
    for ax, (comp, xlabel, ylabel) in zip(axes, panels):
        pts = sorted(((r["speed"], max(r["error"], 1e-18), r["variant"]) for r in rows
                      if r["component"] == comp), key=lambda p: -p[0])
        seen = set()
        key = []
        for k, (speed, error, variant) in enumerate(pts, 1):
            marker, colour, label = _family(variant) if comp != "sheet model" else \
                ("o", "tab:purple", "evaluator")
            ax.loglog(speed, error, marker, color=colour, markersize=9,
                      label=None if label in seen else label)
            seen.add(label)
            ax.annotate(str(k), (speed, error), xytext=(4, 4), textcoords="offset points",
                        fontsize=8)
            key.append(f"{k} {variant}")
        front, best = [], float("inf")
        for speed, error, _ in pts:
            if error < best:
                front.append((speed, error))
                best = error
        if front:
            ax.loglog(*zip(*front), "k--", linewidth=0.8, label="Pareto front")
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.set_title(comp)
        ax.legend(fontsize=8, loc="best")
        ax.text(0.0, -0.16, "   ".join(key), transform=ax.transAxes, fontsize=7, va="top",
                wrap=True)
    fig.tight_layout(rect=(0, 0.08, 1, 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)


def reliability_report(quick: bool, scheduler: str | None = None,
                       results: Path | None = None) -> dict:
    from .bench_reliability import run_all
    return run_all(quick, scheduler, results)


def campaign_report(args) -> dict:
    """The campaign alone, sized by ``--sequences``, ``--default-sequences``, ``--sessions``
    and ``--bites``, from ``--seed``: the truth sequences on the reduced order and on the
    default fidelity, and feeding sessions."""
    from ..campaign import (CampaignError, run_campaign, run_on_scheduler, sequence_jobs,
                            session_jobs, summarize)
    if min(args.sequences, args.default_sequences, args.sessions) < 0 or args.bites < 1:
        raise CampaignError("--sequences, --default-sequences and --sessions must be >= 0 "
                            "and --bites >= 1")
    jobs = [*sequence_jobs(args.sequences, seed=args.seed),
            *sequence_jobs(args.default_sequences, seed=args.seed, fidelity="default"),
            *session_jobs(args.sessions, bites=args.bites, seed=args.seed)]
    results = run_on_scheduler(jobs, args.scheduler, args.results) if args.scheduler \
        else run_campaign(jobs, results=args.results)
    return summarize(jobs, results)


def print_margins(rows: list[dict]) -> None:
    """The detector margin table: each detector's peak statistic in ordinary use as a
    fraction of its threshold, per tick and over its debounce, the margin the debounced
    peak leaves, and its latency on its real fault; under it, where that peak was."""
    print(f"{'detector':14s} {'tick':>5s} {'held':>5s} {'margin':>7s}  "
          "latency on its real fault (ms)")
    for r in rows:
        cases = ", ".join(f"{case} {s * 1e3:.0f}" for case, s in r["latency_s"].items())
        flag = "" if r["margin"] >= 0.3 else "  (under 30 %: see protocol/SPEC.md)"
        print(f"{r['detector']:14s} {r['peak']:5.2f} {r['debounced']:5.2f} {r['margin']:7.0%}"
              f"  {cases}{flag}")
        if r["where"]:
            print(f"{'':14s}   held peak: {r['where']}")


def print_held_peaks(parts: dict[str, dict]) -> None:
    """Each detector's debounced peak (of its threshold) in each part of a campaign."""
    names = list(parts)
    labels = [n.replace("truth_sequences_", "sequences ").replace("_", " ") for n in names]
    print(f"{'held peak':18s} " + " ".join(f"{label:>18s}" for label in labels))
    for detector in next(iter(parts.values()))["margins"]:
        print(f"{detector:18s} " + " ".join(
            f"{parts[n]['margins'][detector]['debounced']:18.2f}" for n in names))


def print_margins_by_sheet(by_sheet: dict[str, dict[str, dict]]) -> None:
    """Each detector's debounced peak (of its threshold) on each sheet's sequences."""
    sheets = sorted(by_sheet)
    print(f"{'held peak by sheet':18s} " + " ".join(f"{s:>5s}" for s in sheets))
    for name in next(iter(by_sheet.values()), {}):
        print(f"{name:18s} " + " ".join(f"{by_sheet[s][name]['debounced']:5.2f}"
                                        for s in sheets))


def _print(report: dict) -> None:
    if "rows" in report:
        print(f"{'component':24s} {'variant':26s} {'speed':>12s} {'unit':16s} {'error':>10s} unit")
        for r in report["rows"]:
            print(f"{r['component']:24s} {r['variant']:26s} {r['speed']:12.4g} "
                  f"{r['speed_unit']:16s} {r['error']:10.3g} {r['error_unit']}")
        h = report["headline"]
        t = report["targets"]
        b = report["builds"]
        print(f"headline step-depth: {h['realtime_factor']:.1f}x real time on the "
              f"{'compiled' if b['compiled'] else 'pure'} build, "
              f"{b['compiled_default_vs_pure_default']:.1f}x the pure default (target "
              f"{t['compiled_default_vs_pure_default']:.0f}x compiled), the plant's depth error "
              f"{h['depth_error_m'] * 1e6:.2f} um "
              f"against the reference (target 1 um), {h['vs_solve_ivp'] or float('nan'):.0f}x "
              f"faster than solve_ivp ({report['vs_solve_ivp_setting']}) at no worse error "
              f"(target {t['vs_solve_ivp']:.0f}x); sweep {report['sweep']['ratio']:.2f}x on "
              f"{report['sweep']['workers']} workers (target {t['sweep_ratio']}x)")
        for r in h["reduced_order"]:
            print(f"reduced order {r['scene']}: {r['realtime_factor']:.1f}x real time = "
                  f"{r['speed_vs_default']:.2f}x the default (target "
                  f"{t['reduced_speedup']:.0f}x), depth {r['depth_error_m'] * 1e6:.1f} um, "
                  f"tension {r['tension_error_N'] * 1e3:.1f} mN against the reference run "
                  f"(limits {t['reduced_error']['depth_error_m'] * 1e6:.0f} um, "
                  f"{t['reduced_error']['tension_error_N'] * 1e3:.0f} mN): "
                  f"{'within' if r['within_tolerance'] else 'OUTSIDE'}")
        from .bench_build import print_table as print_builds
        from .bench_cycle_budget import print_table
        print_builds(report["builds"])
        print_table(report["budget"])
        for flag in report["flags"]:
            print(f"FLAG: a scene's default fidelity is outside tolerance: {flag}")
    else:
        for name, truth in report.items():
            if not name.startswith("truth_sequences_"):
                continue
            print(f"truth sequences, {name.rpartition('_')[2]} fidelity: {truth['complete']} "
                  f"complete sequences of {truth['sequences']} started, {truth['steps']} "
                  f"steps, "
                  f"{'clean' if truth['clean'] else str(len(truth['failures'])) + ' failing'} "
                  f"(seeds {truth['seeds'][0]}-{truth['seeds'][-1]}, hypothesis "
                  f"{truth['hypothesis']}: a seed draws the same sequences only on it)")
            for failure in truth["failures"]:
                print(f"--- failing batch (hypothesis seed {failure['seed']}):\n"
                      f"{failure['reproduction']}")
            print_margins_by_sheet(truth["margins_by_sheet"])
        for name, run in report.items():
            if name == "move_matrix":
                print(f"move matrix: {run['moves']} moves in {run['runs']} runs "
                      f"({run['points']} depths), {len(run['violations'])} violations")
            elif name == "feeding_sessions":
                print(f"feeding sessions: {run['moves']} moves in {run['bites']} bites of "
                      f"{run['sessions']} sessions ({run['board_time_s']:.0f} s of board "
                      f"time), {len(run['violations'])} false faults")
            else:
                continue
            for violation in run["violations"]:
                print(f"--- {violation}")
        if "detector_margins" in report:
            print_margins(report["detector_margins"])
            json.dump(report, sys.stdout, indent=2)
            print()
        else:
            print_held_peaks(report)
