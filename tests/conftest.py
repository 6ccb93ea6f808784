"""Shared fixtures. Scene results are computed once per session (simulated time)."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

import firmware_model

sys.path.insert(0, str(Path(__file__).parent))


@pytest.hookimpl(tryfirst=True)  # (before pytest-xdist reads the groups)
def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """The ``long`` tests first: the longest first is the order that leaves the two cores
    the least unequal at the end (with them last, one core ran a minute alone). The tests
    that take :func:`scene_results` are one xdist group."""
    for item in items:
        if "scene_results" in getattr(item, "fixturenames", ()):
            item.add_marker(pytest.mark.xdist_group("scenes"))
    items.sort(key=lambda item: item.get_closest_marker("long") is None)


@pytest.hookimpl(tryfirst=True)
def pytest_pyfunc_call(pyfuncitem: pytest.Function) -> bool | None:
    """A ``pure_modules`` test patches or inspects the firmware's classes as Python objects,
    which compiled classes are not: on a compiled build it runs in a child pytest on the pure
    modules (``KIRISPOON_PURE=1``), and passes only if it passes there."""
    if pyfuncitem.get_closest_marker("pure_modules") is None or not firmware_model.COMPILED:
        return None
    child = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-n", "0", "-p", "no:cacheprovider",
         pyfuncitem.nodeid], cwd=pyfuncitem.config.rootpath, capture_output=True, text=True,
        env=firmware_model.compiled.pure_environment(), timeout=600)
    assert child.returncode == 0, f"on the pure modules:\n{child.stdout[-4000:]}"
    return True


@pytest.fixture(scope="session")
def scene_results():
    """Every scene run once (the tests that take it share an xdist_group, so one worker
    runs them all and the scenes once)."""
    from firmware_model.scene_runner import run_scene
    from firmware_model.scenes import SCENES
    return {name: run_scene(name) for name in SCENES}
