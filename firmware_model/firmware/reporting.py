"""What the board reports, and what it knows of its own pull: the tension that takes the
string's stretch out, the reported tension, depth and squeeze estimates (``protocol/SPEC.md``
gives each one's error), and the status flags."""
from __future__ import annotations

from typing import TYPE_CHECKING, Final

from protocol.enums import StatusFlag

from . import grip
from .modes import MODE, STATE
from .tension_observer import STILL_SPEED

#: m/s: a gripping rotor faster than this is moving for the tension it reports
GRIP_MOVING_SPEED = 3e-3
#: each status flag's bit, and every combination of them as its member, by its bits
_HOMED: Final = int(StatusFlag.HOMED)
_CONTACT: Final = int(StatusFlag.CONTACT)
_ENABLED: Final = int(StatusFlag.MOTOR_ENABLED)
_FEEDFORWARD: Final = int(StatusFlag.FEEDFORWARD)
_DIRTY: Final = int(StatusFlag.PARAMS_DIRTY)
_FLAGS: Final = tuple(StatusFlag(bits) for bits in range(
    1 + (_HOMED | _CONTACT | _ENABLED | _FEEDFORWARD | _DIRTY)))

if TYPE_CHECKING:  # pragma: no cover
    from .axis import Firmware


def stretch_tension(fw: Firmware) -> float:
    """The tension (N) used to take the string's stretch out of the pull.

    The sheet model's force at the wound length, not the current-based estimate: static
    friction makes the latter wander by +-0.6 N while holding, which through the stretch
    would move ``dx`` by 25 um and make the loop hunt. While gripping food (the food adds
    to what the model knows, and force control does not hunt) the grip's reported tension:
    the current-based estimate moving, and held still the motor's pull less the friction the
    way the rotor last slipped. Not the still motor's pull alone: the relax lowers it by
    1.2 N under a tension that does not change, and the belief ran 35 um ahead of the
    sheet."""
    if fw.mode is MODE.GRIP:
        return reported_tension(fw)
    return fw.feedforward.sheet_force(fw.encoder.pull(0.0)) if fw.homed else 0.0


def now(fw: Firmware) -> float:
    """Board time (s) from its cycle counter."""
    return fw.cycle / fw.config.pwm_rate


def reported_tension(fw: Firmware) -> float:
    """Tension for the status (N), an estimate (``protocol/SPEC.md`` gives each error).
    Moving under position control: the sheet model's force less the momentum observer's
    residual (what pulls back beyond the model); homing: the current-based low-pass
    estimate; still or holding without food: the model's, since static friction then
    hides the truth (and a rotor settling into a hold draws braking current that is no
    tension); gripping food: :func:`current_grip_tension`; settled on it, the motor's
    commanded static pull less the friction the way the rotor last slipped; and while a
    settled grip's pull comes down under a rotor that has not slipped, the tension it had
    (the model knows nothing of the food)."""
    if fw.mode in (MODE.OFF, MODE.BRAKE):
        return stretch_tension(fw) if fw.homed else 0.0
    if fw.mode is MODE.GRIP:
        if fw.grip_state.still_tension is not None:
            return fw.grip_state.still_tension
        if fw.state is STATE.HOLDING and abs(fw.encoder.pulley_speed) <= GRIP_MOVING_SPEED:
            # a settled grip, its pull steady: the commanded static pull less the friction
            # the way the rotor last slipped, not the current-based estimate, whose
            # friction term and the damping current both jump on a count's blip (a blip
            # outward counted the friction twice: 0.17 N of squeeze over for 5 ms). Not
            # while it approaches: the rotor then accelerates under a pull the string
            # does not yet carry (1.4 N over, and 47 um of belief, as a grip went deeper)
            return max(0.0, fw.grip_state.pull - fw.grip_state.slip_direction * fw.config.friction_force)
        return current_grip_tension(fw)
    if fw.state is STATE.HOLDING or abs(fw.encoder.pulley_speed) < STILL_SPEED:
        return stretch_tension(fw)
    if fw.homed and (fw.mode is MODE.POSITION or fw.mode is MODE.CLOSING):
        return observed_tension(fw)
    return fw.tension_est


def observed_tension(fw: Firmware) -> float:
    """The moving string's tension (N) as the momentum observer tells it: the load it
    expects less its residual. It sees the rotor's real acceleration, where the low-pass
    estimate subtracts only the planned one: 0.07 N median error moving, not 0.4 N, and a
    rotor braked hard off its plan reads no tension (a grip's 1.2 A against a rotor the
    sheet ran out at 63 mm/s read 7.6 N on the estimate against 0.31 N true, 0.29 mm of
    stretch). Only moving: within 1 mm/s the observer restarts (static friction)."""
    return max(0.0, fw.model_tension - fw.residual)


def current_grip_tension(fw: Firmware) -> float:
    """A grip's tension (N) as its current tells it: the current-based estimate moving, and
    still or creeping, that less the friction the way the rotor last slipped. It sees what
    brakes a creeping rotor (the damping, the viscous friction: food taken from a grip shows
    as the sheet's tension alone), where the commanded pull does not; a count's blip jumps
    it for the estimate's 5 ms. Moving is faster than a creep's count blips: a slow creep
    counts a step every few ms, which the PLL reads as 1.7-2 mm/s for a tick, and the bare
    estimate then read 0.47 N of squeeze off."""
    if abs(fw.encoder.pulley_speed) > GRIP_MOVING_SPEED:
        return observed_tension(fw)
    return max(0.0, fw.tension_est - fw.grip_state.slip_direction * fw.config.friction_force)


def depth_at(fw: Firmware, dx: float) -> float:
    """The sheet's depth (m) at pull ``dx`` (m), clamped into the model's domain.

    Remembered per pull (64 at most): a status reports the same target, and while holding
    the same pull, many times over; a catenary solve costs ~3 us."""
    depth = fw.depth_memo.get(dx)
    if depth is None:
        if len(fw.depth_memo) >= 64:
            fw.depth_memo.clear()
        depth = fw.depth_memo[dx] = float(fw.sheet.depth(
            min(max(dx, 0.0), fw.sheet.last_pull)))
    return depth


def depth_est(fw: Firmware) -> float:
    """The believed depth (m); 0 until homed (the pull means nothing before the home)."""
    return depth_at(fw, fw.dx_meas) if fw.homed else 0.0


def grip_force_est(fw: Firmware) -> float:
    """Squeeze on food (N), an estimate: the reported tension less the sheet model's
    force, through the linkage (``lx/ly``); 0 without contact."""
    if not fw.contact:
        return 0.0
    dx = min(max(fw.dx_meas, 0.0), fw.sheet.model_top)
    residual = fw.reported_tension - fw.feedforward.sheet_force(dx)
    return max(0.0, residual / grip.lever(fw, dx))


def flags(fw: Firmware) -> StatusFlag:
    """The status flags, as bits summed and then looked up (an operation on a Flag member is
    Python's; each status group asked for five)."""
    bits = (_HOMED if fw.homed else 0) | (_CONTACT if fw.contact else 0) \
        | (_ENABLED if fw.mode is not MODE.OFF else 0) \
        | (_FEEDFORWARD if fw.feedforward.enabled else 0) \
        | (_DIRTY if fw.store.dirty else 0)
    return _FLAGS[bits]
