"""A G-code stage driven by GRBL 1.1 over serial: the bench's lead screw.

GRBL answers every line with ``ok`` or ``error:N``, and a ``?`` (sent without a newline)
with a status report ``<Idle|MPos:x,y,z|...>``. A move is sent as ``G1 X<mm> F<mm/min>`` in
absolute mode and is done when the report says ``Idle`` at the target.
"""
from __future__ import annotations

import re
import time

import serial

from .errors import InstrumentError
from .instruments import Stage

_STATUS = re.compile(r"<(\w+)\|MPos:([-\d.]+),")


class GrblStage(Stage):
    """Millimetres on the wire (GRBL's unit), metres at this API. ``axis`` is the G-code axis."""

    def __init__(self, port: str, axis: str = "X", feed_mm_min: float = 300.0,
                 timeout: float = 30.0, baudrate: int = 115200):
        try:
            self.ser = serial.serial_for_url(port, baudrate=baudrate, timeout=0.5)
        except (serial.SerialException, OSError, ValueError) as exc:
            raise InstrumentError("grbl", f"cannot open {port}: {exc}") from None
        self.axis, self.feed, self.timeout = axis, feed_mm_min, timeout
        self.ser.write(b"\r\n\r\n")  # wake up; GRBL prints its banner
        self.ser.reset_input_buffer()
        self.command("G21")  # millimetres
        self.command("G90")  # absolute

    def command(self, line: str) -> None:
        """Send one G-code line and wait for ``ok``; ``error:N`` raises."""
        self.ser.write((line + "\n").encode("ascii"))
        end = time.monotonic() + self.timeout
        while time.monotonic() < end:
            reply = self.ser.readline().decode("ascii", "replace").strip()
            if reply == "ok":
                return
            if reply.startswith("error:"):
                raise InstrumentError("grbl", f"{line!r} -> {reply}")
            if reply.startswith("ALARM"):
                raise InstrumentError("grbl", f"alarm: {reply}")
        raise InstrumentError("grbl", f"no ok for {line!r}")

    def _status(self) -> tuple[str, float]:
        self.ser.write(b"?")
        end = time.monotonic() + 2.0
        while time.monotonic() < end:
            m = _STATUS.search(self.ser.readline().decode("ascii", "replace"))
            if m:
                return m.group(1), float(m.group(2)) * 1e-3
        raise InstrumentError("grbl", "no status report")

    def move_to(self, position: float) -> None:
        self.command(f"G1 {self.axis}{position * 1e3:.4f} F{self.feed:.0f}")
        end = time.monotonic() + self.timeout
        while time.monotonic() < end:
            state, pos = self._status()
            if state == "Idle" and abs(pos - position) < 1e-6:
                return
            time.sleep(0.02)  # poll the instrument (real hardware, not the model)
        raise InstrumentError("grbl", f"did not reach {position * 1e3:.3f} mm")

    def position(self) -> float:
        return self._status()[1]

    def close(self) -> None:
        self.ser.close()
