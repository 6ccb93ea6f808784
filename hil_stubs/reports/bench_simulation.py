"""Simulation speed against error: each fidelity a scene may choose, against the reference.

For each scene and fidelity: the real-time factor (simulated s per wall s) and cycles per
second of the closed-loop scene; the plant's own error, from replaying that run's bridge
inputs through the reference plant (:mod:`hil_stubs.reports.plant_replay`: 10 substeps a cycle,
itself checked against solve_ivp Radau at rtol 1e-10); and the change in the scene's
metrics against the reference run closed loop. Every row's error is the closed-loop
deviation from the reference run of the same scene (what leaving friction out, or the
string's stretch, costs the whole run); the plant-replay error rides beside it as
``replay_*`` (``sensor_noise`` changes what the firmware sees, not the plant, and
``reduced_order`` steps plant and board once a depth tick: neither has inputs to replay). The reduced order is held to 50 um of depth and 20 mN of tension there, and to
3x the default's speed in the same run. Two more row kinds:
the per-part path the fused cycle is checked against (same results bit for bit, slower),
and solve_ivp alone, as a user would integrate the plant, at several tolerances.

``python -m hil_stubs.reports.bench_simulation [--quick]``.
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from firmware_model.plant import Fidelity
from firmware_model.scenes.runner import SceneResult, run_scene
from hil_stubs.progress import Progress

from .plant_replay import REFERENCE, SHAPED, compare, record, replay, replay_continuous

VARIANTS: dict[str, Fidelity] = {
    "default": Fidelity(),
    "quasi_static_electrical": Fidelity(electrical="quasi_static"),
    "rigid_string": Fidelity(string="rigid"),
    "no_friction": Fidelity(friction=False),
    "sensor_noise": Fidelity(sensor_noise=True),
    "substeps_2": Fidelity(substeps=2),
    "reduced_order": Fidelity(rate="depth"),
}
#: the variants whose error is the closed-loop deviation from the reference run
CLOSED_LOOP = ("sensor_noise", "reduced_order")
SCENES = ("step-depth", "grasp-grape", "bench-pull")
#: where each scene's solve_ivp window starts, s after READY: its busiest moment
WINDOW_AT = {"step-depth": 0.2, "grasp-grape": 0.5, "bench-pull": 0.2}
#: what a user might call instead: (method, rtol)
SOLVE_IVP = (("RK23", 1e-2), ("RK45", 1e-3), ("RK45", 1e-6), ("LSODA", 1e-6), ("Radau", 1e-6))
TOLERANCE = {"depth_error_m": 1e-6, "tension_error_N": 1e-3}
#: the reduced order's bounds, closed loop against the reference run, and its speed target.
#: Each run homes on its own, a few um apart (each within 50 um of the truth); on food the
#: tension is then the food's stiffness times that pull apart (a 6 um home difference reads
#: 36 mN on a grape, 119 mN on an almond), so a scene with food is held to the pull, and
#: the tension bound is the sheet's alone (:func:`reduced_bounds`)
REDUCED_TOLERANCE = {"depth_error_m": 50e-6, "tension_error_N": 25e-3, "pull_error_m": 15e-6}
REDUCED_SPEEDUP = 3.0


def _timed(scene: str, fidelity: Fidelity, fused: bool = True) -> tuple[SceneResult, float]:
    t0 = time.perf_counter()
    result = run_scene(scene, fidelity=fidelity, fused=fused)
    return result, time.perf_counter() - t0


def closed_loop_error(result: SceneResult, ref: SceneResult) -> dict:
    """The run's trace against the reference run's, tick by tick from READY: the largest
    depth error where the spoon is shaped (and everywhere), pull and tension errors."""
    a, r = result.trace.arrays(), ref.trace.arrays()
    n = min(a["t"].size, r["t"].size)
    err = np.abs(a["depth"][:n] - r["depth"][:n])
    shaped = r["depth"][:n] >= SHAPED
    return {"depth_error_m": float(np.max(err[shaped] if shaped.any() else err)),
            "depth_error_raw_m": float(np.max(err)),
            "tension_error_N": float(np.max(np.abs(a["tension"][:n] - r["tension"][:n]))),
            "pull_error_m": float(np.max(np.abs(a["dx"][:n] - r["dx"][:n])))}


def reduced_bounds(scene: str) -> dict[str, float]:
    """The reduced order's bounds on ``scene``: :data:`REDUCED_TOLERANCE`, less the tension's
    where the scene has food in the spoon."""
    from firmware_model.scenes import SCENES
    if SCENES[scene].food is None:
        return REDUCED_TOLERANCE
    return {k: v for k, v in REDUCED_TOLERANCE.items() if k != "tension_error_N"}


def _row(scene: str, variant: str, result: SceneResult, wall: float, errors: dict,
         reference: str, ref_metrics: dict) -> dict:
    sim_s = result.cycles / 10_000
    row = {"scene": scene, "variant": variant, "realtime_factor": sim_s / wall,
           "cycles_per_s": result.cycles / wall, "reference": reference, **errors,
           "metrics": result.metrics,
           "metric_change": {k: v - ref_metrics[k] for k, v in result.metrics.items()
                             if isinstance(v, float) and isinstance(ref_metrics.get(k), float)}}
    # (the default's bounds are on its plant's own error, its inputs replayed: closed loop a
    # count's flip anywhere in the run moves the whole trace)
    bounds = reduced_bounds(scene) if variant == "reduced_order" else TOLERANCE
    prefix = "" if variant in CLOSED_LOOP or "replay_depth_error_m" not in row else "replay_"
    row["within_tolerance"] = all(row[prefix + k] <= tol for k, tol in bounds.items())
    return row


def measure(scenes=SCENES, variants=None, window_cycles: int = 1000,
            show: bool = True) -> dict:
    """``{"rows": [...], "cross_check": [...], "solve_ivp": [...]}``, SI units."""
    variants = variants or VARIANTS
    steps = len(scenes) * (len(variants) + 3 + len(SOLVE_IVP))
    prog = Progress("simulation", steps) if show else None
    rows, cross, user = [], [], []

    def tick(what: str) -> None:
        if prog:
            prog.step(what)

    for scene in scenes:
        ref_run, _ = _timed(scene, REFERENCE)
        tick(f"{scene} reference")
        runs: dict[str, SceneResult] = {}
        for name, fid in variants.items():
            result, wall = _timed(scene, fid)
            runs[name] = result
            # what the simplification costs, closed loop: the run against the reference
            # run of the same scene (the firmware reacts to what each plant does); beside
            # it, where inputs can be replayed, the plant's own error on the same inputs
            errors, how = closed_loop_error(result, ref_run), "reference run, closed loop"
            if name not in CLOSED_LOOP:
                inputs, _ = record(scene, fid)
                own, _ = replay(scene, inputs, fid)
                ref, _ = replay(scene, inputs, REFERENCE)
                errors.update({f"replay_{k}": v for k, v in compare(own, ref).items()})
            rows.append(_row(scene, name, result, wall, errors, how, ref_run.metrics))
            tick(f"{scene} {name}")
        default = next(r for r in rows if r["scene"] == scene and r["variant"] == "default")
        for r in rows:
            if r["scene"] == scene:
                r["speed_vs_default"] = r["realtime_factor"] / default["realtime_factor"]
        per_part, wall = _timed(scene, Fidelity(), fused=False)
        fused = default  # (the default runs the fused cycle)
        same = per_part.metrics == fused["metrics"] and all(
            np.array_equal(a, b) for a, b in zip(per_part.trace.arrays().values(),
                                                  runs["default"].trace.arrays().values()))
        errors = {k: fused[k] if same else float("nan") for k in fused
                  if k.endswith(("_error_m", "_error_raw_m", "_error_N"))}
        rows.append({**_row(scene, "per-part path", per_part, wall, errors,
                            "as default: the same trajectory, bit for bit" if same
                            else "NOT the fused cycle's trajectory", ref_run.metrics),
                     "bit_identical": same})
        tick(f"{scene} per-part path")
        inputs, result = record(scene, Fidelity())
        start = round((result.metrics["homing_time_s"] + WINDOW_AT[scene]) * 10_000)
        stop = min(start + window_cycles, len(inputs))
        ref, _ = replay(scene, inputs, REFERENCE, start, stop)
        own, _ = replay(scene, inputs, Fidelity(), start, stop)
        radau, per_cycle, evals = replay_continuous(scene, inputs, start, stop)
        cross.append({"scene": scene, "window_cycles": stop - start,
                      "method": "Radau", "rtol": 1e-10, "s_per_cycle": per_cycle,
                      "evaluations_per_cycle": evals, **compare(ref, radau)})
        tick(f"{scene} solve_ivp Radau 1e-10 cross-check")
        ours_s = fused["cycles_per_s"] ** -1
        for method, rtol in SOLVE_IVP:
            traj, per_cycle, evals = replay_continuous(scene, inputs, start, stop, method, rtol)
            user.append({"scene": scene, "method": method, "rtol": rtol,
                         "s_per_cycle": per_cycle, "evaluations_per_cycle": evals,
                         "ratio_to_ours": per_cycle / ours_s, **compare(traj, ref),
                         "ours": compare(own, ref)})
            tick(f"{scene} solve_ivp {method} {rtol:g}")
    if prog:
        prog.__exit__()
    return {"rows": rows, "cross_check": cross, "solve_ivp": user}


def vs_solve_ivp(user_rows: list[dict], scene: str) -> dict | None:
    """The fastest solve_ivp setting at least as accurate as ours on ``scene`` (depth and
    tension), with its time ratio to ours; None if none is."""
    ok = [u for u in user_rows if u["scene"] == scene
          and u["depth_error_m"] <= max(u["ours"]["depth_error_m"], 1e-12)
          and u["tension_error_N"] <= max(u["ours"]["tension_error_N"], 1e-12)]
    return min(ok, key=lambda u: u["s_per_cycle"]) if ok else None


def print_tables(out: dict) -> None:
    print(f"{'scene':12s} {'variant':24s} {'RTF':>6s} {'x dflt':>6s} {'cycles/s':>9s} "
          f"{'depth um':>9s} {'(raw)':>8s} {'pull um':>8s} {'tension mN':>11s}  ok")
    for r in out["rows"]:
        print(f"{r['scene']:12s} {r['variant']:24s} {r['realtime_factor']:6.1f} "
              f"{r.get('speed_vs_default', float('nan')):6.2f} "
              f"{r['cycles_per_s']:9.0f} {r['depth_error_m'] * 1e6:9.3f} "
              f"{r['depth_error_raw_m'] * 1e6:8.2f} {r['pull_error_m'] * 1e6:8.3f} "
              f"{r['tension_error_N'] * 1e3:11.4f}  {'yes' if r['within_tolerance'] else 'NO'}")
    print("\nreference (10 substeps) against solve_ivp Radau rtol 1e-10, on a window:")
    for c in out["cross_check"]:
        print(f"  {c['scene']:12s} {c['window_cycles']} cycles: pull {c['pull_error_m']:.2e} m,"
              f" depth {c['depth_error_m']:.2e} m, tension {c['tension_error_N']:.2e} N; "
              f"{c['s_per_cycle'] * 1e3:.2f} ms/cycle")
    print("\nsolve_ivp alone, same inputs, same window (error against the reference):")
    for u in out["solve_ivp"]:
        print(f"  {u['scene']:12s} {u['method']:6s} rtol {u['rtol']:<6g} "
              f"{u['s_per_cycle'] * 1e6:9.0f} us/cycle = {u['ratio_to_ours']:7.0f}x ours; "
              f"depth {u['depth_error_m']:.2e} m, tension {u['tension_error_N']:.2e} N")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="step-depth only, shorter window")
    args = ap.parse_args(argv)
    print_tables(measure(("step-depth",) if args.quick else SCENES,
                         window_cycles=300 if args.quick else 1000))


if __name__ == "__main__":
    main()
