"""A line-oriented HX711 load-cell amplifier board over serial (one reading per line).

Such boards (an HX711 on an Arduino-class MCU) stream readings like ``1234.5`` or
``weight: 1234.5 g`` at 10 or 80 Hz. ``scale`` converts the printed number to newtons (for
grams, 9.80665e-3). Lines that do not parse are skipped and counted.
"""
from __future__ import annotations

import re
import time

import serial

from .errors import InstrumentError
from .instruments import LoadCell

_NUMBER = re.compile(r"[-+]?\d+(?:\.\d*)?(?:[eE][-+]?\d+)?")


class Hx711LoadCell(LoadCell):
    def __init__(self, port: str, scale: float = 9.80665e-3, baudrate: int = 115200,
                 timeout: float = 2.0):
        try:
            self.ser = serial.serial_for_url(port, baudrate=baudrate, timeout=0.5)
        except (serial.SerialException, OSError, ValueError) as exc:
            raise InstrumentError("hx711", f"cannot open {port}: {exc}") from None
        self.scale, self.timeout = scale, timeout
        self.offset = 0.0
        self.bad_lines = 0

    def _reading(self) -> float:
        end = time.monotonic() + self.timeout
        while time.monotonic() < end:
            line = self.ser.readline().decode("ascii", "replace")
            m = _NUMBER.search(line)
            if m and line.endswith("\n"):
                return float(m.group(0)) * self.scale
            if line:
                self.bad_lines += 1
        raise InstrumentError("hx711", f"no reading in {self.timeout} s")

    def read(self, samples: int = 10) -> float:
        self.ser.reset_input_buffer()
        return sum(self._reading() for _ in range(samples)) / samples - self.offset

    def tare(self, samples: int = 20) -> None:
        self.offset = 0.0
        self.offset = self.read(samples)

    def close(self) -> None:
        self.ser.close()
