"""The reduced-order fidelity: the plant and the board stepped once a depth tick (1 kHz).

A scene that does not need the current loop's 10 kHz dynamics names
``Fidelity(rate="depth")`` and pays for one step a millisecond instead of ten:

* **The current loop** is replaced by its exact closed-loop discrete response. Over a tick
  the command, the limit and the back-EMF are held, so the ten PWM periods of PI, R-L step and
  EMF feedforward are one linear recurrence ``z' = A z + b`` on ``(current, integrator)``;
  its tenth power and sums are taken once, and a tick is a few products. A tick whose duty
  would saturate, or whose current could pass the overcurrent trip, runs the ten periods
  through the parts instead.
* **The shaft, string and sheet** take the plant's own integrators (Störmer-Verlet kicks,
  the implicit string step) with the tick's mean current, ``substeps`` times a tick
  (:meth:`Plant.step_with_current`). The string's 90 rad/s mode is 0.09 rad a tick.
* **The board's PWM-rate estimators** (encoder PLL, tension low-pass, momentum observer) are
  advanced over the tick by their own recurrences in closed form, with the tick's inputs
  held (the counts ramp from one tick's read to the next).
* **The board's 1 kHz code is the same code**: the link, the broadcasts, the depth loop, the
  detectors, the state machine (:meth:`Firmware.depth_task_if_due`).

What it leaves out: the current's ripple and settling inside a tick (the loop settles in
~0.3 ms), the count quantisation the PLL sees inside a tick (the speed ripple the contact
detector averages away), and frames parsed mid-tick (a reply waits for the next tick).
BOOT, power off, a latched part error, a saturated duty and the ticks near an overcurrent or
a hot winding run through the parts at 10 kHz (:meth:`Simulator.cycle_once`).
``kirispoon report speed`` gives its speed and its error against the 10-substep reference.
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING, Callable

from protocol.enums import State

from ..firmware.axis import Mode
from ..firmware.current_loop import MIN_SUPPLY
from ..firmware.encoder_decoder import FROZEN_EMF_RATE, FROZEN_TRIP, EncoderError
from ..firmware.tension_observer import PLANNED_STILL_SPEED, STILL_SPEED
from .fused_cycle import THERMAL_MARGIN

if TYPE_CHECKING:  # pragma: no cover
    from .simulator import Simulator

_TWO_PI = 2.0 * math.pi
Matrix = tuple[float, float, float, float]  #: a 2x2, row by row
Vector = tuple[float, float]


def eligible(sim: "Simulator") -> bool:
    """Whether ``sim``'s plant names the depth rate (and has nothing only the PWM-rate path
    models: backlash, a recorded input log)."""
    plant = sim.plant
    return plant.fidelity.rate == "depth" and not plant.gearbox.backlash \
        and plant.input_log is None


def _mul(a: Matrix, b: Matrix) -> Matrix:
    return (a[0] * b[0] + a[1] * b[2], a[0] * b[1] + a[1] * b[3],
            a[2] * b[0] + a[3] * b[2], a[2] * b[1] + a[3] * b[3])


def _add(a: Matrix, b: Matrix) -> Matrix:
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2], a[3] + b[3])


def _apply(a: Matrix, v: Vector) -> Vector:
    return (a[0] * v[0] + a[1] * v[1], a[2] * v[0] + a[3] * v[1])


_EYE: Matrix = (1.0, 0.0, 0.0, 1.0)
_ZERO: Matrix = (0.0, 0.0, 0.0, 0.0)


def _sums(a: Matrix, n: int) -> tuple[Matrix, Matrix, Matrix, Matrix, Matrix]:
    """``A^n``, ``A^(n-1)``, ``S_k = sum_{j<k} A^j`` for ``k = n`` and ``n - 1``, and
    ``T = sum_{k<n} S_k`` (the sum of the states ``z_0 .. z_{n-1}`` takes ``S z_0 + T b``)."""
    power, s, t = _EYE, _ZERO, _ZERO
    power_before, s_before = _EYE, _ZERO
    for k in range(n):
        t = _add(t, s)
        if k == n - 1:
            power_before, s_before = power, s
        s = _add(s, power)
        power = _mul(power, a)
    return power, power_before, s, s_before, t


class TickConstants:
    """One board's recurrences raised to a depth tick (``n`` PWM periods), from its current
    loop gains, PLL bandwidth and observer gains; rebuilt when any of them changes."""

    def __init__(self, sim: "Simulator"):
        fw, m = sim.firmware, sim.plant.motor
        cl, c = fw.current_loop, fw.config
        self.key = self.key_of(sim)
        self.n = n = c.decimation
        self.dt = dt = 1.0 / c.pwm_rate
        d, r = m.current_decay(dt), m.resistance
        # current loop + R-L step, one period, on z = (current, integrator):
        # i' = d i + (1-d)/R (kp (cmd - i) + I + R cmd + emf error),  I' = I + ki dt (cmd - i)
        a: Matrix = (d - (1.0 - d) * cl.kp / r, (1.0 - d) / r, -cl.ki * dt, 1.0)
        self.a_n, self.a_last, self.s_n, self.s_last, self.t_n = _sums(a, n)
        self.b_cmd: Vector = ((1.0 - d) * (cl.kp + r) / r, cl.ki * dt)
        self.b_emf: Vector = ((1.0 - d) / r, 0.0)
        self.decay_n = d ** n  # a braked winding: the R-L step alone
        self.decay_sum = sum(d ** k for k in range(n))  # sum_{k<n} d^k
        # the PLL, one period, on z = (position, speed) in counts: with the count c and the
        # predicted acceleration q (counts/s^2), z' = M z + g c + h q
        kp, kv = 2.0 * fw.encoder.pll_bandwidth * dt, fw.encoder.pll_bandwidth ** 2 * dt
        pll: Matrix = (1.0 - kp, (1.0 - kp) * dt, -kv, 1.0 - kv * dt)
        self.pll_n, _, pll_s, _, _ = _sums(pll, n)
        self.pll_count = _apply(pll_s, (kp, kv))   # the count held over the tick
        self.pll_accel = _apply(pll_s, (0.0, dt))  # the acceleration held
        # a count that changes at the j-th period's reading (j = 1..n) and holds to the
        # tick's end: sum_{i=j..n} M^(n-i) g, the response at the end
        step_from: list[Vector] = [(0.0, 0.0)] * (n + 2)
        power = _EYE
        for j in range(n, 0, -1):
            gain = _apply(power, (kp, kv))
            step_from[j] = (step_from[j + 1][0] + gain[0], step_from[j + 1][1] + gain[1])
            power = _mul(power, pll)
        self.pll_step_from = tuple(step_from)
        self.filter_keep = (1.0 - dt / fw.observer.tau) ** n
        # the momentum observer, one period: p_k = beta p_(k-1) + dt (u + K m v_(k-1)),
        # r_k = K (m v_k - p_k), with the speed v_j ramping from v_0 to v_n over the tick:
        # p_n and sum_k p_k (k = 1..n) are p_0, (u + K m v_0) and K m (v_n - v_0) times
        # these sums
        beta = 1.0 - fw.momentum.gain * dt
        self.mom_keep = beta ** n
        self.mom_const = dt * sum(beta ** (n - k) for k in range(1, n + 1))
        self.mom_ramp = dt * sum(beta ** (n - k) * (k - 1) / n for k in range(1, n + 1))
        self.mom_sum_keep = sum(beta ** k for k in range(1, n + 1))
        self.mom_sum_const = dt * sum(beta ** (k - i) for k in range(1, n + 1)
                                      for i in range(1, k + 1))
        self.mom_sum_ramp = dt * sum(beta ** (k - i) * (i - 1) / n for k in range(1, n + 1)
                                     for i in range(1, k + 1))

    @staticmethod
    def key_of(sim: "Simulator") -> tuple:
        fw = sim.firmware
        return (id(fw), fw.current_loop.kp, fw.current_loop.ki, fw.encoder.pll_bandwidth,
                fw.observer.tau, fw.momentum.gain, sim.plant.motor.resistance)


def _routine(sim: "Simulator") -> bool:
    """Whether the next tick may run reduced: powered, past BOOT, the firmware at a tick's
    start, no part error latched, the winding well short of its foldback."""
    fw = sim.firmware
    cl = fw.current_loop
    thermal = cl.thermal
    return sim.powered and fw.state is not State.BOOT and fw.cycle % fw.config.decimation == 0 \
        and fw.encoder.last_raw is not None and not cl.errors and not fw.encoder.errors \
        and thermal.rise < min(thermal.foldback_start, thermal.fault_level) - THERMAL_MARGIN


def _drive(sim: "Simulator", k: TickConstants) -> tuple[float, float, float] | None:
    """The bridge over one tick from the firmware's command: ``(mean current, end current,
    last duty)``, with the current loop's integrator and I2t advanced; ``None`` where the
    linear recurrence does not hold (a saturated duty, the overcurrent trip within reach)."""
    fw, plant = sim.firmware, sim.plant
    c, m, s = fw.config, plant.motor, plant.state
    i0 = s.current
    if fw.mode is Mode.OFF:
        return 0.0, 0.0, 0.0
    if fw.mode is Mode.BRAKE:  # the winding shorted: the R-L step toward -ke w / R
        i_inf = -m.ke * s.speed / m.resistance
        i_end = i_inf + (i0 - i_inf) * k.decay_n
        total = k.n * i_inf + (i0 - i_inf) * k.decay_sum  # sum of i_0 .. i_{n-1}
        return (2.0 * total - i0 + i_end) / (2 * k.n), i_end, 0.0
    cl = fw.current_loop
    cl.limit = fw.current_limit()
    lim = cl.limit * cl.thermal.foldback()
    i_ref = fw.i_ref
    cmd = lim if i_ref > lim else (-lim if i_ref < -lim else i_ref)
    w_est = fw.encoder.motor_speed
    ff = c.ke * w_est + c.resistance * cmd  # the loop's feedforward
    emf = ff - c.resistance * cmd - m.ke * s.speed  # what the feedforward misses of the EMF
    b = (cmd * k.b_cmd[0] + emf * k.b_emf[0], cmd * k.b_cmd[1])
    z0 = (i0, cl.integrator)
    an, al, sn, sl, t = k.a_n, k.a_last, k.s_n, k.s_last, k.t_n
    i_end = an[0] * z0[0] + an[1] * z0[1] + sn[0] * b[0] + sn[1] * b[1]
    integ_end = an[2] * z0[0] + an[3] * z0[1] + sn[2] * b[0] + sn[3] * b[1]
    i_last = al[0] * z0[0] + al[1] * z0[1] + sl[0] * b[0] + sl[1] * b[1]
    integ_last = al[2] * z0[0] + al[3] * z0[1] + sl[2] * b[0] + sl[3] * b[1]
    supply = plant.hbridge.supply(i0)
    vmax = supply if supply > MIN_SUPPLY else MIN_SUPPLY
    v_first = cl.kp * (cmd - i0) + cl.integrator + ff
    v_last = cl.kp * (cmd - i_last) + integ_last + ff
    trip = c.overcurrent_trip
    if not (-vmax < v_first < vmax and -vmax < v_last < vmax) or \
            max(abs(i0), abs(i_end), abs(cmd)) > 0.9 * trip:
        return None
    total = sn[0] * z0[0] + sn[1] * z0[1] + t[0] * b[0] + t[1] * b[1]  # sum of i_0 .. i_{n-1}
    mean = (2.0 * total - i0 + i_end) / (2 * k.n)
    cl.clamped = abs(i_ref) > lim
    cl.integrator = integ_end
    cl.thermal.update(c.resistance * mean * mean, k.n * k.dt)
    return mean, i_end, v_last / vmax


def _estimate(sim: "Simulator", k: TickConstants, i_mean: float, duty: float,
              angle0: float) -> None:
    """The firmware's PWM-rate estimators over the tick just stepped (the shaft at
    ``angle0`` rad at its start), in closed form, on the readings at its end: the current ADC, the encoder PLL (with the model's acceleration),
    the frozen-count check, the tension low-pass and the momentum observer."""
    fw, plant = sim.firmware, sim.plant
    c, enc = fw.config, fw.encoder
    readings = plant.sense()
    i_meas = fw.current_loop.adc_to_amps(readings.current_adc)
    tr = fw.depth_loop.trajectory
    active = fw.mode is not Mode.OFF and fw.mode is not Mode.BRAKE
    c2p, fpa, ffr, vfs, rm = (c.counts_to_pulley, c.force_per_amp, c.friction_force,
                              c.viscous_force_per_speed, c.reflected_mass)
    # PLL: the acceleration the mean current should give against the model's load
    speed = enc.vel_est * c2p
    accel = 0.0
    if active and fw.homed:
        net = fpa * i_mean - fw.model_tension
        if abs(speed) > STILL_SPEED:
            net -= math.copysign(ffr, speed) + vfs * speed
        elif abs(net) <= ffr:
            net = 0.0
        else:
            net -= math.copysign(ffr, net)
        accel = net / rm / c2p
    delta = (readings.encoder - enc.last_raw + 0x8000) % 0x10000 - 0x8000
    # the counts the PLL saw over the tick, a reading each PWM period: the shaft's travel,
    # taken as linear over the tick, crosses count edges; each edge shows from the first
    # reading after it. (Whole counts at the tick's end alone would alternate 2 and 3 a
    # tick at 15 mm/s: a ripple the PWM-rate PLL never sees.) A lost or noisy encoder's
    # counts all change at the tick's end
    pos0, vel0 = enc.pos_est, enc.vel_est
    mn, pc, pa = k.pll_n, k.pll_count, k.pll_accel
    count0 = float(enc.count)
    pos = mn[0] * pos0 + mn[1] * vel0 + pc[0] * count0 + pa[0] * accel
    vel = mn[2] * pos0 + mn[3] * vel0 + pc[1] * count0 + pa[1] * accel
    step_from = k.pll_step_from
    encoder = plant.encoder
    if encoder.lost or encoder.noise_counts or delta == 0:
        pos += step_from[k.n][0] * delta
        vel += step_from[k.n][1] * delta
    else:
        per_rad = encoder.counts_per_rev / _TWO_PI
        a0, a1 = angle0 * per_rad, plant.state.angle * per_rad
        sign = 1 if delta > 0 else -1
        first = math.floor(a0) + (1 if delta > 0 else 0)  # the first edge crossed
        span = a1 - a0
        for edge in range(first, first + delta, sign) if span else ():
            j = math.ceil((edge - a0) / span * k.n)
            j = 1 if j < 1 else (k.n if j > k.n else j)
            pos += sign * step_from[j][0]
            vel += sign * step_from[j][1]
    frozen = enc.frozen_time
    emf_speed = (duty * readings.supply_voltage - c.resistance * i_meas) / c.ke if active \
        else 0.0
    if delta == 0 and abs(emf_speed) * c.counts_per_motor_rev / (2.0 * math.pi) > \
            FROZEN_EMF_RATE:
        frozen += k.n * k.dt
        if frozen > FROZEN_TRIP:
            enc.errors |= EncoderError.FROZEN
    else:
        frozen = 0.0
    enc.load_hot(count=enc.count + delta, last_raw=readings.encoder, pos_est=pos,
                 vel_est=vel, frozen_time=frozen)
    v_pull = vel * c2p
    # the tension low-pass, its input held over the tick
    v = tr.v if abs(tr.v) > PLANNED_STILL_SPEED else v_pull
    fric = math.copysign(ffr, v) + vfs * v if abs(v) > STILL_SPEED else 0.0
    raw = fpa * i_mean - fric - rm * tr.a
    filtered = raw + (fw.observer.filtered - raw) * k.filter_keep
    fw.observer.load_hot(tension=filtered if filtered > 0.0 else 0.0, filtered=filtered)
    # the momentum observer, the speed ramping from the tick's start to its end
    mom = fw.momentum
    if fw.homed and fw.mode in (Mode.POSITION, Mode.CLOSING) and abs(v_pull) > STILL_SPEED:
        v_start = vel0 * c2p
        u = fpa * i_mean - (math.copysign(ffr, v_pull) + vfs * v_pull) - fw.model_tension
        gain = mom.gain
        p0 = mom.momentum if abs(v_start) > STILL_SPEED else rm * v_start  # (restarted)
        drive, ramp = u + gain * rm * v_start, gain * rm * (v_pull - v_start)
        p_end = k.mom_keep * p0 + k.mom_const * drive + k.mom_ramp * ramp
        p_total = k.mom_sum_keep * p0 + k.mom_sum_const * drive + k.mom_sum_ramp * ramp
        v_total = k.n * v_start + (v_pull - v_start) * (k.n + 1) * 0.5
        mom.load_hot(momentum=p_end, residual=gain * (rm * v_pull - p_end),
                     residual_sum=mom.residual_sum + gain * (rm * v_total - p_total))
    else:
        mom.reset(v_pull)
    fw.load_hot(cycle=fw.cycle + k.n, duty=duty if active else 0.0,
                supply=readings.supply_voltage, i_meas=i_meas)


def run(sim: "Simulator", cycles: int,
        on_tick: Callable[["Simulator"], object] | None = None) -> None:
    """Advance ``sim`` by ``cycles`` cycles, a depth tick at a time where the tick is
    routine, through the parts otherwise; ``on_tick(sim)`` after each tick, as
    :meth:`Simulator.step` calls it (a true return stops there)."""
    end = sim.cycle + cycles
    decim = sim.config.decimation
    k = sim.tick_constants
    while sim.cycle < end:
        drive = None
        if end - sim.cycle >= decim and _routine(sim):
            if k is None or k.key != TickConstants.key_of(sim):
                k = sim.tick_constants = TickConstants(sim)
            sim.serve_link()
            drive = _drive(sim, k)
        if drive is None:  # through the parts, one PWM period
            sim.cycle_once()
            if on_tick is not None and sim.cycle % decim == 0 and on_tick(sim):
                return
            continue
        i_mean, i_end, duty = drive
        angle0 = sim.plant.state.angle
        sim.plant.step_with_current(i_mean, i_end, k.n * k.dt,
                                    enabled=sim.firmware.mode is not Mode.OFF)
        sim.cycle += k.n
        _estimate(sim, k, i_mean, duty, angle0)
        sim.link_task(True)
        sim.firmware.depth_task_if_due()
        if on_tick is not None and on_tick(sim):
            return
