"""Names shared by both ends of the link: states, faults, nack reasons, limits.

Every value prints as a word (``str(Fault.WATCHDOG) == "WATCHDOG"``); bit sets print as the
``|``-joined names of their members (``"STRING_BREAK|WATCHDOG"``), or ``"NONE"``.
"""
from __future__ import annotations

import enum


class _Named(enum.IntEnum):
    def __str__(self) -> str:
        return self.name


class State(_Named):
    """The board's state machine (transitions in ``protocol/SPEC.md``)."""

    BOOT = 0      #: loading parameters after power-up or reboot
    HOMING = 1    #: reeling in at low current until the string takes up tension
    READY = 2     #: homed, motor not driving (after home, disable, or clear_faults)
    MOVING = 3    #: a trajectory toward a target pull is running
    HOLDING = 4   #: at the target, or gripping food at the grip-force limit
    FAULT = 5     #: a latched fault; the motor is made safe as the fault's action says


class Fault(enum.IntFlag):
    """Latched fault bits (16-bit on the wire). Each clears only with ``clear_faults``."""

    NONE = 0
    OVERCURRENT = 1 << 0
    OVERTEMP = 1 << 1
    STRING_BREAK = 1 << 2
    STRING_SLACK = 1 << 3
    ENCODER = 1 << 4
    JAM = 1 << 5
    STROKE_LIMIT = 1 << 6
    WATCHDOG = 1 << 7
    UNDERVOLTAGE = 1 << 8
    PARAMS_CORRUPT = 1 << 9
    #: homing's reel-in met a force curve the sheet registers do not describe (a sheet
    #: other than the one they name, or something in the first ~1.4 mm of pull)
    SHEET_MISMATCH = 1 << 10

    def __str__(self) -> str:
        if self == 0:
            return "NONE"
        return "|".join(self.names)

    @property
    def names(self) -> list[str]:
        """Member names, in bit order."""
        return [str(f.name) for f in Fault if f and f in self]  # (members have names)


ALL_FAULTS = Fault(sum(f for f in Fault))


class NackReason(_Named):
    """Why a command was refused; the command changed nothing."""

    UNKNOWN_COMMAND = 1   #: the message id is not a command
    BAD_LENGTH = 2        #: the payload has the wrong length
    OUT_OF_RANGE = 3      #: a value lies outside its range (the range is in the register map)
    INVALID_VALUE = 4     #: NaN, infinity, or a non-integer for an integer parameter
    NOT_HOMED = 5         #: motion before homing has finished
    FAULTED = 6           #: motion while a fault is latched (clear_faults first)
    BUSY = 7              #: e.g. save_params while the previous save is still writing
    UNKNOWN_PARAM = 8     #: no parameter with that id
    READ_ONLY = 9         #: the parameter can be read, not written
    HARD_LIMIT = 10       #: the parameter is a hard limit: never writable from the host
    BAD_VERSION = 11      #: the host speaks another protocol version
    CAUSE_PRESENT = 12    #: clear_faults while a fault's cause is still there


class ActiveLimit(_Named):
    """Which limit is shaping the output right now (status field)."""

    NONE = 0
    CURRENT = 1       #: the commanded current is clamped to ``current_limit``
    TENSION = 2       #: the tension limit caps the pull (a grip's too: its force out of reach)
    STROKE = 3        #: the target was clamped to the stroke limit
    SPEED = 4         #: the trajectory limiter holds the speed
    GRIP = 5          #: holding food at the grip force
    THERMAL = 6       #: I2t foldback reduced the current limit
    HOLD_CAP = 7      #: watchdog safe hold: tension capped at ``hold_tension_limit``
    ACCEL = 8         #: the trajectory limiter holds the acceleration (``accel_limit``)


class StatusFlag(enum.IntFlag):
    """Flag bits of the status message."""

    NONE = 0
    HOMED = 1 << 0
    CONTACT = 1 << 1        #: food contact detected (tension above the sheet model)
    MOTOR_ENABLED = 1 << 2
    FEEDFORWARD = 1 << 3
    PARAMS_DIRTY = 1 << 4   #: parameters differ from the saved image
