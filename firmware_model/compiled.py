"""The compiled build: which modules mypyc compiles, and which build runs.

The hot modules (the firmware's parts, the plant, the sheet model, the cycles and the
simulator: :data:`HOT_MODULES`) are compiled to C extension modules from their own ``.py``
files by ``setup.py`` where a C compiler and Python's headers are present. The ``.py`` files
stay the one source; the build records each one's SHA-256 in :data:`MANIFEST` beside the
extensions it built.

At import (``firmware_model/__init__.py`` calls :func:`select` before anything else), the
compiled modules run only if every one of them was built from the source beside it. An
extension next to its ``.py`` would otherwise shadow every edit to it (python/mypy#12482):
here an edited file, or a missing extension, selects the pure modules for all of them, with
a ``RuntimeWarning`` (its message begins "pure Python: the compiled build is stale").
``KIRISPOON_PURE=1`` in the environment selects the pure
modules as well, silently. Either way the hot modules load from their ``.py`` files through
a finder placed first on :data:`sys.meta_path`, and :data:`COMPILED` says which build runs.

This module is read by ``setup.py`` before the package is importable: standard library only.
"""
from __future__ import annotations

import hashlib
import importlib.abc
import importlib.machinery
import importlib.util
import json
import os
import subprocess
import sys
import warnings
from pathlib import Path
from types import ModuleType
from typing import Any, Sequence

#: the modules the build compiles, by dotted name: every module the 10 kHz and 1 kHz loops
#: run (what a scene's tick costs), and nothing that only sets up, reports or serves. A
#: package's ``__init__`` stays pure (this selection runs from it)
HOT_MODULES: tuple[str, ...] = tuple(f"firmware_model.{name}" for name in (
    "hot_state", "kernels",
    "firmware.active_limit", "firmware.axis", "firmware.config", "firmware.count_motion",
    "firmware.current_loop", "firmware.depth_loop",
    "firmware.detectors", "firmware.encoder_decoder", "firmware.endpoint",
    "firmware.enum_members", "firmware.fault_actions", "firmware.faults", "firmware.grip",
    "firmware.homing", "firmware.homing_config", "firmware.calibration", "firmware.limits",
    "firmware.modes",
    "firmware.motion", "firmware.param_store", "firmware.pwm_task", "firmware.reporting",
    "firmware.settling",
    "firmware.tension_observer", "firmware.trajectory", "firmware.watchdog",
    "firmware.wire_ports",
    "plant.continuous", "plant.current_sense", "plant.encoder", "plant.food", "plant.gearbox",
    "plant.hbridge", "plant.motor", "plant.plant", "plant.pulley", "plant.sheet_load",
    "plant.string",
    "scenes.recorder", "sheet.kirigami",
    "sim.fused_cycle", "sim.margins", "sim.reduced_cycle", "sim.reduced_plant", "sim.simulator",
    "sim.truth",
))

#: the build's record, beside the package's ``__init__.py``: ``{"sources": {module: sha256},
#: "compiler": ..., "flags": [...]}``; absent in a pure install
MANIFEST = "compiled_build.json"

#: the C compiler flags the build adds to mypyc's: no contraction to fused multiply-adds and
#: no fast-math, so that the compiled arithmetic rounds as CPython's does, bit for bit (GCC
#: contracts ``a * b + c`` to one FMA by default where the target has one)
EXACT_FLOAT_FLAGS: tuple[str, ...] = ("-ffp-contract=off", "-fno-fast-math")

#: True when the compiled modules are the ones running (set by :func:`select`)
COMPILED = False
#: why the build that runs was chosen, for ``kirispoon --version``
REASON = "pure Python: no compiled build is installed"


def source_path(package_dir: Path, module: str) -> Path:
    """The ``.py`` file of ``module`` (dotted, under ``firmware_model``) in ``package_dir``."""
    return package_dir.joinpath(*module.split(".")[1:]).with_suffix(".py")


def source_digest(path: Path) -> str:
    """SHA-256 (hex) of a source file's bytes."""
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _extension_present(package_dir: Path, module: str) -> bool:
    stem = source_path(package_dir, module).with_suffix("")
    return any(stem.with_name(stem.name + suffix).exists()
               for suffix in importlib.machinery.EXTENSION_SUFFIXES)


def stale_modules(package_dir: Path, manifest: dict) -> list[str]:
    """The hot modules whose extension is missing or was built from other source."""
    sources = manifest.get("sources", {})
    return [m for m in HOT_MODULES
            if sources.get(m) != source_digest(source_path(package_dir, m))
            or not _extension_present(package_dir, m)]


class PureFinder(importlib.abc.MetaPathFinder):
    """Loads the hot modules from their ``.py`` files, ahead of the extensions beside them."""

    def __init__(self, package_dir: Path) -> None:
        self.package_dir = package_dir

    def find_spec(self, fullname: str, path: Sequence[str] | None = None,
                  target: ModuleType | None = None) -> importlib.machinery.ModuleSpec | None:
        if fullname not in HOT_MODULES:
            return None
        return importlib.util.spec_from_file_location(
            fullname, source_path(self.package_dir, fullname))


def select(package_dir: Path) -> bool:
    """Choose the build for this process (before any hot module is imported); returns
    :data:`COMPILED`."""
    global COMPILED, REASON
    manifest_path = package_dir / MANIFEST
    if not manifest_path.exists():
        return COMPILED
    manifest = json.loads(manifest_path.read_text())
    if os.environ.get("KIRISPOON_PURE") == "1":
        REASON = "pure Python: KIRISPOON_PURE=1 (a compiled build is installed)"
    elif stale := stale_modules(package_dir, manifest):
        REASON = (f"pure Python: the compiled build is stale ({len(stale)} of "
                  f"{len(HOT_MODULES)} modules edited or missing since it was built)")
        warnings.warn(f"{REASON}: {', '.join(stale[:3])}{' ...' if len(stale) > 3 else ''}; "
                      "rebuild with `KIRISPOON_COMPILE=1 pip install -e .`",
                      RuntimeWarning, stacklevel=3)
    else:
        COMPILED = True
        REASON = f"compiled ({manifest.get('compiler', 'mypyc')})"
        return COMPILED
    sys.meta_path.insert(0, PureFinder(package_dir))
    return COMPILED


def pure_environment() -> dict[str, str]:
    """This process's environment with ``KIRISPOON_PURE=1``: a child run in it imports the
    pure modules."""
    return {**os.environ, "KIRISPOON_PURE": "1"}


def run_pure(module: str, *args: str) -> Any:
    """``python -m module *args`` in a child on the pure modules; its standard output, read
    as JSON (a benchmark's ``--json`` form, to set beside this process's run)."""
    child = subprocess.run([sys.executable, "-m", module, *args], capture_output=True,
                           text=True, check=True, env=pure_environment())
    return json.loads(child.stdout)


def describe() -> str:
    """One line for ``kirispoon --version``: which build of the simulator runs, and why."""
    return f"simulator {REASON}"
