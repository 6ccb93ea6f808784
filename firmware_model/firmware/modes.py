"""What the depth task is doing inside a state (:class:`Mode`), and the members of every enum
the firmware reads each tick as plain attributes (:mod:`.enum_members`: a ``Mode.OFF`` costs
~90 ns in CPython 3.11)."""
from __future__ import annotations

import enum

from protocol.enums import ActiveLimit, Fault, State, StatusFlag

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


#: The mode changes the firmware makes, and only these (``Firmware.set_mode`` enforces them,
#: as ``set_state`` does :data:`.axis.LEGAL_TRANSITIONS`): from any mode the motor may stop
#: (OFF, BRAKE), home, or move (POSITION, also a stop or a watchdog hold on homing's return
#: to zero); a close starts from anything but HOMING (no move is taken while homing); and a
#: grip starts only from a move that met food (POSITION, CLOSING): there is nothing to grip
#: with the motor off, braked or homing.
LEGAL_MODE_CHANGES: frozenset[tuple[Mode, Mode]] = frozenset(
    {(a, b) for a in Mode for b in (Mode.OFF, Mode.BRAKE, Mode.HOMING, Mode.POSITION)}
    | {(a, Mode.CLOSING) for a in Mode if a is not Mode.HOMING}
    | {(Mode.POSITION, Mode.GRIP), (Mode.CLOSING, Mode.GRIP)})

MODE, STATE, ACTION = members(Mode), members(State), members(Action)
LIMIT, FAULT, FLAG = members(ActiveLimit), members(Fault), members(StatusFlag)
