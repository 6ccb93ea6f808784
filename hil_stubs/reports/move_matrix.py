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
from typing import Callable

import host_driver as hd
from firmware_model.serve.embedded_board import open_board
from firmware_model.plant import FOODS
from firmware_model.sim.truth import TruthMonitor, TruthViolation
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


def ordinary_move(spoon: hd.KiriSpoon, run: Callable[[], object]) -> str | None:
    """Run one move; what was wrong with it, or None: a move of ordinary use ends HOLDING
    with no fault, and raises neither a driver error nor a
    :class:`~firmware_model.sim.truth.TruthViolation` (the board's monitor's)."""
    try:
        run()
        st = spoon.status()
        if st.faults != Fault.NONE or st.state is not State.HOLDING:
            raise AssertionError(f"ended {st.state.name} faults={st.faults!r}")
    except (TruthViolation, hd.KiriSpoonError, AssertionError) as exc:
        return f"{type(exc).__name__}: {exc}"
    return None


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
                wrong = ordinary_move(spoon, run)
                if wrong:
                    violations.append(f"{fidelity} sheet {sheet} food={food} speed={speed} pair "
                                      f"{a * 1e3:.2f}->{b * 1e3:.2f} mm, {step}: {wrong}")
                    break
            if violations:
                break
    return {"moves": moves, "violations": violations, "ticks": monitor.ticks,
            "margins": monitor.margins.summary(f"matrix {fidelity} sheet {sheet} "
                                               f"food={food} speed={speed}: ")}


def run_all(points: int = 6, fidelities: tuple[str, ...] = ("reduced", "default"),
            speeds: tuple[float | None, ...] = SPEEDS, workers: int | None = None,
            progress: bool = True, sheets: tuple[str, ...] = ("E",)) -> dict:
    """The matrix for every sheet, fidelity, food and speed on every core, with progress;
    the summary counts moves and lists every violation (a campaign of one part:
    :mod:`hil_stubs.campaign`, which runs it on a cluster too)."""
    from hil_stubs.campaign import matrix_jobs, run_campaign
    from hil_stubs.campaign.summary import matrix_summary
    jobs = matrix_jobs(points, fidelities, speeds, sheets)
    return matrix_summary(jobs, run_campaign(jobs, workers=workers, progress=progress))
