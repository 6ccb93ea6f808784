"""Trajectory limiter: a pull reference that respects speed and acceleration limits."""
from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass
class Trajectory:
    """Second-order limiter at the depth-loop rate.

    Each step the reference speed heads for ``sign(e) * min(v_max, v_brake(|e|))`` changing
    by at most ``a dt``, where ``v_brake = a dt (sqrt(1/4 + 2|e|/(a dt^2)) - 1/2)`` is the
    fastest speed that still stops in whole steps of ``a dt`` deceleration (the continuous
    ``sqrt(2 a e)`` arrives with speed left over and would end in a braking spike); ``x``, ``v``,
    ``a`` are the reference pull (m), speed (m/s) and acceleration (m/s^2) handed to the PID
    and the feedforward.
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
        # cruising far from the target the brake speed is well above the limit: skip its
        # square root (the margin keeps the min() the same to the last bit)
        reach = v_max / step_dv + 0.5
        if 0.25 + 2.0 * dist / (step_dv * dt) > 1.01 * reach * reach:
            v_des = math.copysign(min(v_max, dist / dt), e)
        else:
            v_brake = step_dv * (math.sqrt(0.25 + 2.0 * dist / (step_dv * dt)) - 0.5)
            v_des = math.copysign(min(v_max, v_brake, dist / dt), e)
        dv = v_des - v
        dv = step_dv if dv > step_dv else (-step_dv if dv < -step_dv else dv)
        v_new = v + dv
        x_new = x + 0.5 * (v + v_new) * dt
        if (target - x_new) * e <= 0.0 or (dist < 1e-7 and abs(v_new) < 1e-4):
            x_new, v_new = target, 0.0  # arrived (or would pass): snap
        a = (v_new - v) / dt
        # (the feedforward never sees a spike)
        self.a = a_max if a > a_max else (-a_max if a < -a_max else a)
        self.x, self.v = x_new, v_new
