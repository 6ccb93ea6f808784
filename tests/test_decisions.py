"""docs/DECISIONS.md, the log of each rule's history: every entry names the code that holds
the rule and the test that holds it, and both exist."""
from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
LOG = ROOT / "docs" / "DECISIONS.md"
FIELDS = ("**Rule:**", "**Code:**", "**Found by:**", "**Held by:**")


def _entries() -> dict[str, str]:
    """Each entry's title and text."""
    parts = re.split(r"^## ", LOG.read_text(), flags=re.M)[1:]
    return {part.split("\n", 1)[0]: part for part in parts}


def _field(text: str, name: str) -> str:
    """The text of one field, up to the next field."""
    start = text.index(name) + len(name)
    ends = [text.find(f, start) for f in FIELDS if text.find(f, start) > 0]
    return text[start:min(ends, default=len(text))]


def _defined(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    return {node.name for node in ast.walk(tree)
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef))}


def _references(text: str) -> list[tuple[str, str]]:
    return re.findall(r"`([\w/]+\.py)::(\w+)`", text)


def test_the_log_has_entries():
    assert len(_entries()) >= 5


@pytest.mark.parametrize("title", sorted(_entries()))
def test_an_entry_names_code_and_a_test_that_exist(title):
    text = _entries()[title]
    for name in FIELDS:
        assert name in text, (title, name)
    code, held = _references(_field(text, "**Code:**")), _references(_field(text, "**Held by:**"))
    assert code and held, title
    assert all(path.startswith("tests/") and name.startswith("test_") for path, name in held)
    for path, name in code + held:
        assert (ROOT / path).is_file(), path
        assert name in _defined(ROOT / path), f"{path}::{name}"
