"""Fakes on ptys that behave as the real instruments do, for testing the drivers.

:class:`FakeGrbl` answers G-code lines with ``ok`` or ``error:N`` (unknown commands, moves
outside its travel), answers ``?`` with ``<Run|MPos..>`` while moving and ``<Idle|..>`` when
there, and moves at the commanded feed. :class:`FakeHx711` prints noisy readings in grams,
with an occasional garbled line, at 80 Hz. Both read the true load from a callback, so a fake
GRBL and a fake HX711 around the simulated bench sheet make a complete fake bench.
"""
from __future__ import annotations

import os
import random
import re
import threading
import time
import tty


class _PtyDevice:
    def __init__(self) -> None:
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)
        tty.setraw(self.master)
        self.name = os.ttyname(self.slave)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def start(self):
        self._thread.start()
        return self

    def _run(self) -> None:
        """The device's own loop, in its thread (each device defines it)."""
        raise NotImplementedError

    def write(self, text: str) -> None:
        try:
            os.write(self.master, text.encode())
        except OSError:
            pass

    def close(self) -> None:
        self._stop.set()
        self._thread.join(2)
        for fd in (self.master, self.slave):
            try:
                os.close(fd)
            except OSError:
                pass


class FakeGrbl(_PtyDevice):
    TRAVEL_MM = 50.0

    def __init__(self) -> None:
        super().__init__()
        self.pos = 0.0       # mm
        self.target = 0.0
        self.feed = 300.0    # mm/min
        self._t = time.monotonic()

    def _advance(self) -> None:
        now = time.monotonic()
        step = self.feed / 60.0 * (now - self._t)
        self._t = now
        d = self.target - self.pos
        self.pos = self.target if abs(d) <= step else self.pos + step * (1 if d > 0 else -1)

    def _line(self, line: str) -> None:
        line = line.strip().upper()
        if not line or line in ("G21", "G90", "$X"):
            self.write("ok\r\n")
            return
        m = re.fullmatch(r"G[01] X([-\d.]+)(?: F([\d.]+))?", line)
        if not m:
            self.write("error:20\r\n")  # unsupported or invalid g-code command
            return
        x = float(m.group(1))
        if not 0.0 <= x <= self.TRAVEL_MM:
            self.write("error:15\r\n")  # travel exceeded
            return
        if m.group(2):
            self.feed = float(m.group(2))
        self.target = x
        self.write("ok\r\n")

    def _run(self) -> None:
        buf = b""
        os.set_blocking(self.master, False)
        self.write("Grbl 1.1h ['$' for help]\r\n")
        while not self._stop.is_set():
            self._advance()
            try:
                data = os.read(self.master, 1024)
            except (BlockingIOError, OSError):
                time.sleep(0.002)
                continue
            for ch in data:
                if ch == ord("?"):
                    state = "Idle" if self.pos == self.target else "Run"
                    self.write(f"<{state}|MPos:{self.pos:.3f},0.000,0.000|FS:{self.feed:.0f},0>\r\n")
                elif ch in (10, 13):
                    if buf:
                        self._line(buf.decode("ascii", "replace"))
                    buf = b""
                else:
                    buf += bytes([ch])


class FakeHx711(_PtyDevice):
    def __init__(self, load_newtons, noise_grams: float = 5.0, seed: int = 0) -> None:
        super().__init__()
        self.load = load_newtons
        self.noise = noise_grams
        self.rng = random.Random(seed)

    def _run(self) -> None:
        k = 0
        while not self._stop.is_set():
            grams = self.load() / 9.80665e-3 + self.rng.gauss(0.0, self.noise)
            k += 1
            self.write("w:#?\r\n" if k % 50 == 0 else f"weight: {grams:.2f} g\r\n")
            time.sleep(1 / 80)  # the device's own 80 Hz output rate
