"""A campaign's jobs: each an independent, seeded run whose result is plain data.

Three kinds, each a report's unit of work:

* ``sequences``: a batch of random truth sequences (``examples, hypothesis seed,
  fidelity``: :func:`hil_stubs.reports.truth_sequences.run_batch`);
* ``matrix``: one run of the move matrix (``fidelity, food, speed, points, sheet``:
  :func:`hil_stubs.reports.move_matrix.run_matrix`);
* ``session``: one feeding session (``seed, bites, fidelity``:
  :func:`hil_stubs.reports.feeding_session.run_session`).

A job's :attr:`Job.id` is its kind and arguments, so the same job is the same line of a
results file on any machine, and a worker needs only this package installed to run it.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Union

from ..errors import HilError

#: a job argument: what JSON carries unchanged (a results file stores the id)
Arg = Union[str, int, float, None]
KINDS = ("sequences", "matrix", "session")


class JobError(HilError, ValueError):
    """A job of an unknown kind, or with arguments its kind does not take."""


@dataclass(frozen=True)
class Job:
    """One unit of a campaign: ``kind`` (one of :data:`KINDS`) and its arguments."""

    kind: str
    args: tuple[Arg, ...]

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise JobError(f"job kind must be one of {', '.join(KINDS)}, not {self.kind!r}")

    @property
    def id(self) -> str:
        """The job's name in a results file: its kind and its arguments, as JSON."""
        return f"{self.kind}{json.dumps(list(self.args))}"


def execute(job: Job) -> dict:
    """Run ``job`` in this process (a worker's entry point): its result, plain data."""
    if job.kind == "sequences":
        from ..reports.truth_sequences import run_batch
        examples, seed, fidelity = job.args
        return run_batch((int(examples), int(seed), str(fidelity)))  # type: ignore[arg-type]
    if job.kind == "matrix":
        from ..reports.move_matrix import run_matrix
        fidelity, food, speed, points, sheet = job.args
        return {"fidelity": fidelity, "food": food, "speed": speed, "sheet": sheet,
                **run_matrix(str(fidelity), None if food is None else str(food),
                             None if speed is None else float(speed),
                             int(points), str(sheet))}  # type: ignore[arg-type]
    from ..reports.feeding_session import run_session
    seed, bites, fidelity = job.args
    return run_session(int(seed), int(bites), str(fidelity))  # type: ignore[arg-type]


def sequence_jobs(total: int, batch: int = 50, seed: int = 0,
                  fidelity: str = "reduced") -> list[Job]:
    """``total`` truth sequences in batches of ``batch`` (hypothesis seeds ``seed``,
    ``seed + 1``, ...)."""
    return [Job("sequences", (min(batch, total - k), seed + i, fidelity))
            for i, k in enumerate(range(0, total, batch))]


def matrix_jobs(points: int, fidelities: tuple[str, ...], speeds: tuple[float | None, ...],
                sheets: tuple[str, ...] = ("E",)) -> list[Job]:
    """The move matrix of a ``points``-depth grid for every sheet, fidelity, food and speed
    (m/s, None the driver's default)."""
    from ..reports.move_matrix import FOOD_CHOICES
    return [Job("matrix", (fidelity, food, speed, points, sheet)) for sheet in sheets
            for fidelity in fidelities for food in FOOD_CHOICES for speed in speeds]


def session_jobs(count: int, bites: int = 20, seed: int = 0,
                 fidelity: str = "reduced") -> list[Job]:
    """``count`` feeding sessions of ``bites`` bites (seeds ``seed``, ``seed + 1``, ...)."""
    return [Job("session", (seed + k, bites, fidelity)) for k in range(count)]


def campaign_jobs(quick: bool = False, seed: int = 0) -> list[Job]:
    """The reliability report's campaign: the truth sequences on both fidelities, the move
    matrix on every sheet, and feeding sessions (``quick``: a few of each, for a check
    under two minutes)."""
    from ..reports.bench_reliability import FEEDING_SESSIONS, TRUTH_SEQUENCES
    from ..reports.move_matrix import SPEEDS, TOP_SPEED
    from firmware_model.sheet.kirigami import SHEETS
    if quick:
        return [*(job for fidelity in TRUTH_SEQUENCES
                  for job in sequence_jobs(4, batch=4, seed=seed, fidelity=fidelity)),
                *matrix_jobs(2, ("reduced",), (None, TOP_SPEED)),
                *session_jobs(2, bites=3, seed=seed)]
    return [*(job for fidelity, total in TRUTH_SEQUENCES.items()
              for job in sequence_jobs(total, seed=seed, fidelity=fidelity)),
            *matrix_jobs(6, ("reduced", "default"), SPEEDS, tuple(sorted(SHEETS))),
            *session_jobs(FEEDING_SESSIONS, seed=seed)]
