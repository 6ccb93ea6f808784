"""The fused cycle against the parts' own methods, on the build installed: whether the fused
cycle still earns its place.

:mod:`firmware_model.sim.fused_cycle` runs the default fidelity's 10 kHz cycle as one
function over the parts' state; :meth:`~firmware_model.sim.simulator.Simulator.cycle_once`
runs the same arithmetic through the parts' methods (its reference: the same trace hash).
Compiled with mypyc, a call between the package's modules is a C call, so the per-part path
may come near the fused one. The rule this table decides (issue 40): within 20 % of the
fused cycle, the fused cycle goes; further, it stays, a schedule over the kernels.

``python -m hil_stubs.reports.bench_fused [--json]``: each scene's wall time per simulated
second on both paths (the best of ``REPEATS``), their ratio, and whether the build is
compiled.
"""
from __future__ import annotations

import json
import sys
import time

from firmware_model import compiled
from firmware_model.firmware.config import BoardConfig
from firmware_model.scenes.runner import run_scene
from hil_stubs.reports.bench_build import trace_hash

#: the scenes timed: a step and a hold, a close on food, and a release
SCENES = ("step-depth", "depth-into-grape", "open-close")
#: runs of each, the best kept (the least disturbed by the machine's other work)
REPEATS = 3
#: the per-part path's slowdown under which the fused cycle is not worth its code
KEEP_FUSED_ABOVE = 1.20


def _seconds_per_simulated_second(scene: str, fused: bool) -> tuple[float, str]:
    """Best wall seconds per simulated second over :data:`REPEATS` runs, and the trace's
    hash (equal on both paths: the same arithmetic)."""
    best, digest = float("inf"), ""
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        result = run_scene(scene, fused=fused)
        wall = time.perf_counter() - t0
        best = min(best, wall * BoardConfig().pwm_rate / result.cycles)
        digest = trace_hash(result)
    return best, digest


def table() -> list[dict]:
    rows = []
    for scene in SCENES:
        fused, h_fused = _seconds_per_simulated_second(scene, True)
        parts, h_parts = _seconds_per_simulated_second(scene, False)
        rows.append({"scene": scene, "fused_s_per_s": fused, "parts_s_per_s": parts,
                     "ratio": parts / fused, "same_trace": h_fused == h_parts})
    return rows


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    rows = table()
    build = "compiled" if compiled.COMPILED else "pure"
    worst = max(r["ratio"] for r in rows)
    verdict = "delete the fused cycle" if worst <= KEEP_FUSED_ABOVE else \
        "keep the fused cycle, a schedule over the kernels"
    if "--json" in argv:
        print(json.dumps({"build": build, "rows": rows, "worst_ratio": worst,
                          "verdict": verdict}, indent=1))
        return 0
    print(f"build: {build}")
    print(f"{'scene':18s} {'fused s/s':>10s} {'parts s/s':>10s} {'parts/fused':>12s} same trace")
    for r in rows:
        print(f"{r['scene']:18s} {r['fused_s_per_s']:10.3f} {r['parts_s_per_s']:10.3f} "
              f"{r['ratio']:12.2f} {r['same_trace']}")
    print(f"worst ratio {worst:.2f} (threshold {KEEP_FUSED_ABOVE:.2f}): {verdict}")
    return 0 if all(r["same_trace"] for r in rows) else 1


if __name__ == "__main__":
    raise SystemExit(main())
