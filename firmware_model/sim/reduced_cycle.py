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
  (:meth:`Plant.step_with_current`; :mod:`.reduced_plant` does the same as one call, bit for
  bit). The string's 90 rad/s mode is 0.09 rad a tick.
* **The board's PWM-rate estimators** (encoder PLL, tension low-pass, momentum observer) are
  advanced over the tick by their own recurrences in closed form, with the tick's inputs
  held (the counts ramp from one tick's read to the next).
* **The board's 1 kHz code is the same code**: the link, the broadcasts, the depth loop, the
  detectors, the state machine (:meth:`Firmware.depth_task`).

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

from ..firmware.modes import MODE, STATE, Mode
from ..firmware.current_loop import MIN_SUPPLY
from ..firmware.encoder_decoder import (FROZEN_EMF_RATE, FROZEN_TRIP, EncoderError,
                                        back_emf_speed, pll_net_force)
from ..firmware.tension_observer import PLANNED_STILL_SPEED, STILL_SPEED, momentum_tracks
from ..kernels import adc_code, encoder_counter, kinetic_friction, thermal_rise
from .fused_cycle import THERMAL_MARGIN
from .reduced_plant import plant_tick

if TYPE_CHECKING:  # pragma: no cover
    from ..firmware.axis import Firmware
    from ..plant import Plant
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
        # the speed summed over the tick's readings, sum_{k=1..n} v_k, in the same inputs:
        # the momentum observer takes it (its end samples alone alias a count-rate ripple
        # near 1 kHz into a slow swing: a false contact at 6.4 mm/s)
        s_q, power = _ZERO, _EYE  # S_q = sum_{i<q} M^i
        sums_of_s = [_ZERO]       # sum_{q=1..m} S_q, m = 0..n
        sum_pow = _ZERO           # sum_{k=1..n} M^k
        for _ in range(n):
            s_q = _add(s_q, power)
            power = _mul(power, pll)
            sum_pow = _add(sum_pow, power)
            sums_of_s.append(_add(sums_of_s[-1], s_q))
        self.vsum_state = (sum_pow[2], sum_pow[3])
        self.vsum_count = _apply(sums_of_s[n], (kp, kv))[1]
        self.vsum_accel = _apply(sums_of_s[n], (0.0, dt))[1]
        self.vsum_step_from = tuple(_apply(sums_of_s[n - j + 1], (kp, kv))[1] if 1 <= j <= n
                                    else 0.0 for j in range(n + 2))
        self.filter_keep = (1.0 - dt / fw.observer.tau) ** n
        # the momentum observer, one period: p_k = beta p_(k-1) + dt (u + K m v_(k-1)),
        # r_k = K (m v_k - p_k); with the speeds v_0..v_(n-1) taken at their mean, p_n and
        # sum_k p_k (k = 1..n) are p_0 and (u + K m mean) times these
        beta = 1.0 - fw.momentum.gain * dt
        self.mom_keep = beta ** n
        self.mom_const = dt * sum(beta ** (n - k) for k in range(1, n + 1))
        self.mom_sum_keep = sum(beta ** k for k in range(1, n + 1))
        self.mom_sum_const = dt * sum(beta ** (k - i) for k in range(1, n + 1)
                                      for i in range(1, k + 1))

    @staticmethod
    def key_of(sim: "Simulator") -> tuple:
        fw = sim.firmware
        return (id(fw), fw.current_loop.kp, fw.current_loop.ki, fw.encoder.pll_bandwidth,
                fw.observer.tau, fw.momentum.gain, sim.plant.motor.resistance)


class _Board:
    """What the ticks read of one board and no tick changes: its config's scalars, the
    thresholds its parts test against and the enum members it is compared with, as
    attributes (compiled, an attribute is a load, where another module's global is a
    dictionary lookup)."""

    def __init__(self, fw: "Firmware", plant: "Plant") -> None:
        c, thermal = fw.config, fw.current_loop.thermal
        encoder, sense = plant.encoder, plant.current_sense
        self.cpr, self.enc_bits = encoder.counts_per_rev, encoder.bits
        self.per_rad = encoder.counts_per_rev / _TWO_PI
        self.wrap = (1 << encoder.bits) - 1
        self.lsb, self.adc_bits = sense.lsb, sense.bits
        self.off, self.brake = MODE.OFF, MODE.BRAKE
        self.boot = STATE.BOOT
        self.still, self.planned_still = STILL_SPEED, PLANNED_STILL_SPEED
        self.frozen_emf_rate, self.frozen_trip = FROZEN_EMF_RATE, FROZEN_TRIP
        self.min_supply = MIN_SUPPLY
        #: K: a winding this hot goes to the parts (the foldback or OVERTEMP within reach)
        self.hot_limit = min(thermal.foldback_start, thermal.fault_level) - THERMAL_MARGIN
        self.fold_start = thermal.foldback_start
        self.r_th, self.tau_th = thermal.resistance_thermal, thermal.time_constant
        self.trip = 0.9 * c.overcurrent_trip
        self.decimation = c.decimation
        self.c_res, self.c_ke, self.c2p, self.fpa = (c.resistance, c.ke, c.counts_to_pulley,
                                                     c.force_per_amp)
        self.ffr, self.vfs, self.rm = (c.friction_force, c.viscous_force_per_speed,
                                       c.reflected_mass)
        self.cpr_fw = c.counts_per_motor_rev
        self.k_adc = 2.0 * c.adc_full_scale / (1 << c.adc_bits)


def run(sim: "Simulator", cycles: int,
        on_tick: Callable[["Simulator"], object] | None = None,
        until_sent: bool = False) -> None:
    """Advance ``sim`` by ``cycles`` cycles, a depth tick at a time where the tick is
    routine, through the parts otherwise; ``on_tick(sim)`` after each tick, and the stop
    there, as :meth:`Simulator.step` takes them (``until_sent``).

    A tick: the bridge's closed-loop response to the firmware's command; the shaft, string
    and sheet over the tick; the readings at its end; the PWM-rate estimators over it; then
    the link and the depth task, through their own methods."""
    end = sim.cycle + cycles
    plant = sim.plant
    # the shaft, string and sheet's tick: fused, or the parts' own (the reference)
    step_with_current = plant_tick(plant) if sim.fused else plant.step_with_current
    # readings through the parts' own methods (their seeded noise, a lost encoder's counts)
    sensed = bool(plant.encoder.noise_counts or plant.current_sense.noise
                  or plant.current_sense.offset or plant.encoder.lost)
    fw = sim.firmware
    k, b = _constants(sim), _Board(fw, plant)
    frames = False
    while sim.cycle < end:
        if frames or sim.firmware is not fw:
            # (a new firmware after a reboot or a power cycle; a gain written by a frame)
            frames = False
            fw = sim.firmware
            k, b = _constants(sim), _Board(fw, plant)
        mode = fw.mode
        routine = end - sim.cycle >= k.n and _routine(sim, b)
        if routine and sim.to_board:
            frames = True
            sim.serve_link()
            # (a frame may have rebooted the board in place: BOOT, its parts built anew)
            routine = _routine(sim, b)
            mode = fw.mode
        if routine:
            routine, i_mean, i_end, duty = _bridge_tick(fw, k, b, plant, mode)
        if not routine:  # through the parts, one PWM period
            frames = True  # (it serves the link itself)
            sim.cycle_once()
            if sim.cycle % sim.config.decimation == 0 and sim.ticked(on_tick, until_sent):
                return
            continue
        # --- the shaft, string and sheet over the tick --------------------------------
        angle0 = plant.state.angle
        step_with_current(i_mean, i_end, k.n * k.dt, mode is not b.off)
        sim.cycle += k.n
        _estimators_tick(fw, k, b, plant, mode, i_mean, duty, _readings(plant, b, sensed),
                         angle0, sensed)
        # --- the board's 1 kHz code, through its own methods ----------------------------
        if sim.to_board:
            frames = True
        sim.link_task(True)
        fw.depth_task()  # (due: the tick is aligned to the depth rate)
        if sim.ticked(on_tick, until_sent):
            return


def _constants(sim: "Simulator") -> TickConstants:
    """The board's tick constants, rebuilt when a gain they are raised from changed."""
    if sim.tick_constants is None or sim.tick_constants.key != TickConstants.key_of(sim):
        sim.tick_constants = TickConstants(sim)
    return sim.tick_constants


def _routine(sim: "Simulator", b: _Board) -> bool:
    """The next tick may run in closed form: a powered, booted board at a tick boundary,
    its decoder read, no part error latched, the winding below ``b.hot_limit``."""
    fw = sim.firmware
    cl, enc = fw.current_loop, fw.encoder
    return sim.powered and fw.state is not b.boot and fw.cycle % b.decimation == 0 \
        and enc.last_raw is not None and not cl.errors and not enc.errors \
        and cl.thermal.rise < b.hot_limit


def _bridge_tick(fw: "Firmware", k: TickConstants, b: _Board, plant: "Plant",
                 mode: Mode) -> tuple[bool, float, float, float]:
    """The bridge over the tick, the current loop's closed-loop response to the command:
    ``(routine, i_mean, i_end, duty)``, the mean and the end current (A) and the last
    period's duty; ``routine`` False (nothing changed) when the duty would saturate or the
    overcurrent trip is within reach, for the parts' own ticks. Driving, it leaves the
    current loop's integrator and limit and the winding's rise at the tick's end."""
    s, m, n = plant.state, plant.motor, k.n
    i0 = s.current
    if mode is b.off:
        return True, 0.0, 0.0, 0.0
    if mode is b.brake:  # the winding shorted: the R-L step toward -ke w / R
        i_inf = -m.ke * s.speed / m.resistance
        i_end = i_inf + (i0 - i_inf) * k.decay_n
        total = n * i_inf + (i0 - i_inf) * k.decay_sum  # i_0 .. i_(n-1)
        return True, (2.0 * total - i0 + i_end) / (2 * n), i_end, 0.0
    cl = fw.current_loop
    thermal = cl.thermal
    an0, an1, an2, an3 = k.a_n
    al0, al1, al2, al3 = k.a_last
    sn0, sn1, sn2, sn3 = k.s_n
    sl0, sl1, sl2, sl3 = k.s_last
    limit = fw.current_limit()  # (the parts' drive sets it again if they run)
    rise = thermal.rise
    lim = limit * (1.0 if rise <= b.fold_start else thermal.foldback())
    i_ref = fw.i_ref
    cmd = lim if i_ref > lim else (-lim if i_ref < -lim else i_ref)
    w_est = fw.encoder.vel_est * _TWO_PI / b.cpr_fw
    ff = b.c_ke * w_est + b.c_res * cmd  # the loop's feedforward
    b0 = cmd * k.b_cmd[0] + (b.c_ke * w_est - m.ke * s.speed) * k.b_emf[0]
    b1 = cmd * k.b_cmd[1]
    integ = cl.integrator
    i_end = an0 * i0 + an1 * integ + sn0 * b0 + sn1 * b1
    integ_end = an2 * i0 + an3 * integ + sn2 * b0 + sn3 * b1
    i_last = al0 * i0 + al1 * integ + sl0 * b0 + sl1 * b1
    integ_last = al2 * i0 + al3 * integ + sl2 * b0 + sl3 * b1
    supply = plant.hbridge.supply(i0)
    vmax = supply if supply > b.min_supply else b.min_supply  # (min_supply > 0)
    v_first = cl.kp * (cmd - i0) + integ + ff
    v_last = cl.kp * (cmd - i_last) + integ_last + ff
    trip = b.trip
    if not (-vmax < v_first < vmax and -vmax < v_last < vmax) or \
            not (-trip <= i0 <= trip and -trip <= i_end <= trip and -trip <= cmd <= trip):
        return False, 0.0, 0.0, 0.0  # saturated, or the trip within reach: the parts' ticks
    total = sn0 * i0 + sn1 * integ + k.t_n[0] * b0 + k.t_n[1] * b1
    i_mean = (2.0 * total - i0 + i_end) / (2 * n)
    cl.load_hot(limit=limit, integrator=integ_end, clamped=i_ref > lim or i_ref < -lim)
    thermal.load_hot(rise=thermal_rise(rise, b.c_res * i_mean * i_mean, b.r_th, b.tau_th,
                                       n * k.dt))  # (its update)
    return True, i_mean, i_end, v_last / vmax


def _readings(plant: "Plant", b: _Board, sensed: bool) -> tuple[int, int, float]:
    """The readings at the tick's end, as ``plant.sense()`` takes them: the encoder's
    counter, the current's ADC code and the supply (V)."""
    if sensed:
        readings = plant.sense()
        return readings.encoder, readings.current_adc, readings.supply_voltage
    s = plant.state
    code = adc_code(s.current, b.lsb, b.adc_bits)
    raw = encoder_counter(s.angle, b.cpr, b.enc_bits)
    plant.encoder.counter = raw
    return raw, code, plant.hbridge.supply(s.current)


def _pll_tick(k: TickConstants, pos0: float, vel0: float, count0: float, accel: float,
              delta: int, unread: int, a0: float, a1: float,
              by_edge: bool) -> tuple[float, float, float]:
    """The PLL over the tick in closed form: ``(pos, vel, vsum)`` in counts, counts/s and
    counts/s summed over the tick's readings, from ``(pos0, vel0)`` and the extended count
    ``count0`` with the acceleration ``accel`` (counts/s^2) held. ``delta`` counts came in
    over the tick: at its end (``by_edge`` False: a lost or noisy encoder's counts), or each
    at the first reading after the shaft's travel (linear from ``a0`` to ``a1``, in counts)
    crossed its edge, ``unread`` of them crossed before the tick and shown from its first
    reading."""
    n = k.n
    mn0, mn1, mn2, mn3 = k.pll_n
    pc0, pc1 = k.pll_count
    pa0, pa1 = k.pll_accel
    step_from, vsum_from = k.pll_step_from, k.vsum_step_from
    pos = mn0 * pos0 + mn1 * vel0 + pc0 * count0 + pa0 * accel
    vel = mn2 * pos0 + mn3 * vel0 + pc1 * count0 + pa1 * accel
    vsum = k.vsum_state[0] * pos0 + k.vsum_state[1] * vel0 + k.vsum_count * count0 + \
        k.vsum_accel * accel  # counts/s, summed over the tick's readings
    if not by_edge or delta == 0:
        return (pos + step_from[n][0] * delta, vel + step_from[n][1] * delta,
                vsum + vsum_from[n] * delta)
    span = a1 - a0
    # an edge crossed before the tick and not read yet shows from its first reading: the
    # parts read the counter as a cycle starts, so a tick through the parts leaves unread
    # an edge its last cycle crossed (counted as one this tick's travel crossed, it would
    # fall in the wrong reading and jump the PLL's speed and the momentum observer)
    if unread:
        pos += step_from[1][0] * unread
        vel += step_from[1][1] * unread
        vsum += vsum_from[1] * unread
    crossed = delta - unread
    sign = 1 if crossed > 0 else -1
    first = math.floor(a0) + (1 if crossed > 0 else 0)  # the first edge crossed
    for edge in range(first, first + crossed, sign) if span else ():
        j = math.ceil((edge - a0) / span * n)
        j = 1 if j < 1 else (n if j > n else j)
        pos += sign * step_from[j][0]
        vel += sign * step_from[j][1]
        vsum += sign * vsum_from[j]
    return pos, vel, vsum


def _estimators_tick(fw: "Firmware", k: TickConstants, b: _Board, plant: "Plant", mode: Mode,
                     i_mean: float, duty: float, readings: tuple[int, int, float],
                     angle0: float, sensed: bool) -> None:
    """The board's PWM-rate estimators over the tick, in closed form, their inputs held:
    the encoder's PLL and frozen-count watch, the tension low-pass and the momentum
    observer, from the ``readings`` at the tick's end (counter, ADC code, supply V) and the
    mean current ``i_mean`` (A); the shaft turned from ``angle0`` (rad) to the plant's
    angle."""
    raw, code, supply = readings
    c, enc = fw.config, fw.encoder
    tick_dt = k.n * k.dt
    c2p, rm, cpr_fw = b.c2p, b.rm, b.cpr_fw
    i_meas = (code - fw.current_loop.zero_code) * b.k_adc
    active = mode is not b.off and mode is not b.brake
    vel0 = enc.vel_est
    speed = vel0 * c2p
    # the PLL's acceleration: what the mean current should give against the model's load
    accel = pll_net_force(c, i_mean, fw.model_tension, speed) / rm / c2p \
        if active and fw.homed else 0.0
    last_raw = enc.last_raw
    assert last_raw is not None  # (eligible: the decoder has read the counter)
    delta = (raw - last_raw + 0x8000) % 0x10000 - 0x8000
    # each count edge the shaft's travel (linear over the tick) crossed shows from the
    # first reading after it; a lost or noisy encoder's counts change at the tick's end
    per_rad = b.per_rad
    a0 = angle0 * per_rad
    unread = ((math.floor(a0) & b.wrap) - last_raw + 0x8000) % 0x10000 - 0x8000
    pos, vel, vsum = _pll_tick(k, enc.pos_est, vel0, float(enc.extended_count), accel, delta,
                               unread, a0, plant.state.angle * per_rad, not sensed)
    frozen = enc.frozen_time
    emf_speed = back_emf_speed(c, duty, supply, i_meas) if active else 0.0
    if delta == 0 and abs(emf_speed) * cpr_fw / _TWO_PI > b.frozen_emf_rate:
        frozen += tick_dt
        if frozen > b.frozen_trip:
            enc.errors |= EncoderError.FROZEN
    else:
        frozen = 0.0
    enc.load_hot(extended_count=enc.extended_count + delta, last_raw=raw, pos_est=pos,
                 vel_est=vel, frozen_time=frozen)
    _observers_tick(fw, k, b, momentum_tracks(fw.homed, mode), i_mean, speed,
                    vel * c2p, vsum * c2p)
    fw.load_hot(cycle=fw.cycle + k.n, duty=duty if active else 0.0, supply=supply,
                i_meas=i_meas)


def _observers_tick(fw: "Firmware", k: TickConstants, b: _Board, tracking: bool,
                    i_mean: float, speed: float, v_pull: float, v_total: float) -> None:
    """The tension low-pass, its input held over the tick, and the momentum observer on
    the PLL's speeds summed over it (``tracking``: :func:`.momentum_tracks`): the pull's speed ``speed`` at the tick's start and ``v_pull`` at its end,
    ``v_total`` summed over its readings (m/s)."""
    obs, mom = fw.observer, fw.momentum
    ffr, vfs, rm, fpa, still = b.ffr, b.vfs, b.rm, b.fpa, b.still
    tr = fw.depth_loop.trajectory
    tr_v = tr.v
    v = tr_v if tr_v > b.planned_still or tr_v < -b.planned_still else v_pull
    fric = kinetic_friction(ffr, vfs, v) if v > still or v < -still else 0.0
    raw_t = fpa * i_mean - fric - rm * tr.a
    filtered = raw_t + (obs.filtered - raw_t) * k.filter_keep
    obs.load_hot(tension=filtered if filtered > 0.0 else 0.0, filtered=filtered)
    if tracking and (v_pull > still or v_pull < -still):
        u = fpa * i_mean - kinetic_friction(ffr, vfs, v_pull) - fw.model_tension
        gain = mom.gain
        p0 = mom.momentum if speed > still or speed < -still else rm * speed
        v_before = (v_total + speed - v_pull) / k.n  # the mean of v_0 .. v_(n-1)
        drive = u + gain * rm * v_before
        p_end = k.mom_keep * p0 + k.mom_const * drive
        p_total = k.mom_sum_keep * p0 + k.mom_sum_const * drive
        mom.load_hot(momentum=p_end, residual=gain * (rm * v_pull - p_end),
                     residual_sum=mom.residual_sum + gain * (rm * v_total - p_total))
    else:  # (MomentumObserver.reset)
        mom.load_hot(momentum=rm * v_pull, residual=0.0, residual_sum=mom.residual_sum)
