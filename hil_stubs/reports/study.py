"""``kirispoon report study`` and ``kirispoon report grip``: the paper's user study on the
simulated arm (:mod:`hil_stubs.study`).

* :func:`study_report`: every study scene with both utensils, carried and spilled mass; with
  ``--plot``, bars laid out as the paper's results figure (transferred weight and spills,
  Kiri-Spoon beside the rigid spoon, per food).
* :func:`grip_report`: ``grip_force`` swept over its register range on one carry food: the
  least grip that carries it across, the greatest that does not damage it, the factory
  0.6 N marked.
* :func:`depth_report`: each bowl food scooped and carried at depths across the stroke.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from firmware_model.plant import FOODS
from protocol import params as regmap

from ..errors import StudyError
from ..progress import Progress
from ..study.scenes import STUDY_SCENES, UTENSILS, run_study

#: N of grip swept (the register's range, denser where the study foods' window opens)
GRIPS = (0.0, 0.01, 0.02, 0.05, 0.1, 0.2, 0.4, 0.6, 0.8, 1.0, 1.5, 2.0, 2.5, 3.0)
QUICK_GRIPS = (0.0, 0.3, 0.6, 1.5, 3.0)  #: N, ``--quick``
#: m of depth a bowl food is scooped and carried at
DEPTHS = (1e-3, 2e-3, 3e-3, 4e-3, 6e-3, 8e-3, 10e-3, 12e-3)
_ROW_KEYS = ("dropped", "carried_g", "spilled_g", "peak_squeeze_N", "damaged", "hold_margin",
             "grip_limit")


def study_report(progress: bool = True) -> dict:
    """Both utensils on every study scene: one row each."""
    rows = []
    with Progress("study scenes", len(STUDY_SCENES) * len(UTENSILS), enabled=progress) as prog:
        for name, scene in STUDY_SCENES.items():
            for utensil in UTENSILS:
                m = run_study(name, utensil=utensil).metrics
                rows.append({"scene": name, "food": scene.food, "utensil": utensil,
                             **{k: m[k] for k in _ROW_KEYS}})
                prog.step(f"{name} {utensil}")
    totals = {u: {k: sum(r[k] for r in rows if r["utensil"] == u)
                  for k in ("carried_g", "spilled_g")} for u in UTENSILS}
    return {"rows": rows, "totals": totals}


def grip_report(food: str, progress: bool = True, quick: bool = False) -> dict:
    """``carry-<food>`` at every grip of :data:`GRIPS` (``quick``: :data:`QUICK_GRIPS`): the
    window of grips that carry it across undamaged."""
    grips = QUICK_GRIPS if quick else GRIPS
    name = f"carry-{food}"
    if name not in STUDY_SCENES:
        foods = ", ".join(s.food for s in STUDY_SCENES.values() if not s.scoop)
        raise StudyError(f"no carry for {food!r}; the carry foods: {foods}")
    rows = []
    with Progress(f"grip sweep {food}", len(grips), enabled=progress) as prog:
        for grip in grips:
            m = run_study(name, grip_force=grip).metrics
            rows.append({"grip_force_N": grip, **{k: m[k] for k in _ROW_KEYS}})
            prog.step(f"{grip:.2f} N")
    carries = [r["grip_force_N"] for r in rows if not r["dropped"]]
    least = next((g for g in grips if all(
        not r["dropped"] for r in rows if r["grip_force_N"] >= g)), None)
    undamaged = [r["grip_force_N"] for r in rows if not r["damaged"]]
    greatest = next((g for g in reversed(grips) if all(
        not r["damaged"] for r in rows if r["grip_force_N"] <= g)), None)
    default = regmap.lookup("grip_force").default
    # from here up the tension limit holds the grip short of its force: more grip_force
    # buys no squeeze without a higher tension_limit
    capped = next((r["grip_force_N"] for r in rows if r["grip_limit"] == "TENSION"), None)
    return {"food": food, "rows": rows, "least_carrying_N": least, "tension_held_from_N": capped,
            "crush_N": FOODS[food].crush,
            "greatest_undamaged_N": greatest, "default_N": default,
            "default_inside": least is not None and greatest is not None
            and least <= default <= greatest,
            "carrying_N": carries, "undamaged_N": undamaged}


def depth_report(progress: bool = True) -> dict:
    """Every bowl food scooped and carried by Kiri-Spoon held at each depth of
    :data:`DEPTHS` (no close after the scoop)."""
    foods = [s.food for s in STUDY_SCENES.values() if s.scoop]
    rows = []
    with Progress("depth sweep", len(foods) * len(DEPTHS), enabled=progress) as prog:
        for food in foods:
            for depth in DEPTHS:
                m = run_study(f"scoop-{food}", depth=depth).metrics
                rows.append({"food": food, "depth_mm": depth * 1e3,
                             "carried_g": m["carried_g"], "spilled_g": m["spilled_g"]})
                prog.step(f"{food} {depth * 1e3:.0f} mm")
    return {"rows": rows}


def print_study(report: dict) -> None:
    print(f"{'scene':16s} {'utensil':7s} {'carried g':>9s} {'spilled g':>9s} {'dropped':>7s} "
          f"{'squeeze N':>9s} {'damaged':>7s} {'hold margin':>11s}")
    for r in report["rows"]:
        margin = "locked" if r["hold_margin"] is None else f"{r['hold_margin']:.2f}"
        print(f"{r['scene']:16s} {r['utensil']:7s} {r['carried_g']:9.3f} {r['spilled_g']:9.3f} "
              f"{str(r['dropped']):>7s} {r['peak_squeeze_N']:9.2f} {str(r['damaged']):>7s} "
              f"{margin:>11s}")
    for u, t in report["totals"].items():
        print(f"total {u:5s}: carried {t['carried_g']:.3f} g, spilled {t['spilled_g']:.3f} g")


def print_grip(report: dict) -> None:
    print(f"grip window for carry-{report['food']} (0.5 m in 2 s, pitch 15 deg):")
    print(f"{'grip N':>7s} {'dropped':>7s} {'squeeze N':>9s} {'damaged':>7s} {'hold margin':>11s} "
          f"{'held by':>7s}")
    for r in report["rows"]:
        mark = "  <- default" if r["grip_force_N"] == report["default_N"] else ""
        margin = "locked" if r["hold_margin"] is None else f"{r['hold_margin']:.2f}"
        print(f"{r['grip_force_N']:7.2f} {str(r['dropped']):>7s} {r['peak_squeeze_N']:9.2f} "
              f"{str(r['damaged']):>7s} {margin:>11s} {r['grip_limit']:>7s}{mark}")
    top = report["greatest_undamaged_N"]
    print(f"window: carries from {report['least_carrying_N']} N, undamaged up to {top} N"
          f"{' (the register maximum: no grip damages it)' if top == GRIPS[-1] else ''}; "
          f"the default {report['default_N']} N is "
          f"{'inside' if report['default_inside'] else 'OUTSIDE'}")
    print(f"peak squeeze over the sweep: {max(r['peak_squeeze_N'] for r in report['rows']):.2f} N "
          f"(crush {report['crush_N']} N)")
    if report["tension_held_from_N"] is not None:
        print(f"from {report['tension_held_from_N']} N of grip the tension limit holds the grip "
              "short of its force: more squeeze needs a higher tension_limit")


def print_depths(report: dict) -> None:
    print(f"{'food':9s} {'depth mm':>8s} {'carried g':>9s} {'spilled g':>9s}")
    for r in report["rows"]:
        print(f"{r['food']:9s} {r['depth_mm']:8.1f} {r['carried_g']:9.3f} {r['spilled_g']:9.3f}")


def plot_study(report: dict, path: Path) -> None:
    """Bars as the paper's results figure: per food, transferred (carried) and spilled mass,
    the rigid spoon beside Kiri-Spoon."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    foods = list(dict.fromkeys(r["food"] for r in report["rows"]))
    x = np.arange(len(foods))
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    for ax, key, title in ((axes[0], "carried_g", "Transferred weight"),
                           (axes[1], "spilled_g", "Spills")):
        for k, (utensil, label) in enumerate((("rigid", "traditional (rigid spoon)"),
                                              ("kiri", "Kiri-Spoon"))):
            vals = [next(r[key] for r in report["rows"]
                         if r["food"] == f and r["utensil"] == utensil) for f in foods]
            ax.bar(x + (k - 0.5) * 0.38, vals, 0.38, label=label)
        ax.set_xticks(x, foods, rotation=30)
        ax.set_ylabel("g")
        ax.set_title(title)
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
