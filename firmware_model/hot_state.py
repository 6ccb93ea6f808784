"""Hot state: what a part carries from one cycle to the next, as a named record.

Every dataclass field of a part the fused cycle runs is marked with a role:

* ``hot``: it changes every cycle (an integrator, a filter's state, a counter). The part's
  ``Hot`` record (a ``NamedTuple``) holds exactly these fields, in order; ``part.hot()``
  stores them into one and ``part.load_hot(record)`` loads one back. The fused cycle
  (:mod:`firmware_model.sim.fused_cycle`) carries them in local variables between the two.
* ``config``: constant while the fused cycle runs a segment: settings, calibrations, derived
  constants, latched errors and sub-parts (which have their own records). A frame, a fault
  or a non-routine cycle changes them, through the parts' own methods.

``tests/test_hot_state.py`` checks that every field has a role, that each record is its
part's hot fields, and that ``load_hot`` then ``hot`` gives the record back, field by field.
"""
from __future__ import annotations

import dataclasses
from typing import Any

HOT = "hot"
CONFIG = "config"


def hot(default: Any = dataclasses.MISSING, **kwargs: Any) -> Any:
    """A dataclass field that is hot state (``default``, or ``default_factory=``)."""
    return dataclasses.field(default=default, metadata={"role": HOT}, **kwargs)


def config(default: Any = dataclasses.MISSING, **kwargs: Any) -> Any:
    """A dataclass field that is configuration."""
    return dataclasses.field(default=default, metadata={"role": CONFIG}, **kwargs)


def roles(part_class: type) -> dict[str, str | None]:
    """``{field name: role}`` of a dataclass part (``None``: unmarked, a defect)."""
    return {f.name: f.metadata.get("role") for f in dataclasses.fields(part_class)}
