"""The numbers that prose restates from the board's configuration agree with it.

A comment or docstring that quotes a derived constant (the reflected mass, the force per
amp, a count of pull, the gear friction at the string, the string's damping ratio, the
plant's stiffest ``w_n dt``)
goes stale when the configuration changes: the reflected mass was 3.2 kg in two comments
after it became 1.92 kg. Each claim here is a pattern that finds every such quote in the
project's sources, and the value the configuration computes for it.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import pytest

from firmware_model.firmware.config import BoardConfig
from firmware_model.plant.string import String

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("firmware_model", "protocol", "host_driver", "hil_stubs", "benchmarks")
_CONFIG = BoardConfig()
_NUMBER = r"(\d+(?:\.\d+)?(?:e-?\d+)?)"


@dataclass(frozen=True)
class Claim:
    """``pattern`` finds a quote (the group that matched the number, its ``context`` nearby words
    that say what the number is); ``value`` is what the configuration computes, in the
    quote's unit; ``rel`` the relative rounding a quote may carry."""

    name: str
    pattern: str
    value: Callable[[], float]
    rel: float
    context: str = ""


def _stiffest_wn_dt() -> float:
    """The plant's stiffest case: a 1e6 N/m string on the reflected mass, at 10 kHz."""
    return math.sqrt(1e6 / _CONFIG.reflected_mass) / _CONFIG.pwm_rate


def _string_damping_ratio() -> float:
    """The string's damper against its spring and the reflected mass: ``c / (2 sqrt(k m))``."""
    string = String()
    return string.damping / (2.0 * math.sqrt(string.stiffness * _CONFIG.reflected_mass))


CLAIMS = (
    Claim("force per amp", rf"\b{_NUMBER} N/A\b", lambda: _CONFIG.force_per_amp, 0.02),
    Claim("reflected mass", rf"\b{_NUMBER} kg\b", lambda: _CONFIG.reflected_mass, 0.02,
          context=r"reflected|rotor"),
    Claim("pull per count", rf"\bcount \(~?{_NUMBER} ?um\b|\b{_NUMBER} ?um (?:of "
          r"string|encoder steps|count steps)", lambda: _CONFIG.counts_to_pulley * 1e6, 0.01),
    Claim("gear friction at the string", rf"\+-{_NUMBER} N\b",
          lambda: _CONFIG.friction_force, 0.02, context=r"stiction|friction"),
    Claim("string's damping ratio", rf"damping ratio[^~]{{0,40}}~{_NUMBER}\b",
          lambda: _string_damping_ratio(), 0.1),
    Claim("stiffest w_n dt", rf"``w_n dt = {_NUMBER}``", _stiffest_wn_dt, 0.1,
          context=r"stiffest"),
)


def _quotes(claim: Claim) -> list[tuple[str, int, float]]:
    """Every quote of ``claim`` in the sources: file, line and the number quoted."""
    found = []
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            text = path.read_text()
            for m in re.finditer(claim.pattern, text):
                start, end = max(m.start() - 100, 0), m.end() + 60
                window = text[start:end]
                if claim.context and not re.search(claim.context, window):
                    continue
                line = text.count("\n", 0, m.start()) + 1
                number = next(g for g in m.groups() if g is not None)
                found.append((str(path.relative_to(ROOT)), line, float(number)))
    return found


@pytest.mark.parametrize("claim", CLAIMS, ids=lambda c: c.name)
def test_each_quote_of_a_derived_constant_is_the_configurations(claim):
    quotes = _quotes(claim)
    assert quotes, f"no quote of the {claim.name} is left: drop its claim"
    value = claim.value()
    stale = [f"{path}:{line} says {quoted}, the configuration {value:.4g}"
             for path, line, quoted in quotes
             if abs(quoted - value) > claim.rel * abs(value) + 0.05 * 10 ** -_decimals(quoted)]
    assert not stale, "\n".join(stale)


def _decimals(number: float) -> int:
    """The decimals a quoted number was rounded to (1.92 -> 2, 18 -> 0)."""
    text = repr(number).rstrip("0").rstrip(".")
    return len(text.split(".")[1]) if "." in text and "e" not in text else 0


def test_a_stale_quote_fails():
    """The check itself: a quote off by a third is caught."""
    claim = CLAIMS[1]
    value = claim.value()
    assert abs(3.2 - value) > claim.rel * value + 0.05 * 10 ** -_decimals(3.2)
