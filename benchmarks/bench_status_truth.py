"""What the status reports against the plant's truth: each estimate's error, by situation.

``python -m benchmarks.bench_status_truth`` runs scenes on the in-process simulator and, at
every 1 ms tick, compares what the status would report (depth, pull, tension, squeeze) with
the plant's own state. protocol/SPEC.md quotes these figures.
"""
from __future__ import annotations

import numpy as np

import protocol as p
from firmware_model.scenes.runner import run_scene
from firmware_model.sim.truth import true_pull
from hil_stubs.progress import Progress

#: scenes and what each shows: moves and holds without food, grips on every study food
SCENES = ("step-depth", "bench-pull", "open-close", "rehome-from-hold", "grasp-grape",
          "grasp-cheese", "grasp-sausage", "grasp-almond")


def _situation(fw, plant) -> str | None:
    if not fw.homed or fw.state in (p.State.FAULT, p.State.HOMING, p.State.BOOT):
        return None
    if fw.contact:
        return "gripping" if fw.state is p.State.HOLDING else None
    return "holding" if fw.state is p.State.HOLDING else (
        "moving" if fw.state is p.State.MOVING else "ready")


def measure(scenes=SCENES) -> dict:
    """Per situation and field: median, 90th percentile and largest absolute error."""
    errors: dict[str, dict[str, list[float]]] = {}
    def record(sim) -> None:
        fw, plant = sim.firmware, sim.plant
        where = _situation(fw, plant)
        if where is None:
            return
        s = plant.state
        sheet = fw.sheet
        true_depth = float(sheet.depth(min(max(s.dx, 0.0), sheet.dx_max * 0.999)))
        row = errors.setdefault(where, {"depth_m": [], "dx_m": [], "tension_N": [],
                                        "grip_force_N": []})
        row["depth_m"].append(abs(fw.depth_est - true_depth))
        row["dx_m"].append(abs(fw.dx_meas - true_pull(plant)))
        row["tension_N"].append(abs(fw.reported_tension - s.tension))
        if fw.contact:
            row["grip_force_N"].append(abs(fw.grip_force_est - s.squeeze))

    with Progress("status truth", len(scenes)) as prog:
        for name in scenes:
            run_scene(name, observe=record)
            prog.step(name)
    out = {}
    for where, fields in errors.items():
        out[where] = {name: {"median": float(np.median(v)), "p90": float(np.percentile(v, 90)),
                             "max": float(np.max(v)), "samples": len(v)}
                      for name, v in fields.items() if v}
    return out


def print_table(result: dict) -> None:
    print(f"{'situation':10s} {'field':13s} {'median':>10s} {'p90':>10s} {'max':>10s} samples")
    for where, fields in result.items():
        for name, e in fields.items():
            scale, unit = (1e6, "um") if name.endswith("_m") else (1e3, "mN")
            print(f"{where:10s} {name:13s} {e['median'] * scale:7.1f} {unit} "
                  f"{e['p90'] * scale:7.1f} {unit} {e['max'] * scale:7.1f} {unit} "
                  f"{e['samples']:6d}")


if __name__ == "__main__":
    print_table(measure())
