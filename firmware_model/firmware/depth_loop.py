"""Depth loop: target depth -> target pull -> trajectory -> PID + feedforward -> current."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from ..kernels import kinetic_friction
from ..sheet.kirigami import Sheet
from .config import BoardConfig
from .trajectory import Trajectory


@dataclass
class Feedforward:
    """The current the motion needs by the model, from :mod:`firmware_model.sheet.kirigami`.

    ``i_ff = [Ft(x_ref) + c v_ref + m a_ref + F_fric sign(v_ref)] / (force per amp)``: the
    sheet's force at the reference pull (the paper's model in the loop), the sheet's viscous
    term, the reflected rotor inertia and the gear friction. ``enabled`` False drops it, so
    the benefit can be measured (``kirispoon report speed``, feedforward row).
    """

    config: BoardConfig
    sheet: Sheet
    enabled: bool = True
    #: the sheet's force at the pulls asked since the sheet last changed (64 at most), by
    #: pull: a tick asks at three or four pulls (the stretch's, the believed, the
    #: reference's for the impact envelope and the feedforward), the envelope at the pull
    #: the feedforward asked at the tick before, and a held pull the same ones every tick
    _forces: dict = field(default_factory=dict, init=False, repr=False)
    _forces_sheet: Sheet | None = field(default=None, init=False, repr=False)
    _top: float = field(default=0.0, init=False, repr=False)  #: m, the domain's top (clamp)

    def __post_init__(self) -> None:
        # (set here, not by the fields' defaults alone: a compiled dataclass leaves a field
        # with init=False unset)
        self._forces, self._forces_sheet, self._top = {}, None, 0.0

    def sheet_force(self, dx: float) -> float:
        """The sheet's own force (N) at pull ``dx``, clamped into the model's domain."""
        forces = self._forces
        sheet = self.sheet
        if self._forces_sheet is not sheet or len(forces) >= 64:
            forces.clear()
            self._forces_sheet = sheet
            self._top = sheet.model_top
        force = forces.get(dx)
        if force is None:
            top = self._top
            force = forces[dx] = sheet.load_terms(
                0.0 if dx < 0.0 else (top if dx > top else dx))[0]
        return force

    def current(self, x: float, v: float, a: float, with_sheet: bool = True) -> float:
        """The feedforward current (A) at reference pull ``x`` (m), speed ``v`` (m/s) and
        acceleration ``a`` (m/s^2); ``with_sheet`` False leaves the sheet's force out (homing:
        before the home, ``x`` is no pull the model knows). ``enabled`` False drops it all
        in a move, but homing keeps the drive's own terms: the home is read off the reel-in's
        current, and a reel driven by the integrator alone reads 44 um off."""
        if not self.enabled and with_sheet:
            return 0.0
        c = self.config
        fric = kinetic_friction(c.friction_force, c.viscous_force_per_speed, v) \
            if v != 0.0 else 0.0
        sheet_force = self.sheet_force(x) if with_sheet else 0.0
        force = sheet_force + c.sheet_viscosity * v + c.reflected_mass * a + fric
        return force / c.force_per_amp


@dataclass
class DepthLoop:
    """PID on the pull with anti-windup; the output is a current command (A).

    ``kp`` (A/m), ``ki`` (A/(m s)), ``kd`` (A s/m). The loop's natural frequency is
    ``sqrt(kp F / m) / 2 pi`` and its damping ``kd F / (2 sqrt(kp F m))``, with ``F`` the force
    per amp (18 N/A at the string) and ``m`` the reflected mass (1.92 kg,
    :attr:`BoardConfig.reflected_mass`): the factory 600 A/m and 8 A s/m give ~12 Hz and
    damping ~0.5.
    """

    config: BoardConfig
    feedforward: Feedforward
    kp: float = 2000.0
    ki: float = 2.0e4
    kd: float = 30.0
    trajectory: Trajectory = field(default_factory=Trajectory)
    integrator: float = 0.0
    integrator_limit: float = 0.5  #: A

    def set_gains(self, kp: float, ki: float, kd: float) -> None:
        """The PID's gains: ``kp`` A/m, ``ki`` A/(m s), ``kd`` A s/m."""
        self.kp, self.ki, self.kd = kp, ki, kd

    def set_sheet(self, sheet: Sheet) -> None:
        """The sheet model the feedforward takes the sheet's force from."""
        self.feedforward.sheet = sheet

    def reset(self, x: float) -> None:
        self.trajectory.reset(x)
        self.integrator = 0.0

    def set_feedforward(self, enabled: bool, with_sheet: bool = True) -> None:
        """Turn the feedforward on or off without a step in the current command: what the
        feedforward gave at the reference moves into the integrator (or out of it), within
        its limit, as a bumpless transfer does. Dropped at once, a hold's whole sheet force
        left the command in one tick (0.12 A at 2.7 N on sheet A): the sheet back-drove the
        rotor in its static friction while the estimate fell below the model, which the
        string-break test reads as a string gone. ``with_sheet`` as in :meth:`update` (while
        homing the sheet's force is not fed forward, and nothing moves)."""
        feedforward = self.feedforward
        if feedforward.enabled == enabled:
            return
        tr = self.trajectory
        before = feedforward.current(tr.x, tr.v, tr.a, with_sheet)
        feedforward.enabled = enabled
        moved = self.integrator + before - feedforward.current(tr.x, tr.v, tr.a, with_sheet)
        lim = self.integrator_limit
        self.integrator = lim if moved > lim else max(-lim, moved)

    def update(self, dx_meas: float, v_meas: float, i_max: float, i_min: float,
               with_sheet: bool = True, advance: bool = True,
               pull_cap: float = math.inf,
               gains: tuple[float, float, float] | None = None) -> float:
        """One depth-loop period: advance the trajectory, return the current command (A),
        within ``[i_min, i_max]``. ``with_sheet``: the feedforward includes the sheet's force
        (False while homing, on the wound coordinate); ``advance`` False holds the trajectory
        where it is (a move from rest waiting for still counts). ``pull_cap`` (m/s): the
        pulling speed past which the P and I terms push the rotor no further toward a
        reference ahead of it, the damping alone acting: a rotor that fell behind its plan
        (a current limit it could not follow) rejoins it no faster than this. ``gains``:
        ``(kp, ki, kd)`` for this period instead of the loop's own (homing's and the
        calibration sweep's: :data:`.loop_gains.FACTORY_GAINS`)."""
        c = self.config
        kp, ki, kd = (self.kp, self.ki, self.kd) if gains is None else gains
        dt = 1.0 / c.depth_rate
        tr = self.trajectory
        if advance:
            tr.step(dt)
        x, v = tr.x, tr.v
        e = x - dx_meas
        feedforward = self.feedforward
        ff = feedforward.current(x, v, tr.a, with_sheet)
        counts = c.counts_to_pulley
        if v == 0.0 and abs(e) > counts and feedforward.enabled:
            # stopped short (or past) by more than a count: static friction holds the rotor
            # where the P term (0.6 mA per um) cannot move it, so feed the friction forward
            # toward the reference; within a count it drops again, and friction holds there
            ff += math.copysign(c.friction_force, e) / c.force_per_amp
        if e > 0.0 and v_meas > pull_cap:
            # rejoining the plan faster than the cap allows: no push, and no windup
            out = ff + kd * (v - v_meas)
            return i_max if out > i_max else (i_min if out < i_min else out)
        out = ff + kp * e + self.integrator + kd * (v - v_meas)
        if v == 0.0 and abs(e) < counts and ff != 0.0:
            # holding within one count: friction holds, so let the integrator bleed away
            # (50 ms) and the current settle on the model's force instead of anywhere in the
            # +-0.6 N stiction band; the estimate, and a broken string, then read true.
            # (Without the feedforward the integrator is what holds: it stays.)
            self.integrator *= 0.98
        elif i_min < out < i_max or (out >= i_max) != (e > 0.0):
            self.integrator += ki * dt * e
            lim = self.integrator_limit
            self.integrator = lim if self.integrator > lim else max(-lim, self.integrator)
        return i_max if out > i_max else (i_min if out < i_min else out)
