"""Running a campaign's jobs on an executor, each result into the ledger as it lands.

Only :meth:`concurrent.futures.Executor.submit` is used, so any executor runs a campaign:
by default a pool of spawned processes on this machine's cores, or a dask.distributed
cluster's (:func:`run_on_scheduler`). A job whose future fails (its worker lost: dask's
``KilledWorker``, once the scheduler has given up re-running it itself) is submitted again,
up to ``retries`` times; a local pool a dead worker breaks is replaced, and the jobs it held
run on the new one. Results are kept in the jobs' order, so the counts and the margins are
the same whatever ran them, and on a resume.
"""
from __future__ import annotations

import multiprocessing
import os
from concurrent.futures import (FIRST_COMPLETED, BrokenExecutor, Executor, Future,
                                ProcessPoolExecutor, wait)
from pathlib import Path
from typing import Sequence

from ..errors import HilError
from ..progress import Progress
from .jobs import Job, execute
from .ledger import Ledger


class CampaignError(HilError, RuntimeError):
    """A campaign that cannot go on: a job failed on every try, or no scheduler answers."""


class CampaignInterrupted(CampaignError):
    """The executor broke (a local pool whose worker died): what landed is in the ledger."""


def _land(ledger: Ledger, job: Job, result: dict, prog: Progress,
          totals: dict[str, int]) -> None:
    """Keep ``job``'s ``result``, and count it in the progress line unless it had landed."""
    if not ledger.record(job, result):
        return
    for key in ("sequences", "moves"):
        totals[key] += int(result.get(key, 0))
    prog.step(f"{totals['sequences']} sequences, {totals['moves']} moves")


def _drain(jobs: Sequence[Job], executor: Executor, ledger: Ledger, prog: Progress,
           totals: dict[str, int], retries: int) -> None:
    futures: dict[Future, Job] = {executor.submit(execute, job): job for job in jobs}
    tries = dict.fromkeys(jobs, 1)
    while futures:
        done, _ = wait(futures, return_when=FIRST_COMPLETED)
        for future in done:
            job = futures.pop(future)
            try:
                result = future.result()
            except BrokenExecutor as exc:
                raise CampaignInterrupted(f"the executor broke running {job.id}: {exc}") \
                    from exc
            except Exception as exc:  # (the job's worker lost; a job's own error alike)
                if tries[job] > retries:
                    raise CampaignError(f"{job.id} failed {tries[job]} times, last: "
                                        f"{type(exc).__name__}: {exc}") from exc
                tries[job] += 1
                futures[executor.submit(execute, job)] = job
                continue
            _land(ledger, job, result, prog, totals)


def run_campaign(jobs: Sequence[Job], executor: Executor | None = None,
                 results: Path | None = None, workers: int | None = None,
                 progress: bool = True, retries: int = 2) -> list[dict]:
    """Every job of ``jobs`` not yet in the file ``results`` (None: none kept), on
    ``executor`` (the caller's, left open) or else on ``workers`` spawned processes (default:
    every core; 1 runs in this process); the results in ``jobs``' order. Progress on stderr
    counts the jobs, the sequences and the moves."""
    ledger = Ledger(results, jobs)
    todo = [job for job in jobs if job not in ledger]
    totals = {"sequences": 0, "moves": 0}
    with Progress("campaign", len(jobs), enabled=progress) as prog:
        prog.done = len(jobs) - len(todo)
        if executor is not None:
            _drain(todo, executor, ledger, prog, totals, retries)
        elif (workers or os.cpu_count() or 1) == 1:
            for job in todo:
                _land(ledger, job, execute(job), prog, totals)
        else:
            _run_local(todo, workers or os.cpu_count() or 1, ledger, prog, totals, retries)
    return [ledger[job] for job in jobs]


def _run_local(todo: list[Job], workers: int, ledger: Ledger, prog: Progress,
               totals: dict[str, int], retries: int) -> None:
    """``todo`` on a pool of ``workers`` spawned processes (a forked child of a process with
    I/O threads can inherit a held lock), a new pool for each one a dead worker breaks."""
    for attempt in range(retries + 1):
        pool = ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn"))
        try:
            _drain([job for job in todo if job not in ledger], pool, ledger, prog, totals,
                   retries)
            return
        except CampaignInterrupted:
            if attempt == retries:
                raise
        finally:
            pool.shutdown(cancel_futures=True)


def run_on_scheduler(jobs: Sequence[Job], address: str, results: Path | None = None,
                     progress: bool = True, retries: int = 2,
                     connect_timeout: float = 10.0) -> list[dict]:
    """:func:`run_campaign` on the dask.distributed cluster whose scheduler is at
    ``address`` (``tcp://host:8786``; its workers need this package installed), waiting
    ``connect_timeout`` s for it to answer."""
    try:
        import distributed
    except ImportError as exc:
        raise CampaignError("a scheduler needs dask.distributed: pip install "
                            "'kiri-spoon[cluster]'") from exc
    try:
        client = distributed.Client(address, timeout=connect_timeout)
    except (OSError, TimeoutError) as exc:
        raise CampaignError(f"no dask scheduler answers at {address}: {exc}") from exc
    with client:
        # (pure=False: a job submitted again after its worker was lost is a new task)
        return run_campaign(jobs, executor=client.get_executor(pure=False), results=results,
                            progress=progress, retries=retries)
