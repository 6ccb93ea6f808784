"""Typed messages and their payload codec, shared by the serial and CAN transports.

Every payload is at most 8 bytes, little-endian, and identical on both transports: a serial
frame wraps it with a version byte, the message id and a CRC (:mod:`protocol.framing`); a CAN
frame puts the message id in its arbitration id (:mod:`protocol.can`). Commands and the
replies tied to them start with a ``seq`` byte; broadcasts (status, telemetry, fault events)
do not.

Each message is a frozen dataclass whose class attributes ``ID`` and ``FIELDS`` describe the
wire layout; :mod:`protocol.dbc` renders the same table as ``kirispoon.dbc``.
"""
from __future__ import annotations

import enum
import functools
import math
import operator
import struct
from dataclasses import dataclass, fields as dc_fields
from typing import TYPE_CHECKING, Any, Callable, ClassVar, Type, TypeVar, cast

if TYPE_CHECKING:  # (typing's own from 3.11; the checker's copy of typing_extensions has it)
    from typing_extensions import dataclass_transform
else:
    def dataclass_transform(**_kwargs):
        return lambda decorator: decorator

from .enums import ActiveLimit, Fault, NackReason, State, StatusFlag
from .errors import FieldError, LengthError, UnknownMessageError

MAX_PAYLOAD = 8

_KINDS = {  # struct code, raw min, raw max
    "u8": ("B", 0, 0xFF),
    "u16": ("H", 0, 0xFFFF),
    "i16": ("h", -0x8000, 0x7FFF),
    "u32": ("I", 0, 0xFFFFFFFF),
    "f32": ("f", -3.4e38, 3.4e38),
}


def as_float32(value: float) -> float:
    """``value`` as a float32 field carries it (rounded to nearest): a limit the board
    reports is this, and a host that sends it back sends this."""
    return struct.unpack("<f", struct.pack("<f", value))[0]


@dataclass(frozen=True)
class Field:
    """One signal: wire ``kind``, physical = raw * ``scale`` + ``offset``, in ``unit``.

    ``minimum``/``maximum`` bound the physical value; ``enum`` names the raw values of an enum
    or flag field. ``unknown``: NaN is a value, "not known" (a board not homed knows no
    depth), carried in-band: as NaN in a float32, as the raw maximum (all ones) in an
    integer field, which then leaves that code out of its range.
    """

    name: str
    kind: str
    unit: str = ""
    scale: float = 1.0
    offset: float = 0.0
    minimum: float | None = None
    maximum: float | None = None
    enum: Type[enum.IntEnum] | Type[enum.IntFlag] | None = None
    doc: str = ""
    unknown: bool = False

    @functools.cached_property
    def _enum_check(self) -> tuple[bool, int, frozenset]:
        """``(is_flag, flag_mask, values)`` of the enum, computed once."""
        members = self.enum
        if members is None:
            raise TypeError(f"{self.name} has no enum")
        values = [int(m) for m in members]
        return issubclass(members, enum.IntFlag), sum(values), frozenset(values)

    @property
    def struct_code(self) -> str:
        return _KINDS[self.kind][0]

    @property
    def bits(self) -> int:
        return struct.calcsize(self.struct_code) * 8

    @property
    def is_float(self) -> bool:
        return self.kind == "f32"

    @property
    def is_integer_valued(self) -> bool:
        return not self.is_float and self.scale == 1.0 and self.offset == 0.0

    def physical_range(self) -> tuple[float, float]:
        """``(min, max)`` of the physical value: the declared bounds, else the raw range."""
        return self._physical_range

    @property
    def unknown_raw(self) -> int | float:
        """The raw code of "not known" (NaN for a float32, all ones for an integer)."""
        return math.nan if self.is_float else _KINDS[self.kind][2]

    @functools.cached_property
    def _physical_range(self) -> tuple[float, float]:
        _, lo, hi = _KINDS[self.kind]
        if not self.is_float:
            lo, hi = self._raw_range
        lo_p = self.minimum if self.minimum is not None else lo * self.scale + self.offset
        hi_p = self.maximum if self.maximum is not None else hi * self.scale + self.offset
        if self.is_float:  # the bounds as float32 holds them, so a decoded bound is in range
            lo_p, hi_p = as_float32(lo_p), as_float32(hi_p)
        return lo_p, hi_p

    def to_raw(self, value: object, msg: str) -> int | float:
        """Validate a physical value and return the raw wire value."""
        if self.enum is not None:
            if isinstance(value, bool) or not isinstance(value, int):
                raise FieldError(f"{msg}.{self.name} must be a {self.enum.__name__}, got "
                                 f"{type(value).__name__}", field=self.name)
            raw = int(value)
            is_flag, mask, values = self._enum_check
            if is_flag:
                if raw & ~mask or raw < 0:
                    raise FieldError(f"{msg}.{self.name} has unknown bits {raw:#x}",
                                     field=self.name)
            elif raw not in values:
                raise FieldError(f"{msg}.{self.name} = {raw} is not a {self.enum.__name__}",
                                 field=self.name)
            return raw
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise FieldError(f"{msg}.{self.name} must be a number, got {type(value).__name__}",
                             field=self.name)
        if isinstance(value, float) and not math.isfinite(value):
            if self.unknown and math.isnan(value):
                return self.unknown_raw
            raise FieldError(f"{msg}.{self.name} must be finite, got {value!r}", field=self.name)
        lo, hi = self.physical_range()
        if not lo <= value <= hi:
            raise FieldError(f"{msg}.{self.name} = {value!r} {self.unit} is outside "
                             f"[{lo!r}, {hi!r}]", field=self.name)
        if self.is_float:
            return float(value)
        raw = round((value - self.offset) / self.scale)
        rlo, rhi = self._raw_range
        return min(max(raw, rlo), rhi)

    @functools.cached_property
    def _raw_range(self) -> tuple[int, int]:
        """The raw codes a value may take (all ones is "not known" where NaN is a value)."""
        _, rlo, rhi = _KINDS[self.kind]
        return int(rlo), int(rhi) - (1 if self.unknown else 0)

    @functools.cached_property
    def encoder(self) -> Callable[[object, str], int | float]:
        """:meth:`to_raw` specialised to this field, built once: the common valid value (the
        field's own type, inside the range) in a few operations; anything else goes through
        :meth:`to_raw`, which raises the named error. Same results (tests/test_protocol.py)."""
        slow = self.to_raw
        if self.enum is not None:
            kind = self.enum
            is_flag, mask, _ = self._enum_check
            if is_flag:
                def enc_flag(value, msg):
                    if type(value) is kind and not value._value_ & ~mask:
                        return value._value_
                    return slow(value, msg)
                return enc_flag

            def enc_enum(value, msg):
                return value._value_ if type(value) is kind else slow(value, msg)
            return enc_enum
        lo, hi = self._physical_range
        if self.is_float:
            def enc_float(value, msg):
                # (a NaN fails the range test too: it compares false)
                return value if type(value) is float and lo <= value <= hi else slow(value, msg)
            return enc_float
        offset, scale = self.offset, self.scale
        rlo, rhi = self._raw_range

        def enc_int(value, msg):
            t = type(value)
            if (t is float or t is int) and lo <= value <= hi:
                raw = round((value - offset) / scale)
                return rlo if raw < rlo else (rhi if raw > rhi else raw)
            return slow(value, msg)
        return enc_int

    @functools.cached_property
    def decoder(self) -> Callable[[int | float, str, int, int | None], object]:
        """:meth:`from_raw` specialised to this field, built once: a known enum member or an
        in-range value at once, anything else through :meth:`from_raw` for its error."""
        slow = self.from_raw
        if self.enum is not None:
            members = self.enum._value2member_map_  # (filled as flag combinations are seen)

            def dec_enum(raw, msg, msg_id, seq):
                member = members.get(raw)
                return member if member is not None else slow(raw, msg, msg_id, seq)
            return dec_enum
        lo, hi = self._physical_range
        if self.is_float or self.is_integer_valued:
            def dec_plain(raw, msg, msg_id, seq):  # (inf and NaN fail the range test)
                return raw if lo <= raw <= hi else slow(raw, msg, msg_id, seq)
            return dec_plain
        offset, scale = self.offset, self.scale

        def dec_scaled(raw, msg, msg_id, seq):
            value = raw * scale + offset
            return value if lo <= value <= hi else slow(raw, msg, msg_id, seq)
        return dec_scaled

    def from_raw(self, raw: int | float, msg: str, msg_id: int, seq: int | None):
        """Physical value (or enum member) from a raw wire value; checks range and enum."""
        if self.enum is not None:
            member = self.enum._value2member_map_.get(raw)  # fast path: seen before
            if member is not None:
                return member
            try:
                # (a raw value that is no member, a float among them, is a ValueError)
                return self.enum(cast(int, raw))
            except ValueError:
                raise FieldError(f"{msg}.{self.name} = {raw} is not a {self.enum.__name__}",
                                 field=self.name, msg_id=msg_id, seq=seq) from None
        if self.unknown and (raw == self.unknown_raw or raw != raw):
            return math.nan  # (a float32 NaN of any payload, or the integer's all ones)
        if self.is_float:
            value = float(raw)
            if not math.isfinite(value):
                raise FieldError(f"{msg}.{self.name} is not finite", field=self.name,
                                 msg_id=msg_id, seq=seq)
        else:
            value = raw if self.is_integer_valued else raw * self.scale + self.offset
        lo, hi = self.physical_range()
        if not lo <= value <= hi:
            raise FieldError(f"{msg}.{self.name} = {value!r} {self.unit} is outside "
                             f"[{lo!r}, {hi!r}]", field=self.name, msg_id=msg_id, seq=seq)
        return value


SEQ = Field("seq", "u8", doc="ties a reply to its command; chosen by the host")


class Message:
    """Base of all messages. Subclasses are frozen dataclasses with ``ID`` and ``FIELDS``."""

    ID: ClassVar[int]
    FIELDS: ClassVar[tuple[Field, ...]]
    IS_COMMAND: ClassVar[bool] = False
    _STRUCT: ClassVar[struct.Struct]
    _ENCODERS: ClassVar[tuple]  #: each field's :attr:`Field.encoder`, in wire order
    _DECODERS: ClassVar[tuple]
    _VALUES: ClassVar[Callable]  #: the field values of a message, as a tuple

    @property
    def name(self) -> str:
        return type(self).__name__


class Command(Message):
    """Base of the commands (host to board): each carries the ``seq`` its reply echoes."""

    seq: int


@dataclass(frozen=True)
class SeqCommand(Command):
    """Base of the commands whose payload is only their ``seq`` (most of them)."""

    seq: int


_REGISTRY: dict[int, Type[Message]] = {}


M = TypeVar("M", bound=Message)


@dataclass_transform(frozen_default=True)
def message(msg_id: int, *fields: Field, command: bool = False) -> Callable[[type[M]], type[M]]:
    """Class decorator: register a frozen dataclass as message ``msg_id`` with ``fields``."""

    def wrap(cls: type[M]) -> type[M]:
        cls = dataclass(frozen=True)(cls)  # (the same class, frozen)
        names = tuple(f.name for f in dc_fields(cast(Any, cls)))
        if names != tuple(f.name for f in fields):
            raise TypeError(f"{cls.__name__}: dataclass fields {names} != wire fields")
        if command != issubclass(cls, Command):
            raise TypeError(f"{cls.__name__}: a command must be a Command, and only one")
        cls.ID, cls.FIELDS, cls.IS_COMMAND = msg_id, tuple(fields), command
        cls._STRUCT = struct.Struct("<" + "".join(f.struct_code for f in fields))
        cls._ENCODERS = tuple(f.encoder for f in fields)
        cls._DECODERS = tuple(f.decoder for f in fields)
        getter = operator.attrgetter(*names) if names else (lambda msg: ())
        cls._VALUES = staticmethod(getter if len(names) > 1 else lambda msg: (getter(msg),))
        if cls._STRUCT.size > MAX_PAYLOAD or msg_id in _REGISTRY or not 0 < msg_id < 64:
            raise TypeError(f"{cls.__name__}: bad id {msg_id:#x} or payload > {MAX_PAYLOAD}")
        _REGISTRY[msg_id] = cls
        return cls

    return wrap


def _speed() -> Field:
    return Field("speed_limit", "u16", "m/s", scale=1e-5, minimum=0.0,
                 doc="trajectory speed cap; 0 = the speed_limit parameter")


# ---- commands (host -> board) ----------------------------------------------------------
@message(0x01, SEQ, Field("protocol_version", "u8", doc="the host's protocol version"),
         command=True)
class Identify(Command):
    """Ask who the board is; the board nacks BAD_VERSION if it does not speak the version."""

    seq: int
    protocol_version: int


@message(0x02, SEQ, command=True)
class Heartbeat(SeqCommand):
    """Feed the watchdog. Not acknowledged."""


@message(0x03, SEQ, command=True)
class Home(SeqCommand):
    """Re-run homing: reel in at low current until the string takes up tension; dx = 0 there."""


@message(0x04, SEQ, command=True)
class Open(SeqCommand):
    """Go to the spoon shape (the ``open_depth`` preset)."""


@message(0x05, SEQ, command=True)
class Close(SeqCommand):
    """Close toward ``close_depth``; on food contact, hold at the grip-force limit."""


@message(0x06, SEQ, Field("depth", "f32", "m", minimum=0.0, maximum=0.1,
                          doc="central ribbon depth"), _speed(), command=True)
class SetDepth(Command):
    """Move to a depth (m); the firmware turns it into a pull with the sheet model."""

    seq: int
    depth: float
    speed_limit: float


@message(0x07, SEQ, Field("dx", "f32", "m", minimum=0.0, maximum=0.1, doc="string pull"),
         _speed(), command=True)
class SetDisplacement(Command):
    """Move to a raw pull ``dx`` (m)."""

    seq: int
    dx: float
    speed_limit: float


@message(0x08, SEQ, command=True)
class Stop(SeqCommand):
    """Stop where it is and hold."""


@message(0x09, SEQ, command=True)
class Disable(SeqCommand):
    """Motor off (coast). The sheet relaxes toward flat."""


@message(0x0A, SEQ, command=True)
class ClearFaults(SeqCommand):
    """Clear latched faults whose causes are gone (nack CAUSE_PRESENT otherwise)."""


@message(0x0B, SEQ, Field("param", "u16", doc="parameter id"), command=True)
class GetParam(Command):
    """Read one parameter; the reply is :class:`ParamValue`."""

    seq: int
    param: int


@message(0x0C, SEQ, Field("param", "u16"), Field("value", "f32", doc="SI units"),
         command=True)
class SetParam(Command):
    """Write one parameter (validated against the register map; hard limits never)."""

    seq: int
    param: int
    value: float


@message(0x0D, SEQ, command=True)
class SaveParams(SeqCommand):
    """Write the parameters to the persistent image."""


@message(0x0E, SEQ, command=True)
class LoadDefaults(SeqCommand):
    """Reset every writable parameter to its default (not saved until save_params)."""


@message(0x0F, SEQ, command=True)
class Reboot(SeqCommand):
    """Acknowledge, then restart: BOOT, load the saved image, home."""


@message(0x10, SEQ, command=True)
class RequestStatus(SeqCommand):
    """Ask for the status group; the four status messages come before the ack."""


@message(0x11, SEQ, Field("rate", "u16", "Hz", minimum=0, maximum=1000, doc="0 = off"),
         command=True)
class SetTelemetry(Command):
    """Set the telemetry rate (Hz, 0..1000, 0 = off)."""

    seq: int
    rate: int


# ---- replies tied to a command ---------------------------------------------------------
@message(0x12, SEQ, command=True)
class Calibrate(SeqCommand):
    """Measure the sheet's stiffnesses: pay out until slack, sweep the pull slowly in and
    out inside the tension limit with the stiffness registers untrusted, fit ``kx, ky``;
    then CalibrationFit and CalibrationResult, READY and not homed. The registers are not
    written (the host writes them, and saves, if it keeps the result)."""


@message(0x20, SEQ, Field("command", "u8", doc="id of the acknowledged command"))
class Ack(Message):
    """The command was accepted (executed, or started for motion)."""

    seq: int
    command: int


@message(0x21, SEQ, Field("command", "u8"), Field("reason", "u8", enum=NackReason))
class Nack(Message):
    """The command was refused for ``reason`` and changed nothing."""

    seq: int
    command: int
    reason: NackReason


@message(0x22, SEQ, Field("protocol_version", "u8"), Field("fw_major", "u8"),
         Field("fw_minor", "u8"), Field("fw_patch", "u8"),
         Field("sheet", "u8", doc="ASCII letter of the configured sheet"),
         Field("node_id", "u8", minimum=0, maximum=31))
class IdentifyReply(Message):
    """Who the board is."""

    seq: int
    protocol_version: int
    fw_major: int
    fw_minor: int
    fw_patch: int
    sheet: int
    node_id: int


@message(0x23, SEQ, Field("param", "u16"), Field("value", "f32"))
class ParamValue(Message):
    """A parameter's value (reply to get_param and set_param)."""

    seq: int
    param: int
    value: float


# ---- broadcasts --------------------------------------------------------------------
@message(0x24, Field("state", "u8", enum=State), Field("faults", "u16", enum=Fault),
         Field("active_limit", "u8", enum=ActiveLimit), Field("flags", "u8", enum=StatusFlag),
         Field("grip_force", "u16", "N", scale=1e-4, minimum=0.0,
               doc="squeeze on food: measured tension minus the sheet model"),
         Field("temperature_rise", "u8", "K", scale=1.0, doc="I2t estimate of winding heating"))
class StatusState(Message):
    """State, faults, which limit is active, flags, grip force."""

    state: State
    faults: Fault
    active_limit: ActiveLimit
    flags: StatusFlag
    grip_force: float
    temperature_rise: float


@message(0x25, Field("depth", "f32", "m", unknown=True), Field("dx", "f32", "m", unknown=True))
class StatusMotion(Message):
    """Depth estimate (m) and pull (m), from the encoder with stretch compensation.

    Both NaN, not known, until the board has homed."""

    depth: float
    dx: float


@message(0x26, Field("tension", "f32", "N", unknown=True), Field("current", "f32", "A"))
class StatusEffort(Message):
    """String tension estimate (N) and measured motor current (A).

    The tension is NaN, not known, with the motor off before a home."""

    tension: float
    current: float


@message(0x27, Field("encoder", "u16", doc="raw 16-bit quadrature counter"),
         Field("cycle", "u32", doc="board cycle counter (low 32 bits)"),
         Field("target_depth", "u16", "m", scale=1e-6, minimum=0.0, unknown=True,
               doc="active target"))
class StatusCounts(Message):
    """Raw encoder counter, board cycle counter, and the active target depth."""

    encoder: int
    cycle: int
    target_depth: float


@message(0x28, Field("counter", "u16", doc="+1 per telemetry frame; a jump is a gap"),
         Field("depth", "u16", "m", scale=1e-6, minimum=0.0, unknown=True,
               doc="0 to 65.534 mm, any sheet's"),
         Field("tension", "u16", "N", scale=2e-4, minimum=0.0, unknown=True),
         Field("current", "i16", "A", scale=1e-4))
class Telemetry(Message):
    """Fast stream at the telemetry rate: counter, depth, tension, current."""

    counter: int
    depth: float
    tension: float
    current: float


@message(0x29, Field("fault", "u16", enum=Fault, doc="the fault just raised"),
         Field("faults", "u16", enum=Fault, doc="all latched faults"),
         Field("cycle", "u32", doc="board cycle counter at the fault"))
class FaultEvent(Message):
    """Sent once when a fault latches."""

    fault: Fault
    faults: Fault
    cycle: int


@message(0x2A, Field("kx", "f32", "N/m", unknown=True, doc="x stiffness fitted (NaN: no fit)"),
         Field("ky", "f32", "N/m", unknown=True, doc="y stiffness fitted (NaN: no fit)"))
class CalibrationResult(Message):
    """A calibration's stiffnesses, sent once after its CalibrationFit."""

    kx: float
    ky: float


@message(0x2B, Field("kx_uncertainty", "u16", "N/m", scale=0.01, minimum=0.0,
                     doc="kx's expanded uncertainty (3 standard uncertainties)"),
         Field("ky_uncertainty", "u16", "N/m", scale=0.01, minimum=0.0,
               doc="ky's expanded uncertainty (3 standard uncertainties)"),
         Field("residual", "u16", "N", scale=1e-4, minimum=0.0, doc="RMS of the fit"),
         Field("samples", "u16", doc="taut samples the fit took (0: no fit)"))
class CalibrationFit(Message):
    """How well a calibration's sweep fits the sheet's force model."""

    kx_uncertainty: float
    ky_uncertainty: float
    residual: float
    samples: int


@message(0x2C, Field("index", "u16", doc="the sample's place in the sweep, from 0"),
         Field("pull", "i16", "m", scale=2e-6, doc="past the taut point the fit found"),
         Field("tension", "i16", "N", scale=2e-4, doc="the estimate the sweep read"),
         Field("fit", "i16", "N", scale=2e-4, doc="the fitted model there"))
class CalibrationSample(Message):
    """One sample of a calibration's sweep and its fit, sent after the sweep, in order (in,
    then out), before CalibrationFit."""

    index: int
    pull: float
    tension: float
    fit: float


@message(0x2D, Field("state", "u8", enum=State, doc="the state just entered"),
         Field("faults", "u16", enum=Fault, doc="all latched faults"),
         Field("cycle", "u32", doc="board cycle counter at the change"))
class StateEvent(Message):
    """Sent once when the state changes (a move starts or arrives, homing ends, a fault
    latches or clears, a reboot begins): a host waits on it for a state instead of polling
    the status, and polls only as a guard against a lost event."""

    state: State
    faults: Fault
    cycle: int


STATUS_GROUP: tuple[Type[Message], ...] = (StatusState, StatusMotion, StatusEffort, StatusCounts)


def message_types() -> dict[int, Type[Message]]:
    """All messages by id."""
    return dict(_REGISTRY)


def encode_payload(msg: Message) -> bytes:
    """Payload bytes of ``msg``; raises :class:`FieldError` naming a bad field."""
    cls = type(msg)
    name = cls.__name__
    return cls._STRUCT.pack(*[enc(value, name)
                              for enc, value in zip(cls._ENCODERS, cls._VALUES(msg))])


def decode_payload(msg_id: int, data: bytes) -> Message:
    """Typed message from its id and payload; raises a :class:`ProtocolError` subclass."""
    cls = _REGISTRY.get(msg_id)
    if cls is None:
        raise UnknownMessageError(f"unknown message id {msg_id:#04x}", msg_id=msg_id,
                                  seq=data[0] if data else None)
    seq = data[0] if data and cls.FIELDS and cls.FIELDS[0] is SEQ else None
    if len(data) != cls._STRUCT.size:
        raise LengthError(f"{cls.__name__} needs {cls._STRUCT.size} payload bytes, got "
                          f"{len(data)}", msg_id=msg_id, seq=seq)
    name = cls.__name__
    return cls(*[dec(raw, name, msg_id, seq)
                 for dec, raw in zip(cls._DECODERS, cls._STRUCT.unpack(data))])
