"""The in-process board behind the ``kirispoon.embedded`` entry point (``connect("sim:")``)."""
from __future__ import annotations

from .kirigami import SHEETS
from .plant import FOODS, Plant, SheetLoad
from .simulator import Simulator


class EmbeddedBoard:
    """A simulator with a byte-stream face: ``write``, ``read``, ``step``, ``time``."""

    def __init__(self, simulator: Simulator):
        self.simulator = simulator

    @property
    def time(self) -> float:
        return self.simulator.time

    def write(self, data: bytes) -> None:
        self.simulator.host_send(data)

    def read(self) -> list[bytes]:
        return self.simulator.host_receive()

    def step(self, seconds: float) -> None:
        self.simulator.run_for(seconds)


def open_board(sheet: str = "E", food: str | None = None, board: EmbeddedBoard | None = None,
               **_ignored) -> EmbeddedBoard:
    """A fresh board (sheet letter, optional food preset), or ``board`` itself."""
    if board is not None:
        return board
    sh = SHEETS[str(sheet).upper()]
    plant = Plant(load=SheetLoad(sh), food=FOODS[food] if food else None)
    return EmbeddedBoard(Simulator(plant=plant, sheet=sh))
