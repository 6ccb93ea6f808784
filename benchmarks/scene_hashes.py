"""Every scene's trace, hashed: ``python -m benchmarks.scene_hashes [--json]``.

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


def scene_hash(name: str) -> str:
    """SHA-256 (hex) of scene ``name``'s metrics and trace, on the default fidelity."""
    from firmware_model.scenes.runner import run_scene
    result = run_scene(name)
    h = hashlib.sha256(json.dumps(result.metrics, sort_keys=True, default=repr).encode())
    for key, values in sorted(result.trace.arrays().items()):
        h.update(key.encode())
        h.update(values.tobytes())
    return h.hexdigest()


def all_hashes(progress: bool = True) -> dict[str, str]:
    from firmware_model.scenes import SCENES
    out = {}
    with Progress("scene hashes", len(SCENES), enabled=progress) as prog:
        for name in sorted(SCENES):
            out[name] = scene_hash(name)
            prog.step(name)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="one JSON object on stdout")
    args = ap.parse_args(argv)
    hashes = all_hashes()
    if args.json:
        json.dump(hashes, sys.stdout, indent=1)
        print()
    else:
        for name, digest in hashes.items():
            print(f"{name:24s} {digest[:16]}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
