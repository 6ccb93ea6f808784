"""The compiled build against the pure modules, side by side, in one run on one machine.

Each scene at both fidelities, best of ``repeats``: here (the build that runs) and in a
child process with ``KIRISPOON_PURE=1`` (the pure modules), with each run's trace hash
(``benchmarks.scene_hashes``'s: metrics and every trace column), so a speed-up is only
counted where the runs are the same bit for bit. The targets: the compiled default at 3x
the pure default, the compiled reduced order at 8x it, and the goal 500x real time for the
reduced order.

``python -m hil_stubs.reports.bench_build [--json]``.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import sys
import time

import firmware_model
from firmware_model.plant import FIDELITIES
from firmware_model.scenes.runner import SceneResult, run_scene

#: the targets of the compiled build (issue: compiled from the same source)
TARGETS = {"compiled_default_vs_pure_default": 3.0, "compiled_reduced_vs_pure_default": 8.0,
           "reduced_realtime_goal": 500.0}
FIDELITY_NAMES = ("default", "reduced")


def trace_hash(result: SceneResult) -> str:
    """SHA-256 (hex) of a run's metrics and every trace column's bytes: equal hashes, equal
    runs bit for bit (``benchmarks.scene_hashes`` hashes every scene with it)."""
    h = hashlib.sha256(json.dumps(result.metrics, sort_keys=True, default=repr).encode())
    for key, values in sorted(result.trace.arrays().items()):
        h.update(key.encode())
        h.update(values.tobytes())
    return h.hexdigest()


def time_here(scenes: tuple[str, ...], repeats: int) -> dict:
    """``{scene: {fidelity: {"wall_s", "realtime_factor", "hash"}}}`` in this process."""
    out: dict = {}
    for scene in scenes:
        for name in FIDELITY_NAMES:
            best, result = float("inf"), None
            for _ in range(repeats):
                t0 = time.perf_counter()
                result = run_scene(scene, fidelity=FIDELITIES[name])
                best = min(best, time.perf_counter() - t0)
            assert result is not None  # (repeats >= 1)
            out.setdefault(scene, {})[name] = {
                "wall_s": best, "realtime_factor": result.cycles / 10_000 / best,
                "hash": trace_hash(result)}
    return out


def measure(scenes: tuple[str, ...] = ("step-depth",), repeats: int = 3) -> dict:
    """Both builds' times and hashes, the speed-ups against the pure default, the targets."""
    here = time_here(scenes, repeats)
    if firmware_model.COMPILED:
        pure = firmware_model.compiled.run_pure("hil_stubs.reports.bench_build", "--here",
                                                "--json", "--repeats", str(repeats), *scenes)
    else:
        pure = here
    rows = []
    for scene in scenes:
        base = pure[scene]["default"]["wall_s"]
        for name in FIDELITY_NAMES:
            for build, runs in (("compiled", here), ("pure", pure)):
                if build == "compiled" and not firmware_model.COMPILED:
                    continue
                run = runs[scene][name]
                rows.append({"scene": scene, "build": build, "fidelity": name,
                             "realtime_factor": run["realtime_factor"],
                             "vs_pure_default": base / run["wall_s"],
                             "same_as_pure": run["hash"] == pure[scene][name]["hash"]})
    head = {r["fidelity"]: r for r in rows if r["scene"] == scenes[0] and
            r["build"] == ("compiled" if firmware_model.COMPILED else "pure")}
    return {"compiled": firmware_model.COMPILED, "reason": firmware_model.compiled.REASON,
            "rows": rows, "targets": TARGETS,
            "compiled_default_vs_pure_default": head["default"]["vs_pure_default"],
            "compiled_reduced_vs_pure_default": head["reduced"]["vs_pure_default"],
            "reduced_realtime_factor": head["reduced"]["realtime_factor"],
            "same_results": all(r["same_as_pure"] for r in rows)}


def print_table(out: dict) -> None:
    print(f"builds ({out['reason']}):")
    print(f"  {'scene':14s} {'build':9s} {'fidelity':8s} {'x real time':>11s} "
          f"{'x pure default':>14s}  same as pure")
    for r in out["rows"]:
        print(f"  {r['scene']:14s} {r['build']:9s} {r['fidelity']:8s} "
              f"{r['realtime_factor']:11.1f} {r['vs_pure_default']:14.2f}  "
              f"{'bit for bit' if r['same_as_pure'] else 'DIFFERENT'}")
    t = out["targets"]
    print(f"  compiled default {out['compiled_default_vs_pure_default']:.1f}x the pure default "
          f"(target {t['compiled_default_vs_pure_default']:.0f}x); compiled reduced order "
          f"{out['compiled_reduced_vs_pure_default']:.1f}x (target "
          f"{t['compiled_reduced_vs_pure_default']:.0f}x), {out['reduced_realtime_factor']:.0f}x "
          f"real time (goal {t['reduced_realtime_goal']:.0f}x)")


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenes", nargs="*", default=["step-depth"])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--json", action="store_true", help="one JSON object on stdout")
    ap.add_argument("--here", action="store_true",
                    help="only this process's build, times and hashes (what the child runs)")
    args = ap.parse_args(argv)
    scenes = tuple(args.scenes)
    out = time_here(scenes, args.repeats) if args.here else measure(scenes, args.repeats)
    if args.json:
        json.dump(out, sys.stdout)
        print()
    else:
        print_table(out)


if __name__ == "__main__":
    main()
