"""Every scene's trace, hashed: ``python -m benchmarks.scene_hashes [--json] [--fidelity F]``.

A refactor that must leave the behaviour bit-identical (the fused cycle, the layout) prints
these before and after: one SHA-256 per scene over its metrics and every trace column's
bytes. Equal hashes mean equal runs, bit for bit.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import sys

from hil_stubs.progress import Progress


def scene_hash(name: str, fidelity: str = "default") -> str:
    """SHA-256 (hex) of scene ``name``'s metrics and trace, on ``fidelity``
    (:data:`firmware_model.plant.FIDELITIES`)."""
    from firmware_model.plant import FIDELITIES
    from firmware_model.scenes.runner import run_scene
    result = run_scene(name, fidelity=FIDELITIES[fidelity])
    h = hashlib.sha256(json.dumps(result.metrics, sort_keys=True, default=repr).encode())
    for key, values in sorted(result.trace.arrays().items()):
        h.update(key.encode())
        h.update(values.tobytes())
    return h.hexdigest()


def all_hashes(progress: bool = True, fidelity: str = "default") -> dict[str, str]:
    from firmware_model.scenes import SCENES
    out = {}
    with Progress(f"scene hashes ({fidelity})", len(SCENES), enabled=progress) as prog:
        for name in sorted(SCENES):
            out[name] = scene_hash(name, fidelity)
            prog.step(name)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="one JSON object on stdout")
    ap.add_argument("--fidelity", default="default", choices=("default", "reduced"),
                    help="the plant's fidelity (the reduced order runs its own cycle)")
    args = ap.parse_args(argv)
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
