"""Homing's settings (:mod:`.homing` runs the sequence): a module of its own so that the
board's configuration, which holds them, and the sequence, which reads the board's, import
without a cycle (a compiled build resolves a dataclass's field types at import)."""
from __future__ import annotations

from dataclasses import dataclass

from .loop_gains import FACTORY_GAINS


@dataclass(frozen=True)
class HomingConfig:
    """Homing's settings, SI units, each with the reason for its value."""

    #: the depth loop's gains the reel-in drives on: the factory's, whatever the registers
    #: say, as it drives within its own current cap (the home is read off the drive's
    #: current: sheet B homed with ``depth_kp`` and ``depth_ki`` written near their tops
    #: and the feedforward off came 67 um off, past the 50 um the belief keeps at rest)
    depth_gains: tuple[float, float, float] = FACTORY_GAINS

    #: m/s. Releasing is not limited by the impact envelope (nothing is hit paying out), and the
    #: sheet relaxes in ~1 ms, so at 20 mm/s it trails the string end by ~20 um
    release_speed: float = 20e-3
    #: m. The release pays out at least this: room to reach its cruise, hold it for
    #: ``quiet_ticks`` and read slack for ``slack_ticks`` (2.5 mm at the release speed and
    #: ``accel``) on a sheet of any stroke, and more than sheet E's whole stroke (14.3 mm)
    #: and ``release_margin``
    release_travel: float = 16e-3
    #: m of pay-out past the whole stroke of the registers' sheet (19.5 mm for A-C), more than
    #: the string's stretch at the hard limit (0.2 mm): paying out both without the tension
    #: falling means something holds the sheet closed
    release_margin: float = 1.7e-3
    #: N. Slack: below the sheet's force at 0.17 mm of pull, and 10x the tension estimate's
    #: noise at a steady pay-out (~3 mN with the ADC's noise)
    slack_tension: float = 0.03
    #: depth ticks (ms) the estimate must stay below ``slack_tension``: 5 ms, the estimate's
    #: time constant, so one quiet sample cannot end the release
    slack_ticks: int = 5
    #: m of pay-out once slack, beyond the baseline's travel and the most pull the release may
    #: leave on the registers' sheet (where its force is twice ``slack_tension``: the estimate,
    #: not zeroed yet and lagging, reads up to that much low): the reel-in then starts with
    #: the baseline and this much slack at least (more after the release's braking
    #: overshoot), and the taut onset is crossed at the reel speed, never at rest
    slack_margin: float = 0.2e-3
    #: m. The reel-in's first 0.8 mm is surely slack (the slackening paid out this, what the
    #: release may have left, and ``slack_margin``): there the estimate's mean is its own
    #: zero at the reel speed, which takes out the current sense's offset left by the boot
    #: calibration and any error in the friction the board believes (a 7 mN bias is 40 um of
    #: home)
    baseline_travel: float = 0.8e-3
    #: depth ticks of measured speed averaged at each end of the baseline: the reel-in's
    #: speed swings +-0.4 mm/s (the PID and the gear friction), and the PLL's speed ripples
    #: at the count rate on top. Each end's mean speed is divided by the span into the
    #: zero's acceleration term, so its noise is the zero's, and a soft sheet turns each mN
    #: of zero into the most home (``docs/DECISIONS.md``: the slack baseline's zero)
    baseline_speed_ticks: int = 30
    #: depth ticks of measured speed in each half of the window the release's slack test
    #: reads the rotor's own acceleration from: short, as it follows a rotor still
    #: catching up the pay-out's speed
    release_speed_ticks: int = 10
    #: N the baseline's halves may differ by, either way. Rising more means the string took
    #: up tension inside it (the release ended on a rotor it could not track, with the sheet
    #: still pulled in: a power cut mid-move boots on a rotor back-driven at 30 mm/s), and
    #: its mean would bias the home by 170 um. Falling means the baseline caught the end of
    #: a transient: a reboot in a 0.12 m/s release starts homing on a rotor still paying out
    #: at 120 mm/s, the reel-in starts on one that overshoots the reference, and its
    #: unplanned deceleration read 0.07 N in the first half (a home 260 um off). Either way
    #: it pays out again. The rotor's speed swings leave the halves within ~5 mN of each other
    baseline_rise: float = 0.02
    #: times an unsteady baseline is paid out again before homing gives up (JAM)
    baseline_retries: int = 3
    #: m/s. Slow enough that the estimate's 5 ms lag is 20 um (and corrected), and that the
    #: impact on a jam met while reeling stays at v*sqrt(k*m) ~ 0.9 N
    reel_speed: float = 4e-3
    #: N*s/m: the sheet's viscous force per speed of pull, the plant's nominal value
    #: (:class:`firmware_model.plant.sheet_load.SheetLoad`). While the reel-in pulls it, the
    #: tension carries this times the reel speed on top of the force curve; read as force
    #: it is pull the sheet does not have, a bias on every home, largest on the softest sheet
    sheet_viscosity: float = 0.2
    #: N. The string is taut and pulling the sheet: ~0.45 mm into the sheet's force curve,
    #: past the jolt of the slack being taken up
    taut_tension: float = 0.08
    #: samples ``taut_tension``..``4 taut_tension`` span ~1.4 mm of the force curve; at least
    #: this many before the home is taken (a median of 10 ms of estimates)
    min_samples: int = 10
    #: A rigid jam met while reeling makes the tension rise over a fraction of the travel the
    #: sheet's force curve needs between the same tensions; below this fraction it is JAM.
    #: The estimate's noise (+-0.03 N at the ends, averaged over 5 samples) moves the ratio by
    #: ~0.1; a jam at 1 mm of pull gives 0.4
    jam_travel: float = 0.5
    #: Past ``jam_travel``, the travel the tension rose over is the registers' sheet's
    #: need within this factor either way, or the registers do not describe the sheet
    #: (SHEET_MISMATCH). The paper's sheets on their own registers read 1.02-1.07 over
    #: both fidelities; sheet E read on kx 189 (10 % stiff) 1.12-1.15, on lx0 52.5 mm 1.26
    sheet_tolerance: float = 1.25
    #: m the reel-in's reference may run ahead of the rotor: free, the PID trails it by
    #: ~10 um; a rotor held by something at the homing current cap falls behind for good
    stall_lag: float = 0.3e-3
    #: m of reel-in without tension: more than the release margin and the stroke together with
    #: 13 mm of spare slack; beyond it the string is broken or hopelessly slack
    max_travel: float = 30e-3
    #: depth ticks without a planned acceleration, with the rotor tracking the reference
    #: and the drive below its cap, before the estimate is trusted: 4 time constants of the
    #: 5 ms estimate
    quiet_ticks: int = 20
    #: m/s^2. What the homing current cap leaves the rotor against the gear friction, with
    #: margin: (1.08 - 0.6) N / 1.9 kg = 0.25 m/s^2. A reference the rotor can follow keeps
    #: the estimate's acceleration term (the planned one) true
    accel: float = 0.2
    #: the estimate is read only while the measured speed is within this fraction of the
    #: reference's, plus ``tracking_floor``: a rotor that lags or overtakes it accelerates
    #: unplanned
    tracking: float = 0.15
    #: m/s: the encoder's count-rate ripple at the reel speed
    tracking_floor: float = 1e-3
