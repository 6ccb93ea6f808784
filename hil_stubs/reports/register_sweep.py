"""Every writable register at its minimum, a middle value and its maximum, end to end.

For each value: a fresh board (``fidelity``), the value written through the driver, a home,
then an ordinary routine on a food (open, close, set_depth 2, 6 and 10 mm, open) under
:class:`firmware_model.sim.truth.TruthMonitor`. A sheet register's value is a sheet: the
plant's sheet is the one the registers then describe. The outcome of each is one of:

* ``ok``: every step ended HOLDING and the monitor saw nothing wrong;
* ``opted out: ...``: as ok, but the tension passed the hard limit with ``impact_envelope``
  0, the documented opt-out, which the monitor does not hold to the limit (the peak given);
* ``refused: ...``: the board refused the write, or a step, by name (a ``CommandRejected``,
  an ``InvalidArgument``, a ``MoveTimeout`` naming the limit that held it, or a
  ``DeviceFault`` whose cause the monitor found in the plant): an honest answer to a value
  it cannot execute;
* ``VIOLATION: ...`` or ``EXCEPTION: ...``: the board was wrong about the plant, or the
  simulator raised out of the link. Neither may ever appear.
"""
from __future__ import annotations

import concurrent.futures
import dataclasses
import math
import os
from dataclasses import dataclass
from typing import Any, Iterator

import host_driver as hd
from firmware_model.plant.food import FOODS
from firmware_model.serve.embedded_board import open_board
from firmware_model.sheet.kirigami import SHEETS, Sheet
from firmware_model.sim.truth import TruthMonitor, TruthViolation
from hil_stubs.progress import Progress
from protocol import params as regmap

#: registers a routine on a board does not exercise: the link's identity and its rates
#: (telemetry and status rates are exercised by the transports' tests)
NOT_SWEPT = frozenset({"node_id", "telemetry_rate", "status_rate"})
#: the routine's depths (m) after the close
ROUTINE_DEPTHS = (2e-3, 6e-3, 10e-3)


@dataclass(frozen=True)
class Outcome:
    """What one register value did: ``kind`` is ok, refused, violation or exception."""

    name: str
    value: float
    food: str | None
    fidelity: str
    kind: str
    detail: str = ""
    #: m: the largest believed-against-true pull at rest the monitor saw (a near miss shows
    #: as this close to its 50 um bound)
    belief: float = 0.0

    @property
    def clean(self) -> bool:
        """Neither a violation nor an exception: the board honoured or refused by name."""
        return self.kind in ("ok", "refused", "opted out")


def swept_registers() -> list[regmap.Param]:
    """The writable registers a routine exercises."""
    return [p for p in regmap.PARAMS if p.access is regmap.Access.RW and p.name not in NOT_SWEPT]


def values_of(par: regmap.Param) -> list[float]:
    """Minimum, middle and maximum (integers rounded; booleans both values)."""
    if par.kind is regmap.Kind.BOOL:
        return [0.0, 1.0]
    mid = 0.5 * (par.minimum + par.maximum)
    if par.kind is regmap.Kind.INT:
        mid = float(math.floor(mid))
    return sorted({float(par.minimum), mid, float(par.maximum)})


def run_one(name: str, value: float, food: str | None = "grape",
            fidelity: str = "reduced", sheet: str = "E") -> Outcome:
    """The routine after writing ``name = value`` on a fresh board."""
    return run_writes({name: value}, food, fidelity, sheet)


def run_writes(writes: dict[str, float], food: str | None = "grape",
               fidelity: str = "reduced", sheet: str = "E") -> Outcome:
    """The routine after writing each of ``writes`` (in order) on a fresh board: the
    outcome is named for the last."""
    board = open_board(sheet=_sheet_told(SHEETS[sheet], writes), food=food, fidelity=fidelity)
    monitor = TruthMonitor(board)
    name, value = list(writes.items())[-1]

    def outcome(kind: str, detail: str = "") -> Outcome:
        return Outcome(name, value, food, fidelity, kind, detail, monitor.rest.worst)

    try:
        with hd.connect("sim:", board=board) as spoon:
            spoon.wait_ready()
            for register, setting in writes.items():
                spoon.set_param(register, setting)
            spoon.home(timeout=6.0)
            for step in _routine(spoon):
                st = step()
                if st is None or st.state is not hd.State.HOLDING:
                    return outcome("refused", f"ended {st}")
    except (hd.CommandRejected, hd.InvalidArgument, hd.MoveTimeout, hd.DeviceFault) as exc:
        # (a fault reaches the host only past the monitor, which holds every latch to its
        # cause in the plant: a named fault with its cause is a refusal too)
        return outcome("refused", f"{type(exc).__name__}: {exc}")
    except TruthViolation as exc:
        return outcome("violation", str(exc))
    except Exception as exc:  # anything else out of the simulator or the link is a defect
        return outcome("exception", f"{type(exc).__name__}: {exc}")
    if monitor.opted_out_peak:
        return outcome("opted out", f"{monitor.opted_out_peak:.2f} N past the hard limit")
    return outcome("ok")


def _sheet_told(sheet: Sheet, writes: dict[str, float]) -> Sheet:
    """The sheet the writes describe: a lab writes the sheet registers for the sheet it
    fits, so the plant is that sheet (registers that misdescribe the plant's sheet are
    SHEET_MISMATCH's, ``tests/test_sheets.py``)."""
    fields: dict[str, Any] = {name.removeprefix("sheet_"): value
                              for name, value in writes.items() if name.startswith("sheet_")}
    return dataclasses.replace(sheet, **fields) if fields else sheet


def _routine(spoon: hd.KiriSpoon) -> Iterator:
    yield spoon.open
    yield spoon.close
    for depth in ROUTINE_DEPTHS:
        yield lambda d=min(depth, spoon.depth_limit): spoon.set_depth(d)
    yield spoon.open


def sweep(foods: tuple[str | None, ...] = ("grape",), fidelities: tuple[str, ...] = ("reduced",),
          progress: bool = True, jobs: int = 1) -> list[Outcome]:
    """Every swept register at each of :func:`values_of`, on each food and fidelity, on
    ``jobs`` worker processes (each run is a fresh board: they share nothing)."""
    runs = [(par.name, v, food, fid) for par in swept_registers() for v in values_of(par)
            for food in foods for fid in fidelities]
    with Progress("register sweep", len(runs), enabled=progress) as prog, \
            concurrent.futures.ProcessPoolExecutor(jobs) as pool:
        out = []
        for o in pool.map(_run_packed, runs):
            out.append(o)
            prog.step(f"{o.name}={o.value:g} {o.food} {o.fidelity}: {o.kind}")
    return out


def _run_packed(run: tuple[str, float, str | None, str]) -> Outcome:
    return run_one(*run)


def main(argv: list[str] | None = None) -> int:
    """``python -m hil_stubs.reports.register_sweep [--all] [--jobs N]``: the table of
    outcomes and the count; exit 1 if any is neither clean nor refused by name."""
    import argparse
    ap = argparse.ArgumentParser(prog="python -m hil_stubs.reports.register_sweep",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("--all", action="store_true",
                    help="every study food on both fidelities (512 runs), not grape, reduced")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="worker processes")
    args = ap.parse_args(argv)
    foods: tuple[str | None, ...] = tuple(sorted(FOODS)) if args.all else ("grape",)
    fidelities = ("reduced", "default") if args.all else ("reduced",)
    results = sweep(foods, fidelities, jobs=args.jobs)
    for r in results:
        print(f"{r.name:20s} {r.value:<12g} {str(r.food):8s} {r.fidelity:8s} {r.kind:10s} "
              f"{r.detail[:100]}")
    bad = [r for r in results if not r.clean]
    kinds = {k: sum(r.kind == k for r in results) for k in ("ok", "refused", "opted out")}
    print(f"{len(results) - len(bad)} clean ({', '.join(f'{n} {k}' for k, n in kinds.items())}),"
          f" {len(bad)} not, of {len(results)}")
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main())
