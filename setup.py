"""The build: the package in pure Python, and its hot modules compiled from the same ``.py``
files with mypyc where a C compiler and Python's headers are present.

Everything else is declared in ``pyproject.toml``. What is compiled, and how the package
chooses at import between the compiled and the pure modules, is
:mod:`firmware_model.compiled`. ``KIRISPOON_COMPILE`` in the environment chooses the build:

* unset or ``auto``: a wheel or a plain ``pip install .`` compiles when it can, and
  otherwise installs pure Python and says so in one line (``pip install -v`` shows it; so
  does ``kirispoon --version``); an editable install stays pure, as mypy's and black's do;
* ``1``: compile, an editable install too (in place, beside the sources), and fail if it
  cannot;
* ``0``: never compile.
"""
from __future__ import annotations

import json
import os
import runpy
import shutil
import sys
import sysconfig
from pathlib import Path

from setuptools import setup
from setuptools.command.build_ext import build_ext

HERE = Path(__file__).resolve().parent
BUILD = runpy.run_path(str(HERE / "firmware_model" / "compiled.py"))
#: setup.py commands that build code (the rest only read metadata)
BUILDING = {"bdist_wheel", "build", "build_ext", "install", "editable_wheel", "develop"}
EDITABLE = {"editable_wheel", "develop"}


def say(line: str) -> None:
    print(f"kiri-spoon build: {line}", file=sys.stderr, flush=True)


def toolchain_problem() -> str | None:
    """Why this machine cannot compile the extensions, or None."""
    include = Path(sysconfig.get_paths()["include"]) / "Python.h"
    if not include.exists():
        return f"no Python headers ({include} is missing)"
    compiler = (sysconfig.get_config_var("CC") or "cc").split()[0]
    if shutil.which(compiler) is None:
        return f"no C compiler ({compiler} is not on PATH)"
    try:
        import mypyc.build  # noqa: F401  (the build requirement; absent if pip was told not to)
    except ImportError:
        return "mypyc is not installed in the build environment"
    return None


def wanted() -> bool:
    """Whether this invocation compiles (``KIRISPOON_COMPILE``, the command, the machine)."""
    mode = os.environ.get("KIRISPOON_COMPILE", "auto")
    commands = set(sys.argv[1:])
    if mode == "0" or not commands & BUILDING:
        return False
    if commands & EDITABLE and mode != "1":
        say("editable install: pure Python (KIRISPOON_COMPILE=1 compiles it in place)")
        return False
    problem = toolchain_problem()
    if problem is not None:
        if mode == "1":
            raise SystemExit(f"kiri-spoon build: KIRISPOON_COMPILE=1 but {problem}")
        say(f"installing pure Python: {problem}")
        return False
    return True


def extensions() -> list:
    from mypyc.build import mypycify
    paths = [str(Path(*m.split(".")).with_suffix(".py")) for m in BUILD["HOT_MODULES"]]
    # (the build environment has numpy, for its types, and none of the other runtime
    # dependencies, which the sources only call: their types are Any)
    import numpy  # noqa: F401  (fails here, not in a compiled module, if it is missing)
    exts = mypycify(["--ignore-missing-imports", *paths], opt_level="3",
                    group_name="firmware_model", target_dir=str(Path("build") / "mypyc"))
    for ext in exts:
        ext.extra_compile_args = [*ext.extra_compile_args, *BUILD["EXACT_FLOAT_FLAGS"]]
    return exts


class BuildCompiled(build_ext):
    """Builds the mypyc extensions on both cores, then writes the manifest that ties them to
    their sources (:data:`firmware_model.compiled.MANIFEST`) beside them."""

    def finalize_options(self) -> None:
        super().finalize_options()
        if self.parallel is None:
            self.parallel = os.cpu_count() or 1

    def run(self) -> None:
        if not self.extensions:
            return
        super().run()
        in_place = self.inplace or getattr(self, "editable_mode", False)
        package_dir = HERE / "firmware_model" if in_place else \
            Path(self.build_lib) / "firmware_model"
        import mypy.version
        manifest = {
            "sources": {m: BUILD["source_digest"](BUILD["source_path"](HERE / "firmware_model", m))
                        for m in BUILD["HOT_MODULES"]},
            "compiler": f"mypyc {mypy.version.__version__}",
            "flags": list(BUILD["EXACT_FLOAT_FLAGS"]),
        }
        package_dir.mkdir(parents=True, exist_ok=True)
        (package_dir / BUILD["MANIFEST"]).write_text(json.dumps(manifest, indent=1) + "\n")
        say(f"compiled {len(BUILD['HOT_MODULES'])} modules with {manifest['compiler']}")


def ext_modules() -> list:
    if not wanted():
        return []
    try:
        return extensions()
    except Exception as exc:  # (mypyc refused the sources: a newer mypy's new checks)
        if os.environ.get("KIRISPOON_COMPILE") == "1":
            raise
        say(f"installing pure Python: mypyc could not compile the sources ({exc})")
        return []


setup(ext_modules=ext_modules(), cmdclass={"build_ext": BuildCompiled})
