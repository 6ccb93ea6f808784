"""The C protocol library (``protocol/c``) against the Python codec, bit for bit.

The library is compiled with the system C compiler (``cc -std=c99 -Wall -Wextra -Werror``)
into a shared object and called through ctypes. Hypothesis draws messages with valid and
invalid values (NaN, infinities, out of range, non-members, non-integers), payloads of any
bytes and length, corrupted frames and byte streams of frames and garbage; each goes through
both codecs, which must agree on the bytes, the values and the error.
"""
from __future__ import annotations

import ctypes
import math
import shutil
import subprocess

import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

import protocol as p
from protocol import codegen, params
from protocol.messages import Field, message_types

CC = shutil.which("cc")
pytestmark = pytest.mark.skipif(CC is None, reason="no C compiler (cc) on this machine")
FLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic"]
MESSAGES = [message_types()[k] for k in sorted(message_types())]
ERRORS = {code: name for name, (code, _) in codegen.STATUS_CODES.items()}
PY_ERRORS = {py: code for _, (code, py) in codegen.STATUS_CODES.items()}
SETTINGS = settings(max_examples=300, deadline=None, suppress_health_check=list(HealthCheck),
                    database=None)


@pytest.fixture(scope="module")
def lib(tmp_path_factory):
    out = tmp_path_factory.mktemp("c") / "libkirispoon_protocol.so"
    subprocess.run([CC, *FLAGS, "-O2", "-shared", "-fPIC", str(codegen.SOURCE), "-o",
                    str(out)], check=True, capture_output=True)
    so = ctypes.CDLL(str(out))
    u8p, dp, ip = ctypes.POINTER(ctypes.c_uint8), ctypes.POINTER(ctypes.c_double), \
        ctypes.POINTER(ctypes.c_int)
    so.ks_pack_values.argtypes = [ctypes.c_uint8, dp, u8p, ip]
    so.ks_unpack_values.argtypes = [ctypes.c_uint8, u8p, ctypes.c_size_t, dp, ip]
    so.ks_crc16.argtypes = [u8p, ctypes.c_size_t]
    so.ks_crc16.restype = ctypes.c_uint16
    so.ks_frame_encode.argtypes = [ctypes.c_uint8, u8p, ctypes.c_size_t, ctypes.c_uint8, u8p]
    so.ks_frame_decode.argtypes = [u8p, ctypes.c_size_t, ctypes.c_uint8, u8p, u8p,
                                   ctypes.POINTER(ctypes.c_size_t)]
    so.ks_deframer_feed.argtypes = [ctypes.c_void_p, ctypes.c_uint8, u8p, u8p,
                                    ctypes.POINTER(ctypes.c_size_t)]
    so.ks_deframer_init.argtypes = [ctypes.c_void_p, ctypes.c_uint8]
    so.ks_can_id.argtypes = [ctypes.c_uint8, ctypes.c_uint8]
    so.ks_param.argtypes = [ctypes.c_uint16]
    so.ks_param.restype = ctypes.c_void_p
    so.ks_param_check.argtypes = [ctypes.c_void_p, ctypes.c_double]
    return so


def _buf(data: bytes = b"", size: int = 16):
    return (ctypes.c_uint8 * max(size, len(data)))(*data)


def c_pack(lib, msg_id: int, values: list[float]) -> bytes | str:
    vals = (ctypes.c_double * 8)(*values)
    out, bad = _buf(), ctypes.c_int(-1)
    rc = lib.ks_pack_values(msg_id, vals, out, ctypes.byref(bad))
    return bytes(out[:rc]) if rc >= 0 else f"{ERRORS[rc]}:{bad.value}"


def py_pack(cls, values: list) -> bytes | str:
    try:
        return p.encode_payload(cls(*values))
    except p.FieldError as exc:
        index = [f.name for f in cls.FIELDS].index(exc.field)
        return f"KS_ERR_FIELD:{index}"


def _not_known_as_none(values: list[float]) -> list[float | None]:
    """Values with "not known" (NaN, which equals nothing) as None, so two decodes compare."""
    return [None if math.isnan(v) else v for v in values]


def c_unpack(lib, msg_id: int, data: bytes) -> list[float | None] | str:
    vals, bad = (ctypes.c_double * 8)(), ctypes.c_int(-1)
    rc = lib.ks_unpack_values(msg_id, _buf(data), len(data), vals, ctypes.byref(bad))
    if rc != 0:
        return ERRORS[rc] + (f":{bad.value}" if rc == -1 else "")
    return _not_known_as_none(list(vals[:len(message_types()[msg_id].FIELDS)]))


def py_unpack(msg_id: int, data: bytes) -> list[float | None] | str:
    try:
        msg = p.decode_payload(msg_id, data)
    except p.FieldError as exc:
        cls = message_types()[msg_id]
        return f"KS_ERR_FIELD:{[f.name for f in cls.FIELDS].index(exc.field)}"
    except p.ProtocolError as exc:
        return _code_name(exc)
    return _not_known_as_none([float(getattr(msg, f.name)) for f in msg.FIELDS])


def _code_name(exc: p.ProtocolError) -> str:
    return ERRORS[PY_ERRORS[type(exc).__name__]]


def _value(f: Field) -> st.SearchStrategy:
    """Valid and invalid values of one field, as numbers (the C codec takes doubles)."""
    lo, hi = f.physical_range()
    edges = st.sampled_from([lo, hi, math.nan, math.inf, -math.inf, lo - 1.0, hi + 1.0,
                             math.nextafter(hi, math.inf), 0.5, -0.5, 2.5])
    if f.enum is not None:  # (whole numbers: the C codec has no types to refuse)
        members = [int(m) for m in f.enum]
        return st.one_of(st.sampled_from(members), st.integers(-2, 0x1_0000))
    if f.is_float:
        return st.one_of(st.floats(lo, hi, width=32), st.floats(width=32), edges)
    if f.is_integer_valued:
        return st.one_of(st.integers(int(lo), int(hi)), st.integers(int(lo) - 5, int(hi) + 5),
                         st.floats(lo - 2, hi + 2), edges,
                         st.integers(0, 200).map(lambda k: k + 0.5))  # (ties round to even)
    return st.one_of(st.floats(lo, hi), st.floats(lo - 1.0, hi + 1.0), edges)


@st.composite
def message_values(draw):
    cls = draw(st.sampled_from(MESSAGES))
    return cls, [draw(_value(f)) for f in cls.FIELDS]


def test_the_committed_library_is_what_the_tables_render():
    for path, text in codegen.render().items():
        assert path.read_text() == text, f"{path}: run python -m protocol.codegen"
    assert codegen.main(["--check"]) == 0


def test_the_library_and_the_mini_board_build_clean_with_every_warning(tmp_path):
    for extra in ([], ["-Os"]):
        subprocess.run([CC, *FLAGS, *extra, "-c", str(codegen.SOURCE), "-o",
                        str(tmp_path / "lib.o")], check=True, capture_output=True)
    board = codegen.C_DIR / "examples" / "mini_board.c"
    subprocess.run([CC, "-std=c99", "-Wall", "-Wextra", "-Werror", str(board),
                    str(codegen.SOURCE), "-o", str(tmp_path / "mini_board")], check=True,
                   capture_output=True)


def test_crc_cobs_and_can_ids_match(lib):
    assert lib.ks_crc16(_buf(b"123456789"), 9) == p.CRC_CHECK == p.crc16(b"123456789")
    for node in (0, 1, 31):
        for msg_id in (1, 6, 63):
            assert lib.ks_can_id(node, msg_id) == p.arbitration_id(node, msg_id)
    assert lib.ks_can_id(32, 1) < 0 and lib.ks_can_id(1, 0) < 0 and lib.ks_can_id(1, 64) < 0


@SETTINGS
@given(message_values())
def test_every_message_packs_the_same_in_c_and_python(lib, drawn):
    cls, values = drawn
    assert c_pack(lib, cls.ID, [float(v) for v in values]) == py_pack(cls, values)


@SETTINGS
@given(st.integers(0, 70), st.binary(max_size=10))
@example(msg_id=p.StatusMotion.ID, data=bytes(6) + b"\x81\x7f")  # (a NaN: not known)
@example(msg_id=p.Telemetry.ID, data=b"\x01\x00\xff\xff\xff\xff\x00\x00")  # (all ones)
def test_every_payload_unpacks_the_same_in_c_and_python(lib, msg_id, data):
    cls = message_types().get(msg_id)
    if cls is not None and len(data) != cls._STRUCT.size and data:
        data = data[:cls._STRUCT.size]  # (mostly the right length: the fields get checked)
    assert c_unpack(lib, msg_id, data) == py_unpack(msg_id, data)


@SETTINGS
@given(message_values(), st.integers(0, 3), st.binary(max_size=3), st.integers(0, 20),
       st.sampled_from([p.PROTOCOL_VERSION, p.PROTOCOL_VERSION + 1]))
def test_frames_encode_and_decode_the_same(lib, drawn, flips, noise, at, version):
    cls, values = drawn
    payload = py_pack(cls, values)
    if isinstance(payload, str):  # an invalid message: frame zero bytes of its size instead
        payload = bytes(cls._STRUCT.size)
    frame = p.encode_raw(cls.ID, payload, version)
    out = _buf(size=16)
    n = lib.ks_frame_encode(cls.ID, _buf(payload), len(payload), version, out)
    assert bytes(out[:n]) == frame
    # corrupt it (flipped bits, inserted bytes) and decode both ways
    body = bytearray(frame[:-1])
    for k in range(flips):
        body[(at + 7 * k) % len(body)] ^= 1 << (k % 8)
    body[at % (len(body) + 1):at % (len(body) + 1)] = noise
    body = bytes(body)
    try:
        py = p.decode_body(body)
        py_result = ("ok", py.ID, p.encode_payload(py))
    except p.ProtocolError as exc:
        py_result = (_code_name(exc),)
    msg_id, data, size = ctypes.c_uint8(), _buf(size=8), ctypes.c_size_t()
    rc = lib.ks_frame_decode(_buf(body), len(body), p.PROTOCOL_VERSION, ctypes.byref(msg_id),
                             data, ctypes.byref(size))
    c_result = ("ok", msg_id.value, bytes(data[:size.value])) if rc == 0 else (ERRORS[rc],)
    assert c_result == py_result


class Deframer(ctypes.Structure):
    _fields_ = [("buf", ctypes.c_uint8 * p.MAX_ENCODED), ("len", ctypes.c_uint8),
                ("overflow", ctypes.c_uint8), ("version", ctypes.c_uint8),
                ("frames", ctypes.c_uint32), ("crc_errors", ctypes.c_uint32),
                ("length_errors", ctypes.c_uint32), ("other_errors", ctypes.c_uint32)]


@SETTINGS
@given(st.lists(st.one_of(message_values().map(lambda d: ("msg", d)),
                          st.binary(max_size=20).map(lambda b: ("garbage", b)),
                          st.just(("zeros", b"\x00\x00"))), max_size=12),
       st.integers(1, 7))
def test_a_stream_of_frames_and_garbage_deframes_the_same(lib, pieces, chunk):
    stream = b""
    for kind, item in pieces:
        if kind == "msg":
            cls, values = item
            payload = py_pack(cls, values)
            stream += p.encode_raw(cls.ID, payload if isinstance(payload, bytes)
                                   else bytes(cls._STRUCT.size))
        else:
            stream += item
    deframer, py_events = p.Deframer(), []
    for k in range(0, len(stream), chunk):  # the Python side in chunks
        for item in deframer.feed(stream[k:k + chunk]):
            py_events.append(_code_name(item) if isinstance(item, p.ProtocolError)
                             else ("ok", item.ID, p.encode_payload(item)))
    d = Deframer()
    lib.ks_deframer_init(ctypes.byref(d), p.PROTOCOL_VERSION)
    c_events = []
    msg_id, data, size = ctypes.c_uint8(), _buf(size=8), ctypes.c_size_t()
    for byte in stream:  # the C side a byte at a time
        rc = lib.ks_deframer_feed(ctypes.byref(d), byte, ctypes.byref(msg_id), data,
                                  ctypes.byref(size))
        if rc == 1:
            c_events.append(("ok", msg_id.value, bytes(data[:size.value])))
        elif rc < 0:
            c_events.append(ERRORS[rc])
    assert c_events == py_events
    s = deframer.stats
    assert (d.frames, d.crc_errors, d.length_errors, d.other_errors) == \
        (s.frames, s.crc_errors, s.length_errors, s.other_errors)
    assert deframer.buffered <= p.MAX_ENCODED and d.len <= p.MAX_ENCODED


@SETTINGS
@given(st.sampled_from(params.PARAMS), st.one_of(
    st.floats(allow_nan=True, allow_infinity=True), st.integers(-10, 2 ** 33),
    st.floats(-1.0, 2.0)))
def test_parameter_checks_match(lib, par, value):
    try:
        par.check(value)
        py_ok = True
    except p.FieldError:
        py_ok = False
    assert (lib.ks_param_check(lib.ks_param(par.id), float(value)) == 0) == py_ok
    assert lib.ks_param(0x7777) is None
