"""Components own their state: a component's fields are written only by its own module; the
rest of the firmware reads them and asks for changes through the component's methods. Found
by walking the firmware's source, not by a marker."""
from __future__ import annotations

import ast
import pathlib

import firmware_model

FIRMWARE = pathlib.Path(firmware_model.__file__).parent / "firmware"
#: each component, by the Firmware attribute that holds it, and the module that owns it
OWNERS = {"grip_state": "grip"}


def _targets(node: ast.AST) -> list[ast.expr]:
    if isinstance(node, ast.Assign):
        targets = list(node.targets)
    elif isinstance(node, (ast.AugAssign, ast.AnnAssign)):
        targets = [node.target]
    else:
        return []
    flat: list[ast.expr] = []
    for target in targets:
        flat.extend(target.elts if isinstance(target, ast.Tuple) else [target])
    return flat


def writes_to_components(root: pathlib.Path = FIRMWARE) -> list[tuple[str, str, int]]:
    """Every write to a component's field outside its owner: (module, what, line). A field
    write is ``<anything>.<component>.<field> = ...``; rebinding ``<x>.<component>`` itself
    anywhere but ``axis.power_up`` counts too."""
    found = []
    for path in sorted(root.glob("*.py")):
        tree = ast.parse(path.read_text())
        for func in ast.walk(tree):
            if not isinstance(func, (ast.FunctionDef, ast.AsyncFunctionDef)):
                continue
            for node in ast.walk(func):
                for target in _targets(node):
                    if not isinstance(target, ast.Attribute):
                        continue
                    inner = target.value
                    if isinstance(inner, ast.Attribute) and inner.attr in OWNERS and \
                            OWNERS[inner.attr] != path.stem:
                        found.append((path.stem, ast.unparse(target), node.lineno))
                    if target.attr in OWNERS and (path.stem, func.name) != ("axis", "power_up"):
                        found.append((path.stem, ast.unparse(target), node.lineno))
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
