"""Sweep throughput on one core against all: ``firmware_model.scenes.sweep`` on this machine.

Runs the same parameter sets (``grip_force`` and ``seed`` varied) on 1 worker and on every
core, with each pool started and warmed first (the interpreter start-up is paid once per
pool, not per sweep), and checks that both give the same metrics.
``python -m hil_stubs.reports.bench_sweep [--runs N]``.
"""
from __future__ import annotations

import argparse
import os
import time

from firmware_model.scenes.sweep import Sweeper

SCENE = "step-depth"


def measure(runs: int = 16, workers: int | None = None) -> dict:
    """``{"runs", "workers", "runs_per_s": {1: .., n: ..}, "ratio", "same_results"}``."""
    workers = workers or os.cpu_count() or 1
    sets = [{"seed": k, "depth_kp": 550.0 + 10.0 * k} for k in range(runs)]
    speed, metrics = {}, {}
    for n in sorted({1, workers}):
        with Sweeper(n) as sweeper:
            sweeper.run(SCENE, sets[:n])  # start and warm every worker
            t0 = time.perf_counter()
            results = sweeper.run(SCENE, sets)
            speed[n] = runs / (time.perf_counter() - t0)
        metrics[n] = [r.metrics for r in results]
    return {"scene": SCENE, "runs": runs, "workers": workers, "runs_per_s": speed,
            "ratio": speed[workers] / speed[1],
            "same_results": all(m == metrics[1] for m in metrics.values())}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=16)
    out = measure(ap.parse_args(argv).runs)
    for n, s in out["runs_per_s"].items():
        print(f"{n} worker(s): {s:6.2f} {out['scene']} runs/s")
    print(f"ratio {out['ratio']:.2f}x on {out['workers']} workers; "
          f"same results: {out['same_results']}")


if __name__ == "__main__":
    main()
