"""PNG figures (matplotlib, Agg): a scene's trace and a sheet's curves. Millimetres on axes."""
from __future__ import annotations

from pathlib import Path

import numpy as np


def _pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def plot_trace(tr: dict, path: Path, title: str = "") -> None:
    """Depth (mm), tension (N) and current (A) against time (s)."""
    plt = _pyplot()
    fig, ax = plt.subplots(3, 1, sharex=True, figsize=(7, 6))
    ax[0].plot(tr["t"], np.asarray(tr["depth"]) * 1e3)
    ax[0].set_ylabel("depth [mm]")
    ax[1].plot(tr["t"], tr["tension"], label="tension")
    if "squeeze" in tr and np.any(np.asarray(tr["squeeze"]) > 0):
        ax[1].plot(tr["t"], tr["squeeze"], label="squeeze on food")
        ax[1].legend()
    ax[1].set_ylabel("force [N]")
    ax[2].plot(tr["t"], tr["current"])
    ax[2].set_ylabel("current [A]")
    ax[2].set_xlabel("time [s]")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_sheet(sheet, path: Path) -> None:
    """The paper's Fig. ``validate`` (a)-(c) for one sheet: width, depth, force vs pull."""
    plt = _pyplot()
    dx = np.linspace(0.0, 0.95 * sheet.dx_max, 400)
    g = sheet.geometry(dx)
    fig, ax = plt.subplots(1, 3, figsize=(11, 3.4))
    for a, y, label in zip(ax, (g.ly * 1e3, g.lz * 1e3, g.force),
                           ("width ly [mm]", "depth lz [mm]", "tensile force Ft [N]")):
        a.plot(dx * 1e3, y)
        a.set_xlabel("pull dx [mm]")
        a.set_ylabel(label)
        a.grid(alpha=0.3)
    fig.suptitle(f"sheet {sheet.name}: {sheet.material}, lx0 {sheet.lx0 * 1e3:.1f} mm, "
                 f"ly0 {sheet.ly0 * 1e3:.1f} mm, kx {sheet.kx} N/m, ky {sheet.ky} N/m")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
