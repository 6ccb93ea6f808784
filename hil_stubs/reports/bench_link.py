"""Link speed: status round trip to the paced simulator over a pty and over SLCAN, and
1 kHz telemetry for a while with the gap count.

``python -m hil_stubs.reports.bench_link [--requests N] [--telemetry-s S]``. Targets (issue: host
driver): pty median <= 0.5 ms and p99 <= 2 ms; SLCAN median <= 1 ms; 60 s of 1 kHz
telemetry with no sequence gap.
"""
from __future__ import annotations

import argparse
import statistics
import time

import host_driver as hd
from host_driver.demo import simulator_process
from hil_stubs.progress import Progress


def round_trips(target: str, n: int, period: float = 2e-3) -> list[float]:
    """Seconds per ``status()`` (request, four status frames, ack), one every ``period`` s as
    a 500 Hz control loop would ask: back to back, requests would queue behind the board's
    1 kHz message loop and measure that queue instead of the link."""
    with hd.connect(target, reply_timeout=0.2) as spoon:
        spoon.wait_ready()
        out = []
        next_t = time.perf_counter()
        for _ in range(n):
            next_t += period
            t0 = time.perf_counter()
            spoon.status()
            out.append(time.perf_counter() - t0)
            time.sleep(max(0.0, next_t - time.perf_counter()))  # the caller's own loop rate
        return out


def telemetry_gaps(target: str, seconds: float) -> dict:
    with hd.connect(target, reply_timeout=0.2) as spoon:
        spoon.wait_ready()
        got: list[hd.TelemetrySample] = []
        spoon.on_telemetry(got.append)
        spoon.set_telemetry_rate(1000)
        with Progress("telemetry", int(seconds)) as prog:
            for _ in range(int(seconds)):
                time.sleep(1.0)  # wall-clock run of a real-time link, not a model wait
                prog.step(f"{len(got)} frames")
        spoon.set_telemetry_rate(0)
        return {"seconds": seconds, "frames": len(got), "gaps": spoon.telemetry_gaps,
                "rate_hz": len(got) / seconds}


def _pct(xs: list[float], q: float) -> float:
    s = sorted(xs)
    return s[min(len(s) - 1, int(q * len(s)))]


def measure(requests: int = 500, telemetry_s: float = 60.0) -> dict:
    out = {}
    for kind, args in (("pty", ("--serial",)), ("slcan", ("--slcan",))):
        with simulator_process(*args) as (target, _proc):
            rt = round_trips(target, requests)
            out[kind] = {"median_ms": statistics.median(rt) * 1e3,
                         "p90_ms": _pct(rt, 0.90) * 1e3, "p99_ms": _pct(rt, 0.99) * 1e3,
                         "max_ms": max(rt) * 1e3, "over_2ms": sum(t > 2e-3 for t in rt),
                         "requests": requests}
            if kind == "pty" and telemetry_s > 0:
                out["telemetry"] = telemetry_gaps(target, telemetry_s)
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--requests", type=int, default=500)
    ap.add_argument("--telemetry-s", type=float, default=60.0)
    args = ap.parse_args(argv)
    r = measure(args.requests, args.telemetry_s)
    print(f"{'link':6s} {'median ms':>10s} {'p90 ms':>8s} {'p99 ms':>8s} {'max ms':>8s} "
          f"{'> 2 ms':>7s}  target")
    for kind, target in (("pty", "median <= 0.5, p99 <= 2"), ("slcan", "median <= 1")):
        k = r[kind]
        print(f"{kind:6s} {k['median_ms']:10.3f} {k['p90_ms']:8.3f} {k['p99_ms']:8.3f} "
              f"{k['max_ms']:8.3f} {k['over_2ms']:4d}/{k['requests']:<4d} {target}")
    if "telemetry" in r:
        t = r["telemetry"]
        print(f"telemetry: {t['frames']} frames in {t['seconds']:.0f} s "
              f"({t['rate_hz']:.0f} Hz), {t['gaps']} lost")


if __name__ == "__main__":
    main()
