"""Each message of the table as a JSON Schema and as a JSON object: what a viewer (MCAP,
Foxglove) shows of it, from the same table as the codec, the DBC and the C library.

Numbers are SI (their unit in the description); an enum is its member's name, a flag set
the ``|``-joined names of its bits (``"NONE"`` when empty); "not known" (NaN on the wire,
which JSON has no word for) is ``null``.
"""
from __future__ import annotations

import enum
import json
import math

from .messages import Message


def schema(cls: type[Message]) -> dict:
    """The JSON Schema of message class ``cls``."""
    props: dict[str, dict[str, object]] = {}
    for f in cls.FIELDS:
        unit = f" [{f.unit}]" if f.unit else ""
        if f.enum is not None:
            props[f.name] = {"type": "string", "description": f"{f.enum.__name__}{unit}"}
        else:
            kind = "number" if f.is_float or not f.is_integer_valued else "integer"
            props[f.name] = {"type": [kind, "null"] if f.unknown else kind,
                             "description": f"{f.doc}{unit}".strip()}
    return {"title": f"kirispoon.{cls.__name__}", "description": (cls.__doc__ or "").strip(),
            "type": "object", "properties": props, "required": [f.name for f in cls.FIELDS]}


def as_json(msg: Message) -> bytes:
    """``msg`` as the UTF-8 JSON object its :func:`schema` describes."""
    out = {}
    for f in msg.FIELDS:
        value = getattr(msg, f.name)
        if isinstance(value, enum.Enum):
            value = str(value)
        elif f.unknown and math.isnan(value):
            value = None
        out[f.name] = value
    return json.dumps(out).encode()


def topic(cls: type[Message]) -> str:
    """The topic message class ``cls`` is logged on, in MCAP files and live views."""
    return f"/board/{cls.__name__}"
