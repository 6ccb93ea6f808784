"""Forward depth: every catenary root solver, speed against its error versus 50-digit mpmath.

Run ``python -m hil_stubs.reports.bench_catenary`` (or see ``kirispoon report speed``). Prints, per
method, evaluations per second (scalar calls, and vectorised over 1e6 pulls uniform over the
stroke) against the maximum relative depth error on hard cases and a uniform sample.
"""
from __future__ import annotations

import math
import time

import numpy as np

from firmware_model.sheet import catenary
from firmware_model.sheet.kirigami import DEFAULT_SHEET, Sheet


def reference_depth(sheet: Sheet, dx: float):
    import mpmath as mp
    mp.mp.dps = 50
    link, gap0 = mp.mpf(sheet.link_length), mp.mpf(sheet.dx_max) / 2
    x = mp.mpf(dx)
    ly = 2 * mp.sqrt((gap0 - x / 2) * (link + (mp.mpf(sheet.lx0) + x) / 2))
    e = x * (2 * mp.mpf(sheet.lx0) + x) / (mp.mpf(sheet.ly0) + ly) / ly
    if e == 0:
        return mp.mpf(0)
    with mp.workdps(60 + max(0, int(-mp.log10(e)))):
        t = mp.log1p(e)
        start = mp.sqrt(6 * t) if t < 1 else t + mp.log(2 * t + 2)
        u = mp.findroot(lambda v: mp.log(mp.sinh(v) / v) - t, (start / 2, 2 * start),
                        solver="anderson")
        return +(mp.mpf(sheet.ly0) / 2 * mp.tanh(u / 2))


def sample_pulls(sheet: Sheet, n: int = 400) -> np.ndarray:
    top = sheet.dx_max
    hard = [1e-15, 1e-12, 1e-9, 1e-6, top - 1e-9, top - 1e-12, math.nextafter(top, 0.0)]
    return np.concatenate([hard, np.linspace(0.0, top, n + 2)[1:-1]])


def max_error(sheet: Sheet, method: catenary.Method, pulls: np.ndarray, refs: list) -> float:
    import mpmath as mp
    got = sheet.depth(pulls, method=method)
    worst = 0.0
    for g, r in zip(got, refs):
        if r != 0:
            worst = max(worst, float(abs((mp.mpf(float(g)) - r) / r)))
    return worst


def measure(sheet: Sheet = DEFAULT_SHEET, n_vector: int = 1_000_000, n_scalar: int = 20_000,
            n_error: int = 400) -> list[dict]:
    """One row per method: scalar us/call, vectorised evals/s, max relative error."""
    rng = np.random.default_rng(0)
    pulls_vec = rng.uniform(0.0, sheet.dx_max, n_vector)
    pulls_err = sample_pulls(sheet, n_error)
    refs = [reference_depth(sheet, float(x)) for x in pulls_err]
    rows = []
    for method in catenary.METHODS:
        vec_n = n_vector if method != "brentq" else n_vector // 100
        t0 = time.perf_counter()
        sheet.depth(pulls_vec[:vec_n], method=method)
        vec_rate = vec_n / (time.perf_counter() - t0)
        sc = pulls_vec[:n_scalar // (10 if method == "brentq" else 1)].tolist()
        t0 = time.perf_counter()
        for x in sc:
            sheet.depth(x, method=method)
        scalar_us = (time.perf_counter() - t0) / len(sc) * 1e6
        rows.append({"method": method, "scalar_us": scalar_us, "vector_per_s": vec_rate,
                     "max_rel_error": max_error(sheet, method, pulls_err, refs)})
    return rows


def print_table(rows: list[dict]) -> None:
    print(f"{'method':10s} {'scalar us/call':>15s} {'vector Mevals/s':>16s} "
          f"{'max rel error':>14s}")
    for r in rows:
        print(f"{r['method']:10s} {r['scalar_us']:15.2f} {r['vector_per_s'] / 1e6:16.2f} "
              f"{r['max_rel_error']:14.2e}")
    default = next(r for r in rows if r["method"] == "chebyshev")
    fastest_ok = max((r for r in rows if r["max_rel_error"] <= 1e-12),
                     key=lambda r: r["vector_per_s"])
    print(f"default = chebyshev; fastest meeting 1e-12 = {fastest_ok['method']}; "
          f"vector speed-up over brentq "
          f"{default['vector_per_s'] / next(r for r in rows if r['method'] == 'brentq')['vector_per_s']:.0f}x; "
          f"targets: >= 10 M/s vectorised ({default['vector_per_s'] / 1e7:.2f}x), "
          f"<= 3 us scalar ({3.0 / default['scalar_us']:.2f}x)")


if __name__ == "__main__":
    print_table(measure())
