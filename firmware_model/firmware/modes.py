"""What the depth task is doing inside a state (:class:`Mode`), and the members of every enum
the firmware reads each tick as plain attributes (:mod:`.enum_members`: a ``Mode.OFF`` costs
~90 ns in CPython 3.11)."""
from __future__ import annotations

import enum

from protocol.enums import ActiveLimit, Fault, State

from .enum_members import members
from .faults import Action


class Mode(enum.Enum):
    """What the depth task is doing inside a state."""

    OFF = "motor off (bridge open)"
    BRAKE = "bridge shorting the motor"
    HOMING = "reeling in until taut"
    POSITION = "tracking a pull reference"
    CLOSING = "closing toward close_depth, watching for contact"
    GRIP = "holding food at the grip force"
    CALIBRATE = "sweeping the sheet to measure its stiffnesses"


MODE, STATE, ACTION = members(Mode), members(State), members(Action)
LIMIT, FAULT = members(ActiveLimit), members(Fault)
