"""The results file of a campaign: resumable, each job counted once.

JSON lines. The first names the campaign: a fingerprint of its job ids in order and of the
hypothesis version (a seed draws the same sequences only on the same one), so a file is
never resumed by another campaign. Each further line is one job's result, written and
flushed to the disk as the job lands, so a campaign stopped anywhere (a lost worker, a
machine restarted, Ctrl-C) resumes where it stood:

* a torn last line (the process died mid-write) is dropped, and its job runs again;
* a job that landed twice (a worker thought lost that finished after all) counts once: the
  first line stands.
"""
from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path
from typing import Sequence

import hypothesis

from ..errors import HilError
from .jobs import Job


class LedgerError(HilError, ValueError):
    """A results file that belongs to another campaign, or is no results file."""


def fingerprint(jobs: Sequence[Job]) -> str:
    """The campaign ``jobs`` make, on this hypothesis: a hex digest."""
    text = json.dumps([[job.id for job in jobs], hypothesis.__version__])
    return hashlib.sha256(text.encode()).hexdigest()[:16]


class Ledger:
    """The results of ``jobs`` so far, from ``path`` if it exists (None: kept in memory
    only); :meth:`record` appends."""

    def __init__(self, path: Path | None, jobs: Sequence[Job]):
        self.path = path
        self.campaign = fingerprint(jobs)
        self._header = {"campaign": self.campaign, "jobs": len(jobs),
                        "hypothesis": hypothesis.__version__}
        self._results: dict[str, dict] = {}
        if path is not None and path.exists() and path.stat().st_size:
            self._load(path)
        elif path is not None:
            self._append(self._header)

    def _load(self, path: Path) -> None:
        data = path.read_bytes()
        lines = data.split(b"\n")
        torn = lines.pop()  # (after the last newline: empty, or a line cut mid-write)
        if not lines:  # (the first line itself was cut: nothing landed yet)
            path.unlink()
            self._append(self._header)
            return
        try:
            head = json.loads(lines[0]) if lines else None
        except ValueError:
            head = None
        if not isinstance(head, dict) or "campaign" not in head:
            raise LedgerError(f"{path} is not a campaign's results file")
        if head["campaign"] != self.campaign:
            raise LedgerError(
                f"{path} holds the results of another campaign ({head['campaign']}, "
                f"{head.get('jobs')} jobs, hypothesis {head.get('hypothesis')}; this one is "
                f"{self.campaign}): pass another file, or the same jobs")
        for line in lines[1:]:
            entry = json.loads(line)
            self._results.setdefault(entry["job"], entry["result"])
        if torn:
            with open(path, "r+b") as f:
                f.truncate(len(data) - len(torn))

    def _append(self, entry: dict) -> None:
        assert self.path is not None
        with open(self.path, "a", encoding="utf-8") as f:
            f.write(json.dumps(entry) + "\n")
            f.flush()
            os.fsync(f.fileno())

    def record(self, job: Job, result: dict) -> bool:
        """Keep ``result`` of ``job``, unless it is already kept; True if it was new."""
        if job.id in self._results:
            return False
        self._results[job.id] = result
        if self.path is not None:
            self._append({"job": job.id, "result": result})
        return True

    def __contains__(self, job: object) -> bool:
        return isinstance(job, Job) and job.id in self._results

    def __getitem__(self, job: Job) -> dict:
        return self._results[job.id]

    def __len__(self) -> int:
        return len(self._results)
