"""Latched faults, what the board does on each, and when each may be cleared."""
from __future__ import annotations

import enum
import functools
from dataclasses import dataclass

from protocol.enums import Fault


class Action(enum.Enum):
    """What the motor does while a fault is latched."""

    COAST = "bridge off at once; the sheet relaxes as far as gear friction lets it"
    BRAKE = ("bridge shorts the motor (dynamic braking): the rotor's 1.9 kg of reflected "
             "inertia stops within ~25 ms, and the sheet then relaxes against the brake")
    HOLD_CAPPED = "hold the shape with tension capped at hold_tension_limit"
    NONE = "run on; the fault is a warning that motion is allowed through"


#: The documented action of every fault (protocol/SPEC.md repeats this table).
ACTIONS: dict[Fault, Action] = {
    Fault.OVERCURRENT: Action.COAST,
    Fault.OVERTEMP: Action.BRAKE,
    Fault.STRING_BREAK: Action.BRAKE,
    Fault.STRING_SLACK: Action.BRAKE,
    Fault.ENCODER: Action.BRAKE,
    Fault.JAM: Action.BRAKE,
    Fault.STROKE_LIMIT: Action.BRAKE,
    Fault.WATCHDOG: Action.HOLD_CAPPED,
    Fault.UNDERVOLTAGE: Action.BRAKE,
    Fault.PARAMS_CORRUPT: Action.NONE,
    Fault.SHEET_MISMATCH: Action.BRAKE,
}

#: Faults after which the pull reference can no longer be trusted: clearing them unhomes.
UNHOMING = Fault.STRING_BREAK | Fault.STRING_SLACK | Fault.ENCODER | Fault.JAM | \
    Fault.SHEET_MISMATCH


@dataclass
class FaultManager:
    """The latched set, the history since boot, and the resulting motor action."""

    latched: Fault = Fault.NONE
    history: Fault = Fault.NONE
    #: the most conservative action of the latched faults: COAST, BRAKE, HOLD_CAPPED, NONE
    #: (kept as the set changes: the depth task asks it twice a tick)
    action: Action = Action.NONE

    def raise_(self, fault: Fault) -> Fault:
        """Latch ``fault``; return the bits that are new (for a fault event)."""
        new = Fault(fault & ~self.latched)
        self.latched |= fault
        self.history |= fault
        self.action = _action(self.latched)
        return new

    def clear(self) -> None:
        """Unlatch every fault (the history stays)."""
        self.latched = Fault.NONE
        self.action = Action.NONE

    @property
    def blocking(self) -> Fault:
        """Latched faults that stop motion (all but warnings)."""
        return _blocking(self.latched)


@functools.lru_cache(maxsize=None)  # 2**10 sets at most; the depth task asks every tick
def _blocking(latched: Fault) -> Fault:
    return Fault(sum(int(f) for f in Fault if f and f in latched
                     and ACTIONS[f] is not Action.NONE))


@functools.lru_cache(maxsize=None)
def _action(latched: Fault) -> Action:
    actions = {ACTIONS[f] for f in Fault if f and f in latched}
    for a in (Action.COAST, Action.BRAKE, Action.HOLD_CAPPED):
        if a in actions:
            return a
    return Action.NONE
