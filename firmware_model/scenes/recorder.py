"""The scene recorder: a trace sample of the plant and the firmware at every depth tick.

Compiled with the loops it samples (:data:`firmware_model.compiled.HOT_MODULES`): it runs
every tick of a scene, so what it costs is the scene's.
"""
from __future__ import annotations

import struct
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from ..sheet.kirigami import Sheet
from ..sim.simulator import Simulator
from ..sim.truth import RestBelief

#: a trace sample as the recorder packs it, column by column: floats (s, m, N, A), the
#: state's and the faults' values, and contact. One ``struct`` pack a tick into one buffer,
#: read back at the end as the columns of a structured array (no Python object per value)
ROW = (("t", "d"), ("dx", "d"), ("tension", "d"), ("current", "d"), ("squeeze", "d"),
       ("dx_ref", "d"), ("state", "q"), ("faults", "q"), ("contact", "?"))
_ROW_STRUCT = struct.Struct("<" + "".join(code for _, code in ROW))
_ROW_DTYPE = np.dtype([(name, "<" + code if code != "?" else "?") for name, code in ROW])


@dataclass
class Trace:
    """Samples at 1 kHz, each column an array: time (s), true depth/pull (m), tension (N),
    current (A), squeeze (N), the firmware's state, whether it holds contact, its latched
    faults and its pull reference (m)."""

    t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    depth: np.ndarray = field(default_factory=lambda: np.zeros(0))
    dx: np.ndarray = field(default_factory=lambda: np.zeros(0))
    tension: np.ndarray = field(default_factory=lambda: np.zeros(0))
    current: np.ndarray = field(default_factory=lambda: np.zeros(0))
    squeeze: np.ndarray = field(default_factory=lambda: np.zeros(0))
    state: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    contact: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    faults: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    dx_ref: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def arrays(self) -> dict[str, np.ndarray]:
        """Every column by its name."""
        return {"t": self.t, "depth": self.depth, "dx": self.dx, "tension": self.tension,
                "current": self.current, "squeeze": self.squeeze, "state": self.state,
                "contact": self.contact, "faults": self.faults, "dx_ref": self.dx_ref}


class Recorder:
    """Samples the simulation at the depth-loop rate (``Simulator.step``'s ``on_tick``);
    the depths are computed at the end, in one vectorised call."""

    def __init__(self, t0: float, observe: Callable[[Simulator], object] | None = None):
        self.t0 = t0
        self.observe = observe
        self.event_times: dict[str, float] = {}
        self.jam_at: float | None = None
        self.jams: list[float] = []  # times a jam was placed
        self.rows = bytearray()  # a :data:`ROW` a tick
        self.rest_belief = RestBelief()  # the belief error at rest, against the plant

    def __call__(self, sim: Simulator) -> None:
        self.rest_belief.update(sim)
        s = sim.plant.state
        fw = sim.firmware
        t = sim.time - self.t0
        self.rows += _ROW_STRUCT.pack(t, s.dx, s.tension, s.current, s.squeeze,
                                      fw.depth_loop.trajectory.x, int(fw.state),
                                      int(fw.faults.latched), fw.contact)
        if self.jam_at is not None and "jam_contact" not in self.event_times and \
                s.dx >= self.jam_at - 1e-6:
            self.event_times["jam_contact"] = t
        if self.observe is not None:
            self.observe(sim)

    def trace(self, sheet: Sheet) -> Trace:
        tr = Trace()
        if self.rows:
            table = np.frombuffer(bytes(self.rows), dtype=_ROW_DTYPE)

            def column(name: str) -> np.ndarray:  # (contiguous, as the hashes read it)
                return np.ascontiguousarray(table[name])
            tr.t, tr.dx, tr.tension = column("t"), column("dx"), column("tension")
            tr.current, tr.squeeze, tr.dx_ref = column("current"), column("squeeze"), \
                column("dx_ref")
            tr.state, tr.faults, tr.contact = column("state"), column("faults"), \
                column("contact")
            tr.depth = np.asarray(sheet.depth(np.clip(tr.dx, 0.0, sheet.last_pull)),
                                  dtype=float)
        return tr
