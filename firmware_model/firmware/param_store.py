"""Parameters: live values of the register map and their persistent image.

The image lives in a simulated flash of two slots (A/B), as a real board keeps it:

* a save writes the *inactive* slot, byte by byte, with a generation one above the active
  slot's, then its CRC-32 last; the active slot is never touched;
* at boot the valid slot (magic, length and CRC-32 all good) with the highest generation wins.

A power loss at any byte of a save therefore leaves the old image bootable (the new slot's CRC
fails), and a completed save makes the new one win. Both slots invalid means factory defaults
plus PARAMS_CORRUPT; an empty (erased) flash means defaults without a fault.
"""
from __future__ import annotations

import os
import struct
import zlib
from dataclasses import dataclass, field
from pathlib import Path

from protocol import params as regmap
from protocol.enums import NackReason
from protocol.errors import FieldError

from ..errors import FirmwareModelError
from ..sheet.kirigami import DEFAULT_SHEET, Sheet

MAGIC = b"KSP1"
_HEAD = struct.Struct("<4sIH")      # magic, generation, entry count
_ENTRY = struct.Struct("<Hd")       # param id, value
SLOT_SIZE = _HEAD.size + _ENTRY.size * len(regmap.PARAMS) + 4
ERASED = 0xFF


class ParamWriteRefused(FirmwareModelError):
    """A host write the register map refuses; ``reason`` is the nack to send."""

    def __init__(self, reason: NackReason, message: str):
        super().__init__(message)
        self.reason = reason


@dataclass
class Flash:
    """Two slots of ``SLOT_SIZE`` bytes in a file (or in memory if ``path`` is None)."""

    path: Path | None = None
    data: bytearray = field(default_factory=lambda: bytearray([ERASED]) * (2 * SLOT_SIZE))

    def __post_init__(self) -> None:
        if self.path is not None and Path(self.path).exists():
            raw = Path(self.path).read_bytes()
            self.data = bytearray(raw[:2 * SLOT_SIZE].ljust(2 * SLOT_SIZE, bytes([ERASED])))

    def slot(self, index: int) -> bytes:
        return bytes(self.data[index * SLOT_SIZE:(index + 1) * SLOT_SIZE])

    def write(self, index: int, image: bytes, stop_after: int | None = None) -> None:
        """Program ``image`` into slot ``index``; ``stop_after`` bytes only (a power loss)."""
        n = len(image) if stop_after is None else min(stop_after, len(image))
        base = index * SLOT_SIZE
        self.data[base:base + SLOT_SIZE] = bytes([ERASED]) * SLOT_SIZE  # sector erase
        self.data[base:base + n] = image[:n]
        self._persist()

    def _persist(self) -> None:
        if self.path is None:
            return
        tmp = Path(str(self.path) + ".tmp")
        with open(tmp, "wb") as fh:
            fh.write(self.data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, self.path)


def factory_values(sheet: Sheet = DEFAULT_SHEET) -> dict[int, float]:
    """The factory image of a board flashed for ``sheet``: the register map's defaults, with
    the ``sheet_*`` registers (axes in m, stiffnesses in N/m) the sheet's own. A board runs
    its sheet model from these registers, so a board built for sheet B with sheet E's
    defaults would drive B's plant with E's model (it homed 0.67 mm off)."""
    values = regmap.defaults()
    for name, value in (("sheet_lx0", sheet.lx0), ("sheet_ly0", sheet.ly0),
                        ("sheet_kx", sheet.kx), ("sheet_ky", sheet.ky)):
        values[regmap.BY_NAME[name].id] = regmap.BY_NAME[name].check(value)
    return values


def encode_image(values: dict[int, float], generation: int) -> bytes:
    body = _HEAD.pack(MAGIC, generation, len(values)) + b"".join(
        _ENTRY.pack(pid, v) for pid, v in sorted(values.items()))
    return body + zlib.crc32(body).to_bytes(4, "little")


def decode_image(raw: bytes) -> tuple[int, dict[int, float]] | None:
    """``(generation, values)`` of a valid slot, else None."""
    if len(raw) < _HEAD.size + 4:
        return None
    magic, gen, count = _HEAD.unpack_from(raw)
    end = _HEAD.size + count * _ENTRY.size
    if magic != MAGIC or end + 4 > len(raw):
        return None
    if zlib.crc32(raw[:end]) != int.from_bytes(raw[end:end + 4], "little"):
        return None
    values = {}
    for k in range(count):
        pid, v = _ENTRY.unpack_from(raw, _HEAD.size + k * _ENTRY.size)
        values[pid] = v
    return gen, values


@dataclass
class ParamStore:
    """Live parameter values, validated writes, and save/load through :class:`Flash`.
    ``factory``: the values an erased flash boots with and ``load_defaults`` restores
    (:func:`factory_values` of the sheet the board was flashed for)."""

    flash: Flash = field(default_factory=Flash)
    factory: dict[int, float] = field(default_factory=factory_values)
    values: dict[int, float] = field(default_factory=regmap.defaults)
    generation: int = 0
    active_slot: int | None = None
    dirty: bool = False

    def boot(self) -> bool:
        """Load the newest valid slot. Returns False if the flash holds only corrupt data
        (then the values are factory defaults and the caller latches PARAMS_CORRUPT)."""
        self.values = dict(self.factory)
        best = None
        written = False
        for idx in (0, 1):
            raw = self.flash.slot(idx)
            written |= any(b != ERASED for b in raw)
            img = decode_image(raw)
            if img and (best is None or img[0] > best[1]):
                best = (idx, img[0], img[1])
        self.dirty = False
        if best is None:
            self.active_slot, self.generation = None, 0
            return not written
        self.active_slot, self.generation = best[0], best[1]
        for pid, v in best[2].items():
            p = regmap.BY_ID.get(pid)
            if p is not None and p.access is regmap.Access.RW:
                try:
                    self.values[pid] = p.check(v)
                except FieldError:
                    return False  # a stored value out of range: treat the image as corrupt
        return True

    def save(self, stop_after: int | None = None) -> None:
        """Write the writable values to the inactive slot (``stop_after``: power loss)."""
        target = 0 if self.active_slot in (None, 1) else 1
        rw = {p.id: self.values[p.id] for p in regmap.PARAMS if p.access is regmap.Access.RW}
        image = encode_image(rw, self.generation + 1)
        self.flash.write(target, image, stop_after)
        if stop_after is None or stop_after >= len(image):
            self.active_slot, self.generation = target, self.generation + 1
            self.dirty = False

    def get(self, key: int | str) -> float:
        return self.values[regmap.lookup(key).id]

    def set_from_host(self, pid: int, value: float) -> float:
        """Validate and apply a host write; raise :class:`ParamWriteRefused` (nothing changes)."""
        p = regmap.BY_ID.get(pid)
        if p is None:
            raise ParamWriteRefused(NackReason.UNKNOWN_PARAM, f"no parameter {pid:#x}")
        if p.access is regmap.Access.HARD:
            raise ParamWriteRefused(NackReason.HARD_LIMIT, f"{p.name} is a hard limit")
        if p.access is regmap.Access.RO:
            raise ParamWriteRefused(NackReason.READ_ONLY, f"{p.name} is read-only")
        try:
            v = p.check(value)
        except FieldError as exc:
            reason = NackReason.INVALID_VALUE if "finite" in str(exc) or "integer" in str(exc) \
                else NackReason.OUT_OF_RANGE
            raise ParamWriteRefused(reason, str(exc)) from None
        self.values[pid] = v
        self.dirty = True
        return v

    def publish(self, name: str, value: float) -> None:
        """A register's value (SI) the firmware sets itself, past the host write's checks: a
        read-only register it derives, or one a message other than SetParam carries."""
        self.values[regmap.BY_NAME[name].id] = value

    def restore(self, values: dict[int, float]) -> None:
        """Every value back to ``values`` (a copy taken before a write that is undone)."""
        self.values = dict(values)

    def load_defaults(self) -> None:
        for p in regmap.PARAMS:
            if p.access is regmap.Access.RW:
                self.values[p.id] = self.factory[p.id]
        self.dirty = True
