"""The move matrix: every ordinary move a user makes, swept systematically, under the truth.

For one board (one of the paper's sheets, a fidelity and a food, or none) and one speed,
every ordered pair ``(a, b)`` of a depth grid across the whole stroke (0 to the board's
``depth_limit``) runs as
``set_depth(a)`` then ``set_depth(b)``, and after each pair one of ``open()``, ``close()`` or a
``stop()`` into a move in progress, in turn, so every release out of a grip or a hold comes
up as well as every pull. :class:`firmware_model.sim.truth.TruthMonitor` holds the board to
the plant every 1 ms tick. ``speed`` None is the driver's default (no speed passed: the
``speed_limit`` parameter, 0.12 m/s, and the impact envelope when pulling); the speeds
otherwise run from 1 mm/s to the register map's maximum.

A move that ends anything but HOLDING without a fault, a fault, a driver error or a
:class:`~firmware_model.sim.truth.TruthViolation` is a violation, listed with the move that
made it. The suite runs a coarse grid on both fidelities (``tests/test_move_matrix.py``);
``kirispoon report reliability`` a denser one.
"""
from __future__ import annotations

import itertools
import multiprocessing
import os

import host_driver as hd
from firmware_model.serve.embedded_board import open_board
from firmware_model.plant import FOODS
from firmware_model.sim.margins import DetectorMargins
from firmware_model.sim.truth import TruthMonitor, TruthViolation
from hil_stubs.progress import Progress
from protocol import params as regmap
from protocol.enums import Fault, State

#: m/s: the register map's bound on a move's speed (``speed_limit``'s maximum)
TOP_SPEED = regmap.lookup("speed_limit").maximum
#: the speeds of the matrix: 1 mm/s, the impact envelope's range, fast, the register map's
#: top, and None, the default a user gets by passing none
SPEEDS: tuple[float | None, ...] = (None, 1e-3, 15e-3, 0.05, TOP_SPEED)
#: the suite's foods: none, and each study food
FOOD_CHOICES: tuple[str | None, ...] = (None, *sorted(FOODS))
BETWEEN = ("open", "close", "stop")  #: what runs after each pair, in turn
STOP_AFTER = 0.02  #: s a move runs before the ``stop()`` between pairs stops it


def depth_grid(depth_limit: float, points: int) -> list[float]:
    """``points`` depths (m) evenly across ``[0, depth_limit]``, both ends included."""
    return [depth_limit * k / (points - 1) for k in range(points)]


def move_timeout(spoon: hd.KiriSpoon, speed: float | None) -> float | None:
    """A timeout (s) long enough for any move at ``speed`` (m/s): the whole stroke at that
    speed and 3 s more; None (the driver's own) at the default speed."""
    return None if speed is None else 3.0 + spoon.stroke_limit / speed


def _between(spoon: hd.KiriSpoon, what: str, depth: float, speed: float | None) -> None:
    """``open()``, ``close()``, or a move toward ``depth`` stopped after :data:`STOP_AFTER`."""
    if what == "stop":
        spoon.set_depth(depth, speed=speed, wait=False)
        spoon.link.step(STOP_AFTER)
        spoon.stop()
        spoon.link.step(0.3)  # (braking, then the hold settles)
    else:
        getattr(spoon, what)()


def run_matrix(fidelity: str = "reduced", food: str | None = None,
               speed: float | None = None, points: int = 4, sheet: str = "E") -> dict:
    """Every ordered pair of a ``points``-depth grid at ``speed`` (m/s, or None: the default)
    on a fresh board of ``fidelity`` flashed for ``sheet`` (one of the paper's) holding
    ``food``; returns the count of moves and the violations, each with the move that made
    it. A violation ends the run (the board's state after it is no ordinary one)."""
    board = open_board(food=food, fidelity=fidelity, sheet=sheet)
    monitor = TruthMonitor(board)
    moves = 0
    violations: list[str] = []
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        grid = depth_grid(spoon.depth_limit, points)
        timeout = move_timeout(spoon, speed)
        pairs = list(itertools.permutations(grid, 2))
        for k, (a, b) in enumerate(pairs):
            what = BETWEEN[k % len(BETWEEN)]
            for step, run in ((f"set_depth({a * 1e3:.2f} mm)",
                               lambda: spoon.set_depth(a, speed=speed, timeout=timeout)),
                              (f"set_depth({b * 1e3:.2f} mm)",
                               lambda: spoon.set_depth(b, speed=speed, timeout=timeout)),
                              (what, lambda: _between(spoon, what, a, speed))):
                moves += 1
                try:
                    run()
                    st = spoon.status()
                    if st.faults != Fault.NONE or st.state is not State.HOLDING:
                        raise AssertionError(f"ended {st.state} faults={st.faults}")
                except (TruthViolation, hd.KiriSpoonError, AssertionError) as exc:
                    violations.append(f"{fidelity} sheet {sheet} food={food} speed={speed} pair "
                                      f"{a * 1e3:.2f}->{b * 1e3:.2f} mm, {step}: "
                                      f"{type(exc).__name__}: {exc}")
                    break
            if violations:
                break
    return {"moves": moves, "violations": violations, "ticks": monitor.ticks,
            "margins": monitor.margins.summary(f"matrix {fidelity} sheet {sheet} "
                                               f"food={food} speed={speed}: ")}


def _run_job(job: tuple[str, str | None, float | None, int, str]) -> dict:
    fidelity, food, speed, points, sheet = job
    return {"fidelity": fidelity, "food": food, "speed": speed, "sheet": sheet,
            **run_matrix(fidelity, food, speed, points, sheet)}


def run_all(points: int = 6, fidelities: tuple[str, ...] = ("reduced", "default"),
            speeds: tuple[float | None, ...] = SPEEDS, workers: int | None = None,
            progress: bool = True, sheets: tuple[str, ...] = ("E",)) -> dict:
    """The matrix for every sheet, fidelity, food and speed on every core, with progress;
    the summary counts moves and lists every violation."""
    jobs = [(f, food, s, points, sheet) for sheet in sheets for f in fidelities
            for food in FOOD_CHOICES for s in speeds]
    results = []
    with Progress("move matrix", len(jobs), enabled=progress) as prog, \
            multiprocessing.get_context("spawn").Pool(workers or os.cpu_count() or 1) as pool:
        for r in pool.imap_unordered(_run_job, jobs):
            results.append(r)
            prog.step(f"{sum(x['moves'] for x in results)} moves")
    violations = [v for r in results for v in r["violations"]]
    margins = DetectorMargins()
    for r in results:
        margins.merge(DetectorMargins.from_summary(r["margins"]))
    return {"points": points, "runs": len(jobs), "sheets": list(sheets),
            "moves": sum(r["moves"] for r in results),
            "violations": violations, "clean": not violations, "margins": margins.summary()}
