"""How close ordinary use comes to each detector's threshold, held against the plant's truth.

:class:`DetectorMargins` rides on :class:`firmware_model.sim.truth.TruthMonitor`: every depth
tick it reads each detector's statistic as a fraction of its threshold (1.0: the test's
condition holds this tick) and keeps the largest seen while the plant holds none of that
detector's causes, now or within the monitor's cause memory, and no plant event a test
injected is in force (a supply sag, a jam set, a broken string or encoder), nor any fault
latched: ordinary use. The statistics:

* ``contact``, ``string_break``, ``jam``: the firmware's own, left by
  :class:`firmware_model.firmware.detectors.Detectors` in ``ratios`` (``track`` set);
* ``encoder``: the decoder's still-counts time at speed over its trip time;
* ``undervoltage``: the supply's drop below the bridge's nominal supply over the drop the
  brown-out level allows;
* ``arrival``: at the tick the board declares a move arrived (HOLDING), the sheet's true
  depth's distance from the target over what the board promises there: the arrival window
  (20 um of depth) plus the depth that its belief's error at rest and one count of pull make
  at the target (``belief`` m of pull: 50 um, a lot of depth near 0 where depth grows as the
  pull's square root); past 1.0 the spoon is not where HOLDING says;
* ``grip_settle``: at the tick the board declares a grip settled, the true pull speed over
  ``grip_creep_speed`` (a settle declared on a rotor still closing on the food).

The ratio is per tick, before each test's debounce: a single tick past 1.0 is filtered there.
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Callable

from protocol.enums import Fault, State

from ..firmware.encoder_decoder import FROZEN_TRIP

if TYPE_CHECKING:  # pragma: no cover
    from .simulator import Simulator

#: each detector's name and the fault bits whose presence in the plant makes its statistic
#: no ordinary use (a contact's cause is food or an obstacle at the sheet: JAM's). A grip on
#: food is ordinary use for the jam test, which must never read food as rigid
CAUSES: dict[str, Fault] = {
    "contact": Fault.JAM, "string_break": Fault.STRING_BREAK | Fault.STRING_SLACK,
    "jam": Fault.NONE, "encoder": Fault.ENCODER, "undervoltage": Fault.UNDERVOLTAGE,
    "arrival": Fault.NONE, "grip_settle": Fault.NONE,
}
DETECTORS = tuple(CAUSES)


class DetectorMargins:
    """The peak statistic of every detector in ordinary use (:data:`DETECTORS`)."""

    def __init__(self, belief: float = 50e-6) -> None:
        self.peaks: dict[str, float] = dict.fromkeys(DETECTORS, 0.0)
        self.belief = belief  #: m of pull: the belief's promised error at rest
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
        ratios = det.ratios
        holding = fw.state is State.HOLDING
        if plant.hbridge.sag > 0.0 or plant.load.jam_at is not None or plant.string.broken \
                or plant.encoder.lost or fw.faults.latched:
            ratios.clear()
            self._was_moving = False
            return
        for name, ratio in ratios.items():
            self._note(name, ratio, recent)
        ratios.clear()
        if fw.state is not State.BOOT:
            self._note("encoder", fw.encoder.frozen_time / FROZEN_TRIP, recent)
        nominal, level = plant.hbridge.supply_voltage, fw.config.undervoltage
        self._note("undervoltage", (nominal - fw.supply) / (nominal - level), recent)
        if holding and self._was_moving:
            cfg = det.config
            if det.arrival.count >= cfg.arrival_ticks:
                target = fw.depth_loop.trajectory.target
                spread = fw.config.counts_to_pulley + self.belief
                at = fw.depth_at(target)
                window = cfg.arrival_depth + max(fw.depth_at(target + spread) - at,
                                                 at - fw.depth_at(target - spread))
                self._note("arrival", abs(fw.depth_at(plant.state.dx) - at) / window, recent)
            elif det.grip_settled.count >= cfg.grip_settle_ticks:
                speed = abs(plant.state.speed) * plant.pulley.radius / plant.gearbox.ratio
                self._note("grip_settle", speed / cfg.grip_creep_speed, recent)
        self._was_moving = fw.state is State.MOVING

    def merge(self, other: dict[str, float]) -> None:
        """Take the larger of each peak from ``other`` (another run's :attr:`peaks`)."""
        for name, ratio in other.items():
            self.peaks[name] = max(self.peaks[name], ratio)
