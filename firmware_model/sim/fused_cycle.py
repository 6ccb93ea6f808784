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
from ..firmware.tension_observer import PLANNED_STILL_SPEED, STILL_SPEED
from ..kernels import (current_pi, food_load_terms, kinetic_friction, pll_step,
                       sheet_load_terms, sheet_width, taut_step, thermal_rise)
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


def _store_firmware(fw: Firmware, *, cycle: int, duty: float, supply: float, i_meas: float,
                    count: int, last_raw: int | None, pos_est: float, vel_est: float,
                    frozen_time: float, filtered: float, momentum: float, residual: float,
                    residual_sum: float, integrator: float, clamped: bool, limit: float | None,
                    rise: float) -> None:
    """Write the loop's firmware locals back into the parts' hot records, by name.
    ``limit`` None: the current loop has not run (its limit stays)."""
    fw.load_hot(cycle=cycle, duty=duty, supply=supply, i_meas=i_meas)
    fw.encoder.load_hot(extended_count=count, last_raw=last_raw, pos_est=pos_est,
                        vel_est=vel_est, frozen_time=frozen_time)
    fw.observer.load_hot(tension=filtered if filtered > 0.0 else 0.0, filtered=filtered)
    fw.momentum.load_hot(momentum=momentum, residual=residual, residual_sum=residual_sum)
    cl = fw.current_loop
    cl.load_hot(limit=cl.limit if limit is None else limit, integrator=integrator,
                clamped=clamped)
    cl.thermal.load_hot(rise=rise)


def _store_plant(plant: Plant, *, current: float, speed: float, angle: float, dx: float,
                 tension: float, squeeze: float, last_pulley_position: float,
                 counter: int | None) -> None:
    """Write the loop's plant locals back, by name; ``counter`` None: no reading yet."""
    plant.load_hot(current=current, speed=speed, angle=angle,
                   output_angle=angle / plant.gearbox.ratio, dx=dx, tension=tension,
                   squeeze=squeeze, last_pulley_position=last_pulley_position)
    if counter is not None:  # the counter value last sensed (none read yet in BOOT)
        plant.encoder.load_hot(counter=counter)


class _References(NamedTuple):
    """What the depth task hands the PWM work each tick."""

    active: bool           #: the bridge drives (not OFF or BRAKE)
    brake: bool            #: the bridge shorts the winding (BRAKE)
    momentum_on: bool      #: the momentum observer runs (homed, POSITION or CLOSING)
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
                       homed and (mode is MODE.POSITION or mode is MODE.CLOSING), homed,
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
        on_tick: Callable[["Simulator"], object] | None = None) -> None:  # noqa: C901
    """Advance ``sim`` by ``cycles`` cycles (its plant must be :func:`eligible`), calling
    ``on_tick(sim)`` with the state written back after each cycle that ends a depth-loop
    period, as :meth:`Simulator.step` does."""
    plant = sim.plant
    fw = sim.firmware
    c = fw.config
    decim = fw.config.decimation
    to_board = sim.to_board
    # --- constants: the board's beliefs, then the plant's parts ------------------------
    # (the parts' thresholds as locals: a global is looked up on every use)
    still, planned_still, min_supply = STILL_SPEED, PLANNED_STILL_SPEED, MIN_SUPPLY
    frozen_emf_rate, frozen_handover = FROZEN_EMF_RATE, FROZEN_HANDOVER
    dt = 1.0 / c.pwm_rate
    pwm_rate = c.pwm_rate
    k_adc = 2.0 * c.adc_full_scale / (1 << c.adc_bits)
    c_res, c_ke, c2p, fpa, ff, vfs, rm = (c.resistance, c.ke, c.counts_to_pulley,
                                          c.force_per_amp, c.friction_force,
                                          c.viscous_force_per_speed, c.reflected_mass)
    cpr_fw = c.counts_per_motor_rev
    oc_trip = c.overcurrent_trip
    hb, m, load, sheet, food = plant.hbridge, plant.motor, plant.load, plant.load.sheet, \
        plant.food
    cpr = plant.encoder.counts_per_rev
    wrap = (1 << plant.encoder.bits) - 1
    lsb = plant.current_sense.lsb
    mid = 1 << (plant.current_sense.bits - 1)
    top_code = (1 << plant.current_sense.bits) - 1
    m_r, m_ke, m_kt = m.resistance, m.ke, m.kt
    decay, to_motor, h = plant.current_decay_factor, plant.tension_to_torque, plant.substep_dt
    half_h = h * 0.5
    substeps = tuple(range(plant.fidelity.substeps))  # (a tuple: no range made per cycle)
    ratio, radius = plant.gearbox.ratio, plant.pulley.radius
    lim_x = load.limit()
    ks, cs = plant.string.stiffness, plant.string.damping
    off = plant.string_offset
    intact = not plant.string.broken  # (a broken string is slack at any stretch)
    k_taut, k_slack = (load.viscosity + cs) / h, load.viscosity / h
    lx0, ly0, kx, ky = sheet.lx0, sheet.ly0, sheet.kx, sheet.ky
    gap0, link = sheet.dx_max * 0.5, sheet.link_length  # (half of 2 gap0: exactly gap0)
    floor, pi = math.floor, math.pi
    has_food = food is not None and food.width < ly0  # (wider: it lies on the sheet)
    food_w, food_k = (food.width, food.stiffness) if food is not None else (0.0, 0.0)

    # noisy sensors draw from their seeded generators: they are asked through their own
    # methods, once a cycle, in the cycle that uses the reading (as plant.sense() is)
    noisy = plant.encoder.noise_counts != 0.0 or plant.current_sense.noise != 0.0 or \
        plant.current_sense.offset != 0.0
    enc_counts, adc_read = plant.encoder.counts, plant.current_sense.read

    def sample(angle: float, current: float) -> tuple[int, int, float]:
        """``plant.sense()``: encoder counter, current ADC code, supply (V)."""
        supply = hb.supply(current)
        if noisy:
            return enc_counts(angle), adc_read(current), supply
        code = int(current / lsb + mid + 0.5)
        return (math.floor(angle * cpr / _TWO_PI) & wrap,
                0 if code < 0 else (top_code if code > top_code else code), supply)

    # --- state: loaded from the parts at the start and after each cycle they run ------
    sim_cycle = first = shown = sim.cycle
    end = first + cycles
    reload = True
    pending = False  # a reading taken for a cycle that has not run yet
    overcurrent = False
    while True:
        if reload:
            reload = False
            sim_cycle, fw = sim.cycle, sim.firmware
            ph = plant.hot()
            current, speed, angle, dx, tension, squeeze, p = (
                ph.current, ph.speed, ph.angle, ph.dx, ph.tension, ph.squeeze,
                ph.last_pulley_position)
            fh, eh = fw.hot(), fw.encoder.hot()
            fw_cycle, duty_prev, fw_supply, fw_i_meas = fh.cycle, fh.duty, fh.supply, fh.i_meas
            count, last_raw, pos, vel, frozen = (eh.extended_count, eh.last_raw, eh.pos_est,
                                                 eh.vel_est, eh.frozen_time)
            lp = fw.observer.hot().filtered
            mh, ch = fw.momentum.hot(), fw.current_loop.hot()
            mom, res, res_sum = mh.momentum, mh.residual, mh.residual_sum
            integ, clamped = ch.integrator, ch.clamped
            rise = fw.current_loop.thermal.hot().rise
            refs = _references(fw)
            active, brake, mom_on, homed, model_t, i_ref, tr_v, tr_a = (
                refs.active, refs.brake, refs.momentum_on, refs.homed, refs.model_tension,
                refs.i_ref, refs.v_ref, refs.a_ref)
            off_or_brake = not active
            st = _settings(fw)
            limit, kp, k_int, zero_code, rare_rise, k_pos, k_vel, k_lp, gain, r_th, tau_th, \
                rare_fw = (st.limit, st.kp, st.k_int, st.zero_code, st.rare_rise, st.k_pos,
                           st.k_vel, st.k_filter, st.gain, st.r_th, st.tau_th, st.rare)
            accel_on = active and homed
            limit_set: float | None = None
        # --- between segments: the state after ``sim_cycle`` cycles ----------------------
        if not mom_on:  # (the observer tracks the rotor's momentum: set it for the parts)
            mom, res = rm * (vel * c2p), 0.0
        at_tick = on_tick is not None and sim_cycle % decim == 0 and sim_cycle != shown
        rare = False
        if not (at_tick or sim_cycle == end):  # (no reading is taken that no cycle uses)
            if not pending:
                raw, code, supply = sample(angle, current)
            pending = False
            i_meas = (code - zero_code) * k_adc
            # a segment runs up to the next cycle that is a tick of the link or the firmware
            seg = min(end, (sim_cycle // decim + 1) * decim,
                      sim_cycle + decim - fw_cycle % decim) - sim_cycle
            # rare: what only the parts' own methods do (the thermal and frozen-count
            # margins hold for the whole segment, or it is one cycle long, checked exactly)
            if seg > 1 and (frozen + seg * dt > frozen_handover or rise + seg * dt * (
                    c_res * oc_trip * oc_trip * r_th + abs(rise)) / tau_th > rare_rise):
                seg = 1
            rare = overcurrent or bool(to_board) or rare_fw or i_meas > oc_trip or \
                i_meas < -oc_trip or rise > rare_rise or frozen > frozen_handover
        if at_tick or sim_cycle == end or rare:
            # write the state back: to show it, to end, or to hand the next cycle to the
            # parts with its reading (the counter then holds the value just sensed, as
            # plant.sense() leaves it)
            _store_firmware(fw, cycle=fw_cycle, duty=duty_prev, supply=fw_supply,
                            i_meas=fw_i_meas, count=count, last_raw=last_raw, pos_est=pos,
                            vel_est=vel, frozen_time=frozen, filtered=lp, momentum=mom,
                            residual=res, residual_sum=res_sum, integrator=integ,
                            clamped=clamped, limit=limit_set, rise=rise)
            _store_plant(plant, current=current, speed=speed, angle=angle, dx=dx,
                         tension=tension, squeeze=squeeze, last_pulley_position=p,
                         counter=raw if rare else last_raw)
            sim.cycle = sim_cycle
            if rare:  # not routine: this cycle goes through the parts' own methods
                sim.cycle_once(SensorReadings(raw, code, supply))
                reload, overcurrent = True, False
                continue
            if at_tick:  # the cycle before ended a depth-loop period
                shown = sim_cycle
                if on_tick is not None and on_tick(sim):  # (at_tick: it is not None)
                    return  # asked to stop there
            if sim_cycle == end:
                return
            continue
        # the segment's last cycle is a tick: the broadcasts and the depth task run there
        hook_at = seg - 1 if (sim_cycle + seg) % decim == 0 or (fw_cycle + seg) % decim == 0 \
            else -1
        for j in range(seg):
            if j:  # --- this cycle's samples: plant.sense() ---------------------------------
                if noisy:
                    raw, code = enc_counts(angle), adc_read(current)
                else:
                    code = int(current / lsb + mid + 0.5)
                    code = 0 if code < 0 else (top_code if code > top_code else code)
                    raw = floor(angle * cpr / _TWO_PI) & wrap
                supply = hb.supply(current)
                i_meas = (code - zero_code) * k_adc
                if i_meas > oc_trip or i_meas < -oc_trip:
                    overcurrent = pending = True  # this cycle is the parts' (the trip acts)
                    sim_cycle += j
                    fw_cycle += j
                    break
            # --- Firmware.measure: PLL with the model's acceleration, observers ---------
            accel = pll_net_force(c, i_meas, model_t, vel * c2p) / rm if accel_on else 0.0
            assert last_raw is not None  # (a decoder with no read yet is rare: never here)
            count_step = (raw - last_raw + 0x8000) % 0x10000 - 0x8000
            last_raw = raw
            count += count_step
            pos, vel = pll_step(pos, vel, count, accel, dt, c2p, k_pos, k_vel)
            if count_step == 0 and active and \
                    abs(back_emf_speed(c, duty_prev, supply, i_meas)) * cpr_fw / _TWO_PI > \
                    frozen_emf_rate:
                frozen += dt  # counts still while the back-EMF says the shaft turns
            else:
                frozen = 0.0
            v_pull = vel * c2p
            v = tr_v if tr_v > planned_still or tr_v < -planned_still else v_pull
            fric = kinetic_friction(ff, vfs, v) if v > still or v < -still else 0.0
            lp += k_lp * (fpa * i_meas - fric - rm * tr_a - lp)
            if mom_on:
                if v_pull > still or v_pull < -still:
                    fric = kinetic_friction(ff, vfs, v_pull)
                    mom += (fpa * i_meas - fric - model_t + res) / pwm_rate
                    res = gain * (rm * v_pull - mom)
                    res_sum += res
                else:
                    mom = rm * v_pull
                    res = 0.0
            fw_supply, fw_i_meas = supply, i_meas
            # --- the segment's last cycle, a tick: broadcasts, then the depth task ---------
            if j == hook_at:
                if not mom_on:
                    mom, res = rm * v_pull, 0.0
                _store_firmware(fw, cycle=fw_cycle + seg, duty=duty_prev, supply=fw_supply,
                                i_meas=fw_i_meas, count=count, last_raw=last_raw,
                                pos_est=pos, vel_est=vel, frozen_time=frozen, filtered=lp,
                                momentum=mom, residual=res, residual_sum=res_sum,
                                integrator=integ,
                                clamped=clamped, limit=limit_set, rise=rise)
                sim.cycle = sim_cycle + seg
                if sim.cycle % decim == 0:
                    sim.link_task(True)
                fw.depth_task_if_due()
                # the task reads the state and changes only its references (and, raising a
                # fault, the current loop's integrator)
                refs = _references(fw)
                active, brake, mom_on, homed, model_t, i_ref, tr_v, tr_a = (
                    refs.active, refs.brake, refs.momentum_on, refs.homed, refs.model_tension,
                    refs.i_ref, refs.v_ref, refs.a_ref)
                off_or_brake = not active
                limit = fw.current_limit()  # (homing drives at its own cap)
                accel_on = active and homed
                integ = fw.current_loop.integrator
                res_sum = fw.momentum.residual_sum  # (the task took the tick's mean)
            # --- Firmware.drive: the current loop -----------------------------------------
            if off_or_brake:
                duty_prev = duty = 0.0
                enabled = brake
            else:
                limit_set = limit
                rise = thermal_rise(rise, c_res * i_meas * i_meas, r_th, tau_th, dt)
                clamped = i_ref > limit or i_ref < -limit
                i_cmd = limit if i_ref > limit else (-limit if i_ref < -limit else i_ref)
                duty, integ = current_pi(i_cmd, i_meas, integ, kp, k_int,
                                         c_ke * (vel * 2.0 * pi / cpr_fw), c_res * i_cmd,
                                         supply if supply > min_supply else min_supply)
                duty_prev = duty
                enabled = True
            # --- Plant.step: kick, drift (R-L step meanwhile), string, kick; per substep -
            for sub in substeps:
                if sub:  # the bridge's supply under the current the substep starts with
                    supply = hb.supply(current)
                if not enabled:
                    current = 0.0
                w = speed
                torque = m_kt * current - tension * to_motor
                w_half = m.kick(w, torque, half_h)
                angle += h * w_half
                if enabled:
                    i_inf = (duty * supply - m_ke * w_half) / m_r
                    current = i_inf + (current - i_inf) * decay
                p_old = p
                p = radius * (angle / ratio)
                # the load at the old pull: Sheet.load_terms (or the stops), plus the food
                if dx <= lim_x:
                    g, gk, ly = sheet_load_terms(lx0, ly0, gap0, link, kx, ky,
                                                 dx if dx > 0.0 else 0.0)
                else:
                    g, gk, ly = load.static_force(dx)
                touching = has_food and food_w - ly > 0.0
                if touching:
                    g, gk = food_load_terms(g, gk, lx0, dx, ly, food_w, food_k)
                delta, stretch, tension = taut_step(ks, cs, k_taut, p - dx + off, p - p_old, h,
                                                    g, gk)
                dx_old = dx
                taut = intact and stretch > 0.0 and tension > 0.0 and dx + delta >= 0.0
                if taut:
                    dx += delta
                else:
                    new = dx - g / (gk + k_slack)
                    new = new if new > 0.0 else 0.0
                    if intact and p - new + off > 0.0 and p_old - dx + off <= 0.0:  # drawn taut
                        new, tension = plant.taut_onset(dx, g, gk, p_old, p, h)
                    else:
                        tension = 0.0
                    dx = new
                if has_food:  # the squeeze at the new pull
                    if dx <= lim_x:
                        ly = sheet_width(lx0, gap0, link, dx if dx > 0.0 else 0.0)
                    else:
                        ly = load.static_force(dx)[2]
                    squeeze = food_k * (food_w - ly) if food_w - ly > 0.0 else 0.0
                    if taut and (squeeze > 0.0) != touching:  # food touched or let go meanwhile
                        dx, tension, squeeze = plant.contact_step(dx_old, delta, tension,
                                                                   p_old, p, h)
                torque = m_kt * current - tension * to_motor
                speed = m.kick(w_half, torque, half_h)
        else:
            sim_cycle += seg
            fw_cycle += seg
