"""StateEvent: the board tells each change of its state, and the driver waits on it.

The driver's waits for a state (a move's arrival, homing's end) read the status on each
StateEvent and at least every ``STATE_POLL`` s, where they polled every 10 ms before: most
of the wire was those polls.
"""
from __future__ import annotations

import pytest

import host_driver as hd
import protocol as p
from firmware_model.sim.simulator import Simulator
from host_driver.client import STATE_POLL


def test_the_board_tells_every_change_of_its_state_once():
    """From power-up through homing, a move and its arrival, a stop and a disable: the
    StateEvents are the board's states, each run of one state told once, at the tick it
    began (the cycle counter says when)."""
    sim = Simulator()
    deframer = p.Deframer()
    seen: list[p.State] = []  # the state at the end of each 1 ms tick, runs collapsed
    told: list[p.StateEvent] = []

    def run(seconds: float) -> None:
        for tick in range(round(seconds / 1e-3)):
            if tick % 100 == 0:
                sim.host_send(p.encode(p.Heartbeat(0)))  # (the watchdog arms at a frame)
            sim.run_for(1e-3)
            if not seen or seen[-1] is not sim.firmware.state:
                seen.append(sim.firmware.state)
            for chunk in sim.host_receive():
                told.extend(m for m in deframer.feed(chunk) if isinstance(m, p.StateEvent))

    run(3.0)
    for command in (p.SetDepth(1, 6e-3, 0.0), p.Stop(2), p.Disable(3)):
        sim.host_send(p.encode(command))
        run(0.6)
    assert [e.state for e in told] == seen
    assert seen[:1] == [p.State.BOOT] and seen[-1] is p.State.READY
    assert {p.State.HOMING, p.State.MOVING, p.State.HOLDING} <= set(seen)
    assert all(e.faults is p.Fault.NONE for e in told)
    cycles = [e.cycle for e in told]
    assert cycles == sorted(cycles) and len(set(cycles)) == len(cycles)


def _count_status_requests(spoon: hd.KiriSpoon) -> list[int]:
    """A counter of the RequestStatus frames the driver sends from now on."""
    count = [0]
    send = spoon.link.send

    def counting(msg: p.Message) -> None:
        count[0] += isinstance(msg, p.RequestStatus)
        send(msg)

    spoon.link.send = counting  # type: ignore[method-assign]
    return count


def _arrival(spoon: hd.KiriSpoon) -> list[float]:
    """The board time (s) of the first tick HOLDING, from now on (the truth's, read off the
    board each tick)."""
    when: list[float] = []

    def tick(sim) -> None:
        if not when and sim.firmware.state is p.State.HOLDING:
            when.append(sim.time)

    spoon.link.board.on_tick = tick
    return when


def _move(spoon: hd.KiriSpoon, depth: float) -> tuple[int, float, float]:
    """``set_depth(depth)`` from READY: the status reads it made, the move's time and how
    long after the arrival it returned (s)."""
    spoon.wait_ready()
    count, when = _count_status_requests(spoon), _arrival(spoon)
    start = spoon.link.now()
    st = spoon.set_depth(depth)
    assert st.state is hd.State.HOLDING and when, st
    return count[0], spoon.link.now() - start, spoon.link.now() - when[0]


@pytest.mark.parametrize("depth", [2e-3, 10e-3])
def test_a_move_waits_on_the_board_s_events_not_on_polls(depth):
    """A move's wait reads the status on each StateEvent (MOVING, HOLDING) and every
    ``STATE_POLL`` s between: a few reads a move, and it returns within a few ticks of the
    arrival (the event's tick and the read's), not at the next poll."""
    with hd.connect("sim:") as spoon:
        reads, took, late = _move(spoon, depth)
        assert reads <= 3 + took / STATE_POLL, (reads, took)
        assert late <= 3e-3
        assert spoon.state_events >= 2


def test_a_wait_that_hears_no_events_still_ends_at_the_guard_poll():
    """A link that loses every StateEvent (or a board that sends none): the wait still
    ends, at its guard poll, at most ``STATE_POLL`` s after the arrival."""
    with hd.connect("sim:") as spoon:
        spoon.link.deframer = p.Deframer(
            only=frozenset(p.message_types()) - {p.StateEvent.ID})
        told = spoon.state_events  # (the boot's, heard before)
        reads, took, late = _move(spoon, 8e-3)
        assert spoon.state_events == told
        assert reads <= 2 + took / STATE_POLL, (reads, took)
        assert late <= STATE_POLL + 3e-3
