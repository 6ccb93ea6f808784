"""Components own their state: a component's fields are written only by its own module; the
rest of the firmware reads them and asks for changes through the component's methods. Found
by walking the firmware's source, not by a marker."""
from __future__ import annotations

import ast
import pathlib

from firmware_source import FIRMWARE, assignment_targets
#: each component, by the Firmware attribute that holds it, and the module that owns it
OWNERS = {"grip_state": "grip", "count_motion": "count_motion", "settling": "settling",
          "active_limit": "active_limit"}


def writes_to_components(root: pathlib.Path = FIRMWARE) -> list[tuple[str, str, int]]:
    """Every write to a component's field outside its owner: (module, what, line). A field
    write is ``<anything>.<component>.<field> = ...``; rebinding ``<x>.<component>`` itself
    anywhere but ``axis.power_up`` counts too."""
    found = []
    for module, func, line, target in assignment_targets(root):
        if not isinstance(target, ast.Attribute):
            continue
        inner = target.value
        if isinstance(inner, ast.Attribute) and inner.attr in OWNERS and \
                OWNERS[inner.attr] != module:
            found.append((module, ast.unparse(target), line))
        if target.attr in OWNERS and (module, func) != ("axis", "power_up"):
            found.append((module, ast.unparse(target), line))
    return found


def test_no_module_writes_another_components_fields():
    assert writes_to_components() == []


def test_the_walk_finds_a_write_from_outside(tmp_path):
    (tmp_path / "motion.py").write_text(
        "def f(fw):\n    fw.grip_state.until, x = 1.0, 2\n    fw.grip_state = None\n")
    (tmp_path / "grip.py").write_text("def g(fw):\n    fw.grip_state.until = 1.0\n")
    assert writes_to_components(tmp_path) == [("motion", "fw.grip_state.until", 2),
                                              ("motion", "fw.grip_state", 3)]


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
