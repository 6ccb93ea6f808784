"""Simulated instruments on one shared bench: a lead-screw stage, a load cell, calipers.

* Stage: a 1 mm-pitch lead screw on a 200-step motor at 16 microsteps (0.3125 um per
  microstep), 5 um of backlash taken up in one direction; what GRBL-driven bench stages are.
* Load cell: a 5 kg (49 N) bar cell on an HX711 at 10 Hz, 24 bits; its noise in a lab is about
  0.05 N rms with the sheet's few-newton range (the noise the fit must survive).
* Calipers: 0.01 mm resolution, 0.05 mm rms reading scatter on a soft part.
All noise is seeded.
"""
from __future__ import annotations

import random

from .bench_sheet import BenchSheet
from .instruments import DimensionGauge, LoadCell, Stage


class SimulatedBench:
    """Holds the true state (the stage position) that the simulated instruments observe."""

    def __init__(self, sheet: BenchSheet, seed: int = 0):
        self.sheet = sheet
        self.rng = random.Random(seed)
        self.position = 0.0


class SimStage(Stage):
    MICROSTEP = 1e-3 / (200 * 16)
    BACKLASH = 5e-6

    def __init__(self, bench: SimulatedBench):
        self.bench = bench
        self._commanded = 0.0

    def move_to(self, position: float) -> None:
        steps = round(position / self.MICROSTEP)
        target = steps * self.MICROSTEP
        backlash = -self.BACKLASH if target < self._commanded else 0.0
        self._commanded = target
        top = self.bench.sheet.sheet.model_top
        self.bench.position = min(max(target + backlash, 0.0), top)

    def position(self) -> float:
        return self._commanded


class SimLoadCell(LoadCell):
    NOISE = 0.05
    LSB = 49.0 / (1 << 23)

    def __init__(self, bench: SimulatedBench):
        self.bench = bench
        self.offset = 0.0

    def _raw(self) -> float:
        f = self.bench.sheet.force(self.bench.position) + self.bench.rng.gauss(0.0, self.NOISE)
        return round(f / self.LSB) * self.LSB

    def read(self, samples: int = 10) -> float:
        return sum(self._raw() for _ in range(samples)) / samples - self.offset

    def tare(self, samples: int = 20) -> None:
        self.offset = 0.0
        self.offset = self.read(samples)


class SimCalipers(DimensionGauge):
    NOISE = 0.05e-3
    RESOLUTION = 0.01e-3

    def __init__(self, bench: SimulatedBench):
        self.bench = bench

    def _read(self, value: float) -> float:
        v = value + self.bench.rng.gauss(0.0, self.NOISE)
        return round(v / self.RESOLUTION) * self.RESOLUTION

    def measure(self) -> tuple[float, float, float]:
        s, x = self.bench.sheet, self.bench.position
        return (self._read(s.sheet.lx0 + x), self._read(s.width(x)), self._read(s.depth(x)))
