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

Each detector has two peaks. :attr:`DetectorMargins.peaks` is per tick, before the test's
debounce (a single tick past 1.0 is filtered there). :attr:`DetectorMargins.debounced` is
over the debounce: the least ratio of the test's last ``N`` consecutive ticks (``N`` its
debounce, :data:`DEBOUNCE`), so 1.0 there is the test latching: the margin against a false
fault. A detector without a debounce has the same peak in both.
"""
from __future__ import annotations

from collections import deque
from typing import TYPE_CHECKING, Callable

from protocol.enums import Fault, State

from ..firmware.detector_registry import REGISTRY, Detector
from ..firmware.detectors import DetectorConfig
from ..firmware.encoder_decoder import FROZEN_TRIP

if TYPE_CHECKING:  # pragma: no cover
    from .simulator import Simulator

#: every detector, in the registry's order
DETECTORS: tuple[Detector, ...] = tuple(spec.detector for spec in REGISTRY)
#: each detector's plant causes: with one present its statistic is no ordinary use
CAUSES: dict[Detector, Fault] = {spec.detector: spec.causes for spec in REGISTRY}
#: the factory detector settings (an instance's: a compiled dataclass's class attribute is
#: its field's descriptor, not its default)
_FACTORY = DetectorConfig()
#: the consecutive ticks each debounced test's condition must hold (its registry field)
DEBOUNCE: dict[Detector, int] = {spec.detector: getattr(_FACTORY, spec.debounce)
                                 for spec in REGISTRY if spec.debounce is not None}
#: the detectors whose statistic the firmware's own tests leave in ``Detectors.ratios``
_FIRMWARE_RATIOS = (Detector.CONTACT, Detector.STRING_BREAK, Detector.JAM)


class DetectorMargins:
    """The peak statistic of every detector in ordinary use (:data:`DETECTORS`)."""

    def __init__(self, belief: float = 50e-6) -> None:
        self.peaks: dict[Detector, float] = dict.fromkeys(DETECTORS, 0.0)
        self.debounced: dict[Detector, float] = dict.fromkeys(DETECTORS, 0.0)
        #: where each debounced peak was: the board's state, its planned speed and the true
        #: pull, at what board time (a thin margin is found again from this)
        self.where: dict[Detector, str] = dict.fromkeys(DETECTORS, "")
        self.belief = belief  #: m of pull: the belief's promised error at rest
        self._was_moving = False
        self._last: dict[Detector, deque[float]] = {
            name: deque(maxlen=DEBOUNCE.get(name, 1)) for name in DETECTORS}

    def _note(self, name: Detector, ratio: float, recent: Callable[[], Fault],
              sim: "Simulator") -> None:
        last = self._last[name]
        last.append(ratio)
        held = min(last) if len(last) == last.maxlen else 0.0
        if ratio <= self.peaks[name] and held <= self.debounced[name] \
                or recent() & CAUSES[name]:
            return
        self.peaks[name] = max(self.peaks[name], ratio)
        if held > self.debounced[name]:
            self.debounced[name] = held
            fw = sim.firmware
            self.where[name] = (
                f"{fw.state.name} planned {fw.depth_loop.trajectory.v * 1e3:.1f} mm/s, pull "
                f"{sim.plant.state.dx * 1e3:.3f} mm, t={sim.time:.3f} s")

    def _skip(self) -> None:
        """No ordinary use this tick: the debounced runs start over."""
        for last in self._last.values():
            last.clear()

    def update(self, sim: "Simulator", recent: Callable[[], Fault],
               home_void: bool = False, opted_out: bool = False) -> None:
        """One depth tick of a powered board; ``recent()``: every fault cause the plant held
        within the monitor's memory (asked only of a new peak). Neither of these is
        ordinary use:

        * ``home_void``: the plant was changed behind the board's back (a new string fitted
          slack) and it has not homed since (a move that arrives on a string refitted 2 mm
          slack mid-move leaves the sheet flat: arrival's statistic reads 33.7 of its
          threshold), or the board's sheet registers describe another sheet;
        * ``opted_out``: the true tension passed the hard limit within the monitor's memory
          under ``impact_envelope`` 0, the documented opt-out. Such an impact is a real
          tension past the jam test's level, not a false reading of one (a close at
          120 mm/s onto an almond: 7.1 N true against a 6.0 N level, which the estimate
          reached at 0.995 of it as the impact decayed)."""
        fw, plant = sim.firmware, sim.plant
        det = fw.detectors
        det.track = True  # (a reboot builds the detectors anew)
        ratios = det.ratios
        holding = fw.state is State.HOLDING
        if plant.hbridge.sag > 0.0 or plant.load.jam_at is not None or plant.string.broken \
                or plant.encoder.lost or int(fw.faults.latched) or home_void or opted_out:
            ratios.clear()
            self._skip()
            self._was_moving = False
            return
        for name in _FIRMWARE_RATIOS:  # (a test that did not look this tick breaks its run)
            if name in ratios:
                self._note(name, ratios[name], recent, sim)
            else:
                self._last[name].clear()
        ratios.clear()
        if fw.state is not State.BOOT:
            self._note(Detector.ENCODER, fw.encoder.frozen_time / FROZEN_TRIP, recent, sim)
        nominal, level = plant.hbridge.supply_voltage, fw.config.undervoltage
        self._note(Detector.UNDERVOLTAGE, (nominal - fw.supply) / (nominal - level), recent, sim)
        if holding and self._was_moving:
            cfg = det.config
            if det.arrival.count >= cfg.arrival_ticks:
                target = fw.depth_loop.trajectory.target
                spread = fw.config.counts_to_pulley + self.belief
                at = fw.depth_at(target)
                window = cfg.arrival_depth + max(fw.depth_at(target + spread) - at,
                                                 at - fw.depth_at(target - spread))
                self._note(Detector.ARRIVAL, abs(fw.depth_at(plant.state.dx) - at) / window, recent,
                           sim)
            elif det.grip_settle.count >= cfg.grip_settle_ticks:
                speed = abs(plant.state.speed) * plant.pulley.radius / plant.gearbox.ratio
                self._note(Detector.GRIP_SETTLE, speed / cfg.grip_creep_speed, recent, sim)
        self._was_moving = fw.state is State.MOVING

    def merge(self, other: "DetectorMargins") -> None:
        """Take the larger of each peak from ``other`` (another run's), with its
        :attr:`where`."""
        for name in DETECTORS:
            self.peaks[name] = max(self.peaks[name], other.peaks[name])
            if other.debounced[name] > self.debounced[name]:
                self.debounced[name], self.where[name] = \
                    other.debounced[name], other.where[name]

    def summary(self, run: str = "") -> dict[str, dict[str, float | str]]:
        """Each detector's peaks and where, ``run`` naming the run before it: plain data
        under each detector's name, for a report or a process pool."""
        return {name.value: {"peak": self.peaks[name], "debounced": self.debounced[name],
                       "where": f"{run}{self.where[name]}" if self.where[name] else ""}
                for name in DETECTORS}

    @classmethod
    def from_summary(cls, summary: dict[str, dict[str, float | str]]) -> "DetectorMargins":
        """The margins a :meth:`summary` describes."""
        margins = cls()
        for key, row in summary.items():
            name = Detector(key)
            margins.peaks[name] = float(row["peak"])
            margins.debounced[name] = float(row["debounced"])
            margins.where[name] = str(row["where"])
        return margins
