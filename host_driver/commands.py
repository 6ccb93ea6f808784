"""The motion commands as pure functions, as moteus's ``make_*`` are: each validates its
arguments (a named :class:`~host_driver.errors.InvalidArgument` for a bad one: wrong type,
NaN, out of range) and builds the message for a sequence number, with no link. A test checks
their bytes with ``protocol.encode``; :class:`host_driver.client.KiriSpoon` sends what they
build, re-sends it after a homing, and waits."""
from __future__ import annotations

import math
import numbers

import protocol as p
from protocol import params as regmap

from .errors import InvalidArgument

#: s: how long a motion call waits for HOLDING when no timeout is passed
DEFAULT_MOTION_TIMEOUT = 3.0


def real(value: object, name: str, unit: str) -> float:
    """``value`` as a finite float; :class:`InvalidArgument` naming ``name`` and its ``unit``
    for anything else (a bool, a string, NaN, infinity)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InvalidArgument(f"{name} must be a real number in {unit}, got "
                              f"{type(value).__name__}")
    v = float(value)
    if not math.isfinite(v):
        raise InvalidArgument(f"{name} must be finite, got {v!r}")
    return v


def motion_speed(speed: object) -> float:
    """A move's speed cap (m/s) as the wire carries it: ``None`` is 0.0, the board's
    ``speed_limit``; otherwise in ``(0, maximum]`` of the register map's ``speed_limit``."""
    if speed is None:
        return 0.0
    v = real(speed, "speed", "m/s")
    top = regmap.lookup("speed_limit").maximum  # the register map's bound on any speed
    if not 0.0 < v <= top:
        raise InvalidArgument(f"speed = {v!r} m/s is outside (0, {top:g}] m/s")
    return v


def motion_timeout(timeout: object) -> float:
    """How long (s, > 0) a motion call waits: ``None`` is :data:`DEFAULT_MOTION_TIMEOUT`."""
    if timeout is None:
        return DEFAULT_MOTION_TIMEOUT
    t = real(timeout, "timeout", "s")
    if t <= 0:
        raise InvalidArgument(f"timeout must be > 0 s, got {t!r}")
    return t


def _within(value: object, name: str, limit: float) -> float:
    """``value`` (m) as a float in ``[0, limit]``; :class:`InvalidArgument` naming ``name``."""
    v = real(value, name, "metres")
    if not 0.0 <= v <= limit:
        raise InvalidArgument(f"{name} = {v!r} m is outside [0, {limit:.6g}] m")
    return v


def make_set_depth(seq: int, depth: object, depth_limit: float,
                   speed: object = None) -> p.SetDepth:
    """``SetDepth`` to ``depth`` (m, ``0 <= depth <= depth_limit``) at ``speed``
    (:func:`motion_speed`)."""
    return p.SetDepth(seq, _within(depth, "depth", depth_limit), motion_speed(speed))


def make_set_displacement(seq: int, dx: object, stroke_limit: float,
                          speed: object = None) -> p.SetDisplacement:
    """``SetDisplacement`` to pull ``dx`` (m, ``0 <= dx <= stroke_limit``) at ``speed``
    (:func:`motion_speed`)."""
    return p.SetDisplacement(seq, _within(dx, "dx", stroke_limit), motion_speed(speed))
