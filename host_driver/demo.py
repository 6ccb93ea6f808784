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
    try:
        target = proc.stdout.readline().strip()
        if not target:
            raise NoDevice(f"the simulator did not start: {proc.stderr.read()[:2000]}")
        yield target, proc
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        proc.stdout.close()
        proc.stderr.close()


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
                rows = _script(spoon, samples)
    except KiriSpoonError as exc:
        print(f"demo failed: {exc}", file=sys.stderr)
        return 1
    print(f"\n{'step':22s} {'time s':>7s} {'depth mm':>9s} {'tension N':>9s} "
          f"{'squeeze N':>9s}  state")
    for r in rows:
        print(r)
    _plot(samples, plot_path)
    print(f"\n{len(samples)} telemetry samples, wrote {plot_path}")
    return 0


def _script(spoon: KiriSpoon, samples: list) -> list[str]:
    info = spoon.identify()
    print(f"identified: firmware {'.'.join(map(str, info.firmware_version))}, protocol "
          f"{info.protocol_version}, sheet {info.sheet}, node {info.node_id}")
    spoon.on_telemetry(samples.append)
    spoon.set_telemetry_rate(200)
    t0 = time.monotonic()
    rows = [_row("home", spoon.home(), t0), _row("open (spoon shape)", spoon.open(), t0)]
    rows.append(_row("close on the food", spoon.close(), t0))
    spoon.open()
    for depth_mm in (2.0, 4.0, 6.0, 8.0, 10.0):
        rows.append(_row(f"set_depth {depth_mm:.0f} mm", spoon.set_depth(depth_mm * 1e-3), t0))
    rows.append(_row("open", spoon.open(), t0))
    spoon.set_telemetry_rate(0)
    return rows


def _plot(samples: list, path: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    if not samples:
        return
    t0 = samples[0].time
    t = [s.time - t0 for s in samples]
    fig, ax = plt.subplots(3, 1, sharex=True, figsize=(7, 6))
    ax[0].plot(t, [s.depth * 1e3 for s in samples])
    ax[0].set_ylabel("depth [mm]")
    ax[1].plot(t, [s.tension for s in samples])
    ax[1].set_ylabel("tension [N]")
    ax[2].plot(t, [s.current for s in samples])
    ax[2].set_ylabel("current [A]")
    ax[2].set_xlabel("time [s]")
    fig.suptitle("kirispoon demo: home, open, grasp, depth sweep, open (telemetry)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
