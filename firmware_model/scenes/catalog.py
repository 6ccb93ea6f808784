"""Scenes: declarative data saying which parts, which fidelity, which events, which metrics.

A scene runs the project's firmware against the plant, with the scene's runner acting as the
host on the serial link (real frames through the real codec). Times are simulated seconds
from the end of homing (the firmware homes itself at power-up; a host waits for READY).
"""
from __future__ import annotations

from dataclasses import dataclass, field

from ..plant import FOODS, Fidelity


@dataclass(frozen=True)
class Event:
    """Something that happens at ``at`` seconds.

    ``kind`` is one of: ``"depth"`` (host set_depth, ``value`` m), ``"displacement"`` (host
    set_displacement, m), ``"open"``, ``"close"``, ``"stop"``, ``"clear"``, ``"home"``,
    ``"disable"``, ``"reboot"`` (host commands); ``"link_drop"`` (the host falls silent),
    ``"link_restore"`` (it talks again), ``"string_break"``, ``"encoder_lost"``, ``"jam"``
    (``value``: pull in m where the sheet jams, None takes the jam away), ``"supply_sag"``
    (``value`` V),
    ``"power_cycle"``, ``"power_off"``, ``"power_on"``.
    """

    at: float
    kind: str
    value: float | None = None


@dataclass(frozen=True)
class Scene:
    """A named scene. ``metrics`` lists the metric names that apply to it."""

    name: str
    description: str
    duration: float
    events: tuple[Event, ...]
    metrics: tuple[str, ...]
    fidelity: Fidelity = field(default_factory=Fidelity)
    food: str | None = None
    string_offset: float = 0.0
    target_depth: float | None = None   #: depth of the step, for the step metrics (m)
    step_at: float | None = None        #: time of the step command (s)
    fault_event: str | None = None      #: event kind whose time starts the fault latency


_STEP_METRICS = ("settle_time_s", "overshoot_m", "steady_error_m", "peak_tension_N")
_GRASP_METRICS = ("squeeze_N", "settled_squeeze_N", "contact_latency_s", "peak_tension_N")
_FAULT_METRICS = ("fault", "fault_latency_s", "peak_tension_N")
#: homing from a state the board did not choose, then a step to 6 mm: the belief at rest
_REHOME_METRICS = ("belief_error_m", "fault", "steady_error_m", "settle_time_s",
                   "peak_tension_N")


def _rehome(name: str, description: str, events: tuple[Event, ...]) -> Scene:
    """Hold at 8 mm, then ``events``; at 4.0 s set_depth 6 mm, held to the end."""
    return Scene(name, description, 5.0,
                 (Event(0.2, "depth", 8e-3), *events, Event(4.0, "depth", 6e-3)),
                 _REHOME_METRICS, target_depth=6e-3, step_at=4.0)


#: pulls (m) of the rigid jams the jam sweep meets, through the whole stroke
JAM_SWEEP = (1.5e-3, 4e-3, 7e-3, 10e-3, 12e-3)


def _jam_sweep() -> Scene:
    """For each pull of :data:`JAM_SWEEP`: a rigid jam there, a pull toward 12.5 mm at the
    default speeds, then release and take the jam away."""
    events: list[Event] = []
    for k, jam in enumerate(JAM_SWEEP):
        t0 = 0.2 + 1.8 * k
        events += [Event(t0, "jam", jam), Event(t0 + 0.01, "displacement", 12.5e-3),
                   Event(t0 + 1.3, "depth", 0.0), Event(t0 + 1.6, "jam", None)]
    return Scene("jam-sweep", "pull toward 12.5 mm into a rigid jam at 1.5, 4, 7, 10 and "
                 "12 mm in turn (the default speeds: the impact envelope)",
                 0.2 + 1.8 * len(JAM_SWEEP), tuple(events), ("peak_tension_N", "jam_peaks_N",
                                                            "fault"))


def _depth_into(food: str) -> Scene:
    return Scene(f"depth-into-{food}", f"open, then set_depth to close_depth (11 mm) at the "
                 f"default speed onto a {food}", 1.8,
                 (Event(0.2, "open"), Event(0.5, "depth", 11e-3)),
                 ("peak_tension_N", "squeeze_N", "settled_squeeze_N", "fault"), food=food)


def _grasp(food: str) -> Scene:
    return Scene(
        f"grasp-{food}", f"open, then close on a {food} ({FOODS[food].source})", 1.6,
        (Event(0.2, "open"), Event(0.5, "close")), _GRASP_METRICS, food=food)


SCENES: dict[str, Scene] = {s.name: s for s in (
    Scene("bench-pull", "pull in 2.5 mm steps through the stroke, as the paper's bench does",
          1.6, tuple(Event(0.2 + 0.25 * k, "displacement", 2.5e-3 * (k + 1))
                     for k in range(5)), ("peak_tension_N",)),
    Scene("step-depth", "set_depth 0 -> 8 mm and hold", 1.2, (Event(0.2, "depth", 8e-3),),
          _STEP_METRICS, target_depth=8e-3, step_at=0.2),
    Scene("open-close", "open, close (no food), open", 1.6,
          (Event(0.2, "open"), Event(0.5, "close"), Event(1.1, "open")),
          ("peak_tension_N",)),
    _grasp("grape"), _grasp("cheese"), _grasp("sausage"), _grasp("almond"),
    _jam_sweep(),
    *(_depth_into(food) for food in ("grape", "cheese", "sausage", "almond")),
    Scene("link-loss", "hold at 5 mm, then the host goes silent", 1.5,
          (Event(0.2, "depth", 5e-3), Event(0.6, "link_drop")), _FAULT_METRICS,
          fault_event="link_drop"),
    Scene("string-break", "hold at 8 mm, then the string snaps", 1.6,
          (Event(0.2, "depth", 8e-3), Event(1.2, "string_break")), _FAULT_METRICS,
          fault_event="string_break"),
    Scene("jam", "move toward 10 mm; the sheet jams at 4 mm on the way (met inside the impact "
          "envelope and gripped; with impact_envelope 0 it latches JAM)", 0.8,
          (Event(0.1, "jam", 4e-3), Event(0.2, "depth", 10e-3)), _FAULT_METRICS,
          fault_event="jam_contact"),
    Scene("encoder-loss", "move toward 10 mm; the encoder cable drops mid-move", 0.8,
          (Event(0.2, "depth", 10e-3), Event(0.25, "encoder_lost")), _FAULT_METRICS,
          fault_event="encoder_lost"),
    _rehome("rehome-from-hold", "hold at 8 mm, home (the string taut mid-hold), then 6 mm",
            (Event(0.8, "home"),)),
    _rehome("reboot-in-hold", "hold at 8 mm, reboot (gear friction holds the sheet "
            "deformed), boot homing, then 6 mm", (Event(0.8, "reboot"),)),
    _rehome("power-cycle-in-hold", "hold at 8 mm, 0.3 s without power, boot homing, then "
            "6 mm", (Event(0.8, "power_off"), Event(1.1, "power_on"))),
    _rehome("coast-then-home", "hold at 8 mm, disable (the sheet relaxes until friction "
            "holds it), home, then 6 mm", (Event(0.8, "disable"), Event(1.1, "home"))),
    _rehome("watchdog-in-homing", "the host falls silent while homing: WATCHDOG; it "
            "returns, clears, homes, then 6 mm",
            (Event(0.8, "home"), Event(0.9, "link_drop"), Event(1.8, "link_restore"),
             Event(1.9, "clear"), Event(2.0, "home"))),
    Scene("boot-slack", "power on with 3 mm of slack string, home, then step to 6 mm", 1.0,
          (Event(0.2, "depth", 6e-3),), _STEP_METRICS + ("homing_time_s",),
          string_offset=-3e-3, target_depth=6e-3, step_at=0.2),
)}
