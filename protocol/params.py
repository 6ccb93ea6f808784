"""The parameter register map: id, name, type, unit, range, default and access.

Values travel as float32 in SI units. ``Access.HARD`` parameters are the firmware's hard
limits: readable, never writable from the host (nack HARD_LIMIT), whatever else is written.
Writable limits are bounded above by their hard limit, so no write can raise a hard limit.
"""
from __future__ import annotations

import enum
import math
from dataclasses import dataclass

from .errors import FieldError
from .messages import as_float32


class Access(enum.Enum):
    RW = "rw"      #: read and write
    RO = "ro"      #: read only (measured or derived)
    HARD = "hard"  #: a hard limit: read only, and it bounds the matching writable limit


class Kind(enum.Enum):
    FLOAT = "float"
    INT = "int"
    BOOL = "bool"


@dataclass(frozen=True)
class Param:
    """One register. ``minimum``/``maximum`` bound writes; ``default`` is the factory value.
    ``bound``, when set, names the read-only register whose value on a board bounds this
    one's writes there too (a board refuses past it, ``OUT_OF_RANGE``)."""

    id: int
    name: str
    kind: Kind
    unit: str
    minimum: float
    maximum: float
    default: float
    access: Access
    doc: str
    bound: str = ""

    def check(self, value: float) -> float:
        """Validate a value for this parameter; return it as stored (ints made exact)."""
        if isinstance(value, bool):
            value = float(value)
        if not isinstance(value, (int, float)):
            raise FieldError(f"{self.name} needs a number, got {type(value).__name__}",
                             field=self.name)
        v = float(value)
        if not math.isfinite(v):
            raise FieldError(f"{self.name} must be finite, got {v!r}", field=self.name)
        if self.kind is not Kind.FLOAT and v != int(v):
            raise FieldError(f"{self.name} must be an integer, got {v!r}", field=self.name)
        lo, hi = self.minimum, self.maximum
        # a bound as the wire's float32 carries it is the bound (float32(1.2) is 1.2000000477:
        # writing the documented maximum current was refused as OUT_OF_RANGE)
        if self.kind is Kind.FLOAT and v != hi and v == as_float32(hi):
            v = hi
        elif self.kind is Kind.FLOAT and v != lo and v == as_float32(lo):
            v = lo
        if not lo <= v <= hi:
            raise FieldError(f"{self.name} = {v!r} {self.unit} is outside "
                             f"[{self.minimum!r}, {self.maximum!r}]", field=self.name)
        return v


def _p(pid, name, kind, unit, lo, hi, default, access, doc, bound=""):
    return Param(pid, name, Kind(kind), unit, lo, hi, default, Access(access), doc, bound)


#: m: the deepest depth a board reaches on any sheet its registers may describe: the depth at
#: ``stroke_hard_fraction`` of the collapse pull of the largest (``sheet_lx0`` and
#: ``sheet_ly0`` 0.1 m: 46.495 mm; ``tests/test_protocol.py`` computes it over the box). A
#: preset past it is past every board's ``depth_limit``: no value in the range is one that
#: no board could honour
DEEPEST_DEPTH = 0.0465


#: Hard limits. Tension 5 N (issue #5); current 1.2 A, below the N20's 1.5 A stall current
#: at 6 V / 4 ohm so the driver stage and winding are never asked for stall; stroke as a
#: fraction of the sheet's collapse pull, so that ``ly`` never drops below ~30 % of ``ly0``.
HARD_LIMITS = (
    _p(0x01, "tension_hard_limit", "float", "N", 5.0, 5.0, 5.0, "hard",
       "string tension never commanded above this"),
    _p(0x02, "current_hard_limit", "float", "A", 1.2, 1.2, 1.2, "hard",
       "motor current command never above this"),
    _p(0x03, "stroke_hard_fraction", "float", "1", 0.95, 0.95, 0.95, "hard",
       "pull never commanded beyond this fraction of the sheet's dx_max"),
)

PARAMS: tuple[Param, ...] = HARD_LIMITS + (
    _p(0x10, "current_limit", "float", "A", 0.0, 1.2, 1.0, "rw", "current command clamp"),
    _p(0x11, "tension_limit", "float", "N", 0.0, 5.0, 4.0, "rw", "tension cap while moving"),
    _p(0x12, "hold_tension_limit", "float", "N", 0.0, 5.0, 1.5, "rw",
       "tension cap of the watchdog safe hold"),
    _p(0x13, "grip_force", "float", "N", 0.0, 3.0, 0.6, "rw",
       "squeeze on food above the sheet's own force while holding"),
    _p(0x14, "open_depth", "float", "m", 0.0, DEEPEST_DEPTH, 3.0e-3, "rw",
       "spoon-shape preset depth, up to the board's depth_limit", "depth_limit"),
    _p(0x15, "close_depth", "float", "m", 0.0, DEEPEST_DEPTH, 11.0e-3, "rw",
       "wrap preset depth, up to the board's depth_limit", "depth_limit"),
    _p(0x16, "speed_limit", "float", "m/s", 1e-4, 0.25, 0.12, "rw", "pull speed limit"),
    _p(0x17, "accel_limit", "float", "m/s^2", 1e-3, 50.0, 4.0, "rw",
       "pull acceleration limit, never more than the drive can follow (SPEC: the plan)"),
    _p(0x18, "close_speed", "float", "m/s", 1e-4, 0.25, 0.015, "rw",
       "pull speed while closing (gentle near food: contact is seen 5-10 ms after the "
       "touch, so the squeeze a firm food takes in that time scales with this)"),
    _p(0x19, "contact_threshold", "float", "N", 0.12, 2.0, 0.12, "rw",
       "tension residual over the sheet model that means food contact (at least the "
       "factory 0.12 N: ordinary moves with nothing at the sheet reach 0.71 of it)"),
    _p(0x1A, "impact_envelope", "bool", "1", 0, 1, 1, "rw",
       "pulling speed bounded so an impact on anything rigid stays inside the hard tension "
       "limit and under the jam test's level, 1.5x tension_limit (v <= (min(F_hard - "
       "friction, F_jam) - F_sheet) / sqrt(k_string m_rotor)); 0 opts out: "
       "pulls at up to what the drive follows (~0.095 m/s), 15.4 N into a rigid jam"),
    _p(0x20, "depth_kp", "float", "A/m", 400.0, 2000.0, 600.0, "rw",
       "pull loop proportional gain (a box with the other two whose every corner is stable, "
       "2.5x inside the model's boundary: SPEC, the gains; below 400 the slack baseline "
       "of homing hunts and homing fails JAM)"),
    _p(0x21, "depth_ki", "float", "A/(m*s)", 0.0, 8000.0, 6000.0, "rw",
       "pull loop integral gain (2.5x inside the model's stability boundary)"),
    _p(0x22, "depth_kd", "float", "A*s/m", 5.0, 9.0, 8.0, "rw",
       "pull loop derivative gain (below 5 the loop nears its boundary, 2.2; over 9 with "
       "a low kp the slack baseline of homing hunts)"),
    _p(0x23, "current_kp", "float", "V/A", 2.0, 7.0, 6.0, "rw",
       "current loop P gain (1.5x inside the model's stability boundary, 10.5)"),
    _p(0x24, "current_ki", "float", "V/(A*s)", 0.0, 4.0e4, 2.0e4, "rw",
       "current loop I gain (1.5x inside the model's stability boundary, 6e4)"),
    _p(0x25, "feedforward", "bool", "1", 0, 1, 1, "rw", "sheet-model feedforward on/off"),
    _p(0x30, "watchdog_timeout", "float", "s", 0.05, 10.0, 0.5, "rw",
       "no valid frame for this long latches WATCHDOG (the driver beats 4 times in it; "
       "at least 50 ms, so a beat every 12.5 ms keeps it fed from a host OS thread)"),
    _p(0x31, "telemetry_rate", "int", "Hz", 0, 1000, 0, "rw", "telemetry rate, 0 = off"),
    _p(0x32, "status_rate", "int", "Hz", 0, 100, 10, "rw", "periodic status broadcast rate"),
    _p(0x33, "node_id", "int", "1", 0, 31, 1, "rw", "CAN node id (after reboot)"),
    _p(0x40, "sheet_lx0", "float", "m", 5e-3, 0.1, 17.8e-3, "rw", "sheet length along pull"),
    _p(0x41, "sheet_ly0", "float", "m", 5e-3, 0.1, 26.7e-3, "rw", "sheet width along ribbons"),
    _p(0x42, "sheet_kx", "float", "N/m", 50.0, 2000.0, 171.78, "rw",
       "boundary stiffness (at least 50: homing reads the home on the force curve's slope, "
       "and on a softer one the estimate's noise moves it past 50 um; the paper's softest "
       "is 76)"),
    _p(0x43, "sheet_ky", "float", "N/m", 0.0, 2000.0, 9.25, "rw", "ribbon stiffness"),
    _p(0x50, "uptime", "float", "s", 0.0, 3.4e38, 0.0, "ro", "time since boot"),
    _p(0x51, "rx_frames", "int", "1", 0, 2 ** 32, 0, "ro", "valid frames received"),
    _p(0x52, "rx_errors", "int", "1", 0, 2 ** 32, 0, "ro", "invalid frames dropped"),
    _p(0x53, "fault_history", "int", "1", 0, 0xFFFF, 0, "ro", "every fault bit seen since boot"),
    _p(0x54, "stroke_limit", "float", "m", 0.0, 0.1, 0.0, "ro",
       "pull limit in force: stroke_hard_fraction * dx_max of the sheet, or less where "
       "the sheet's force comes within reach_margin of what the tension and current limits "
       "hold"),
    _p(0x55, "depth_limit", "float", "m", 0.0, DEEPEST_DEPTH, 0.0, "ro",
       "deepest depth any command or preset may ask for: the depth at stroke_limit"),
)

BY_ID: dict[int, Param] = {p.id: p for p in PARAMS}
BY_NAME: dict[str, Param] = {p.name: p for p in PARAMS}


def lookup(key: int | str) -> Param:
    """A parameter by id or name; raises :class:`KeyError` naming the key."""
    try:
        return BY_NAME[key] if isinstance(key, str) else BY_ID[key]
    except KeyError:
        raise KeyError(f"no parameter {key!r}") from None


def defaults() -> dict[int, float]:
    """Factory values of every parameter, by id."""
    return {p.id: float(p.default) for p in PARAMS}


def markdown_table() -> str:
    """The register map as ``protocol/SPEC.md`` prints it (a test holds the two equal)."""
    rows = ["| id | name | type | unit | range | default | access |",
            "|---|---|---|---|---|---|---|"]
    for par in PARAMS:
        bound = f", at most `{par.bound}`" if par.bound else ""
        rows.append(f"| 0x{par.id:02X} | `{par.name}` | {par.kind.value} | {par.unit} | "
                    f"[{par.minimum:g}, {par.maximum:g}]{bound} | {par.default:g} | "
                    f"{par.access.value} |")
    return "\n".join(rows)
