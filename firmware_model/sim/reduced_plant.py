"""The reduced order's plant tick as one call: :meth:`Plant.step_with_current`, bit for bit.

:meth:`Plant.step_with_current` steps the shaft, string and sheet over a depth tick through
the parts' methods: the kicks, the string step, its taut solve, the loads, twice each. The
tick :func:`plant_tick` builds does the string step's floating-point operations in the same
order, inline, on the plant's constants bound once, and remembers the load at the pull it
ended on (:meth:`Plant.load_force` would); the kicks stay :meth:`DCMotor.kick`. What is rare
goes to the parts' own methods: a slack string drawn taut (:meth:`Plant.taut_onset`), food
touched or let go (:meth:`Plant.contact_step`), a rigid string (the whole step).
``Simulator(fused=False)`` runs the reference, and ``tests/test_reduced_order.py`` holds the
two to the same bits, on every scene and from random states.
"""
from __future__ import annotations

from typing import Callable

from ..kernels import taut_step
from ..plant import Plant

#: ``tick(current, current_end, dt, enabled)``: as :meth:`Plant.step_with_current`
PlantTick = Callable[[float, float, float, bool], None]


def plant_tick(plant: Plant) -> PlantTick:
    """``plant``'s tick on its constants now: build it again when a part changes (a scene
    event between two :meth:`Simulator.step` calls: food, a jam, a break)."""
    if plant.fidelity.string != "elastic":
        return plant.step_with_current
    s, m = plant.state, plant.motor
    kt, kick = m.kt, m.kick
    substeps = range(plant.fidelity.substeps)
    n = plant.fidelity.substeps
    ratio, radius, to_motor = plant.gearbox.ratio, plant.pulley.radius, \
        plant.tension_to_torque
    ks, cs, c, off = (plant.string.stiffness, plant.string.damping, plant.load.viscosity,
                      plant.string_offset)
    string = plant.string
    load_force, taut_onset, contact_step = plant.load_force, plant.taut_onset, \
        plant.contact_step
    # without food, a pull short of the stops loads the sheet alone (SheetLoad.static_force)
    sheet_terms = plant.load.sheet.load_terms if plant.food is None else None
    lim = plant.load.limit()

    def load(dx: float) -> tuple[float, float, float]:
        """Plant.load_force at ``dx``."""
        if sheet_terms is not None and dx <= lim:
            f, k, _ = sheet_terms(dx if dx > 0.0 else 0.0)
            return f, k, 0.0
        return load_force(dx)

    # the load at the pull the last tick ended on (what Plant.load_force would remember)
    last_dx, last_load = None, (0.0, 0.0, 0.0)

    def tick(current: float, current_end: float, dt: float, enabled: bool = True) -> None:
        nonlocal last_dx, last_load
        h = dt / n
        half_h = h * 0.5
        k_taut, k_slack = (c + cs) / h, c / h
        torque = kt * current if enabled else 0.0
        for _ in substeps:
            w_half = kick(s.speed, torque - s.tension * to_motor, half_h)
            s.angle += h * w_half
            out = s.output_angle = s.angle / ratio
            p_old = plant.last_pulley_position
            p = radius * out
            plant.last_pulley_position = p
            # Plant.string_step: taut (Plant._taut), else slack (or drawn taut, or broken)
            dx = s.dx
            g, gk, squeeze0 = last_load if dx == last_dx else load(dx)
            broken = string.broken
            taut = False
            if not broken:
                delta, stretch, tension = taut_step(ks, cs, k_taut, p - dx + off, p - p_old, h,
                                                    g, gk)
                taut = stretch > 0.0 and tension > 0.0 and dx + delta >= 0.0
            if taut:
                last_dx = new = dx + delta
                last_load = load(new)
                squeeze = last_load[2]
                if (squeeze > 0.0) != (squeeze0 > 0.0):  # food touched or let go meanwhile
                    s.dx, s.tension, s.squeeze = contact_step(dx, delta, tension, p_old, p, h)
                else:
                    s.dx, s.tension, s.squeeze = new, tension, squeeze
            else:
                new = dx - g / (gk + k_slack)
                new = new if new > 0.0 else 0.0
                tension = 0.0
                if not broken and p - new + off > 0.0 and p_old - dx + off <= 0.0:
                    new, tension = taut_onset(dx, g, gk, p_old, p, h)
                last_dx, last_load = new, load(new)
                s.dx, s.tension, s.squeeze = new, tension, last_load[2]
            s.speed = kick(w_half, torque - s.tension * to_motor, half_h)
        s.current = current_end if enabled else 0.0

    return tick
