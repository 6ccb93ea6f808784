"""The runner: one integer cycle counter drives the plant, the firmware and the link.

Simulated time is ``cycle / pwm_rate``, never an accumulated float. :meth:`Simulator.step`
and :meth:`Simulator.run_until` run as fast as possible on simulated time (tests, scenes,
reports); :mod:`firmware_model.serve.server` ties the same steps to the wall clock for standing in
for a board behind a real port (``kirispoon sim``).

The link is a pair of queues of wire units: byte chunks for serial (COBS frames) or
``(arbitration_id, data)`` pairs for CAN. The board parses what arrived before the next PWM
cycle (as a UART with DMA and an idle-line interrupt does; :meth:`Simulator.serve_link`) and
sends broadcasts at the depth-loop rate; the host side is whatever writes and reads those
queues.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from typing import Callable, Deque

import protocol as p

from . import fused_cycle, reduced_cycle
from ..firmware.axis import Firmware
from ..firmware.config import BoardConfig
from ..firmware.endpoint import Endpoint
from ..firmware.param_store import Flash, ParamStore, factory_values
from ..firmware.wire_ports import CanBoardPort, SerialBoardPort
from ..sheet.kirigami import DEFAULT_SHEET, Sheet
from ..plant import Plant, SensorReadings


@dataclass
class Simulator:
    """Plant + firmware + link, stepped together.

    ``plant`` is built by the caller (a scene chooses its parts and fidelity); ``flash`` is the
    firmware's parameter flash (a file keeps it across simulator restarts).
    """

    plant: Plant = field(default_factory=Plant)
    sheet: Sheet = DEFAULT_SHEET
    link: str = "serial"
    node_id: int | None = None  #: CAN node id; None takes the ``node_id`` parameter
    flash: Flash = field(default_factory=Flash)
    config: BoardConfig = field(default_factory=BoardConfig)
    powered: bool = True
    fused: bool = True  #: run the fused default-fidelity cycle where it applies

    def __post_init__(self) -> None:
        self.cycle = 0
        #: the reduced order's recurrences raised to a tick (built at its first tick)
        self.tick_constants: reduced_cycle.TickConstants | None = None
        self.to_board: Deque = deque()
        self.from_board: Deque = deque()
        self._power_on()

    def _power_on(self) -> None:
        self.firmware = Firmware(self.config, ParamStore(self.flash, factory_values(self.sheet)),
                                 self.sheet)
        self.active_node = self.node_id if self.node_id is not None else \
            int(self.firmware.p("node_id"))
        self._new_endpoint()

    def _new_endpoint(self) -> None:
        self.endpoint = Endpoint(self.firmware, self.active_node)
        self.port = SerialBoardPort() if self.link == "serial" else \
            CanBoardPort(self.active_node)

    @property
    def time(self) -> float:
        """Simulated seconds since the simulator started."""
        return self.cycle / self.config.pwm_rate

    # --- power --------------------------------------------------------------------------
    def power_off(self) -> None:
        """Cut the board's supply: it stops answering; the plant coasts."""
        self.powered = False
        self.to_board.clear()

    def power_on(self) -> None:
        """Restore the supply: the firmware boots from its flash (BOOT, then HOMING)."""
        self.powered = True
        self._power_on()

    # --- stepping -----------------------------------------------------------------------
    def step(self, cycles: int = 1,
             on_tick: Callable[["Simulator"], object] | None = None,
             until_sent: bool = False) -> None:
        """Advance ``cycles`` cycles on simulated time; ``on_tick(self)`` after every cycle
        that ends a depth-loop period (1 kHz), to read the state (not to change it): when it
        returns something true, the stepping stops there. ``until_sent``: it stops, too, at
        the first such cycle at which the board has sent something the host has not read
        (a link's wait for the board's reply, tested here in the loop, not by a callback
        each tick).

        Where the plant's fidelity allows, :mod:`firmware_model.sim.fused_cycle` runs them (the
        same arithmetic, bit for bit, ~2.6x faster); :meth:`cycle_once` is the per-part
        reference it is checked against, and runs everything else. A plant that names the
        depth rate runs :mod:`firmware_model.sim.reduced_cycle`, a tick at a time."""
        if reduced_cycle.eligible(self):
            reduced_cycle.run(self, cycles, on_tick, until_sent)
            return
        if self.fused and fused_cycle.eligible(self):
            fused_cycle.run(self, cycles, on_tick, until_sent)
            return
        decim = self.config.decimation
        for _ in range(cycles):
            self.cycle_once()
            if self.cycle % decim == 0 and self.ticked(on_tick, until_sent):
                return

    def ticked(self, on_tick: Callable[["Simulator"], object] | None,
               until_sent: bool) -> bool:
        """At a depth tick: ``on_tick(self)``, then whether the stepping stops here (its
        true return, or ``until_sent`` and the board has sent something)."""
        if on_tick is not None and on_tick(self):
            return True
        return until_sent and bool(self.from_board)

    def cycle_once(self, readings: SensorReadings | None = None) -> None:
        """One cycle through the parts' own methods: link, firmware, plant.

        Frames are parsed the cycle they arrive (the UART DMA's idle-line interrupt), before
        the PWM interrupt; broadcasts go out at the depth-loop rate, between the interrupt's
        measurements and the depth task. ``readings``: this cycle's sensor readings, when the
        fused cycle has taken them already (a noisy sensor is read once a cycle)."""
        self.cycle += 1
        plant = self.plant
        if not self.powered:
            plant.step(0.0, False)
            return
        self.serve_link()
        s = readings if readings is not None else plant.sense()
        fw = self.firmware
        measured = fw.measure(s.encoder, s.current_adc, s.supply_voltage)
        if self.cycle % fw.config.decimation == 0:
            self.link_task(True)
        if measured:
            fw.depth_task_if_due()
            plant.step(*fw.drive())
        else:
            plant.step(0.0, False)

    def serve_link(self) -> None:
        """Parse and answer what has arrived, now, between cycles: what the next cycle would
        do first. A server calls it as input arrives, so a reply waits for no cycle."""
        if self.to_board and self.powered:
            self.link_task(False)

    def link_task(self, periodic: bool = True) -> None:
        """The board's link work: parse and answer what has arrived and, ``periodic``, the
        depth-rate broadcasts; a reboot the link asked for happens here."""
        ep = self.endpoint
        while self.to_board:
            for item in self.port.parse(self.to_board.popleft()):
                if isinstance(item, p.ProtocolError):
                    ep.receive_error(item)
                else:
                    ep.receive(item)
        if periodic:
            ep.periodic()
        for msg in ep.outbox:
            self.from_board.append(self.port.encode(msg))
        ep.outbox.clear()
        if ep.reboot_pending:
            self.firmware.reboot()
            self._new_endpoint()

    def run_for(self, seconds: float) -> None:
        self.step(round(seconds * self.config.pwm_rate))

    def run_until(self, condition: Callable[["Simulator"], bool], timeout: float,
                  check_every: int = 10) -> bool:
        """Step until ``condition(self)`` holds (checked every ``check_every`` cycles) or
        ``timeout`` simulated seconds pass. Returns whether it held."""
        end = self.cycle + round(timeout * self.config.pwm_rate)
        if condition(self):
            return True
        if check_every == self.config.decimation and self.cycle % check_every == 0:
            self.step(end - self.cycle, on_tick=condition)  # checked at each depth tick
            return condition(self)
        while self.cycle < end:
            if condition(self):
                return True
            self.step(min(check_every, end - self.cycle))
        return condition(self)

    # --- host side of the link ----------------------------------------------------------
    def host_send(self, item) -> None:
        """Queue bytes (serial) or a ``(can_id, data)`` frame (CAN) toward the board."""
        if self.powered:
            self.to_board.append(item)

    def host_receive(self) -> list:
        """Everything the board sent since the last call."""
        out = list(self.from_board)
        self.from_board.clear()
        return out
