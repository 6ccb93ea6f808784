"""Trajectory limiter: a pull reference that respects speed and acceleration limits."""
from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass
class Trajectory:
    """Second-order limiter at the depth-loop rate.

    Each step the reference speed heads for ``sign(e) * min(v_max, v_brake)`` changing by at
    most ``a dt``, and the position advances by the step's mean speed (``x += (v + v') dt / 2``,
    exact for a constant acceleration). ``v_brake`` is the fastest speed ``u`` this step may
    end on that still stops at the target: what is left after the step, ``|e| - (v + u) dt / 2``
    (``v`` toward the target), must hold the braking distance ``u^2 / (2 a)``, so
    ``u = a (sqrt(dt^2/4 + 2 room / a) - dt/2)`` with ``room = |e| - v dt / 2``. Every move
    therefore ends on a last step of at most ``a dt``: the acceleration never exceeds ``a_max``
    (an earlier rule took the braking distance from before the step and arrived with up to
    24 mm/s left at 0.12 m/s, a 24 m/s^2 snap that threw the rotor 0.1 mm past the target).
    A target moved inside the braking distance is passed and returned to, at ``a_max``;
    :meth:`brake` stops where full deceleration ends instead. ``x``, ``v``, ``a`` are the
    reference pull (m), speed (m/s) and acceleration (m/s^2) handed to the PID and the
    feedforward; ``v_max`` (m/s) and ``a_max`` (m/s^2) the limits.
    """

    x: float = 0.0
    v: float = 0.0
    a: float = 0.0
    target: float = 0.0
    v_max: float = 0.1
    a_max: float = 4.0

    def reset(self, x: float) -> None:
        self.x = self.target = x
        self.v = self.a = 0.0

    def plan(self, target: float, v_max: float, a_max: float) -> None:
        """Head for pull ``target`` (m) within ``v_max`` (m/s) and ``a_max`` (m/s^2)."""
        self.target, self.v_max, self.a_max = target, v_max, a_max

    def limit_speed(self, v_max: float) -> None:
        """The speed limit (m/s) from this step on."""
        self.v_max = v_max

    def limit_accel(self, a_max: float) -> None:
        """The acceleration limit (m/s^2) from this step on."""
        self.a_max = a_max

    def brake(self) -> None:
        """Stop as soon as the acceleration limit allows: the target becomes the point where
        full deceleration from the present speed ends (``v^2 / (2 a)`` on)."""
        v = self.v
        self.target = self.x + math.copysign(v * v / (2.0 * self.a_max), v)

    @property
    def done(self) -> bool:
        return self.x == self.target and self.v == 0.0

    def step(self, dt: float) -> None:
        x, v, target = self.x, self.v, self.target
        e = target - x
        if e == 0.0 and v == 0.0:
            self.a = 0.0
            return
        a_max = self.a_max
        step_dv = a_max * dt
        dist = abs(e)
        v_max = self.v_max
        room = dist - 0.5 * dt * (v if e > 0.0 else -v)  # (the step's own travel at v)
        if room <= 0.0:
            v_brake = 0.0
        else:
            # cruising far from the target the brake speed is well above the limit: skip
            # its square root (the margin keeps the min() the same to the last bit)
            q = 0.25 * dt * dt + 2.0 * room / a_max
            reach = v_max / a_max + 0.5 * dt
            v_brake = v_max if q > 1.01 * reach * reach else a_max * (math.sqrt(q) - 0.5 * dt)
        v_des = math.copysign(min(v_max, v_brake, dist / dt), e)
        dv = v_des - v
        dv = step_dv if dv > step_dv else (-step_dv if dv < -step_dv else dv)
        v_new = v + dv
        x_new = x + 0.5 * (v + v_new) * dt
        if ((target - x_new) * e <= 0.0 and abs(v) <= step_dv * (1.0 + 1e-9)) or \
                (dist < 1e-7 and abs(v_new) < 1e-4):
            x_new, v_new = target, 0.0  # arrived (or would pass, slow enough to stop): snap
        a = (v_new - v) / dt
        # (the feedforward never sees a spike)
        self.a = a_max if a > a_max else (-a_max if a < -a_max else a)
        self.x, self.v = x_new, v_new
