"""Feeding sessions: the ordinary moves of a meal, bite after bite, under the plant's truth.

A session is one board (one of the paper's sheets, drawn), its factory registers, and
``bites`` bites. A bite is what a feeding robot does with the spoon at the registers a lab
ships: ``open()``; a study food placed in the open spoon (or none: an empty scoop); a
scoop depth (``set_depth`` anywhere from 0 to the board's ``depth_limit``, half the time,
which may meet the food); ``close()``, which grips it; the carry to the mouth (0.3-2 s of holding); ``open()``
to let it go, and the food eaten. Every command is a move, at the driver's defaults (the
speeds, the impact envelope, the timeouts). :class:`~firmware_model.sim.truth.TruthMonitor`
holds the board to the plant every 1 ms tick.

A move that ends anything but HOLDING without a fault, a fault, a driver error or a
:class:`~firmware_model.sim.truth.TruthViolation` is a false fault of ordinary use: the
session lists it with its bite and ends there. This is the workload of the reliability
goal, a million ordinary moves with no false fault (``kirispoon report campaign``).
"""
from __future__ import annotations

import functools
import random
from typing import Callable

import host_driver as hd
from firmware_model.plant import FOODS
from firmware_model.serve.embedded_board import open_board
from firmware_model.sheet.kirigami import SHEETS
from firmware_model.sim.truth import TruthMonitor
from .move_matrix import ordinary_move

#: s: the carry to the mouth, held in the spoon (drawn uniformly between these)
CARRY = (0.3, 2.0)
#: what a bite's scoop holds: each study food, or nothing
FOOD_CHOICES: tuple[str | None, ...] = (None, *sorted(FOODS))


def _place(plant, food: str | None) -> None:
    """``food`` into the spoon the bite's ``open()`` left flat (a plant event, no move)."""
    plant.food = FOODS[food] if food else None


def run_session(seed: int, bites: int, fidelity: str = "reduced") -> dict:
    """``bites`` bites (see the module) on a fresh board of ``fidelity`` whose sheet is drawn
    from ``seed`` (any integer: the same seed, the same session); returns the moves run, the
    bites complete, the board time (s), the violations (at most one: it ends the session)
    and the detector margins."""
    rng = random.Random(seed)
    sheet = rng.choice(sorted(SHEETS))
    board = open_board(sheet=sheet, fidelity=fidelity)
    monitor = TruthMonitor(board)
    plant = board.simulator.plant
    moves = complete = 0
    violation: str | None = None
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        t0 = spoon.link.now()
        for bite in range(bites):
            food = rng.choice(FOOD_CHOICES)
            scoop = rng.uniform(0.0, spoon.depth_limit) if rng.random() < 0.5 else None
            carry = rng.uniform(*CARRY)
            steps: list[tuple[str, Callable[[], object]]] = [
                ("open()", spoon.open),
                (f"scoop {food or 'nothing'}", functools.partial(_place, plant, food))]
            if scoop is not None:
                steps.append((f"set_depth({scoop * 1e3:.3f} mm)",
                              functools.partial(spoon.set_depth, scoop)))
            steps += [(f"close() on {food or 'nothing'}", spoon.close),
                      (f"carry {carry:.2f} s", functools.partial(spoon.link.step, carry)),
                      ("open()", spoon.open)]
            for what, run in steps:
                moves += not what.startswith(("carry", "scoop"))
                wrong = ordinary_move(spoon, run)
                if wrong:
                    violation = (f"session {seed} ({fidelity}, sheet {sheet}) bite {bite + 1}, "
                                 f"{what}: {wrong}")
                    break
            if violation:
                break
            plant.food = None  # (eaten)
            complete += 1
        board_time = spoon.link.now() - t0
    return {"seed": seed, "sheet": sheet, "fidelity": fidelity, "moves": moves,
            "bites": complete, "board_time_s": board_time,
            "violations": [violation] if violation else [],
            "margins": monitor.margins.summary(f"session {seed} sheet {sheet}: ")}
