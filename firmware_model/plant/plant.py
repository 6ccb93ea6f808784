"""The plant, stepped once per cycle: bridge, motor, gearbox, pulley, string, sheet, food.

Integrators, chosen per part (the hard cases are in ``tests/test_plant.py``):

* **Electrical** (R-L with back-EMF): the exact zero-order-hold solution over the step, with
  the speed held at its mid-step value. Stable for any step, exact for constant speed.
  ``quasi_static`` drops ``L`` (``i = (v - ke w)/R``): errs by the L/R lag (0.125 ms).
* **Motor shaft**: Stormer-Verlet kick-drift-kick (second order in position: symplectic
  Euler alone puts the position half a step ahead, 6 um at 0.12 m/s) with stick-slip Coulomb
  friction (:meth:`DCMotor.kick`: a shaft at rest stays while static friction holds, and a
  kick through zero turns friction round at the zero). Stable while ``w_n dt < 2``; the
  stiffest case, a 1e6 N/m string on the reflected inertia, has ``w_n dt = 0.072``.
* **String and sheet**: the sheet is massless, so its pull ``dx`` follows from the force
  balance ``T(p - dx) = Ft(dx) + c dx' + food(dx)``. It is solved implicitly (one linearised
  backward-Euler step of ``dx``, which is exact for the string's linear spring and damper);
  the sheet's ~20 us relaxation against the string would need substeps explicitly. The
  unilateral string is handled by solving the taut case and falling back to slack (T = 0)
  when the taut solution would pull with negative tension; a slack string drawn taut within
  the step is split at the moment it goes taut (:meth:`Plant.taut_onset`).

Against the same plant at 10 substeps, replaying a scene's inputs, the pull errs by 0.4 um
and the tension by 0.1 mN at most (``kirispoon report speed``); that reference is within
2e-8 m of ``solve_ivp`` Radau at rtol 1e-10 on :mod:`.continuous`.
* ``rigid`` string: ``dx = p`` whenever taut (no string states); right for slow scenes,
  wrong for impacts, where the string's stretch sets the peak tension.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

from .. import hot_state as role
from ..errors import ConfigError
from ..kernels import food_load_terms, taut_step
from .current_sense import CurrentSense
from .encoder import Encoder
from .food import FoodItem
from .gearbox import Gearbox
from .hbridge import HBridge
from .motor import DCMotor
from .pulley import Pulley
from .sheet_load import SheetLoad
from .string import String


@dataclass(frozen=True)
class Fidelity:
    """What a scene computes. Each choice's cost and error are in ``kirispoon report speed``.

    ``electrical``: ``"dynamic"`` (exact R-L step) or ``"quasi_static"`` (no inductance).
    ``string``: ``"elastic"`` or ``"rigid"``. ``friction``: Coulomb and viscous on or off.
    ``sensor_noise``: ADC noise and offset, and encoder jitter, on or off. ``substeps``: plant steps per
    firmware cycle (the reference runs use 10), or per depth tick at the depth rate.
    ``rate``: ``"pwm"`` steps plant and board every PWM period (10 kHz); ``"depth"`` is the
    reduced order, once a depth tick (1 kHz), with the current loop's closed-loop response
    in place of its 10 kHz steps (:mod:`firmware_model.sim.reduced_cycle` says what it
    leaves out).
    """

    electrical: str = "dynamic"
    string: str = "elastic"
    friction: bool = True
    sensor_noise: bool = False
    substeps: int = 1
    rate: str = "pwm"

    def __post_init__(self) -> None:
        if self.electrical not in ("dynamic", "quasi_static"):
            raise ConfigError(f"electrical must be 'dynamic' or 'quasi_static', got "
                             f"{self.electrical!r}")
        if self.string not in ("elastic", "rigid"):
            raise ConfigError(f"string must be 'elastic' or 'rigid', got {self.string!r}")
        if self.rate not in ("pwm", "depth"):
            raise ConfigError(f"rate must be 'pwm' or 'depth', got {self.rate!r}")
        if not (isinstance(self.substeps, int) and self.substeps >= 1):
            raise ConfigError(f"substeps must be an integer >= 1, got {self.substeps!r}")


#: the fidelities a board or a scene names on the command line: the 10 kHz default, and the
#: reduced order at the depth-loop rate (:mod:`firmware_model.sim.reduced_cycle`)
FIDELITIES: dict[str, Fidelity] = {"default": Fidelity(), "reduced": Fidelity(rate="depth")}


class PlantHot(NamedTuple):
    """:class:`Plant`'s hot state: its :class:`PlantState` and the pulley's position."""

    current: float
    speed: float
    angle: float
    output_angle: float
    dx: float
    tension: float
    squeeze: float
    last_pulley_position: float


@dataclass
class PlantState:
    """The physical state, SI: ``current`` A, ``speed`` rad/s and ``angle`` rad at the motor
    shaft, ``output_angle`` rad at the pulley, ``dx`` m sheet pull, ``tension`` N,
    ``squeeze`` N on the food. Every field is hot (:class:`PlantHot` carries them)."""

    current: float = role.hot(0.0)
    speed: float = role.hot(0.0)
    angle: float = role.hot(0.0)
    output_angle: float = role.hot(0.0)
    dx: float = role.hot(0.0)
    tension: float = role.hot(0.0)
    squeeze: float = role.hot(0.0)


@dataclass
class SensorReadings:
    """What a microcontroller sees: the raw encoder counter, the current ADC code, and the
    supply voltage (V) from its divider."""

    encoder: int
    current_adc: int
    supply_voltage: float


@dataclass
class Plant:
    """All parts, and one :meth:`step` per cycle of ``dt`` seconds.

    ``string_offset`` (m) is the string's stretch with pulley and sheet both at 0: 0 is just
    taut, negative is slack (the boot-slack scene), positive a preload.
    """

    dt: float = role.config(1e-4)
    hbridge: HBridge = role.config(default_factory=HBridge)
    motor: DCMotor = role.config(default_factory=DCMotor)
    gearbox: Gearbox = role.config(default_factory=Gearbox)
    pulley: Pulley = role.config(default_factory=Pulley)
    string: String = role.config(default_factory=String)
    load: SheetLoad = role.config(default_factory=SheetLoad)
    encoder: Encoder = role.config(default_factory=Encoder)  #: (its own record)
    current_sense: CurrentSense = role.config(default_factory=CurrentSense)
    food: FoodItem | None = role.config(None)
    fidelity: Fidelity = role.config(default_factory=Fidelity)
    string_offset: float = role.config(0.0)
    #: (hot, all of it: :class:`PlantHot` carries it with the pulley's position)
    state: PlantState = role.hot(default_factory=PlantState)
    #: when a list, every step appends its ``(duty, enabled)``: the firmware's zero-order-hold
    #: outputs, which replayed through another plant show that plant's error
    input_log: list[tuple[float, bool]] | None = role.config(None)
    # derived constants, computed once
    substep_dt: float = role.config(0.0, init=False)            #: s, one plant substep
    current_decay_factor: float = role.config(0.0, init=False)  #: R-L decay over a substep
    tension_to_torque: float = role.config(0.0, init=False)     #: N*m at the motor per N
    #: m, the pulley's position at the end of the last substep (the string's step starts
    #: from it)
    last_pulley_position: float = role.hot(0.0, init=False)
    #: :meth:`load_force`'s last answer and what it depends on: a memo, no state (whoever
    #: steps the plant, a value it returns is the one it would compute)
    _load_key: tuple | None = role.config(None, init=False, repr=False, compare=False)
    _load_terms: tuple[float, float, float] = role.config((0.0, 0.0, 0.0), init=False,
                                                          repr=False, compare=False)

    def hot(self) -> PlantHot:
        s = self.state
        return PlantHot(s.current, s.speed, s.angle, s.output_angle, s.dx, s.tension,
                        s.squeeze, self.last_pulley_position)

    def load_hot(self, *, current: float, speed: float, angle: float, output_angle: float,
                 dx: float, tension: float, squeeze: float,
                 last_pulley_position: float) -> None:
        """Load the fields of a :class:`PlantHot`."""
        s = self.state
        s.current, s.speed, s.angle, s.output_angle, s.dx, s.tension, s.squeeze = \
            current, speed, angle, output_angle, dx, tension, squeeze
        self.last_pulley_position = last_pulley_position

    def __post_init__(self) -> None:
        if not self.fidelity.sensor_noise:  # an ideal sensor set: no jitter, noise or offset
            self.encoder.noise_counts = 0.0
            self.current_sense.noise = 0.0
            self.current_sense.offset = 0.0
        if not self.fidelity.friction:
            self.motor.coulomb = 0.0
            self.motor.viscous = 0.0
        self.substep_dt = self.dt / self.fidelity.substeps
        self.current_decay_factor = self.motor.current_decay(self.substep_dt)
        self.tension_to_torque = self.pulley.radius / (self.gearbox.ratio * self.gearbox.efficiency)
        self.last_pulley_position = self.pulley_position
        # (set here, not by the field's default alone: a compiled dataclass leaves a field
        # with init=False unset)
        self._load_key, self._load_terms = None, (0.0, 0.0, 0.0)

    # --- the load seen through the string -----------------------------------------------
    def load_force(self, dx: float) -> tuple[float, float, float]:
        """``(force, slope, squeeze)``: sheet (with stops) plus food, at pull ``dx``.

        The last answer is remembered with what it depends on: a string step ends by asking
        at its new pull, and the next step begins by asking there again."""
        load = self.load
        food = self.food
        key = (dx, food, load.jam_at, load.sheet)
        if key == self._load_key:
            return self._load_terms
        f, k, ly = load.static_force(dx)
        # (food as wide as the sheet at rest or wider cannot sit between its ribbons: it lies
        # on the sheet, which closes under it without a squeeze)
        if food is None or food.width >= load.sheet.ly0 or (squeeze := food.squeeze(ly)) == 0.0:
            terms = (f, k, 0.0)
        else:
            terms = (*food_load_terms(f, k, load.sheet.lx0, dx, ly, food.width,
                                      food.stiffness), squeeze)
        self._load_key, self._load_terms = key, terms
        return terms

    def string_step(self, s: PlantState, p_old: float, p: float, h: float) -> None:
        """Advance ``dx``, ``tension`` and ``squeeze`` implicitly to pulley position ``p``."""
        g, gk, squeeze0 = self.load_force(s.dx)
        c = self.load.viscosity
        string = self.string
        off = self.string_offset
        if self.fidelity.string == "rigid" and not string.broken:
            target = p + off
            relax = -g / (gk + c / h)
            if target >= s.dx + relax and target >= 0.0:
                new = target
                g2, _, squeeze = self.load_force(new)
                s.tension = max(0.0, g2 + c * (new - s.dx) / h)
                s.dx, s.squeeze = new, squeeze
                return
        elif not string.broken:
            delta, stretch, tension = self._taut(s.dx, g, gk, p_old, p, h)
            if stretch > 0.0 and tension > 0.0 and s.dx + delta >= 0.0:
                squeeze = self.load_force(s.dx + delta)[2]
                if (squeeze > 0.0) != (squeeze0 > 0.0):  # food touched or let go meanwhile
                    s.dx, s.tension, s.squeeze = self.contact_step(s.dx, delta, tension,
                                                                    p_old, p, h)
                else:
                    s.dx, s.tension, s.squeeze = s.dx + delta, tension, squeeze
                return
        # slack (or broken): the sheet relaxes on its own, against its viscosity
        new = s.dx - g / (gk + c / h)
        new = new if new > 0.0 else 0.0
        tension = 0.0
        if not string.broken and self.fidelity.string == "elastic" and \
                p - new + off > 0.0 and p_old - s.dx + off <= 0.0:
            new, tension = self.taut_onset(s.dx, g, gk, p_old, p, h)
        s.dx = new
        s.tension = tension
        s.squeeze = self.load_force(s.dx)[2]

    def _taut(self, dx: float, g: float, gk: float, p_from: float, p: float,
              h: float) -> tuple[float, float, float]:
        """The taut string over ``h`` s as the pulley goes ``p_from -> p``: the backward-Euler
        step of the sheet's pull, ``(delta, stretch, tension)`` at its end (m, m, N)."""
        cs = self.string.damping
        return taut_step(self.string.stiffness, cs, (self.load.viscosity + cs) / h,
                         p - dx + self.string_offset, p - p_from, h, g, gk)

    def contact_step(self, dx: float, delta: float, tension: float, p_old: float, p: float,
                      h: float) -> tuple[float, float, float]:
        """The taut step again, linearised where the first one ended: the food's contact
        is a kink in the load, and a step linearised on one side of it misses the other
        side's stiffness (a few mN at the touch). One Newton step on the backward-Euler
        balance. Returns ``(dx, tension, squeeze)``."""
        ks, cs, c = self.string.stiffness, self.string.damping, self.load.viscosity
        g1, gk1, _ = self.load_force(dx + delta)
        s_pred = p - dx + self.string_offset
        residual = ks * (s_pred - delta) + cs * ((p - p_old) - delta) / h - c * delta / h - g1
        new = delta + residual / (ks + (c + cs) / h + gk1)
        stretch = s_pred - new
        new_tension = ks * stretch + cs * ((p - p_old) - new) / h
        if stretch > 0.0 and new_tension > 0.0 and dx + new >= 0.0:
            delta, tension = new, new_tension
        return dx + delta, tension, self.load_force(dx + delta)[2]

    def taut_onset(self, dx: float, g: float, gk: float, p_old: float, p: float,
                    h: float) -> tuple[float, float]:
        """A slack string drawn taut within the step: slack up to the moment its stretch
        crosses zero (linear in the step), taut after it. Returns ``(dx, tension)``.

        Without this the onset waits for the step's end: a tension of a few mN a cycle
        late, and near the rest pull (``depth ~ sqrt(dx)``) tens of um of depth."""
        c = self.load.viscosity
        off = self.string_offset
        slack_end = dx - g / (gk + c / h)
        s0, s1 = p_old - dx + off, p - max(slack_end, 0.0) + off
        theta = s0 / (s0 - s1)
        if theta >= 1.0:  # taut at the step's very end (s1 below s0's rounding): no time taut
            return max(slack_end, 0.0), 0.0
        mid = dx - g / (gk + c / (theta * h)) if theta > 0.0 else dx
        mid = mid if mid > 0.0 else 0.0
        p_mid = p_old + theta * (p - p_old)
        g2, gk2, _ = self.load_force(mid)
        delta, stretch, tension = self._taut(mid, g2, gk2, p_mid, p, (1.0 - theta) * h)
        if stretch > 0.0 and tension > 0.0 and mid + delta >= 0.0:
            return mid + delta, tension
        return max(slack_end, 0.0), 0.0

    # --- one cycle --------------------------------------------------------------------
    def step(self, duty: float, enabled: bool = True) -> None:
        """Advance one cycle with PWM ``duty`` in [-1, 1]; ``enabled=False`` coasts (open
        bridge: no current)."""
        if self.input_log is not None:
            self.input_log.append((duty, enabled))
        s = self.state
        m = self.motor
        h = self.substep_dt
        ratio, radius = self.gearbox.ratio, self.pulley.radius
        backlash = self.gearbox.backlash
        for _ in range(self.fidelity.substeps):
            if not enabled:
                s.current = 0.0  # the bridge opened at the step's start
            # Stormer-Verlet, kick-drift-kick: half a step of the torque at the start ...
            w_half = m.kick(s.speed, m.kt * s.current - s.tension * self.tension_to_torque, h * 0.5)
            s.angle += h * w_half
            if enabled:  # ... the electrical step over the drift, at the mid-step speed ...
                v = self.hbridge.terminal_voltage(duty, s.current)
                i_inf = (v - m.ke * w_half) / m.resistance
                s.current = i_inf if self.fidelity.electrical == "quasi_static" else \
                    i_inf + (s.current - i_inf) * self.current_decay_factor
            shaft_out = s.angle / ratio
            if backlash:
                half = backlash / 2.0
                if shaft_out - s.output_angle > half:
                    s.output_angle = shaft_out - half
                elif s.output_angle - shaft_out > half:
                    s.output_angle = shaft_out + half
                out = s.output_angle
            else:
                out = s.output_angle = shaft_out
            p_old = self.last_pulley_position
            p = radius * out
            self.last_pulley_position = p
            self.string_step(s, p_old, p, h)
            # ... and half a step of the torque at the end
            s.speed = m.kick(w_half, m.kt * s.current - s.tension * self.tension_to_torque, h * 0.5)

    def step_with_current(self, current: float, current_end: float, dt: float,
                          enabled: bool = True) -> None:
        """Advance the shaft, string and sheet by ``dt`` s (a depth tick) with the winding's
        ``current`` (A, its mean over the step) given, in ``substeps`` Störmer-Verlet steps
        with the implicit string step, as :meth:`step` does; the winding ends at
        ``current_end`` (A). ``enabled=False``: the bridge is open (no current)."""
        s = self.state
        m = self.motor
        n = self.fidelity.substeps
        h = dt / n
        ratio, radius = self.gearbox.ratio, self.pulley.radius
        torque = m.kt * current if enabled else 0.0
        for _ in range(n):
            w_half = m.kick(s.speed, torque - s.tension * self.tension_to_torque, h * 0.5)
            s.angle += h * w_half
            out = s.output_angle = s.angle / ratio
            p_old = self.last_pulley_position
            p = radius * out
            self.last_pulley_position = p
            self.string_step(s, p_old, p, h)
            s.speed = m.kick(w_half, torque - s.tension * self.tension_to_torque, h * 0.5)
        s.current = current_end if enabled else 0.0

    def sense(self) -> SensorReadings:
        """The sensor readings the firmware gets this cycle."""
        s = self.state
        return SensorReadings(self.encoder.counts(s.angle), self.current_sense.read(s.current),
                              self.hbridge.supply(s.current))

    @property
    def pulley_position(self) -> float:
        """String wound onto the pulley since power-up (m)."""
        return self.pulley.radius * self.state.output_angle

    def energy(self) -> float:
        """Stored mechanical + magnetic energy (J): rotor, inductor, string spring."""
        s = self.state
        stretch = self.pulley_position - s.dx + self.string_offset
        spring = 0.5 * self.string.stiffness * stretch * stretch if stretch > 0 and \
            not self.string.broken and self.fidelity.string == "elastic" else 0.0
        return (0.5 * self.motor.inertia * s.speed ** 2
                + 0.5 * self.motor.inductance * s.current ** 2 + spring)
