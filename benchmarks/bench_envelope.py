"""The hardware lever of the impact envelope: a softer string (a series spring) against the
safe pulling speed and the step time.

The envelope ``v <= (F_hard - F_sheet - F_friction) / sqrt(k m)`` is set by the string's
stiffness ``k`` and the rotor's reflected mass ``m``. ``python -m benchmarks.bench_envelope
[--plot FILE]`` runs, for each stiffness, the step-depth scene (0 -> 8 mm) and a rigid jam at
7 mm, with the board built for that string, and prints the envelope at three pulls, the
settle time and the jam's peak tension: a builder's table for choosing a spring.
"""
from __future__ import annotations

import argparse
from pathlib import Path

from firmware_model.firmware.axis import Firmware
from firmware_model.firmware.config import BoardConfig
from firmware_model.scenes.runner import run_scene
from firmware_model.scenes import Event, Scene
from hil_stubs.progress import Progress

STIFFNESSES = (2.6e4, 1.3e4, 6.5e3, 3.2e3, 1.6e3)  #: N/m: the braided line, then springs
_JAM = Scene("jam-7mm", "pull toward 12.5 mm into a rigid jam at 7 mm", 1.5,
             (Event(0.1, "jam", 7e-3), Event(0.2, "displacement", 12.5e-3)),
             ("peak_tension_N", "fault"))


def sweep(stiffnesses=STIFFNESSES) -> list[dict]:
    rows = []
    with Progress("envelope sweep", len(stiffnesses)) as prog:
        for k in stiffnesses:
            fw = Firmware(BoardConfig(string_stiffness=k))
            step = run_scene("step-depth", string_stiffness=k, duration=2.0).metrics
            jam = run_scene(_JAM, string_stiffness=k).metrics
            rows.append({"string_N_per_m": k,
                         "envelope_mm_s": {f"{dx * 1e3:.0f} mm": fw.pull_speed_envelope(dx) * 1e3
                                           for dx in (0.0, 5e-3, 10e-3)},
                         "step_settle_s": step["settle_time_s"],
                         "jam_peak_N": jam["peak_tension_N"], "jam_fault": jam["fault"]})
            prog.step(f"{k:.0f} N/m")
    return rows


def print_table(rows: list[dict]) -> None:
    print(f"{'string N/m':>10s} {'v@0 mm/s':>9s} {'v@5':>6s} {'v@10':>6s} "
          f"{'step 0-8 mm s':>13s} {'jam peak N':>10s}")
    for r in rows:
        v = list(r["envelope_mm_s"].values())
        print(f"{r['string_N_per_m']:10.0f} {v[0]:9.1f} {v[1]:6.1f} {v[2]:6.1f} "
              f"{r['step_settle_s']:13.3f} {r['jam_peak_N']:10.2f}")


def plot(rows: list[dict], path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    k = [r["string_N_per_m"] for r in rows]
    fig, (a, b) = plt.subplots(1, 2, figsize=(9, 3.5))
    for label in rows[0]["envelope_mm_s"]:
        a.plot(k, [r["envelope_mm_s"][label] for r in rows], "o-", label=f"at {label}")
    a.set(xscale="log", xlabel="string stiffness (N/m)", ylabel="safe pulling speed (mm/s)")
    a.legend()
    b.plot(k, [r["step_settle_s"] for r in rows], "o-", label="step 0-8 mm settle (s)")
    b.plot(k, [r["jam_peak_N"] for r in rows], "s-", label="jam at 7 mm: peak (N)")
    b.set(xscale="log", xlabel="string stiffness (N/m)")
    b.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--plot", type=Path, help="PNG of speed and step time against stiffness")
    args = ap.parse_args()
    rows = sweep()
    print_table(rows)
    if args.plot:
        plot(rows, args.plot)
        print(f"wrote {args.plot}")


if __name__ == "__main__":
    main()
