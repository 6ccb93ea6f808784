"""How close ordinary use comes to each detector's threshold, held against the plant's truth.

:class:`DetectorMargins` rides on :class:`firmware_model.sim.truth.TruthMonitor`: every depth
tick it reads each detector's statistic as a fraction of its threshold (1.0: the test's
condition holds this tick) and keeps the largest seen while the plant holds none of that
detector's causes, now or within the monitor's cause memory. The statistics:

* ``contact``, ``string_break``, ``jam``: the firmware's own, left by
  :class:`firmware_model.firmware.detectors.Detectors` in ``ratios`` (``track`` set);
* ``encoder``: the decoder's still-counts time at speed over its trip time;
* ``undervoltage``: the supply's drop below the bridge's nominal supply over the drop the
  brown-out level allows;
* ``arrival``, ``grip_settle``: the plant's true pull speed over ``rest_speed`` at the tick
  the board declares the move arrived or the grip settled (a declaration on a rotor truly
  moving would be a false "at rest").

The ratio is per tick, before each test's debounce: a single tick past 1.0 is filtered there.
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Callable

from protocol.enums import Fault, State

from ..firmware.encoder_decoder import FROZEN_TRIP

if TYPE_CHECKING:  # pragma: no cover
    from .simulator import Simulator

#: each detector's name and the fault bits whose presence in the plant makes its statistic
#: no ordinary use (a contact's cause is food or an obstacle at the sheet: JAM's)
CAUSES: dict[str, Fault] = {
    "contact": Fault.JAM, "string_break": Fault.STRING_BREAK | Fault.STRING_SLACK,
    "jam": Fault.JAM, "encoder": Fault.ENCODER, "undervoltage": Fault.UNDERVOLTAGE,
    "arrival": Fault.NONE, "grip_settle": Fault.NONE,
}
DETECTORS = tuple(CAUSES)


class DetectorMargins:
    """The peak statistic of every detector in ordinary use (:data:`DETECTORS`)."""

    def __init__(self) -> None:
        self.peaks: dict[str, float] = dict.fromkeys(DETECTORS, 0.0)
        self._was_moving = False

    def _note(self, name: str, ratio: float, recent: Callable[[], Fault]) -> None:
        if ratio > self.peaks[name] and not recent() & CAUSES[name]:
            self.peaks[name] = ratio

    def update(self, sim: "Simulator", recent: Callable[[], Fault]) -> None:
        """One depth tick of a powered board; ``recent()``: every fault cause the plant held
        within the monitor's memory (asked only of a new peak)."""
        fw, plant = sim.firmware, sim.plant
        det = fw.detectors
        det.track = True  # (a reboot builds the detectors anew)
        for name, ratio in det.ratios.items():
            self._note(name, ratio, recent)
        det.ratios.clear()
        if fw.state is not State.BOOT:
            self._note("encoder", fw.encoder.frozen_time / FROZEN_TRIP, recent)
        nominal, level = plant.hbridge.supply_voltage, fw.config.undervoltage
        self._note("undervoltage", (nominal - fw.supply) / (nominal - level), recent)
        holding = fw.state is State.HOLDING
        if holding and self._was_moving:
            cfg = det.config
            speed = abs(plant.state.speed) * plant.pulley.radius / plant.gearbox.ratio
            if det.arrival.count >= cfg.arrival_ticks:
                self._note("arrival", speed / cfg.rest_speed, recent)
            elif det.grip_settled.count >= cfg.grip_settle_ticks:
                self._note("grip_settle", speed / cfg.rest_speed, recent)
        self._was_moving = fw.state is State.MOVING

    def merge(self, other: dict[str, float]) -> None:
        """Take the larger of each peak from ``other`` (another run's :attr:`peaks`)."""
        for name, ratio in other.items():
            self.peaks[name] = max(self.peaks[name], ratio)
