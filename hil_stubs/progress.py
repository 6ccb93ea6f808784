"""A one-line progress display for long runs (stderr, so JSON on stdout stays clean)."""
from __future__ import annotations

import sys
import time


class Progress:
    """``with Progress("label", total) as p: p.step()``; prints ``label [k/n] elapsed``."""

    def __init__(self, label: str, total: int, stream=sys.stderr, enabled: bool = True):
        """``enabled`` False counts silently (a test's run)."""
        self.label, self.total, self.stream = label, total, stream
        self.enabled = enabled
        self.done = 0
        self.t0 = time.perf_counter()

    def step(self, what: str = "") -> None:
        self.done += 1
        if not self.enabled:
            return
        elapsed = time.perf_counter() - self.t0
        self.stream.write(f"\r{self.label} [{self.done}/{self.total}] {elapsed:6.1f} s {what:30s}")
        self.stream.flush()

    def __enter__(self) -> "Progress":
        return self

    def __exit__(self, *exc) -> None:
        if not self.enabled:
            return
        self.stream.write(f"\r{self.label}: {self.done}/{self.total} done in "
                          f"{time.perf_counter() - self.t0:.1f} s{' ' * 30}\n")
        self.stream.flush()
