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
        e = self.target - self.x
        if e == 0.0 and self.v == 0.0:
            self.a = 0.0
            return
        step_dv = self.a_max * dt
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
        dv = v_des - self.v
        lim = self.a_max * dt
        dv = lim if dv > lim else (-lim if dv < -lim else dv)
        v_new = self.v + dv
        x_new = self.x + 0.5 * (self.v + v_new) * dt
        if (self.target - x_new) * e <= 0.0 or (abs(e) < 1e-7 and abs(v_new) < 1e-4):
            x_new, v_new = self.target, 0.0  # arrived (or would pass): snap
        a = (v_new - self.v) / dt
        self.a = max(-self.a_max, min(self.a_max, a))  # the feedforward never sees a spike
        self.x, self.v = x_new, v_new
