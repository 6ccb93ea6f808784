"""Detectors of the depth task: contact, string break, jam, undervoltage, arrival.

Each detector reads only what the board measures or models (the tension estimates, the
momentum observer's residual, the encoder's speed, the supply divider) and answers whether
its physical cause is there. A condition must hold for a number of consecutive depth ticks
(:class:`Debounce`) before it counts, so one noisy sample never latches a fault. Every
threshold is named in :class:`DetectorConfig` with the reason for its value; the tests hold
each detector to its cause in the plant (``tests/test_firmware_truth.py``).
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass

from .detector_registry import Detector


@dataclass(frozen=True)
class DetectorConfig:
    """Detector thresholds, SI units, each with its reason."""

    #: m/s^2. A planned acceleration this small is none for the settling below: the rotor
    #: follows it within the PID's error (``m a`` = 0.16 N, which the estimate subtracts
    #: anyway); the impact envelope eases a pull by ~0.013 m/s^2 as the sheet stiffens
    quiet_accel: float = 0.05
    #: depth ticks (ms) without a planned acceleration, and without the rotor running ahead
    #: of a moving plan, before the current-based estimates are clean again: 3 time
    #: constants of the 5 ms observers
    settle_ticks: int = 15
    #: the rotor runs ahead of a moving plan when its measured speed exceeds the planned one,
    #: in the plan's direction, by this fraction of it plus ``settle_tracking_floor``. A plan the rotor cannot follow
    #: (an acceleration limit written at 50 m/s^2 steps the plan to 16 mm/s in one tick)
    #: leaves it catching up for 50 ms, overshooting to 21.8 mm/s; its pull-back read
    #: 0.104 N of contact's 0.12 N there, with nothing at the sheet. (Behind the plan is no
    #: test: a rotor meeting food falls behind, and contact must see it)
    settle_tracking: float = 0.15
    #: m/s: the PLL's speed ripple at a slow plan (a count every few ms)
    settle_tracking_floor: float = 1e-3
    #: ms of pull-back beyond the sheet model before contact is declared: the momentum
    #: observer's noise while tracking never stays above the threshold for two ticks
    contact_ticks: int = 2
    #: depth ticks the pull-back is averaged over before the threshold: the PLL's speed
    #: ripples at the count rate, and with ``K m`` of the momentum observer that is +-0.2 N
    #: at 2 mm/s (a count every 3.2 ms). A free pull of 4 mm from rest, 1 or 3 mm at 10 to
    #: 20 mm/s and the default: over 3 ms the worst of two ticks came to 0.81 of the
    #: 0.12 N threshold (16.5 mm/s), over 4 ms 0.65, over 5 ms 0.56. Over 4 the contact
    #: latency on the study foods is as over 3 (almond 10, cheese 14, grape 21, sausage
    #: 24 ms); over 5 it is 1 ms later, and the cheese's grip peaks 10 % over its force
    contact_window: int = 4
    #: N of pull-back that counts as contact even while the trajectory accelerates (its
    #: residual then carries the planned acceleration's error, up to ~0.3 N at 4 m/s^2)
    contact_unsettled: float = 0.4
    #: Hz. A count rate this near a multiple of the PWM rate (61-70 mm/s of pull at one
    #: count a cycle) samples the counts' quantization as a slow beat, which the PLL passes
    #: as motion: a free pull's pull-back over the window reached 0.45 N in the band
    #: (64.75 mm/s, sheet D), 0.07 N outside it, over the paper's sheets. Pulls that fast
    #: run only with the impact envelope opted out. The moving string-break test, whose
    #: residual and estimate the beat shakes alike, does not look in the band (the hold's
    #: test does, once the plan ends).
    beat_band: float = 700.0
    #: N of pull-back that counts as contact in that band
    contact_beat: float = 0.7
    #: s. Contact needs counts that move: frozen counts are the encoder's fault, not food's
    contact_frozen: float = 2e-3
    #: depth ticks still before a hold can tell a broken string: the 5 ms filter has forgotten
    #: the braking current of arriving (5 time constants)
    break_still_ticks: int = 25
    #: m/s. Still by the encoder: a rotor still settling into a hold draws any current
    break_still_speed: float = 2e-3
    #: depth ticks (ms) the rotor must have been still by that speed before a hold reads
    #: its estimate: 3 time constants of the 5 ms filter, which until then still carries
    #: the rotor's own unplanned deceleration (a rotor coming back from an overshoot,
    #: braking through 2 mm/s, read 0.18 N against a true 1.0 N: a STRING_BREAK)
    break_still_for: int = 15
    #: N. Holding, an intact string needs the model's force within the +-0.6 N stiction band;
    #: a broken one at most the band. Only a hold whose model force exceeds this shows it
    break_hold_force: float = 1.0
    #: N below the model force less friction that the held estimate must fall to mean "gone"
    break_hold_margin: float = 0.2
    #: depth ticks (ms) since the rotor last paid out before a hold reads its estimate: a
    #: rotor the string pulled out has a string, and one that creeps out in stick-slip
    #: while the PID winds its current down to let it (a release ending past its target)
    #: draws less than the sheet's force without any break (0.92 of the threshold at a
    #: count every ~30 ms). A broken string's rotor only pulls in
    break_paid_out_ticks: int = 50
    #: Moving, the momentum observer's residual approaches the model force once nothing pulls
    #: back; this fraction of it (and at least ``break_residual_floor``) means broken
    break_residual_fraction: float = 0.7
    #: N. The floor of that residual test while moving (the residual's noise is ~0.1 N)
    break_residual_floor: float = 0.4
    #: N. The floor while holding, where an unloaded rotor lurches: the observer wakes
    break_residual_hold_floor: float = 0.8
    #: N. Moving, only a model force above this can show a missing string
    break_move_force: float = 0.5
    #: N below the model force that the 5 ms tension estimate must also fall to while
    #: moving: a rotor creeping below ~2.5 mm/s sticks and slips, and its residual then
    #: swings past 0.5 N at an intact string, while the estimate stays within ~0.05 N
    break_move_margin: float = 0.2
    #: m/s. A move or hold whose current is at its cap and whose rotor is not pulling in
    #: faster than this tells no broken string: the string holds such a rotor back (it
    #: decelerates where the plan does not, which the plan-based estimate reads as 0 N, or a
    #: cap below the sheet's force lets the sheet back-drive it: a 0 N tension limit in a
    #: hold at 9 mm came to 0.95 of the hold's threshold), and the PLL's ring at a rotor
    #: slowing through 1-2 mm/s (a count every 3-6 ms) swings the residual past 0.5 N. A
    #: rotor the cap drives with nothing pulling back speeds up past it, pulling in
    break_capped_speed: float = 3e-3
    #: ticks the string-break condition must hold
    break_ticks: int = 2
    #: m of string. When that condition holds and the back-EMF says the shaft has wound more
    #: than three counts' worth since the counter last moved, the counts have frozen
    #: (ENCODER), not the string. One ADC code of current is 0.16 mm/s of back-EMF: 4 um
    #: over the 25 ms a hold waits, a fifth of this
    emf_disagree_travel: float = 19.5e-6
    #: m/s: the back-EMF's own error, one ADC code of current, allowed over the time the
    #: counter has been still: a shaft stalled in the gear's stiction for 300 ms (a 0.1 mm/s
    #: plan paying out a broken string) reads 10 um of signed drift, which a plain limit
    #: would call a frozen counter (and 39 um unsigned)
    emf_error_speed: float = 0.16e-3
    #: depth ticks (ms) over which the back-EMF's travel is also summed: a shaft that
    #: starts to turn after a long stillness shows there, above its own drift
    emf_window_ticks: int = 20
    #: A rigid obstruction drives the tension far past the limit in an impact (a stiff food
    #: met at the safe speed peaks near it); this multiple of the tension limit means JAM
    jam_factor: float = 1.5
    #: N. The least limit the jam test scales: a tension limit written near 0 N would make
    #: a grip's own approach (its estimate errs by ~0.3 N meeting anything) a JAM
    jam_least_limit: float = 0.5
    #: ticks the jam condition must hold (one tick is an impact's first sample)
    jam_ticks: int = 2
    #: depth ticks (ms) of estimates a grip coming down to a lowered limit keeps its jam
    #: reference above: 4 time constants of the 5 ms estimate, which dips while a rotor
    #: starting to pay out accelerates
    jam_reference_ticks: int = 20
    #: ms the supply must stay below the undervoltage level: a 5 ms sag of a loaded supply
    #: is not brown-out
    undervoltage_ticks: int = 5
    #: m of depth from the target within which a move has arrived (HOLDING)
    arrival_depth: float = 20e-6
    #: ms the arrival window and rest must hold: a rotor bouncing back off an overshoot
    #: reads still for a tick or two at its turning point
    arrival_ticks: int = 5
    #: ms a grip's rotor must rest before the grip has settled (HOLDING): it creeps on the
    #: food a count every ~10 ms for a while after the impact
    grip_settle_ticks: int = 30
    #: ms over which a settled grip's pull comes down from its approach (the grip's tension
    #: plus the friction) to its hold (less the friction): slowly enough that the rotor
    #: pays the impact's excess out at a creep, and stops where the tension is the grip's
    grip_relax_ticks: int = 50
    #: m/s. A gripping rotor slower than this creeps onto its force, unbraked
    grip_creep_speed: float = 1.5e-3
    #: m/s. At rest: what the encoder's PLL reads of a rotor that has stopped (it decays to 0
    #: within ~5 ms of the last count). A move has arrived only at rest (a rotor coming back
    #: from an overshoot at 1.6 mm/s passes through the window), and homing ends there, so
    #: the motor is switched off on a rotor that does not coast on
    rest_speed: float = 5e-4
    #: depth ticks (ms) the encoder's counts must be still before a move from rest starts:
    #: one count edge rings the PLL's speed up to ~1.9 mm/s (``omega/e`` counts/s) and it
    #: decays below 0.2 mm/s over 5 ms (``e^-4 (1 + 4)``). A move started on that ring
    #: reads its decay as the rotor slowing: ``K m`` makes it 0.55 N of pull-back, a false
    #: contact (the rotor creeps a last count after homing switches the motor off)
    start_still_ticks: int = 5
    #: depth ticks a move from rest waits for still counts at most: a rotor still turning
    #: (coasting after ``disable()``) starts then, and the PLL tracks its real motion
    start_wait_ticks: int = 20
    #: m of pull the sheet must open past the least pull a grip held its food at before
    #: the board forgets the food (a stop pulling in on it grips again till then): a grip
    #: settles a count or two either side of where it held, and 15 counts open the
    #: study foods' squeeze is near zero
    food_open_margin: float = 0.1e-3
    #: s: contact's slowest latency on the study foods (24 ms, the sausage): a move pulling
    #: in may be meeting the food a grip held, its contact not yet shown, up to that pull
    #: + ``food_open_margin`` + its speed times this; a pull that went on further met nothing
    food_contact_latency: float = 0.024
    #: m past the stroke limit before STROKE_LIMIT: the string's stretch at the hard limit
    #: (0.2 mm) and the encoder's count with margin
    stroke_margin: float = 0.5e-3


@dataclass
class Debounce:
    """Counts consecutive ticks a condition holds; true from the ``ticks``-th on."""

    ticks: int
    count: int = 0

    def update(self, condition: bool) -> bool:
        self.count = self.count + 1 if condition else 0
        return self.count >= self.ticks

    def reset(self) -> None:
        self.count = 0


def count_beat(count_rate: float, sample_rate: float) -> float:
    """Hz between a count rate (counts/s, either way) and the nearest multiple of the
    sample rate above zero: the frequency at which the counts' quantization, sampled at
    ``sample_rate``, beats."""
    rate = abs(count_rate)
    return abs(rate - sample_rate * max(1, round(rate / sample_rate)))


class ContactTest:
    """CONTACT: something pulls back beyond the sheet while pulling in. Its slice:
    ``contact_*``, ``beat_band``."""

    def __init__(self, config: DetectorConfig, ratios: dict[Detector, float]) -> None:
        self.config = config
        self.ratios = ratios  # (the container's: statistics left with ``track`` set)
        self.track = False
        self.debounce = Debounce(config.contact_ticks)
        self.window: deque[float] = deque(maxlen=config.contact_window)

    def reset(self) -> None:
        self.debounce.reset()
        self.window.clear()

    def step(self, pull_back: float, threshold: float, pulling: bool, settled: bool,
             frozen_time: float, beat: float) -> bool:
        """``pull_back`` (N) is the momentum observer's negated residual over the last tick,
        averaged here over ``contact_window`` ticks; ``threshold`` (N) the contact
        threshold, ``pulling`` the plan and the rotor pulling in, ``settled`` the plan quiet
        long enough for the stricter level, ``frozen_time`` (s) how long the counts have not
        moved, ``beat`` (Hz) the count rate's distance from the nearest multiple of the PWM
        rate (:func:`count_beat`)."""
        c = self.config
        window = self.window
        window.append(pull_back)
        mean = sum(window) / len(window)
        # the thresholds hold for a mean over the whole window: over fewer ticks (a move
        # just started or overtaken) one tick's ripple weighs more (a retarget at 90 mm/s
        # read 0.708 then 0.104 N: a two-tick mean of 0.406 N, past the 0.4 N unsettled level)
        full = len(window) == c.contact_window
        level = threshold if settled else max(threshold, c.contact_unsettled)
        if beat < c.beat_band:
            level = max(level, c.contact_beat)
        if self.track:
            gated = pulling and full and frozen_time < c.contact_frozen and mean > 0.0
            self.ratios[Detector.CONTACT] = mean / level if gated and level > 0.0 else 0.0
        return self.debounce.update(
            pulling and full and mean > level and frozen_time < c.contact_frozen)

    def pulled_back(self, threshold: float) -> bool:
        """The mean pull-back over the last whole contact window (what :meth:`step`
        averages, N) past ``threshold`` (N): something holds the sheet against a rotor
        pulling in, whether or not contact has been declared yet."""
        window = self.window
        return len(window) == self.config.contact_window and \
            sum(window) / len(window) > threshold


class StringBreakTest:
    """STRING_BREAK: the string no longer pulls the sheet. Its slice: ``break_*``,
    ``settle_ticks``, ``beat_band``."""

    def __init__(self, config: DetectorConfig, ratios: dict[Detector, float]) -> None:
        self.config = config
        self.ratios = ratios
        self.track = False
        self.debounce = Debounce(config.break_ticks)
        self.still = Debounce(config.break_still_for)

    def reset(self) -> None:
        """A new move: the rotor's stillness starts over (a break seen persists)."""
        self.still.reset()

    def step(self, model: float, residual: float, estimate: float, speed: float,
             planned_speed: float, steady_ticks: int, friction: float, capped: bool,
             since_paid_out: int, beat: float) -> bool:
        """``model`` (N) the sheet's force at the believed pull, ``residual`` (N) the
        momentum observer's, ``estimate`` (N) the low-pass tension estimate,
        ``speed``/``planned_speed`` (m/s) measured and planned, ``steady_ticks`` the ticks
        since the plan last accelerated past ``quiet_accel`` (:class:`.settling.Settling`),
        ``friction`` (N) the gear friction at the string, ``capped`` the current at its limit
        this tick (then only a rotor pulling in faster than ``break_capped_speed`` can tell),
        ``since_paid_out`` the ticks since the counter last moved outward, ``beat`` (Hz) as
        :meth:`ContactTest.step`'s."""
        c = self.config
        still = self.still.update(abs(speed) < c.break_still_speed
                                  and since_paid_out >= c.break_paid_out_ticks)
        free = not capped or speed >= c.break_capped_speed  # (a capped rotor: only pulling in)
        broken = False
        ratio = 0.0  # (the statistic, for ``track``; 0 where the gates keep it from looking)
        if planned_speed == 0.0:  # holding: the observer is blind (static friction)
            if free and steady_ticks >= c.break_still_ticks and model > c.break_hold_force:
                lurch = max(c.break_residual_fraction * model, c.break_residual_hold_floor)
                broken = (still and estimate < model - friction - c.break_hold_margin) \
                    or residual > lurch
                if self.track:
                    falls = (model - estimate) / (friction + c.break_hold_margin) \
                        if still else 0.0
                    ratio = max(falls, residual / lurch, 0.0)
        elif free and steady_ticks >= c.settle_ticks and model > c.break_move_force \
                and beat >= c.beat_band:
            gone = max(c.break_residual_fraction * model, c.break_residual_floor)
            broken = residual > gone and estimate < model - c.break_move_margin
            if self.track:
                ratio = max(min(residual / gone, (model - estimate) / c.break_move_margin), 0.0)
        if self.track:
            self.ratios[Detector.STRING_BREAK] = ratio
        return self.debounce.update(broken)


class JamTest:
    """JAM: a rigid obstruction. Its slice: ``jam_*``."""

    def __init__(self, config: DetectorConfig, ratios: dict[Detector, float]) -> None:
        self.config = config
        self.ratios = ratios
        self.track = False
        self.debounce = Debounce(config.jam_ticks)

    def reset(self) -> None:
        self.debounce.reset()

    def level(self, tension_limit: float, sheet_force: float) -> float:
        """The tension (N) past which the test reads a jam: ``jam_factor`` times the
        ``tension_limit`` (N), or the ``sheet_force`` (N) where a limit was written below
        what the sheet itself needs (a 0 N limit made the sheet a JAM), and never less than
        ``jam_least_limit``."""
        c = self.config
        return c.jam_factor * max(tension_limit, sheet_force, c.jam_least_limit)

    def step(self, estimate: float, tension_limit: float, sheet_force: float) -> bool:
        """The tension ``estimate`` (N: what is known of it, the least the tension can be)
        past :meth:`level`."""
        level = self.level(tension_limit, sheet_force)
        if self.track:
            self.ratios[Detector.JAM] = estimate / level
        return self.debounce.update(estimate > level)


class UndervoltageTest:
    """UNDERVOLTAGE: the supply below the brown-out level. Its slice: ``undervoltage_ticks``."""

    def __init__(self, config: DetectorConfig) -> None:
        self.debounce = Debounce(config.undervoltage_ticks)

    def step(self, supply: float, level: float) -> bool:
        """The ``supply`` (V) below the brown-out ``level`` (V)."""
        return self.debounce.update(supply < level)


class ObstacleTest:
    """Held short by something the sheet model does not know (the supervision's, no
    detector of the registry: it starts a grip). Its slice: ``settle_ticks``,
    ``break_hold_margin``."""

    def __init__(self, config: DetectorConfig) -> None:
        self.config = config
        self.debounce = Debounce(config.settle_ticks)

    def reset(self) -> None:
        self.debounce.reset()

    def unexplained(self, estimate: float, model: float, friction: float) -> bool:
        """The tension ``estimate`` (N) more than the gear ``friction`` (N) and
        ``break_hold_margin`` above the sheet ``model`` (N): something the model knows
        nothing of holds the sheet (the mirror of a hold's string-break test)."""
        return estimate > model + friction + self.config.break_hold_margin

    def step(self, at_rest: bool, unexplained: bool) -> bool:
        """The plan done, its last planned acceleration ``settle_ticks`` behind (the
        estimate subtracts the plan's, and a plan that ends on a rotor stalled short of it
        ends in a 4 m/s^2 step: 12.8 N of estimate that was never there), the rotor
        ``at_rest`` for ``settle_ticks`` (at rest the estimate settles on the motor's own
        pull, which exceeds the model by no more than the friction unless something holds
        the sheet), and the tension ``unexplained`` (:meth:`unexplained`)."""
        return self.debounce.update(at_rest and unexplained)


class Detectors:
    """The depth task's detectors, one component each (the registry's, by
    :class:`.detector_registry.Detector`), and the supervision's rest and obstacle tests.

    With :attr:`track` set (a test's or report's truth monitor sets it; the board never
    does), each of contact, string break and jam also leaves its statistic in
    :attr:`ratios` as a fraction of its threshold each tick it runs: 1.0 or more is the
    test's condition holding this tick (the debounce then asks for more ticks); 0.0 where
    the test's gates (state, settling, model force) keep it from looking.
    """

    def __init__(self, config: DetectorConfig | None = None) -> None:
        c = self.config = config if config is not None else DetectorConfig()
        self.ratios: dict[Detector, float] = {}
        self.contact = ContactTest(c, self.ratios)
        self.string_break = StringBreakTest(c, self.ratios)
        self.jam = JamTest(c, self.ratios)
        self.undervoltage = UndervoltageTest(c)
        self.arrival = Debounce(c.arrival_ticks)  #: ARRIVAL: the arrive row's debounce
        self.grip_settle = Debounce(c.grip_settle_ticks)  #: GRIP_SETTLE: the settled row's
        # homing's return to dx = 0 ends at rest for as long as an arrival: the PLL reads a
        # creeping rotor's speed through zero for a tick, and a motor switched off then
        # leaves it to creep one more count, whose edge rings the PLL at ~1.8 mm/s; a move
        # started on that ring reads the PLL's lag as 0.55 N of pull-back (a false contact)
        self.home_rest = Debounce(c.arrival_ticks)
        # at rest for the estimate's settling: a rotor that coasts to rest against a capped
        # pull reads its deceleration as tension until the 5 ms filter has forgotten it
        self.obstacle = ObstacleTest(c)
        self._track = False

    @property
    def track(self) -> bool:
        return self._track

    @track.setter
    def track(self, on: bool) -> None:
        self._track = self.contact.track = self.string_break.track = self.jam.track = on

    def reset_motion(self) -> None:
        """A new move or grip: the motion detectors start over."""
        self.contact.reset()
        self.string_break.reset()
        self.jam.reset()
        self.arrival.reset()
        self.home_rest.reset()
        self.obstacle.reset()
        self.grip_settle.reset()
