"""Each detector on its real fault: how long from the cause in the plant to the board's word.

Every case runs the host driver over ``sim:`` with :class:`firmware_model.sim.truth.TruthMonitor`
on the board (so no case passes on a fault without its cause), on simulated time:

* ``string_break``, in four places: a hold at 8 mm; a pull at the default speed (inside the
  impact envelope); a release at the default speed (0.12 m/s); a move its tension limit caps
  (0.8 N) short of its target;
* ``contact``: ``close()`` on each study food, from the first squeeze to the contact flag;
* ``jam``: a pull at the default speed, the impact envelope opted out, into a rigid jam
  under a 1 N tension limit, from the sheet reaching the jam to JAM (an impact inside the
  envelope stays under the level a JAM needs, 1.5 times the limit: the grip holds the jam
  instead);
* ``encoder``: the encoder's cable dropped mid-move;
* ``undervoltage``: the supply sagged below the brown-out level during a hold;
* ``arrival``: a 0 -> 8 mm move, from the sheet truly at rest within the arrival window to
  HOLDING;
* ``grip_settle``: ``close()`` on a grape, from the rotor truly at rest on it to HOLDING.

:func:`measure` returns seconds by case; ``kirispoon report reliability`` prints them beside
the margins.
"""
from __future__ import annotations

from functools import partial
from typing import Callable

import host_driver as hd
from firmware_model.firmware.detector_registry import REGISTRY, Detector
from firmware_model.serve.embedded_board import open_board
from firmware_model.plant import FOODS
from firmware_model.sim.truth import TruthMonitor
from protocol.enums import Fault, State

#: s: the longest any case waits for its detector
GIVE_UP = 2.0
TICK = 1e-3  #: s: the cases step the board a depth tick at a time


def _board(food: str | None = None, fidelity: str = "reduced"):
    board = open_board(food=food, fidelity=fidelity)
    TruthMonitor(board)
    spoon = hd.connect("sim:", board=board)
    spoon.wait_ready()
    return board, spoon


def _until(spoon: hd.KiriSpoon, done: Callable[[], bool]) -> float:
    """Step the link a tick at a time (its heartbeat goes on) until ``done()``; the board
    time it took (s), or inf past :data:`GIVE_UP`."""
    start = spoon.link.now()
    while not done():
        if spoon.link.now() - start > GIVE_UP:
            return float("inf")
        spoon.link.step(TICK)
    return spoon.link.now() - start


def _fault_after(spoon: hd.KiriSpoon, board, fault: Fault, cause: Callable[[], None]) -> float:
    """Make ``cause`` happen now; s until ``fault`` latches."""
    cause()
    faults = board.simulator.firmware.faults
    return _until(spoon, lambda: fault in faults.latched)


def string_break(case: str, fidelity: str = "reduced") -> float:
    """s from the string snapping to STRING_BREAK, in ``case``: ``hold``, ``pull``,
    ``release`` or ``capped``."""
    board, spoon = _board(fidelity=fidelity)
    plant = board.simulator.plant
    if case == "hold":
        spoon.set_depth(8e-3)
        spoon.link.step(0.2)
    elif case == "pull":
        spoon.set_depth(2e-3)
        spoon.set_depth(11e-3, wait=False)
        spoon.link.step(0.25)
    elif case == "release":
        spoon.set_depth(11.5e-3)
        spoon.set_depth(2e-3, wait=False)
        spoon.link.step(0.02)
    elif case == "capped":
        spoon.set_depth(4e-3, speed=0.01)
        spoon.set_depth(9e-3, speed=0.01, wait=False)
        # (a limit lowered under a running move: the depth limit follows it, but the move
        # already under way keeps its target, and the cap stalls it short, MOVING: the case)
        spoon.set_param("tension_limit", 0.8)
        spoon.link.step(0.5)
    else:
        raise ValueError(f"no string-break case {case!r}")
    return _fault_after(spoon, board, Fault.STRING_BREAK,
                        lambda: setattr(plant.string, "broken", True))


def contact(food: str, fidelity: str = "reduced") -> float:
    """s from the first squeeze on ``food`` to the board's contact, closing on it."""
    board, spoon = _board(food=food, fidelity=fidelity)
    sim = board.simulator
    spoon.close(wait=False)
    _until(spoon, lambda: sim.plant.state.squeeze > 0.0)
    return _until(spoon, lambda: sim.firmware.contact)


def jam(fidelity: str = "reduced") -> float:
    """s from the sheet reaching a rigid jam at 4 mm of pull, met at the default speed
    (``impact_envelope`` 0) under a 1 N tension limit, to JAM."""
    board, spoon = _board(fidelity=fidelity)
    sim = board.simulator
    spoon.set_param("tension_limit", 1.0)
    spoon.set_param("impact_envelope", 0)
    sim.plant.load.jam_at = 4e-3
    spoon.set_depth(spoon.depth_limit, wait=False)  # (1 N reaches 5 mm of pull, past the jam)
    _until(spoon, lambda: sim.plant.state.dx >= 4e-3 - 1e-6)
    return _until(spoon, lambda: Fault.JAM in sim.firmware.faults.latched)


def encoder(fidelity: str = "reduced") -> float:
    """s from the encoder's cable dropping mid-move to ENCODER."""
    board, spoon = _board(fidelity=fidelity)
    plant = board.simulator.plant
    spoon.set_depth(10e-3, wait=False)
    spoon.link.step(0.2)
    return _fault_after(spoon, board, Fault.ENCODER,
                        lambda: setattr(plant.encoder, "lost", True))


def undervoltage(fidelity: str = "reduced") -> float:
    """s from the supply sagging 2 V (below the 4.5 V brown-out level) in a hold to
    UNDERVOLTAGE."""
    board, spoon = _board(fidelity=fidelity)
    plant = board.simulator.plant
    spoon.set_depth(6e-3)
    return _fault_after(spoon, board, Fault.UNDERVOLTAGE,
                        lambda: setattr(plant.hbridge, "sag", 2.0))


def _truly_still(board) -> Callable[[], bool]:
    plant = board.simulator.plant
    return lambda: plant.state.speed == 0.0


def arrival(fidelity: str = "reduced") -> float:
    """s from the sheet truly at rest within the arrival window of 8 mm (20 um) to HOLDING."""
    board, spoon = _board(fidelity=fidelity)
    fw, plant = board.simulator.firmware, board.simulator.plant
    spoon.set_depth(8e-3, wait=False)
    still = _truly_still(board)
    _until(spoon, lambda: still() and abs(fw.depth_at(plant.state.dx) - 8e-3) <= 20e-6
           and fw.depth_loop.trajectory.done)
    return _until(spoon, lambda: fw.state is State.HOLDING)


def grip_settle(fidelity: str = "reduced") -> float:
    """s from the rotor truly at rest on a grape, closing on it, to HOLDING."""
    board, spoon = _board(food="grape", fidelity=fidelity)
    fw = board.simulator.firmware
    spoon.close(wait=False)
    _until(spoon, lambda: fw.contact)
    _until(spoon, _truly_still(board))
    return _until(spoon, lambda: fw.state is State.HOLDING)


#: each detector's cases: detector -> (case label, the measurement)
CASES: dict[Detector, list[tuple[str, Callable[[], float]]]] = {
    Detector.CONTACT: [(food, partial(contact, food)) for food in sorted(FOODS)],
    Detector.STRING_BREAK: [(case, partial(string_break, case))
                            for case in ("hold", "pull", "release", "capped")],
    Detector.JAM: [("rigid, 1 N limit, envelope off", jam)],
    Detector.ENCODER: [("mid-move", encoder)],
    Detector.UNDERVOLTAGE: [("hold, 2 V sag", undervoltage)],
    Detector.ARRIVAL: [("0 -> 8 mm", arrival)],
    Detector.GRIP_SETTLE: [("grape", grip_settle)],
}


def measure() -> dict[Detector, dict[str, float]]:
    """Every case's latency (s), by detector (the registry's, in its order) and case, on
    the reduced order."""
    return {spec.detector: {label: run() for label, run in CASES[spec.detector]}
            for spec in REGISTRY}
