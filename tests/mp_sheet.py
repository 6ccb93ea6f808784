"""50-digit mpmath reference of the sheet model, for the accuracy tests only."""
from __future__ import annotations

import math

import mpmath as mp

from firmware_model.kirigami import Sheet

mp.mp.dps = 50


def _m(x: float) -> mp.mpf:
    return mp.mpf(float(x))


def width(sheet: Sheet, dx: float) -> mp.mpf:
    """Width with the sheet's float ``L`` and ``c = L - lx0/2`` taken as exact.

    They define the model's domain ``[0, 2c)``; recomputing ``L`` from ``lx0, ly0`` at 50
    digits would move the collapse point by an ulp and leave the last float pulls undefined.
    """
    link, gap0 = _m(sheet.link_length), _m(sheet.dx_max) / 2
    return 2 * mp.sqrt((gap0 - _m(dx) / 2) * (link + (_m(sheet.lx0) + _m(dx)) / 2))


def shape_u(excess: mp.mpf) -> mp.mpf:
    """Root of sinh(u)/u = 1 + excess, with precision raised for tiny excess."""
    if excess == 0:
        return mp.mpf(0)
    if excess < mp.mpf("1e-30"):
        return mp.sqrt(6 * excess) * (1 - 3 * excess / 10)
    extra = max(0, int(-mp.log10(excess)))
    with mp.workdps(60 + extra):
        t = mp.log1p(excess)
        start = mp.sqrt(6 * t) if t < 1 else t + mp.log(2 * t + 2)
        return +mp.findroot(lambda u: mp.log(mp.sinh(u) / u) - t, (start / 2, 2 * start),
                           solver="anderson")


def shrink(sheet: Sheet, dx: float) -> mp.mpf:
    """``dy = ly0 - ly`` in the algebraically identical form that is exact at ``dx = 0``."""
    return _m(dx) * (2 * _m(sheet.lx0) + _m(dx)) / (_m(sheet.ly0) + width(sheet, dx))


def depth(sheet: Sheet, dx: float) -> mp.mpf:
    ly = width(sheet, dx)
    u = shape_u(shrink(sheet, dx) / ly)
    return _m(sheet.ly0) / 2 * mp.tanh(u / 2)


def force(sheet: Sheet, dx: float) -> mp.mpf:
    ly = width(sheet, dx)
    lx = _m(sheet.lx0) + _m(dx)
    return _m(sheet.kx) * _m(dx) + _m(sheet.ky) * shrink(sheet, dx) * lx / ly


def dx_for_depth(sheet: Sheet, z: float) -> mp.mpf:
    ly0 = _m(sheet.ly0)
    u = 2 * mp.atanh(2 * _m(z) / ly0)
    ly = ly0 if u == 0 else ly0 * u / mp.sinh(u)
    link = mp.sqrt((_m(sheet.lx0) / 2) ** 2 + (ly0 / 2) ** 2)
    return 2 * mp.sqrt(link ** 2 - (ly / 2) ** 2) - _m(sheet.lx0)


def rel_error(value: float, ref: mp.mpf) -> float:
    if ref == 0:
        return 0.0 if value == 0 else float("inf")
    return float(abs((mp.mpf(value) - ref) / ref))


def conditioning_bound(fn, sheet: Sheet, dx: float, ulps: int = 16) -> float:
    """Relative change of ``fn`` caused by ``ulps`` ulps of backward error in ``dx``."""
    if dx == 0:
        return 0.0
    ref = fn(sheet, dx)
    other = fn(sheet, max(0.0, dx - ulps * math.ulp(dx)))
    return float(abs((ref - other) / ref)) if ref != 0 else 0.0
