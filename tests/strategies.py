"""Hypothesis strategies for protocol messages, built from the wire table itself."""
from __future__ import annotations

import enum
import math

import numpy as np
from hypothesis import strategies as st

from protocol.messages import Field, Message, message_types


def field_values(f: Field, unknown: bool = True) -> st.SearchStrategy:
    """Every valid value of ``f``, "not known" (NaN) among them where ``unknown`` and the
    field has it."""
    if f.enum is not None:
        if issubclass(f.enum, enum.IntFlag):
            bits = [m for m in f.enum if int(m)]
            return st.sets(st.sampled_from(bits)).map(
                lambda s: f.enum(sum(int(b) for b in s)))
        return st.sampled_from(list(f.enum))
    values = _known_values(f)
    # (not known is a value: NaN, the one object the decoder returns, so a round trip of a
    # message that holds it compares equal)
    return st.one_of(values, st.just(math.nan)) if f.unknown and unknown else values


def _known_values(f: Field) -> st.SearchStrategy:
    lo, hi = f.physical_range()
    if f.is_float:
        # values exactly representable in float32, so a round trip is exact
        return st.floats(max(lo, -3.0000000054977558e+38), min(hi, 3.0000000054977558e+38),
                         width=32, allow_nan=False)
    if f.is_integer_valued:
        return st.integers(int(lo), int(hi))
    raw_lo = int(np.ceil((lo - f.offset) / f.scale))
    raw_hi = int(np.floor((hi - f.offset) / f.scale))
    return st.integers(raw_lo, raw_hi).map(lambda r: r * f.scale + f.offset)


def messages_of(cls: type[Message], unknown: bool = True) -> st.SearchStrategy:
    return st.builds(cls, *[field_values(f, unknown) for f in cls.FIELDS])


any_message = st.one_of([messages_of(c) for _, c in sorted(message_types().items())])
