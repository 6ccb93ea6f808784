"""The board's one state table: the events that change its state (``protocol.enums.State``,
what status reports) or its depth task's mode (:class:`.modes.Mode`, what the motor does),
where each may be taken from, and what it leaves.

A reset (power-up, reboot, power loss) builds the firmware anew in (BOOT, OFF); from there
every change is a row of :data:`TABLE`, taken by :meth:`.axis.Firmware.enter` and nowhere
else (``tests/test_state_table.py`` checks both by walking the firmware's source, and drives
every row). The (state, mode) pairs the board can be in are those the rows reach from
(BOOT, OFF): :data:`PAIRS`. ``python -m firmware_model.firmware.state_table`` prints the
table and its diagram as Markdown (SPEC's *State table*).
"""
from __future__ import annotations

import enum
import sys
from dataclasses import dataclass

from protocol.enums import State

from .modes import Mode


class Event(enum.Enum):
    """What changes the state or the mode."""

    HOME = "home"
    HOMED = "homed"
    MOVE = "move"
    CLOSE = "close"
    GRIP_DEEPER = "grip deeper"
    ARRIVE = "arrive"
    CONTACT = "contact"
    GRIP_SETTLED = "grip settled"
    STOP = "stop"
    STOP_GRIP = "stop in a grip"
    DISABLE = "disable"
    DISABLE_STOPPED = "disable (stopped)"
    FAULT_COAST = "fault (coast)"
    FAULT_BRAKE = "fault (brake)"
    FAULT_HOLD = "fault (capped hold)"
    FAULT = "fault"
    CONTACT_IN_HOLD = "contact in a capped hold"
    HOLD_BY_POSITION = "hold by position"
    CLEAR = "clear"
    CLEAR_TO_HOLD = "clear to a hold"
    CALIBRATE = "calibrate"
    CALIBRATED = "calibrated"


_ANY_STATE = frozenset(State)
_ANY_MODE = frozenset(Mode)
_RUNNING = frozenset({State.READY, State.MOVING, State.HOLDING})  # homed, no blocking fault
_TRACKING = frozenset({Mode.POSITION, Mode.CLOSING})  # a pull reference the PID follows


@dataclass(frozen=True)
class Transition:
    """One row: ``event`` taken from any state of ``states`` and mode of ``modes``, leaving
    ``state`` and ``mode`` (None: unchanged); ``guard`` says when, in words."""

    event: Event
    states: frozenset[State]
    modes: frozenset[Mode]
    state: State | None
    mode: Mode | None
    guard: str

    def allows(self, state: State, mode: Mode) -> bool:
        return state in self.states and mode in self.modes

    def after(self, state: State, mode: Mode) -> tuple[State, Mode]:
        """The (state, mode) this row leaves from ``(state, mode)``."""
        return (state if self.state is None else self.state,
                mode if self.mode is None else self.mode)


TABLE: tuple[Transition, ...] = (
    Transition(Event.HOME, _RUNNING | {State.BOOT}, _ANY_MODE, State.HOMING, Mode.HOMING,
               "Home accepted (no blocking fault; while homing, it starts over), or the "
               "boot's own once the current sense is zeroed"),
    Transition(Event.HOMED, frozenset({State.HOMING}), frozenset({Mode.HOMING}),
               State.READY, Mode.OFF,
               "the home found and the sheet back at dx = 0, at rest"),
    Transition(Event.MOVE, _RUNNING, _ANY_MODE - {Mode.HOMING}, State.MOVING, Mode.POSITION,
               "Open, SetDepth, SetDisplacement accepted (homed, no blocking fault); a grip "
               "that crept to its target"),
    Transition(Event.CLOSE, _RUNNING, _ANY_MODE - {Mode.HOMING}, State.MOVING, Mode.CLOSING,
               "Close accepted"),
    Transition(Event.GRIP_DEEPER, frozenset({State.MOVING, State.HOLDING}),
               frozenset({Mode.GRIP}), State.MOVING, None,
               "a move deeper into the food a grip holds: the grip goes on toward it; a "
               "settled grip the sheet pushed open: it approaches again"),
    Transition(Event.ARRIVE, frozenset({State.MOVING}), _TRACKING, State.HOLDING, None,
               "the plan done, at rest within the arrival window, no tension unexplained"),
    Transition(Event.CONTACT, frozenset({State.MOVING, State.HOLDING}), _TRACKING, None,
               Mode.GRIP,
               "pull-back past the contact threshold pulling in, a hold pressed by what the "
               "sheet model does not know, or a stop on food a grip held"),
    Transition(Event.GRIP_SETTLED, frozenset({State.MOVING}), frozenset({Mode.GRIP}),
               State.HOLDING, None, "the grip relaxed onto its force and at rest"),
    Transition(Event.STOP, _RUNNING, _ANY_MODE - {Mode.GRIP, Mode.HOMING, Mode.CALIBRATE},
               State.HOLDING,
               Mode.POSITION, "Stop accepted: brake along the limiter and hold where it stops"),
    Transition(Event.STOP_GRIP, frozenset({State.MOVING, State.HOLDING}),
               frozenset({Mode.GRIP}), State.HOLDING, None,
               "Stop accepted in a grip (the food is still in the spoon), or on food a grip "
               "held before this move"),
    Transition(Event.DISABLE, frozenset({State.READY, State.MOVING, State.HOLDING,
                                         State.HOMING}), _ANY_MODE, State.READY, Mode.OFF,
               "Disable accepted: the motor coasts (a homing stopped is no home)"),
    Transition(Event.DISABLE_STOPPED, frozenset({State.BOOT, State.FAULT}), _ANY_MODE, None,
               Mode.OFF, "Disable accepted in BOOT or FAULT: the motor coasts, the state stays"),
    Transition(Event.FAULT_COAST, _ANY_STATE, _ANY_MODE, State.FAULT, Mode.OFF,
               "a fault whose action is to coast latched (OVERCURRENT)"),
    Transition(Event.FAULT_BRAKE, _ANY_STATE, _ANY_MODE, State.FAULT, Mode.BRAKE,
               "a fault whose action is to brake latched; or WATCHDOG's before the home is "
               "known (no shape to hold)"),
    Transition(Event.FAULT_HOLD, _ANY_STATE - {State.BOOT}, _ANY_MODE - {Mode.OFF, Mode.BRAKE},
               State.FAULT, Mode.POSITION,
               "WATCHDOG latched with the home known and the motor on: a hold where full "
               "deceleration stops it, under the hold cap"),
    Transition(Event.FAULT, frozenset({State.READY}), frozenset({Mode.OFF, Mode.BRAKE}),
               State.FAULT, None, "WATCHDOG latched with the motor off, or braking as a "
               "cleared fault left it, the home known"),
    Transition(Event.CONTACT_IN_HOLD, frozenset({State.FAULT}), frozenset({Mode.POSITION}),
               None, Mode.GRIP,
               "a watchdog's capped hold pressed by food it never felt as contact"),
    Transition(Event.HOLD_BY_POSITION, frozenset({State.FAULT}), frozenset({Mode.GRIP}), None,
               Mode.POSITION, "such a hold's grip crept to its target: nothing held it short"),
    Transition(Event.CLEAR, frozenset({State.FAULT}), frozenset({Mode.OFF, Mode.BRAKE}),
               State.READY, None, "ClearFaults with no cause present"),
    Transition(Event.CLEAR_TO_HOLD, frozenset({State.FAULT}),
               frozenset({Mode.POSITION, Mode.GRIP}), State.HOLDING, None,
               "ClearFaults after a watchdog's capped hold, which keeps its shape"),
    Transition(Event.CALIBRATE, _RUNNING, _ANY_MODE - {Mode.HOMING}, State.MOVING,
               Mode.CALIBRATE, "Calibrate accepted (no blocking fault): the sweep, the home "
               "void"),
    Transition(Event.CALIBRATED, frozenset({State.MOVING}), frozenset({Mode.CALIBRATE}),
               State.READY, Mode.OFF, "the sweep ended and its fit is reported: not homed"),
)

ROWS: dict[Event, Transition] = {row.event: row for row in TABLE}

#: (state, mode) at a reset
RESET = (State.BOOT, Mode.OFF)


def _reachable() -> frozenset[tuple[State, Mode]]:
    seen = {RESET}
    frontier = [RESET]
    while frontier:
        state, mode = frontier.pop()
        for row in TABLE:
            if row.allows(state, mode):
                nxt = row.after(state, mode)
                if nxt not in seen:
                    seen.add(nxt)
                    frontier.append(nxt)
    return frozenset(seen)


#: every (state, mode) the board can be in: what the table reaches from :data:`RESET`
PAIRS: frozenset[tuple[State, Mode]] = _reachable()


def _names(members: frozenset, every: frozenset) -> str:
    if members == every:
        return "any"
    rest = every - members
    if len(rest) < len(members):
        return "any but " + ", ".join(sorted(m.name for m in rest))
    return ", ".join(sorted(m.name for m in members))


def markdown() -> str:
    """The table, its pairs and its state diagram (Mermaid) as Markdown."""
    lines = ["| event | from state | from mode | to state | to mode | when |",
             "|---|---|---|---|---|---|"]
    for row in TABLE:
        lines.append(f"| {row.event.value} | {_names(row.states, _ANY_STATE)} | "
                     f"{_names(row.modes, _ANY_MODE)} | "
                     f"{row.state.name if row.state else '(kept)'} | "
                     f"{row.mode.name if row.mode else '(kept)'} | {row.guard} |")
    lines += ["", "The (state, mode) pairs it reaches from a reset (BOOT, OFF):", ""]
    for state in State:
        modes = sorted(m.name for s, m in PAIRS if s is state)
        if modes:
            lines.append(f"- {state.name}: {', '.join(modes)}")
    edges: dict[tuple[State, State], list[str]] = {}
    for row in TABLE:
        if row.state is None:
            continue
        for src in sorted(row.states, key=lambda s: s.value):
            if src is not row.state and any(s is src and row.allows(s, m) for s, m in PAIRS):
                edges.setdefault((src, row.state), []).append(row.event.value)
    lines += ["", "```mermaid", "stateDiagram-v2", "    [*] --> BOOT: reset"]
    for (src, dst), events in edges.items():
        lines.append(f"    {src.name} --> {dst.name}: {', '.join(events)}")
    lines.append("```")
    return "\n".join(lines)


if __name__ == "__main__":  # pragma: no cover
    sys.stdout.write(markdown() + "\n")
