"""The plant's continuous equations, integrated by ``scipy.integrate.solve_ivp``.

:class:`~.plant.Plant` discretises these; this module integrates them as they stand, to
check that discretisation (``kirispoon report speed``: the reference cross-check and the
"what a user would otherwise write" rows). State ``y = [i, w, theta, dx]``: motor current
(A), shaft speed (rad/s) and angle (rad), sheet pull (m). The firmware's outputs are held
over each cycle (zero-order hold), as the bridge holds a PWM duty.

* ``L di/dt = d V(i) - R i - ke w`` with the bridge on (``V`` sags with ``|i|``); ``i = 0``
  with it open, as :meth:`Plant.step` has it.
* ``J dw/dt = kt i - T r/(N eta) - F(w)``; Coulomb friction is a hybrid mode: the shaft
  sticks where the speed reaches 0 with ``|torque| <= coulomb`` and slips again when the
  torque exceeds it (both found by solve_ivp's events, so no chattering).
* The massless sheet: ``T = ks s + cs (p' - dx') = g(dx) + c dx'`` with stretch
  ``s = p - dx + offset`` while taut, ``T = 0`` and ``dx' = -g/c`` while slack; ``g`` is
  the sheet, its stops and the food (:meth:`Plant.load_force`).
"""
from __future__ import annotations

import math
from typing import Callable

import numpy as np
from scipy.integrate import solve_ivp

from .plant import Plant


class _ModeChange:
    """A :func:`scipy.integrate.solve_ivp` event: ``crossing(t, y)`` through zero in
    ``direction`` (solve_ivp's sign), ending the integration there."""

    terminal = True

    def __init__(self, crossing: Callable[[float, np.ndarray], float], direction: float):
        self.crossing, self.direction = crossing, direction

    def __call__(self, t: float, y: np.ndarray) -> float:
        return self.crossing(t, y)


class ContinuousPlant:
    """The equations of ``plant`` (its parameters, not its state). ``method``, ``rtol`` and
    ``atol`` go to solve_ivp; ``atol`` is per state (A, rad/s, rad, m)."""

    def __init__(self, plant: Plant, method: str = "Radau", rtol: float = 1e-10,
                 atol: tuple[float, float, float, float] = (1e-12, 1e-9, 1e-11, 1e-14)):
        self.plant = plant
        self.method, self.rtol, self.atol = method, rtol, np.asarray(atol)
        self.evaluations = 0  #: right-hand-side calls so far (cost, beside wall time)

    # --- the pieces ------------------------------------------------------------------
    def _sheet(self, w: float, theta: float, dx: float) -> tuple[float, float]:
        """``(tension, dx')`` for the massless sheet at this state."""
        pl = self.plant
        g = pl.load_force(dx if dx > 0.0 else 0.0)[0]
        c = pl.load.viscosity
        if pl.string.broken:
            return 0.0, -g / c
        ks, cs = pl.string.stiffness, pl.string.damping
        ratio, radius = pl.gearbox.ratio, pl.pulley.radius
        stretch = radius * theta / ratio - dx + pl.string_offset
        p_rate = radius * w / ratio
        rate = (ks * stretch + cs * p_rate - g) / (c + cs)
        tension = g + c * rate
        if stretch > 0.0 and tension > 0.0:
            return tension, rate
        return 0.0, -g / c

    def _torque(self, i: float, tension: float) -> float:
        return self.plant.motor.kt * i - tension * self.plant.tension_to_torque

    def _rhs(self, duty: float, enabled: bool, direction: float):
        """The right-hand side in one mode: ``direction`` +-1 slipping, 0 stuck."""
        pl = self.plant
        m = pl.motor
        d = max(-1.0, min(1.0, duty))

        def f(_t: float, y: np.ndarray) -> list[float]:
            self.evaluations += 1
            i, w, theta, dx = y
            tension, dx_rate = self._sheet(w, theta, dx)
            di = (d * pl.hbridge.supply(i) - m.resistance * i - m.ke * w) / m.inductance \
                if enabled else 0.0
            if direction == 0.0:
                return [di, 0.0, 0.0, dx_rate]
            fric = m.coulomb * direction + m.viscous * w
            return [di, (self._torque(i, tension) - fric) / m.inertia, w, dx_rate]
        return f

    def _mode(self, y: np.ndarray) -> float:
        """Slip direction at state ``y``, or 0 for stuck."""
        if y[1] != 0.0:
            return math.copysign(1.0, y[1])
        torque = self._torque(y[0], self._sheet(0.0, y[2], y[3])[0])
        return 0.0 if abs(torque) <= self.plant.motor.coulomb else math.copysign(1.0, torque)

    # --- one cycle ---------------------------------------------------------------------
    def step(self, y: np.ndarray, duty: float, enabled: bool, dt: float) -> np.ndarray:
        """Integrate one cycle of ``dt`` seconds from ``y`` with the bridge held at
        ``duty`` (``enabled`` False: open). Returns the new state."""
        y = np.array(y, dtype=float)
        if not enabled:
            y[0] = 0.0
        t = 0.0
        for _ in range(64):  # mode changes within one cycle: a handful at most
            direction = self._mode(y)
            if direction == 0.0:
                def unstick(_t: float, yy: np.ndarray) -> float:
                    return abs(self._torque(yy[0], self._sheet(0.0, yy[2], yy[3])[0])) \
                        - self.plant.motor.coulomb
                event = _ModeChange(unstick, 1.0)
            else:
                def stops(_t: float, yy: np.ndarray, direction: float = direction) -> float:
                    return yy[1] * direction
                event = _ModeChange(stops, -1.0)
            sol = solve_ivp(self._rhs(duty, enabled, direction), (t, dt), y,
                            method=self.method, rtol=self.rtol, atol=self.atol,
                            events=event)
            y = sol.y[:, -1].copy()
            t = float(sol.t[-1])
            if sol.status != 1 or t >= dt:
                return y
            if direction != 0.0:
                y[1] = 0.0  # the speed reached zero: stick or reverse, decided next pass
            else:
                y[1] = math.copysign(1e-300, self._torque(
                    y[0], self._sheet(0.0, y[2], y[3])[0]))  # breaks loose this way
        raise RuntimeError("more than 64 friction mode changes in one cycle")

    def tension(self, y: np.ndarray) -> float:
        """String tension (N) at state ``y``."""
        return self._sheet(y[1], y[2], y[3])[0]
