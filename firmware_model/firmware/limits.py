"""The parameters in force and the limits derived from them: every command and every tick
reads its limits here, never above the hard ones (:class:`~.axis.Firmware` calls these)."""
from __future__ import annotations

import math
from typing import TYPE_CHECKING

from protocol import params as regmap
from protocol.messages import as_float32

from ..sheet.kirigami import Sheet
from .modes import ACTION, MODE, STATE

if TYPE_CHECKING:  # pragma: no cover
    from .axis import Firmware


def p(fw: Firmware, name: str) -> float:
    """The value (SI) of parameter ``name`` as the parameter store holds it."""
    return fw.store.values[regmap.BY_NAME[name].id]


#: the registers the sheet model is built from, in :class:`Sheet`'s order (``lx0, ly0`` m,
#: ``kx, ky`` N/m)
SHEET_REGISTERS = ("sheet_lx0", "sheet_ly0", "sheet_kx", "sheet_ky")
_SHEET_IDS = tuple(regmap.BY_NAME[name].id for name in SHEET_REGISTERS)


def sheet_values(values: dict[int, float]) -> tuple[float, ...]:
    """The sheet registers' values in ``values`` (a parameter image, by id)."""
    return tuple(values[pid] for pid in _SHEET_IDS)


def describes_another_sheet(model: Sheet, values: dict[int, float]) -> bool:
    """The sheet registers in ``values`` name another sheet than ``model``, compared as the
    wire's float32 carries them: a sheet's own value written back (0.047 m arrives as
    0.04699999839) is the same sheet, not another."""
    return any(as_float32(new) != as_float32(old) for new, old in zip(
        sheet_values(values), (model.lx0, model.ly0, model.kx, model.ky)))


def apply_params(fw: Firmware) -> None:
    """Push parameter values into the parts (after boot, set_param, load_defaults)."""
    fw.current_loop.set_gains(p(fw, "current_kp"), p(fw, "current_ki"))
    dl = fw.depth_loop
    dl.set_gains(p(fw, "depth_kp"), p(fw, "depth_ki"), p(fw, "depth_kd"))
    dl.set_feedforward(bool(p(fw, "feedforward")),
                       with_sheet=not (fw.mode is MODE.HOMING and not fw.homed))
    fw.watchdog.set_timeout(p(fw, "watchdog_timeout"))
    model = fw.sheet
    if describes_another_sheet(model, fw.store.values):
        sheet = Sheet(model.name, model.material, model.thickness, model.ribbon_width,
                      *sheet_values(fw.store.values))
        # another sheet model: the home was found on the old one (a homing reads the taut
        # point off the model's force), so the board is no longer homed; the endpoint takes
        # a sheet register only with the drive off the sheet
        fw.sheet = sheet
        dl.set_sheet(sheet)
        fw.depth_memo.clear()
        fw.homed = False
    # the limits in force, read every depth tick: kept here, where every parameter
    # change passes (a set_param, a restore, load_defaults, boot)
    fw.stroke_limit = p(fw, "stroke_hard_fraction") * fw.sheet.dx_max  # (of dx_max)
    c = fw.config
    fw.impact_impedance = math.sqrt(c.string_stiffness * c.reflected_mass)  # N s/m
    fw.current_limit_set = min(p(fw, "current_limit"), p(fw, "current_hard_limit"))
    cap = p(fw, "tension_limit")
    fw.hard_tension = p(fw, "tension_hard_limit")
    fw.tension_limit_set = min(cap, fw.hard_tension)
    fw.hold_tension_limit_set = min(cap, p(fw, "hold_tension_limit"), fw.hard_tension)
    fw.contact_threshold = p(fw, "contact_threshold")
    fw.grip_force = p(fw, "grip_force")
    fw.envelope_on = bool(p(fw, "impact_envelope"))
    fw.reach_limit = reach_pull(fw)
    # (after the stroke and current limits it is taken from) homing plans at its own
    # acceleration, which the reel's reversal needs (the rotor cannot follow a faster one,
    # and a reference run ahead of it reads as a stall: JAM)
    if not (fw.state is STATE.HOMING and not fw.homed):
        # a move in progress keeps the deceleration it was planned with, and a lower limit
        # applies from the next move: a pull at 14 mm/s given 0.001 m/s^2 mid-move needs
        # 98 mm to brake, past its target and the reach limit into the sheet's stiff end,
        # 5.4 N past the hard limit on sheet D
        tr = dl.trajectory
        new = accel_limit(fw)
        tr.limit_accel(max(new, tr.a_max) if fw.state is STATE.MOVING else new)
    fw.store.publish("stroke_limit", fw.reach_limit)
    fw.store.publish("depth_limit", fw.depth_limit)


def depth_limit(fw: Firmware) -> float:
    """Largest depth (m) any command may ask for: the depth at :attr:`reach_limit`."""
    return fw.sheet.depth(fw.reach_limit)


def held_tension(fw: Firmware) -> float:
    """The most tension (N) a move pulling in can put in the string under the limits in
    force: the tension cap's pull (:func:`.grip.static_pull`) or the current limit's,
    less the gear friction a rotor turning inward pulls against."""
    c = fw.config
    pull = min(fw.tension_limit_set + c.friction_force, fw.hard_tension - c.friction_force,
               fw.current_limit_set * c.force_per_amp)
    return pull - c.friction_force


def reach_pull(fw: Firmware) -> float:
    """The largest pull (m) a command may ask for: the stroke limit, or less, the pull where
    the sheet's own force comes within ``reach_margin`` of :func:`held_tension` (a stiff
    sheet under a low limit: sheet A under the factory 4 N stalls at 13.6 of its 21.9 mm, a
    move there would never end). 0 where even a flat sheet cannot be held. Found by
    bisection on the board's sheet model, whose force rises with the pull."""
    target = held_tension(fw) - fw.config.reach_margin
    top = fw.stroke_limit
    if fw.feedforward.sheet_force(top) <= target:
        return top
    if target <= 0.0:
        return 0.0
    lo, hi = 0.0, top
    for _ in range(48):  # (to well under a nanometre of pull)
        mid = 0.5 * (lo + hi)
        if fw.feedforward.sheet_force(mid) <= target:
            lo = mid
        else:
            hi = mid
    return lo


def accel_limit(fw: Firmware) -> float:
    """The acceleration (m/s^2) a plan takes: ``accel_limit``, never more than the drive
    gives the reflected mass with ``accel_current_share`` of what the current limit pulls
    past the sheet's force at the deepest pull a command may ask for and the gear friction (4.4 m/s^2 at the
    factory 1 A, 5.6 at the hard 1.2 A), and never less than ``least_accel`` (or the
    register, if lower)."""
    c = fw.config
    spare = fw.current_limit_set * c.force_per_amp - \
        fw.feedforward.sheet_force(fw.reach_limit) - c.friction_force
    drive = c.accel_current_share * spare / c.reflected_mass
    return min(p(fw, "accel_limit"), max(drive, c.least_accel))


def current_limit(fw: Firmware) -> float:
    """The current clamp in force (A): never above the hard limit. Homing drives at its
    own cap (60 mA, ~1.1 N at the string) whatever ``current_limit`` says: a limit written
    to 0 must not leave the board unable to find its home; a calibration likewise at its
    own (:attr:`.calibration.SheetCalibration.current_cap`)."""
    if fw.mode is MODE.HOMING and not fw.homed:
        return fw.homing.current_cap
    if fw.mode is MODE.CALIBRATE:  # (its own cap, as homing's: ~0.2 A, ~3.6 N)
        return fw.calibration.current_cap
    return fw.current_limit_set


def tension_limit(fw: Firmware) -> float:
    """The tension cap in force (N): never above the hard limit; after a watchdog trip,
    never above the hold cap either."""
    return fw.hold_tension_limit_set if fw.faults.action is ACTION.HOLD_CAPPED \
        else fw.tension_limit_set
