"""Homing: find the pulley position at which the sheet's pull is zero, from any state.

Everything the firmware believes about the pull rests on this home (the encoder counts only
relative motion). The board may start homing in any state: the sheet held deformed by gear
friction (after a reboot, a power loss or a coast), the string taut mid-hold (``home()`` from
HOLDING or MOVING), the string slack (the pulley paid out past the sheet), food in the spoon.
So homing never trusts where it starts. It works in the raw wound coordinate (string wound
since boot, m) and runs three phases:

1. **RELEASE**: pay the string out at ``release_speed`` until the tension estimate reads slack
   for ``slack_ticks`` in a row. Paying out lets the sheet relax, whatever held it, down to
   its rest (``dx = 0``), where the string goes slack. Releasing is fast: the massless sheet
   follows within ``c / Ft'`` (~1 ms).
2. **SLACKEN**: pay out more (the baseline's travel, what the release may have left of the
   registers' sheet's pull, and ``slack_margin``), so that the reel-in starts with the sheet
   at rest and the string surely slack for the baseline.
3. **REEL**: reel in at ``reel_speed``. Once the estimate passes ``taut_tension``, every
   depth tick gives one estimate of the home from the sheet model, ``dx_for_force(T - c v)
   + v tau + T/k - wound`` (the estimate lags the truth by the observer's ``tau``; ``c v`` is
   the sheet's viscous share of the tension at the reel speed ``v``); their median is
   the home. The spread of those estimates tells the sheet from something rigid: the sheet's
   gentle force curve gives estimates that agree, a jam gives a tension that rises far faster
   than the model allows, and estimates that do not.

It ends in a named fault when the home cannot be found: JAM when the tension does not fall
while paying out more than the stroke (something holds the sheet closed) or the reel-in meets
something stiffer than the sheet; SHEET_MISMATCH when the tension rises over a travel the
registers' sheet does not need (they name another sheet); STRING_SLACK when no tension rises
within ``max_travel`` of reel-in (a broken string, or one slacker than that).
"""
from __future__ import annotations

import enum
import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from protocol.enums import Fault

from ..sheet.kirigami import Sheet
from .config import BoardConfig
from .enum_members import members
from .homing_config import HomingConfig
from .trajectory import Trajectory


class HomingPhase(enum.Enum):
    RELEASE = "paying out until the string is slack"
    SLACKEN = "paying out the slack margin"
    REEL = "reeling in until the string pulls the sheet"


#: the phases as plain attributes: homing asks every tick (:mod:`.enum_members`)
PHASE = members(HomingPhase)


@dataclass(frozen=True)
class HomeFound:
    """Homing's result: ``home_offset`` (m) such that ``dx = wound - T/k + home_offset``."""

    home_offset: float


@dataclass(frozen=True)
class HomeFailed:
    """Homing could not find the home; ``fault`` names why."""

    fault: Fault
    reason: str


@dataclass
class Homing:
    """The homing sequence, stepped at the depth-loop rate. It plans the trajectory on the
    wound coordinate; the axis runs the depth loop on it with ``current_cap`` (A)."""

    board: BoardConfig
    config: HomingConfig = field(default_factory=HomingConfig)
    phase: HomingPhase = PHASE.RELEASE
    samples: list[tuple[float, float]] = field(default_factory=list)
    _sheet: Sheet | None = None
    _lag: float = 0.0
    _start: float = 0.0
    _quiet: int = 0
    _slack: int = 0
    _baseline: list[float] = field(default_factory=list)
    _speeds: list[float] = field(default_factory=list)
    #: the release's last ``2 release_speed_ticks`` measured speeds (m/s)
    _release_speeds: deque[float] = field(default_factory=deque)
    _zero: float | None = None
    _retries: int = 0
    #: the baseline's first REEL tick and the one past its last (indices into ``_speeds``)
    _baseline_first: int = 0
    _baseline_end: int = 0
    #: the sheet :meth:`slacken_travel` last computed for, and its result (m)
    _slacken_sheet: Sheet | None = None
    _slacken: float = 0.0

    def __post_init__(self) -> None:
        c = self.board
        #: Current (A) the homing drive never exceeds: the motor's pull at 6x the taut
        #: tension plus the gear friction (~1.1 N at the string), far inside the hard limit
        #: (both configs are frozen: computed once, the depth task reads it every tick)
        self.current_cap = (self.config.taut_tension * 6.0 + c.friction_force) / c.force_per_amp

    def start(self, trajectory: Trajectory, wound: float, sheet: Sheet, lag: float) -> None:
        """Begin at ``wound`` (m, string wound since boot), whatever the sheet is doing.
        ``sheet`` is the model the home is read against; ``lag`` (s) the tension estimate's
        time constant."""
        cfg = self.config
        trajectory.reset(wound)
        trajectory.a_max = cfg.accel
        trajectory.v_max = cfg.release_speed
        trajectory.target = wound - self.release_travel(sheet)
        self.phase = PHASE.RELEASE
        self.samples = []
        self._sheet, self._lag = sheet, lag
        self._start = wound
        self._quiet = self._slack = 0
        self._release_speeds = deque(maxlen=2 * cfg.release_speed_ticks)
        self._zero = None
        self._retries = 0
        self._reset_baseline()

    def release_travel(self, sheet: Sheet) -> float:
        """m: the most the release pays out before JAM: the whole stroke of ``sheet`` (the
        registers') and the margin, and at least ``release_travel``."""
        cfg = self.config
        return max(cfg.release_travel, sheet.dx_max + cfg.release_margin)

    def slacken_travel(self, sheet: Sheet | None) -> float:
        """m the string is paid out once slack, on ``sheet`` (the registers'): the baseline's
        travel, the pull at which the sheet's force is twice the slack threshold (as much as
        the release may leave) and the margin. Kept for the last sheet asked (the inverse
        costs ~1 ms, and the truth monitor asks every tick)."""
        assert sheet is not None, "homing stepped before it was started"
        if sheet is not self._slacken_sheet:
            cfg = self.config
            self._slacken_sheet = sheet
            self._slacken = cfg.baseline_travel + cfg.slack_margin + float(
                sheet.dx_for_force(2.0 * cfg.slack_tension))
        return self._slacken

    def _reset_baseline(self) -> None:
        self._baseline, self._speeds = [], []
        self._baseline_first = self._baseline_end = 0

    def step(self, trajectory: Trajectory, wound: float, speed: float,
             tension: float, capped: bool) -> HomeFound | HomeFailed | None:
        """One depth tick, after the trajectory moved: ``wound`` (m) and ``speed`` (m/s) now,
        ``tension`` (N) the current-based estimate, unclamped (its zero may be off),
        ``capped`` the drive at ``current_cap`` this tick. Plans the next reference; returns
        the outcome once there is one."""
        cfg = self.config
        tr = trajectory
        tracking = abs(speed - tr.v) < cfg.tracking * abs(tr.v) + cfg.tracking_floor
        # (a capped drive is one the rotor does not follow: its acceleration is unplanned.
        # A reboot mid-move homes on a rotor back-driven at 35 mm/s; the capped PID caught
        # it up through the reference's speed, and its acceleration read -0.43 N with the
        # string taut at 0.2 N: "slack", and a home 60 um off)
        steady = tr.a == 0.0 and tracking and not capped
        self._quiet = self._quiet + 1 if steady else 0
        quiet = self._quiet > cfg.quiet_ticks
        if self.phase is PHASE.RELEASE:
            self._release_speeds.append(speed)
            # (a rotor speeding up the pay-out reads low by its acceleration: that is added
            # back; one slowing reads high, and is left to read high, which only pays out
            # more: its acceleration, measured over the last 20 ms, lags a deceleration that
            # is dying away, and taken out it read a sheet still at 0.12 N as slack)
            self._slack = self._slack + 1 if quiet and tension - min(self._rotor_pull(), 0.0) \
                < cfg.slack_tension else 0
            if self._slack >= cfg.slack_ticks:
                self.phase = PHASE.SLACKEN
                tr.target = tr.x - self.slacken_travel(self._sheet)
            elif tr.done:
                assert self._sheet is not None, "homing stepped before it was started"
                travel = self.release_travel(self._sheet)
                return HomeFailed(Fault.JAM, "the tension did not fall while paying out "
                                  f"{travel * 1e3:.1f} mm")
            return None
        if self.phase is PHASE.SLACKEN:
            if tr.done:
                self.phase = PHASE.REEL
                self._start = wound
                tr.v_max = cfg.reel_speed
                tr.target = tr.x + 2.0 * cfg.max_travel  # cruise: the home comes long before
            return None
        if tr.x - wound > cfg.stall_lag:  # the rotor stopped, the reference went on
            # (the sheet alone cannot stall it: the cap pulls past 4x the taut tension)
            return HomeFailed(Fault.JAM, "the reel-in stalled against something")
        if self._zero is None:
            self._speeds.append(speed)
        if not quiet:
            return None
        if wound - self._start < cfg.baseline_travel:
            if not self._baseline:
                self._baseline_first = len(self._speeds) - 1
            self._baseline.append(tension)
            self._baseline_end = len(self._speeds)
            return None
        if self._zero is None:
            if self._baseline_unsteady():
                return self._slacken_again(tr, wound)
            self._zero = self._baseline_zero()
        tension -= self._zero
        if tension >= cfg.taut_tension:
            self.samples.append((tension, wound))
            if tension >= 4.0 * cfg.taut_tension and len(self.samples) >= cfg.min_samples:
                return self._home()
        if wound - self._start > cfg.max_travel:
            return HomeFailed(Fault.STRING_SLACK, "no tension within "
                              f"{cfg.max_travel * 1e3:.0f} mm of reel-in")
        return None

    def _rotor_pull(self) -> float:
        """N: what the rotor's own acceleration puts into the estimate during the release,
        ``m a`` over its last ``2 release_speed_ticks`` (the mean speeds of their halves;
        -inf until there are that many: no slack yet). The estimate subtracts only the plan's
        acceleration: a rotor still catching up the pay-out's speed reads its own
        acceleration as tension, and on a soft sheet its estimate can read "slack" under
        a sheet still pulled in (``docs/DECISIONS.md``: the release's slack test)."""
        speeds = self._release_speeds
        n = self.config.release_speed_ticks
        if len(speeds) < 2 * n:
            return -math.inf
        first = sum(speeds[i] for i in range(n)) / n
        second = sum(speeds[i] for i in range(n, 2 * n)) / n
        return self.board.reflected_mass * (second - first) * self.board.depth_rate / n

    def _baseline_unsteady(self) -> bool:
        """The slack baseline cannot give the zero: too short to take the rotor's own
        acceleration out of it (a rotor that tracked the reel only late), or its halves
        differ by more than ``baseline_rise``."""
        cfg = self.config
        lag = round(self._lag * self.board.depth_rate)
        if self._baseline_end - self._baseline_first < 2 * cfg.baseline_speed_ticks + lag:
            return True
        half = len(self._baseline) // 2
        first = sum(self._baseline[:half]) / half
        second = sum(self._baseline[half:]) / (len(self._baseline) - half)
        return abs(second - first) > cfg.baseline_rise

    def _slacken_again(self, trajectory: Trajectory, wound: float) -> HomeFailed | None:
        """The baseline was unsteady: pay out what was reeled in and the slack margin again,
        and reel in afresh (JAM after ``baseline_retries``)."""
        cfg = self.config
        self._retries += 1
        if self._retries > cfg.baseline_retries:
            return HomeFailed(Fault.JAM, "the slack baseline was unsteady "
                              f"{self._retries} times")
        self.phase = PHASE.SLACKEN
        trajectory.v_max = cfg.release_speed
        trajectory.target = trajectory.x - (wound - self._start) - \
            self.slacken_travel(self._sheet)
        self._reset_baseline()
        return None

    def _baseline_zero(self) -> float:
        """The tension estimate's zero (N): its mean over the slack baseline, less what the
        rotor's own acceleration put into it.

        With the string slack the estimate is the motor's pull less the friction and the
        planned inertia (none, at the reel's cruise): whatever the rotor really accelerates
        reads as tension, ``m a``. Over an interval that averages to ``m (v_end - v_start) /
        span``, with the speeds taken one estimate lag earlier (the estimate is a low-pass of
        ``m a``). A rotor that happens to slow by 0.4 mm/s over the baseline otherwise biases
        the zero by 4 mN: 25 um of home on the 176 N/m slope the home is read on.

        Each end's speed is the mean of ``baseline_speed_ticks`` measured speeds, which is
        the speed at the window's centre: the interval is the one between the centres, and
        the estimate's mean is taken over that interval too. (Over the whole baseline it
        would count the acceleration of the first half window, the largest on a rotor still
        settling onto the reel speed, that the speeds leave out.)"""
        n = self.config.baseline_speed_ticks
        lag = round(self._lag * self.board.depth_rate)
        # (a steady baseline spans 2 n + lag ticks, and starts past the reel's first quiet
        # ticks: both windows lie inside it)
        start, end = self._baseline_first - lag, self._baseline_end - lag
        v = self._speeds
        v_start = sum(v[start:start + n]) / n
        v_end = sum(v[end - n:end]) / n
        span = (end - start - n) / self.board.depth_rate
        accel = (v_end - v_start) / span
        inner = self._baseline[n // 2:len(self._baseline) - (n - n // 2)]
        return sum(inner) / len(inner) - self.board.reflected_mass * accel

    def _home(self) -> HomeFound | HomeFailed:
        """The home from the samples, or JAM if the tension rose over far less travel than
        the sheet needs for it (something stiffer than the sheet), or SHEET_MISMATCH if it rose
        over a travel the registers' sheet does not need (another sheet)."""
        cfg = self.config
        sheet = self._sheet
        assert sheet is not None, "homing stepped before it was started"
        t = np.array([s[0] for s in self.samples])
        wound = np.array([s[1] for s in self.samples])
        top = sheet.model_top
        # the force curve's share of the tension: less the sheet's viscous force at the
        # reel speed. A jolt (a jam met while reeling) can put a sample past the stroke,
        # where the model has no force: clamp it there, and let the travel test tell
        curve = np.clip(t - cfg.sheet_viscosity * cfg.reel_speed, 0.0, float(sheet.force(top)))
        dx_true = np.minimum(sheet.dx_for_force(curve) + cfg.reel_speed * self._lag, top)
        stretched = dx_true + sheet.force(dx_true) / self.board.string_stiffness
        ends = min(cfg.min_samples // 2, len(t) // 2)
        travel = float(wound[-ends:].mean() - wound[:ends].mean())
        needed = float(stretched[-ends:].mean() - stretched[:ends].mean())
        if travel < cfg.jam_travel * needed:
            return HomeFailed(Fault.JAM, f"the tension rose over {travel * 1e3:.2f} mm of "
                              f"reel-in where the sheet needs {needed * 1e3:.2f} mm")
        # (a stiff sheet's taut range is short, 0.13 mm at 2000 N/m, and the estimate's own
        # lag reads up to a quarter of it short: the low side allows the lag's travel)
        lag_travel = cfg.reel_speed * self._lag
        if not needed / cfg.sheet_tolerance - lag_travel <= travel <= \
                needed * cfg.sheet_tolerance:
            return HomeFailed(Fault.SHEET_MISMATCH, f"the tension rose over "
                              f"{travel * 1e3:.2f} mm of reel-in where the registers' sheet "
                              f"needs {needed * 1e3:.2f} mm")
        return HomeFound(float(np.median(stretched - wound)))
