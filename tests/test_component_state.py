"""Components own their state: a component's fields are written only by its own module; the
rest of the firmware reads them and asks for changes through the component's methods. Found
by walking the firmware's source, not by a marker."""
from __future__ import annotations

import ast
import pathlib

from firmware_source import FIRMWARE, targets_in
#: each component, by the attribute that holds it, and the module that owns it (writes its
#: fields); the rest of the firmware reads them and calls their methods
OWNERS = {"grip_state": "grip", "count_motion": "count_motion", "settling": "settling",
          "active_limit": "active_limit", "encoder": "encoder_decoder",
          "current_loop": "current_loop", "thermal": "current_loop",
          "observer": "tension_observer", "momentum": "tension_observer",
          "depth_loop": "depth_loop", "feedforward": "depth_loop",
          "trajectory": "trajectory", "homing": "homing", "faults": "faults",
          "watchdog": "watchdog", "detectors": "detectors", "store": "param_store",
          "calibration": "calibration"}
#: where the firmware's parts are built anew (a reset)
BUILDERS = {("axis", "power_up"), ("axis", "boot")}


def _component_of(node: ast.expr, aliases: dict[str, str]) -> str | None:
    """The component ``node`` names: ``<anything>.<component>``, or a local name bound to
    one in the same function (``tr = fw.depth_loop.trajectory``)."""
    if isinstance(node, ast.Attribute) and node.attr in OWNERS:
        return node.attr
    if isinstance(node, ast.Name):
        return aliases.get(node.id)
    return None


def _aliases(func: ast.AST) -> dict[str, str]:
    """Local names a function binds to a component (plain and tuple assignments)."""
    found: dict[str, str] = {}
    for node in ast.walk(func):
        if not isinstance(node, ast.Assign):
            continue
        for target in node.targets:
            if isinstance(target, ast.Tuple) and isinstance(node.value, ast.Tuple):
                pairs = list(zip(target.elts, node.value.elts))
            else:
                pairs = [(target, node.value)]
            for name, value in pairs:
                if isinstance(name, ast.Name) and isinstance(value, ast.Attribute) and \
                        value.attr in OWNERS:
                    found[name.id] = value.attr
    return found


def writes_to_components(root: pathlib.Path = FIRMWARE) -> list[tuple[str, str, int]]:
    """Every write to a component's field outside its owner: (module, what, line). A field
    write is ``<anything>.<component>.<field> = ...`` or a write through a local alias of a
    component; rebinding ``fw.<component>`` or ``self.<component>`` anywhere but where a
    reset builds the parts (:data:`BUILDERS`) counts too."""
    found = []
    for path in sorted(root.glob("*.py")):
        module = path.stem
        tree = ast.parse(path.read_text())
        for func in ast.walk(tree):
            if not isinstance(func, (ast.FunctionDef, ast.AsyncFunctionDef)):
                continue
            aliases = _aliases(func)
            for line, target in targets_in(func):
                if isinstance(target, ast.Subscript):  # (x.values[k] = v writes x.values)
                    target = target.value
                if not isinstance(target, ast.Attribute):
                    continue
                part = _component_of(target.value, aliases)
                if part is not None and OWNERS[part] != module:
                    found.append((module, ast.unparse(target), line))
                rebinds = target.attr in OWNERS and isinstance(target.value, ast.Name) and \
                    target.value.id in ("fw", "self") and OWNERS[target.attr] != module
                if rebinds and (module, func.name) not in BUILDERS:
                    found.append((module, ast.unparse(target), line))
    return sorted(set(found), key=lambda f: (f[0], f[2], f[1]))


def test_no_module_writes_another_components_fields():
    assert writes_to_components() == []


def test_the_walk_finds_a_write_from_outside(tmp_path):
    (tmp_path / "motion.py").write_text(
        "def f(fw):\n    fw.grip_state.until, x = 1.0, 2\n    fw.grip_state = None\n"
        "    tr = fw.depth_loop.trajectory\n    tr.v_max = 0.1\n"
        "    fw.store.values[3] = 1.0\n")
    (tmp_path / "grip.py").write_text("def g(fw):\n    fw.grip_state.until = 1.0\n")
    assert writes_to_components(tmp_path) == [("motion", "fw.grip_state.until", 2),
                                              ("motion", "fw.grip_state", 3),
                                              ("motion", "tr.v_max", 5),
                                              ("motion", "fw.store.values", 6)]


def test_the_grip_state_is_one_object_the_firmware_reads():
    from firmware_model.firmware.axis import Firmware
    from firmware_model.firmware.grip import GripState
    fw = Firmware()
    assert isinstance(fw.grip_state, GripState) and fw.grip_state.food_pull is None
    fw.grip_state.food_pull = 5e-3
    fw.grip_state.opened_to(4.95e-3, 0.1e-3)
    assert fw.grip_state.food_pull == 5e-3  # (within the margin: still on the food)
    fw.grip_state.opened_to(4.85e-3, 0.1e-3)
    assert fw.grip_state.food_pull is None


def test_the_active_limit_names_what_held_the_tick():
    from firmware_model.firmware.active_limit import ActiveLimitState
    from protocol.enums import ActiveLimit
    state = ActiveLimitState()
    state.start_tick(hold_capped=False)
    state.position(i_ref=0.5, i_cap=0.5, i_limit=1.0, v=0.0, v_max=0.1, a=0.0, a_max=4.0)
    assert state.limit is ActiveLimit.TENSION  # (the tension cap is below the current limit)
    state.start_tick(hold_capped=False)
    state.position(i_ref=0.1, i_cap=0.5, i_limit=0.5, v=0.1, v_max=0.1, a=0.0, a_max=4.0)
    assert state.limit is ActiveLimit.SPEED
    state.start_tick(hold_capped=True)
    state.grip(i=2.0, i_limit=1.0, asked=1.0, want=1.0, tension_limit=4.0)
    assert state.limit is ActiveLimit.HOLD_CAP  # (the watchdog's cap keeps its name)
    state.start_tick(hold_capped=False)
    state.grip(i=0.1, i_limit=1.0, asked=3.0, want=2.0, tension_limit=2.0)
    assert state.limit is ActiveLimit.TENSION


def test_the_grip_steps_on_typed_inputs_and_returns_its_requests():
    """GripState.step reads only its inputs: an approach that settles starts the relax
    (the settle detector starts over, the still tension taken), the pull comes down by two
    frictions over relax_ticks, and a relaxed grip that settles asks for its row."""
    from firmware_model.firmware.grip import GripInputs, GripState
    state = GripState()
    asked_for = []

    def inputs(settled: bool, v: float = 0.0) -> GripInputs:
        return GripInputs(dx_meas=5e-3, v_meas=v, asked=1.5, limit=4.0, settled=settled,
                          tension_now=lambda: asked_for.append(1) or 1.7, relax_ticks=4,
                          still_speed=1e-3, creep_speed=1.5e-3, friction=0.3,
                          hard_tension=6.0, force_per_amp=18.0, damping=2.0, i_limit=1.0)

    out = state.step(inputs(settled=False, v=0.01))
    assert (out.want, out.restart_settle, out.settled_row) == (1.5, False, False)
    assert out.current == (1.5 + 0.3) / 18.0 - 2.0 * (0.01 - 1.5e-3)
    assert state.food_pull == 5e-3 and state.slip_direction == 1.0
    out = state.step(inputs(settled=True))
    assert out.restart_settle and not out.settled_row and asked_for == [1]
    assert state.still_tension == 1.7 and state.slip_direction == -1.0
    for _ in range(3):
        out = state.step(inputs(settled=False))
    assert state.relief == 1.0 and state.still_tension is None
    assert out.i_ref == (1.5 + 0.3 - 2 * 0.3) / 18.0
    assert state.step(inputs(settled=True)).settled_row
