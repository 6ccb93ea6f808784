"""Replay the firmware's zero-order-hold outputs through other plants: a plant's own error.

Comparing two fidelities in closed loop mixes two things: how wrong each plant step is, and
how differently the firmware reacts to that (an encoder edge crossed one cycle later changes
every cycle after it). Replaying the bridge inputs one run recorded (duty and enable, every
cycle) through another plant, open loop, measures the first alone. The reference is the same
plant with 10 substeps a cycle; it is itself checked against ``solve_ivp`` (Radau) on the
continuous equations (:mod:`firmware_model.plant.continuous`) over a window of the scene.

Errors are the largest over every cycle (10 kHz), pointwise. The depth error is taken where
the spoon is shaped (reference depth >= 1 mm): near the rest pull ``depth ~ sqrt(dx)``, so
0.3 um of pull there reads as 20 um of depth (the string drawn taut a fraction of a cycle
earlier or later); the error over the whole run is reported beside it, with the pull error.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from firmware_model.sheet.kirigami import DEFAULT_SHEET, Sheet
from firmware_model.plant import Fidelity, Plant
from firmware_model.plant.continuous import ContinuousPlant
from firmware_model.scenes.runner import SceneResult, build_plant, run_scene
from firmware_model.scenes import SCENES

REFERENCE = Fidelity(substeps=10)
#: depth (m) from which the spoon counts as shaped: below it ``depth ~ sqrt(dx)`` and the
#: depth error says more about that slope than about the plant step
SHAPED = 1e-3
Inputs = list[tuple[float, bool]]


@dataclass
class Trajectory:
    """Per-cycle sheet pull ``dx`` (m) and string ``tension`` (N), from cycle ``start``."""

    dx: np.ndarray
    tension: np.ndarray
    start: int = 0


def record(scene: str, fidelity: Fidelity, seed: int = 0) -> tuple[Inputs, SceneResult]:
    """Run ``scene`` closed loop at ``fidelity``; return the bridge inputs of every cycle."""
    inputs: Inputs = []
    result = run_scene(scene, fidelity=fidelity, seed=seed, input_log=inputs)
    return inputs, result


def _plant(scene: str, fidelity: Fidelity, seed: int) -> Plant:
    return build_plant(SCENES[scene], DEFAULT_SHEET, fidelity, seed)


def replay(scene: str, inputs: Inputs, fidelity: Fidelity, start: int = 0,
           stop: int | None = None, seed: int = 0) -> tuple[Trajectory, Plant]:
    """Step a fresh plant of ``scene`` at ``fidelity`` through ``inputs``; record cycles
    ``start`` to ``stop``. Returns the trajectory and the plant as it ends."""
    plant = _plant(scene, fidelity, seed)
    stop = len(inputs) if stop is None else stop
    dx = np.empty(stop - start)
    tension = np.empty(stop - start)
    s = plant.state
    for k, (duty, enabled) in enumerate(inputs[:stop]):
        plant.step(duty, enabled)
        if k >= start:
            dx[k - start], tension[k - start] = s.dx, s.tension
    return Trajectory(dx, tension, start), plant


def replay_continuous(scene: str, inputs: Inputs, start: int, stop: int,
                      method: str = "Radau", rtol: float = 1e-10,
                      seed: int = 0) -> tuple[Trajectory, float, float]:
    """Integrate the continuous plant with solve_ivp over cycles ``start``..``stop``, from
    the reference plant's state at ``start``. Returns the trajectory, the wall seconds per
    cycle and the right-hand-side evaluations per cycle."""
    _, ref_plant = replay(scene, inputs, REFERENCE, start, start, seed)
    s = ref_plant.state
    y = np.array([s.current, s.speed, s.angle, s.dx])
    model = ContinuousPlant(_plant(scene, Fidelity(), seed), method=method, rtol=rtol)
    dt = ref_plant.dt
    n = stop - start
    dx, tension = np.empty(n), np.empty(n)
    t0 = time.perf_counter()
    for k, (duty, enabled) in enumerate(inputs[start:stop]):
        y = model.step(y, duty, enabled, dt)
        dx[k], tension[k] = y[3], model.tension(y)
    wall = time.perf_counter() - t0
    return Trajectory(dx, tension, start), wall / n, model.evaluations / n


def _depth(sheet: Sheet, dx: np.ndarray) -> np.ndarray:
    return sheet.depth(np.clip(dx, 0.0, sheet.last_pull))


def compare(a: Trajectory, ref: Trajectory, sheet: Sheet = DEFAULT_SHEET) -> dict:
    """Errors of ``a`` against ``ref`` over the cycles both cover (SI units): the largest
    pointwise depth error where the spoon is shaped (reference depth >= ``SHAPED`` m) and
    everywhere (``depth_error_raw_m``), and the largest pull and tension errors."""
    lo = max(a.start, ref.start)
    hi = min(a.start + a.dx.size, ref.start + ref.dx.size)
    ax, rx = a.dx[lo - a.start:hi - a.start], ref.dx[lo - ref.start:hi - ref.start]
    at = a.tension[lo - a.start:hi - a.start]
    rt = ref.tension[lo - ref.start:hi - ref.start]
    ad, rd = _depth(sheet, ax), _depth(sheet, rx)
    shaped = rd >= SHAPED
    err = np.abs(ad - rd)
    return {"depth_error_m": float(np.max(err[shaped] if shaped.any() else err)),
            "depth_error_raw_m": float(np.max(err)),
            "pull_error_m": float(np.max(np.abs(ax - rx))),
            "tension_error_N": float(np.max(np.abs(at - rt)))}
