"""Formulas that more than one part evaluates, each defined once.

The board's model of its gear and the plant's gear are the same law, and the per-part path,
the fused cycle and the reduced cycle all evaluate it: each calls the function here, so a
change to a formula is one change, and the fused loops stay bit for bit the parts' (compiled,
a call between the package's modules is a C call; ``tests/test_house.py`` finds an inline
copy of any formula here by its shape).
"""
from __future__ import annotations

import math


def kinetic_friction(coulomb: float, viscous: float, speed: float) -> float:
    """Friction opposing a non-zero ``speed``: ``coulomb`` against its sign plus ``viscous``
    times it, in the units given (N and N per m/s at the string, as the board models its
    gear; N*m and N*m*s/rad at the motor's shaft, as the plant's gear is). Only for a speed
    that is not 0: at rest static friction takes any force inside +-``coulomb``, which each
    caller decides by its own stillness test."""
    return (coulomb if speed > 0.0 else -coulomb) + viscous * speed


def sheet_width(lx0: float, gap0: float, link: float, dx: float) -> float:
    """The sheet's width ``ly`` (m) at pull ``dx`` (m, ``0 <= dx < 2 gap0``): the linkage of
    rest length ``lx0`` with link length ``link`` and ``gap0`` = ``dx_max / 2``
    (:class:`firmware_model.sheet.kirigami.Sheet`'s). Food in the spoon is squeezed by it."""
    return 2.0 * math.sqrt((gap0 - dx * 0.5) * (link + (lx0 + dx) * 0.5))


def sheet_load_terms(lx0: float, ly0: float, gap0: float, link: float, kx: float, ky: float,
                     dx: float) -> tuple[float, float, float]:
    """``(Ft, dFt/ddx, ly)`` of the paper's force model ``Ft = kx dx + ky dy lx/ly`` at pull
    ``dx`` (m, inside the domain, unvalidated): N, N/m and m, for a sheet of rest lengths
    ``lx0, ly0`` (m), stiffnesses ``kx, ky`` (N/m) and linkage ``gap0, link`` (m)."""
    half_lx = (lx0 + dx) * 0.5
    ly = sheet_width(lx0, gap0, link, dx)
    dy = dx * (2.0 * lx0 + dx) / (ly0 + ly)
    r = 2.0 * half_lx / ly
    return (kx * dx + ky * dy * r, kx + ky * (r * r + dy / ly + dy * r * r / ly), ly)


def food_load_terms(force: float, slope: float, lx0: float, dx: float, ly: float,
                    width: float, stiffness: float) -> tuple[float, float]:
    """The sheet's ``force`` (N) and ``slope`` (N/m) at pull ``dx`` (m) with food of
    ``width`` (m) and ``stiffness`` (N/m) squeezed by the sheet's width ``ly`` (m, less than
    ``width``): the squeeze ``stiffness (width - ly)`` reaches the string through the
    linkage's lever ``lx/ly``, and its slope through the lever's own change."""
    r = (lx0 + dx) / ly
    gap = width - ly
    return (force + stiffness * gap * r,
            slope + stiffness * (r * r + gap * (1.0 / ly + r * r / ly)))


def thermal_rise(rise: float, power: float, resistance_thermal: float, time_constant: float,
                 dt: float) -> float:
    """The winding's temperature rise (K) after ``dt`` s of ``power`` (W) from ``rise``: the
    first-order I2t model of thermal resistance ``resistance_thermal`` (K/W) and
    ``time_constant`` (s)."""
    return rise + dt * (power * resistance_thermal - rise) / time_constant


def current_pi(i_cmd: float, i_meas: float, integrator: float, kp: float, k_int: float,
               emf: float, ir: float, vmax: float) -> tuple[float, float]:
    """One PWM period of the current loop: ``(duty, integrator)``. The PI on the error
    ``i_cmd - i_meas`` (A; gain ``kp`` V/A, ``k_int`` V/A per period, the integrator V) plus
    the feedforward of the back-EMF ``emf`` and ``R i`` ``ir`` (V), over the supply
    ``vmax`` (V), the duty clamped to [-1, 1]; the integrator holds while the duty is
    saturated the way the error pushes it (anti-windup)."""
    err = i_cmd - i_meas
    duty = (kp * err + integrator + emf + ir) / vmax
    if -1.0 < duty < 1.0 or (duty >= 1.0) != (err > 0.0):
        integrator += k_int * err
    return (1.0 if duty > 1.0 else (-1.0 if duty < -1.0 else duty)), integrator


def pll_step(pos: float, vel: float, count: int, accel: float, dt: float,
             counts_to_pulley: float, k_pos: float, k_vel: float) -> tuple[float, float]:
    """One PWM period of the encoder's type-2 PLL: ``(pos, vel)`` in counts and counts/s,
    predicted over ``dt`` s with the pulley acceleration ``accel`` (m/s^2, fed forward so
    the speed does not lag a ramp; ``counts_to_pulley`` m per count), then corrected toward
    the extended ``count`` by the gains ``k_pos`` (``2 bw dt``) and ``k_vel``
    (``bw^2 dt``)."""
    pos += dt * vel
    vel += dt * accel / counts_to_pulley
    err = count - pos
    return pos + k_pos * err, vel + k_vel * err


def taut_step(ks: float, cs: float, k_taut: float, s_pred: float, dp: float, h: float,
              g: float, gk: float) -> tuple[float, float, float]:
    """The taut string over a step of ``h`` s: the backward-Euler step of the sheet's pull,
    ``(delta, stretch, tension)`` (m, m, N). ``ks`` (N/m) and ``cs`` (N s/m) the string's
    stiffness and damping, ``k_taut`` (N/m) the sheet's and string's viscosity over ``h``,
    ``s_pred`` (m) the stretch were the sheet not to move, ``dp`` (m) the pulley's travel
    over the step, ``g`` (N) and ``gk`` (N/m) the load and its slope at the pull it starts
    from."""
    delta = (ks * s_pred + cs * dp / h - g) / (gk + k_taut + ks)
    stretch = s_pred - delta
    return delta, stretch, ks * stretch + cs * (dp - delta) / h


def adc_code(current: float, lsb: float, bits: int) -> int:
    """The current sensor's ADC code (``0 .. 2**bits - 1``) for ``current`` (A) on a
    bipolar converter of ``lsb`` A per code with its zero at mid-scale, rounded to the
    nearest code and clamped at the rails."""
    code = int(current / lsb + (1 << (bits - 1)) + 0.5)
    top = (1 << bits) - 1
    return 0 if code < 0 else (top if code > top else code)


def encoder_counter(angle: float, counts_per_rev: int, bits: int) -> int:
    """The quadrature counter (``0 .. 2**bits - 1``) at the motor's ``angle`` (rad):
    ``counts_per_rev`` edges a turn, floored as a counter counts, wrapped at ``bits``."""
    return math.floor(angle * counts_per_rev / (2.0 * math.pi)) & ((1 << bits) - 1)


def shaft_kick(speed: float, torque: float, dt: float, coulomb: float, viscous: float,
               inertia: float) -> float:
    """A shaft's speed (rad/s) after ``dt`` s of ``torque`` (N*m) from ``speed``, on an
    ``inertia`` (kg*m^2) with ``coulomb`` (N*m) and ``viscous`` (N*m*s/rad) friction, with
    stick-slip: a shaft at rest stays there while static friction can hold the torque, and
    friction stops a slowing shaft at 0 instead of reversing it."""
    if speed == 0.0:  # at the zero already
        return _through_zero(speed, torque, dt, coulomb, viscous, inertia)
    new = speed + dt * (torque - kinetic_friction(coulomb, viscous, speed)) / inertia
    if (new > 0.0) != (speed > 0.0):
        return _through_zero(speed, torque, dt, coulomb, viscous, inertia)
    return new


def _through_zero(speed: float, torque: float, dt: float, coulomb: float, viscous: float,
                  inertia: float) -> float:
    """:func:`shaft_kick` for a shaft that reaches 0 within ``dt``: stuck if static friction
    holds ``torque``, else reversed, with friction turned round at the zero (applying the
    old direction's friction for the whole ``dt`` would over-drive the reversal by up to
    ``2 coulomb dt / J``); from rest, friction opposes the torque that breaks it loose."""
    if abs(torque) <= coulomb:
        return 0.0
    to_zero = speed * inertia / (kinetic_friction(coulomb, viscous, speed) - torque)
    return (dt - to_zero) * (torque - math.copysign(coulomb, torque)) / inertia
