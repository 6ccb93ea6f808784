"""Where the compiled build's simulated millisecond goes, by function: a C-level profile.

The compiled modules' methods are native, so no Python wrapper can time them; a sampling
profiler that reads the C stack can. ``py-spy record --native`` samples a child process
that runs a scene over and over for a while, and writes each sample's stack (the Python
frames and, interleaved, the C frames of the extension modules and of the interpreter).
A sample's **owner** is its deepest frame that is this project's code: a mypyc function
(``CPyDef_<module>___<function>``, the compiled build) or a Python frame in one of the
project's packages (the parts that stay pure). What the interpreter does below it
(reference counts, dict lookups, numpy's dispatch, the garbage collector run from its
allocations) is the owner's cost. Owners group into parts by module: the plant, the firmware,
the truth monitor, the link (codec, endpoint), the scene recorder, the host driver.

A share of the samples times the measured wall time per simulated ms gives µs per simulated
ms, the unit of :mod:`.bench_cycle_budget` (which prints this split on the compiled build).
Sampling at 500 Hz for 20 s draws 10 000 samples: a part's share is good to about 1 %.

``python -m hil_stubs.reports.native_profile [--fidelity reduced] [--seconds 20]
[--duration 30] [--json]``
(needs ``py-spy``: ``pip install py-spy``, the ``profile`` extra).
"""
from __future__ import annotations

import argparse
import collections
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from ..errors import HilError

#: the project's packages: a frame in one of them is the project's code
PACKAGES = ("firmware_model", "protocol", "host_driver", "hil_stubs")
#: a mypyc function's C name: ``CPyDef_`` (or ``CPyPy_``, its Python-callable wrapper), its
#: module, three underscores, its class and function (``CPyDef_motor___DCMotor___kick``)
_MYPYC = re.compile(r"^CPy(?:Def|Py)_([A-Za-z0-9_]+?)___(\w+)")
#: a Python frame as py-spy writes it: ``function (path/to/module.py:line)``
_PYTHON = re.compile(r"^(.+) \((.+\.py):\d+\)$")
#: the parts, by module (its last component: mypyc's C names carry no more); a module
#: listed nowhere is the firmware's (``firmware_model/firmware``)
PARTS: dict[str, tuple[str, ...]] = {
    "truth monitor": ("truth", "margins"),
    "scene recorder": ("recorder", "runner", "mcap_trace", "catalog"),
    "link: codec, endpoint": ("endpoint", "messages", "framing", "can", "wire_ports",
                              "os_ports", "server", "embedded_board"),
    "sheet model (firmware and plant)": ("kirigami", "catenary"),
    "kernels (firmware and plant)": ("kernels",),
    "plant": ("continuous", "current_sense", "encoder", "food", "gearbox", "hbridge", "motor",
              "plant", "pulley", "sheet_load", "string", "reduced_plant", "fused_cycle"),
    "simulator, cycle schedule": ("simulator", "reduced_cycle"),
}
_PART = {module: part for part, modules in PARTS.items() for module in modules}


class NativeProfileError(HilError, RuntimeError):
    """No ``py-spy`` to sample with, or a profile that recorded nothing of the scene."""


def owner(stack: list[str]) -> tuple[str, str, str] | None:
    """The deepest frame of ``stack`` (outermost first) that is the project's code, as its
    package, its module (the last component of its dotted name) and its function
    (``Class.method``); None if none is (start-up, imports). mypyc compiles
    ``firmware_model``'s modules alone."""
    for frame in reversed(stack):
        m = _MYPYC.match(frame)
        if m:
            return "firmware_model", m.group(1), m.group(2).replace("___", ".")
        m = _PYTHON.match(frame)
        if m:
            path = Path(m.group(2))
            package = next((p for p in path.parts if p in PACKAGES), None)
            if package is not None:
                return package, path.stem, m.group(1)
    return None


def part_of(package: str, module: str) -> str:
    """The part (:data:`PARTS`) ``module`` (a last component) of ``package`` belongs to."""
    if package == "host_driver":
        return "host driver"
    if package == "protocol":
        return "link: codec, endpoint"
    if package == "hil_stubs":  # (what it drives with: hypothesis's own time is its)
        return "harness: the sequences, hypothesis"
    return _PART.get(module, "firmware")


def split(raw: str, root: str = "run_scene") -> dict:
    """The samples of ``raw`` (py-spy's ``--format raw``: ``frame;frame;... count`` a line)
    whose stack passes through a frame named ``root``, by owner and by part: counts and
    shares."""
    by_function: collections.Counter[tuple[str, str, str]] = collections.Counter()
    total = 0
    for line in raw.splitlines():
        stack, _, count = line.rpartition(" ")
        frames = stack.split(";")
        if not count.isdigit() or not any(f.startswith(f"{root} ") for f in frames):
            continue
        total += int(count)
        by_function[owner(frames) or ("", "(interpreter)", "")] += int(count)
    if not total:
        raise NativeProfileError(f"no sample passed through {root}()")
    by_part: collections.Counter[str] = collections.Counter()
    for (package, module, _), n in by_function.items():
        by_part[part_of(package, module)] += n
    return {"samples": total,
            "functions": [{"function": f"{module}.{function}",
                           "part": part_of(package, module), "share": n / total}
                          for (package, module, function), n in by_function.most_common()],
            "parts": [{"part": p, "share": n / total} for p, n in by_part.most_common()]}


_CHILD = """
import sys, time
from firmware_model.plant import FIDELITIES
from firmware_model.scenes.runner import run_scene
fidelity, seconds, scene = FIDELITIES[sys.argv[1]], float(sys.argv[2]), sys.argv[3]
duration, report = float(sys.argv[4]), sys.argv[5]
run_scene(scene, fidelity=fidelity, duration=duration)  # (warm: imports, caches)
t0, cycles = time.perf_counter(), 0
while time.perf_counter() - t0 < seconds:
    cycles += run_scene(scene, fidelity=fidelity, duration=duration).cycles
with open(report, "w") as f:
    f.write(f"{cycles / 10} {time.perf_counter() - t0}")
"""


def profile(fidelity: str = "reduced", seconds: float = 20.0, scene: str = "step-depth",
            rate: int = 500, duration: float = 30.0) -> dict:
    """Sample ``scene`` at ``fidelity`` for ``duration`` s of board time, run over and over
    for ``seconds`` s of wall time in a child process of this Python, at ``rate`` Hz:
    :func:`split`, each share as µs per simulated ms of the same child run unsampled for a
    quarter of ``seconds`` first (sampling a C stack stops the process: the profiled run is
    slower, and its shares, not its speed, are what it measures)."""
    spy = shutil.which("py-spy")
    if spy is None:
        raise NativeProfileError("py-spy is not installed (pip install py-spy): it reads the "
                                 "compiled modules' C stacks")
    with tempfile.TemporaryDirectory() as tmp:
        out, timing = Path(tmp) / "raw.txt", Path(tmp) / "timing.txt"
        child = [sys.executable, "-c", _CHILD, fidelity, str(seconds / 4), scene,
                 str(duration), str(timing)]
        subprocess.run(child, check=True, capture_output=True)
        ms, wall = (float(v) for v in timing.read_text().split())
        child[4] = str(seconds)
        run = subprocess.run([spy, "record", "--native", "--rate", str(rate), "--format",
                              "raw", "--output", str(out), "--", *child],
                             capture_output=True, text=True,
                             env={**os.environ, "PYTHONUNBUFFERED": "1"})
        if run.returncode != 0 or not out.exists():
            raise NativeProfileError(f"py-spy failed: {run.stderr.strip()[-400:]}")
        result = split(out.read_text())
    import firmware_model
    us_per_ms = wall / ms * 1e6
    for row in (*result["functions"], *result["parts"]):
        row["us_per_ms"] = row["share"] * us_per_ms
    return {"fidelity": fidelity, "scene": scene, "compiled": firmware_model.COMPILED,
            "us_per_ms": us_per_ms, "realtime_factor": 1e3 / us_per_ms, **result}


def print_profile(out: dict, functions: int = 25) -> None:
    build = "compiled" if out["compiled"] else "pure"
    print(f"{out['scene']}, {out['fidelity']} order, {build} build: {out['us_per_ms']:.2f} us "
          f"per simulated ms = {out['realtime_factor']:.0f}x real time unsampled; "
          f"{out['samples']} samples")
    print(f"  {'part':30s} {'us/ms':>6s} {'share':>6s}")
    for r in out["parts"]:
        print(f"  {r['part']:30s} {r['us_per_ms']:6.2f} {r['share'] * 100:5.1f}%")
    print(f"  {'function':52s} {'us/ms':>6s} {'share':>6s}")
    for r in out["functions"][:functions]:
        print(f"  {r['function'][:52]:52s} {r['us_per_ms']:6.2f} {r['share'] * 100:5.1f}%")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fidelity", choices=("default", "reduced"), action="append")
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--scene", default="step-depth")
    ap.add_argument("--duration", type=float, default=30.0, help="s of board time a run")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    try:
        outs = [profile(f, args.seconds, args.scene, duration=args.duration)
                for f in args.fidelity or ("default", "reduced")]
    except NativeProfileError as exc:
        print(f"native_profile: {exc}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(outs))
    else:
        for out in outs:
            print_profile(out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
