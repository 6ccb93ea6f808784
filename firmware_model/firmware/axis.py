"""The axis: the firmware image's state machine and commands, composing one module per concern.

:class:`Firmware` holds the parts and the state, and takes the commands; the rest is bound
from the module of its concern: the parameters and limits in force (:mod:`.limits`), the
action each fault takes (:mod:`.fault_actions`), the PWM-rate interrupt (:mod:`.pwm_task`),
position supervision and homing's glue (:mod:`.motion`), grip force control (:mod:`.grip`)
and what the board reports (:mod:`.reporting`); the modes are :mod:`.modes`.

The timer interrupt, every cycle (PWM rate), is ``measure`` (current, encoder PLL,
observers) then ``drive`` (the current loop's duty); every ``pwm_rate/depth_rate`` cycles
the depth-loop task (state machine, trajectory, PID, detectors) runs between the two.

The state (``protocol.enums.State``) and the depth task's mode change only by a row of the
one state table, :mod:`.state_table`, through :meth:`Firmware.enter`; a reset builds the
firmware anew in (BOOT, OFF).
"""
from __future__ import annotations

from collections import deque

from dataclasses import dataclass, field
from typing import NamedTuple

from protocol.enums import Fault, State, StatusFlag

from ..errors import IllegalTransition
from ..sheet.kirigami import DEFAULT_SHEET, Sheet
from . import fault_actions, grip, limits, motion, pwm_task, reporting
from .active_limit import ActiveLimitState
from .calibration import SheetCalibration
from .config import BoardConfig
from .count_motion import CountMotion
from .current_loop import CurrentLoop
from .detectors import Detectors
from .depth_loop import DepthLoop, Feedforward
from .encoder_decoder import EncoderDecoder
from .faults import FaultManager
from .grip import GripState
from .homing import Homing
from .modes import ACTION, FAULT, MODE, STATE, Mode
from .param_store import ParamStore
from .settling import Settling
from .state_table import ROWS, Event
from .tension_observer import STILL_SPEED, MomentumObserver, TensionObserver
from .watchdog import Watchdog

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
        self.power_up()

    def power_up(self) -> None:
        """RAM as at power-up or after a reset: every part built anew from the config (the
        flash, ``store``, is kept), then :meth:`boot`."""
        c = self.config
        self.encoder = EncoderDecoder(c)
        self.current_loop = CurrentLoop(c)
        self.observer = TensionObserver(c)
        self.momentum = MomentumObserver(c)
        self.model_tension = 0.0
        self.feedforward = Feedforward(c, self.sheet)
        self.depth_loop = DepthLoop(c, self.feedforward)
        self.homing = Homing(c, c.homing)
        self.calibration = SheetCalibration(c.calibration)  #: the sheet's calibration sweep
        self.faults = FaultManager()
        self.watchdog = Watchdog()
        self.state = STATE.BOOT  # (a reset: the state table starts here)
        self.mode = MODE.OFF
        #: the most recent rows taken, with the (state, mode) before and after (bounded: a
        #: soak takes hundreds of thousands)
        self.transitions: deque[tuple[Event, tuple[State, Mode], tuple[State, Mode]]] = \
            deque(maxlen=256)
        self.homed = False
        self.cycle = 0
        self.i_ref = 0.0
        self.i_meas = 0.0
        self.supply = 0.0
        self.tension_est = 0.0
        #: N, the momentum observer's residual averaged over the last depth tick
        self.residual = 0.0
        self.dx_meas = 0.0
        self.active_limit = ActiveLimitState()  #: what holds the motion (its module writes it)
        self.contact = False
        self.detectors = Detectors(c.detectors)
        self.grip_state = GripState()  #: the grip's own (:mod:`.grip` writes it)
        self.move_speed = 0.0  # m/s, the speed the move in progress was asked for
        #: the counter's motion (its module writes it)
        self.count_motion = CountMotion(window=c.detectors.emf_window_ticks)
        self.settling = Settling()  #: the settling counts (its module writes them)
        self.new_faults = FAULT.NONE
        self.decimation = c.decimation  # (read every cycle: kept at hand)
        self.duty = 0.0
        self.depth_memo: dict[float, float] = {}  # depth_at's memo, for the current sheet
        # the limits in force, derived from the parameters by :func:`.limits.apply_params`
        # (at boot, below, and at every parameter change)
        self.stroke_limit = 0.0  #: m: the largest pull the sheet may be taken to
        #: m: the largest pull a command may ask for: the stroke limit, or where the limits
        #: in force can pull the sheet no further (:func:`.limits.reach_pull`)
        self.reach_limit = 0.0
        self.impact_impedance = 0.0  #: N s/m: the string's and the rotor's, sqrt(k m)
        self.current_limit_set = 0.0  #: A: current_limit, never above the hard limit
        #: N: the hard tension limit, tension_limit and hold_tension_limit under it
        self.hard_tension = self.tension_limit_set = self.hold_tension_limit_set = 0.0
        self.contact_threshold = 0.0  #: N of pull-back that is contact
        self.grip_force = 0.0  #: N of squeeze a grip holds food at
        self.envelope_on = False  #: pulls are held to the impact envelope
        self.boot()

    def hot(self) -> FirmwareHot:
        return FirmwareHot(self.cycle, self.duty, self.supply, self.i_meas)

    def load_hot(self, *, cycle: int, duty: float, supply: float, i_meas: float) -> None:
        """Load the fields of a :class:`FirmwareHot`."""
        self.cycle, self.duty, self.supply, self.i_meas = cycle, duty, supply, i_meas

    # --- parameters -----------------------------------------------------------------
    def p(self, name: str) -> float:
        """The value (SI) of parameter ``name`` (:func:`.limits.p`)."""
        return limits.p(self, name)

    def apply_params(self) -> None:
        """Push the parameters into the parts and the limits (:func:`.limits.apply_params`)."""
        limits.apply_params(self)

    @property
    def depth_limit(self) -> float:
        return limits.depth_limit(self)

    def current_limit(self) -> float:
        """The current clamp in force, A (:func:`.limits.current_limit`)."""
        return limits.current_limit(self)

    def tension_limit(self) -> float:
        """The tension cap in force, N (:func:`.limits.tension_limit`)."""
        return limits.tension_limit(self)

    # --- lifecycle ------------------------------------------------------------------
    def reboot(self) -> None:
        """Restart as after a reset: fresh RAM (every part rebuilt), the flash kept."""
        self.power_up()

    def boot(self) -> None:
        """Power-up or reboot: load the image, then home."""
        self.faults = FaultManager()
        ok = self.store.boot()
        limits.apply_params(self)
        if not ok:
            fault_actions.raise_fault(self, FAULT.PARAMS_CORRUPT)
        self.watchdog = Watchdog(timeout=limits.p(self, "watchdog_timeout"))
        self.adc_samples: list[int] = []  # BOOT calibrates the current sense's zero first

    def enter(self, event: Event) -> None:
        """Take ``event``'s row of the state table (:data:`.state_table.TABLE`): the one
        place the state and the mode change. A row that would change nothing is no change;
        one taken from a (state, mode) it does not list raises :class:`IllegalTransition`
        (a firmware defect), and nothing changes."""
        row = ROWS[event]
        state, mode = self.state, self.mode
        new = row.after(state, mode)
        if new[0] is state and new[1] is mode:
            return
        if not row.allows(state, mode):
            raise IllegalTransition(f"{event.value} from ({state.name}, {mode.name}) is not "
                                    f"in the state table")
        self.transitions.append((event, (state, mode), new))
        self.state, self.mode = new

    def take_new_faults(self) -> Fault:
        """Faults latched since the last call (the endpoint turns them into fault events)."""
        new, self.new_faults = self.new_faults, FAULT.NONE
        return new

    # --- commands (called by the endpoint after validation) ------------------------------
    def start_homing(self) -> None:
        """Find the home again, from whatever state the sheet and string are in
        (:mod:`.homing`)."""
        self.homed = False
        self.contact = False
        self.grip_state.forget_food()  # (homing opens the sheet all the way)
        self.enter(Event.HOME)
        wound = self.encoder.pulley_position
        self.depth_loop.reset(wound)
        self.homing.start(self.depth_loop.trajectory, wound, self.sheet, self.observer.tau)
        self.settling.unsettle()
        self.detectors.reset_motion()

    def start_calibration(self) -> None:
        """Sweep the sheet to measure its stiffnesses (:mod:`.calibration`): the home is
        void (the sweep trusts no stiffness register), the food forgotten."""
        c = self.config
        self.homed = False
        self.contact = False
        self.grip_state.forget_food()
        self.enter(Event.CALIBRATE)
        wound = self.encoder.pulley_position
        self.depth_loop.reset(wound)
        self.calibration.start(self.depth_loop.trajectory, wound,
                               self.calibration.config.stroke_share * self.stroke_limit,
                               self.tension_limit(), c.friction_force, c.force_per_amp)
        self.settling.unsettle()
        self.detectors.reset_motion()

    def move_to(self, dx: float, speed: float, closing: bool = False) -> None:
        """Start a move to pull ``dx`` (m) at up to ``speed`` (m/s); validated by the caller."""
        tr = self.depth_loop.trajectory
        if self.mode is MODE.GRIP and dx > self.dx_meas:
            # deeper into the food the grip holds: the grip goes on, now toward ``dx``. The
            # food still squeezes, so the stretch must keep coming from the estimate: a
            # position move takes it from the sheet model, short by the squeeze (1.5 N on a
            # grape is 57 um of belief). tests/test_every_move.py guards it
            self.grip_state.go_deeper(dx, self.reported_tension)
            self.move_speed = speed
            self.enter(Event.GRIP_DEEPER)
            return
        if self.mode not in (MODE.POSITION, MODE.CLOSING, MODE.GRIP):
            self.depth_loop.reset(self.dx_meas)
        # from rest, the move waits for still counts (DetectorConfig.start_still_ticks)
        self.settling.start_move(from_rest=self.state is not STATE.MOVING and tr.v == 0.0)
        self.move_speed = speed
        # (every move plans at the acceleration limit; homing plans at its own, and a
        # homing that failed leaves it)
        tr.plan(dx, speed, limits.accel_limit(self))
        self.contact = False
        self.enter(Event.CLOSE if closing else Event.MOVE)
        self.detectors.reset_motion()
        self.settling.unsettle()

    def stop(self) -> None:
        """Stop where it is and hold. A grip stays a grip: the food is still in the spoon,
        and holding it by position would take the string's stretch from the sheet model
        alone, short by the squeeze (1.9 N on a cheese is 73 um of belief)."""
        tr = self.depth_loop.trajectory
        if self.mode is MODE.GRIP:
            self.enter(Event.STOP_GRIP)
            return
        cfg = self.detectors.config
        food_pull = self.grip_state.food_pull
        held_food = food_pull is not None and self.state is STATE.MOVING and \
            self.dx_meas <= food_pull + cfg.food_open_margin \
            + abs(tr.v) * cfg.food_contact_latency
        # An obstacle the model does not know holds the sheet only against a pull in: a
        # rotor paying out moves the sheet off anything that blocks it. A rotor turning is
        # judged by the momentum observer's pull-back, which counts the rotor's own
        # acceleration; the estimate subtracts only the plan's, so it reads a rotor off its
        # plan as tension (opening from a grip on sheet C at 15 mm/s, the released sheet
        # ran the rotor 6 mm/s past the plan: 0.8 N high; a rotor catching up a plan at
        # the current loop's least gain: 1.0 N of estimate on a free sheet at 0.2 N). At
        # rest the observer is blind (static friction), and so is the estimate while the
        # plan still moves (its friction and acceleration are the plan's: a rotor a 0 A
        # current limit held still under a plan paying out at 26 mm/s read 1.6 N): what
        # tells is the drive's own pull past the model and the friction. A hold (HOLDING)
        # is no move: the supervision's obstacle test judges it every tick, at rest and
        # debounced, while the drive's pull of one instant also carries the hold's own
        # corrections (a rotor the PID pulls back after a move's outward overshoot draws
        # the friction and its acceleration on top of the tension: ``docs/DECISIONS.md``).
        # The drive's pull less the plan's acceleration, which the drive feeds forward: a
        # stop while the plan still brakes a rotor all but still at 4 m/s^2 drives 7.7 N
        # into the rotor's deceleration, none of it into the string
        speed = self.encoder.pulley_speed
        moving = self.state is STATE.MOVING
        pressed = moving and (self.detectors.contact.pulled_back(self.contact_threshold)
                              if abs(speed) > STILL_SPEED else
                              self.detectors.obstacle.unexplained(
                                  motion.drive_pull(self) - self.config.reflected_mass * tr.a,
                                  self.model_tension, self.config.friction_force))
        if self.mode in (MODE.POSITION, MODE.CLOSING) and (
                (pressed and speed > -STILL_SPEED) or held_food):
            # pressed against something the sheet model knows nothing of (a jam met too
            # slowly to show as contact), or moving on food a grip held before this move
            # (opening, still on it until food_open_margin short of it, when the board
            # forgets it; pulling in, its contact not shown yet): a position hold would
            # take the stretch from the model, short by what presses (each newton is 38 um
            # of belief); it is contact, as the obstacle test would have found, and the grip
            # holds it. A move that has arrived, or one that pulled on past that pull for
            # longer than contact takes to show, met nothing: a stop holds it where it is
            # (a hold released short of where a grip had held a jam, the jam taken away,
            # then a stop; or a pull at 0.1 mm/s 0.3 mm past it, then a stop: nothing there)
            grip.start_grip(self, max(tr.target, self.dx_meas + cfg.food_open_margin))
            self.enter(Event.STOP_GRIP)
            return
        if self.mode is MODE.OFF:
            self.depth_loop.reset(self.dx_meas)
        else:  # brake along the limiter: the stopping point at full deceleration
            tr.brake()
        self.enter(Event.STOP)
        self.settling.unsettle()  # the estimates settle anew from whatever the last mode drew

    def disable(self) -> None:
        self.grip_state.forget_food()  # (the sheet relaxes open)
        self.current_loop.reset()
        if self.state is STATE.HOMING:
            self.homed = False
        self.enter(Event.DISABLE if ROWS[Event.DISABLE].allows(self.state, self.mode)
                   else Event.DISABLE_STOPPED)

    def causes_present(self) -> Fault:
        """Latched faults whose cause is still there (:func:`.fault_actions.causes_present`)."""
        return fault_actions.causes_present(self)

    def clear_faults(self) -> None:
        """Clear every latched fault (:func:`.fault_actions.clear_faults`)."""
        fault_actions.clear_faults(self)

    # --- the timer interrupt --------------------------------------------------------
    def measure(self, encoder_raw: int, current_adc: int, supply: float) -> bool:
        """The PWM interrupt's first half (:func:`.pwm_task.measure`)."""
        return pwm_task.measure(self, encoder_raw, current_adc, supply)

    def depth_task_if_due(self) -> None:
        """Every ``pwm_rate/depth_rate`` cycles: the depth-loop task, on this cycle's
        estimates."""
        if self.cycle % self.decimation == 0:
            self.depth_task()

    def drive(self) -> tuple[float, bool]:
        """The PWM interrupt's second half: ``(duty, bridge_enabled)``
        (:func:`.pwm_task.drive`)."""
        return pwm_task.drive(self)

    # --- the depth-loop task ----------------------------------------------------------
    def depth_task(self) -> None:
        c = self.config
        mode = self.mode
        enc = self.encoder
        off = mode is MODE.OFF or mode is MODE.BRAKE
        if mode is MODE.GRIP:
            grip.hand_over_estimate(self)
        self.tension_est = 0.0 if off else self.observer.tension
        self.residual = self.momentum.take_mean(self.decimation)
        self.dx_meas = dx = enc.pull(reporting.stretch_tension(self))
        v_meas = enc.vel_est * c.counts_to_pulley  # (enc.pulley_speed)
        # The load the PLL's acceleration and the momentum observer expect (unhomed, the pull
        # means nothing yet, and neither uses it). Gripping, the food pulls back too: the
        # grip's tension is the load (with the sheet's alone the PLL would read a rotor held
        # still by friction as creeping at ~1.4 mm/s, and the grip would brake against it)
        if self.homed:
            load = self.grip_state.tension if mode is MODE.GRIP else self.feedforward.sheet_force(dx)
            self.model_tension = load + c.sheet_viscosity * v_meas
        else:
            self.model_tension = 0.0
        if self.detectors.undervoltage.step(self.supply, c.undervoltage):
            fault_actions.raise_fault(self, FAULT.UNDERVOLTAGE)
        pwm_task.track_count_motion(self)
        if self.watchdog.expired(self.cycle / c.pwm_rate) and \
                FAULT.WATCHDOG not in self.faults.latched:
            fault_actions.raise_fault(self, FAULT.WATCHDOG)
        self.active_limit.start_tick(self.faults.action is ACTION.HOLD_CAPPED)
        mode = self.mode  # (a fault just raised may have stopped the motor)
        if mode is MODE.OFF or mode is MODE.BRAKE:
            self.i_ref = 0.0
            return
        if mode is MODE.HOMING:
            motion.homing_step(self, v_meas)
            return
        if mode is MODE.CALIBRATE:
            motion.calibration_step(self, v_meas)
            return
        if mode is MODE.GRIP:
            grip.grip_step(self, v_meas)
            return
        motion.position_step(self, v_meas)

    def pull_speed_envelope(self, dx: float) -> float:
        """The fastest safe pulling speed (m/s) at pull ``dx`` (m)
        (:func:`.motion.pull_speed_envelope`)."""
        return motion.pull_speed_envelope(self, dx)

    # --- what the status messages report -----------------------------------------------
    @property
    def now(self) -> float:
        return reporting.now(self)

    @property
    def reported_tension(self) -> float:
        return reporting.reported_tension(self)

    def depth_at(self, dx: float) -> float:
        """The sheet's depth (m) at pull ``dx`` (:func:`.reporting.depth_at`)."""
        return reporting.depth_at(self, dx)

    @property
    def depth_est(self) -> float:
        return reporting.depth_est(self)

    @property
    def grip_force_est(self) -> float:
        return reporting.grip_force_est(self)

    @property
    def flags(self) -> StatusFlag:
        return reporting.flags(self)

