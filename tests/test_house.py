"""The house rules a newcomer can rely on: no module reads another module's private names,
every error derives from its package's root, and the names DESIGN.md fixes import."""
from __future__ import annotations

import ast
import importlib
import inspect
import pathlib
import pkgutil

import pytest

ROOT = pathlib.Path(__file__).resolve().parent.parent
PACKAGES = ["firmware_model", "host_driver", "protocol", "hil_stubs", "benchmarks"]


def _sources() -> dict[pathlib.Path, ast.Module]:
    return {path: ast.parse(path.read_text()) for pkg in PACKAGES
            for path in sorted((ROOT / pkg).rglob("*.py"))}


def _private_names_defined(tree: ast.Module) -> set[str]:
    """Private names a file defines: functions, methods, classes, ``self._x`` attributes and
    annotated class fields."""
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            names.add(node.name)
        elif isinstance(node, ast.Attribute) and isinstance(node.ctx, ast.Store):
            names.add(node.attr)
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            names.add(node.target.id)
        elif isinstance(node, ast.Assign):
            names.update(t.id for t in node.targets if isinstance(t, ast.Name))
    return {n for n in names if n.startswith("_") and not n.startswith("__")}


def test_no_module_reads_another_modules_private_names():
    """``x._name`` outside ``self``/``cls`` is allowed only for a private name the same file
    defines (a module's helpers on its own class) or one the project never defines (the
    standard library's ``NamedTuple._fields`` or ``argparse._SubParsersAction``)."""
    sources = _sources()
    defined = {path: _private_names_defined(tree) for path, tree in sources.items()}
    ours = set().union(*defined.values())
    offences = []
    for path, tree in sources.items():
        for node in ast.walk(tree):
            if not (isinstance(node, ast.Attribute) and node.attr.startswith("_")
                    and not node.attr.startswith("__")):
                continue
            if isinstance(node.value, ast.Name) and node.value.id in ("self", "cls"):
                continue
            if node.attr in ours and node.attr not in defined[path]:
                offences.append(f"{path.relative_to(ROOT)}:{node.lineno} {ast.unparse(node)}")
    assert not offences, "\n".join(offences)


@pytest.mark.parametrize("package, root", [("firmware_model", "FirmwareModelError"),
                                           ("host_driver", "KiriSpoonError"),
                                           ("protocol", "ProtocolError")])
def test_every_error_class_derives_from_its_package_root(package, root):
    pkg = importlib.import_module(package)
    base = getattr(importlib.import_module(f"{package}.errors"), root)
    strays = []
    for info in pkgutil.walk_packages(pkg.__path__, f"{package}."):
        module = importlib.import_module(info.name)
        for name, obj in inspect.getmembers(module, inspect.isclass):
            if obj.__module__ == info.name and issubclass(obj, BaseException) and \
                    not issubclass(obj, base):
                strays.append(f"{info.name}.{name}")
    assert not strays, strays


def test_the_names_design_fixes_import():
    from firmware_model.embedded import open_board
    from firmware_model.kirigami import SHEETS, Sheet, fit_stiffness, loocv_mae
    from firmware_model.scene_runner import run_scene
    from firmware_model.scenes import SCENES, Event, Scene
    assert open_board.__module__ == "firmware_model.serve.embedded_board"
    assert Sheet.__module__ == "firmware_model.sheet.kirigami" and "E" in SHEETS
    assert run_scene.__module__ == "firmware_model.scenes.runner"
    assert callable(fit_stiffness) and callable(loocv_mae)
    assert isinstance(SCENES["step-depth"], Scene) and Event.__module__.endswith("catalog")


def test_the_root_is_laid_out_by_role():
    """The package root holds its packages by role and only the package-wide modules."""
    root = ROOT / "firmware_model"
    modules = sorted(p.name for p in root.glob("*.py"))
    assert modules == ["__init__.py", "__main__.py", "cli.py", "compiled.py", "errors.py",
                       "hot_state.py"]
    for role in ("firmware", "plant", "sheet", "sim", "scenes", "serve"):
        assert (root / role / "__init__.py").is_file(), role


def test_every_hot_copy_of_a_formula_names_its_one_definition():
    """One definition per formula: the PLL's load model, the back-EMF speed and the supply's
    sag are defined once (``encoder_decoder.pll_net_force``, ``back_emf_speed``,
    ``HBridge.supply``); the firmware and the reduced cycle call them. The fused cycle's
    per-cycle loop keeps inline copies (a call per 0.1 ms cycle is what it exists to save,
    until the compiled build), each marked ``(copy of <definition>)``: every marker names a
    definition that exists, and no other module carries a copy."""
    import re
    copies = {}
    for path, _ in _sources().items():
        for name in re.findall(r"\(copy of ([A-Za-z_.]+)\)", path.read_text()):
            copies.setdefault(path.relative_to(ROOT).as_posix(), set()).add(name)
    assert set(copies) == {"firmware_model/sim/fused_cycle.py"}, copies
    found = set()
    for module in pkgutil.walk_packages([str(ROOT / "firmware_model")], "firmware_model."):
        mod = importlib.import_module(module.name)
        for name in copies["firmware_model/sim/fused_cycle.py"]:
            owner, attr = name.rsplit(".", 1)
            if module.name.rsplit(".", 1)[-1] == owner and callable(getattr(mod, attr, None)) \
                    or callable(getattr(getattr(mod, owner, None), attr, None)):
                found.add(name)
    assert found == copies["firmware_model/sim/fused_cycle.py"] == {
        "HBridge.supply", "encoder_decoder.pll_net_force", "encoder_decoder.back_emf_speed"}
