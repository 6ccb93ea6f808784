"""Protocol speed: encode+frame and deframe+decode per message, and a 1e6-frame fuzz run.

``python -m hil_stubs.reports.bench_protocol [--fuzz N]``. Targets (issue: protocol): <= 5 us each
way per message, >= 100 k decoded messages per second; the fuzz run must never raise anything
but a ProtocolError.
"""
from __future__ import annotations

import argparse
import random
import time

import protocol as p
from hil_stubs.progress import Progress

SAMPLES = [p.SetDepth(7, 0.008, 0.05), p.Heartbeat(0), p.Telemetry(123, 0.005, 1.25, 0.3),
           p.StatusState(p.State.HOLDING, p.Fault.NONE, p.ActiveLimit.GRIP, p.StatusFlag.HOMED,
                         0.5, 3), p.Ack(7, 6)]


def measure_codec(n: int = 20_000) -> list[dict]:
    rows = []
    for msg in SAMPLES:
        t0 = time.perf_counter()
        for _ in range(n):
            frame = p.encode(msg)
        enc = (time.perf_counter() - t0) / n
        stream = frame * n
        d = p.Deframer()
        t0 = time.perf_counter()
        got = sum(1 for _ in d.feed(stream))
        dec = (time.perf_counter() - t0) / n
        assert got == n
        rows.append({"message": msg.name, "encode_us": enc * 1e6, "decode_us": dec * 1e6,
                     "decoded_per_s": 1.0 / dec})
    return rows


def fuzz(n: int, seed: int = 1, show: bool = True) -> dict:
    """``n`` random and mutated frames through one deframer; counts what came out."""
    rng = random.Random(seed)
    seeds = [p.encode(m)[:-1] for m in SAMPLES]
    d = p.Deframer()
    valid = errors = escaped = 0
    t0 = time.perf_counter()
    prog = Progress("fuzz", 10) if show else None
    for i in range(n):
        if i % 2:
            f = bytearray(rng.choice(seeds))
            for _ in range(rng.randint(1, 4)):
                pos = rng.randrange(len(f))
                f[pos] ^= 1 << rng.randrange(8)
            changed = bytes(f) not in seeds  # flips can cancel, leaving the frame intact
            data = bytes(f) + b"\x00"
        else:
            changed = True
            data = rng.randbytes(rng.randint(0, 20)) + b"\x00"
        for out in d.feed(data):
            if isinstance(out, p.Message):
                valid += 1
                escaped += changed and i % 2 == 1
            elif isinstance(out, p.ProtocolError):
                errors += 1
            else:  # pragma: no cover - the property under test
                raise AssertionError(f"decoder produced {out!r}")
        if prog and (i + 1) % (n // 10) == 0:
            prog.step()
    if prog:
        prog.__exit__()
    return {"frames": n, "decoded": valid, "errors": errors, "mutants_accepted": escaped,
            "frames_per_s": n / (time.perf_counter() - t0)}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--fuzz", type=int, default=1_000_000)
    args = ap.parse_args(argv)
    rows = measure_codec()
    print(f"{'message':14s} {'encode us':>10s} {'decode us':>10s} {'decoded/s':>12s}")
    for r in rows:
        print(f"{r['message']:14s} {r['encode_us']:10.2f} {r['decode_us']:10.2f} "
              f"{r['decoded_per_s']:12.0f}")
    worst = max(max(r["encode_us"], r["decode_us"]) for r in rows)
    print(f"worst {worst:.2f} us (target <= 5 us: {5 / worst:.2f}x)")
    f = fuzz(args.fuzz)
    print(f"fuzz: {f['frames']} frames, {f['errors']} rejected, {f['decoded']} decoded "
          f"({f['mutants_accepted']} of them changed frames that still passed the CRC), "
          f"{f['frames_per_s']:.0f} frames/s, no exception escaped")


if __name__ == "__main__":
    main()
