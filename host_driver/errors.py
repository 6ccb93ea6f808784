"""Every error the driver raises derives from :class:`KiriSpoonError`."""
from __future__ import annotations

from typing import TYPE_CHECKING

from protocol.enums import Fault, NackReason

if TYPE_CHECKING:
    from .client import Status


class KiriSpoonError(Exception):
    """Root of all host-driver errors."""


class NoDevice(KiriSpoonError):
    """Nothing answered at the target (no port, or no reply to identify)."""


class LinkTimeout(KiriSpoonError):
    """A request got no reply within its timeout, after its retries."""


class MoveTimeout(KiriSpoonError, TimeoutError):
    """The board answered throughout, but did not reach the awaited state within the
    call's timeout: a move a limit holds short of its target (a ``tension_limit`` below
    what the sheet needs there keeps it MOVING at the cap), or one slower than the timeout
    allows. ``status`` is the last status read; its ``active_limit`` names what held the
    move. Not a link failure: the link is fine, and the board goes on as commanded."""

    def __init__(self, message: str, status: "Status"):
        super().__init__(message)
        self.status = status


class LinkLost(KiriSpoonError):
    """The port vanished (cable pulled, simulator stopped); ``reconnect()`` may restore it."""


class NotConnected(KiriSpoonError):
    """The link is closed: call ``reconnect()`` or ``connect()`` again."""


class ProtocolMismatch(KiriSpoonError):
    """The board's answer breaks the protocol: it speaks another version
    (``board_version``), or answered a command with a reply of the wrong type."""

    def __init__(self, message: str, board_version: int | None = None):
        super().__init__(message)
        self.board_version = board_version


class CommandRejected(KiriSpoonError):
    """The board refused a command; ``reason`` is the nack reason, printed as a word
    (with ``detail``, what the driver knows of the bound in force)."""

    def __init__(self, command: str, reason: NackReason, detail: str = ""):
        super().__init__(f"{command} rejected: {reason.name}" + (f" ({detail})" if detail
                                                                 else ""))
        self.command = command
        self.reason = reason


class DeviceFault(KiriSpoonError):
    """The board latched faults (``faults``, printed as names) while the call waited."""

    def __init__(self, faults: Fault, context: str = ""):
        names = str(Fault(faults))
        super().__init__(f"device fault: {names}" + (f" ({context})" if context else ""))
        self.faults = Fault(faults)
        self.names = Fault(faults).names


class CalibrationError(KiriSpoonError):
    """A calibration measured nothing plausible; ``reason`` says why (no response, a fit the
    model does not describe, values outside the registers' ranges). No register changed."""

    def __init__(self, reason: str):
        super().__init__(f"calibration: {reason}")
        self.reason = reason


class InvalidArgument(KiriSpoonError, ValueError):
    """A bad argument at the API (wrong type, NaN, out of range); nothing was sent."""
