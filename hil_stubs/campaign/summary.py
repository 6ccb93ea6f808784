"""A campaign's counts and margins from its jobs' results, in the jobs' order (so the same
whatever ran them: a detector's peak that two jobs tie on is the first job's)."""
from __future__ import annotations

from typing import Sequence

import hypothesis

from firmware_model.sim.margins import DetectorMargins
from .jobs import Job


def _margins(results: Sequence[dict]) -> DetectorMargins:
    margins = DetectorMargins()
    for r in results:
        margins.merge(DetectorMargins.from_summary(r["margins"]))
    return margins


def sequences_summary(jobs: Sequence[Job], results: Sequence[dict]) -> dict:
    """Truth-sequence batches: sequences started and complete, rules run, each failing
    batch's shrunk reproduction, margins overall and by sheet, the seeds."""
    by_sheet: dict[str, DetectorMargins] = {}
    for r in results:
        for sheet, summary in r["margins_by_sheet"].items():
            by_sheet.setdefault(sheet, DetectorMargins()).merge(
                DetectorMargins.from_summary(summary))
    failures = [r for r in results if r["failure"]]
    return {"sequences": sum(r["sequences"] for r in results),
            "steps": sum(r["steps"] for r in results), "batches": len(jobs),
            "complete": sum(r["complete"] for r in results),
            "failures": [{"seed": r["seed"], "reproduction": r["failure"]} for r in failures],
            "clean": not failures, "margins": _margins(results).summary(),
            "margins_by_sheet": {sheet: m.summary() for sheet, m in sorted(by_sheet.items())},
            "seeds": [job.args[1] for job in jobs], "hypothesis": hypothesis.__version__}


def matrix_summary(jobs: Sequence[Job], results: Sequence[dict]) -> dict:
    """Move-matrix runs: moves, every violation, margins."""
    violations = [v for r in results for v in r["violations"]]
    return {"points": jobs[0].args[3] if jobs else 0, "runs": len(jobs),
            "sheets": sorted({str(job.args[4]) for job in jobs}),
            "moves": sum(r["moves"] for r in results),
            "violations": violations, "clean": not violations,
            "margins": _margins(results).summary()}


def sessions_summary(jobs: Sequence[Job], results: Sequence[dict]) -> dict:
    """Feeding sessions: sessions, bites and moves, board time (s), every false fault,
    margins."""
    violations = [v for r in results for v in r["violations"]]
    return {"sessions": len(jobs), "bites": sum(r["bites"] for r in results),
            "moves": sum(r["moves"] for r in results),
            "board_time_s": sum(r["board_time_s"] for r in results),
            "violations": violations, "clean": not violations,
            "margins": _margins(results).summary()}


def summarize(jobs: Sequence[Job], results: Sequence[dict]) -> dict:
    """Each part of a campaign: ``truth_sequences_<fidelity>`` for the sequences of each
    fidelity, ``move_matrix`` and ``feeding_sessions``, for the parts it has."""
    parts: dict[str, tuple[list[Job], list[dict]]] = {}
    for job, result in zip(jobs, results):
        name = {"sequences": f"truth_sequences_{job.args[2]}", "matrix": "move_matrix",
                "session": "feeding_sessions"}[job.kind]
        part = parts.setdefault(name, ([], []))
        part[0].append(job)
        part[1].append(result)
    out = {}
    for name, (part_jobs, part_results) in parts.items():
        make = sequences_summary if name.startswith("truth_sequences_") else \
            matrix_summary if name == "move_matrix" else sessions_summary
        out[name] = make(part_jobs, part_results)
    return out
