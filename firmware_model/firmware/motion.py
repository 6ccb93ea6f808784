"""Position supervision in the depth task: the impact envelope, the PID under its caps, and
the detectors a move and a hold answer to (contact, string break, stroke, arrival, an obstacle
the model does not know), and the homing task's glue."""
from __future__ import annotations

import math
from typing import TYPE_CHECKING

from . import fault_actions, grip, limits, reporting
from .calibration import CalibrationDone, CalibrationFailed
from .detectors import count_beat
from .homing import HomeFailed, HomeFound
from .modes import ACTION, FAULT, MODE, STATE
from .state_table import Event

if TYPE_CHECKING:  # pragma: no cover
    from .axis import Firmware


def position_step(fw: Firmware, v_meas: float) -> None:
    dl = fw.depth_loop
    tr = dl.trajectory
    if tr.target > tr.x:  # pulling in: what the drive follows, inside the impact envelope
        v_max = min(fw.move_speed, drive_speed(fw, pulling=True))
        if fw.envelope_on:
            v_max = min(v_max, pull_speed_envelope(fw, tr.x))
    else:  # paying out: what the drive follows
        v_max = min(tr.v_max, drive_speed(fw, pulling=False))
    tr.limit_speed(v_max)
    det = fw.detectors
    fw.grip_state.opened_to(fw.dx_meas, det.config.food_open_margin)
    settling = fw.settling
    advance = settling.waited(fw.state is STATE.MOVING, fw.count_motion.count_still,
                              det.config.start_still_ticks, det.config.start_wait_ticks)
    i_limit = limits.current_limit(fw)
    i_cap = min(i_limit, tension_current_cap(fw))
    fw.i_ref = dl.update(fw.dx_meas, v_meas, i_cap, -i_limit, advance=advance,
                         pull_cap=rejoin_speed(fw))
    fw.active_limit.position(fw.i_ref, i_cap, i_limit, tr.v, tr.v_max, tr.a, tr.a_max)
    model = fw.model_tension  # the sheet's force at dx_meas, and its viscous term
    moving = fw.state is STATE.MOVING
    tr = dl.trajectory
    # the rotor ahead of a moving plan (a PID catching up) is no quiet; the break test's
    # steadiness allows the impact envelope's own easing, 0.013 m/s^2 at 15 mm/s (it must
    # look during a whole pull), but contact keeps its stricter threshold only after none
    # at all (the pull-back of a free 16 mm/s pull reaches 0.11 N)
    ahead = (v_meas - tr.v) * math.copysign(1.0, tr.v) > \
        det.config.settle_tracking * abs(tr.v) + det.config.settle_tracking_floor
    settling.tick(tr.a, tr.v, ahead, det.config.quiet_accel, v_meas)
    # Something pulls back beyond the sheet while pulling in (the plan and the rotor
    # both: a rotor still paying out, a plan reversed onto it or a current limit of 0
    # that cannot follow, reads its own motion as pull-back): the momentum observer's
    # residual goes negative. That is contact (food, anything in the way): hold it at the
    # grip force. If what was met is rigid, the grip step sees the tension pass the limit
    # and latches JAM. Set_depth into food therefore grips too, like close.
    # The stricter level once the plan is quiet and the observer has run as long since it
    # last restarted: a rotor reversing passes through its standstill, and the PLL's speed
    # rings through the turn (a close begun on a rotor the sheet ran out at 115 mm/s read
    # 0.18 N of pull-back 3 ms after it turned, nothing at the sheet)
    beat = count_beat(v_meas / fw.config.counts_to_pulley, fw.config.pwm_rate)
    settled = settling.quiet_ticks >= det.config.settle_ticks and \
        settling.turning_ticks >= det.config.settle_ticks
    if det.contact.step(-fw.residual, fw.contact_threshold,
                   fw.mode in (MODE.CLOSING, MODE.POSITION) and moving and tr.v > 0.0
                   and v_meas > 0.0, settled, fw.encoder.frozen_time, beat):
        grip.start_grip(fw, tr.target)
        grip.grip_step(fw, v_meas)  # the grip takes over in this very tick (HOLDING once
        return                      # the rotor has come to rest on the food)
    # (at either current limit the plan is not in control, and the residual, which reads
    # the rotor against the plan, cannot tell a missing string: only a capped rotor that
    # pulls in can, StringBreakTest)
    capped = fw.i_ref >= i_cap or fw.i_ref <= -i_limit
    if det.string_break.step(model, fw.residual, fw.tension_est, v_meas, tr.v,
                         settling.steady_ticks, fw.config.friction_force, capped,
                         fw.count_motion.since_paid_out, beat):
        # Less pull than the sheet needs, and the counts still: either nothing pulls back
        # (the string is gone) or the sheet back-drives a shaft whose counts have frozen.
        # The back-EMF tells them apart: a shaft that turned counts' worth while the
        # counter did not move is the encoder's fault.
        frozen = fw.count_motion.emf_disagrees(det.config.emf_disagree_travel,
                                               det.config.emf_error_speed, fw.config.depth_rate)
        fault_actions.raise_fault(fw, FAULT.ENCODER if frozen else FAULT.STRING_BREAK)
        return
    if fw.dx_meas > fw.stroke_limit + det.config.stroke_margin:
        fault_actions.stroke_passed(fw)
        return
    # a tension the sheet model does not explain (an obstacle holding the sheet short: the
    # belief would arrive on the model's stretch, short by that tension, 38 um a newton)
    # is no arrival; the obstacle test decides it once settled
    unexplained = unexplained_tension(fw)
    # a move whose plan has ended, or a position hold (a stop mid-move may press on food
    # not yet felt as contact), or a watchdog's capped hold (a move cut short pressing on
    # food it never felt: held by position, the belief took the stretch from the model,
    # 73 um short on a grape at 3.3 N, and clearing the fault made it a HOLDING)
    planned_out = tr.done and (moving or fw.state is STATE.HOLDING or
                               fw.faults.action is ACTION.HOLD_CAPPED)
    done = det.arrival.update(moving and planned_out and not unexplained
                              and arrived(fw, tr.target, v_meas))
    # at rest: by the PLL's speed, or by counts still for the settling time (pressed on
    # what the model does not know, the PLL's predicted acceleration reads the extra
    # current as motion: 1.2-1.8 mm/s of a rotor stalled on an almond)
    at_rest = abs(v_meas) < det.config.rest_speed or fw.count_motion.count_still >= det.config.settle_ticks
    if det.obstacle.step(planned_out and at_rest and settling.quiet_ticks >= det.config.settle_ticks,
                            held_short(fw)):
        # stopped by what the sheet model knows nothing of (a jam met short of the
        # target, not seen as contact on the way: the move stalls there, or would arrive
        # on a stretch short by what presses): that is contact, and the grip's stretch
        # comes from the estimate
        grip.start_grip(fw, tr.target)
        return
    if done:
        fw.enter(Event.ARRIVE)


def arrived(fw: Firmware, target: float, v_meas: float) -> bool:
    """At rest within the arrival window of pull ``target`` (m): ``arrival_depth`` of
    depth, or one encoder count of pull where a count is more depth than that (below
    ~1 mm of depth, where depth grows as the square root of the pull)."""
    cfg = fw.detectors.config
    if abs(v_meas) >= cfg.rest_speed:
        return False
    if abs(fw.dx_meas - target) <= fw.config.counts_to_pulley:
        return True
    return fw.dx_meas > 0.0 and \
        abs(reporting.depth_at(fw, fw.dx_meas) - reporting.depth_at(fw, target)) \
        <= cfg.arrival_depth


def unexplained_tension(fw: Firmware) -> bool:
    """Something the sheet model knows nothing of holds the sheet
    (:meth:`.detectors.ObstacleTest.unexplained`, on this tick's estimate and model)."""
    return fw.detectors.obstacle.unexplained(fw.tension_est, fw.model_tension,
                                            fw.config.friction_force)


def held_short(fw: Firmware) -> bool:
    """At rest, something the sheet model knows nothing of holds the sheet: the drive's
    own pull (``force_per_amp i_ref``) or the estimate, whichever is less, is unexplained.
    At rest the tension lies within the friction of the drive's pull, while the estimate's
    5 ms filter still remembers a motion that has ended: a rotor that the sheet ran back
    and the PID turned round within one count is still by its counts, and its estimate
    carries the backward leg's friction and none of its deceleration (``docs/DECISIONS.md``:
    the obstacle test at rest)."""
    return fw.detectors.obstacle.unexplained(min(fw.tension_est, drive_pull(fw)),
                                            fw.model_tension, fw.config.friction_force)


def drive_pull(fw: Firmware) -> float:
    """The pull the drive asks of the motor (N at the string): ``force_per_amp i_ref``. At
    rest the tension lies within the friction of it."""
    return fw.config.force_per_amp * fw.i_ref


def tension_current_cap(fw: Firmware) -> float:
    """Current (A) at which the static string tension reaches the tension limit."""
    c = fw.config
    a = fw.depth_loop.trajectory.a
    return (grip.static_pull(fw, limits.tension_limit(fw))
            + c.reflected_mass * (a if a > 0.0 else 0.0)) / c.force_per_amp


#: of the supply the current loop may spend on the winding's back-EMF and ``R i`` while
#: moving: the rest is what it tracks the current with
DRIVE_HEADROOM = 0.9


def drive_speed(fw: Firmware, pulling: bool) -> float:
    """The fastest speed (m/s) the drive follows at the supply it measures (never below the
    undervoltage level), pulling in or paying out: ``ke w + R i`` within
    :data:`DRIVE_HEADROOM` of the supply, ``w`` the motor's speed and ``i`` what a move
    needs at its fastest, accelerating at the limit at top speed (at most the current
    limit): the reflected mass at the acceleration limit, the gear's Coulomb and viscous
    friction, and, pulling in, the sheet's force at the deepest reach (paying out the sheet
    helps, by nothing at the end of an open). Past it the bridge saturates and the current
    lags its command: the momentum observer reads the lag as a force the model does not
    know, a false contact pulling in (an opted-out pull at 0.19 m/s on every sheet) and a
    false string break paying out (an open at 0.188 m/s on sheet B). At the factory
    settings: 93 mm/s pulling in and 117 mm/s paying out on sheet E; the impact envelope
    (10-20 mm/s) is always below the first."""
    c = fw.config
    force = c.friction_force + c.reflected_mass * limits.accel_limit(fw)
    if pulling:
        force += fw.feedforward.sheet_force(fw.reach_limit)
    amps = min(force / c.force_per_amp, limits.current_limit(fw))
    volts = DRIVE_HEADROOM * max(fw.supply, c.undervoltage) - c.resistance * amps
    # (the viscous drag's current grows with the speed: R cv v / kf more volts per m/s)
    volts_per_speed = c.ke * c.gear_ratio / c.pulley_radius \
        + c.resistance * c.viscous_force_per_speed / c.force_per_amp
    return max(volts / volts_per_speed, 1e-3)


#: of the impact envelope at the rotor's own pull: the speed a rotor rejoining its plan may
#: pull at (the tracking ripple of a pull at the envelope stays below it)
REJOIN_ENVELOPE = 1.25


def rejoin_speed(fw: Firmware) -> float:
    """The fastest the rotor may pull in (m/s) toward a plan ahead of it: the impact
    envelope at its own pull (times :data:`REJOIN_ENVELOPE`), with the envelope on;
    otherwise no cap. The plan keeps to the envelope, but a rotor the current limit let
    fall behind is not on the plan: raised again, the limit drove it back at whatever speed
    the current gave (17.7 mm/s into sheet D's stiff end, where the envelope is 6.7 mm/s:
    6.4 N, past the hard limit)."""
    if not fw.envelope_on:
        return math.inf
    return REJOIN_ENVELOPE * pull_speed_envelope(fw, fw.dx_meas)


def pull_speed_envelope(fw: Firmware, dx: float) -> float:
    """The fastest pulling speed (m/s) at pull ``dx`` (m) whose impact on anything rigid
    stays inside the hard tension limit and under the jam test's level.

    A pulling rotor that meets an obstruction brings its momentum into the string before
    any controller can act: about ``v sqrt(k m)`` of tension on top of the sheet's force
    the string carries, with ``k`` the string's stiffness (a rigid obstacle behind it is
    the stiffest series) and ``m`` the rotor's reflected mass. So
    ``v <= (F_top - F_sheet(dx)) / sqrt(k m)``, from the board's own sheet, string and
    gear: 19.7 mm/s at rest, 11 mm/s at 10 mm of pull for sheet E at the factory limits.
    ``F_top`` is the hard limit less the gear friction (a rotor stopped by the impact holds
    its pull +- the friction), or the jam test's level (1.5 times the tension limit in
    force) where that is lower, below a 2.93 N ``tension_limit``: an impact inside the
    envelope is met and gripped at any limit, as at the factory 4 N, never read as a jam
    (under 2.39 N, an almond met at sheet C's 18.2 mm at the hard limit's 10.5 mm/s peaked
    at 4.28 N, past that level's 3.59 N; now 3.57 N). Never below 1 mm/s (an impact of
    0.2 N), so a move always ends."""
    sheet_force = fw.feedforward.sheet_force(dx)
    margin = min(fw.hard_tension - sheet_force - fw.config.friction_force,
                 fw.detectors.jam.level(limits.tension_limit(fw), sheet_force) - sheet_force)
    return max(margin / fw.impact_impedance, 1e-3)


def calibration_step(fw: Firmware, v_meas: float) -> None:
    """The calibration sweep (:mod:`.calibration`) on the wound coordinate, within its own
    current cap (whatever ``current_limit`` says, as homing); its outcome ends it: a fault named for why it could
    not measure, or READY with the fit kept for the link to report."""
    dl = fw.depth_loop
    cal = fw.calibration
    wound = fw.encoder.pulley_position
    cap = cal.current_cap  # (limits.current_limit's while calibrating)
    # no sheet model in the loop: the feedforward gives friction and inertia only; on the
    # sweep's own gains
    fw.i_ref = dl.update(wound, v_meas, cap, -cap, with_sheet=False,
                         gains=cal.config.depth_gains)
    tension = fw.observer.unclamped
    outcome = cal.step(dl.trajectory, wound - tension / fw.config.string_stiffness,
                       tension, fw.sheet, limits.tension_limit(fw))
    if isinstance(outcome, CalibrationFailed):
        fault_actions.raise_fault(fw, outcome.fault)
    elif isinstance(outcome, CalibrationDone):
        cal.finish(outcome)
        fw.enter(Event.CALIBRATED)
        fw.i_ref = 0.0


def homing_step(fw: Firmware, v_meas: float) -> None:
    """Homing (:mod:`.homing`) on the wound coordinate, at its current cap; once the home
    is found, back to ``dx = 0`` under position control, then READY."""
    dl = fw.depth_loop
    tr = dl.trajectory
    if fw.homed:  # returning to dx = 0 after calibration
        position_step(fw, v_meas)
        det = fw.detectors
        if det.home_rest.update(tr.done and abs(v_meas) < det.config.rest_speed):
            fw.enter(Event.HOMED)
            fw.i_ref = 0.0
        return
    wound = fw.encoder.pulley_position
    cap = fw.homing.current_cap
    # no sheet model before the home: the feedforward gives friction and inertia only; on
    # homing's own gains (the home is read off the drive's current)
    fw.i_ref = dl.update(wound, v_meas, cap, -cap, with_sheet=False,
                         gains=fw.homing.config.depth_gains)
    outcome = fw.homing.step(tr, wound, v_meas, fw.observer.unclamped, abs(fw.i_ref) >= cap)
    if isinstance(outcome, HomeFailed):
        fault_actions.raise_fault(fw, outcome.fault)
    elif isinstance(outcome, HomeFound):
        fw.encoder.set_home_offset(outcome.home_offset)
        fw.homed = True
        fw.dx_meas = fw.encoder.pull(reporting.stretch_tension(fw))
        dl.reset(fw.dx_meas)
        tr.plan(0.0, 2.0 * fw.homing.config.reel_speed, limits.accel_limit(fw))
