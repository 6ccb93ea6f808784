"""How true each kind of home is: the board's belief at rest against the plant's pull.

Everything the board believes about the pull rests on its home. For each paper sheet and
fidelity, a fresh board (``open_board(sheet=X)``, flashed for it) homes in each way a user
makes it home, then holds ``HOLD_DEPTH``; the figure is the belief's error there,
``dx_meas - plant dx`` (um, positive: the board believes more pull than there is):

* ``boot``: the power-up home, from a flat sheet;
* ``hold N``: ``home()`` from a hold at N mm (the release pays out a pulled-in sheet);
* ``coast T``: a move to 90 % of the depth limit, cut short after T ms by a reboot, so that
  the board boots and homes on a sheet the gear lets coast open, back-driving the rotor.

The budget at rest is 50 um (:data:`firmware_model.sim.truth.BELIEF_AT_REST`), of which a
press below the obstacle band may take its stretch; ``tests/test_homing_release.py`` holds a
coasting home to the rest.
"""
from __future__ import annotations

import concurrent.futures
import itertools
import math
import os

import host_driver as hd
from firmware_model.serve.embedded_board import open_board
from firmware_model.sheet.kirigami import SHEETS
from firmware_model.sim.truth import TruthMonitor
from hil_stubs.progress import Progress

#: m: the hold the belief is read at, after each home
HOLD_DEPTH = 2e-3
#: the kinds of home: a boot, home() from holds at 2, 6 and 10 mm, reboots cut 40-300 ms
#: into a deep move
KINDS = ("boot", "hold 2", "hold 6", "hold 10", "coast 40", "coast 60", "coast 90",
         "coast 150", "coast 220", "coast 300")
FIDELITIES = ("reduced", "default")


def home_error(sheet: str, fidelity: str, kind: str, monitor: bool = False) -> float:
    """m: the belief's error at a ``HOLD_DEPTH`` hold after a home of ``kind`` (one of
    :data:`KINDS`) on a fresh board of ``sheet`` and ``fidelity``; with ``monitor``, under
    :class:`firmware_model.sim.truth.TruthMonitor` (a test's: it raises on what it sees)."""
    board = open_board(fidelity=fidelity, sheet=sheet)
    if monitor:
        TruthMonitor(board)
    with hd.connect("sim:", board=board, reply_timeout=0.05) as spoon:
        spoon.wait_ready()
        what, _, amount = kind.partition(" ")
        if what == "hold":
            spoon.set_depth(min(float(amount) * 1e-3, 0.95 * spoon.depth_limit), timeout=3.0)
            spoon.home(timeout=6.0)
        elif what == "coast":
            try:
                spoon.set_depth(0.9 * spoon.depth_limit, timeout=float(amount) * 1e-3)
            except hd.MoveTimeout:
                pass  # (cut short, as meant: the reboot comes mid-move)
            spoon.reboot()
            spoon.wait_ready(timeout=6.0)
        spoon.set_depth(HOLD_DEPTH, timeout=3.0)
        spoon.link.step(0.3)
        sim = board.simulator
        return sim.firmware.dx_meas - sim.plant.state.dx


def _run(job: tuple[str, str, str]) -> tuple[tuple[str, str, str], float]:
    return job, home_error(*job)


def survey(sheets: tuple[str, ...] = tuple(SHEETS), fidelities: tuple[str, ...] = FIDELITIES,
           kinds: tuple[str, ...] = KINDS, jobs: int | None = None,
           progress: bool = True) -> dict[tuple[str, str, str], float]:
    """Every (sheet, fidelity, kind): the belief's error (m), on ``jobs`` processes."""
    runs = list(itertools.product(sheets, fidelities, kinds))
    out: dict[tuple[str, str, str], float] = {}
    with Progress("home survey", len(runs), enabled=progress) as prog, \
            concurrent.futures.ProcessPoolExecutor(jobs or os.cpu_count()) as pool:
        for job, error in pool.map(_run, runs):
            out[job] = error
            prog.step(" ".join(job))
    return out


def table(errors: dict[tuple[str, str, str], float]) -> str:
    """The survey as a markdown table (um), and its worst, rms and mean."""
    kinds = list(dict.fromkeys(k for _, _, k in errors))
    rows = list(dict.fromkeys((s, f) for s, f, _ in errors))
    lines = ["| sheet | fidelity | " + " | ".join(kinds) + " |",
             "|---|---|" + "---|" * len(kinds)]
    for s, f in rows:
        lines.append(f"| {s} | {f} | " + " | ".join(
            f"{errors[(s, f, k)] * 1e6:+.1f}" for k in kinds) + " |")
    values = list(errors.values())
    rms = math.sqrt(sum(v * v for v in values) / len(values))
    lines.append(f"\nworst {max(abs(v) for v in values) * 1e6:.1f} um, rms {rms * 1e6:.1f} "
                 f"um, mean {sum(values) / len(values) * 1e6:+.1f} um over {len(values)} homes")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """``python -m hil_stubs.reports.home_survey [--jobs N]``: the table, with progress."""
    import argparse
    ap = argparse.ArgumentParser(prog="python -m hil_stubs.reports.home_survey",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("--jobs", type=int, default=None, help="processes (default: every core)")
    args = ap.parse_args(argv)
    print(table(survey(jobs=args.jobs)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
