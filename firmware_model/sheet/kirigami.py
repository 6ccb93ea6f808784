"""The kirigami sheet: the paper's four-bar boundary, catenary ribbons and tensile force.

Keely, Nemlekar, Losey, "Kiri-Spoon: A Soft Shape-Changing Utensil for Robot-Assisted
Feeding", Sec. 4, as read in ``docs/MODEL.md``. All quantities are SI:

* ``dx``  pull of the slider from rest, metres, ``0 <= dx < dx_max``;
* ``lx = lx0 + dx`` length along the pull, ``ly`` width along the ribbons;
* ``dy = ly0 - ly``; ``lz`` depth of the central (deepest) ribbon, ``0 <= lz < ly0/2``;
* ``Ft = kx*dx + ky*dy*lx/ly`` tensile force, newtons (paper eq. ``tensile_force``).

**The paper's typo.** Eq. ``width`` prints ``ly = sqrt(L^2 - (lx/2)^2)``. That gives
``ly(0) = ly0/2``, contradicting its own rhombus; the consistent form, used here, is
``ly = 2*sqrt(L^2 - (lx/2)^2)``.

**Forms that keep their digits.** The naive formulas cancel at both ends of the stroke:

* ``L - lx/2`` is ``c - dx/2`` with ``c = L - lx0/2 = (ly0/2)^2 / (L + lx0/2)``, so the
  width near collapse costs no difference of nearly equal numbers beyond the input's own;
* ``dy = dx*(2*lx0 + dx) / (ly0 + ly)`` (from ``ly0^2 - ly^2 = lx^2 - lx0^2``), exact in
  relative terms as ``dx -> 0`` where ``ly0 - ly`` would lose every digit;
* the catenary root is solved in the excess ``e = ly0/ly - 1 = dy/ly``, never in ``ly0/ly``
  (see :mod:`firmware_model.sheet.catenary`);
* the closed-form inverse uses ``ly0 - ly = ly0*(sinh u - u)/sinh u`` with a series for
  ``sinh u - u``.

Every function takes a float and returns a float (pure :mod:`math`, a few microseconds), or
takes a numpy array and returns an array of the same shape (vectorised, no Python loop over the
elements). Inputs outside the domain raise :class:`SheetDomainError`, a ``ValueError``, whose
message names the valid range; nothing is clamped.
"""
from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field
from typing import NamedTuple, Union, overload

import numpy as np

from . import catenary
from ..errors import DomainError
from ..kernels import sheet_load_terms

FloatOrArray = Union[float, np.ndarray]
_BLOCK = 8192  #: elements per pass for large arrays: every temporary stays in cache


class SheetDomainError(DomainError):
    """A pull, depth or force outside the sheet model's domain (message names the range)."""


class FitError(DomainError):
    """Data that cannot determine ``kx, ky``: too few points, no pull, mismatched lengths."""


def _as_input(x, name: str, lo: float, hi: float, hi_open: bool = True):
    """Validate ``lo <= x < hi`` (or ``<= hi``); return a float or a float64 array."""
    if isinstance(x, np.ndarray) or isinstance(x, (list, tuple)):
        arr = np.asarray(x, dtype=float)
        bad = ~np.isfinite(arr) | (arr < lo) | ((arr >= hi) if hi_open else (arr > hi))
        if bad.any():
            raise SheetDomainError(_range_message(name, float(arr[bad].flat[0]), lo, hi, hi_open))
        return arr
    if isinstance(x, bool) or not isinstance(x, numbers.Real):
        raise SheetDomainError(f"{name} must be a real number or array, got {type(x).__name__}")
    v = float(x)
    if not (lo <= v and (v < hi if hi_open else v <= hi)):
        raise SheetDomainError(_range_message(name, v, lo, hi, hi_open))
    return v


def _range_message(name: str, value: float, lo: float, hi: float, hi_open: bool) -> str:
    close = ")" if hi_open else "]"
    return f"{name} = {value!r} is outside the valid range [{lo!r}, {hi!r}{close}"


class Geometry(NamedTuple):
    """Everything the model says about one pull; fields in metres, ``force`` in newtons."""

    dx: FloatOrArray
    lx: FloatOrArray
    ly: FloatOrArray
    dy: FloatOrArray
    lz: FloatOrArray
    force: FloatOrArray


@dataclass(frozen=True)
class Sheet:
    """One kirigami sheet, SI units.

    ``thickness`` and ``ribbon_width`` in metres; ``lx0`` (across the ribbons, along the pull)
    and ``ly0`` (along the ribbons) are the full principal axes of the undeformed boundary;
    ``kx, ky`` in N/m are the paper's boundary and ribbon spring constants.
    """

    name: str
    material: str
    thickness: float
    ribbon_width: float
    lx0: float
    ly0: float
    kx: float
    ky: float
    _link: float = field(init=False, repr=False, compare=False)
    _gap0: float = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        for attr in ("thickness", "ribbon_width", "lx0", "ly0"):
            v = getattr(self, attr)
            if not (isinstance(v, numbers.Real) and math.isfinite(v) and float(v) > 0):
                raise SheetDomainError(f"Sheet.{attr} must be finite and > 0, got {v!r}")
        for attr in ("kx", "ky"):
            v = getattr(self, attr)
            if not (isinstance(v, numbers.Real) and math.isfinite(v) and float(v) >= 0):
                raise SheetDomainError(f"Sheet.{attr} must be finite and >= 0, got {v!r}")
        link = math.hypot(self.lx0 / 2.0, self.ly0 / 2.0)
        object.__setattr__(self, "_link", link)
        # c = L - lx0/2 without cancellation
        object.__setattr__(self, "_gap0", (self.ly0 / 2.0) ** 2 / (link + self.lx0 / 2.0))

    # --- limits -------------------------------------------------------------------------
    @property
    def link_length(self) -> float:
        """Four-bar link length ``L = hypot(lx0/2, ly0/2)``, metres."""
        return self._link

    @property
    def dx_max(self) -> float:
        """Stroke limit ``2L - lx0`` (exclusive), metres: the rhombus collapses (``ly = 0``)."""
        return 2.0 * self._gap0

    @property
    def last_pull(self) -> float:
        """The largest pull (m) in the model's domain (``dx_max`` itself is outside it),
        where the depth is still defined."""
        return math.nextafter(self.dx_max, 0.0)

    @property
    def model_top(self) -> float:
        """The largest pull (m) the firmware evaluates the force and the width at: 0.1 %
        short of the stroke's end, where the width goes to 0 and the force without bound
        (the stroke limit is 95 %, so only an estimate out of bounds reaches it)."""
        return self.dx_max * 0.999

    @property
    def depth_max(self) -> float:
        """Depth limit ``ly0/2`` (exclusive), metres, approached as ``dx -> dx_max``."""
        return self.ly0 / 2.0

    # --- forward model ----------------------------------------------------------------
    def _check_dx(self, dx) -> FloatOrArray:
        return _as_input(dx, "dx [m]", 0.0, self.dx_max)

    def _width_dy(self, dx: FloatOrArray, xp) -> tuple[FloatOrArray, FloatOrArray]:
        half_lx = (self.lx0 + dx) / 2.0
        ly = 2.0 * xp.sqrt((self._gap0 - dx / 2.0) * (self._link + half_lx))
        dy = dx * (2.0 * self.lx0 + dx) / (self.ly0 + ly)
        return ly, dy

    @staticmethod
    def _xp(x):
        """numpy for arrays; for floats the ufunc-backed namespace that matches it bit for bit."""
        return np if isinstance(x, np.ndarray) else catenary.SCALAR

    @overload
    def width(self, dx: float) -> float: ...

    @overload
    def width(self, dx: np.ndarray) -> np.ndarray: ...

    def width(self, dx: FloatOrArray) -> FloatOrArray:
        """Width ``ly`` (m) at pull ``dx`` (m), ``0 <= dx < dx_max``."""
        dx = self._check_dx(dx)
        return self._width_dy(dx, self._xp(dx))[0]

    def _depth_from(self, ly, dy, method: catenary.Method, xp) -> FloatOrArray:
        u = catenary.shape_parameter(dy / ly, method)
        return (self.ly0 / 2.0) * xp.tanh(u / 2.0)

    @overload
    def depth(self, dx: float, method: catenary.Method = ...) -> float: ...

    @overload
    def depth(self, dx: np.ndarray, method: catenary.Method = ...) -> np.ndarray: ...

    def depth(self, dx: FloatOrArray, method: catenary.Method = "chebyshev") -> FloatOrArray:
        """Depth ``lz`` (m) of the central ribbon at pull ``dx`` (m); ``0 <= lz < ly0/2``.

        ``method`` picks the catenary root solver (:data:`firmware_model.sheet.catenary.METHODS`).
        Large arrays go through in cache-sized blocks (3x faster at 1e6 points).
        """
        dx = self._check_dx(dx)
        if isinstance(dx, np.ndarray) and dx.size > _BLOCK:
            flat = dx.ravel()
            out = np.empty_like(flat)
            for i in range(0, flat.size, _BLOCK):
                out[i:i + _BLOCK] = self.depth(flat[i:i + _BLOCK], method)
            return out.reshape(dx.shape)
        xp = self._xp(dx)
        ly, dy = self._width_dy(dx, xp)
        return self._depth_from(ly, dy, method, xp)

    def _force_from(self, dx, ly, dy) -> FloatOrArray:
        return self.kx * dx + self.ky * dy * (self.lx0 + dx) / ly

    @overload
    def force(self, dx: float) -> float: ...

    @overload
    def force(self, dx: np.ndarray) -> np.ndarray: ...

    def force(self, dx: FloatOrArray) -> FloatOrArray:
        """Tensile force ``Ft`` (N) needed to hold pull ``dx`` (m); grows without bound."""
        dx = self._check_dx(dx)
        ly, dy = self._width_dy(dx, self._xp(dx))
        return self._force_from(dx, ly, dy)

    @overload
    def force_slope(self, dx: float) -> float: ...

    @overload
    def force_slope(self, dx: np.ndarray) -> np.ndarray: ...

    def force_slope(self, dx: FloatOrArray) -> FloatOrArray:
        """``dFt/ddx`` (N/m) at pull ``dx``: ``kx + ky*(lx^2/ly^2 + dy/ly + dy*lx^2/ly^3)``."""
        dx = self._check_dx(dx)
        ly, dy = self._width_dy(dx, self._xp(dx))
        lx = self.lx0 + dx
        r = lx / ly
        return self.kx + self.ky * (r * r + dy / ly + dy * r * r / ly)

    def load_terms(self, dx: float) -> tuple[float, float, float]:
        """``(Ft, dFt/ddx, ly)`` at a float pull ``0 <= dx < dx_max``, *without* validation.

        The plant and the firmware call this every cycle on pulls they keep inside the
        domain themselves; it costs a third of :meth:`force` plus :meth:`force_slope`. The
        width ``ly`` (m) is what food in the spoon is squeezed by.
        """
        return sheet_load_terms(self.lx0, self.ly0, self._gap0, self._link, self.kx, self.ky,
                                dx)

    def geometry(self, dx: FloatOrArray) -> Geometry:
        """``lx, ly, dy, lz`` and ``Ft`` at once (one validation, one root solve)."""
        dx = self._check_dx(dx)
        xp = self._xp(dx)
        ly, dy = self._width_dy(dx, xp)
        return Geometry(dx, self.lx0 + dx, ly, dy, self._depth_from(ly, dy, "chebyshev", xp),
                        self._force_from(dx, ly, dy))

    # --- ribbons ----------------------------------------------------------------------
    def ribbon_positions(self, count: int | None = None, pitch: float | None = None) -> np.ndarray:
        """Normalised centre positions ``s`` in (-1, 1) of the ribbons across the pull.

        Give ``count`` ribbons, or a ``pitch`` (m) from which ``count = round(lx0/pitch)``;
        by default the pitch is the sheet's ``ribbon_width`` (laser slits are thin).
        """
        if count is None:
            pitch = self.ribbon_width if pitch is None else pitch
            if not (isinstance(pitch, numbers.Real) and math.isfinite(pitch) and pitch > 0):
                raise SheetDomainError(f"pitch must be finite and > 0 m, got {pitch!r}")
            count = max(1, round(self.lx0 / pitch))
        if isinstance(count, bool) or not isinstance(count, numbers.Integral) or count < 1:
            raise SheetDomainError(f"count must be an integer >= 1, got {count!r}")
        return (2.0 * np.arange(count) + 1.0 - count) / count  # exactly symmetric

    def ribbon_depths(self, dx: FloatOrArray, count: int | None = None,
                      pitch: float | None = None) -> np.ndarray:
        """Depth (m) of each ribbon: ``(l/2)*tanh(u/2)`` with rest length ``l = ly0*sqrt(1-s^2)``.

        All ribbons share ``u`` (MODEL.md), so each depth is ``lz*sqrt(1 - s^2)``: proportional
        to the ribbon's rest length. Shape ``(count,)`` for a float ``dx``, ``dx.shape +
        (count,)`` for an array.
        """
        s = self.ribbon_positions(count, pitch)
        lz = self.depth(dx)
        return np.multiply.outer(lz, np.sqrt((1.0 - s) * (1.0 + s)))

    # --- inverses ---------------------------------------------------------------------
    @overload
    def dx_for_depth(self, depth: float) -> float: ...

    @overload
    def dx_for_depth(self, depth: np.ndarray) -> np.ndarray: ...

    def dx_for_depth(self, depth: FloatOrArray) -> FloatOrArray:
        """Pull ``dx`` (m) that gives central depth ``depth`` (m), ``0 <= depth < ly0/2``.

        The exact closed-form inverse (MODEL.md): ``u = 2 atanh(2 lz/ly0)``,
        ``ly = ly0 u / sinh u``, ``dx = (ly0 - ly)(ly0 + ly) / (lx + lx0)`` with
        ``ly0 - ly = ly0 e/(1 + e)``, ``e = sinh(u)/u - 1`` from the series (no cancellation). Depths within a few
        ulps of ``ly0/2`` map to pulls that round onto ``dx_max``; those return the largest
        float below ``dx_max`` (the input is that ill-conditioned, see the tests' bound).
        """
        z = _as_input(depth, "depth [m]", 0.0, self.depth_max)
        xp = self._xp(z)
        u = 2.0 * xp.atanh(2.0 * z / self.ly0)
        excess = catenary.excess_of(u)  # sinh(u)/u - 1, so (ly0 - ly)/ly0 = e/(1 + e)
        shrink = excess / (1.0 + excess)
        ly = self.ly0 * (1.0 - shrink)
        lx = 2.0 * xp.sqrt((self._link - ly / 2.0) * (self._link + ly / 2.0))
        dx = self.ly0 * shrink * (self.ly0 + ly) / (lx + self.lx0)
        top = self.last_pull
        return np.minimum(dx, top) if xp is np else min(dx, top)

    @overload
    def dx_for_force(self, force: float, rtol: float = ...) -> float: ...

    @overload
    def dx_for_force(self, force: np.ndarray, rtol: float = ...) -> np.ndarray: ...

    def dx_for_force(self, force: FloatOrArray, rtol: float = 1e-14) -> FloatOrArray:
        """Pull ``dx`` (m) at which the sheet's own force equals ``force`` (N), ``force >= 0``.

        ``Ft`` is strictly increasing from 0 to infinity, so the root is unique; it is found
        by Newton with a bisection safeguard on a shrinking bracket (vectorised for arrays).
        Used by the firmware to turn a tension estimate into a pull.
        """
        f = _as_input(force, "force [N]", 0.0, math.inf)
        scalar = not isinstance(f, np.ndarray)
        target = np.atleast_1d(np.asarray(f, dtype=float))
        lo = np.zeros_like(target)
        hi = np.full_like(target, self.last_pull)
        x = np.minimum(target / max(self.kx + self.ky * (self.lx0 / self.ly0) ** 2, 1e-300),
                       0.5 * hi)
        for _ in range(200):
            ly, dy = self._width_dy(x, np)
            resid = self._force_from(x, ly, dy) - target
            lo = np.where(resid <= 0, x, lo)
            hi = np.where(resid > 0, x, hi)
            slope = self.force_slope(x)
            step = x - resid / slope
            inside = (step > lo) & (step < hi)
            new = np.where(inside, step, 0.5 * (lo + hi))
            done = np.abs(new - x) <= rtol * np.maximum(new, 1e-300)
            x = new
            if done.all():
                break
        x = np.where(target == 0, 0.0, x)
        return float(x[0]) if scalar else x.reshape(np.shape(f))


#: The paper's five sheets (Table I; geometry from Fig. ``modeling`` caption and Sec. 3).
#: The table's thickness column (A 0.25 mm, B 0.15 mm) is kept; the prose of Sec. 5 calls B
#: "1 mm" and A "2 mm", which contradicts the table and the C row (TPU, 1 mm).
SHEETS: dict[str, Sheet] = {
    s.name: s
    for s in (
        Sheet("A", "PET", 0.25e-3, 2e-3, 47.0e-3, 47.0e-3, 320.02, 54.07),
        Sheet("B", "PET", 0.15e-3, 2e-3, 47.0e-3, 47.0e-3, 76.15, 28.74),
        Sheet("C", "TPU", 1.00e-3, 2e-3, 47.0e-3, 47.0e-3, 76.0, 3.95),
        Sheet("D", "PET", 0.25e-3, 2e-3, 17.8e-3, 26.7e-3, 184.0, 11.17),
        Sheet("E", "PET", 0.25e-3, 1e-3, 17.8e-3, 26.7e-3, 171.78, 9.25),
    )
}
#: The Kiri-Spoon sheet, the default everywhere.
DEFAULT_SHEET = SHEETS["E"]


def _design(sheet: Sheet, dx, force) -> tuple[np.ndarray, np.ndarray]:
    dx_arr = np.asarray(dx, dtype=float)
    f_arr = np.asarray(force, dtype=float)
    if dx_arr.ndim != 1 or f_arr.ndim != 1 or dx_arr.shape != f_arr.shape:
        raise FitError(f"dx and force must be 1-D of equal length, got shapes "
                       f"{dx_arr.shape} and {f_arr.shape}")
    if dx_arr.size < 3:
        raise FitError(f"need at least 3 points to fit kx, ky, got {dx_arr.size}")
    if not np.all(np.isfinite(f_arr)):
        raise FitError("force must be finite")
    dx_arr = np.asarray(sheet._check_dx(dx_arr))
    if not np.any(dx_arr > 0):
        raise FitError("every dx is 0: the data carry no information on kx, ky")
    ly, dy = sheet._width_dy(dx_arr, np)
    a = np.column_stack([dx_arr, dy * (sheet.lx0 + dx_arr) / ly])
    if np.linalg.matrix_rank(a) < 2:
        raise FitError("the pulls do not separate kx from ky (need two distinct non-zero dx)")
    return a, f_arr


def fit_stiffness(sheet: Sheet, dx, force) -> tuple[float, float]:
    """Least-squares ``(kx, ky)`` in N/m from pulls ``dx`` (m) and forces (N), paper Sec. 5.

    Only the sheet's geometry (``lx0, ly0``) is used; its own ``kx, ky`` are ignored.
    """
    a, f = _design(sheet, dx, force)
    k, *_ = np.linalg.lstsq(a, f, rcond=None)
    return float(k[0]), float(k[1])


def loocv_mae(sheet: Sheet, dx, force) -> float:
    """Leave-one-out mean absolute force error (N) of the linear fit, paper Sec. 5.

    Exact for least squares through the hat matrix: the residual of point ``i`` predicted by
    the fit without it is ``r_i / (1 - h_ii)``.
    """
    a, f = _design(sheet, dx, force)
    q, _ = np.linalg.qr(a)
    leverage = np.einsum("ij,ij->i", q, q)
    if np.any(leverage > 1.0 - 1e-9):
        raise FitError("a point alone determines the fit; leaving it out leaves kx, ky "
                       "undetermined (add pulls)")
    k, *_ = np.linalg.lstsq(a, f, rcond=None)
    resid = f - a @ k
    return float(np.mean(np.abs(resid / (1.0 - leverage))))


class SweepFit(NamedTuple):
    """:func:`fit_sweep`'s result: ``kx, ky`` (N/m) with their standard uncertainties
    ``kx_sigma, ky_sigma`` (N/m: the fit's, and half the in and out strokes' disagreement),
    ``offset`` (m: the pull coordinate's zero, where the sheet's force starts), ``zero``
    (N: what the tension read with the string slack), ``friction`` (N: what it read more
    moving in than out, halved), ``residual`` (N, RMS) and ``samples`` (how many were
    taut)."""

    kx: float
    ky: float
    kx_sigma: float
    ky_sigma: float
    offset: float
    zero: float
    friction: float
    residual: float
    samples: int


def _sweep_design(sheet: Sheet, x: np.ndarray, force: np.ndarray,
                  columns: list[np.ndarray], offset: float) -> tuple[np.ndarray, np.ndarray]:
    """The design ``[dx, dy lx/ly, *columns]`` of the samples inside the sheet's domain at
    ``offset`` (slack below it: the sheet's columns 0 there), and their forces."""
    dx = x - offset
    inside = dx < sheet.dx_max
    pull = np.maximum(dx[inside], 0.0)
    ly, dy = sheet._width_dy(pull, np)
    a = np.column_stack([pull, dy * (sheet.lx0 + pull) / ly, *(c[inside] for c in columns)])
    return a, force[inside]


def _sweep_rss(sheet: Sheet, x: np.ndarray, force: np.ndarray, columns: list[np.ndarray],
               offset: float) -> tuple[np.ndarray, float, np.ndarray]:
    a, f = _sweep_design(sheet, x, force, columns, offset)
    k, *_ = np.linalg.lstsq(a, f, rcond=None)
    r = f - a @ k
    return k, float(r @ r), a


def sweep_model(sheet: Sheet, fit: SweepFit, x, direction) -> np.ndarray:
    """The force (N) ``fit`` gives at pulls ``x`` (m, the sweep's coordinate) and
    ``direction`` (+1 in, -1 out); a pull past the sheet's domain gives NaN."""
    xs, d = np.asarray(x, dtype=float), np.asarray(direction, dtype=float)
    out = np.full(xs.shape, np.nan)
    inside = xs - fit.offset < sheet.dx_max
    a, _ = _sweep_design(sheet, xs, np.zeros_like(xs), [d, np.ones_like(d)], fit.offset)
    out[inside] = a @ np.array([fit.kx, fit.ky, fit.friction, fit.zero])
    return out


def fit_sweep(sheet: Sheet, x, force, direction, search: float = 6e-3) -> SweepFit:
    """``kx, ky`` from a sweep in and out: pulls ``x`` (m, on a coordinate whose zero is not
    known: the taut point is fitted, within ``search`` m below the first sample that
    carries force), the tension ``force`` (N) read there and each sample's ``direction``
    (+1 pulling in, -1 paying out). The paper's force model with the sheet's geometry
    (``lx0, ly0``; its own ``kx, ky`` ignored), plus what the reading adds whatever the
    pull: a zero (read with the string slack) and a term that reads more moving in than
    out by the same amount (the gear's Coulomb friction the estimate did not subtract);
    fitted with it, the two strokes' average is what cancels it. Raises
    :class:`FitError` where the data cannot determine ``kx, ky``."""
    xs, f, d = (np.asarray(v, dtype=float) for v in (x, force, direction))
    if not (xs.shape == f.shape == d.shape) or xs.ndim != 1:
        raise FitError("x, force and direction must be 1-D of equal length")
    if not (np.all(np.isfinite(xs)) and np.all(np.isfinite(f))):
        raise FitError("the samples must be finite")
    if not (np.any(d > 0) and np.any(d < 0)):
        raise FitError("a sweep needs samples both pulling in and paying out")
    base = float(np.percentile(f, 5.0))  # (what the reading gives slack, near enough)
    span = float(f.max()) - base
    loaded = f - base > 0.1 * span
    if span <= 0.0 or np.count_nonzero(loaded) < 8:
        raise FitError("the sweep carries no force: nothing pulls back")
    columns = [d, np.ones_like(d)]
    top = float(xs[loaded].min())
    # the zero of the pull: golden-section search of the residual over [top - search, top]
    lo, hi = top - search, top
    g = (math.sqrt(5.0) - 1.0) / 2.0
    a_, b_ = hi - g * (hi - lo), lo + g * (hi - lo)
    fa, fb = (_sweep_rss(sheet, xs, f, columns, o)[1] for o in (a_, b_))
    for _ in range(60):
        if fa <= fb:
            hi, b_, fb = b_, a_, fa
            a_ = hi - g * (hi - lo)
            fa = _sweep_rss(sheet, xs, f, columns, a_)[1]
        else:
            lo, a_, fa = a_, b_, fb
            b_ = lo + g * (hi - lo)
            fb = _sweep_rss(sheet, xs, f, columns, b_)[1]
    offset = (lo + hi) / 2.0
    k, rss, design = _sweep_rss(sheet, xs, f, columns, offset)
    taut = int(np.count_nonzero((xs > offset) & (xs - offset < sheet.dx_max)))
    n = len(design)
    if taut < 8 or np.linalg.matrix_rank(design) < 4:
        raise FitError("the sweep does not separate kx from ky")
    # the fit's own uncertainty, the offset's included (its column the model's slope)
    h = 1e-7
    up = _sweep_design(sheet, xs, f, columns, offset - h)[0] @ k
    down = _sweep_design(sheet, xs, f, columns, offset + h)[0] @ k
    jac = design if len(up) != n or len(down) != n else \
        np.column_stack([design, (up - down) / (2.0 * h)])
    sigma2 = rss / max(n - jac.shape[1], 1)
    cov = sigma2 * np.linalg.pinv(jac.T @ jac)
    # and the strokes' disagreement: each fitted alone at the common zero, with its own
    # reading's zero (the friction one way is a constant)
    strokes = []
    for sign in (1.0, -1.0):
        one = d == sign
        a1, f1 = _sweep_design(sheet, xs[one], f[one], [np.ones(int(one.sum()))], offset)
        if np.count_nonzero(a1[:, 0] > 0.0) >= 4 and np.linalg.matrix_rank(a1) == 3:
            strokes.append(np.linalg.lstsq(a1, f1, rcond=None)[0][:2])
    spread = np.abs(strokes[0] - strokes[1]) / 2.0 if len(strokes) == 2 else np.zeros(2)
    return SweepFit(float(k[0]), float(k[1]),
                    float(math.hypot(math.sqrt(cov[0, 0]), spread[0])),
                    float(math.hypot(math.sqrt(cov[1, 1]), spread[1])), float(offset),
                    float(k[3]), float(k[2]), float(math.sqrt(rss / n)), taut)
