"""The two feedback loops as linear discrete-time models of the plant, and the gains that keep
them stable: where the register ranges of ``current_kp``, ``current_ki``, ``depth_ki`` and
``depth_kd`` come from.

* **Current loop** (``pwm_rate``): the winding ``L di/dt = v - R i`` (the back-EMF and the
  ``R i_ref`` term are fed forward, so only the feedback moves the poles), sampled with a
  zero-order hold; the PI ``v = kp e + ki sum(e) dt``.
* **Depth loop** (``depth_rate``): the reflected mass on the sheet's stiffness and the
  viscous friction, ``m a = K i - k x - c v`` (``K`` = ``force_per_amp``), with the
  encoder's PLL (a critically damped second order at ``pll_bandwidth``) as the measurement
  of pull and speed, sampled with a zero-order hold; the PID ``i = kp e + ki sum(e) dt -
  kd v_est`` (the current loop taken as ideal: its bandwidth is ten times the depth loop's).

A loop is stable when every closed-loop pole lies inside the unit circle. The boundary of a
gain, the others at their factory values, is found by bisection on the spectral radius. Each
register's range keeps :data:`GAIN_MARGIN` (3 dB) from its boundary. The model leaves out
Coulomb friction, the encoder's counts and the current's ADC steps; the detectors' own
windows (a low ``depth_kp`` lags its plan by more than the jam test allows; a high
``depth_kd`` turns the PLL's count noise into current noise) are measured end to end by
:mod:`hil_stubs.reports.register_sweep`, not here.
"""
from __future__ import annotations

import itertools
import math

import numpy as np
import scipy.linalg

from firmware_model.firmware.config import BoardConfig
from firmware_model.firmware.encoder_decoder import EncoderDecoder
from protocol import params as regmap

#: rad/s: the encoder PLL's bandwidth, as the firmware builds it (read off an instance: the
#: compiled build keeps no class-level default)
PLL_BANDWIDTH = EncoderDecoder(BoardConfig()).pll_bandwidth
#: the factor each register's limit keeps from the model's stability boundary (3 dB)
GAIN_MARGIN = math.sqrt(2.0)
#: N/m: the stiffest the sheet's force gets in pull over the paper's sheets at their reach
#: (the depth loop's poles move little with it; both ends are checked)
SHEET_STIFFNESS = (0.0, 1000.0)


def factory(name: str) -> float:
    """The factory value of register ``name``."""
    return float(regmap.BY_NAME[name].default)


def current_radius(kp: float, ki: float, config: BoardConfig | None = None) -> float:
    """Spectral radius of the closed current loop at ``kp`` (V/A) and ``ki`` (V/(A s))."""
    c = config or BoardConfig()
    dt = 1.0 / c.pwm_rate
    a = math.exp(-c.resistance * dt / c.inductance)
    b = (1.0 - a) / c.resistance
    # state (i, -integrator); the reference at 0
    loop = np.array([[a - b * kp, -b], [ki * dt, 1.0]])
    return _radius(loop, integrating=ki != 0.0)


def depth_radius(kp: float, ki: float, kd: float, stiffness: float = 0.0,
                 config: BoardConfig | None = None) -> float:
    """Spectral radius of the closed depth loop at ``kp`` (A/m), ``ki`` (A/(m s)), ``kd``
    (A s/m) on a sheet of ``stiffness`` (N/m)."""
    c = config or BoardConfig()
    dt = 1.0 / c.depth_rate
    m, k_amp, w = c.reflected_mass, c.force_per_amp, PLL_BANDWIDTH
    damping = c.viscous_force_per_speed + c.sheet_viscosity
    # continuous state (x, v, x_est, v_est) driven by the current
    plant = np.array([[0.0, 1.0, 0.0, 0.0],
                      [-stiffness / m, -damping / m, 0.0, 0.0],
                      [2.0 * w, 0.0, -2.0 * w, 1.0],
                      [w * w, 0.0, -w * w, 0.0]])
    drive = np.array([[0.0], [k_amp / m], [0.0], [0.0]])
    held = scipy.linalg.expm(np.block([[plant, drive], [np.zeros((1, 5))]]) * dt)
    ad, bd = held[:4, :4], held[:4, 4:]
    # discrete state (x, v, x_est, v_est, -integrator); i = -kp x_est - kd v_est - (-I)
    gain = np.array([[0.0, 0.0, -kp, -kd, -1.0]])
    top = np.hstack([ad, np.zeros((4, 1))]) + bd @ gain
    loop = np.vstack([top, np.array([[0.0, 0.0, ki * dt, 0.0, 1.0]])])
    return _radius(loop, integrating=ki != 0.0)


def _radius(loop: np.ndarray, integrating: bool) -> float:
    """The largest pole's magnitude; without integral gain the integrator (the last state)
    is a constant, not a pole of the loop."""
    if not integrating:
        loop = loop[:-1, :-1]
    return float(max(abs(np.linalg.eigvals(loop))))


#: the gains of each loop: each register's range is a box whose every corner is stable
LOOPS = {"current": ("current_kp", "current_ki"),
         "depth": ("depth_kp", "depth_ki", "depth_kd")}


def radius(gains: dict[str, float], stiffness: float = 0.0) -> float:
    """The spectral radius of the loop whose gains (register name to value) are ``gains``."""
    if "current_kp" in gains:
        return current_radius(gains["current_kp"], gains["current_ki"])
    return depth_radius(gains["depth_kp"], gains["depth_ki"], gains["depth_kd"], stiffness)


def corners(loop: str, varied: str) -> list[dict[str, float]]:
    """Every corner of ``loop``'s register box over the gains other than ``varied``."""
    others = [n for n in LOOPS[loop] if n != varied]
    ends = [(float(regmap.BY_NAME[n].minimum), float(regmap.BY_NAME[n].maximum))
            for n in others]
    return [dict(zip(others, corner)) for corner in itertools.product(*ends)]


def boundary(name: str, lo: float, hi: float, others: dict[str, float],
             stiffness: float = 0.0) -> float | None:
    """The value of ``name`` in ``[lo, hi]`` where its loop, the other gains at ``others``,
    turns unstable (``lo`` stable, ``hi`` not, or the reverse): bisection to 1e-6
    relative; None if both ends are stable (no boundary there)."""
    def stable(value: float) -> bool:
        return radius({**others, name: value}, stiffness) < 1.0

    stable_lo = stable(lo)
    if stable_lo and stable(hi):
        return None
    if not stable_lo and not stable(hi):
        raise ValueError(f"{name}: unstable at both {lo:g} and {hi:g} ({others})")
    while hi - lo > 1e-6 * max(hi, 1e-9):
        mid = 0.5 * (lo + hi)
        if stable(mid) == stable_lo:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


#: how far past a register's range the search for its boundary goes (a factor)
SEARCH = 100.0


def table() -> list[dict]:
    """Per gain register and end of its range: the model's stability boundary past that end,
    the worst over the corners of the other gains' box and :data:`SHEET_STIFFNESS` (None
    where the loop stays stable out to ``SEARCH`` times the end, or down to 0), and the
    margin between them (a factor; at least :data:`GAIN_MARGIN`)."""
    rows = []
    for loop, names in LOOPS.items():
        for name in names:
            par = regmap.BY_NAME[name]
            for end, limit in (("minimum", float(par.minimum)),
                               ("maximum", float(par.maximum))):
                if end == "minimum" and limit == 0.0:
                    continue  # (a gain cannot go below 0)
                lo, hi = (0.0, limit) if end == "minimum" else (limit, limit * SEARCH)
                edges = [boundary(name, lo, hi, others, k) for others in corners(loop, name)
                         for k in SHEET_STIFFNESS]
                found = [e for e in edges if e is not None]
                if not found:
                    edge, margin = None, math.inf
                elif end == "maximum":
                    edge = min(found)
                    margin = edge / limit
                else:
                    edge = max(found)
                    margin = limit / edge if edge > 0 else math.inf
                rows.append(dict(register=name, end=end, limit=limit, factory=factory(name),
                                 boundary=edge, margin=margin))
    return rows


if __name__ == "__main__":
    print(f"{'register':12s} {'end':8s} {'limit':>10s} {'factory':>10s} {'boundary':>10s} "
          f"{'margin':>7s}")
    for r in table():
        edge = "none" if r["boundary"] is None else f"{r['boundary']:.4g}"
        print(f"{r['register']:12s} {r['end']:8s} {r['limit']:10.4g} {r['factory']:10.4g} "
              f"{edge:>10s} {r['margin']:7.3f}")
