"""The simulator's truth beside the board's belief: what firmware tests and scenes compare.

The firmware knows the plant only through encoder counts, an ADC code and a supply reading;
the plant knows where the sheet really is. These functions put the two side by side, so a
test (or a scene metric) asks "is the board right?" of the plant, never of the firmware.

:class:`TruthMonitor` rides on :attr:`firmware_model.serve.embedded_board.EmbeddedBoard.on_tick` and
checks, every 1 ms tick, against the plant (never against the firmware's own state):

* the believed pull: within :data:`BELIEF_AT_REST` of the true pull while homed, not in
  FAULT and at rest; within :data:`BELIEF_MOVING` while moving (protocol/SPEC.md derives it);
* every fault that latches has its physical cause in the plant (:func:`fault_causes`), now
  or within the last :data:`CAUSE_MEMORY` ticks;
* every contact the board declares, where it can know (homed, its encoder and string
  intact), has food or an obstacle at the sheet, now or within those ticks (the cause of
  JAM: the board's contact and JAM share their cause), or an encoder lost within them (its
  frozen counts are a stalled rotor's);
* the plant's tension and current stay within the hard limits;
* every depth the board reports to the host (``StatusMotion`` and ``Telemetry``, as decoded
  off the wire) is the true depth within the belief's bound, or, before the home is known,
  marked not known: 0 with ``HOMED`` clear, as protocol/SPEC.md says.

It also keeps :attr:`TruthMonitor.margins`, how close ordinary use came to each detector's
threshold (:mod:`.margins`).

A failed check raises :class:`TruthViolation`, out of the simulator's step.
"""
from __future__ import annotations

import functools
import math
from collections import deque
from itertools import islice
from typing import TYPE_CHECKING

import protocol as p
from protocol import params as regmap
from protocol.enums import Fault, StatusFlag

from ..errors import FirmwareModelError
from ..firmware.modes import FAULT, STATE
from ..firmware.config import BoardConfig
from ..firmware.homing_config import HomingConfig
from .margins import DetectorMargins

if TYPE_CHECKING:  # pragma: no cover
    from ..serve.embedded_board import EmbeddedBoard
    from ..plant import Plant
    from ..sheet.kirigami import Sheet
    from .simulator import Simulator


def true_pull(plant: "Plant") -> float:
    """Where the string's end truly is (m of pull): the sheet's pull while the string is
    taut; while it is slack, the string end short of the sheet (the pull the board would
    believe with a right home). A slack string therefore shows as a belief error."""
    s = plant.state
    if s.tension > 0.0 or plant.string.broken:
        return s.dx
    return min(s.dx, plant.pulley_position + plant.string_offset)


def pull_belief_error(sim: "Simulator") -> float:
    """The board's believed pull less the true pull (m), as of its last depth tick."""
    return sim.firmware.dx_meas - true_pull(sim.plant)


def fault_causes(sim: "Simulator", host_silent_for: float = 0.0) -> Fault:
    """The faults whose physical cause is in the plant now (a fault may latch only when its
    bit is here). ``host_silent_for`` (s): how long no frame has reached the board, which
    only the host side knows."""
    sheets = SheetPair()
    sheets.update(sim.plant.load.sheet, sim.firmware.sheet)
    return Fault(_cause_bits(sim, host_silent_for, sheets))


#: the fault bits as plain ints: the monitor asks every tick, and an operation on a Flag
#: member costs a microsecond or two (a quarter of a truth sequence's time went to them)
_BREAK, _SLACK, _ENCODER, _JAM, _WATCHDOG, _UNDERVOLTAGE, _OVERCURRENT, _STROKE, \
    _OVERTEMP, _PARAMS, _SHEET = (int(f) for f in (
        FAULT.STRING_BREAK, FAULT.STRING_SLACK, FAULT.ENCODER, FAULT.JAM, FAULT.WATCHDOG,
        FAULT.UNDERVOLTAGE, FAULT.OVERCURRENT, FAULT.STROKE_LIMIT, FAULT.OVERTEMP,
        FAULT.PARAMS_CORRUPT, FAULT.SHEET_MISMATCH))
#: the factor by which the plant's sheet and the registers' may differ in the travel homing
#: reads the home over before SHEET_MISMATCH has its cause (homing's own test trips at 1.25
#: measured, which reads the true ratio up to 1.07 high: 1.25 / 1.07 = 1.17)
SHEET_CAUSE = 1.15


@functools.lru_cache(maxsize=64)
def home_travel_ratio(plant_sheet: "Sheet", board_sheet: "Sheet") -> float:
    """The travel the plant's sheet takes between homing's taut tension and 4 times it (the
    string's stretch in), over the travel the registers' sheet needs for the same: 1 when
    the registers describe the sheet; under 1 when they name a softer one."""
    cfg, k = HomingConfig(), BoardConfig().string_stiffness

    def travel(sheet: "Sheet") -> float:
        ends = [sheet.dx_for_force(t) for t in (cfg.taut_tension, 4.0 * cfg.taut_tension)]
        return (ends[1] - ends[0]) + 3.0 * cfg.taut_tension / k

    return travel(plant_sheet) / travel(board_sheet)


#: relative differences within which the board's sheet registers describe the plant's
#: sheet: its geometry as the wire's float32 carries it, its stiffnesses within what a
#: calibration measures (``tests/test_calibration.py`` holds it inside these): a
#: calibrated board is held to the whole truth again
_REGISTER_MATCH = {"lx0": 1e-6, "ly0": 1e-6, "kx": 0.01, "ky": 0.03}


@functools.lru_cache(maxsize=64)
def registers_misdescribe(plant_sheet: "Sheet", board_sheet: "Sheet") -> bool:
    """The board's sheet model (its ``sheet_*`` registers) is not the plant's sheet: its
    depth, its sheet force and the stretch it takes out of the pull are then another
    sheet's, and the board cannot know its pull or depth to the truth's bounds till the
    registers describe the sheet again (homing names a misdescription it can measure,
    SHEET_MISMATCH; closer ones are calibration's)."""
    return any(abs(getattr(board_sheet, f) - getattr(plant_sheet, f))
               > match * abs(getattr(plant_sheet, f)) for f, match in _REGISTER_MATCH.items())


class SheetPair:
    """What the monitor asks every tick of the plant's sheet and the registers'
    (:func:`home_travel_ratio`, :func:`registers_misdescribe`), worked out again only when
    either sheet is another object. Both are frozen, so the same objects are the same
    sheets; hashing a frozen dataclass for a cache key (a tuple of its fields) each tick
    cost a twentieth of a truth sequence."""

    def __init__(self) -> None:
        self._plant: "Sheet | None" = None
        self._board: "Sheet | None" = None
        self.travel_ratio = 1.0      #: :func:`home_travel_ratio` of the pair
        self.misdescribe = False     #: :func:`registers_misdescribe` of the pair

    def update(self, plant_sheet: "Sheet", board_sheet: "Sheet") -> None:
        """The pair now: the plant's sheet and the one the board's registers describe."""
        if plant_sheet is self._plant and board_sheet is self._board:
            return
        self._plant, self._board = plant_sheet, board_sheet
        self.travel_ratio = home_travel_ratio(plant_sheet, board_sheet)
        self.misdescribe = registers_misdescribe(plant_sheet, board_sheet)


def _cause_bits(sim: "Simulator", host_silent_for: float, sheets: SheetPair) -> int:
    """:func:`fault_causes` as the int of its bits; ``sheets`` updated to this tick's."""
    plant, fw = sim.plant, sim.firmware
    s = plant.state
    causes = 0
    # the string does not pull the sheet: broken, or slack (a string refitted short of it),
    # which the board cannot tell from broken
    if plant.string.broken or (s.tension == 0.0 and true_pull(plant) < s.dx - 50e-6):
        causes |= _BREAK | _SLACK
    homing = fw.homing
    if plant.string_offset < -(homing.config.max_travel - homing.slacken_travel(fw.sheet)):
        causes |= _SLACK  # slacker than homing reels in
    if plant.encoder.lost:
        causes |= _ENCODER
    load = plant.load
    if (load.jam_at is not None and s.dx >= load.jam_at - 50e-6) or s.dx >= load.stop \
            or s.squeeze > 0.0:
        # against an obstruction: a jam, the end stop, or food (which homing also reads as
        # a force curve its registers do not describe)
        causes |= _JAM | _SHEET
    ratio = sheets.travel_ratio
    if not 1.0 / SHEET_CAUSE <= ratio <= SHEET_CAUSE:
        causes |= _SHEET  # the registers name another sheet
        if ratio < 1.0:
            causes |= _JAM  # (a far softer one: the real sheet reads as rigid to homing)
    if sheets.misdescribe:
        # the tests that read the tension against the sheet model read another sheet's: a
        # break, a slack string or a jam is then the model's error as much as the plant's
        # (``sheet_lx0`` written 52 mm on sheet B, 47 mm: homing passes, and a pull into the
        # real sheet's end stop read as a break)
        causes |= _BREAK | _SLACK | _JAM
    if host_silent_for > fw.watchdog.timeout - 2e-4:  # (the board takes a frame at its next
        causes |= _WATCHDOG                           # cycle, 0.1 ms after it was sent)
    if plant.hbridge.supply(s.current) < fw.config.undervoltage:
        causes |= _UNDERVOLTAGE
    if abs(s.current) > fw.config.overcurrent_trip:
        causes |= _OVERCURRENT
    if s.dx > fw.stroke_limit:
        causes |= _STROKE
    if fw.current_loop.thermal.rise >= fw.current_loop.thermal.fault_level:
        causes |= _OVERTEMP  # the winding's I2t is the board's own model of the cause
    if fw.store.active_slot is None:
        causes |= _PARAMS
    return causes


#: depth ticks the rotor must have been still before the board counts as at rest
REST_TICKS = 10


class RestBelief:
    """The belief error at rest, tick by tick: ``|believed - true|`` pull (m) while the board
    is homed, READY or HOLDING, and the rotor has been still for :data:`REST_TICKS` (with an
    intact string and encoder: otherwise the board cannot know, and says so with a fault)."""

    def __init__(self) -> None:
        self.still = 0
        self.worst = 0.0

    def update(self, sim: "Simulator") -> float | None:
        """Call once a depth tick; returns the error now when at rest, else None."""
        plant, fw = sim.plant, sim.firmware
        self.still = self.still + 1 if plant.state.speed == 0.0 else 0
        # (the cheap tests first, and the fault bit as an int: see :data:`_ENCODER`)
        if not (self.still >= REST_TICKS and sim.powered and fw.homed
                and fw.state in (STATE.READY, STATE.HOLDING) and not plant.string.broken
                and not plant.encoder.lost and not int(fw.faults.latched) & _ENCODER):
            return None
        err = abs(pull_belief_error(sim))
        self.worst = max(self.worst, err)
        return err


# --- the monitor: the board held to the plant at every tick ----------------------------------
HARD_TENSION = regmap.lookup("tension_hard_limit").default  #: N
BELIEF_AT_REST = 50e-6  #: m: the believed pull at rest, against the true one
#: m, while moving: at rest plus the string's stretch at the hard limit. The board takes the
#: stretch out with the model's force; the true tension differs from it by at most the
#: tension itself (5.25 N / 2.6e4 N/m = 0.2 mm)
BELIEF_MOVING = BELIEF_AT_REST + 1.05 * HARD_TENSION / BoardConfig().string_stiffness


def belief_moving(peak_tension: float) -> float:
    """The bound (m) on the believed pull while moving, for a string that has carried up
    to ``peak_tension`` (N) within :data:`CAUSE_MEMORY` ticks: :data:`BELIEF_MOVING`, or
    past the hard limit (``impact_envelope`` 0, the opt-out: an impact may pass it) the
    stretch at that tension, by the same rule. The board's estimate lags the impact, and
    the stretch it takes out is short by what it has not seen yet (an opted-out pull into
    a jam on sheet A, 287 um)."""
    if peak_tension <= 1.05 * HARD_TENSION:
        return BELIEF_MOVING
    return BELIEF_AT_REST + 1.05 * peak_tension / BoardConfig().string_stiffness
#: m: the coarsest depth the wire carries (Telemetry's step)
REPORT_LSB = next(f.scale for f in p.Telemetry.FIELDS if f.name == "depth")
#: ticks a cause is remembered: the slowest detector, a broken string in a hold, waits 25 ms
#: for its estimate to settle, and a cause may be gone by the time it latches
CAUSE_MEMORY = 100


class TruthViolation(FirmwareModelError):
    """The board believed, reported or did something the plant's truth contradicts."""


class TruthMonitor:
    """Checks the invariants at every depth tick of ``board``; a failed one raises
    :class:`TruthViolation`. It stamps the host's frames (for the watchdog's cause), counts
    ticks and keeps the peak tension and the worst belief error at rest."""

    def __init__(self, board: "EmbeddedBoard"):
        self.board = board
        self.sim = board.simulator
        self.last_frame = board.time
        self.ticks = 0
        self.rest = RestBelief()
        self.peak_tension = 0.0
        #: N: the peak tension past the hard limit while ``impact_envelope`` was 0 (the
        #: opt-out, not checked against the limit); 0 if none
        self.opted_out_peak = 0.0
        #: the tension past the hard limit now arose under the opt-out
        self._opted_out_impact = False
        #: the plant was changed behind the board's back (a new string fitted): the home is
        #: void until the board homes again, and the belief is not checked till then
        self.home_void = False
        #: the board's sheet registers describe another sheet than the plant's
        #: (:func:`registers_misdescribe`): its belief and reports are not checked, its hard
        #: limits and its faults' causes are
        self.misdescribed = False
        self._sheets = SheetPair()
        self._seen = self.sim.firmware.faults.latched
        self._in_contact = self.sim.firmware.contact
        self._causes: deque[int] = deque(maxlen=CAUSE_MEMORY)  # (fault bits)
        self._tensions: deque[float] = deque(maxlen=CAUSE_MEMORY)  # (N, the true tension)
        #: ticks left in which a tension past the hard limit is still in :attr:`_tensions`
        self._past_limit_left = 0
        #: the peak of each detector's statistic in ordinary use
        self.margins = DetectorMargins(belief=BELIEF_AT_REST)
        board.on_host_write = self._stamp
        board.on_tick = self
        #: the board's stream as the host will decode it: the messages that carry a depth
        self._deframer = p.Deframer(only=frozenset((p.StatusMotion.ID, p.Telemetry.ID)))
        self._at_rest = False
        self._sent_checked = 0  # of the frames waiting for the host, those already checked
        self._pull_before = 0.0  # m, the true pull at the tick before
        board.on_host_read = self._restart_sent

    def _stamp(self) -> None:
        """A frame from the host: the watchdog's clock restarts."""
        self.last_frame = self.board.time

    def _restart_sent(self) -> None:
        """The host takes every frame waiting for it: none is left to check."""
        self._sent_checked = 0

    def _check_sent(self, sim: "Simulator") -> None:
        """The frames the board has queued for the host since the last tick, decoded as the
        host will, checked as of the tick that made them."""
        pending = sim.from_board
        for chunk in islice(pending, self._sent_checked, None):
            for item in self._deframer.feed(chunk):
                if isinstance(item, (p.StatusMotion, p.Telemetry)):
                    self._check_reported_depth(item.depth)
        self._sent_checked = len(pending)
        self._pull_before = true_pull(sim.plant)

    def _check_reported_depth(self, depth: float) -> None:
        """A depth (m) the host has just received, against the plant's."""
        sim = self.sim
        fw, plant = sim.firmware, sim.plant
        if not fw.homed:
            if not math.isnan(depth) or StatusFlag.HOMED in fw.flags:
                raise TruthViolation(f"unhomed, the board reported a depth of "
                                     f"{depth * 1e3:.4f} mm, not 'not known'")
            return
        if self.home_void or self.misdescribed or fw.state is STATE.FAULT \
                or plant.string.broken or plant.encoder.lost \
                or int(fw.faults.latched) & _ENCODER or fw.state is STATE.HOMING:
            return  # (the board cannot know, and says so with a fault)
        bound = BELIEF_AT_REST if self._at_rest else self._belief_moving()
        # (a reply made between ticks carries the belief of the tick before: the truth then
        # or now, 138 um of pull apart in a 0.14 m/s release)
        pull, before = true_pull(plant), self._pull_before
        low = fw.depth_at(min(pull, before) - bound)
        high = fw.depth_at(max(pull, before) + bound)
        if not low - REPORT_LSB <= depth <= high + REPORT_LSB:
            raise TruthViolation(f"the board reported a depth of {depth * 1e3:.4f} mm, the "
                                 f"sheet's is {fw.depth_at(pull) * 1e3:.4f} mm")

    def _recent(self) -> Fault:
        """Every cause seen within the last :data:`CAUSE_MEMORY` ticks."""
        recent = 0
        for cause in self._causes:
            recent |= cause
        return Fault(recent)

    def _belief_moving(self) -> float:
        """:func:`belief_moving` of the peak true tension (N) of the last
        :data:`CAUSE_MEMORY` ticks (past the hard limit only where the envelope is opted
        out: otherwise that tension is a violation of its own); no peak is sought while
        none has passed it."""
        if self._past_limit_left == 0:
            return BELIEF_MOVING
        return belief_moving(max(self._tensions))

    @property
    def worst_rest_error(self) -> float:
        """The largest belief error at rest seen so far (m)."""
        return self.rest.worst

    def __call__(self, sim: "Simulator") -> None:
        self.ticks += 1
        plant, fw = sim.plant, sim.firmware
        s = plant.state
        if not sim.powered:
            self._seen = FAULT.NONE
            self._in_contact = fw.contact
            return
        self._sheets.update(plant.load.sheet, fw.sheet)
        self.misdescribed = self._sheets.misdescribe
        self._causes.append(_cause_bits(sim, sim.time - self.last_frame, self._sheets))
        self._tensions.append(s.tension)
        self._past_limit_left = CAUSE_MEMORY if s.tension > 1.05 * HARD_TENSION else \
            max(self._past_limit_left - 1, 0)
        self.margins.update(sim, self._recent, self.home_void or self.misdescribed,
                            self._past_limit_left > 0)
        latched = fw.faults.latched
        # (the bits as plain ints: an operation on a Flag member is Python's, a microsecond
        # or two a tick)
        if latched != self._seen:
            uncaused = int(latched) & ~int(self._seen) & ~int(self._recent())
            self._seen = latched
            if uncaused:
                raise TruthViolation(
                    f"{Fault(uncaused)} latched without its cause (plant: dx={s.dx:.6f} m "
                    f"T={s.tension:.3f} N squeeze={s.squeeze:.3f} N)")
        self.peak_tension = max(self.peak_tension, s.tension)
        over = s.tension > 1.05 * HARD_TENSION
        # (impact_envelope 0 is the documented opt-out: an impact may pass the hard limit;
        # neither a pass nor a failure, it is said. The tension it left stays the opt-out's
        # until it falls back under the limit: a reboot that reloads the envelope from the
        # flash cannot undo a sheet held past the limit by the jam the impact met)
        if over and not fw.envelope_on:
            self._opted_out_impact = True
        elif not over:
            self._opted_out_impact = False
        if over:
            if not self._opted_out_impact:
                raise TruthViolation(f"tension {s.tension:.2f} N past the hard limit")
            self.opted_out_peak = max(self.opted_out_peak, s.tension)
        if abs(s.current) > fw.config.overcurrent_trip + 1e-6:
            raise TruthViolation(f"current {s.current:.2f} A past the overcurrent trip")
        if fw.state is STATE.HOMING and not fw.homed:
            # (a homing still searching finds the home of the plant as it is now; one that
            # has found it already and is opening from it found the home of the plant before)
            self.home_void = False
        rest_error = self.rest.update(sim)
        self._at_rest = rest_error is not None
        self._check_sent(sim)
        new_contact = fw.contact and not self._in_contact
        self._in_contact = fw.contact
        if self.home_void or self.misdescribed or not fw.homed or fw.state is STATE.FAULT \
                or plant.string.broken or plant.encoder.lost or int(latched) & _ENCODER:
            # (the board cannot know, and says so with a fault, or has no home yet, or its
            # registers describe another sheet)
            return
        # (a rotor whose counts froze looks stalled, as against food: an encoder lost within
        # the memory, too briefly for its fault, explains a contact, as a close whose encoder
        # is lost for 15 ms at 15 mm/s and comes back)
        if new_contact and not self._recent() & (FAULT.JAM | FAULT.ENCODER):
            raise TruthViolation(
                f"contact declared in {fw.state} with nothing at the sheet (plant: "
                f"dx={s.dx:.6f} m T={s.tension:.3f} N)")
        if rest_error is not None:
            if rest_error > BELIEF_AT_REST:
                raise TruthViolation(f"at rest in {fw.state} the board believes a pull of "
                                     f"{fw.dx_meas * 1e3:.4f} mm, {rest_error * 1e6:.1f} um off")
        elif fw.state is not STATE.HOMING:
            err = abs(pull_belief_error(sim))
            if err > BELIEF_MOVING and err > self._belief_moving():
                raise TruthViolation(f"moving in {fw.state} the board believes a pull of "
                                     f"{fw.dx_meas * 1e3:.4f} mm, {err * 1e6:.1f} um off")
