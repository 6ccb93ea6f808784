"""``kirispoon demo``: the main job, over the real protocol on a real pty.

It starts the simulated board (``python -m firmware_model sim --serial``) in its own
process, connects to the pty it prints, and runs: home, open, close on a grape, a
``set_depth`` sweep, open. It prints a transcript and writes a PNG of depth, tension and
current against time from 200 Hz telemetry.
"""
from __future__ import annotations

import subprocess
import sys
import time
from contextlib import contextmanager
from typing import Iterator

from . import connect
from .client import KiriSpoon, Status
from .errors import KiriSpoonError, NoDevice


@contextmanager
def simulator_process(*args: str) -> Iterator[tuple[str, subprocess.Popen]]:
    """Run ``kirispoon sim`` (as ``python -m firmware_model sim``) in its own process; yield
    ``(target, process)``. The process is stopped on exit."""
    proc = subprocess.Popen([sys.executable, "-m", "firmware_model", "sim", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    out, err = proc.stdout, proc.stderr
    assert out is not None and err is not None  # (both piped)
    try:
        target = out.readline().strip()
        if not target:
            raise NoDevice(f"the simulator did not start: {err.read()[:2000]}")
        yield target, proc
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        out.close()
        err.close()


def _row(step: str, st: Status, t0: float) -> str:
    return (f"{step:22s} {time.monotonic() - t0:7.3f} {st.depth * 1e3:9.3f} "
            f"{st.tension:9.3f} {st.grip_force:9.3f}  {st.state}")


def run_demo(plot_path: str = "kirispoon-demo.png", food: str = "grape") -> int:
    samples: list = []
    print(f"starting the simulated board (food: {food}) behind a pty ...")
    try:
        with simulator_process("--serial", "--food", food) as (target, _):
            print(f"board at {target}")
            with connect(target, reply_timeout=0.2) as spoon:
                rows, phases = _script(spoon, samples)
    except KiriSpoonError as exc:
        print(f"demo failed: {exc}", file=sys.stderr)
        return 1
    print(f"\n{'step':22s} {'time s':>7s} {'depth mm':>9s} {'tension N':>9s} "
          f"{'squeeze N':>9s}  state")
    for r in rows:
        print(r)
    print("(depth, tension and squeeze are the board's estimates; protocol/SPEC.md gives each "
          "one's error against the plant)")
    _plot(samples, phases, plot_path)
    print(f"\n{len(samples)} telemetry samples, wrote {plot_path}")
    return 0


def _script(spoon: KiriSpoon, samples: list) -> tuple[list[str], list[tuple]]:
    """Run the demo; returns the table rows and the phases ``(name, start, end, target
    depth m or None)`` on the link's clock."""
    info = spoon.identify()
    print(f"identified: firmware {'.'.join(map(str, info.firmware_version))}, protocol "
          f"{info.protocol_version}, sheet {info.sheet}, node {info.node_id}")
    spoon.on_telemetry(samples.append)
    spoon.set_telemetry_rate(200)
    t0 = time.monotonic()
    rows, phases = [], []
    open_depth, close_depth = spoon.get_param("open_depth"), spoon.get_param("close_depth")

    def step(name: str, target: float | None, call, row: bool = True) -> None:
        start = spoon.link.now()
        st = call()
        phases.append((name, start, spoon.link.now(), target))
        if row:
            rows.append(_row(name, st, t0))

    step("home", 0.0, spoon.home)
    step("open (spoon shape)", open_depth, spoon.open)
    step("close on the food", close_depth, spoon.close)
    step("open", open_depth, spoon.open, row=False)
    for depth_mm in (2.0, 4.0, 6.0, 8.0, 10.0):
        step(f"set_depth {depth_mm:.0f} mm", depth_mm * 1e-3,
             lambda d=depth_mm: spoon.set_depth(d * 1e-3))
    step("open", open_depth, spoon.open)
    spoon.set_telemetry_rate(0)
    return rows, phases


def _plot(samples: list, phases: list[tuple], path: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    if not samples:
        return
    t0 = samples[0].time
    t = [s.time - t0 for s in samples]
    fig, ax = plt.subplots(3, 1, sharex=True, figsize=(8, 6.5))
    ax[0].plot(t, [s.depth * 1e3 for s in samples], label="depth (board's estimate)")
    steps_t, steps_z = [], []
    for name, start, end, target in phases:
        if target is not None:
            steps_t += [start - t0, end - t0]
            steps_z += [target * 1e3, target * 1e3]
    ax[0].plot(steps_t, steps_z, "k--", lw=0.8, label="target depth")
    ax[0].set_ylabel("depth [mm]")
    ax[0].legend(loc="lower right", fontsize=7)
    ax[1].plot(t, [s.tension for s in samples])
    ax[1].axhline(5.0, color="r", lw=0.8, ls=":")
    ax[1].text(t[-1], 5.0, "5 N hard limit", color="r", fontsize=7, ha="right", va="bottom")
    ax[1].set_ylabel("tension [N]")
    ax[2].plot(t, [s.current for s in samples])
    ax[2].set_ylabel("current [A]")
    ax[2].set_xlabel("time [s]")
    for name, start, end, _ in phases:  # the phases: home, open, close (grasp), sweep
        for a in ax:
            a.axvline(start - t0, color="0.8", lw=0.6)
        label = {"home": "home", "open (spoon shape)": "open", "close on the food": "grasp",
                 "set_depth 2 mm": "sweep"}.get(name)
        if label:
            ax[0].text(start - t0, ax[0].get_ylim()[1], f" {label}", fontsize=8, va="top")
    fig.suptitle("kirispoon demo: home, open, grasp, depth sweep, open (200 Hz telemetry)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
