"""The pulley that winds the string."""
from __future__ import annotations

from dataclasses import dataclass


@dataclass
class Pulley:
    """``radius`` 5 mm (MODEL.md): one encoder count (1/4800 rev) is 6.5 um of string."""

    radius: float = 5e-3
