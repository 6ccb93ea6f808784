"""The in-process board behind the ``kirispoon.embedded`` entry point (``connect("sim:")``)."""
from __future__ import annotations

from typing import Callable

from ..sheet.kirigami import SHEETS, Sheet
from ..errors import ConfigError
from ..plant import FIDELITIES, FOODS, Plant, SheetLoad
from ..sim.simulator import Simulator


class EmbeddedBoard:
    """A simulator with a byte-stream face: ``write``, ``read``, ``step``, ``time``."""

    def __init__(self, simulator: Simulator):
        self.simulator = simulator
        #: called with the simulator after every depth-loop tick while the board steps (a
        #: test's monitor reads the plant's truth there); it must not change the state, and
        #: returns nothing (a true return stops the stepping, as :meth:`Simulator.step`'s)
        self.on_tick: Callable[[Simulator], object] | None = None
        #: called as the host writes to the board, and as it reads what the board sent (a
        #: monitor stamps the host's frames, and checks each reply once)
        self.on_host_write: Callable[[], None] | None = None
        self.on_host_read: Callable[[], None] | None = None

    @property
    def time(self) -> float:
        """Board time (s): its cycle counter times :attr:`period`."""
        return self.simulator.time

    @property
    def period(self) -> float:
        """s a cycle: :meth:`step` advances whole cycles (the nearest to what it is asked)."""
        return 1.0 / self.simulator.config.pwm_rate

    def write(self, data: bytes) -> None:
        if self.on_host_write is not None:
            self.on_host_write()
        self.simulator.host_send(data)

    def read(self) -> list[bytes]:
        if self.on_host_read is not None:
            self.on_host_read()
        return self.simulator.host_receive()

    def step(self, seconds: float, until_sent: bool = False) -> None:
        """Advance ``seconds`` of simulated time, or less: with ``until_sent``, up to the
        first depth tick at which the board has sent something (a link stops at the board's
        first reply)."""
        sim = self.simulator
        sim.step(round(seconds * sim.config.pwm_rate), on_tick=self.on_tick,
                 until_sent=until_sent)


def open_board(sheet: str | Sheet = "E", food: str | None = None,
               board: EmbeddedBoard | None = None, fidelity: str = "default") -> EmbeddedBoard:
    """A fresh board flashed for its sheet (a paper sheet's letter, or a :class:`Sheet`),
    with an optional food preset, ``fidelity`` one of :data:`~firmware_model.plant.FIDELITIES`
    (``"reduced"`` steps it once a depth tick); or ``board`` itself."""
    if board is not None:
        return board
    if fidelity not in FIDELITIES:
        raise ConfigError(f"fidelity must be one of {', '.join(FIDELITIES)}, not {fidelity!r}")
    sh = sheet if isinstance(sheet, Sheet) else SHEETS[str(sheet).upper()]
    plant = Plant(load=SheetLoad(sh), food=FOODS[food] if food else None,
                  fidelity=FIDELITIES[fidelity])
    return EmbeddedBoard(Simulator(plant=plant, sheet=sh))
