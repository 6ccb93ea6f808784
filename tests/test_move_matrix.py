"""Every ordinary move, swept: the move matrix (:mod:`hil_stubs.reports.move_matrix`) under
the truth.

Every ordered pair of a depth grid from 0 to the depth limit, at speeds from 1 mm/s to the
register map's maximum and at the default (no speed passed), with no food and with each study
food, with ``open()``, ``close()`` and ``stop()`` between moves, on both fidelities: no move
may end in a fault, a driver error, anything but HOLDING, or a
:class:`~firmware_model.sim.truth.TruthViolation`. The suite's grid: on the reduced order
4 depths (0, 1/3, 2/3 and all of the depth limit) at every speed of the matrix but 1 mm/s,
where a pair takes up to 13 s of board time and 3 depths do; on the default fidelity, 4
times slower, 3 depths at the default and the register map's top, 2 (the whole stroke
either way) at 1 mm/s. ``kirispoon report reliability`` runs 6 depths at every speed on
both.
"""
from __future__ import annotations

import pytest

from firmware_model.sheet.kirigami import SHEETS
from hil_stubs.reports.move_matrix import FOOD_CHOICES, SPEEDS, TOP_SPEED, run_matrix

SLOW = 1e-3  #: m/s, the slowest speed of the matrix
REDUCED = [("reduced", food, speed, 3 if speed == SLOW else 4)
           for food in FOOD_CHOICES for speed in SPEEDS]
DEFAULT = [("default", food, speed, 2 if speed == SLOW else 3)
           for food in FOOD_CHOICES for speed in (None, SLOW, TOP_SPEED)]

@pytest.mark.parametrize("fidelity, food, speed, points", REDUCED + DEFAULT)
def test_every_ordinary_move_stays_true(fidelity, food, speed, points):
    result = run_matrix(fidelity, food, speed, points)
    assert result["violations"] == []
    pairs = points * (points - 1)
    assert result["moves"] == 3 * pairs  # (every pair ran, and what runs between them)


@pytest.mark.parametrize("sheet", [name for name in sorted(SHEETS) if name != "E"])
@pytest.mark.parametrize("speed", [None, TOP_SPEED])
def test_every_ordinary_move_stays_true_on_every_sheet(sheet, speed):
    """The paper's other sheets, each on a board flashed for it, with a grape: 3 depths at
    the default speed and the register map's top (the report runs 6 at every speed)."""
    result = run_matrix("reduced", "grape", speed, 3, sheet)
    assert result["violations"] == [] and result["moves"] == 3 * 3 * 2


def test_the_matrix_spans_the_stroke_and_the_speeds_users_pass():
    """The grid reaches both ends of the stroke; the speeds the register map's whole range
    and the default."""
    from hil_stubs.reports.move_matrix import depth_grid
    grid = depth_grid(12.35e-3, 4)
    assert grid[0] == 0.0 and grid[-1] == 12.35e-3
    assert None in SPEEDS and min(s for s in SPEEDS if s) == 1e-3
    assert max(s for s in SPEEDS if s) == TOP_SPEED == 0.25
