"""The default-fidelity cycle, fused into one loop over local variables.

:meth:`Simulator.cycle_once` steps every part through its own methods: readable, general
(every fidelity), and ~40 Python calls a cycle. This module runs the same cycle for the
plant the scenes choose by default (dynamic electrical, elastic string, no backlash; any
number of plant substeps; ideal sensors, or noisy ones read through their own seeded methods)
as straight-line arithmetic on locals, in segments that end at the next depth-loop tick. It
performs the per-part path's floating-point operations in the same order, so the two agree bit
for bit (``tests/test_fused_cycle.py`` runs every scene both ways); the per-part path is its
reference, and ``kirispoon report speed`` prints both speeds. Each cycle takes its sensor
readings at its start, once: a cycle handed to the parts takes its reading with it.

Whatever is not routine runs through :meth:`Simulator.cycle_once` for that cycle, after the
locals are written back: a frame waiting on the link, BOOT, a latched part error, and any
cycle on which the overcurrent trip, the thermal foldback or the encoder-frozen detector
could act. The periodic broadcasts and the depth-loop task (every 10th cycle) run through
their own methods between the firmware's measurements and its current loop, exactly where
:meth:`Simulator.cycle_once` runs them.
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING, Callable, NamedTuple

from ..firmware.axis import Firmware
from ..firmware.current_loop import MIN_SUPPLY
from ..firmware.encoder_decoder import (FROZEN_EMF_RATE, FROZEN_TRIP, back_emf_speed,
                                        pll_net_force)
from ..firmware.modes import MODE, STATE
from ..firmware.tension_observer import PLANNED_STILL_SPEED, STILL_SPEED, momentum_tracks
from ..kernels import (adc_code, current_pi, encoder_counter, food_load_terms,
                       kinetic_friction, pll_step, shaft_kick, sheet_load_terms, sheet_width,
                       taut_step, thermal_rise)
from ..plant import Plant, SensorReadings

if TYPE_CHECKING:  # pragma: no cover
    from .simulator import Simulator

_TWO_PI = 2.0 * math.pi
#: s of frozen counts past which a cycle goes to the parts: a millisecond short of the
#: encoder's trip, so that the trip itself always runs through its own method
FROZEN_HANDOVER = FROZEN_TRIP - 1e-3
#: K below the thermal foldback (or the OVERTEMP level) past which cycles go to the parts
THERMAL_MARGIN = 0.1


def eligible(sim: "Simulator") -> bool:
    """Whether ``sim``'s plant is one the fused cycle computes exactly."""
    plant = sim.plant
    fid = plant.fidelity
    return (sim.powered and fid.electrical == "dynamic" and fid.string == "elastic"
            and not plant.gearbox.backlash and plant.input_log is None
            and not plant.encoder.lost)


class _PlantLoop:
    """The plant as the fused loop steps it: its parts' constants, read once, and the state
    it carries between write-backs (the winding's current, the shaft, the string, the sheet
    and the food's squeeze), stepped by :meth:`step` as :meth:`Plant.step` steps them."""

    def __init__(self, plant: Plant) -> None:
        self.plant = plant
        self.hb, self.motor, self.load = plant.hbridge, plant.motor, plant.load
        sheet, food, m = plant.load.sheet, plant.food, plant.motor
        self.cpr, self.enc_bits = plant.encoder.counts_per_rev, plant.encoder.bits
        self.lsb, self.adc_bits = plant.current_sense.lsb, plant.current_sense.bits
        self.m_r, self.m_ke, self.m_kt = m.resistance, m.ke, m.kt
        self.coulomb, self.viscous, self.inertia = m.coulomb, m.viscous, m.inertia
        self.decay, self.to_motor = plant.current_decay_factor, plant.tension_to_torque
        self.h = h = plant.substep_dt
        self.half_h = h * 0.5
        self.substeps = plant.fidelity.substeps
        self.ratio, self.radius = plant.gearbox.ratio, plant.pulley.radius
        self.lim_x = plant.load.limit()
        self.ks, self.cs = plant.string.stiffness, plant.string.damping
        self.off = plant.string_offset
        self.intact = not plant.string.broken  # (a broken string is slack at any stretch)
        self.k_taut = (plant.load.viscosity + self.cs) / h
        self.k_slack = plant.load.viscosity / h
        self.lx0, self.ly0, self.kx, self.ky = sheet.lx0, sheet.ly0, sheet.kx, sheet.ky
        self.gap0 = sheet.dx_max * 0.5  # (half of 2 gap0: exactly gap0)
        self.link = sheet.link_length
        self.has_food = food is not None and food.width < sheet.ly0  # (wider: on the sheet)
        self.food_w = food.width if food is not None else 0.0
        self.food_k = food.stiffness if food is not None else 0.0
        # noisy sensors draw from their seeded generators: they are asked through their own
        # methods, once a cycle, in the cycle that uses the reading (as plant.sense() is)
        self.noisy = plant.encoder.noise_counts != 0.0 or plant.current_sense.noise != 0.0 \
            or plant.current_sense.offset != 0.0
        self.current = self.speed = self.angle = self.dx = 0.0
        self.tension = self.squeeze = self.p = 0.0
        self.load_state()

    def load_state(self) -> None:
        """Take the plant's state from its parts (after a cycle they ran)."""
        ph = self.plant.hot()
        self.current, self.speed, self.angle, self.dx = ph.current, ph.speed, ph.angle, ph.dx
        self.tension, self.squeeze, self.p = ph.tension, ph.squeeze, ph.last_pulley_position

    def store(self, counter: int | None) -> None:
        """Write the state back into the parts, by name; ``counter`` None: no reading yet
        (the counter value last sensed otherwise)."""
        plant = self.plant
        plant.load_hot(current=self.current, speed=self.speed, angle=self.angle,
                       output_angle=self.angle / plant.gearbox.ratio, dx=self.dx,
                       tension=self.tension, squeeze=self.squeeze,
                       last_pulley_position=self.p)
        if counter is not None:  # (none read yet in BOOT)
            plant.encoder.load_hot(counter=counter)

    def sense(self) -> tuple[int, int, float]:
        """``plant.sense()``: the encoder's counter, the current's ADC code, the supply (V)."""
        supply = self.hb.supply(self.current)
        if self.noisy:
            return self.plant.encoder.counts(self.angle), \
                self.plant.current_sense.read(self.current), supply
        return (encoder_counter(self.angle, self.cpr, self.enc_bits),
                adc_code(self.current, self.lsb, self.adc_bits), supply)

    def step(self, duty: float, supply: float, enabled: bool) -> None:
        """One cycle of :meth:`Plant.step` at ``duty`` on ``supply`` (V), the bridge
        ``enabled`` or open: per substep, a half kick, the drift (with the R-L step), the
        string and the sheet, a half kick."""
        hb, load = self.hb, self.load
        coulomb, viscous, inertia = self.coulomb, self.viscous, self.inertia
        m_kt, to_motor, half_h, h = self.m_kt, self.to_motor, self.half_h, self.h
        current, speed, angle, dx, tension, squeeze, p = (
            self.current, self.speed, self.angle, self.dx, self.tension, self.squeeze, self.p)
        lim_x, has_food, food_w, food_k = self.lim_x, self.has_food, self.food_w, self.food_k
        lx0, gap0, link = self.lx0, self.gap0, self.link
        for sub in range(self.substeps):
            if sub:  # the bridge's supply under the current the substep starts with
                supply = hb.supply(current)
            if not enabled:
                current = 0.0
            w = speed
            torque = m_kt * current - tension * to_motor
            w_half = shaft_kick(w, torque, half_h, coulomb, viscous, inertia)
            angle += h * w_half
            if enabled:
                i_inf = (duty * supply - self.m_ke * w_half) / self.m_r
                current = i_inf + (current - i_inf) * self.decay
            p_old = p
            p = self.radius * (angle / self.ratio)
            # the load at the old pull: Sheet.load_terms (or the stops), plus the food
            if dx <= lim_x:
                g, gk, ly = sheet_load_terms(lx0, self.ly0, gap0, link, self.kx, self.ky,
                                             dx if dx > 0.0 else 0.0)
            else:
                g, gk, ly = load.static_force(dx)
            touching = has_food and food_w - ly > 0.0
            if touching:
                g, gk = food_load_terms(g, gk, lx0, dx, ly, food_w, food_k)
            delta, stretch, tension = taut_step(self.ks, self.cs, self.k_taut,
                                                p - dx + self.off, p - p_old, h, g, gk)
            dx_old = dx
            taut = self.intact and stretch > 0.0 and tension > 0.0 and dx + delta >= 0.0
            if taut:
                dx += delta
            else:
                dx, tension = self._slack(dx, g, gk, p_old, p)
            if has_food:  # the squeeze at the new pull
                if dx <= lim_x:
                    ly = sheet_width(lx0, gap0, link, dx if dx > 0.0 else 0.0)
                else:
                    ly = load.static_force(dx)[2]
                squeeze = food_k * (food_w - ly) if food_w - ly > 0.0 else 0.0
                if taut and (squeeze > 0.0) != touching:  # food touched or let go meanwhile
                    dx, tension, squeeze = self.plant.contact_step(dx_old, delta, tension,
                                                                   p_old, p, h)
            torque = m_kt * current - tension * to_motor
            speed = shaft_kick(w_half, torque, half_h, coulomb, viscous, inertia)
        self.current, self.speed, self.angle, self.dx = current, speed, angle, dx
        self.tension, self.squeeze, self.p = tension, squeeze, p

    def _slack(self, dx: float, g: float, gk: float, p_old: float,
               p: float) -> tuple[float, float]:
        """The string slack over the substep: ``(dx, tension)``, the sheet relaxing under
        its load ``g`` (N, slope ``gk`` N/m) from pull ``dx``, unless the pulley's travel
        from ``p_old`` to ``p`` (m) drew the string taut within it."""
        new = dx - g / (gk + self.k_slack)
        new = new if new > 0.0 else 0.0
        off = self.off
        if self.intact and p - new + off > 0.0 and p_old - dx + off <= 0.0:  # drawn taut
            return self.plant.taut_onset(dx, g, gk, p_old, p, self.h)
        return new, 0.0


class _BoardLoop:
    """The firmware's PWM-rate work as the fused loop runs it: its constants, the depth
    task's references and settings, and the state it carries between write-backs (the
    decoder, the observers, the current loop, the winding's heat); :meth:`measure` and
    :meth:`drive` do what :meth:`Firmware.measure` and :meth:`Firmware.drive` do."""

    def __init__(self, fw: Firmware) -> None:
        c = fw.config
        self.dt = 1.0 / c.pwm_rate
        self.pwm_rate = c.pwm_rate
        self.k_adc = 2.0 * c.adc_full_scale / (1 << c.adc_bits)
        self.c_res, self.c_ke, self.c2p, self.fpa = (c.resistance, c.ke, c.counts_to_pulley,
                                                     c.force_per_amp)
        self.ff, self.vfs, self.rm = c.friction_force, c.viscous_force_per_speed, \
            c.reflected_mass
        self.cpr_fw, self.oc_trip = c.counts_per_motor_rev, c.overcurrent_trip
        # the parts' thresholds as attributes (compiled, an attribute is a load, where
        # another module's global is a dictionary lookup)
        self.still, self.planned_still = STILL_SPEED, PLANNED_STILL_SPEED
        self.frozen_emf_rate, self.frozen_handover = FROZEN_EMF_RATE, FROZEN_HANDOVER
        self.min_supply = MIN_SUPPLY
        self.config = c
        self.fw = fw
        self.load(fw)

    def load(self, fw: Firmware) -> None:
        """Take the firmware's state, references and settings from its parts."""
        self.fw = fw
        fh, eh = fw.hot(), fw.encoder.hot()
        self.cycle, self.duty_prev, self.supply, self.i_meas = (fh.cycle, fh.duty, fh.supply,
                                                                fh.i_meas)
        self.count, self.last_raw, self.pos, self.vel, self.frozen = (
            eh.extended_count, eh.last_raw, eh.pos_est, eh.vel_est, eh.frozen_time)
        self.lp = fw.observer.hot().filtered
        mh, ch = fw.momentum.hot(), fw.current_loop.hot()
        self.mom, self.res, self.res_sum = mh.momentum, mh.residual, mh.residual_sum
        self.integ, self.clamped = ch.integrator, ch.clamped
        self.rise = fw.current_loop.thermal.hot().rise
        self.take_references()
        st = _settings(fw)
        self.limit, self.kp, self.k_int, self.zero_code, self.rare_rise = (
            st.limit, st.kp, st.k_int, st.zero_code, st.rare_rise)
        self.k_pos, self.k_vel, self.k_lp, self.gain, self.r_th, self.tau_th = (
            st.k_pos, st.k_vel, st.k_filter, st.gain, st.r_th, st.tau_th)
        self.rare = st.rare
        self.limit_set: float | None = None  # (None: the current loop has not run)

    def take_references(self) -> None:
        """The depth task's references, as it left them."""
        refs = _references(self.fw)
        self.active, self.brake, self.mom_on, self.homed = (refs.active, refs.brake,
                                                            refs.momentum_on, refs.homed)
        self.model_t, self.i_ref, self.tr_v, self.tr_a = (refs.model_tension, refs.i_ref,
                                                          refs.v_ref, refs.a_ref)
        self.accel_on = refs.active and refs.homed

    def after_task(self) -> None:
        """After the depth task ran: its references, the current limit (homing drives at its
        own cap), and what it changed of the state (raising a fault, the current loop's
        integrator; the momentum residual's sum, whose mean it took; a grip's hand-over of
        the low-pass estimate)."""
        fw = self.fw
        self.take_references()
        self.limit = fw.current_limit()
        self.integ = fw.current_loop.integrator
        self.res_sum = fw.momentum.residual_sum
        self.lp = fw.observer.filtered

    def settle_momentum(self) -> None:
        """An idle momentum observer tracks the rotor's momentum (set it for the parts)."""
        if not self.mom_on:
            self.mom, self.res = self.rm * (self.vel * self.c2p), 0.0

    def store(self, cycle: int) -> None:
        """Write the state back into the parts' hot records, by name, at ``cycle``."""
        fw = self.fw
        fw.load_hot(cycle=cycle, duty=self.duty_prev, supply=self.supply, i_meas=self.i_meas)
        fw.encoder.load_hot(extended_count=self.count, last_raw=self.last_raw,
                            pos_est=self.pos, vel_est=self.vel, frozen_time=self.frozen)
        lp = self.lp
        fw.observer.load_hot(tension=lp if lp > 0.0 else 0.0, filtered=lp)
        fw.momentum.load_hot(momentum=self.mom, residual=self.res, residual_sum=self.res_sum)
        cl = fw.current_loop
        limit = self.limit_set
        cl.load_hot(limit=cl.limit if limit is None else limit, integrator=self.integ,
                    clamped=self.clamped)
        cl.thermal.load_hot(rise=self.rise)

    def measure(self, raw: int, i_meas: float, supply: float) -> None:
        """:meth:`Firmware.measure` on a routine cycle: the decoder's PLL with the model's
        acceleration, its frozen-count watch, the tension low-pass, the momentum observer."""
        c2p, rm, still = self.c2p, self.rm, self.still
        vel = self.vel
        accel = pll_net_force(self.config, i_meas, self.model_t, vel * c2p) / rm \
            if self.accel_on else 0.0
        last_raw = self.last_raw
        assert last_raw is not None  # (a decoder with no read yet is rare: never here)
        count_step = (raw - last_raw + 0x8000) % 0x10000 - 0x8000
        self.last_raw = raw
        self.count += count_step
        self.pos, vel = pll_step(self.pos, vel, self.count, accel, self.dt, c2p, self.k_pos,
                                 self.k_vel)
        self.vel = vel
        if count_step == 0 and self.active and abs(back_emf_speed(
                self.config, self.duty_prev, supply, i_meas)) * self.cpr_fw / _TWO_PI > \
                self.frozen_emf_rate:
            self.frozen += self.dt  # counts still while the back-EMF says the shaft turns
        else:
            self.frozen = 0.0
        v_pull = vel * c2p
        tr_v = self.tr_v
        planned_still = self.planned_still
        v = tr_v if tr_v > planned_still or tr_v < -planned_still else v_pull
        fric = kinetic_friction(self.ff, self.vfs, v) if v > still or v < -still else 0.0
        self.lp += self.k_lp * (self.fpa * i_meas - fric - rm * self.tr_a - self.lp)
        if self.mom_on:
            if v_pull > still or v_pull < -still:
                fric = kinetic_friction(self.ff, self.vfs, v_pull)
                self.mom += (self.fpa * i_meas - fric - self.model_t + self.res) / self.pwm_rate
                self.res = self.gain * (rm * v_pull - self.mom)
                self.res_sum += self.res
            else:
                self.mom = rm * v_pull
                self.res = 0.0
        self.supply, self.i_meas = supply, i_meas

    def drive(self, i_meas: float, supply: float) -> tuple[float, bool]:
        """:meth:`Firmware.drive`: ``(duty, enabled)``, the current loop's PI and the
        winding's heat while the bridge drives; open (or shorted, braking) otherwise."""
        if not self.active:
            self.duty_prev = 0.0
            return 0.0, self.brake
        limit = self.limit
        self.limit_set = limit
        c_res = self.c_res
        self.rise = thermal_rise(self.rise, c_res * i_meas * i_meas, self.r_th, self.tau_th,
                                 self.dt)
        i_ref = self.i_ref
        self.clamped = i_ref > limit or i_ref < -limit
        i_cmd = limit if i_ref > limit else (-limit if i_ref < -limit else i_ref)
        duty, self.integ = current_pi(i_cmd, i_meas, self.integ, self.kp, self.k_int,
                                      self.c_ke * (self.vel * 2.0 * math.pi / self.cpr_fw),
                                      c_res * i_cmd,
                                      supply if supply > self.min_supply else self.min_supply)
        self.duty_prev = duty
        return duty, True


class _References(NamedTuple):
    """What the depth task hands the PWM work each tick."""

    active: bool           #: the bridge drives (not OFF or BRAKE)
    brake: bool            #: the bridge shorts the winding (BRAKE)
    momentum_on: bool      #: the momentum observer runs (:func:`.momentum_tracks`)
    homed: bool
    model_tension: float   #: N, the sheet model's tension at the believed pull
    i_ref: float           #: A, the current command
    v_ref: float           #: m/s, the trajectory's speed
    a_ref: float           #: m/s^2, the trajectory's acceleration


def _references(fw: Firmware) -> _References:
    mode = fw.mode
    tr = fw.depth_loop.trajectory
    active = not (mode is MODE.OFF or mode is MODE.BRAKE)
    homed = fw.homed
    # (positional: built every tick, in the fields' order just above)
    return _References(active, mode is MODE.BRAKE,
                       momentum_tracks(homed, mode), homed,
                       fw.model_tension, fw.i_ref, tr.v, tr.a)


class _Settings(NamedTuple):
    """What only a frame (a parameter, a reboot) or a non-routine cycle changes."""

    limit: float       #: A, the current limit in force
    kp: float          #: V/A
    k_int: float       #: V/A per cycle: ``ki dt``
    zero_code: float   #: the ADC's zero
    rare_rise: float   #: K: a winding this hot goes to the parts (foldback, OVERTEMP near)
    k_pos: float       #: the PLL's position gain per cycle: ``2 bw dt``
    k_vel: float       #: the PLL's speed gain per cycle: ``bw^2 dt``
    k_filter: float    #: the tension filter's gain per cycle: ``dt / tau``
    gain: float        #: 1/s, the momentum observer's
    r_th: float        #: K/W
    tau_th: float      #: s
    rare: bool         #: the next cycle is not routine (BOOT, a latched part error, no read)


def _settings(fw: Firmware) -> _Settings:
    cl = fw.current_loop
    thermal = cl.thermal
    dt = 1.0 / fw.config.pwm_rate
    bw = fw.encoder.pll_bandwidth
    return _Settings(
        limit=fw.current_limit(), kp=cl.kp, k_int=cl.ki * dt, zero_code=cl.zero_code,
        rare_rise=min(thermal.foldback_start, thermal.fault_level) - THERMAL_MARGIN,
        k_pos=2.0 * bw * dt, k_vel=bw ** 2 * dt, k_filter=dt / fw.observer.tau,
        gain=fw.momentum.gain, r_th=thermal.resistance_thermal, tau_th=thermal.time_constant,
        rare=fw.state is STATE.BOOT or bool(cl.errors) or bool(fw.encoder.errors)
        or fw.encoder.last_raw is None)


def run(sim: "Simulator", cycles: int,
        on_tick: Callable[["Simulator"], object] | None = None,
        until_sent: bool = False) -> None:
    """Advance ``sim`` by ``cycles`` cycles (its plant must be :func:`eligible`), calling
    ``on_tick(sim)`` with the state written back after each cycle that ends a depth-loop
    period, as :meth:`Simulator.step` does.

    The schedule: segments of routine cycles, each up to the next cycle that is a tick of
    the link or the firmware, run on the loops' own state (:func:`_segment`); between
    segments the state is written back to show it, to end, or to hand a cycle that is not
    routine to the parts with its reading."""
    plant = sim.plant
    decim = sim.firmware.config.decimation
    pl, bd = _PlantLoop(plant), _BoardLoop(sim.firmware)
    sim_cycle = shown = sim.cycle
    end = sim_cycle + cycles
    pending = False  # a reading taken for a cycle that has not run yet
    overcurrent = False
    raw, code, supply = 0, 0, 0.0
    while True:
        bd.settle_momentum()
        at_tick = (on_tick is not None or until_sent) and sim_cycle % decim == 0 and \
            sim_cycle != shown
        rare = False
        seg = 0
        if not (at_tick or sim_cycle == end):  # (no reading is taken that no cycle uses)
            if not pending:
                raw, code, supply = pl.sense()
            pending = False
            seg, rare = _next_segment(bd, sim_cycle, end, decim, code, overcurrent,
                                      bool(sim.to_board))
        if at_tick or sim_cycle == end or rare:
            # write the state back (the counter then holds the value just sensed, as
            # plant.sense() leaves it)
            bd.store(bd.cycle)
            pl.store(raw if rare else bd.last_raw)
            sim.cycle = sim_cycle
            if rare:  # not routine: this cycle goes through the parts' own methods
                sim.cycle_once(SensorReadings(raw, code, supply))
                overcurrent = False
                sim_cycle = sim.cycle
                pl.load_state()
                bd.load(sim.firmware)
                continue
            if at_tick:  # the cycle before ended a depth-loop period
                shown = sim_cycle
                if sim.ticked(on_tick, until_sent):
                    return  # asked to stop there
            if sim_cycle == end:
                return
            continue
        ran, overcurrent, raw, code, supply = _segment(sim, bd, pl, sim_cycle, seg, raw, code,
                                                       supply)
        pending = overcurrent
        sim_cycle += ran
        bd.cycle += ran


def _next_segment(bd: _BoardLoop, sim_cycle: int, end: int, decim: int, code: int,
                  overcurrent: bool, frames: bool) -> tuple[int, bool]:
    """``(cycles, rare)``: the next segment runs up to the next cycle that is a tick of the
    link or the firmware; ``rare``: its first cycle is the parts' (a frame waiting, BOOT, a
    latched part error, the overcurrent trip, the winding near its foldback, the counts
    near the frozen trip). The thermal and frozen-count margins hold for the whole segment,
    or it is one cycle long, checked exactly."""
    dt = bd.dt
    i_meas = (code - bd.zero_code) * bd.k_adc
    seg = min(end, (sim_cycle // decim + 1) * decim,
              sim_cycle + decim - bd.cycle % decim) - sim_cycle
    frozen, rise, rare_rise, oc_trip = bd.frozen, bd.rise, bd.rare_rise, bd.oc_trip
    handover = bd.frozen_handover
    if seg > 1 and (frozen + seg * dt > handover or rise + seg * dt * (
            bd.c_res * oc_trip * oc_trip * bd.r_th + abs(rise)) / bd.tau_th > rare_rise):
        seg = 1
    rare = overcurrent or frames or bd.rare or i_meas > oc_trip or i_meas < -oc_trip or \
        rise > rare_rise or frozen > handover
    return seg, rare


def _segment(sim: "Simulator", bd: _BoardLoop, pl: _PlantLoop, sim_cycle: int, seg: int,
             raw: int, code: int, supply: float) -> tuple[int, bool, int, int, float]:
    """Run ``seg`` routine cycles from ``sim_cycle`` on the loops' state, the first on the
    reading ``raw, code, supply`` taken already; the segment's last cycle, a tick, runs the
    broadcasts and the depth task through their own methods. ``(cycles run, overcurrent,
    raw, code, supply)``: a cycle whose reading passes the overcurrent trip ends the
    segment before it runs (its reading returned for the parts)."""
    decim, fw = bd.config.decimation, bd.fw
    oc_trip = bd.oc_trip
    hook_at = seg - 1 if (sim_cycle + seg) % decim == 0 or (bd.cycle + seg) % decim == 0 \
        else -1
    for j in range(seg):
        if j:  # --- this cycle's samples: plant.sense() -----------------------------------
            raw, code, supply = pl.sense()
        i_meas = (code - bd.zero_code) * bd.k_adc
        if j and (i_meas > oc_trip or i_meas < -oc_trip):
            return j, True, raw, code, supply  # this cycle is the parts' (the trip acts)
        bd.measure(raw, i_meas, supply)
        if j == hook_at:  # --- the segment's last cycle, a tick: broadcasts, depth task ---
            bd.settle_momentum()
            bd.store(bd.cycle + seg)
            sim.cycle = sim_cycle + seg
            if sim.cycle % decim == 0:
                sim.link_task(True)
            fw.depth_task_if_due()
            # the task reads the state and changes only its references (and, raising a
            # fault, the current loop's integrator; a grip, the low-pass estimate)
            bd.after_task()
        duty, enabled = bd.drive(i_meas, supply)
        pl.step(duty, supply, enabled)
    return seg, False, raw, code, supply
