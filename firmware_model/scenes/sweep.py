"""Run one scene over many parameter sets, on all cores.

Each set is the keyword arguments of :func:`~firmware_model.scenes.runner.run_scene`: a
``fidelity``, a ``seed``, a ``sheet``, ``feedforward``, ``duration`` and firmware parameters
by name (``grip_force=0.4``). Runs are independent and seeded, so the results are the same,
in the same order, on one worker or many. By default the workers are spawned processes (a
forked child of a process with I/O threads can inherit a held lock), so a script that sweeps
must guard its entry point with ``if __name__ == "__main__":`` (each worker imports the main
module); a :class:`Sweeper` keeps its pool, so repeated sweeps pay the interpreter start-up
once. Any :class:`concurrent.futures.Executor` can run the sweep instead (only its
``submit`` is used): a sweep that outgrows this machine passes a dask.distributed
``Client(...).get_executor()`` or another cluster's executor.

>>> with Sweeper(workers=2) as sw:                                     # doctest: +SKIP
...     results = sw.run("grasp-grape", [{"grip_force": g} for g in (0.3, 0.6, 0.9)])
>>> with Sweeper(executor=client.get_executor()) as sw:                # doctest: +SKIP
...     results = sw.run("step-depth", [{"seed": k} for k in range(1000)])
"""
from __future__ import annotations

import multiprocessing
import os
from concurrent.futures import Executor, ProcessPoolExecutor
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
    """Runs scene sweeps on ``executor`` (any :class:`concurrent.futures.Executor`; the
    caller keeps it and shuts it down), or else on a pool of ``workers`` processes of its own
    (default: every core; 1 runs in this process)."""

    def __init__(self, workers: int | None = None, executor: Executor | None = None):
        if executor is not None and not isinstance(executor, Executor):
            raise SweepError(f"executor must be a concurrent.futures.Executor, got "
                             f"{type(executor).__name__}")
        if workers is None:
            workers = os.cpu_count() or 1
        if not (isinstance(workers, int) and workers >= 1):
            raise SweepError(f"workers must be an integer >= 1, got {workers!r}")
        self.workers = workers
        self._owned = executor is None and workers > 1
        self._pool = executor if executor is not None else (ProcessPoolExecutor(
            workers, mp_context=multiprocessing.get_context("spawn")) if workers > 1 else None)

    def run(self, scene: str, param_sets: Sequence[Mapping[str, Any]],
            on_result: Callable[[int, SceneResult], None] | None = None) -> list[SceneResult]:
        """One :func:`run_scene` per parameter set, results in the sets' order;
        ``on_result(index, result)`` as each finishes in order (for progress)."""
        if scene not in SCENES:
            raise SweepError(f"unknown scene {scene!r}; known: {', '.join(SCENES)}")
        jobs = [(scene, dict(params)) for params in param_sets]
        if self._pool is None:
            results: Iterable[SceneResult] = map(_one, jobs)
        elif self._owned:  # a few jobs per hand-over: fewer round trips through its queues
            results = self._pool.map(_one, jobs, chunksize=max(1, len(jobs) //
                                                               (4 * self.workers)))
        else:  # someone else's executor: its abstract interface only, results in order
            results = (future.result() for future in
                       [self._pool.submit(_one, job) for job in jobs])
        out = []
        for k, result in enumerate(results):
            out.append(result)
            if on_result is not None:
                on_result(k, result)
        return out

    def close(self) -> None:
        """Shut its own pool down (a caller's executor stays the caller's)."""
        if self._owned and self._pool is not None:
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
