"""Formulas that more than one part evaluates, each defined once.

The board's model of its gear and the plant's gear are the same law, and the per-part path,
the fused cycle and the reduced cycle all evaluate it: each calls the function here, so a
change to a formula is one change, and the fused loops stay bit for bit the parts' (compiled,
a call between the package's modules is a C call; ``tests/test_house.py`` finds an inline
copy of any formula here by its shape).
"""
from __future__ import annotations


def kinetic_friction(coulomb: float, viscous: float, speed: float) -> float:
    """Friction opposing a non-zero ``speed``: ``coulomb`` against its sign plus ``viscous``
    times it, in the units given (N and N per m/s at the string, as the board models its
    gear; N*m and N*m*s/rad at the motor's shaft, as the plant's gear is). Only for a speed
    that is not 0: at rest static friction takes any force inside +-``coulomb``, which each
    caller decides by its own stillness test."""
    return (coulomb if speed > 0.0 else -coulomb) + viscous * speed
