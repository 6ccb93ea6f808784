"""The firmware's source as the structure tests walk it: every assignment target in every
function of its modules."""
from __future__ import annotations

import ast
import pathlib
from typing import Iterator

import firmware_model

FIRMWARE = pathlib.Path(firmware_model.__file__).parent / "firmware"


def assignment_targets(root: pathlib.Path = FIRMWARE) -> Iterator[tuple[str, str, int, ast.expr]]:
    """``(module, function, line, target)`` for every target assigned in a function of the
    modules in ``root`` (``=``, augmented and annotated; a tuple's targets one by one)."""
    for path in sorted(root.glob("*.py")):
        tree = ast.parse(path.read_text())
        for func in ast.walk(tree):
            if isinstance(func, (ast.FunctionDef, ast.AsyncFunctionDef)):
                for line, target in targets_in(func):
                    yield path.stem, func.name, line, target


def targets_in(func: ast.AST) -> Iterator[tuple[int, ast.expr]]:
    """``(line, target)`` for every target assigned in ``func`` (``=``, augmented and
    annotated; a tuple's targets one by one)."""
    for node in ast.walk(func):
        if isinstance(node, ast.Assign):
            targets = list(node.targets)
        elif isinstance(node, (ast.AugAssign, ast.AnnAssign)):
            targets = [node.target]
        else:
            continue
        for target in targets:
            for elt in (target.elts if isinstance(target, ast.Tuple) else [target]):
                yield node.lineno, elt
