"""Run a scene: build only the parts it names, step it, record a trace, compute metrics."""
from __future__ import annotations

import math
from typing import Callable, NamedTuple, Sequence
from dataclasses import dataclass

import numpy as np

import protocol as p

from ..errors import SceneError
from ..firmware.modes import STATE
from ..firmware.config import BoardConfig
from ..sheet.kirigami import DEFAULT_SHEET, Sheet
from ..plant import FOODS, Fidelity, Plant, SheetLoad
from ..plant.current_sense import CurrentSense
from ..plant.encoder import Encoder
from ..plant.string import String
from .catalog import SCENES, Event, Scene
from ..sim.simulator import Simulator
from .recorder import Recorder, Trace

RECORD_EVERY = 10  #: cycles between trace samples (1 kHz at the default 10 kHz)
HEARTBEAT_PERIOD = 0.1  #: s, what the host driver sends


@dataclass
class SceneResult:
    scene: str
    metrics: dict
    trace: Trace
    cycles: int
    event_times: dict


def build_plant(scene: Scene, sheet: Sheet, fidelity: Fidelity, seed: int,
                input_log: list | None = None, string_stiffness: float | None = None) -> Plant:
    """The plant with only what ``scene`` needs: food if it names one, noise if asked;
    ``string_stiffness`` (N/m) another string (a series spring) than the default."""
    string = String() if string_stiffness is None else String(stiffness=string_stiffness)
    return Plant(load=SheetLoad(sheet), food=FOODS[scene.food] if scene.food else None,
                 fidelity=fidelity, string_offset=scene.string_offset, string=string,
                 encoder=Encoder(noise_counts=0.05, seed=seed),
                 current_sense=CurrentSense(noise=3e-3, offset=2e-3, seed=seed + 1),
                 input_log=input_log)


class _Host:
    """The scene's host: sends commands and heartbeats as real serial frames."""

    def __init__(self, sim: Simulator):
        self.sim = sim
        self.seq = 0
        self.silent = False
        self.next_heartbeat = 0.0
        self.last_sent = 0.0

    def send(self, msg_type, *args) -> None:
        if self.silent:
            return
        self.seq = (self.seq + 1) & 0xFF
        self.sim.host_send(p.encode(msg_type(self.seq, *args)))
        self.last_sent = self.sim.time

    def tick(self) -> None:
        if self.sim.time >= self.next_heartbeat:
            self.next_heartbeat += HEARTBEAT_PERIOD
            self.send(p.Heartbeat)
        self.sim.host_receive()


def run_scene(name_or_scene: str | Scene, *, sheet: Sheet = DEFAULT_SHEET,
              fidelity: Fidelity | None = None, seed: int = 0, feedforward: bool = True,
              duration: float | None = None, fused: bool = True,
              input_log: list | None = None, string_stiffness: float | None = None,
              observe: Callable[[Simulator], object] | None = None,
              **params: float) -> SceneResult:
    """Run a scene on simulated time; ``fidelity`` overrides the scene's choice, and
    ``params`` set firmware parameters by name before the scene starts. ``fused`` False runs
    every cycle through the parts' own methods (the reference of the fused cycle);
    ``input_log``, a list, collects the plant's inputs (:attr:`Plant.input_log`);
    ``string_stiffness`` (N/m) builds the board with another string (plant and firmware);
    ``observe(sim)`` runs at every depth tick after the trace's sample (to read, not change)."""
    if isinstance(name_or_scene, str) and name_or_scene not in SCENES:
        contributed = contributed_scenes()
        if name_or_scene not in contributed:
            raise SceneError(f"unknown scene {name_or_scene!r}")
        return contributed[name_or_scene].run(name_or_scene, **params)
    scene = SCENES[name_or_scene] if isinstance(name_or_scene, str) else name_or_scene
    fid = fidelity or scene.fidelity
    # another string is hardware the board is built for: its firmware knows the stiffness
    config = BoardConfig() if string_stiffness is None else \
        BoardConfig(string_stiffness=string_stiffness)
    sim = Simulator(plant=build_plant(scene, sheet, fid, seed, input_log, string_stiffness),
                    sheet=sheet, fused=fused, config=config)
    if not feedforward:
        params["feedforward"] = 0.0
    for name, value in params.items():
        sim.firmware.store.values[p.params.BY_NAME[name].id] = float(value)
    sim.firmware.apply_params()
    host = _Host(sim)
    # scene time 0 is the moment homing ends (READY), as a host would wait for it
    homed = sim.run_until(lambda s: s.firmware.state is not STATE.HOMING and
                          s.firmware.state is not STATE.BOOT, 5.0)
    recorder = Recorder(sim.time, observe)
    pending = sorted(scene.events, key=lambda e: e.at)
    end = duration if duration is not None else scene.duration
    end_cycle = sim.cycle + round(end * sim.config.pwm_rate)
    while sim.cycle < end_cycle:
        now = sim.time - recorder.t0
        while pending and pending[0].at <= now + 1e-12:
            ev = pending.pop(0)
            recorder.event_times.setdefault(ev.kind, now)
            _apply(ev, sim, host)
            if ev.kind == "link_drop":  # the watchdog counts from the last frame sent
                recorder.event_times["link_drop"] = host.last_sent - recorder.t0
            if ev.kind == "jam":
                recorder.jam_at = ev.value
                if ev.value is not None:
                    recorder.jams.append(now)
        host.tick()
        # on to the next event or heartbeat, in whole trace samples
        until = min(pending[0].at + recorder.t0 if pending else math.inf,
                    host.next_heartbeat if not host.silent else math.inf)
        cycles = end_cycle - sim.cycle
        if until < math.inf:
            cycles = min(cycles, RECORD_EVERY * max(1, math.ceil(
                (until - sim.time) * sim.config.pwm_rate / RECORD_EVERY - 1e-6)))
        sim.step(cycles, on_tick=recorder)
    trace = recorder.trace(sheet)
    metrics = compute_metrics(scene, trace, recorder.event_times, sheet, recorder.jams)
    metrics["homing_time_s"] = recorder.t0 if homed else None
    if "belief_error_m" in scene.metrics:
        metrics["belief_error_m"] = recorder.rest_belief.worst
    return SceneResult(scene.name, metrics, trace, sim.cycle, recorder.event_times)


class ContributedScene(NamedTuple):
    """A scene another package runs (``kirispoon.scenes`` entry point): its ``description``
    and ``run(name, *, fidelity=None, mcap=None, **params) -> SceneResult``."""

    description: str
    run: Callable[..., SceneResult]


def contributed_scenes() -> dict[str, ContributedScene]:
    """The scenes other packages contribute through the ``kirispoon.scenes`` entry point
    (each a callable returning ``{name: ContributedScene}``): the user study's
    (``hil_stubs.study``), which carries the spoon on a simulated arm."""
    from importlib.metadata import entry_points
    found: dict[str, ContributedScene] = {}
    for ep in entry_points(group="kirispoon.scenes"):
        found.update(ep.load()())
    return found


#: scene events that are a host command without arguments
_HOST_COMMANDS = {"open": p.Open, "close": p.Close, "stop": p.Stop, "clear": p.ClearFaults,
                  "home": p.Home, "disable": p.Disable, "reboot": p.Reboot}


#: scene events that change the plant alone (no host, no power)
PLANT_EVENTS = ("string_break", "encoder_lost", "jam", "supply_sag")


def apply_plant_event(ev: Event, plant: Plant) -> None:
    """Do a :data:`PLANT_EVENTS` event to ``plant`` (a jam's ``value`` None takes it away;
    a sag's None is none)."""
    if ev.kind == "string_break":
        plant.string.broken = True
    elif ev.kind == "encoder_lost":
        plant.encoder.lost = True
    elif ev.kind == "jam":
        plant.load.jam_at = ev.value
    elif ev.kind == "supply_sag":
        plant.hbridge.sag = 0.0 if ev.value is None else ev.value
    else:
        raise ValueError(f"{ev.kind!r} is no plant event")


def _apply(ev: Event, sim: Simulator, host: _Host) -> None:
    plant = sim.plant
    kind = ev.kind
    if kind == "depth":
        host.send(p.SetDepth, ev.value, 0.0)
    elif kind == "displacement":
        host.send(p.SetDisplacement, ev.value, 0.0)
    elif kind in _HOST_COMMANDS:
        host.send(_HOST_COMMANDS[kind])
    elif kind == "link_drop":
        host.silent = True
    elif kind == "link_restore":
        host.silent = False
        host.next_heartbeat = sim.time
    elif kind in PLANT_EVENTS:
        apply_plant_event(ev, plant)
    elif kind == "power_cycle":
        sim.power_off()
        sim.power_on()
    elif kind == "power_off":
        sim.power_off()
    elif kind == "power_on":
        sim.power_on()
    else:
        raise SceneError(f"unknown scene event {kind!r}")


def compute_metrics(scene: Scene, trace: Trace, event_times: dict, sheet: Sheet,
                    jams: Sequence[float] = ()) -> dict:
    """The scene's metrics (names in ``scene.metrics``), in SI units; ``jams``: the times
    jams were placed (each opens a window for ``jam_peaks_N``)."""
    a = trace.arrays()
    t = a["t"]
    out: dict = {}
    if "peak_tension_N" in scene.metrics:
        out["peak_tension_N"] = float(a["tension"].max())
    if "jam_peaks_N" in scene.metrics:
        edges = [*jams, math.inf]
        out["jam_peaks_N"] = [float(a["tension"][(t >= lo) & (t < hi)].max())
                              for lo, hi in zip(edges, edges[1:])]
    if "settled_squeeze_N" in scene.metrics:  # the squeeze over the last 0.1 s
        out["settled_squeeze_N"] = float(a["squeeze"][t >= t[-1] - 0.1].mean())
    if scene.target_depth is not None and "settle_time_s" in scene.metrics:
        after = t >= scene.step_at
        z, tt = a["depth"][after], t[after]
        target = scene.target_depth
        band = 0.02 * target
        outside = np.flatnonzero(np.abs(z - target) > band)
        out["settle_time_s"] = float(tt[outside[-1] + 1] - scene.step_at) \
            if outside.size and outside[-1] + 1 < tt.size else (0.0 if not outside.size
                                                                 else math.inf)
        out["overshoot_m"] = float(max(0.0, z.max() - target))
        tail = tt >= tt[-1] - 0.05
        out["steady_error_m"] = float(abs(z[tail].mean() - target))
    if "squeeze_N" in scene.metrics:
        out["squeeze_N"] = float(a["squeeze"].max())
        touching = np.flatnonzero(a["squeeze"] > 0)
        detected = np.flatnonzero(a["contact"])
        out["contact_latency_s"] = float(t[detected[0]] - t[touching[0]]) \
            if touching.size and detected.size else None
    if "fault" in scene.metrics:
        faulted = np.flatnonzero(a["faults"] & ~int(p.Fault.PARAMS_CORRUPT))
        if faulted.size:
            first = int(a["faults"][faulted[0]])
            out["fault"] = str(p.Fault(first))
            start = event_times.get(scene.fault_event)
            out["fault_latency_s"] = float(t[faulted[0]] - start) if start is not None \
                else None
        else:
            out["fault"], out["fault_latency_s"] = None, None
    return out
