"""Run one scene over many parameter sets, on all cores.

Each set is the keyword arguments of :func:`~firmware_model.scenes.runner.run_scene`: a
``fidelity``, a ``seed``, a ``sheet``, ``feedforward``, ``duration`` and firmware parameters
by name (``grip_force=0.4``). Runs are independent and seeded, so the results are the same,
in the same order, on one worker or many. Workers are spawned processes (a forked child of a
process with I/O threads can inherit a held lock), so a script that sweeps must guard its
entry point with ``if __name__ == "__main__":`` (each worker imports the main module); a
:class:`Sweeper` keeps its pool, so repeated sweeps pay the interpreter start-up once.

>>> with Sweeper(workers=2) as sw:                                     # doctest: +SKIP
...     results = sw.run("grasp-grape", [{"grip_force": g} for g in (0.3, 0.6, 0.9)])
"""
from __future__ import annotations

import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor
from typing import Any, Callable, Iterable, Mapping, Sequence

from ..errors import FirmwareModelError
from .catalog import SCENES
from .runner import SceneResult, run_scene


class SweepError(FirmwareModelError, ValueError):
    """A sweep that cannot start: an unknown scene, or a worker count below 1."""


def _one(job: tuple[str, Mapping[str, Any]]) -> SceneResult:
    scene, params = job
    return run_scene(scene, **params)


class Sweeper:
    """A pool of ``workers`` processes (default: every core) that runs scene sweeps."""

    def __init__(self, workers: int | None = None):
        if workers is None:
            workers = os.cpu_count() or 1
        if not (isinstance(workers, int) and workers >= 1):
            raise SweepError(f"workers must be an integer >= 1, got {workers!r}")
        self.workers = workers
        self._pool = ProcessPoolExecutor(
            workers, mp_context=multiprocessing.get_context("spawn")) if workers > 1 else None

    def run(self, scene: str, param_sets: Sequence[Mapping[str, Any]],
            on_result: Callable[[int, SceneResult], None] | None = None) -> list[SceneResult]:
        """One :func:`run_scene` per parameter set, results in the sets' order;
        ``on_result(index, result)`` as each finishes in order (for progress)."""
        if scene not in SCENES:
            raise SweepError(f"unknown scene {scene!r}; known: {', '.join(SCENES)}")
        jobs = [(scene, dict(params)) for params in param_sets]
        # a few jobs per hand-over: fewer round trips through the pool's queues
        chunk = max(1, len(jobs) // (4 * self.workers))
        results: Iterable[SceneResult] = (self._pool.map(_one, jobs, chunksize=chunk)
                                          if self._pool else map(_one, jobs))
        out = []
        for k, result in enumerate(results):
            out.append(result)
            if on_result is not None:
                on_result(k, result)
        return out

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown()

    def __enter__(self) -> "Sweeper":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def sweep(scene: str, param_sets: Sequence[Mapping[str, Any]],
          workers: int | None = None) -> list[SceneResult]:
    """:meth:`Sweeper.run` on a pool made for this one sweep."""
    with Sweeper(workers) as sweeper:
        return sweeper.run(scene, param_sets)
