"""Render ``kirispoon.dbc`` from the message table, so the DBC can never drift from the codec.

Regenerate with ``python -m protocol.dbc > protocol/kirispoon.dbc``; a test checks that the
committed file equals this rendering and that cantools encodes every message bit for bit as
:func:`protocol.messages.encode_payload` does.
"""
from __future__ import annotations

import enum
import sys

from .can import DEFAULT_NODE_ID, arbitration_id
from .framing import PROTOCOL_VERSION
from .messages import Field, message_types

HOST, BOARD = "HOST", "KIRISPOON"


def _fmt(x: float) -> str:
    return format(float(x), ".10g")


def _signal(f: Field, start: int, receiver: str) -> str:
    signed = "-" if f.kind in ("i16", "f32") else "+"
    lo, hi = f.physical_range()
    return (f' SG_ {f.name} : {start}|{f.bits}@1{signed} ({_fmt(f.scale)},{_fmt(f.offset)}) '
            f'[{_fmt(lo)}|{_fmt(hi)}] "{f.unit}" {receiver}')


def _value_table(frame_id: int, f: Field) -> str | None:
    if f.enum is None:
        return None
    # iterating a flag gives its single bits; a flag's NONE (0) is listed too
    members = {int(m): m.name for m in f.enum}
    if issubclass(f.enum, enum.IntFlag):
        members[0] = "NONE"
    pairs = " ".join(f'{v} "{name}"' for v, name in sorted(members.items()))
    return f"VAL_ {frame_id} {f.name} {pairs} ;"


def _unknown_note(f: Field) -> str:
    """How a field that may be "not known" says so (SPEC: not known is a value)."""
    if not f.unknown:
        return ""
    return "NaN: not known" if f.is_float else f"raw 0x{f.unknown_raw:X}: not known"


def render_dbc(node_id: int = DEFAULT_NODE_ID) -> str:
    """The DBC text for node ``node_id``: every message, signal, unit, range and value table."""
    lines = [f'VERSION "kirispoon protocol {PROTOCOL_VERSION}"', "", "NS_ :", "", "BS_:", "",
             f"BU_: {HOST} {BOARD}", ""]
    comments, values, floats = [], [], []
    for msg_id, cls in sorted(message_types().items()):
        frame_id = arbitration_id(node_id, msg_id)
        sender, receiver = (HOST, BOARD) if cls.IS_COMMAND else (BOARD, HOST)
        lines.append(f"BO_ {frame_id} {cls.__name__}: {cls._STRUCT.size} {sender}")
        start = 0
        for f in cls.FIELDS:
            lines.append(_signal(f, start, receiver))
            if f.is_float:
                floats.append(f"SIG_VALTYPE_ {frame_id} {f.name} : 1;")
            table = _value_table(frame_id, f)
            if table:
                values.append(table)
            doc = "; ".join(filter(None, (f.doc, _unknown_note(f))))
            if doc:
                comments.append(f'CM_ SG_ {frame_id} {f.name} "{doc}";')
            start += f.bits
        lines.append("")
        doc = (cls.__doc__ or "").strip().splitlines()[0].replace('"', "'")
        comments.append(f'CM_ BO_ {frame_id} "{doc}";')
    return "\n".join(lines + comments + [""] + values + [""] + floats) + "\n"


if __name__ == "__main__":
    sys.stdout.write(render_dbc())
