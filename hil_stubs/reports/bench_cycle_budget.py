"""Where a simulated millisecond goes, at default fidelity: the bound on the real-time factor.

A run of ``step-depth`` (homing, then a step and a hold) with the wall time of the 1 kHz parts
taken as they run: the firmware's depth-loop task and the link's service (broadcasts, frames).
The rest is the 10 kHz fused cycle and its hand-overs. A second run holds still with the depth
task and the link switched off, which leaves the 10 kHz arithmetic alone: its real-time factor
is the ceiling no tuning of the 1 kHz parts can pass. 50x real time is 20 us per simulated ms.
A third run takes the reduced order (``Fidelity(rate="depth")``), split the same way. There
the 1 kHz parts both fidelities run (the depth task, the link, the scene's recorder) are half
the tick: they cap the reduced order's speed-up, however cheap its own parts (the plant's
tick, :mod:`firmware_model.sim.reduced_plant`, and the closed-form bridge and estimators),
and the table gives that ceiling and what its own parts may cost for 3x the default. Each
timed part carries a wrapper's cost (~0.3 us a call), so the ratio printed here runs ~0.2x
below the one ``kirispoon report speed`` measures on whole scenes.

On the compiled build (:mod:`firmware_model.compiled`) the parts' methods are native and
cannot be wrapped, so the wrapped split is taken on the pure modules, in a child process
with ``KIRISPOON_PURE=1``; the compiled build's whole millisecond at both fidelities is
given beside it, split by part from the C-level profile
(:mod:`hil_stubs.reports.native_profile`, ``py-spy --native``).

``python -m hil_stubs.reports.bench_cycle_budget [--json]``.
"""
from __future__ import annotations

import json
import sys
import time
from unittest import mock

import firmware_model
from firmware_model.firmware.axis import Firmware
from firmware_model.plant import FIDELITIES, Fidelity
from firmware_model.scenes.runner import run_scene
from firmware_model.scenes.recorder import Recorder
from firmware_model.sim import reduced_cycle
from firmware_model.sim.simulator import Simulator

#: wall microseconds per simulated millisecond at 50x real time
BUDGET_50X_US = 20.0


def _timed_method(cls, name: str, totals: dict):
    """Patch ``cls.name`` to add its wall time to ``totals[name]``."""
    original = getattr(cls, name)

    def timed(self, *args, **kwargs):
        t0 = time.perf_counter()
        try:
            return original(self, *args, **kwargs)
        finally:
            totals[name] += time.perf_counter() - t0
    return mock.patch.object(cls, name, timed)


def _timed_plant_tick(totals: dict):
    """Patch the reduced order's plant tick (built per run) to add its wall time to
    ``totals["plant_tick"]``."""
    build = reduced_cycle.plant_tick

    def timed_build(plant):
        tick = build(plant)

        def timed(*args):
            t0 = time.perf_counter()
            try:
                return tick(*args)
            finally:
                totals["plant_tick"] += time.perf_counter() - t0
        return timed
    return mock.patch.object(reduced_cycle, "plant_tick", timed_build)


def _ten_khz_alone(cycles: int = 20_000) -> float:
    """Wall us per simulated ms of the fused cycle holding still, with nothing at 1 kHz."""
    sim = Simulator()
    sim.run_until(lambda s: s.firmware.homed and s.firmware.state.name == "READY", 5.0)
    sim.firmware.move_to(3e-3, 0.015)
    sim.run_for(0.3)
    with mock.patch.object(Firmware, "depth_task", lambda self: None), \
            mock.patch.object(Simulator, "link_task", lambda self, periodic=True: None):
        best = float("inf")
        for _ in range(3):
            t0 = time.perf_counter()
            sim.step(cycles)
            best = min(best, time.perf_counter() - t0)
    return best / (cycles / 10) * 1e6


def _split(scene: str, repeats: int, fidelity: Fidelity) -> dict:
    """The best of ``repeats`` runs of ``scene`` at ``fidelity``, split by part."""
    best: tuple[float, dict, int] | None = None
    reduced = fidelity.rate == "depth"
    for _ in range(repeats):
        totals = {"depth_task": 0.0, "link_task": 0.0, "plant_tick": 0.0, "__call__": 0.0}
        with _timed_method(Firmware, "depth_task", totals), \
                _timed_method(Simulator, "link_task", totals), \
                _timed_plant_tick(totals), \
                _timed_method(Recorder, "__call__", totals):
            t0 = time.perf_counter()
            result = run_scene(scene, fidelity=fidelity)
            wall = time.perf_counter() - t0
        if best is None or wall < best[0]:
            best = (wall, totals, result.cycles)
    assert best is not None  # (repeats >= 1)
    wall, totals, cycles = best
    ms = cycles / 10
    parts = {"depth task (1 kHz)": totals["depth_task"],
             "link: frames, broadcasts (1 kHz)": totals["link_task"],
             "scene recorder (1 kHz)": totals["__call__"]}
    shared = sum(parts.values())  # the same code in both fidelities
    if reduced:
        parts["shaft, string, sheet (1 kHz)"] = totals["plant_tick"]
        parts["bridge, estimators in closed form"] = wall - sum(parts.values())
    else:
        parts["10 kHz cycle, hand-overs"] = wall - sum(parts.values())
    rows = [{"part": name, "us_per_ms": t / ms * 1e6, "share": t / wall}
            for name, t in parts.items()]
    return {"us_per_ms": wall / ms * 1e6, "realtime_factor": ms / 1e3 / wall, "rows": rows,
            "shared_us_per_ms": shared / ms * 1e6}


def _compiled_totals(scene: str, repeats: int, native: bool) -> dict:
    """The compiled build's whole millisecond of ``scene`` at both fidelities (best of
    ``repeats``, nothing wrapped), and its split by part from the C-level profile
    (:mod:`.native_profile`: the compiled methods cannot be wrapped) where ``py-spy`` is
    installed and ``native``, or why not."""
    from .native_profile import NativeProfileError, profile
    out = {}
    for name, fidelity in (("default", Fidelity()), ("reduced", FIDELITIES["reduced"])):
        best, cycles = float("inf"), 0
        for _ in range(repeats):
            t0 = time.perf_counter()
            cycles = run_scene(scene, fidelity=fidelity).cycles
            best = min(best, time.perf_counter() - t0)
        ms = cycles / 10
        split: dict = {"parts": [], "why_no_split": "not asked for (a quick run)"}
        try:
            if native:
                split = {"parts": profile(name, seconds=10.0, scene=scene,
                                          duration=30.0)["parts"]}
        except NativeProfileError as exc:
            split["why_no_split"] = str(exc)
        out[name] = {"us_per_ms": best / ms * 1e6, "realtime_factor": ms / 1e3 / best,
                     **split}
    return out


def measure(scene: str = "step-depth", repeats: int = 3, native: bool = True) -> dict:
    """The best of ``repeats`` runs of ``scene``, split by part, at the default fidelity and
    at the reduced order; and the 10 kHz ceiling. On the compiled build: that split on the
    pure modules (a child process), with the compiled build's totals under ``compiled``."""
    if firmware_model.COMPILED:
        pure = firmware_model.compiled.run_pure("hil_stubs.reports.bench_cycle_budget",
                                                "--json", "--scene", scene,
                                                "--repeats", str(repeats))
        return {**pure, "build": "pure (the split), compiled (totals)",
                "compiled": _compiled_totals(scene, repeats, native)}
    default = _split(scene, repeats, Fidelity())
    reduced = _split(scene, repeats, FIDELITIES["reduced"])
    alone = _ten_khz_alone()
    return {"scene": scene, **default, "ten_khz_alone_us_per_ms": alone,
            "ten_khz_alone_realtime_factor": 1e3 / alone, "budget_50x_us_per_ms": BUDGET_50X_US,
            "reduced_order": reduced,
            "reduced_speedup": reduced["realtime_factor"] / default["realtime_factor"],
            # the 1 kHz parts both fidelities run (the firmware's depth task, the link, the
            # recorder) bound the reduced order's speed-up even if its own parts cost nothing
            "reduced_speedup_ceiling": default["us_per_ms"] / reduced["shared_us_per_ms"],
            # what the reduced order's own parts may cost for 3x the default
            "reduced_own_budget_3x_us_per_ms": default["us_per_ms"] / 3.0
            - reduced["shared_us_per_ms"], "build": "pure"}


def print_table(out: dict) -> None:
    print(f"cycle budget on the {out['build']} build")
    print(f"{out['scene']}: {out['us_per_ms']:.1f} us per simulated ms = "
          f"{out['realtime_factor']:.1f}x real time (50x: {out['budget_50x_us_per_ms']:.0f} us)")
    print(f"  {'part':36s} {'us/ms':>7s} {'share':>6s}")
    for r in out["rows"]:
        print(f"  {r['part']:36s} {r['us_per_ms']:7.1f} {r['share'] * 100:5.0f}%")
    print(f"  the 10 kHz cycle alone, holding, nothing at 1 kHz: "
          f"{out['ten_khz_alone_us_per_ms']:.1f} us/ms = "
          f"{out['ten_khz_alone_realtime_factor']:.1f}x (the ceiling)")
    red = out["reduced_order"]
    print(f"reduced order: {red['us_per_ms']:.1f} us per simulated ms = "
          f"{red['realtime_factor']:.1f}x real time = {out['reduced_speedup']:.2f}x the "
          f"default (target 3x)")
    for r in red["rows"]:
        print(f"  {r['part']:36s} {r['us_per_ms']:7.1f} {r['share'] * 100:5.0f}%")
    own = red["us_per_ms"] - red["shared_us_per_ms"]
    print(f"  the parts both run ({red['shared_us_per_ms']:.1f} us/ms) cap the speed-up at "
          f"{out['reduced_speedup_ceiling']:.1f}x; for 3x the reduced order's own parts "
          f"({own:.1f} us/ms) must cost {out['reduced_own_budget_3x_us_per_ms']:.1f}")
    for name, row in out.get("compiled", {}).items():
        print(f"compiled, {name}: {row['us_per_ms']:.1f} us per simulated ms = "
              f"{row['realtime_factor']:.1f}x real time; by part, from the C-level profile "
              f"(30 s of board time a run):")
        for r in row["parts"]:
            print(f"  {r['part']:36s} {r['us_per_ms']:7.2f} {r['share'] * 100:5.0f}%")
        if not row["parts"]:
            print(f"  (no C-level split: {row['why_no_split']})")


def main(argv: list[str] | None = None) -> None:
    import argparse
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="one JSON object on stdout")
    ap.add_argument("--scene", default="step-depth")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args(argv)
    out = measure(args.scene, args.repeats)
    if args.json:
        json.dump(out, sys.stdout)
        print()
    else:
        print_table(out)


if __name__ == "__main__":
    main()
