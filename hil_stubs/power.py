"""Power switches for the board under test: a ``kirispoon sim`` process, or an in-process
simulator. (A relay board driver would implement the same :class:`PowerSwitch`.)"""
from __future__ import annotations

import os
import signal

from .instruments import PowerSwitch


class ProcessPowerSwitch(PowerSwitch):
    """Power-cycles a ``kirispoon sim`` process: SIGUSR1 cuts its supply for 50 ms of board
    time and restores it (the board reboots from its parameter flash)."""

    def __init__(self, pid: int):
        self.pid = pid

    def off(self) -> None:
        raise NotImplementedError("a kirispoon sim process is power-cycled as a whole: cycle()")

    def on(self) -> None:
        raise NotImplementedError("a kirispoon sim process is power-cycled as a whole: cycle()")

    def cycle(self) -> None:
        os.kill(self.pid, signal.SIGUSR1)


class SimulatorPowerSwitch(PowerSwitch):
    """Switches an in-process :class:`~firmware_model.sim.simulator.Simulator`."""

    def __init__(self, simulator):
        self.sim = simulator

    def off(self) -> None:
        self.sim.power_off()

    def on(self) -> None:
        self.sim.power_on()
