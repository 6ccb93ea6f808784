"""The simulator's truth beside the board's belief: what firmware tests and scenes compare.

The firmware knows the plant only through encoder counts, an ADC code and a supply reading;
the plant knows where the sheet really is. These functions put the two side by side, so a
test (or a scene metric) asks "is the board right?" of the plant, never of the firmware.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

from protocol.enums import Fault, State

if TYPE_CHECKING:  # pragma: no cover
    from .plant import Plant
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
    plant, fw = sim.plant, sim.firmware
    s = plant.state
    causes = Fault.NONE
    if plant.string.broken:
        causes |= Fault.STRING_BREAK | Fault.STRING_SLACK
    homing = fw.homing.config
    if plant.string_offset < -(homing.max_travel - homing.slack_margin):
        causes |= Fault.STRING_SLACK  # slacker than homing reels in
    if plant.encoder.lost:
        causes |= Fault.ENCODER
    load = plant.load
    if (load.jam_at is not None and s.dx >= load.jam_at - 50e-6) or s.dx >= load.stop \
            or s.squeeze > 0.0:
        causes |= Fault.JAM  # against an obstruction: a jam, the end stop, or food
    if host_silent_for > fw.watchdog.timeout:
        causes |= Fault.WATCHDOG
    if plant.hbridge.supply(s.current) < fw.config.undervoltage:
        causes |= Fault.UNDERVOLTAGE
    if abs(s.current) > fw.config.overcurrent_trip:
        causes |= Fault.OVERCURRENT
    if s.dx > fw.stroke_limit:
        causes |= Fault.STROKE_LIMIT
    if fw.current_loop.thermal.rise >= fw.current_loop.thermal.fault_level:
        causes |= Fault.OVERTEMP  # the winding's I2t is the board's own model of the cause
    if fw.store.active_slot is None:
        causes |= Fault.PARAMS_CORRUPT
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
        if not (sim.powered and fw.homed and fw.state in (State.READY, State.HOLDING)
                and self.still >= REST_TICKS and not plant.string.broken
                and not plant.encoder.lost and not fw.faults.latched & Fault.ENCODER):
            return None
        err = abs(pull_belief_error(sim))
        self.worst = max(self.worst, err)
        return err
