"""An enum's members as plain attributes, for the code that runs every tick.

CPython 3.11's ``EnumType`` defines ``__getattr__``, so every ``Mode.OFF`` goes through the
interpreter's slow attribute hook: ~90 ns a lookup, against ~15 ns for an attribute of a
plain class (``python -m timeit -s "import enum; E = enum.Enum('E', 'A')" "E.A"``). The
depth task made ~18 such lookups a tick. ``MODE = members(Mode)`` then ``mode is MODE.OFF``
compares with the same member objects, only found faster. (3.12 drops the hook.)
"""
from __future__ import annotations

import enum
from typing import TypeVar, cast

E = TypeVar("E", bound=enum.Enum)


def members(enum_class: type[E]) -> type[E]:
    """A plain class whose attributes are ``enum_class``'s members, by name (typed as the enum
    itself: its attributes are the same member objects)."""
    return cast("type[E]", type(f"{enum_class.__name__}Members", (),
                                dict(enum_class.__members__)))
