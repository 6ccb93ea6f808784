"""What the board does on a fault: the motor action each latched fault takes
(:data:`.faults.ACTIONS`), which causes are still present, and what clearing them leaves."""
from __future__ import annotations

from typing import TYPE_CHECKING

from protocol.enums import Fault

from .faults import UNHOMING
from .modes import ACTION, FAULT, MODE, STATE
from .state_table import Event

if TYPE_CHECKING:  # pragma: no cover
    from .axis import Firmware


def raise_fault(fw: Firmware, fault: Fault) -> None:
    new = fw.faults.raise_(fault)
    if not new:
        return
    fw.new_faults |= new
    if not fw.faults.blocking:  # (a warning: motion goes on)
        return
    action = fw.faults.action
    if action is ACTION.COAST or action is ACTION.BRAKE or not fw.homed:
        # (a capped hold has no shape to hold before the home is known: brake, and let
        # the sheet relax)
        fw.enter(Event.FAULT_COAST if action is ACTION.COAST else Event.FAULT_BRAKE)
        fw.current_loop.reset()
    elif fw.mode is not MODE.OFF and fw.mode is not MODE.BRAKE:
        fw.enter(Event.FAULT_HOLD)
        fw.settling.unsettle()
        fw.depth_loop.trajectory.brake()  # (held where full deceleration stops it)
    else:  # (the motor off, or braking as a cleared fault left it: nothing to hold)
        fw.enter(Event.FAULT)


def stroke_passed(fw: Firmware) -> None:
    """The pull believed past the stroke: STROKE_LIMIT, or STRING_BREAK where nothing pulls
    back (the tension estimate below half the sheet model's force there: near its stroke
    the sheet pulls hardest, and a rotor reeling in that freely has lost its string, whose
    wound length alone then passes the stroke)."""
    model = fw.feedforward.sheet_force(min(fw.dx_meas, fw.sheet.model_top))
    raise_fault(fw, FAULT.STRING_BREAK if fw.tension_est < 0.5 * model else FAULT.STROKE_LIMIT)


def causes_present(fw: Firmware) -> Fault:
    """Latched faults whose cause is still there (clear_faults refuses while any is)."""
    present = FAULT.NONE
    latched = fw.faults.latched
    if FAULT.OVERCURRENT in latched and abs(fw.i_meas) > fw.config.overcurrent_trip:
        present |= FAULT.OVERCURRENT
    if FAULT.OVERTEMP in latched and \
            fw.current_loop.thermal.rise > fw.current_loop.thermal.foldback_start:
        present |= FAULT.OVERTEMP
    if FAULT.UNDERVOLTAGE in latched and fw.supply < fw.config.undervoltage + 0.2:
        present |= FAULT.UNDERVOLTAGE
    if FAULT.STROKE_LIMIT in latched and fw.dx_meas > fw.stroke_limit:
        present |= FAULT.STROKE_LIMIT
    if FAULT.PARAMS_CORRUPT in latched and fw.store.active_slot is None:
        present |= FAULT.PARAMS_CORRUPT
    return present


def clear_faults(fw: Firmware) -> None:
    """Clear every latched fault (the caller checked :meth:`causes_present`)."""
    latched = fw.faults.latched
    # a watchdog hold keeps its shape (HOLDING); anything else, or a hold before the home
    # was known (braked), clears to READY
    was_holding = fw.faults.action is ACTION.HOLD_CAPPED and \
        fw.mode not in (MODE.OFF, MODE.BRAKE)
    fw.faults.clear()
    if latched & UNHOMING:
        fw.homed = False
    fw.current_loop.clear_errors()
    fw.encoder.clear_errors()
    if was_holding and fw.mode is MODE.POSITION:
        # the hold stays where the cap left the sheet: food that pushed a capped rotor
        # back out would otherwise be squeezed again by the PID alone, outside any move's
        # speed limit and contact test (a grape was, at 20 mm/s to 1.1 N, its belief
        # then 73 um short on the model's stretch)
        fw.depth_loop.reset(fw.dx_meas)
        fw.settling.unsettle()
    if fw.state is STATE.FAULT:
        fw.enter(Event.CLEAR_TO_HOLD if was_holding else Event.CLEAR)
