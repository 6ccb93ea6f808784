"""Scene-level speed against its targets: ``step-depth`` for 30 s of board time, the scene
recorder in, best of 5, at both fidelities, on the build that is installed.

The targets (issue #42): the reduced order at least 500x real time and the default at least
150x, compiled. Beside each, the C-level profile's split by part
(:mod:`hil_stubs.reports.native_profile`, when ``py-spy`` is installed) says where the
millisecond goes, so a target out of reach shows why.

``python -m benchmarks.bench_scene_speed [--repeats 5] [--duration 30] [--profile] [--json]``
"""
from __future__ import annotations

import argparse
import json
import sys
import time

import firmware_model
from firmware_model.plant import FIDELITIES
from firmware_model.scenes.runner import run_scene
from hil_stubs.progress import Progress

#: x real time, compiled, at scene level
TARGETS = {"reduced": 500.0, "default": 150.0}


def measure(repeats: int = 5, duration: float = 30.0, scene: str = "step-depth") -> list[dict]:
    """Each fidelity's best of ``repeats`` runs of ``scene`` for ``duration`` s of board
    time: wall s, µs per simulated ms, x real time, and its target."""
    rows = []
    with Progress("scene speed", repeats * len(TARGETS)) as prog:
        for fidelity, target in TARGETS.items():
            best = float("inf")
            for _ in range(repeats):
                t0 = time.perf_counter()
                result = run_scene(scene, fidelity=FIDELITIES[fidelity], duration=duration)
                best = min(best, time.perf_counter() - t0)
                prog.step(f"{fidelity} {best:.3f} s")
            ms = result.cycles / 10
            rows.append({"fidelity": fidelity, "scene": scene, "board_s": ms / 1e3,
                         "wall_s": best, "us_per_ms": best / ms * 1e6,
                         "realtime_factor": ms / 1e3 / best, "target": target,
                         "of_target": ms / 1e3 / best / target})
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--duration", type=float, default=30.0, help="s of board time")
    ap.add_argument("--profile", action="store_true", help="and the C-level split by part "
                    "(py-spy, 20 s a fidelity)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    rows = measure(args.repeats, args.duration)
    profiles = []
    if args.profile:
        from hil_stubs.reports.native_profile import profile
        profiles = [profile(row["fidelity"], duration=args.duration) for row in rows]
    if args.json:
        print(json.dumps({"compiled": firmware_model.COMPILED, "rows": rows,
                          "profiles": profiles}))
        return 0
    build = "compiled" if firmware_model.COMPILED else "pure"
    print(f"step-depth, {args.duration:.0f} s of board time, best of {args.repeats}, "
          f"recorder in, {build} build")
    print(f"{'fidelity':10s} {'wall s':>8s} {'us/ms':>7s} {'x real':>7s} {'target':>7s} "
          f"{'of it':>6s}")
    for r in rows:
        print(f"{r['fidelity']:10s} {r['wall_s']:8.3f} {r['us_per_ms']:7.2f} "
              f"{r['realtime_factor']:7.0f} {r['target']:7.0f} {r['of_target']:6.2f}")
    from hil_stubs.reports.native_profile import print_profile
    for out in profiles:
        print_profile(out, functions=12)
    return 0


if __name__ == "__main__":
    sys.exit(main())
