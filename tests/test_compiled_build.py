"""The compiled build (firmware_model.compiled): which build runs, never a stale one, and
the same runs as the pure modules."""
from __future__ import annotations

import importlib
import importlib.machinery
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import firmware_model
from firmware_model import compiled

PACKAGE = Path(firmware_model.__file__).parent
_PROBE = ("import firmware_model as f, firmware_model.plant.string as s; "
          "print(f.COMPILED, s.__file__, f.compiled.REASON, sep='|')")


def test_the_flag_says_where_the_hot_modules_came_from():
    for name in compiled.HOT_MODULES:
        origin = importlib.import_module(name).__file__ or ""
        is_extension = origin.endswith(tuple(importlib.machinery.EXTENSION_SUFFIXES))
        assert is_extension == firmware_model.COMPILED, (name, origin)


def test_a_compiled_build_records_its_sources_and_exact_float_flags():
    manifest = PACKAGE / compiled.MANIFEST
    if not firmware_model.COMPILED:
        assert compiled.REASON.startswith("pure Python")
        return
    record = json.loads(manifest.read_text())
    assert set(record["sources"]) == set(compiled.HOT_MODULES)
    assert compiled.stale_modules(PACKAGE, record) == []
    assert {"-ffp-contract=off", "-fno-fast-math"} <= set(record["flags"])


def _fake_build(tmp_path: Path) -> Path:
    """A copy of the package's sources with a manifest that matches them and a stand-in
    extension beside each hot module: an empty file, which fails if it is ever imported."""
    root = tmp_path / "site"
    shutil.copytree(PACKAGE, root / "firmware_model",
                    ignore=shutil.ignore_patterns("*.so", "*.pyd", "__pycache__", "*.json"))
    pkg = root / "firmware_model"
    sources = {}
    for name in compiled.HOT_MODULES:
        source = compiled.source_path(pkg, name)
        sources[name] = compiled.source_digest(source)
        source.with_suffix(importlib.machinery.EXTENSION_SUFFIXES[0]).write_bytes(b"")
    (pkg / compiled.MANIFEST).write_text(json.dumps({"sources": sources, "compiler": "test",
                                                     "flags": []}))
    return root


def _probe(root: Path, **env: str) -> tuple[list[str], str]:
    run = subprocess.run([sys.executable, "-c", _PROBE], capture_output=True, text=True,
                         cwd=root, env={**os.environ, "PYTHONPATH": str(root), **env})
    assert run.returncode == 0, run.stderr
    return run.stdout.strip().split("|"), run.stderr


def test_an_edited_hot_module_runs_pure_with_a_warning(tmp_path):
    """python/mypy#12482: an extension beside its .py shadows every edit to it. Here one
    edited file selects the pure modules for all (a stand-in extension would fail if any
    were imported), and says so."""
    root = _fake_build(tmp_path)
    edited = compiled.source_path(root / "firmware_model", "firmware_model.plant.string")
    edited.write_text(edited.read_text() + "\n# an edit after the build\n")
    (flag, origin, reason), err = _probe(root, KIRISPOON_PURE="0")
    assert flag == "False" and origin.endswith("string.py")
    assert "stale" in reason and "firmware_model.plant.string" in err and "RuntimeWarning" in err


def test_kirispoon_pure_selects_the_pure_modules_silently(tmp_path):
    root = _fake_build(tmp_path)
    (flag, origin, reason), err = _probe(root, KIRISPOON_PURE="1")
    assert flag == "False" and origin.endswith("string.py") and "KIRISPOON_PURE=1" in reason
    assert "Warning" not in err


def test_the_version_names_the_build_that_runs():
    out = subprocess.run([sys.executable, "-m", "host_driver.cli", "--version"],
                         capture_output=True, text=True, check=True).stdout
    assert ("simulator compiled (mypyc" in out) == firmware_model.COMPILED
    assert ("simulator pure Python" in out) == (not firmware_model.COMPILED)


def test_the_compiled_build_runs_what_the_pure_modules_run():
    """A scene on both fidelities hashes the same compiled and pure (``.ci/run`` compares
    every scene: ``python -m benchmarks.scene_hashes --against-pure``)."""
    from benchmarks.scene_hashes import scene_hash
    here = {fid: scene_hash("grasp-grape", fid) for fid in ("default", "reduced")}
    code = ("from benchmarks.scene_hashes import scene_hash; import firmware_model as f; "
            "print(f.COMPILED, *(scene_hash('grasp-grape', x) for x in ('default', "
            "'reduced')))")
    child = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                           check=True, cwd=PACKAGE.parent,
                           env=firmware_model.compiled.pure_environment()).stdout.split()
    assert child == ["False", here["default"], here["reduced"]]


def test_the_random_truth_sequences_draw_and_end_the_same_on_both_builds():
    """Hypothesis draws from the seed alone (not from the literals of the modules it finds
    source for, which the compiled ones lack): the same sequences, counts and margins."""
    from hil_stubs.reports.truth_sequences import run_batch
    here = run_batch((5, 1, "reduced"))
    code = ("import json; from hil_stubs.reports.truth_sequences import run_batch; "
            "print(json.dumps(run_batch((5, 1, 'reduced'))))")
    child = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                           check=True, cwd=PACKAGE.parent,
                           env=firmware_model.compiled.pure_environment())
    pure = json.loads(child.stdout)
    assert here["failure"] is None and pure["failure"] is None
    assert {k: here[k] for k in ("sequences", "complete", "steps", "margins")} == \
        {k: pure[k] for k in ("sequences", "complete", "steps", "margins")}
