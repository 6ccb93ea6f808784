"""The PWM-rate interrupt: measure (the ADC's zero in BOOT, then current, the encoder's PLL
and the observers) and drive (the current loop's duty), and the counts' motion the depth task
watches for a frozen encoder."""
from __future__ import annotations

from typing import TYPE_CHECKING

from protocol.enums import Fault

from . import fault_actions, limits
from .encoder_decoder import back_emf_speed, pll_net_force
from .modes import MODE, STATE
from .tension_observer import momentum_tracks

if TYPE_CHECKING:  # pragma: no cover
    from .axis import Firmware


def measure(fw: Firmware, encoder_raw: int, current_adc: int, supply: float) -> bool:
    """The PWM interrupt's first half, on this cycle's samples: the ADC zero calibration
    in BOOT (returns False: the bridge stays open); otherwise current, encoder PLL and
    the observers. ``supply`` in V."""
    c = fw.config
    fw.cycle += 1
    fw.supply = supply
    if fw.state is STATE.BOOT:
        calibrate_adc(fw, current_adc)
        return False
    fw.i_meas = fw.current_loop.adc_to_amps(current_adc)
    emf_speed = back_emf_speed(c, fw.duty, supply, fw.i_meas)
    tr = fw.depth_loop.trajectory
    active = fw.mode not in (MODE.OFF, MODE.BRAKE)
    # the PLL predicts the acceleration the measured current should give against the
    # model's load, so its speed estimate does not lag a speed change
    accel = pll_net_force(c, fw.i_meas, fw.model_tension, fw.encoder.pulley_speed) \
        / c.reflected_mass if active and fw.homed else 0.0
    fw.encoder.update(encoder_raw, emf_speed if active else 0.0, accel)
    speed = fw.encoder.pulley_speed
    fw.observer.update(fw.i_meas, speed, tr.v, tr.a)
    if momentum_tracks(fw.homed, fw.mode):
        fw.momentum.update(fw.i_meas, speed, fw.model_tension)
    else:
        fw.momentum.reset(speed)
    return True


def drive(fw: Firmware) -> tuple[float, bool]:
    """The PWM interrupt's second half: part errors, then the current loop's duty.
    Returns ``(duty, bridge_enabled)``."""
    collect_part_errors(fw)
    if fw.mode is MODE.OFF or fw.mode is MODE.BRAKE:
        fw.duty = 0.0
        return 0.0, fw.mode is MODE.BRAKE
    cl = fw.current_loop
    cl.set_limit(limits.current_limit(fw))
    duty = cl.update(fw.i_ref, fw.i_meas, fw.encoder.motor_speed, fw.supply)
    collect_part_errors(fw)
    if fw.mode is MODE.OFF or fw.mode is MODE.BRAKE:
        duty = 0.0
    fw.duty = duty
    return duty, fw.mode is not MODE.OFF


def calibrate_adc(fw: Firmware, code: int) -> None:
    """BOOT: average the current ADC for 20 ms with the bridge open (zero current), as
    motor drives do at power-up; the mean is the amplifier's offset. Then home."""
    fw.adc_samples.append(code)
    if len(fw.adc_samples) >= fw.config.pwm_rate // 50:
        fw.current_loop.set_zero(sum(fw.adc_samples) / len(fw.adc_samples))
        fw.start_homing()


def collect_part_errors(fw: Firmware) -> None:
    """The parts' own errors (the current loop's, the decoder's) latched, once each.
    (The bits as plain ints, the enum built only for a new one: an operation on a Flag
    member is Python's, and a lost encoder's error stands every cycle until cleared.)"""
    if not (fw.current_loop.errors or fw.encoder.errors):
        return  # the common case, kept cheap: no enum arithmetic every cycle
    errs = int(fw.current_loop.errors) | int(fw.encoder.errors)
    if errs & ~int(fw.faults.latched):
        fault_actions.raise_fault(fw, Fault(errs))


def track_count_motion(fw: Firmware) -> None:
    """The counter's motion this depth tick (:class:`.count_motion.CountMotion`), with the
    string the back-EMF says the shaft wound over the tick (m, + winding in)."""
    c = fw.config
    emf = back_emf_speed(c, fw.duty, fw.supply, fw.i_meas)  # rad/s
    fw.count_motion.update(fw.encoder.extended_count,
                           emf * c.pulley_radius / c.gear_ratio / c.depth_rate)
