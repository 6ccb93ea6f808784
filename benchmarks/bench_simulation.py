"""Simulation speed against error: each fidelity a scene may choose, against the reference.

The reference is the same scene at full fidelity with a 10x finer plant step (10 plant
substeps per 10 kHz firmware cycle). For each variant it prints the real-time factor
(simulated s per wall s), cycles per second, the largest depth and tension deviation from the
reference trajectory, and the change in the scene's metrics.
``python -m benchmarks.bench_simulation [--quick]``.
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from firmware_model.plant import Fidelity
from firmware_model.scene_runner import run_scene
from hil_stubs.progress import Progress

VARIANTS: dict[str, Fidelity] = {
    "default": Fidelity(),
    "quasi_static_electrical": Fidelity(electrical="quasi_static"),
    "rigid_string": Fidelity(string="rigid"),
    "no_friction": Fidelity(friction=False),
    "sensor_noise": Fidelity(sensor_noise=True),
    "substeps_2": Fidelity(substeps=2),
}
REFERENCE = Fidelity(substeps=10)
SCENES = ("step-depth", "grasp-grape", "bench-pull")


def _run(scene: str, fid: Fidelity):
    t0 = time.perf_counter()
    res = run_scene(scene, fidelity=fid)
    wall = time.perf_counter() - t0
    return res, wall


def measure(scenes=SCENES, variants=None, show: bool = True) -> list[dict]:
    variants = variants or VARIANTS
    rows = []
    total = len(scenes) * (len(variants) + 1)
    prog = Progress("simulation", total) if show else None
    for scene in scenes:
        ref, _ = _run(scene, REFERENCE)
        if prog:
            prog.step(f"{scene} reference")
        ra = ref.trace.arrays()
        for name, fid in variants.items():
            res, wall = _run(scene, fid)
            a = res.trace.arrays()
            n = min(len(a["t"]), len(ra["t"]))
            sim_s = res.cycles / 10_000
            rows.append({
                "scene": scene, "variant": name, "realtime_factor": sim_s / wall,
                "cycles_per_s": res.cycles / wall,
                "depth_error_m": float(np.max(np.abs(a["depth"][:n] - ra["depth"][:n]))),
                "tension_error_N": float(np.max(np.abs(a["tension"][:n] - ra["tension"][:n]))),
                "metrics": res.metrics,
                "metric_change": {k: (v - ref.metrics[k]) for k, v in res.metrics.items()
                                  if isinstance(v, float) and isinstance(ref.metrics.get(k),
                                                                         float)},
            })
            if prog:
                prog.step(f"{scene} {name}")
    if prog:
        prog.__exit__()
    return rows


def print_table(rows: list[dict]) -> None:
    print(f"{'scene':12s} {'variant':24s} {'RTF':>6s} {'cycles/s':>9s} {'depth err um':>13s} "
          f"{'tension err mN':>15s}")
    for r in rows:
        print(f"{r['scene']:12s} {r['variant']:24s} {r['realtime_factor']:6.1f} "
              f"{r['cycles_per_s']:9.0f} {r['depth_error_m'] * 1e6:13.3f} "
              f"{r['tension_error_N'] * 1e3:15.3f}")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="step-depth only")
    args = ap.parse_args(argv)
    print_table(measure(("step-depth",) if args.quick else SCENES))


if __name__ == "__main__":
    main()
