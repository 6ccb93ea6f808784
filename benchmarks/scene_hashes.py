"""Every scene's trace, hashed: ``python -m benchmarks.scene_hashes [--json] [--fidelity F]``.

A refactor that must leave the behaviour bit-identical (the fused cycle, the layout) prints
these before and after: one SHA-256 per scene over its metrics and every trace column's
bytes. Equal hashes mean equal runs, bit for bit.

``--against-pure`` checks the compiled build (:mod:`firmware_model.compiled`) against the
pure modules: every scene on both fidelities, here and in a child with ``KIRISPOON_PURE=1``,
a table of both, and exit status 1 on any difference (``.ci/run`` runs it).
"""
from __future__ import annotations

import argparse
import json
import sys

from hil_stubs.progress import Progress


def scene_hash(name: str, fidelity: str = "default") -> str:
    """SHA-256 (hex) of scene ``name``'s metrics and trace, on ``fidelity``
    (:data:`firmware_model.plant.FIDELITIES`)."""
    from firmware_model.plant import FIDELITIES
    from firmware_model.scenes.runner import run_scene
    from hil_stubs.reports.bench_build import trace_hash
    return trace_hash(run_scene(name, fidelity=FIDELITIES[fidelity]))


def all_hashes(progress: bool = True, fidelity: str = "default") -> dict[str, str]:
    from firmware_model.scenes import SCENES
    out = {}
    with Progress(f"scene hashes ({fidelity})", len(SCENES), enabled=progress) as prog:
        for name in sorted(SCENES):
            out[name] = scene_hash(name, fidelity)
            prog.step(name)
    return out


def against_pure() -> int:
    """Compiled against pure, every scene on both fidelities: 0 when all are identical."""
    import firmware_model
    if not firmware_model.COMPILED:
        print(f"no compiled build runs here ({firmware_model.compiled.REASON}): nothing to "
              "compare", file=sys.stderr)
        return 1
    mismatches = 0
    for fidelity in ("default", "reduced"):
        compiled = all_hashes(fidelity=fidelity)
        pure = firmware_model.compiled.run_pure("benchmarks.scene_hashes", "--json",
                                                "--fidelity", fidelity)
        print(f"{'scene':24s} {'fidelity':8s} {'compiled':16s} {'pure':16s}")
        for name in sorted(set(compiled) | set(pure)):
            same = compiled.get(name) == pure.get(name)
            mismatches += not same
            print(f"{name:24s} {fidelity:8s} {compiled.get(name, '-')[:16]:16s} "
                  f"{pure.get(name, '-')[:16]:16s}{'' if same else '  DIFFERENT'}")
    print(f"compiled against pure: {mismatches} scene runs differ")
    return 1 if mismatches else 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="one JSON object on stdout")
    ap.add_argument("--fidelity", default="default", choices=("default", "reduced"),
                    help="the plant's fidelity (the reduced order runs its own cycle)")
    ap.add_argument("--against-pure", action="store_true",
                    help="compare the compiled build with the pure modules, both fidelities")
    args = ap.parse_args(argv)
    if args.against_pure:
        return against_pure()
    hashes = all_hashes(fidelity=args.fidelity)
    if args.json:
        json.dump(hashes, sys.stdout, indent=1)
        print()
    else:
        for name, digest in hashes.items():
            print(f"{name:24s} {digest[:16]}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
