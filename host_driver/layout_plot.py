"""``kirispoon plot-mcap FILE --out PNG``: the shipped Foxglove layout's panels drawn from an
MCAP file (``kirispoon record``, ``kirispoon scene --mcap``), without the Foxglove app.

Each ``Plot`` panel of ``protocol/foxglove_layout.json`` becomes an axis with its paths
(``/topic.field``) against time; the ``StateTransitions`` panel becomes bands of the state,
the faults and the active limit. A path whose topic the file lacks (``/truth/plant`` in a
recording of a real board) is left out. Lengths are drawn in mm, as at every human edge.
"""
from __future__ import annotations

import json
import math
import zlib
from pathlib import Path

import protocol as p

from .errors import KiriSpoonError

LAYOUT = Path(p.__file__).parent / "foxglove_layout.json"


class PlotError(KiriSpoonError):
    """The file is not an MCAP recording the layout can draw."""


def read_topics(path: Path | str) -> dict[str, tuple[list[float], list[dict]]]:
    """Every JSON topic of the MCAP file: ``{topic: (log times in s, rows)}``."""
    from mcap.exceptions import McapError
    from mcap.reader import make_reader
    topics: dict[str, tuple[list[float], list[dict]]] = {}
    try:
        with open(path, "rb") as f:
            for _, channel, message in make_reader(f).iter_messages():
                stamps, rows = topics.setdefault(channel.topic, ([], []))
                stamps.append(message.log_time * 1e-9)
                rows.append(json.loads(message.data))
    except (OSError, McapError, ValueError) as exc:
        raise PlotError(f"cannot read {path}: {exc}") from None
    return topics


def plot_layout(mcap: Path | str, out: Path | str, layout: Path = LAYOUT) -> list[str]:
    """Draw ``layout``'s panels from ``mcap`` into the PNG ``out``; returns the paths drawn."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    topics = read_topics(mcap)
    if not topics:
        raise PlotError(f"{mcap} has no messages")
    t0 = min(stamps[0] for stamps, _ in topics.values())
    panels = json.loads(Path(layout).read_text())["configById"]
    fig, axes = plt.subplots(len(panels), 1, sharex=True, figsize=(9, 2.4 * len(panels)),
                             squeeze=False)
    drawn = []
    for ax, (key, panel) in zip(axes[:, 0], panels.items()):
        title = panel.get("title", key)
        metres = "(m)" in title
        ax.set_title(title.replace("(m)", "(mm)") if metres else title, fontsize=9)
        for row, path in enumerate(panel["paths"]):
            name, _, field = path["value"].partition(".")
            if name not in topics:
                continue
            stamps, rows = topics[name]
            t = [s - t0 for s in stamps]
            values = [r[field] for r in rows]
            drawn.append(path["value"])
            if key.startswith("StateTransitions"):
                _bands(ax, t, values, row)
            else:
                scale = 1e3 if metres else 1.0  # (not known, null, is a gap in the line)
                ax.plot(t, [math.nan if v is None else v * scale for v in values],
                        label=path.get("label", field), linewidth=1.0)
        if key.startswith("Plot"):
            ax.legend(fontsize=7, loc="best")
            ax.grid(alpha=0.3)
        else:  # a row per path, named by its field
            fields = [path["value"].partition(".")[2] for path in panel["paths"]]
            ax.set_yticks(range(len(fields)), fields, fontsize=7)
    axes[-1, 0].set_xlabel("time (s)")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return drawn


def _bands(ax, t: list[float], values: list[str], row: int) -> None:
    """One row of the state panel: a band per run of equal values, named where it fits."""
    start = 0
    span = (t[-1] - t[0]) or 1.0
    for i in range(1, len(values) + 1):
        if i == len(values) or values[i] != values[start]:
            end = t[i] if i < len(values) else t[-1]
            ax.broken_barh([(t[start], end - t[start])], (row - 0.4, 0.8),
                           color=f"C{zlib.crc32(values[start].encode()) % 10}", alpha=0.5)
            if end - t[start] > 0.06 * span:
                ax.text(t[start], row, f" {values[start]}", va="center", fontsize=7)
            start = i
