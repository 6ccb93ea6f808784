"""The axis: state machine, homing, grasp, fault detection, and the two control rates.

The timer interrupt, every cycle (PWM rate), is ``measure`` (current, encoder PLL,
observers) then ``drive`` (the current loop's duty); every ``pwm_rate/depth_rate`` cycles
the depth-loop task (state machine, trajectory, PID, detectors) runs between the two.

States (``protocol.enums.State``) and the only transitions taken (``LEGAL_TRANSITIONS``):

* BOOT -> HOMING at power-up, after the parameter image is loaded;
* HOMING -> READY when the string takes up tension (``dx`` is set there);
* READY/HOLDING -> MOVING on open, close, set_depth, set_displacement;
* MOVING -> HOLDING at the target, on food contact, or on stop;
* READY/MOVING/HOLDING -> HOMING on home; MOVING/HOLDING -> READY on disable;
* any but BOOT -> FAULT when a blocking fault latches; FAULT -> READY (or HOLDING, after a
  watchdog hold) on clear_faults; any -> BOOT on reboot or power loss.
"""
from __future__ import annotations

import enum
import math
from collections import deque

from dataclasses import dataclass, field
from typing import NamedTuple

from protocol import params as regmap
from protocol.enums import ActiveLimit, Fault, State, StatusFlag

from ..errors import IllegalTransition
from ..sheet.kirigami import DEFAULT_SHEET, Sheet
from .config import BoardConfig
from .current_loop import CurrentLoop
from .detectors import Detectors
from .depth_loop import DepthLoop, Feedforward
from .encoder_decoder import EncoderDecoder
from .enum_members import members
from .faults import UNHOMING, Action, FaultManager
from .homing import HomeFailed, HomeFound, Homing
from .param_store import ParamStore
from .tension_observer import STILL_SPEED, MomentumObserver, TensionObserver
from .watchdog import Watchdog

LEGAL_TRANSITIONS: frozenset[tuple[State, State]] = frozenset({
    (State.BOOT, State.HOMING), (State.BOOT, State.FAULT),
    (State.HOMING, State.READY), (State.HOMING, State.FAULT),
    (State.READY, State.MOVING), (State.READY, State.HOMING), (State.READY, State.FAULT),
    (State.READY, State.HOLDING),
    (State.MOVING, State.HOLDING), (State.MOVING, State.READY), (State.MOVING, State.FAULT),
    (State.MOVING, State.HOMING),
    (State.HOLDING, State.MOVING), (State.HOLDING, State.READY), (State.HOLDING, State.FAULT),
    (State.HOLDING, State.HOMING),
    (State.FAULT, State.READY), (State.FAULT, State.HOLDING), (State.FAULT, State.HOMING),
} | {(s, State.BOOT) for s in State})


class Mode(enum.Enum):
    """What the depth task is doing inside a state."""

    OFF = "motor off (bridge open)"
    BRAKE = "bridge shorting the motor"
    HOMING = "reeling in until taut"
    POSITION = "tracking a pull reference"
    CLOSING = "closing toward close_depth, watching for contact"
    GRIP = "holding food at the grip force"


#: the members as plain attributes, for the code that runs every tick
#: (:mod:`.enum_members`: a ``Mode.OFF`` costs ~90 ns in CPython 3.11)
MODE, STATE, ACTION = members(Mode), members(State), members(Action)
LIMIT, FAULT, FLAG = members(ActiveLimit), members(Fault), members(StatusFlag)


class FirmwareHot(NamedTuple):
    """:class:`Firmware`'s own hot state (its parts have theirs): the cycle counter, the
    last duty (V/V), and the last supply (V) and current (A) measured."""

    cycle: int
    duty: float
    supply: float
    i_meas: float


@dataclass
class Firmware:
    """The flashed image: one object per part, each with its own config and error enum."""

    config: BoardConfig = field(default_factory=BoardConfig)
    store: ParamStore = field(default_factory=ParamStore)
    sheet: Sheet = DEFAULT_SHEET

    def __post_init__(self) -> None:
        c = self.config
        self.encoder = EncoderDecoder(c)
        self.current_loop = CurrentLoop(c)
        self.observer = TensionObserver(c)
        self.momentum = MomentumObserver(c)
        self.model_tension = 0.0
        self.feedforward = Feedforward(c, self.sheet)
        self.depth_loop = DepthLoop(c, self.feedforward)
        self.homing = Homing(c, c.homing)
        self.faults = FaultManager()
        self.watchdog = Watchdog()
        self.state = STATE.BOOT
        #: the most recent state changes (bounded: a soak makes hundreds of thousands)
        self.transitions: deque[tuple[State, State]] = deque(maxlen=256)
        self.mode = MODE.OFF
        self.homed = False
        self.cycle = 0
        self.i_ref = 0.0
        self.i_meas = 0.0
        self.supply = 0.0
        self.tension_est = 0.0
        #: N, the momentum observer's residual averaged over the last depth tick
        self.residual = 0.0
        self.dx_meas = 0.0
        self.active_limit = LIMIT.NONE
        self.contact = False
        self.detectors = Detectors(c.detectors)
        self._grip_tension = 0.0
        self._grip_until = 0.0  # m: the pull a grip may not pass (the target it met food on)
        #: m: the least pull the last grip held its food at, until the sheet opens past it
        #: (the food may then be gone)
        self._food_pull: float | None = None
        self._move_speed = 0.0  # m/s, the speed the move in progress was asked for
        self._last_count = 0  # the encoder count at the last depth tick
        self._emf_travel = 0.0  # m the back-EMF says was wound since the count last moved
        self._count_still = 0  # depth ticks since the count last moved
        self._start_wait: int | None = None  # ticks a move from rest has waited, or None
        #: +1 or -1: which way the rotor last slipped while gripping. A rotor that stopped
        #: moving in was held back by the gear friction: the string pulls its motor's pull
        #: less the friction, and static friction keeps it there (the sheet is massless, the
        #: food a spring: nothing else changes the tension while it is still)
        self._slip_direction = 1.0
        self._quiet = 0  # depth ticks since the trajectory last planned an acceleration
        #: depth ticks since it last planned one above ``quiet_accel`` (the break test's)
        self._steady = 0
        self._new_faults = FAULT.NONE
        self._decim = c.decimation  # (read every cycle: kept at hand)
        self.duty = 0.0
        self._depths: dict[float, float] = {}  # depth_at's memo, for the current sheet
        self.boot()

    def hot(self) -> FirmwareHot:
        return FirmwareHot(self.cycle, self.duty, self.supply, self.i_meas)

    def load_hot(self, *, cycle: int, duty: float, supply: float, i_meas: float) -> None:
        """Load the fields of a :class:`FirmwareHot`."""
        self.cycle, self.duty, self.supply, self.i_meas = cycle, duty, supply, i_meas

    # --- parameters -----------------------------------------------------------------
    def p(self, name: str) -> float:
        return self.store.values[regmap.BY_NAME[name].id]

    def apply_params(self) -> None:
        """Push parameter values into the parts (after boot, set_param, load_defaults)."""
        self.current_loop.kp = self.p("current_kp")
        self.current_loop.ki = self.p("current_ki")
        dl = self.depth_loop
        dl.kp, dl.ki, dl.kd = self.p("depth_kp"), self.p("depth_ki"), self.p("depth_kd")
        self.feedforward.enabled = bool(self.p("feedforward"))
        self.watchdog.timeout = self.p("watchdog_timeout")
        if not (self.state is STATE.HOMING and not self.homed):  # homing plans its own
            dl.trajectory.a_max = self.p("accel_limit")  # (a write mid-homing made it 4 m/s^2
            # from 0.2: the reel reversed faster than the rotor, which read as a stall: JAM)
        sheet = Sheet(self.sheet.name, self.sheet.material, self.sheet.thickness,
                      self.sheet.ribbon_width, self.p("sheet_lx0"), self.p("sheet_ly0"),
                      self.p("sheet_kx"), self.p("sheet_ky"))
        if sheet != self.sheet:
            self.sheet = self.feedforward.sheet = sheet
            self._depths.clear()
        # the limits in force, read every depth tick: kept here, where every parameter
        # change passes (a set_param, a restore, load_defaults, boot)
        self._stroke_limit = self.p("stroke_hard_fraction") * self.sheet.dx_max
        c = self.config
        self._impact_impedance = math.sqrt(c.string_stiffness * c.reflected_mass)  # N s/m
        self._current_limit = min(self.p("current_limit"), self.p("current_hard_limit"))
        cap = self.p("tension_limit")
        self._hard_tension = self.p("tension_hard_limit")
        self._tension_limit = min(cap, self._hard_tension)
        self._hold_tension_limit = min(cap, self.p("hold_tension_limit"), self._hard_tension)
        self._contact_threshold = self.p("contact_threshold")
        self._grip_force = self.p("grip_force")
        self._envelope_on = bool(self.p("impact_envelope"))
        self.store.values[regmap.BY_NAME["stroke_limit"].id] = self.stroke_limit
        self.store.values[regmap.BY_NAME["depth_limit"].id] = self.depth_limit

    @property
    def stroke_limit(self) -> float:
        """Largest pull (m) any command may reach: the hard fraction of ``dx_max``."""
        return self._stroke_limit

    @property
    def depth_limit(self) -> float:
        """Largest depth (m) any command may reach: the depth at :attr:`stroke_limit`."""
        return self.sheet.depth(self.stroke_limit)

    def current_limit(self) -> float:
        """The current clamp in force (A): never above the hard limit. Homing drives at its
        own cap (60 mA, ~1.1 N at the string) whatever ``current_limit`` says: a limit written
        to 0 must not leave the board unable to find its home."""
        if self.mode is MODE.HOMING and not self.homed:
            return self.homing.current_cap
        return self._current_limit

    def tension_limit(self) -> float:
        """The tension cap in force (N): never above the hard limit; after a watchdog trip,
        never above the hold cap either."""
        return self._hold_tension_limit if self.faults.action is ACTION.HOLD_CAPPED \
            else self._tension_limit

    # --- lifecycle ------------------------------------------------------------------
    def reboot(self) -> None:
        """Restart as after a reset: fresh RAM (every part rebuilt), the flash kept."""
        self.__post_init__()

    def boot(self) -> None:
        """Power-up or reboot: load the image, then home."""
        self.faults = FaultManager()
        self._set_state(STATE.BOOT)
        ok = self.store.boot()
        self.apply_params()
        if not ok:
            self._raise(FAULT.PARAMS_CORRUPT)
        self.watchdog = Watchdog(timeout=self.p("watchdog_timeout"))
        self._adc_samples: list[int] = []  # BOOT calibrates the current sense's zero first

    def _set_state(self, new: State) -> None:
        """The one place the state changes; it enforces :data:`LEGAL_TRANSITIONS`."""
        if new is not self.state:
            if (self.state, new) not in LEGAL_TRANSITIONS:
                raise IllegalTransition(f"{self.state} -> {new} is not a legal transition")
            self.transitions.append((self.state, new))
            self.state = new

    def _raise(self, fault: Fault) -> None:
        new = self.faults.raise_(fault)
        if not new:
            return
        self._new_faults |= new
        if self.faults.action in (ACTION.COAST, ACTION.BRAKE):
            self.mode = MODE.OFF if self.faults.action is ACTION.COAST else MODE.BRAKE
            self.current_loop.reset()
        elif self.faults.action is ACTION.HOLD_CAPPED and not self.homed:
            # no shape to hold before the home is known: brake, and let the sheet relax
            self.mode = MODE.BRAKE
            self.current_loop.reset()
        elif self.faults.action is ACTION.HOLD_CAPPED and self.mode is not MODE.OFF:
            self.mode = MODE.POSITION
            self._unsettle()
            self.depth_loop.trajectory.brake()  # (held where full deceleration stops it)
        if self.faults.blocking:
            self._set_state(STATE.FAULT)

    def _unsettle(self) -> None:
        """Something the estimates must settle from anew (a new move, a hold, a grip's
        braking): both settling counts start over."""
        self._quiet = self._steady = 0

    def take_new_faults(self) -> Fault:
        """Faults latched since the last call (the endpoint turns them into fault events)."""
        new, self._new_faults = self._new_faults, FAULT.NONE
        return new

    # --- commands (called by the endpoint after validation) ------------------------------
    def start_homing(self) -> None:
        """Find the home again, from whatever state the sheet and string are in
        (:mod:`.homing`)."""
        self.homed = False
        self.contact = False
        self._food_pull = None  # (homing opens the sheet all the way)
        self._set_state(STATE.HOMING)
        self.mode = MODE.HOMING
        wound = self.encoder.pulley_position
        self.depth_loop.reset(wound)
        self.homing.start(self.depth_loop.trajectory, wound, self.sheet, self.observer.tau)
        self._unsettle()
        self.detectors.reset_motion()

    def move_to(self, dx: float, speed: float, closing: bool = False) -> None:
        """Start a move to pull ``dx`` (m) at up to ``speed`` (m/s); validated by the caller."""
        tr = self.depth_loop.trajectory
        if self.mode is MODE.GRIP and dx > self.dx_meas:
            # deeper into the food the grip holds: the grip goes on, now toward ``dx`` (a
            # position move from here took the stretch from the sheet model at once, 1.5 N
            # short of a grape's squeeze: the belief jumped 57 um ahead of the sheet, and
            # the move "arrived" 54 um short of its target)
            self._grip_until = dx
            self._move_speed = speed
            self._set_state(STATE.MOVING)
            return
        if self.mode not in (MODE.POSITION, MODE.CLOSING, MODE.GRIP):
            self.depth_loop.reset(self.dx_meas)
        # from rest, the move waits for still counts (DetectorConfig.start_still_ticks)
        self._start_wait = 0 if self.state is not STATE.MOVING and tr.v == 0.0 else None
        tr.target = dx
        tr.v_max = self._move_speed = speed
        tr.a_max = self.p("accel_limit")  # (a homing that failed left its own 0.2 m/s^2)
        self.contact = False
        self.mode = MODE.CLOSING if closing else MODE.POSITION
        self.detectors.reset_motion()
        self._unsettle()
        self._set_state(STATE.MOVING)

    def stop(self) -> None:
        """Stop where it is and hold. A grip stays a grip: the food is still in the spoon,
        and holding it by position would take the string's stretch from the sheet model
        alone (a cheese's 1.9 N more made the belief 73 um wrong)."""
        tr = self.depth_loop.trajectory
        if self.mode is MODE.GRIP:
            self._set_state(STATE.HOLDING)
            return
        if self.mode in (MODE.POSITION, MODE.CLOSING) and (
                self._unexplained_tension()
                or self._food_pull is not None):
            # pressed against something the sheet model knows nothing of (a jam met too
            # slowly to show as contact), or pulling in on food a grip held before this move
            # (a stop 20 ms into it, before its contact showed, held 0.86 N of squeeze by the
            # model's stretch: 53 um of belief): a position hold would take the stretch from
            # the model (0.23 N against 2.9 N left the belief 108 um off); it is contact, as
            # the obstacle test would have found, and the grip holds it
            self._start_grip(max(tr.target, self.dx_meas + self.detectors.config.food_open_margin))
            self._set_state(STATE.HOLDING)
            return
        if self.mode is MODE.OFF:
            self.depth_loop.reset(self.dx_meas)
        else:  # brake along the limiter: the stopping point at full deceleration
            tr.brake()
        self.mode = MODE.POSITION
        self._unsettle()  # the estimates settle anew from whatever the last mode drew
        self._set_state(STATE.HOLDING)

    def disable(self) -> None:
        self.mode = MODE.OFF
        self._food_pull = None  # (the sheet relaxes open)
        self.current_loop.reset()
        if self.state is STATE.HOMING:
            self.homed = False
        if self.state in (STATE.MOVING, STATE.HOLDING, STATE.HOMING):
            self._set_state(STATE.READY)

    def causes_present(self) -> Fault:
        """Latched faults whose cause is still there (clear_faults refuses while any is)."""
        present = FAULT.NONE
        latched = self.faults.latched
        if FAULT.OVERCURRENT in latched and abs(self.i_meas) > self.config.overcurrent_trip:
            present |= FAULT.OVERCURRENT
        if FAULT.OVERTEMP in latched and \
                self.current_loop.thermal.rise > self.current_loop.thermal.foldback_start:
            present |= FAULT.OVERTEMP
        if FAULT.UNDERVOLTAGE in latched and self.supply < self.config.undervoltage + 0.2:
            present |= FAULT.UNDERVOLTAGE
        if FAULT.STROKE_LIMIT in latched and self.dx_meas > self.stroke_limit:
            present |= FAULT.STROKE_LIMIT
        if FAULT.PARAMS_CORRUPT in latched and self.store.active_slot is None:
            present |= FAULT.PARAMS_CORRUPT
        return present

    def clear_faults(self) -> None:
        """Clear every latched fault (the caller checked :meth:`causes_present`)."""
        latched = self.faults.latched
        # a watchdog hold keeps its shape (HOLDING); anything else, or a hold before the home
        # was known (braked), clears to READY
        was_holding = self.faults.action is ACTION.HOLD_CAPPED and \
            self.mode not in (MODE.OFF, MODE.BRAKE)
        self.faults.clear()
        if latched & UNHOMING:
            self.homed = False
        self.current_loop.errors = type(self.current_loop.errors).NONE
        self.encoder.errors = type(self.encoder.errors).NONE
        if self.state is STATE.FAULT:
            self._set_state(STATE.HOLDING if was_holding else STATE.READY)

    # --- the timer interrupt --------------------------------------------------------
    def measure(self, encoder_raw: int, current_adc: int, supply: float) -> bool:
        """The PWM interrupt's first half, on this cycle's samples: the ADC zero calibration
        in BOOT (returns False: the bridge stays open); otherwise current, encoder PLL and
        the observers. ``supply`` in V."""
        c = self.config
        self.cycle += 1
        self.supply = supply
        if self.state is STATE.BOOT:
            self._calibrate_adc(current_adc)
            return False
        self.i_meas = self.current_loop.adc_to_amps(current_adc)
        emf_speed = (self.duty * supply - c.resistance * self.i_meas) / c.ke
        tr = self.depth_loop.trajectory
        active = self.mode not in (MODE.OFF, MODE.BRAKE)
        speed = self.encoder.pulley_speed
        # the PLL predicts the acceleration the measured current should give against the
        # model's load, so its speed estimate does not lag a speed change
        net = c.force_per_amp * self.i_meas - self.model_tension
        if abs(speed) > STILL_SPEED:
            net -= math.copysign(c.friction_force, speed) + c.viscous_force_per_speed * speed
        elif abs(net) <= c.friction_force:
            net = 0.0  # at rest and inside the stiction band: nothing accelerates
        else:
            net -= math.copysign(c.friction_force, net)
        accel = net / c.reflected_mass if active and self.homed else 0.0
        self.encoder.update(encoder_raw, emf_speed if active else 0.0, accel)
        speed = self.encoder.pulley_speed
        self.observer.update(self.i_meas, speed, tr.v, tr.a)
        if self.homed and self.mode in (MODE.POSITION, MODE.CLOSING):
            self.momentum.update(self.i_meas, speed, self.model_tension)
        else:
            self.momentum.reset(speed)
        return True

    def depth_task_if_due(self) -> None:
        """Every ``pwm_rate/depth_rate`` cycles: the depth-loop task, on this cycle's
        estimates."""
        if self.cycle % self._decim == 0:
            self.depth_task()

    def drive(self) -> tuple[float, bool]:
        """The PWM interrupt's second half: part errors, then the current loop's duty.
        Returns ``(duty, bridge_enabled)``."""
        self._collect_part_errors()
        if self.mode is MODE.OFF or self.mode is MODE.BRAKE:
            self.duty = 0.0
            return 0.0, self.mode is MODE.BRAKE
        cl = self.current_loop
        cl.limit = self.current_limit()
        duty = cl.update(self.i_ref, self.i_meas, self.encoder.motor_speed, self.supply)
        self._collect_part_errors()
        if self.mode is MODE.OFF or self.mode is MODE.BRAKE:
            duty = 0.0
        self.duty = duty
        return duty, self.mode is not MODE.OFF

    def _calibrate_adc(self, code: int) -> None:
        """BOOT: average the current ADC for 20 ms with the bridge open (zero current), as
        motor drives do at power-up; the mean is the amplifier's offset. Then home."""
        self._adc_samples.append(code)
        if len(self._adc_samples) >= self.config.pwm_rate // 50:
            self.current_loop.zero_code = sum(self._adc_samples) / len(self._adc_samples)
            self.start_homing()

    def _collect_part_errors(self) -> None:
        if not (self.current_loop.errors or self.encoder.errors):
            return  # the common case, kept cheap: no enum arithmetic every cycle
        errs = Fault(int(self.current_loop.errors) | int(self.encoder.errors))
        if errs & ~self.faults.latched:
            self._raise(errs)

    # --- the depth-loop task ----------------------------------------------------------
    def depth_task(self) -> None:
        c = self.config
        mode = self.mode
        enc = self.encoder
        off = mode is MODE.OFF or mode is MODE.BRAKE
        self.tension_est = 0.0 if off else self.observer.tension
        self.residual = self.momentum.take_mean(self._decim)
        self.dx_meas = dx = enc.pull(self._stretch_tension())
        v_meas = enc.vel_est * c.counts_to_pulley  # (enc.pulley_speed)
        # The load the PLL's acceleration and the momentum observer expect (unhomed, the pull
        # means nothing yet, and neither uses it). Gripping, the food pulls back too: the
        # grip's tension is the load (with the sheet's alone the PLL would read a rotor held
        # still by friction as creeping at ~1.4 mm/s, and the grip would brake against it)
        if self.homed:
            load = self._grip_tension if mode is MODE.GRIP else self.feedforward.sheet_force(dx)
            self.model_tension = load + c.sheet_viscosity * v_meas
        else:
            self.model_tension = 0.0
        if self.detectors.undervoltage(self.supply, c.undervoltage):
            self._raise(FAULT.UNDERVOLTAGE)
        self._track_count_motion()
        if self.watchdog.expired(self.cycle / c.pwm_rate) and \
                FAULT.WATCHDOG not in self.faults.latched:
            self._raise(FAULT.WATCHDOG)
        self.active_limit = LIMIT.HOLD_CAP if \
            self.faults.action is ACTION.HOLD_CAPPED else LIMIT.NONE
        mode = self.mode  # (a fault just raised may have stopped the motor)
        if mode is MODE.OFF or mode is MODE.BRAKE:
            self.i_ref = 0.0
            return
        if mode is MODE.HOMING:
            self._homing_step(v_meas)
            return
        if mode is MODE.GRIP:
            self._grip_step(v_meas)
            return
        self._position_step(v_meas)

    def _stretch_tension(self) -> float:
        """The tension (N) used to take the string's stretch out of the pull.

        The sheet model's force at the wound length, not the current-based estimate: static
        friction makes the latter wander by +-0.6 N while holding, which through the stretch
        would move ``dx`` by 25 um and make the loop hunt. While gripping food (the food adds
        to what the model knows, and force control does not hunt) the current-based estimate:
        held still it is the motor's pull, the middle of the +-0.6 N band static friction
        leaves the true tension in, so the stretch errs by at most 23 um (an impact can leave
        the tension 1.2 N past the grip's command, 46 um of stretch)."""
        if self.mode is MODE.GRIP:
            return self.tension_est
        return self.feedforward.sheet_force(self.encoder.pull(0.0)) if self.homed else 0.0

    def _static_pull(self, tension: float) -> float:
        """The motor's pull on the string (N) that holds ``tension`` (N) against the gear
        friction, never more than the hard limit allows with the friction reversed.

        Standing still, static friction takes anything within +-``friction_force``: the same
        pull leaves the string anywhere in ``pull +- friction``. A pull of ``tension +
        friction`` reaches ``tension`` moving in; the hard limit must hold when the friction
        turns round (food pushing back), so the pull stops at ``hard - friction``."""
        ff = self.config.friction_force
        return min(tension + ff, self._hard_tension - ff)

    def _tension_current_cap(self) -> float:
        """Current (A) at which the static string tension reaches the tension limit."""
        c = self.config
        a = self.depth_loop.trajectory.a
        return (self._static_pull(self.tension_limit())
                + c.reflected_mass * (a if a > 0.0 else 0.0)) / c.force_per_amp

    def pull_speed_envelope(self, dx: float) -> float:
        """The fastest pulling speed (m/s) at pull ``dx`` (m) whose impact on anything rigid
        stays inside the hard tension limit.

        A pulling rotor that meets an obstruction brings its momentum into the string before
        any controller can act: about ``v sqrt(k m)`` of tension on top of what the motor
        pulls already (the sheet's force and the gear friction), with ``k`` the string's
        stiffness (a rigid obstacle behind it is the stiffest series) and ``m`` the rotor's
        reflected mass. So ``v <= (F_hard - F_sheet(dx) - F_friction) / sqrt(k m)``, from the
        board's own sheet, string and gear: 19.7 mm/s at rest, 11 mm/s at 10 mm of pull for
        sheet E. Never below 1 mm/s (an impact of 0.2 N), so a move always ends."""
        margin = self._hard_tension - self.feedforward.sheet_force(dx) - \
            self.config.friction_force
        return max(margin / self._impact_impedance, 1e-3)

    def _position_step(self, v_meas: float) -> None:
        dl = self.depth_loop
        tr = dl.trajectory
        if self._envelope_on and tr.target > tr.x:  # pulling in: inside the impact envelope
            tr.v_max = min(self._move_speed, self.pull_speed_envelope(tr.x))
        det = self.detectors
        if self._food_pull is not None and \
                self.dx_meas < self._food_pull - det.config.food_open_margin:
            self._food_pull = None  # opened past where the grip held the food
        if self._start_wait is not None:  # a move from rest, waiting for still counts
            if self.state is not STATE.MOVING or \
                    self._count_still >= det.config.start_still_ticks or \
                    self._start_wait >= det.config.start_wait_ticks:
                self._start_wait = None
            else:
                self._start_wait += 1
        i_limit = self.current_limit()
        i_cap = min(i_limit, self._tension_current_cap())
        self.i_ref = dl.update(self.dx_meas, v_meas, i_cap, -i_limit,
                               advance=self._start_wait is None)
        if self.i_ref >= i_cap:
            self.active_limit = LIMIT.TENSION if i_cap < i_limit else LIMIT.CURRENT
        elif abs(dl.trajectory.v) >= dl.trajectory.v_max > 0:
            self.active_limit = LIMIT.SPEED
        model = self.model_tension  # the sheet's force at dx_meas, and its viscous term
        moving = self.state is STATE.MOVING
        tr = dl.trajectory
        # ms since the last planned acceleration, or the rotor last ran ahead of a moving
        # plan (a PID catching up; a rotor behind the plan may be meeting something, which
        # is what contact is there to see, and a plan at rest has no ahead)
        ahead = (v_meas - tr.v) * math.copysign(1.0, tr.v) > \
            det.config.settle_tracking * abs(tr.v) + det.config.settle_tracking_floor
        self._quiet = self._quiet + 1 if tr.a == 0.0 and (tr.v == 0.0 or not ahead) else 0
        # and since the last the rotor must catch up with: the impact envelope's own easing,
        # 0.013 m/s^2 at 15 mm/s, is none for the break test (with it, a broken string went
        # unseen for a whole pull), but contact keeps its stricter threshold only after
        # none at all (the pull-back of a free 16 mm/s pull reaches 0.11 N)
        quiet_accel = det.config.quiet_accel
        self._steady = self._steady + 1 if -quiet_accel <= tr.a <= quiet_accel else 0
        # Something pulls back beyond the sheet while pulling in (the plan and the rotor
        # both: a rotor still paying out, a plan reversed onto it or a current limit of 0
        # that cannot follow, reads its own motion as pull-back): the momentum observer's
        # residual goes negative. That is contact (food, anything in the way): hold it at the
        # grip force. If what was met is rigid, the grip step sees the tension pass the limit
        # and latches JAM. Set_depth into food therefore grips too, like close.
        if det.contact(-self.residual, self._contact_threshold,
                       self.mode in (MODE.CLOSING, MODE.POSITION) and moving and tr.v > 0.0
                       and v_meas > 0.0,
                       self._quiet >= det.config.settle_ticks, self.encoder.frozen_time):
            self._start_grip(tr.target)
            self._grip_step(v_meas)  # the grip takes over in this very tick (HOLDING once
            return                   # the rotor has come to rest on the food)
        # (at either current limit the plan is not in control: a release its current limit
        # could not brake ran out to 172 mm/s against a plan of 120, and its residual read a
        # string that was there as gone)
        capped = self.i_ref >= i_cap or self.i_ref <= -i_limit
        if det.string_broken(model, self.residual, self.tension_est, v_meas, tr.v,
                             self._steady, self.config.friction_force, capped):
            # Less pull than the sheet needs, and the counts still: either nothing pulls back
            # (the string is gone) or the sheet back-drives a shaft whose counts have frozen.
            # The back-EMF tells them apart: a shaft that turned counts' worth while the
            # counter did not move is the encoder's fault.
            self._raise(FAULT.ENCODER if self._emf_travel > det.config.emf_disagree_travel
                        else FAULT.STRING_BREAK)
            return
        if self.dx_meas > self._stroke_limit + det.config.stroke_margin:
            self._raise(FAULT.STROKE_LIMIT)
            return
        # a tension the sheet model does not explain (an obstacle holding the sheet short,
        # the belief "arrived" on the model's stretch: 2.9 N against a jam left it 108 um
        # past the truth) is no arrival; the obstacle test decides it once settled
        unexplained = self._unexplained_tension()
        # a move whose plan has ended, or a position hold (a stop mid-move pressed on food
        # it had not yet felt as contact: 0.86 N of squeeze held by the model's stretch left
        # the belief 53 um off)
        planned_out = tr.done and (moving or self.state is STATE.HOLDING)
        arrived = det.arrival.update(moving and planned_out and not unexplained
                                     and self._arrived(tr.target, v_meas))
        if det.held_by_obstacle(planned_out and abs(v_meas) < det.config.rest_speed
                                and self._quiet >= det.config.settle_ticks, unexplained):
            # stopped by what the sheet model knows nothing of (a jam met short of the
            # target, not seen as contact on the way: the move stalled there, or "arrived"
            # by a stretch 1.3 N short, 59 um of belief): that is contact, and the grip's
            # stretch comes from the estimate
            self._start_grip(tr.target)
            return
        if arrived:
            self._set_state(STATE.HOLDING)

    def _unexplained_tension(self) -> bool:
        """Something the sheet model knows nothing of holds the sheet
        (:meth:`Detectors.tension_unexplained`, on this tick's estimate and model)."""
        return self.detectors.tension_unexplained(self.tension_est, self.model_tension,
                                                  self.config.friction_force)

    def _start_grip(self, target: float) -> None:
        """Contact, met while pulling in toward pull ``target`` (m): force control from
        here, never past ``target``."""
        self.contact = True
        self.mode = MODE.GRIP
        self._grip_until = target  # a grip never pulls past the move's own target
        self._slip_direction = 1.0  # met while pulling in
        self.detectors.reset_motion()

    def _arrived(self, target: float, v_meas: float) -> bool:
        """At rest within the arrival window of pull ``target`` (m): ``arrival_depth`` of
        depth, or one encoder count of pull where a count is more depth than that (below
        ~1 mm of depth, where depth grows as the square root of the pull)."""
        cfg = self.detectors.config
        if abs(v_meas) >= cfg.rest_speed:
            return False
        if abs(self.dx_meas - target) <= self.config.counts_to_pulley:
            return True
        return self.dx_meas > 0.0 and \
            abs(self.depth_at(self.dx_meas) - self.depth_at(target)) <= cfg.arrival_depth

    def _lever(self, dx: float) -> float:
        """Pull per unit of squeeze, ``lx/ly`` (virtual work through the linkage)."""
        dx = min(max(dx, 0.0), self.sheet.model_top)
        return (self.sheet.lx0 + dx) / self.sheet.width(dx)

    def _grip_step(self, v_meas: float) -> None:
        """Force control: tension = sheet force + grip force through the linkage, damped."""
        c = self.config
        if self.dx_meas >= self._grip_until:
            # it crept to the move's target: nothing held it short (no food, or a contact
            # the residual misread near the stiff end of the stroke, where an ungripped grip
            # used to creep on into STROKE_LIMIT): the move ends at its target
            self.move_to(self._grip_until, self._move_speed)
            self._position_step(v_meas)
            return
        dx = min(max(self.dx_meas, 0.0), self.sheet.model_top)
        sheet_force = self.feedforward.sheet_force(dx)
        want = min(sheet_force + self._grip_force * self._lever(dx), self.tension_limit())
        self._grip_tension = want
        if self._food_pull is None or self.dx_meas < self._food_pull:
            self._food_pull = self.dx_meas  # (the least pull the grip has held the food at)
        if abs(v_meas) > STILL_SPEED:
            self._slip_direction = 1.0 if v_meas > 0.0 else -1.0
        if self.detectors.grip_settled.update(self.state is STATE.MOVING and
                                              abs(v_meas) < self.detectors.config.rest_speed):
            self._set_state(STATE.HOLDING)  # settled on the food: the grip holds
        # brake the rotor's impact, not its creep: below 1.5 mm/s (a count every 4 ms) the
        # PLL's speed is one count's blip, and braking on it makes the grip stick and slip
        # for half a second short of its force
        creep = self.detectors.config.grip_creep_speed
        excess = v_meas - (creep if v_meas > creep else (-creep if v_meas < -creep else v_meas))
        i = self._static_pull(want) / c.force_per_amp - c.grip_damping * excess
        self.i_ref = max(-self.current_limit(), min(i, self.current_limit()))
        self.active_limit = LIMIT.GRIP
        self.depth_loop.trajectory.reset(self.dx_meas)
        self._unsettle()  # braking the rotor is no planned acceleration: nothing is settled
        if self.dx_meas > self._stroke_limit:
            self._raise(FAULT.STROKE_LIMIT)
        if self.detectors.jammed(self.tension_est, self.tension_limit(), sheet_force):
            self._raise(FAULT.JAM)

    def _homing_step(self, v_meas: float) -> None:
        """Homing (:mod:`.homing`) on the wound coordinate, at its current cap; once the home
        is found, back to ``dx = 0`` under position control, then READY."""
        dl = self.depth_loop
        tr = dl.trajectory
        if self.homed:  # returning to dx = 0 after calibration
            self._position_step(v_meas)
            det = self.detectors
            if det.home_rest.update(tr.done and abs(v_meas) < det.config.rest_speed):
                self.mode = MODE.OFF
                self.i_ref = 0.0
                self._set_state(STATE.READY)
            return
        wound = self.encoder.pulley_position
        cap = self.homing.current_cap
        # no sheet model before the home: the feedforward gives friction and inertia only
        self.i_ref = dl.update(wound, v_meas, cap, -cap, with_sheet=False)
        outcome = self.homing.step(tr, wound, v_meas, self.observer.unclamped,
                                   abs(self.i_ref) >= cap)
        if isinstance(outcome, HomeFailed):
            self._raise(outcome.fault)
        elif isinstance(outcome, HomeFound):
            self.encoder.home_offset = outcome.home_offset
            self.homed = True
            self.dx_meas = self.encoder.pull(self._stretch_tension())
            dl.reset(self.dx_meas)
            tr.target = 0.0
            tr.v_max = 2.0 * self.homing.config.reel_speed
            tr.a_max = self.p("accel_limit")

    def _track_count_motion(self) -> None:
        """Since the counter last moved: the depth ticks (a move from rest waits for still
        counts), and the string the back-EMF says the shaft has wound (m, either way):
        counts' worth of it with a still counter is a frozen encoder."""
        c = self.config
        count = self.encoder.extended_count
        if count != self._last_count:
            self._last_count, self._emf_travel, self._count_still = count, 0.0, 0
            return
        self._count_still += 1
        emf = (self.duty * self.supply - c.resistance * self.i_meas) / c.ke  # rad/s
        self._emf_travel += abs(emf) * c.pulley_radius / c.gear_ratio / c.depth_rate

    # --- what the status messages report -----------------------------------------------
    @property
    def now(self) -> float:
        """Board time (s) from its cycle counter."""
        return self.cycle / self.config.pwm_rate

    @property
    def reported_tension(self) -> float:
        """Tension for the status (N), an estimate (``protocol/SPEC.md`` gives each error).
        Moving under position control: the sheet model's force less the momentum observer's
        residual (what pulls back beyond the model); homing: the current-based low-pass
        estimate; still or holding without food: the model's, since static friction then
        hides the truth (and a rotor settling into a hold draws braking current that is no
        tension); gripping food: the current-based estimate, and held still the motor's pull
        less the friction the way the rotor last slipped (the model knows nothing of the
        food)."""
        if self.mode in (MODE.OFF, MODE.BRAKE):
            return self._stretch_tension() if self.homed else 0.0
        if self.mode is MODE.GRIP:
            if abs(self.encoder.pulley_speed) > STILL_SPEED:
                return self.tension_est
            return max(0.0, self.tension_est
                       - self._slip_direction * self.config.friction_force)
        if self.state is STATE.HOLDING or abs(self.encoder.pulley_speed) < STILL_SPEED:
            return self._stretch_tension()
        if self.homed and (self.mode is MODE.POSITION or self.mode is MODE.CLOSING):
            # the momentum observer sees the rotor's real acceleration, where the low-pass
            # estimate subtracts the planned one: 0.07 N median error moving, not 0.4 N
            return max(0.0, self.model_tension - self.residual)
        return self.tension_est

    def depth_at(self, dx: float) -> float:
        """The sheet's depth (m) at pull ``dx`` (m), clamped into the model's domain.

        Remembered per pull (64 at most): a status reports the same target, and while holding
        the same pull, many times over; a catenary solve costs ~3 us."""
        depth = self._depths.get(dx)
        if depth is None:
            if len(self._depths) >= 64:
                self._depths.clear()
            depth = self._depths[dx] = float(self.sheet.depth(
                min(max(dx, 0.0), self.sheet.last_pull)))
        return depth

    @property
    def depth_est(self) -> float:
        """The believed depth (m); 0 until homed (the pull means nothing before the home)."""
        return self.depth_at(self.dx_meas) if self.homed else 0.0

    @property
    def grip_force_est(self) -> float:
        """Squeeze on food (N), an estimate: the reported tension less the sheet model's
        force, through the linkage (``lx/ly``); 0 without contact."""
        if not self.contact:
            return 0.0
        dx = min(max(self.dx_meas, 0.0), self.sheet.model_top)
        residual = self.reported_tension - self.feedforward.sheet_force(dx)
        return max(0.0, residual / self._lever(dx))

    @property
    def flags(self) -> StatusFlag:
        f = FLAG.NONE
        if self.homed:
            f |= FLAG.HOMED
        if self.contact:
            f |= FLAG.CONTACT
        if self.mode is not MODE.OFF:
            f |= FLAG.MOTOR_ENABLED
        if self.feedforward.enabled:
            f |= FLAG.FEEDFORWARD
        if self.store.dirty:
            f |= FLAG.PARAMS_DIRTY
        return f
