"""A monitor that holds the firmware to the plant's truth at every 1 ms tick.

It rides on :attr:`firmware_model.embedded.EmbeddedBoard.on_tick` and checks, against the
plant (never against the firmware's own state):

* the believed pull: within :data:`BELIEF_AT_REST` of the true pull while homed, not in
  FAULT and at rest; within :data:`BELIEF_MOVING` while moving (protocol/SPEC.md derives it);
* every fault that latches has its physical cause in the plant (``firmware_model.truth``),
  now or within the last :data:`CAUSE_MEMORY` ticks;
* the plant's tension and current stay within the hard limits.
"""
from __future__ import annotations

from collections import deque

from firmware_model.embedded import EmbeddedBoard
from firmware_model.simulator import Simulator
from firmware_model.truth import RestBelief, fault_causes, pull_belief_error
from protocol import params as regmap
from protocol.enums import Fault, State

HARD_TENSION = regmap.lookup("tension_hard_limit").default
BELIEF_AT_REST = 50e-6  #: m, issue #14
#: m: at rest plus the string's stretch at the hard limit (the stretch the board takes out
#: with the model's force can be off by at most the tension, 5 N / 2.6e4 N/m = 0.19 mm)
BELIEF_MOVING = BELIEF_AT_REST + 1.05 * HARD_TENSION / 2.6e4
CAUSE_MEMORY = 20  #: ticks a cause is remembered: detectors debounce for a few ms


class TruthMonitor:
    """Checks the invariants every tick; ``silent_since`` is the host's last frame time."""

    def __init__(self, board: EmbeddedBoard):
        self.board = board
        self.sim: Simulator = board.simulator
        self.last_frame = board.time
        self.ticks = 0
        self.rest = RestBelief()
        self.peak_tension = 0.0
        #: the plant was changed behind the board's back (a new string fitted): the home is
        #: void until the board homes again, and the belief is not checked till then
        self.home_void = False
        self._seen = self.sim.firmware.faults.latched
        self._causes: deque[Fault] = deque(maxlen=CAUSE_MEMORY)
        write = board.write

        def write_and_stamp(data: bytes) -> None:
            self.last_frame = board.time
            write(data)
        board.write = write_and_stamp
        board.on_tick = self

    def __call__(self, sim: Simulator) -> None:
        self.ticks += 1
        plant, fw = sim.plant, sim.firmware
        s = plant.state
        if not sim.powered:
            self._seen = Fault.NONE
            return
        self._causes.append(fault_causes(sim, sim.time - self.last_frame))
        latched = fw.faults.latched
        new = Fault(latched & ~self._seen)
        self._seen = latched
        if new:
            recent = Fault.NONE
            for c in self._causes:
                recent |= c
            assert not new & ~recent, (f"{Fault(new & ~recent)} latched without its cause "
                                       f"(plant: dx={s.dx:.6f} T={s.tension:.3f} "
                                       f"squeeze={s.squeeze:.3f} broken={plant.string.broken})")
        self.peak_tension = max(self.peak_tension, s.tension)
        assert s.tension <= 1.05 * HARD_TENSION, f"tension {s.tension:.2f} N"
        assert abs(s.current) <= fw.config.overcurrent_trip + 1e-6, f"current {s.current:.2f}"
        if fw.state is State.HOMING:
            self.home_void = False
        rest_error = self.rest.update(sim)
        if self.home_void or not fw.homed or fw.state is State.FAULT or plant.string.broken \
                or plant.encoder.lost or latched & Fault.ENCODER:
            return
        if rest_error is not None:
            assert rest_error <= BELIEF_AT_REST, (f"at rest in {fw.state} the board believes "
                                                  f"{fw.dx_meas * 1e3:.4f} mm, true error "
                                                  f"{rest_error * 1e6:.1f} um")
        elif fw.state is not State.HOMING:
            err = abs(pull_belief_error(sim))
            assert err <= BELIEF_MOVING, (f"moving in {fw.state} the board believes "
                                          f"{fw.dx_meas * 1e3:.4f} mm, true error "
                                          f"{err * 1e6:.1f} um")

    @property
    def worst_rest_error(self) -> float:
        return self.rest.worst
