"""The catenary root solve of the paper's eq. ``catenary_length``.

Every ribbon of the sheet shares one shape parameter ``u = d / (2a) >= 0``, the root of

    sinh(u) / u = 1 + e,        e = ly0/ly - 1 >= 0  (the "excess" width ratio).

``e`` is passed rather than the ratio itself so that a flat sheet (``e`` ~ 1e-15) keeps its
digits: ``1 + e`` would round them away.

Three solvers live here, compared by ``hil_stubs/reports/bench_catenary.py``:

* ``chebyshev`` (default): for ``e <= E_SPLIT`` the root is ``u = sqrt(e * P(e))`` with ``P`` a
  Chebyshev fit of ``u^2/e`` (an analytic function of ``e`` whose nearest singularity sits at
  ``e ~ -1.22``), so a flat sheet costs a polynomial and a square root, with no iteration and
  no cancellation. Above ``E_SPLIT`` a Chebyshev fit of ``u - t`` in ``log t``
  (``t = log1p(e)``) gives a start good to ~1e-10 and one Newton step on the log form
  ``u - log(2u) + log1p(-exp(-2u)) = t`` finishes it. The log form never overflows, so
  ``e = 1e12`` and beyond is as accurate as mid-stroke.
* ``newton``: the same log-form equation solved by safeguarded Newton from an asymptotic start,
  iterated until converged. Simple and accurate, slower.
* ``brentq``: scipy's bracketing solver per element, what one would write first.

The fits are built once at import from the exact forward relation (series for small ``u``),
so no table is stored in the source.
"""
from __future__ import annotations

import math
from typing import Callable, Literal

import numpy as np
from numpy.polynomial import chebyshev as _cheb
from scipy.optimize import brentq

#: Split between the polynomial branch and the Newton branch, in ``u`` and in ``e``.
U_SPLIT = 2.0
#: Upper end of the large-branch fit in ``t = log1p(e)``; above it the start is asymptotic.
T_FIT_MAX = 60.0
#: ``(sinh u - u)/u = u^2 * S(u^2)``; ``S`` coefficients ``1/(2k+1)!`` for ``k >= 1``.
_S_COEFFS = tuple(1.0 / math.factorial(2 * k + 1) for k in range(1, 16))

Method = Literal["chebyshev", "newton", "brentq"]
METHODS: tuple[Method, ...] = ("chebyshev", "newton", "brentq")


def sinh_series_ratio(w):
    """``S(w) = (sinh u - u) / u^3`` with ``w = u^2``, by Horner; accurate for ``w <= 4``."""
    acc = _S_COEFFS[-1]
    for c in _S_COEFFS[-2::-1]:
        acc = acc * w + c
    return acc



def _on_float(ufunc: np.ufunc) -> Callable[[float], float]:
    """``ufunc`` taking and giving a Python float."""
    return lambda x: float(ufunc(x))


class _ScalarUfuncs:
    """A :mod:`math`-like namespace for Python floats backed by numpy's ufuncs.

    ``math.tanh`` and ``np.tanh`` differ by up to 3 ulps (``exp`` and ``log1p`` by 1), so a
    scalar path built on :mod:`math` could not agree with the array path. numpy's ufuncs give
    the same bits for a float as for an array element, at ~0.1 us a call.
    """

    sqrt = staticmethod(math.sqrt)  # correctly rounded in both libraries
    exp = staticmethod(_on_float(np.exp))
    log = staticmethod(_on_float(np.log))
    log1p = staticmethod(_on_float(np.log1p))
    expm1 = staticmethod(_on_float(np.expm1))
    tanh = staticmethod(_on_float(np.tanh))
    atanh = staticmethod(_on_float(np.arctanh))


#: The namespace every scalar path uses in place of numpy.
SCALAR = _ScalarUfuncs()


def _piecewise(x, split: float, below: Callable, above: Callable):
    """``below(x, xp)`` where ``x < split``, else ``above(x, xp)``.

    Float in, float out via :data:`SCALAR`; array in, array out via numpy on each subset, so
    neither branch ever sees the other's arguments (no spurious overflow or warnings).
    """
    if isinstance(x, np.ndarray):
        out = np.empty_like(x, dtype=float)
        mask = x < split
        out[mask] = below(x[mask], np)
        out[~mask] = above(x[~mask], np)
        return out
    return below(x, SCALAR) if x < split else above(x, SCALAR)


def excess_of(u):
    """Forward relation ``e(u) = sinh(u)/u - 1`` for ``u >= 0`` (0 at 0)."""
    return _piecewise(u, U_SPLIT, lambda v, xp: v * v * sinh_series_ratio(v * v),
                      lambda v, xp: 0.5 * (xp.exp(v) - xp.exp(-v)) / v - 1.0)


def log_sinhc(u):
    """``log(sinh(u)/u)`` for ``u >= 0``: ``log1p`` of the series below, log form above."""
    return _piecewise(u, U_SPLIT, lambda v, xp: xp.log1p(v * v * sinh_series_ratio(v * v)),
                      lambda v, xp: v - xp.log(2.0 * v) + xp.log1p(-xp.exp(-2.0 * v)))


def coth_minus_inverse(u):
    """``coth(u) - 1/u``, the derivative of :func:`log_sinhc`; series below 0.5."""
    return _piecewise(
        u, 0.5,
        lambda v, xp: v * (1.0 / 3.0 + v * v * (-1.0 / 45.0 + v * v * (
            2.0 / 945.0 + v * v * (-1.0 / 4725.0 + v * v * 2.0 / 93555.0)))),
        lambda v, xp: 1.0 / xp.tanh(v) - 1.0 / v)


def _newton_start(t, xp):
    """Two-regime start: ``u^2 ~ 6t(1 + t/5)`` for small ``t``, ``u ~ t + log(2t + 2)`` above."""
    return _piecewise(t, 1.0, lambda s, xp: (6.0 * s * (1.0 + s / 5.0)) ** 0.5,
                      lambda s, xp: s + xp.log(2.0 * s + 2.0))


def _u_newton(e, rtol: float = 2e-16, max_iter: int = 60):
    """Newton on ``log_sinhc(u) = log1p(e)``, iterated to convergence.

    ``log_sinhc`` is convex and increasing, so after the first step the iterates approach the
    root from above; a step is also never allowed to more than halve ``u`` (the safeguard).
    """
    if isinstance(e, np.ndarray):
        return _u_newton_array(e, rtol, max_iter)
    t = SCALAR.log1p(e)
    if t == 0.0:
        return 0.0
    u = _newton_start(t, SCALAR)
    for _ in range(max_iter):
        new = max(u - (log_sinhc(u) - t) / coth_minus_inverse(u), 0.5 * u)
        converged = abs(new - u) <= rtol * new
        u = new
        if converged:
            break
    return u


def _u_newton_array(e: np.ndarray, rtol: float, max_iter: int) -> np.ndarray:
    """:func:`_u_newton` on an array: each element iterates until it has converged."""
    t = np.log1p(e)
    u = np.zeros_like(t, dtype=float)
    active = t > 0
    u[active] = _newton_start(t[active], np)
    for _ in range(max_iter):
        idx = np.flatnonzero(active)
        if idx.size == 0:
            break
        ua, ta = u[idx], t[idx]
        new = np.maximum(ua - (log_sinhc(ua) - ta) / coth_minus_inverse(ua), 0.5 * ua)
        u[idx] = new
        active[idx[np.abs(new - ua) <= rtol * new]] = False
    return u


#: ``e`` at ``u = U_SPLIT``: the polynomial branch covers ``0 <= e < E_SPLIT``.
E_SPLIT = float(excess_of(U_SPLIT))
T_SPLIT = math.log1p(E_SPLIT)

#: Chebyshev interpolant of ``u^2/e`` on ``e`` in ``[0, E_SPLIT]`` (converged-Newton samples).
#: Its coefficients fall by ~8x per degree (nearest singularity at e ~ -1.22); past degree 17
#: they are below the samples' rounding noise, so more terms would only add noise.
_SMALL = _cheb.Chebyshev.interpolate(lambda e: _u_newton(e) ** 2 / e, 17, domain=[0.0, E_SPLIT])
#: Chebyshev interpolant of ``u - t`` on ``log t`` for ``t`` in ``[T_SPLIT, T_FIT_MAX]``.
_LARGE = _cheb.Chebyshev.interpolate(
    lambda x: _u_newton(np.expm1(np.exp(x))) - np.exp(x), 24,
    domain=[math.log(T_SPLIT), math.log(T_FIT_MAX)])


#: ``u^2/e`` as a polynomial in ``e`` (highest power first). Converted from the Chebyshev
#: interpolant; its coefficients alternate and shrink by ~0.67 per power, so Horner in ``e`` on
#: ``[0, 0.81]`` is as stable as Clenshaw and a third cheaper.
_SMALL_POLY = tuple(float(c) for c in _SMALL.convert(kind=np.polynomial.Polynomial).coef[::-1])
_LARGE_OFF, _LARGE_SCL = (float(v) for v in _LARGE.mapparms())
_LARGE_COEF = tuple(float(c) for c in _LARGE.coef)
_CHUNK = 8192  # elements per pass: keeps every temporary in L1/L2 cache


def _horner(x):
    """``u^2/e`` at ``x = e`` by Horner; for arrays, in place in one buffer."""
    coef = _SMALL_POLY
    if isinstance(x, np.ndarray):
        acc = np.full_like(x, coef[0])
        for c in coef[1:]:
            acc *= x
            acc += c
        return acc
    acc = coef[0]
    for c in coef[1:]:
        acc = acc * x + c
    return acc


def _clenshaw_large(logt):
    """``u - t`` at ``log t`` by Clenshaw's recurrence; for arrays, with three rotating buffers."""
    coef = _LARGE_COEF
    y = _LARGE_OFF + _LARGE_SCL * logt
    y2 = 2.0 * y
    if isinstance(y, np.ndarray):
        b1, b2, tmp = np.zeros_like(y), np.zeros_like(y), np.empty_like(y)
        for c in coef[:0:-1]:
            np.multiply(y2, b1, out=tmp)
            tmp += c
            tmp -= b2
            b1, b2, tmp = tmp, b1, b2
        b1 *= y
        b1 += coef[0]
        b1 -= b2
        return b1
    b1 = b2 = 0.0
    for c in coef[:0:-1]:
        b1, b2 = c + y2 * b1 - b2, b1
    return coef[0] + y * b1 - b2


def _newton_log_form(u, t, xp, steps: int):
    """``steps`` Newton steps on ``u - log(2u) + log1p(-exp(-2u)) = t``."""
    for _ in range(steps):
        q = xp.exp(-2.0 * u)
        h = u - xp.log(2.0 * u) + xp.log1p(-q) - t
        u = u - h / (1.0 - 1.0 / u + 2.0 * q / (1.0 - q))
    return u


def _u_large_branch(e, xp):
    """Fitted start, then one Newton step on the log form (start error ~1e-10 -> ~1e-20).

    Above ``T_FIT_MAX`` (``e > 1e26``, beyond any reachable pull) the asymptotic start and
    four Newton steps are used instead.
    """
    return _piecewise(
        xp.log1p(e), T_FIT_MAX,
        lambda t, xp: _newton_log_form(t + _clenshaw_large(xp.log(t)), t, xp, 1),
        lambda t, xp: _newton_log_form(_newton_start(t, xp), t, xp, 4))


def _u_small_branch(e, xp):
    """``u = sqrt(e * y(e))``: a polynomial and a root, exact to rounding, no iteration."""
    y = _horner(e)
    y *= e
    return xp.sqrt(y)


def _u_chebyshev(e):
    if isinstance(e, np.ndarray) and e.size > _CHUNK:
        flat = e.ravel()
        out = np.empty_like(flat, dtype=float)
        for i in range(0, flat.size, _CHUNK):
            out[i:i + _CHUNK] = _piecewise(flat[i:i + _CHUNK], E_SPLIT, _u_small_branch,
                                           _u_large_branch)
        return out.reshape(e.shape)
    return _piecewise(e, E_SPLIT, _u_small_branch, _u_large_branch)


def _u_brentq(e):
    def one(ei: float) -> float:
        t = math.log1p(ei)
        if t == 0.0:
            return 0.0
        start = _newton_start(t, math)
        return brentq(lambda u: log_sinhc(u) - t, 0.5 * start, 2.0 * start,
                      xtol=1e-17 * start, rtol=1e-15, maxiter=200)

    if isinstance(e, np.ndarray):
        return np.fromiter((one(float(x)) for x in e.ravel()), float, e.size).reshape(e.shape)
    return one(e)


_SOLVERS: dict[str, Callable] = {"chebyshev": _u_chebyshev, "newton": _u_newton,
                                 "brentq": _u_brentq}


def shape_parameter(excess, method: Method = "chebyshev"):
    """Root ``u >= 0`` of ``sinh(u)/u = 1 + excess``; float in, float out, array in, array out.

    ``excess`` must be finite and ``>= 0`` (checked by the caller, :class:`~.kirigami.Sheet`).
    ``method`` picks one of :data:`METHODS`; the default is the fastest one meeting 1e-12
    relative error (see ``hil_stubs/reports/bench_catenary.py``).
    """
    return _SOLVERS[method](excess)
