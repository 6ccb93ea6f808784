"""Scenes: what a run sets up and does (:mod:`.catalog`: ``Scene``, ``Event``, ``SCENES``),
how one runs (:mod:`.runner`), sweeps over them (:mod:`.sweep`) and their plots
(:mod:`.plots`)."""
from .catalog import SCENES, Event, Scene

__all__ = ["SCENES", "Event", "Scene"]
