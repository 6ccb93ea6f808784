"""Shared fixtures. Scene results are computed once per session (simulated time)."""
from __future__ import annotations

import subprocess
import sys
import tempfile
from pathlib import Path
from xml.etree import ElementTree

import pytest

import firmware_model

sys.path.insert(0, str(Path(__file__).parent))


@pytest.hookimpl(tryfirst=True)  # (before pytest-xdist reads the groups)
def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """The ``long`` tests first: the longest first is the order that leaves the two cores
    the least unequal at the end (with them last, one core ran a minute alone). The tests
    that take :func:`scene_results` are one xdist group, and on a compiled build so are the
    ``pure_modules`` tests (one child runs them all: :func:`_pure_outcomes`)."""
    for item in items:
        if "scene_results" in getattr(item, "fixturenames", ()):
            item.add_marker(pytest.mark.xdist_group("scenes"))
        elif item.get_closest_marker("pure_modules") is not None and firmware_model.COMPILED:
            item.add_marker(pytest.mark.xdist_group("pure_modules"))
    items.sort(key=lambda item: item.get_closest_marker("long") is None)


@pytest.hookimpl(tryfirst=True)
def pytest_pyfunc_call(pyfuncitem: pytest.Function) -> bool | None:
    """A ``pure_modules`` test patches or inspects the firmware's classes as Python objects,
    which compiled classes are not: on a compiled build it runs in a child pytest on the pure
    modules (``KIRISPOON_PURE=1``), and passes only if it passes there."""
    if pyfuncitem.get_closest_marker("pure_modules") is None or not firmware_model.COMPILED:
        return None
    outcomes = _pure_outcomes(pyfuncitem.session)
    assert pyfuncitem.nodeid in outcomes, \
        f"the pure child did not run it:\n{outcomes.get('', '')[-4000:]}"
    failure = outcomes[pyfuncitem.nodeid]
    assert not failure, f"on the pure modules:\n{failure[-4000:]}"
    return True


#: each ``pure_modules`` test's failure text in the child ("" passed), by node id; "" keys
#: the child's own output
_PURE_OUTCOMES: dict[str, str] = {}


def _pure_outcomes(session: pytest.Session) -> dict[str, str]:
    """One child pytest on the pure modules for every ``pure_modules`` test this session
    selected, run at the first of them (their group keeps them on one xdist worker): a
    child's start-up, ~2 s, once rather than once a test. Its outcomes come back through
    its JUnit XML, keyed as pytest's own report keys them (the node id's path as a dotted
    class name, then the test's name)."""
    if _PURE_OUTCOMES:
        return _PURE_OUTCOMES
    items = [item for item in session.items if item.get_closest_marker("pure_modules")]
    with tempfile.TemporaryDirectory() as tmp:
        report = Path(tmp) / "pure.xml"
        child = subprocess.run(
            [sys.executable, "-m", "pytest", "-q", "-n", "0", "-p", "no:cacheprovider",
             f"--junitxml={report}", *(item.nodeid for item in items)],
            cwd=session.config.rootpath, capture_output=True, text=True,
            env=firmware_model.compiled.pure_environment(), timeout=900)
        cases = ElementTree.parse(report).getroot().iter("testcase") if report.exists() \
            else iter(())
        by_key = {(case.get("classname"), case.get("name")): "\n".join(
            (bad.text or bad.get("message") or "failed") for bad in case
            if bad.tag in ("failure", "error")) for case in cases}
    for item in items:
        *path, name = item.nodeid.split("::")
        key = (".".join([path[0].removesuffix(".py").replace("/", "."), *path[1:]]), name)
        if key in by_key:
            _PURE_OUTCOMES[item.nodeid] = by_key[key]
    _PURE_OUTCOMES[""] = child.stdout
    return _PURE_OUTCOMES


@pytest.fixture(scope="session")
def scene_results():
    """Every scene run once (the tests that take it share an xdist_group, so one worker
    runs them all and the scenes once)."""
    from firmware_model.scene_runner import run_scene
    from firmware_model.scenes import SCENES
    return {name: run_scene(name) for name in SCENES}
