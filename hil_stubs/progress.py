"""A one-line progress display for long runs (stderr, so JSON on stdout stays clean)."""
from __future__ import annotations

import sys
import time


class Progress:
    """``with Progress("label", total) as p: p.step()``; prints ``label [k/n] elapsed``:
    on a terminal one line rewritten in place, to a file or a pipe one line per step."""

    def __init__(self, label: str, total: int, stream=sys.stderr, enabled: bool = True):
        """``enabled`` False counts silently (a test's run)."""
        self.label, self.total, self.stream = label, total, stream
        self.enabled = enabled
        isatty = getattr(stream, "isatty", None)
        self.in_place = bool(isatty and isatty())
        self.done = 0
        self.t0 = time.perf_counter()

    def step(self, what: str = "") -> None:
        self.done += 1
        if not self.enabled:
            return
        elapsed = time.perf_counter() - self.t0
        line = f"{self.label} [{self.done}/{self.total}] {elapsed:6.1f} s "
        self.stream.write(f"\r{line}{what:30s}" if self.in_place else f"{line}{what}\n")
        self.stream.flush()

    def __enter__(self) -> "Progress":
        return self

    def __exit__(self, *exc) -> None:
        if not self.enabled:
            return
        done = f"{self.label}: {self.done}/{self.total} done in " \
            f"{time.perf_counter() - self.t0:.1f} s"
        self.stream.write(f"\r{done}{' ' * 30}\n" if self.in_place else f"{done}\n")
        self.stream.flush()
