"""The paper's user study as scenes (Sec. 6): pick-and-carry and scoop-and-carry, Kiri-Spoon
against a rigid spoon of the same outline.

* ``carry-<food>`` (grape, cheese, sausage, almond). Kiri-Spoon faces down: it opens, closes
  on the food on the plate (the board's own grasp), the arm carries it across
  (:class:`~.arm.Carry`), and the spoon opens over the container. Every millisecond of the
  carry the food's outward load ``m g_out`` is held against the grip's wedge
  (:func:`~.hold.grip_hold`) at the plant's own squeeze and depth; the load's share on the
  contacts goes into the plant's squeeze (the board's grip loop sees it); a load past the
  hold drops the food there. The rigid spoon faces up, the item at its bowl's bottom: it
  leaves at its escape tilt (:func:`~.hold.escape_tilt`).
* ``scoop-<food>`` (beans, pasta, skittles, almonds). The spoon faces up at the open shape's
  depth (``open_depth``) and scoops a heap: as much as the bowl keeps level
  (:meth:`~.bowl.Bowl.capacity`). Kiri-Spoon then closes (``close()``: deeper, the rim
  narrower) and carries; the rigid spoon carries at once. Every millisecond the load keeps
  no more than the bowl keeps at the effective gravity's tilt; the rest is spilled.

Kiri-Spoon runs the project's firmware on the embedded simulator through the host driver
(``sim:``, real frames), with :class:`~firmware_model.sim.truth.TruthMonitor` on every tick:
a false fault, a belief off the plant or a limit passed while the arm carries raises
:class:`~firmware_model.sim.truth.TruthViolation`. The rigid spoon has no board.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import host_driver as hd
from firmware_model.plant import BULK_FOODS, FOODS, FoodItem
from firmware_model.scenes.runner import Recorder, SceneResult
from firmware_model.serve.embedded_board import EmbeddedBoard, open_board
from firmware_model.sim.simulator import Simulator
from firmware_model.sim.truth import TruthMonitor
from protocol import params as regmap

from ..errors import StudyError
from .arm import DEFAULT_CARRY, Carry
from .bowl import Bowl
from .hold import escape_tilt, grip_hold, load_on_contacts

TICK = 1e-3  #: s, the carry's step: the board's depth tick
#: s between a closing scoop's looks at what its bowl keeps (the shape moves 0.15 mm of
#: pull in it at close_speed; a heap does not flow faster)
CLOSING_STEP = 10e-3
UTENSILS = ("kiri", "rigid")


@dataclass(frozen=True)
class StudyScene:
    """A study scene: ``food`` (a :data:`FOODS` item for a carry, a :data:`BULK_FOODS` one
    for a scoop) and the arm's ``carry``."""

    name: str
    food: str
    scoop: bool
    description: str
    carry: Carry = DEFAULT_CARRY


def _article(word: str) -> str:
    return "an" if word[0] in "aeiou" else "a"


def _carry(food: str) -> StudyScene:
    return StudyScene(f"carry-{food}", food, False,
                      f"face down, close on {_article(food)} {food}, carry it 0.5 m in 2 s (pitch 15 deg), "
                      f"open over the container")


def _scoop(food: str) -> StudyScene:
    return StudyScene(f"scoop-{food}", food, True,
                      f"face up at open_depth, scoop a heap of {food}, close, carry it 0.5 m "
                      f"in 2 s (pitch 15 deg)",
                      dataclasses.replace(DEFAULT_CARRY, facing_down=False))


STUDY_SCENES: dict[str, StudyScene] = {s.name: s for s in (
    *(_carry(f) for f in ("grape", "cheese", "sausage", "almond")),
    *(_scoop(f) for f in ("beans", "pasta", "skittles", "almonds")),
)}
#: the metrics every study scene reports (``kirispoon scene NAME --json``)
METRICS = ("dropped", "carried_g", "spilled_g", "peak_squeeze_N", "crush_N", "damaged",
           "hold_margin", "grip_limit")


@dataclass
class _Watch:
    """The carry's own state, tick by tick: what the food feels and what holds it."""

    peak_squeeze: float = 0.0
    hold_margin: float = math.inf
    dropped_at: float | None = None
    spill_from: float | None = None
    held: float = 0.0     #: m^3 a scoop still holds, or kg a carry still holds
    start: float = 0.0    #: m^3 or kg at the start of the carry
    #: the limit the board named holding the food as the carry began (``GRIP``: at its
    #: force; ``TENSION``: the tension limit held it short); None with no grip
    grip_limit: str | None = None


def run_study(name: str | StudyScene, *, utensil: str = "kiri", fidelity: str = "reduced",
              depth: float | None = None, carry: Carry | None = None,
              mcap: Path | str | None = None, **params: float) -> SceneResult:
    """Run a study scene with ``utensil`` (``"kiri"``, ``"rigid"``). ``depth`` (m): a scoop
    at that depth throughout (the depth sweep; Kiri-Spoon does not close); ``carry``
    overrides the scene's arm motion; ``params`` set the board's parameters by name
    (``grip_force=1.2``); ``mcap`` writes the run (the board, the plant's truth, the
    effective gravity and the food's state)."""
    scene = STUDY_SCENES[name] if isinstance(name, str) else name
    if utensil not in UTENSILS:
        raise StudyError(f"utensil must be one of {', '.join(UTENSILS)}, not {utensil!r}")
    if carry is not None:
        scene = dataclasses.replace(scene, carry=carry)
    if utensil == "rigid":
        return _run_rigid(scene, depth, **params)
    return _run_kiri(scene, fidelity, depth, mcap, **params)


def _open_pull(board_sheet, params: dict[str, float]) -> float:
    return float(board_sheet.dx_for_depth(params.get("open_depth",
                                                     regmap.lookup("open_depth").default)))


def _run_rigid(scene: StudyScene, depth: float | None, **params: float) -> SceneResult:
    """The rigid spoon: the sheet's outline frozen at the open shape (or ``depth``), face up."""
    from firmware_model.sheet.kirigami import DEFAULT_SHEET
    sheet = DEFAULT_SHEET
    dx = _open_pull(sheet, params) if depth is None else float(sheet.dx_for_depth(depth))
    bowl = Bowl.of_sheet(sheet, dx)
    carry = dataclasses.replace(scene.carry, facing_down=False)
    watch = _Watch()
    if scene.scoop:
        food = BULK_FOODS[scene.food]
        watch.held = watch.start = bowl.capacity(food.repose)
    else:
        item = FOODS[scene.food]
        watch.held = watch.start = item.mass
    for k in range(round(carry.duration / TICK) + 1):
        t = k * TICK
        g = carry.gravity(t)
        direction = math.atan2(g.side_y, g.side_x)
        if scene.scoop:
            _keep_scoop(watch, bowl.capacity(BULK_FOODS[scene.food].repose, g.tilt,
                                             direction), t)
        elif watch.dropped_at is None:
            limit = escape_tilt(FOODS[scene.food], bowl, direction)
            if g.tilt > 0.0:
                watch.hold_margin = min(watch.hold_margin, math.tan(limit) / math.tan(g.tilt))
            if g.tilt > limit:
                watch.dropped_at, watch.held = t, 0.0
    return _result(scene, "rigid", watch, None)


def _keep_scoop(watch: _Watch, capacity: float, t: float | None) -> None:
    """The load keeps what the bowl keeps; ``t`` (s) into the carry (None: before it, which
    counts no margin)."""
    if watch.held > 0.0 and t is not None:
        watch.hold_margin = min(watch.hold_margin, capacity / watch.held)
    if capacity < watch.held:
        watch.held = capacity
        if watch.spill_from is None:
            watch.spill_from = t


class _Ticks:
    """Every depth tick of the board: the truth monitor, the scene's recorder, the peak
    squeeze, and the MCAP trace if asked."""

    def __init__(self, board: EmbeddedBoard, watch: _Watch, trace: Any):
        self.monitor = TruthMonitor(board)
        self.recorder = Recorder(board.time)
        self.watch, self.trace = watch, trace
        board.on_tick = self

    def __call__(self, sim: Simulator) -> None:
        self.monitor(sim)
        self.recorder(sim)
        self.watch.peak_squeeze = max(self.watch.peak_squeeze, sim.plant.state.squeeze)
        if self.trace is not None:
            self.trace(sim)


def _run_kiri(scene: StudyScene, fidelity: str, depth: float | None,
              mcap: Path | str | None, **params: float) -> SceneResult:
    board = open_board(food=None if scene.scoop else scene.food, fidelity=fidelity)
    sim = board.simulator
    watch = _Watch()
    trace = None
    if mcap is not None:
        from .mcap_topics import StudyTrace
        trace = StudyTrace(mcap, scene.name)
    ticks = _Ticks(board, watch, trace)
    try:
        with hd.connect("sim:", board=board) as spoon:
            spoon.wait_ready()
            for pname, value in params.items():
                spoon.set_param(pname, value)
            if scene.scoop:
                _scoop_kiri(spoon, sim, scene, watch, depth, trace)
            else:
                _pick_kiri(spoon, sim, scene, watch, trace)
            st_ = spoon.status()
    finally:
        if trace is not None:
            trace.close()
    result = _result(scene, "kiri", watch, st_)
    result.trace = ticks.recorder.trace(sim.sheet)
    return result


def _carry_ticks(spoon: hd.KiriSpoon, sim: Simulator, carry: Carry,
                 each: Callable[[float], None]) -> None:
    """Step the board through ``carry``, calling ``each(t)`` before every millisecond."""
    for k in range(round(carry.duration / TICK)):
        each(k * TICK)
        spoon.link.step(TICK)


def _pick_kiri(spoon: hd.KiriSpoon, sim: Simulator, scene: StudyScene, watch: _Watch,
               trace: Any) -> None:
    item = FOODS[scene.food]
    plant = sim.plant
    spoon.open()
    spoon.close()
    spoon.link.step(0.2)  # (settled on the food, still on the plate)
    watch.grip_limit = spoon.status().active_limit.name
    watch.held = watch.start = item.mass
    carry = scene.carry

    def each(t: float) -> None:
        g = carry.gravity(t)
        pressed = plant.food
        if watch.dropped_at is None and pressed is not None:
            depth = float(sim.sheet.depth(min(max(plant.state.dx, 0.0), sim.sheet.model_top)))
            load = item.mass * g.out
            hold = grip_hold(item, plant.state.squeeze, depth)
            if load > 0.0:
                watch.hold_margin = min(watch.hold_margin, hold / load)
            if load > hold:
                watch.dropped_at, watch.held = t, 0.0
                plant.food = None
            else:  # the load's share on the contacts: the food pressed as if wider
                extra = load_on_contacts(item, max(load, 0.0), depth)
                plant.food = dataclasses.replace(item, width=item.width +
                                                 extra / item.stiffness)
        if trace is not None:
            trace.study(sim, g, watch, carry.pitch_at(t))
    _carry_ticks(spoon, sim, carry, each)
    if plant.food is not None:
        plant.food = item  # (over the container: the arm is still)
    spoon.open()
    plant.food = None  # (released into the container)


def _scoop_kiri(spoon: hd.KiriSpoon, sim: Simulator, scene: StudyScene, watch: _Watch,
                depth: float | None, trace: Any) -> None:
    food = BULK_FOODS[scene.food]
    plant = sim.plant

    def bowl() -> Bowl:
        return Bowl.of_sheet(sim.sheet, plant.state.dx)
    if depth is None:
        spoon.open()
    else:
        spoon.set_depth(depth)
    watch.held = watch.start = bowl().capacity(food.repose)  # (scooped level: a heap)
    if depth is None:  # close on the scoop: deeper, the rim narrower
        spoon.close(wait=False)
        for _ in range(round(2.0 / CLOSING_STEP)):  # (until it holds the close depth)
            spoon.link.step(CLOSING_STEP)
            _keep_scoop(watch, bowl().capacity(food.repose), None)
            if spoon.status().state is hd.State.HOLDING:
                break
    carry = scene.carry

    def each(t: float) -> None:
        g = carry.gravity(t)
        _keep_scoop(watch, bowl().capacity(food.repose, g.tilt,
                                           math.atan2(g.side_y, g.side_x)), t)
        if trace is not None:
            trace.study(sim, g, watch, carry.pitch_at(t))
    _carry_ticks(spoon, sim, carry, each)


def _result(scene: StudyScene, utensil: str, watch: _Watch, status: Any) -> SceneResult:
    """The metrics (:data:`METRICS`), in grams and newtons, with the drop or spill's time."""
    if scene.scoop:
        density = BULK_FOODS[scene.food].bulk_density
        carried, spilled = watch.held * density, (watch.start - watch.held) * density
        crush = None
        damaged = False
    else:
        item = FOODS[scene.food]
        carried, spilled = watch.held, watch.start - watch.held
        crush = item.crush
        damaged = watch.peak_squeeze > item.crush
    metrics: dict[str, Any] = {
        "utensil": utensil,
        "dropped": watch.dropped_at is not None or (scene.scoop and watch.held == 0.0),
        "carried_g": carried * 1e3, "spilled_g": spilled * 1e3,
        "peak_squeeze_N": watch.peak_squeeze, "crush_N": crush, "damaged": damaged,
        # (a wedge that locks holds any load: no finite margin)
        "hold_margin": None if math.isinf(watch.hold_margin) else watch.hold_margin,
        "grip_limit": watch.grip_limit,
        "dropped_at_s": watch.dropped_at, "spill_from_s": watch.spill_from,
    }
    if status is not None:
        metrics["fault"] = str(status.faults) if status.faults else None
    return SceneResult(scene.name, metrics, trace=_empty_trace(), cycles=0, event_times={})


def _empty_trace():
    from firmware_model.scenes.runner import Trace
    return Trace()


def contributed() -> dict:
    """The study scenes for ``kirispoon scene`` and ``run_scene`` (the ``kirispoon.scenes``
    entry point); their metrics are :data:`METRICS` (Kiri-Spoon's)."""
    from firmware_model.scenes.runner import ContributedScene

    def run(name: str, fidelity: str | None = None, mcap: Path | str | None = None,
            **params: float) -> SceneResult:
        return _run_kiri(STUDY_SCENES[name], fidelity or "reduced", None, mcap, **params)
    return {name: ContributedScene(s.description, run) for name, s in STUDY_SCENES.items()}
