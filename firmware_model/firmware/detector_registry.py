"""The detectors, declared once: each one's name, what it latches or takes, the plant causes
that are its real cases, its debounce and its slice of :class:`.detectors.DetectorConfig`,
its statistic and its gates.

The firmware's tests (:class:`.detectors.Detectors`) leave their statistics under these
names; the truth monitor's margins (:mod:`firmware_model.sim.margins`), the latency report
(``hil_stubs/reports/detector_latency.py``), the reliability report and SPEC's margin table
iterate :data:`REGISTRY`, in its order.
"""
from __future__ import annotations

import enum
from dataclasses import dataclass

from protocol.enums import Fault


class Detector(enum.Enum):
    """A detector; its value is its name in reports and JSON."""

    CONTACT = "contact"
    STRING_BREAK = "string_break"
    JAM = "jam"
    ENCODER = "encoder"
    UNDERVOLTAGE = "undervoltage"
    ARRIVAL = "arrival"
    GRIP_SETTLE = "grip_settle"

    # by identity, as members compare: Enum's own hash is a Python call on the name, and
    # the monitor's margins look a detector up in four dicts a tick
    __hash__ = object.__hash__


@dataclass(frozen=True)
class DetectorSpec:
    """One detector: ``fault`` the bit it latches (NONE where it changes the state instead:
    ``takes``), ``causes`` the plant's fault causes under which its statistic is its real
    case and no ordinary use, ``debounce`` the :class:`.detectors.DetectorConfig` field of
    the consecutive ticks its condition must hold (None: none), ``config`` its fields of
    that config, ``statistic`` its statistic over its threshold and ``gates`` when it looks,
    in words (SPEC's margin table)."""

    detector: Detector
    fault: Fault
    takes: str
    causes: Fault
    debounce: str | None
    config: tuple[str, ...]
    statistic: str
    gates: str

    @property
    def label(self) -> str:
        """Its name as SPEC's tables print it."""
        return self.detector.value.replace("_", " ")


REGISTRY: tuple[DetectorSpec, ...] = (
    DetectorSpec(
        Detector.CONTACT, Fault.NONE, "a grip (the contact row of the state table)",
        # (a contact's cause is food or an obstacle at the sheet: JAM's; a count lost looks
        # like a stalled rotor)
        Fault.JAM | Fault.ENCODER, "contact_ticks",
        ("contact_ticks", "contact_window", "contact_unsettled", "beat_band",
         "contact_beat", "contact_frozen",
         "settle_ticks", "settle_tracking", "settle_tracking_floor"),
        "pull-back / 0.12 N (0.4 N unsettled, 0.7 N at a count rate beating with the PWM)",
        "pulling in, plan and rotor, the counts moving, a whole window of pull-backs"),
    DetectorSpec(
        Detector.STRING_BREAK, Fault.STRING_BREAK, "STRING_BREAK (ENCODER where the back-EMF "
        "turned counts' worth the counter did not see)",
        Fault.STRING_BREAK | Fault.STRING_SLACK, "break_ticks",
        ("break_ticks", "break_still_ticks", "break_still_speed", "break_still_for",
         "break_hold_force", "break_hold_margin", "break_paid_out_ticks",
         "break_residual_fraction", "break_residual_floor", "break_residual_hold_floor",
         "break_move_force", "break_move_margin", "beat_band", "break_capped_speed",
         "settle_ticks", "quiet_accel", "emf_disagree_travel"),
        "holding: (model - estimate) / (friction + 0.2 N); moving: residual / 0.7 model and "
        "(model - estimate) / 0.2 N",
        "the sheet's force past 1 N holding (0.5 N moving), the plan quiet, the current "
        "free or a capped rotor pulling in; moving, not at a count rate beating with the PWM"),
    DetectorSpec(
        # (a grip on food is ordinary use for the jam test, which must never read food as
        # rigid: no cause makes its statistic a real case but a jam, which latches it)
        Detector.JAM, Fault.JAM, "JAM", Fault.NONE, "jam_ticks",
        ("jam_ticks", "jam_factor", "jam_least_limit"),
        "tension known / (1.5 x max(tension limit or what is left of the tension, sheet "
        "force, 0.5 N))",
        "gripping: moving, the estimate; held still, the estimate less the gear friction"),
    DetectorSpec(
        Detector.ENCODER, Fault.ENCODER, "ENCODER", Fault.ENCODER, None, (),
        "still counts at speed / 5 ms", "the decoder's: the rotor driven at speed"),
    DetectorSpec(
        Detector.UNDERVOLTAGE, Fault.UNDERVOLTAGE, "UNDERVOLTAGE", Fault.UNDERVOLTAGE,
        "undervoltage_ticks", ("undervoltage_ticks",), "supply's drop / (6 V - 4.5 V)",
        "always"),
    DetectorSpec(
        Detector.ARRIVAL, Fault.NONE, "HOLDING (the arrive row)", Fault.NONE, "arrival_ticks",
        ("arrival_ticks", "arrival_depth", "rest_speed"),
        "true depth's distance from the target / (20 um + the belief's 50 um and a count, "
        "in depth)", "the plan done, at rest, no tension unexplained"),
    DetectorSpec(
        Detector.GRIP_SETTLE, Fault.NONE, "HOLDING (the grip settled row)", Fault.NONE,
        "grip_settle_ticks", ("grip_settle_ticks", "grip_relax_ticks", "grip_creep_speed",
                              "rest_speed"),
        "true pull speed at the settle / 1.5 mm/s", "a grip moving, the rotor at rest"),
)

BY_DETECTOR: dict[Detector, DetectorSpec] = {spec.detector: spec for spec in REGISTRY}
