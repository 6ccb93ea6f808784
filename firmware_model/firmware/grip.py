"""Grip force control: contact met, the sheet held on food at the grip force through the
linkage, damped, never past the move's own target, and the static pull that holds a tension
against the gear friction within the hard limit."""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Callable, NamedTuple

from . import fault_actions, limits, motion, reporting
from .modes import FAULT, MODE, STATE
from .state_table import Event
from .tension_observer import STILL_SPEED

if TYPE_CHECKING:  # pragma: no cover
    from .axis import Firmware


@dataclass
class GripState:
    """The grip's own state. This module writes it; the rest of the firmware reads it, and
    changes it only through :meth:`forget_food`, :meth:`opened_to` and :meth:`go_deeper`."""

    #: N: the tension the grip holds (what the PLL and the momentum observer take as load)
    tension: float = 0.0
    #: m: the pull a grip may not pass (the target it met food on)
    until: float = 0.0
    #: m: the least pull the last grip held its food at, until the sheet opens past it
    #: (the food may then be gone); None: no food known
    food_pull: float | None = None
    #: N: the tension the jam test reads against: the limit in force, or while a limit
    #: lowered mid-grip is still being come down to, what is left of the tension
    jam_reference: float = 0.0
    #: N: the estimates the jam reference follows, the grip's last ticks under the limit
    #: in force, newest last
    jam_recent: deque[float] = field(default_factory=deque)
    #: N: the limit in force the jam reference last read against
    jam_limit: float = 0.0
    #: +1 or -1: which way the rotor last slipped while gripping. A rotor that stopped
    #: moving in was held back by the gear friction: the string pulls its motor's pull less
    #: the friction, and static friction keeps it there (the sheet is massless, the food a
    #: spring: nothing else changes the tension while it is still)
    slip_direction: float = 1.0
    #: 0 approaching, 1 relaxed: how far a settled grip's pull has come down from its
    #: approach to its hold
    relief: float = 0.0
    #: N: the tension a grip met at its move's target holds there (the food at the target
    #: pushes less than grip_force asks), or None: the grip may pull to its own
    ceiling: float | None = None
    #: N: a relaxing grip's tension while its rotor has not slipped: static friction keeps
    #: the string's tension while the pull comes down under it; None otherwise
    still_tension: float | None = None
    #: N: the motor's static pull the grip commands (its current less the damping on the
    #: rotor's speed, within the current limit): what a still rotor's tension is read from,
    #: the way it last slipped
    pull: float = 0.0
    #: N: the tension the momentum observer read on the grip's last tick while its rotor
    #: turned faster than a creep, or None: it did not. The low-pass estimate restarts from
    #: it when the rotor slows (:func:`hand_over_estimate`)
    moving_tension: float | None = None
    #: m: the pull at which the grip last settled on its food (its relax began), or None:
    #: it has not since it began or went deeper
    held_pull: float | None = None
    #: whether the current limit cut the grip's last static pull short
    current_capped: bool = False

    def forget_food(self) -> None:
        """The sheet opens all the way (a home, a disable): no food is known."""
        self.food_pull = None

    def opened_to(self, dx: float, margin: float) -> None:
        """The sheet is at pull ``dx`` (m): opened more than ``margin`` (m) past where the
        grip held the food, the food is forgotten."""
        if self.food_pull is not None and dx < self.food_pull - margin:
            self.food_pull = None

    def go_deeper(self, dx: float, tension: float) -> None:
        """A move to pull ``dx`` (m) deeper into the food the grip holds, whose ``tension``
        (N) is reported now: it approaches again, pulled in at the grip's tension, with no
        ceiling. The approach's pull rises two frictions over the hold's under a rotor
        static friction holds, and until that rotor slips in the string keeps the tension
        it had (read as the new pull less the friction the way it last slipped, out, it
        was two frictions high: 44 um of belief on a sausage stopped there)."""
        self.until = dx
        self.relief = 0.0
        self.ceiling = None
        self.still_tension = tension
        self.held_pull = None

    def pushed_open(self, dx: float, v: float, creep: float, margin: float) -> bool:
        """Whether a settled grip whose pull the current limit cuts short runs out, at pull
        ``dx`` (m) and speed ``v`` (m/s), faster than ``creep`` (m/s) and more than
        ``margin`` (m) short of where it settled: the sheet pushed it open, and where it
        held its food it holds nothing. It approaches again (relaxed, its pull could not
        bring the sheet back: a grip on an almond its 0 A limit let spring open 14 mm held
        the sheet there once the limit came back, HOLDING and reporting contact, the bowl
        open). A relax pays out at a creep, a count or two either side of where it settled,
        and a grip paying out to a tension limit lowered is doing what it was told."""
        if self.held_pull is None or self.relief == 0.0 or not self.current_capped \
                or v >= -creep or dx >= self.held_pull - margin:
            return False
        self.relief = 0.0
        self.still_tension = None
        self.held_pull = None
        return True

    def step(self, t: "GripInputs") -> "GripOutputs":
        """One depth tick of force control short of the move's target: the tension to hold
        (what is asked, within the limit and any ceiling), the slip seen, the settle and
        the relax from the approach's pull to the hold's, and the current that holds it,
        damped on the rotor's speed past a creep."""
        want = min(t.asked, t.limit) if self.ceiling is None else \
            min(t.asked, t.limit, self.ceiling)
        if self.food_pull is None or t.dx_meas < self.food_pull:
            self.food_pull = t.dx_meas  # (the least pull the grip has held the food at)
        # (while the pull comes down, or stays down under a ceiling, the rotor can slip only
        # outward: a count's blip inward on the PLL's speed there read as a slip in, and the
        # tension as two frictions short: 1.2 N, and the belief's stretch 58 um off)
        paid_out = 0.0 < self.relief < 1.0 or self.ceiling is not None
        v = t.v_meas
        if v < -t.still_speed or (v > t.still_speed and not paid_out):
            self.slip_direction = 1.0 if v > 0.0 else -1.0
            self.still_tension = None
        restart_settle = settled_row = False
        if self.relief == 0.0:
            if t.settled:
                # The approach pulled ``want + friction``: the rotor stopped with the tension
                # anywhere from ``want`` up to 2 frictions past it (the impact's squeeze,
                # which the gear's static friction keeps: 0.5 N of squeeze on a grape at a
                # 0 N grip_force). Relaxed to ``want - friction``, it pays out until the
                # tension is ``want``, from above: the friction now holds it there, and the
                # tension is known to be the pull plus the friction. The grip holds once it
                # rests again. While the pull comes down the still rotor's tension stays
                self.still_tension = t.tension_now()
                self.relief = 1.0 / t.relax_ticks
                self.held_pull = t.dx_meas
                self.slip_direction = -1.0
                restart_settle = True
        elif self.relief < 1.0:
            self.relief = min(1.0, self.relief + 1.0 / t.relax_ticks)
            if self.relief == 1.0:
                self.still_tension = None  # (relaxed: the pull plus the friction again)
        elif t.settled:
            settled_row = True  # settled on the food, relaxed: the grip holds
        # brake the rotor's impact, not its creep: below 1.5 mm/s (a count every 4 ms) the
        # PLL's speed is one count's blip, and braking on it makes the grip stick and slip
        # for half a second short of its force
        creep = t.creep_speed
        excess = v - (creep if v > creep else (-creep if v < -creep else v))
        # (the approach reaches ``want`` at least, or where the hard limit stops its pull
        # short of ``want + friction``, that pull less the friction: the relax comes down
        # from there)
        ff = t.friction
        approach = min(want + ff, t.hard_tension - ff)  # (:func:`static_pull`)
        # the tension the grip holds, the load the PLL and the momentum observer expect: what
        # is wanted, or where the hard limit stops the pull short, that pull less the
        # friction. (Above it, 4.53 N wanted under a 5 N limit on a 3.2 N relaxed pull,
        # the PLL predicted the held rotor accelerating out and read it creeping at
        # 0.95 mm/s: the grip never rested, MOVING for good against a rigid jam.)
        self.tension = want if approach == want + ff else approach - ff
        pull = approach - self.relief * 2.0 * ff
        i = pull / t.force_per_amp - t.damping * excess
        i_limit = t.i_limit
        self.pull = min(pull, i_limit * t.force_per_amp)
        self.current_capped = self.pull < pull
        return GripOutputs(i, max(-i_limit, min(i, i_limit)), want, restart_settle,
                           settled_row)

    def jam_level(self, limit: float, reading: float, ticks: int) -> float:
        """The tension (N) the jam test reads against: the ``limit`` in force, or while a
        grip comes down from a higher one, the most of the ``reading`` (N; -inf: none this
        tick) over the last ``ticks`` under that limit, never up. A reading taken before
        the limit changed is of the grip's approach, not of what is left of its tension."""
        recent = self.jam_recent
        if limit != self.jam_limit:
            recent.clear()
            self.jam_limit = limit
        recent.append(reading)
        if len(recent) > ticks:
            recent.popleft()
        most = max(recent)
        if len(recent) == ticks and most > -math.inf:  # (else the reference keeps what it had)
            self.jam_reference = min(self.jam_reference, most)
        self.jam_reference = max(limit, self.jam_reference)
        return self.jam_reference


class GripInputs(NamedTuple):
    """What a grip's tick reads (SI)."""

    dx_meas: float        #: m, the believed pull
    v_meas: float         #: m/s, the pull's speed
    asked: float          #: N, the sheet's force plus grip_force through the linkage
    limit: float          #: N, the tension limit in force
    settled: bool         #: the grip-settle detector's debounce holds
    tension_now: Callable[[], float]  #: the tension the status reports now (N)
    relax_ticks: int      #: ticks a settled grip's pull takes to come down
    still_speed: float    #: m/s below which the rotor has not slipped
    creep_speed: float    #: m/s the damping leaves alone
    friction: float       #: N, the gear's at the string
    hard_tension: float   #: N, the hard limit
    force_per_amp: float  #: N/A at the string
    damping: float        #: A per m/s past the creep
    i_limit: float        #: A, the current limit in force


class GripOutputs(NamedTuple):
    """A grip tick's command and requests."""

    current: float        #: A, the current the grip asks for, unclamped
    i_ref: float          #: A, that within the current limit
    want: float           #: N, the tension held
    restart_settle: bool  #: the relax began: the settle detector starts over
    settled_row: bool     #: the grip settled: take the grip settled row


def start_grip(fw: Firmware, target: float) -> None:
    """Contact, met while pulling in toward pull ``target`` (m): force control from
    here, never past ``target``."""
    fw.contact = True
    fw.enter(Event.CONTACT_IN_HOLD if fw.state is STATE.FAULT else Event.CONTACT)
    fw.grip_state.until = target  # a grip never pulls past the move's own target
    fw.grip_state.slip_direction = 1.0  # met while pulling in
    fw.grip_state.relief = 0.0
    fw.grip_state.ceiling = None
    fw.grip_state.still_tension = None
    fw.grip_state.moving_tension = None
    fw.grip_state.held_pull = None
    fw.grip_state.pull = fw.tension_est + fw.config.friction_force  # (until its first step)
    fw.grip_state.jam_reference = fw.grip_state.jam_limit = limits.tension_limit(fw)
    fw.grip_state.jam_recent.clear()
    fw.detectors.reset_motion()


def hand_over_estimate(fw: Firmware) -> None:
    """At a grip's depth tick, before its estimates are read: a rotor that slowed to a
    creep since the last tick hands the tension over from the momentum observer to the
    low-pass estimate, which restarts from what the observer last read where that is less.
    The low-pass subtracts only the planned acceleration, and a grip plans none: a rotor the
    grip braked hard (1.2 A against a rotor the sheet ran out at 63 mm/s) left 10 N in its
    filter on a true 0.31 N, decaying over its 5 ms, and the creeping grip read the stretch
    from it (0.43 mm of belief). Only where less: an impact's rotor the low-pass reads low,
    and the observer 0.8 N high for its first millisecond, which the jam test then read
    as its own (:func:`_check_jam`)."""
    gs = fw.grip_state
    if gs.moving_tension is not None and \
            abs(fw.encoder.pulley_speed) <= reporting.GRIP_MOVING_SPEED:
        if gs.moving_tension < fw.observer.filtered:
            fw.observer.restart(gs.moving_tension)
        gs.moving_tension = None


def grip_step(fw: Firmware, v_meas: float) -> None:
    """Force control: tension = sheet force + grip force through the linkage, damped
    (:meth:`GripState.step`), its requests taken here."""
    c = fw.config
    dx = min(max(fw.dx_meas, 0.0), fw.sheet.model_top)
    sheet_force = fw.feedforward.sheet_force(dx)
    if _ends_at_target(fw, sheet_force, v_meas):
        return
    asked = sheet_force + fw.grip_force * lever(fw, dx)
    limit = limits.tension_limit(fw)
    det = fw.detectors
    if fw.grip_state.pushed_open(fw.dx_meas, v_meas, det.config.grip_creep_speed,
                                 det.config.food_open_margin):
        det.grip_settle.reset()
        if fw.state is STATE.HOLDING:
            fw.enter(Event.GRIP_DEEPER)
    settled = det.grip_settle.update(fw.state is STATE.MOVING and
                                      abs(v_meas) < det.config.rest_speed)
    i_limit = limits.current_limit(fw)
    out = fw.grip_state.step(GripInputs(
        fw.dx_meas, v_meas, asked, limit, settled, lambda: fw.reported_tension,
        det.config.grip_relax_ticks, STILL_SPEED, det.config.grip_creep_speed,
        c.friction_force, fw.hard_tension, c.force_per_amp, c.grip_damping, i_limit))
    if out.restart_settle:
        det.grip_settle.reset()
    if out.settled_row:
        fw.enter(Event.GRIP_SETTLED)
    fw.i_ref = out.i_ref
    fw.active_limit.grip(out.current, i_limit, asked, out.want, limit)
    fw.depth_loop.trajectory.reset(fw.dx_meas)
    fw.settling.unsettle()  # braking the rotor is no planned acceleration: nothing is settled
    fw.grip_state.moving_tension = reporting.observed_tension(fw) \
        if abs(fw.encoder.pulley_speed) > reporting.GRIP_MOVING_SPEED else None
    if fw.dx_meas > fw.stroke_limit:
        fault_actions.stroke_passed(fw)
    _check_jam(fw, v_meas, limit, sheet_force)


def _ends_at_target(fw: Firmware, sheet_force: float, v_meas: float) -> bool:
    """At or past the move's own target: the grip holds what it has there if food is met
    (a ceiling), or ends, the move going on as a position move (returns True: this tick's
    step is done)."""
    # what the current says the string pulls (the reported tension, read off the commanded
    # pull, knows nothing of a rotor the damping brakes: food taken away read as still there)
    measured = reporting.current_grip_tension(fw)
    if fw.dx_meas >= fw.grip_state.until and fw.grip_state.ceiling is None and \
            fw.state is not STATE.FAULT and measured - sheet_force > fw.contact_threshold:
        # food met at the move's own target (a release to a depth the food still fills, a
        # close whose target is where the food begins): the grip holds the tension it has
        # there, not grip_force, which would pull past the target (set_depth 5-50 um short
        # of a grip's depth never ended: a position move and a grip in turn, each tick)
        fw.grip_state.ceiling = measured
        fw.grip_state.relief = 1.0  # (pulled no further: what it has there is what it holds,
        fw.grip_state.slip_direction = -1.0  # from above once the rotor has stopped on it)
    # (a grip holding what it has at its target creeps past it only once nothing holds it
    # there: the food taken away, the held pull less the friction still pulls the sheet
    # in, toward the stroke limit; ``docs/DECISIONS.md``)
    past = 0.0 if fw.grip_state.ceiling is None else fw.detectors.config.food_open_margin
    if fw.dx_meas >= fw.grip_state.until + past:
        # it crept to the move's target: nothing held it short (no food, or a contact
        # the residual misread near the stiff end of the stroke): the move ends at its
        # target, and a grip never creeps past it toward the stroke limit; nor is there
        # food where it held (a stop then is no contact, as after a close on an almond
        # that is then taken away)
        fw.grip_state.food_pull = None
        if fw.state is STATE.FAULT:  # a watchdog's capped hold: held by position, no move
            fw.enter(Event.HOLD_BY_POSITION)  # (a move from FAULT is no transition: a jam
            fw.depth_loop.reset(fw.dx_meas)  # taken from the grip it made)
            fw.settling.unsettle()
        else:
            fw.move_to(fw.grip_state.until, fw.move_speed)
        motion.position_step(fw, v_meas)
        return True
    return False


def _check_jam(fw: Firmware, v_meas: float, limit: float, sheet_force: float) -> None:
    """JAM if the tension known is far past ``limit`` (N, the tension limit in force) and
    ``sheet_force`` (N)."""
    c = fw.config
    # a jam is a tension known to be far past the limit: held still, static friction leaves
    # the true tension anywhere in the pull +- the friction, so what is known is the pull
    # less the friction (a grip at its cap holds a pull of cap + friction: under a 1 N
    # limit that read as 1.6x the cap, and a 22 mm food latched JAM on close())
    # Turning faster than a creep, a tension both estimates read: each over-reads where the
    # other does not. The low-pass takes a rotor the grip brakes for tension (7.6 N on a
    # true 0.31 N, a false JAM); the momentum observer reads an impact's first millisecond
    # 0.8 N high (5.1 N on 4.3 N: a jam margin of 0.85 on an almond, 0.70 on the low-pass),
    # where the low-pass reads it low
    moving = abs(v_meas) > STILL_SPEED
    known = min(fw.tension_est, reporting.observed_tension(fw)) \
        if abs(v_meas) > reporting.GRIP_MOVING_SPEED \
        else fw.tension_est if moving else max(0.0, fw.tension_est - c.friction_force)
    # and a tension the board held under a higher limit is no jam while the grip comes down
    # to a lower one (a tension_limit written from 4 to 2 N in a grip on cheese latched JAM,
    # as would the watchdog's cap): the reference follows the tension down to the limit now
    # in force, never up, so a rigid jam met after still rises past it. It follows the most
    # the estimate read while the rotor turned over the last ``jam_reference_ticks``: held
    # still, the estimate is only the least the tension may be (the gear's static friction
    # holds a share of the load that grows with it), and a rotor starting to pay out
    # accelerates unplanned, its estimate dipping below the tension it still carries
    # (``docs/DECISIONS.md``)
    level = fw.grip_state.jam_level(limit, known if moving else -math.inf,
                                    fw.detectors.config.jam_reference_ticks)
    if fw.detectors.jam.step(known, level, sheet_force):
        fault_actions.raise_fault(fw, FAULT.JAM)


def lever(fw: Firmware, dx: float) -> float:
    """Pull per unit of squeeze, ``lx/ly`` (virtual work through the linkage)."""
    dx = min(max(dx, 0.0), fw.sheet.model_top)
    return (fw.sheet.lx0 + dx) / fw.sheet.width(dx)


def static_pull(fw: Firmware, tension: float) -> float:
    """The motor's pull on the string (N) that holds ``tension`` (N) against the gear
    friction, never more than the hard limit allows with the friction reversed.

    Standing still, static friction takes anything within +-``friction_force``: the same
    pull leaves the string anywhere in ``pull +- friction``. A pull of ``tension +
    friction`` reaches ``tension`` moving in; the hard limit must hold when the friction
    turns round (food pushing back), so the pull stops at ``hard - friction``."""
    ff = fw.config.friction_force
    return min(tension + ff, fw.hard_tension - ff)
