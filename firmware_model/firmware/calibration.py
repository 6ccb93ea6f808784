"""The board calibrates its sheet: ``kx, ky`` from the motor's current, in seconds, with no
bench (``protocol.messages.Calibrate``).

A sheet on the wrong stiffness registers homes off (the home is read off the model's force)
and feeds the wrong force forward, so calibration trusts neither: like homing it works on
the raw wound coordinate, at its own current cap, with the depth task's detectors out of
the loop (only the hard limits and the parts' own faults stand), and the sheet's geometry
(``sheet_lx0, sheet_ly0``) is the only register it takes. Its phases:

1. **RELEASE**: pay out until the tension estimate reads slack (JAM if it never does);
2. **SLACKEN**: pay out ``slack_travel`` more, so the sweep starts slack and the reading's
   own zero is in it;
3. **IN**: pull in at ``sweep_speed``, a sample every ``sample_ticks``, until the tension
   reaches ``tension`` (or the tension limit's share of it) or the stroke; none rising
   within it is no response (STRING_SLACK);
4. **OUT**: pay out at the same speed back to where the sweep began, sampling.

Then :func:`firmware_model.sheet.kirigami.fit_sweep` fits the paper's model to the two
strokes, the taut point and the reading's zero and friction with it, and the board reports
the fit (CalibrationFit, CalibrationResult) and is READY, not homed. Running the sweep on
the board, as ODrive runs its calibration, keeps the host out of the loop: the detectors
that a misdescribed sheet would trip stay off for exactly the sweep, and the samples never
cross the link.
"""
from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

from protocol.enums import Fault

from ..sheet.kirigami import FitError, Sheet, SweepFit, fit_sweep, sweep_model
from .loop_gains import FACTORY_GAINS
from .enum_members import members
from .trajectory import Trajectory


@dataclass(frozen=True)
class CalibrationConfig:
    """The sweep's settings, SI."""

    #: m/s paid out while releasing, and the travel at most (the longest sheet's stroke and
    #: a margin: past it something holds the sheet closed)
    release_speed: float = 20e-3
    release_travel: float = 50e-3
    #: N below which the string is slack, for ``slack_ticks`` quiet ticks
    slack_tension: float = 0.05
    slack_ticks: int = 20
    #: m paid out once slack: the sweep starts this far short of taut
    slack_travel: float = 2e-3
    #: m/s of the sweep both ways: slow against the 5 ms estimate (its lag at 4 mm/s on the
    #: stiffest sheet is ~7 mN) and inside 10 s of board time for a whole stroke
    sweep_speed: float = 5e-3
    #: m/s^2 of the plan's acceleration
    accel: float = 0.2
    #: N: the sweep turns back at this tension, or at ``tension_share`` of the tension
    #: limit if that is lower; a tension limit whose share is below ``least_tension`` leaves
    #: too little of the sheet's curve to fit (Calibrate is refused OUT_OF_RANGE)
    tension: float = 3.0
    tension_share: float = 0.8
    #: of the stroke limit: the most the sweep pulls past where the string took tension
    #: (deeper, the sheet's stiff end: the estimate's lag on its steep force, and the in and
    #: out strokes disagree)
    stroke_share: float = 0.85
    least_tension: float = 1.0
    #: N: a sweep in whose samples never rose this far above its first ``baseline_samples``
    #: (the string slack) got no response (a slack or broken string); the softest sheet of
    #: the register ranges reads ~0.5 N at 10 mm of pull
    response_tension: float = 0.3
    baseline_samples: int = 20
    #: depth ticks between samples
    sample_ticks: int = 4
    #: the depth loop's gains the sweep drives on: the factory's, whatever the registers
    #: say, as it drives within its own current cap. The fit's friction cancels only for
    #: strokes driven alike: a loop with no integrator (``depth_ki`` 0) swept sheet E
    #: 1.1 N/m (0.6 %) off kx, past the 0.8 N/m it stated
    depth_gains: tuple[float, float, float] = FACTORY_GAINS


class CalibrationPhase(enum.Enum):
    RELEASE = "paying out until the string is slack"
    SLACKEN = "paying out the slack travel"
    IN = "sweeping in"
    OUT = "sweeping out"
    DONE = "done"


PHASE = members(CalibrationPhase)


@dataclass(frozen=True)
class CalibrationFailed:
    """The sweep could not measure the sheet; ``fault`` names why."""

    fault: Fault
    reason: str


@dataclass(frozen=True)
class CalibrationDone:
    """The sweep ended: its fit, or None where the samples determine no ``kx, ky``; with a
    fit, each sample as ``(pull past the taut point m, tension N, the fit there N)``."""

    fit: SweepFit | None
    reason: str
    samples: tuple[tuple[float, float, float], ...] = ()


@dataclass
class SheetCalibration:
    """The calibration sweep, stepped at the depth-loop rate on the wound coordinate; the
    axis runs the depth loop on it within :attr:`current_cap`."""

    config: CalibrationConfig = field(default_factory=CalibrationConfig)
    phase: CalibrationPhase = PHASE.DONE
    #: A the drive never exceeds while calibrating (set by :meth:`start`)
    current_cap: float = 0.0
    #: the last sweep's outcome, until the link has reported it
    outcome: CalibrationDone | None = None
    _x: list[float] = field(default_factory=list)
    _tension: list[float] = field(default_factory=list)
    _direction: list[float] = field(default_factory=list)
    _start: float = 0.0
    _slack: int = 0
    _ticks: int = 0
    _turn: float = 0.0
    _stroke: float = 0.0
    #: m: the wound coordinate where the sweep in first read the string taking tension
    _taut: float | None = None

    def start(self, trajectory: Trajectory, wound: float, stroke: float,
              tension_limit: float, friction: float, force_per_amp: float) -> None:
        """Begin at ``wound`` (m), whatever the sheet is doing: ``stroke`` (m) the most the
        sweep pulls in past where the string takes tension, ``tension_limit`` (N) the limit
        in force."""
        cfg = self.config
        trajectory.reset(wound)
        trajectory.plan(wound - cfg.release_travel, cfg.release_speed, cfg.accel)
        self.phase = PHASE.RELEASE
        self.outcome = None
        self._x, self._tension, self._direction = [], [], []
        self._slack = self._ticks = 0
        self._turn = min(cfg.tension, cfg.tension_share * tension_limit)
        self._stroke = stroke
        self._taut = None
        self.current_cap = (self._turn + 2.0 * friction) / force_per_amp

    def can_sweep(self, tension_limit: float) -> bool:
        """A sweep under ``tension_limit`` (N) reaches ``least_tension``."""
        return self.config.tension_share * tension_limit >= self.config.least_tension

    def take_outcome(self) -> CalibrationDone | None:
        """The outcome not yet reported (once)."""
        outcome, self.outcome = self.outcome, None
        return outcome

    def step(self, trajectory: Trajectory, x: float, tension: float, sheet: Sheet,
             tension_limit: float) -> CalibrationDone | CalibrationFailed | None:
        """One depth tick, after the trajectory moved: ``x`` (m) the string wound less its
        stretch, ``tension`` (N) the current-based estimate, unclamped; ``sheet`` the
        registers' (its geometry is what the fit takes); ``tension_limit`` (N) the limit in
        force now (one written lower mid-sweep turns it back sooner). Plans the next
        reference; returns the outcome once there is one."""
        cfg = self.config
        tr = trajectory
        quiet = tr.a == 0.0
        if self.phase is PHASE.RELEASE:
            self._slack = self._slack + 1 if quiet and tension < cfg.slack_tension else 0
            if self._slack >= cfg.slack_ticks:
                self.phase = PHASE.SLACKEN
                tr.plan(tr.x - cfg.slack_travel, cfg.release_speed, cfg.accel)
            elif tr.done:
                return CalibrationFailed(Fault.JAM, "the tension did not fall while paying "
                                         f"out {cfg.release_travel * 1e3:.0f} mm")
            return None
        if self.phase is PHASE.SLACKEN:
            if tr.done:
                self.phase = PHASE.IN
                self._start = tr.x
                # (as far as the release may have paid out, and the stroke past taut)
                tr.plan(tr.x + cfg.release_travel + self._stroke, cfg.sweep_speed, cfg.accel)
            return None
        self._ticks += 1
        if quiet and self._ticks % cfg.sample_ticks == 0:
            self._x.append(x)
            self._tension.append(tension)
            self._direction.append(1.0 if self.phase is PHASE.IN else -1.0)
        if self.phase is PHASE.IN:
            if self._taut is None and len(self._tension) > cfg.baseline_samples and \
                    self._rise() > 2.0 * cfg.slack_tension:
                self._taut = tr.x
            turn = min(self._turn, cfg.tension_share * tension_limit)
            stroked = self._taut is not None and tr.x - self._taut >= self._stroke
            if tension >= turn or stroked or tr.done:  # (the tension, the stroke, or all)
                if self._rise() < cfg.response_tension:
                    return CalibrationFailed(Fault.STRING_SLACK, "no tension rose over "
                                             f"{(tr.x - self._start) * 1e3:.1f} mm of sweep")
                self.phase = PHASE.OUT
                # back to slack: where the string took tension, less the slack travel (a
                # sweep that ends where the next one begins does not drift out)
                back = self._start if self._taut is None else self._taut - cfg.slack_travel
                tr.plan(back, cfg.sweep_speed, cfg.accel)
            return None
        if not tr.done:
            return None
        self.phase = PHASE.DONE
        try:
            fit = fit_sweep(sheet, self._x, self._tension, self._direction)
        except FitError as exc:
            return CalibrationDone(None, str(exc))
        if not (math.isfinite(fit.kx) and math.isfinite(fit.ky)):
            return CalibrationDone(None, "the fit is not finite")
        model = sweep_model(sheet, fit, self._x, self._direction)
        return CalibrationDone(fit, "", tuple(
            (x - fit.offset, t, float(m)) for x, t, m in zip(self._x, self._tension, model)))

    def _rise(self) -> float:
        """N the sweep's samples rose above its first ones (the string slack there)."""
        first = self._tension[:self.config.baseline_samples]
        if not first:
            return 0.0
        return max(self._tension) - sum(first) / len(first)

    def finish(self, outcome: CalibrationDone) -> None:
        """Keep ``outcome`` for the link to report."""
        self.outcome = outcome
