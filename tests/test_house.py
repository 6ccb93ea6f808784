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
    """The package root holds its packages by role and only the package-wide modules (the
    kernels among them: the formulas the board's parts and the plant's both call)."""
    root = ROOT / "firmware_model"
    modules = sorted(p.name for p in root.glob("*.py"))
    assert modules == ["__init__.py", "__main__.py", "cli.py", "compiled.py", "errors.py",
                       "hot_state.py", "kernels.py"]
    for role in ("firmware", "plant", "sheet", "sim", "scenes", "serve"):
        assert (root / role / "__init__.py").is_file(), role


#: formulas defined once, each with the forms an inline copy of it takes (the names any:
#: ``a``, ``b``, ... stand for whatever a copy calls them), and the one file that defines it.
#: (A shape as common as the back-EMF speed's ``(a * b - c * d) / e``, which the R-L step's
#: ``(duty * supply - ke * w) / R`` shares, cannot be searched for: the fused cycle calls
#: ``encoder_decoder.back_emf_speed``, which is all this test can hold it to)
FORMULAS = {
    "kernels.kinetic_friction": ("firmware_model/kernels.py", (
        "(a if b > 0.0 else -a) + c * b", "math.copysign(a, b) + c * b")),
    "HBridge.supply": ("firmware_model/plant/hbridge.py", (
        "a - b - c * abs(d)", "a - b - c * (d if d > 0.0 else -d)")),
    "kernels.sheet_width": ("firmware_model/kernels.py", (
        "2.0 * math.sqrt((a - b * 0.5) * (c + (d + b) * 0.5))",
        "2.0 * e((a - b * 0.5) * (c + (d + b) * 0.5))")),
    "kernels.food_load_terms": ("firmware_model/kernels.py", (
        "a + b * (c * c + d * (1.0 / e + c * c / e))",)),
    "kernels.thermal_rise": ("firmware_model/kernels.py", (
        "b * (c * d - a) / e", "b * (c * d * d * e - a) / f")),
    "kernels.taut_step": ("firmware_model/kernels.py", (
        "(a * b + c * d / e - f) / (g + h + a)", "(a * b + c * (d - e) / f - g) / (h + i + a)")),
    "kernels.current_pi": ("firmware_model/kernels.py", (
        "-1.0 < a < 1.0 or (a >= 1.0) != (b > 0.0)",)),
    "kernels.shaft_kick": ("firmware_model/kernels.py", (
        "(a - b) * (c - math.copysign(d, c)) / e",)),
    "kernels.adc_code": ("firmware_model/kernels.py", (
        "int(a / b + (1 << (c - 1)) + 0.5)", "int(a / b + c + 0.5)")),
    "kernels.encoder_counter": ("firmware_model/kernels.py", (
        "math.floor(a * b / (2.0 * math.pi)) & ((1 << c) - 1)", "math.floor(a * b / c) & d",
        "a(b * c / d) & e", "a(b * c) & d")),
}


def _shape(node: object, names: dict[str, str]) -> str:
    """An expression's shape: each distinct name or attribute chain (``math``'s functions
    excepted) becomes ``n0``, ``n1``, ... in the order it first appears."""
    if isinstance(node, (ast.Name, ast.Attribute)):
        key = ast.unparse(node)
        return key if key.startswith("math.") else names.setdefault(key, f"n{len(names)}")
    if isinstance(node, ast.AST):
        return f"{type(node).__name__}(" + ",".join(
            _shape(getattr(node, f), names) for f in node._fields if f != "ctx") + ")"
    if isinstance(node, list):
        return "[" + ",".join(_shape(item, names) for item in node) + "]"
    return repr(node)


def _copies_of(forms: tuple[str, ...], tree: ast.AST) -> list[str]:
    """The expressions in ``tree`` shaped as any of ``forms``."""
    roots = [ast.parse(form, mode="eval").body for form in forms]
    shapes = {_shape(root, {}) for root in roots}
    kinds = tuple({type(root) for root in roots})
    return [ast.unparse(node) for node in ast.walk(tree)
            if isinstance(node, kinds) and _shape(node, {}) in shapes]


def test_the_shape_search_finds_a_copy_under_other_names():
    """The search below can fail: a copy of the friction law with its own names, operands
    in the same order, is found; a sum of other terms is not."""
    forms = FORMULAS["kernels.kinetic_friction"][1]
    copy_src = "def f(s):\n    return (cf if s.w > 0.0 else -cf) + s.visc * s.w\n"
    assert _copies_of(forms, ast.parse(copy_src)) == ["(cf if s.w > 0.0 else -cf) + s.visc * s.w"]
    assert _copies_of(forms, ast.parse("y = (cf if w > 0.0 else -cf) + visc * v\n")) == []


def test_every_formula_has_one_definition_and_no_inline_copy():
    """One definition per formula: the friction law, the supply's sag, the sheet's width,
    the food's load terms, the winding's I2t, the current PI's anti-windup, the taut
    string's step, the shaft's kick and the two sensors' readings are each
    written once (the sheet's own scalar load terms too,
    beside ``Sheet.force_slope``'s array form), and the parts, the fused cycle and
    the reduced cycle call
    them (compiled, a call between the package's modules is a C call, so the fused cycle
    need not inline them). An inline copy anywhere else, under any names, fails here."""
    found = {}
    for path, tree in _sources().items():
        rel = path.relative_to(ROOT).as_posix()
        for name, (home, forms) in FORMULAS.items():
            copies = _copies_of(forms, tree)
            if rel == home:
                assert copies, f"{name}: its definition in {home} has none of its forms"
                copies = copies[1:]  # (the definition itself)
            if copies:
                found[f"{rel}: {name}"] = copies
    assert found == {}
    assert not any("(copy of" in path.read_text() for path in _sources()), \
        "a (copy of ...) marker: call the definition"


#: the longest a function in firmware_model may be, in lines (a longer one is a schedule of
#: steps that want names of their own)
LONGEST_FUNCTION = 100


def _long_functions(tree: ast.AST, limit: int = LONGEST_FUNCTION) -> list[tuple[str, int]]:
    return [(node.name, node.end_lineno - node.lineno + 1) for node in ast.walk(tree)
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))
            and node.end_lineno is not None and node.end_lineno - node.lineno + 1 > limit]


def test_no_function_in_the_simulator_is_over_a_hundred_lines():
    found = {path.relative_to(ROOT).as_posix(): long for path, tree in _sources().items()
             if path.is_relative_to(ROOT / "firmware_model") and (long := _long_functions(tree))}
    assert found == {}
    body = "\n".join(f"    x{i} = {i}" for i in range(LONGEST_FUNCTION))
    assert _long_functions(ast.parse(f"def f():\n{body}\n")) == [("f", LONGEST_FUNCTION + 1)]
