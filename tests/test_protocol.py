"""Protocol: codec round trips, framing, error detection, fuzz, DBC parity with cantools."""
from __future__ import annotations

import itertools
import math
import pathlib
import random

import cantools
import pytest
from hypothesis import given, settings, strategies as st

import protocol as p
from protocol import params
from protocol.dbc import render_dbc
from strategies import any_message, messages_of


def test_crc_is_ccitt_false_with_its_check_value():
    assert p.crc16(b"123456789") == p.CRC_CHECK == 0x29B1


@settings(max_examples=500, deadline=None)
@given(any_message)
def test_serial_round_trip(msg):
    frame = p.encode(msg)
    assert frame.endswith(b"\x00") and b"\x00" not in frame[:-1]
    assert len(frame) - 1 <= p.MAX_ENCODED
    back = p.decode_body(frame[:-1])
    assert type(back) is type(msg)
    for f in msg.FIELDS:
        a, b = getattr(back, f.name), getattr(msg, f.name)
        if f.unknown and math.isnan(b):  # (not known, in-band)
            assert math.isnan(a), f.name
        elif f.enum or f.is_float:
            assert a == b, f.name
        else:
            assert a == pytest.approx(b, abs=f.scale / 2), f.name


@settings(max_examples=300, deadline=None)
@given(any_message, st.integers(0, 31))
def test_can_round_trip(msg, node):
    can_id, data = p.encode_can(msg, node)
    assert can_id < 0x800 and len(data) <= 8
    got_node, back = p.decode_can(can_id, data)
    assert got_node == node and type(back) is type(msg)


def test_default_node_ids_follow_the_documented_layout():
    assert p.arbitration_id(1, p.SetDepth.ID) == 0x046
    assert p.split_id(0x046) == (1, 0x06)


@settings(max_examples=2000, deadline=None)
@given(st.binary(max_size=40))
def test_decoding_arbitrary_bytes_returns_message_or_protocol_error(data):
    try:
        out = p.decode_body(data)
    except p.ProtocolError:
        return
    assert isinstance(out, p.Message)


@settings(max_examples=500, deadline=None)
@given(st.integers(0, 255), st.binary(max_size=12))
def test_decoding_arbitrary_payloads(msg_id, data):
    try:
        out = p.decode_payload(msg_id, data)
    except p.ProtocolError:
        return
    assert isinstance(out, p.Message)


def _frames():
    return [p.encode(m) for m in (
        p.SetDepth(7, 0.008, 0.05), p.Home(1), p.SetParam(200, 0x10, 0.75),
        p.Telemetry(65535, 0.0125, 4.5, -0.3), p.StatusMotion(0.0, 0.0),
        p.FaultEvent(p.Fault.WATCHDOG, p.Fault.WATCHDOG | p.Fault.JAM, 123456))]


@pytest.mark.parametrize("frame", _frames(), ids=lambda f: f.hex())
def test_every_one_and_two_bit_error_is_detected(frame):
    nbits = 8 * (len(frame) - 1)  # the delimiter is the line's, not the frame's
    flips = [(i,) for i in range(nbits)] + list(itertools.combinations(range(nbits), 2))
    for bits in flips:
        bad = bytearray(frame)
        for b in bits:
            bad[b // 8] ^= 1 << (b % 8)
        d = p.Deframer()
        out = list(d.feed(bytes(bad)))
        assert out and all(isinstance(o, p.ProtocolError) for o in out), bits


def test_deframer_resynchronises_after_garbage_and_counts():
    good = p.encode(p.Home(5))
    d = p.Deframer()
    stream = b"\x13\x37garbage" + b"\x00" + good + b"\xff" * 100 + b"\x00" + good
    out = list(d.feed(stream))
    msgs = [o for o in out if isinstance(o, p.Message)]
    assert msgs == [p.Home(5), p.Home(5)]
    assert d.stats.length_errors == 1 and d.stats.errors == 2 and d.stats.frames == 2


def test_a_deframer_for_some_ids_checks_every_frame_and_decodes_those_alone():
    """``only``: a good frame of another id is counted and skipped undecoded; a bad frame
    of any id is still an error."""
    wanted, other = p.encode(p.Home(5)), p.encode(p.Open(6))
    d = p.Deframer(only=frozenset({p.Home.ID}))
    bad = bytearray(other)
    bad[2] ^= 0x10
    out = list(d.feed(other + wanted + bytes(bad) + other))
    assert out[0] == p.Home(5) and isinstance(out[1], p.CrcError) and len(out) == 2
    assert d.stats.frames == 3 and d.stats.crc_errors == 1


@settings(max_examples=300, deadline=None)
@given(st.lists(any_message, min_size=1, max_size=8), st.binary(max_size=60), st.data())
def test_deframer_any_chunking_never_holds_more_than_one_frame(msgs, junk, data):
    stream = junk + b"\x00" + b"".join(p.encode(m) for m in msgs)
    cuts = sorted(data.draw(st.lists(st.integers(0, len(stream)), max_size=10)))
    d = p.Deframer()
    got = []
    for a, b in zip([0] + cuts, cuts + [len(stream)]):
        got += [o for o in d.feed(stream[a:b]) if isinstance(o, p.Message)]
        assert d.buffered <= p.MAX_ENCODED
    assert got[-len(msgs):] == [p.decode_body(p.encode(m)[:-1]) for m in msgs]


def test_truncated_frames_are_errors():
    frame = p.encode(p.SetDepth(1, 0.004, 0.0))
    for n in range(1, len(frame) - 1):
        out = list(p.Deframer().feed(frame[:n] + b"\x00"))
        assert len(out) == 1 and isinstance(out[0], p.ProtocolError), n


def test_unknown_id_and_version_mismatch_are_named():
    with pytest.raises(p.UnknownMessageError, match="0x3f"):
        p.decode_body(p.encode_raw(0x3F, b"\x01")[:-1])
    other = p.PROTOCOL_VERSION + 1
    with pytest.raises(p.VersionError) as exc:
        p.decode_body(p.encode(p.Home(9), version=other)[:-1])
    assert exc.value.version == other and exc.value.seq == 9 and exc.value.msg_id == p.Home.ID


@pytest.mark.parametrize("msg, field", [
    (p.SetDepth(1, math.nan, 0.0), "depth"),
    (p.SetDepth(1, -0.001, 0.0), "depth"),
    (p.SetDepth(1, 0.001, 10.0), "speed_limit"),
    (p.SetDepth(256, 0.001, 0.0), "seq"),
    (p.SetDepth(1, "0.001", 0.0), "depth"),
    (p.SetTelemetry(1, 5000), "rate"),
    (p.Nack(1, 2, 99), "reason"),
])
def test_encoding_validates_and_names_the_field(msg, field):
    with pytest.raises(p.FieldError, match=field) as exc:
        p.encode(msg)
    assert exc.value.field == field


_ALL_FIELDS = sorted({f for cls in p.message_types().values() for f in cls.FIELDS},
                     key=lambda f: (f.name, f.kind, f.scale))
_ANY_VALUE = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(),
                       st.booleans(), st.text(max_size=3), st.none(),
                       st.sampled_from([m for e in (p.State, p.Fault, p.NackReason)
                                        for m in e]))


def _outcome(call, *args):
    try:
        return ("ok", call(*args))
    except p.FieldError as exc:
        return ("error", str(exc), exc.field)


@settings(max_examples=400, deadline=None)
@given(st.sampled_from(_ALL_FIELDS), _ANY_VALUE)
def test_fast_field_encoder_agrees_with_the_checked_path(field, value):
    """The per-field fast paths give what ``to_raw`` gives, value and named error alike."""
    assert _outcome(field.encoder, value, "M") == _outcome(field.to_raw, value, "M")


@settings(max_examples=400, deadline=None)
@given(st.sampled_from(_ALL_FIELDS), st.one_of(st.integers(-2**33, 2**33),
                                               st.floats(allow_nan=True, width=32)))
def test_fast_field_decoder_agrees_with_the_checked_path(field, raw):
    fast = _outcome(field.decoder, raw, "M", 7, None)
    slow = _outcome(field.from_raw, raw, "M", 7, None)
    assert fast == slow or (math.isnan(fast[1]) and math.isnan(slow[1]))


def test_fuzz_1e5_random_and_mutated_frames():
    rng = random.Random(1234)
    seeds = _frames()
    d = p.Deframer()
    valid = 0
    for i in range(100_000):
        if i % 2:
            f = bytearray(rng.choice(seeds)[:-1])
            for _ in range(rng.randint(1, 4)):
                op = rng.randrange(3)
                pos = rng.randrange(len(f) + 1)
                if op == 0 and f:
                    f[pos % len(f)] ^= 1 << rng.randrange(8)
                elif op == 1:
                    f.insert(pos, rng.randrange(256))
                elif f:
                    del f[pos % len(f)]
            data = bytes(f) + b"\x00"
        else:
            data = rng.randbytes(rng.randint(0, 20)) + b"\x00"
        for out in d.feed(data):
            assert isinstance(out, (p.Message, p.ProtocolError))
            valid += isinstance(out, p.Message)
    assert d.stats.errors > 90_000 and d.buffered <= p.MAX_ENCODED


def test_committed_dbc_is_the_rendered_table():
    assert p.DBC_PATH.read_text() == render_dbc()


DB = cantools.database.load_file(str(p.DBC_PATH))


@pytest.mark.parametrize("msg_id, cls", sorted(p.message_types().items()),
                         ids=lambda x: getattr(x, "__name__", hex(x) if isinstance(x, int) else x))
def test_cantools_encoding_equals_our_codec(msg_id, cls):
    frame = DB.get_message_by_frame_id(p.arbitration_id(p.DEFAULT_NODE_ID, msg_id))
    assert frame.name == cls.__name__ and frame.length == cls._STRUCT.size

    @settings(max_examples=60, deadline=None)
    @given(messages_of(cls, unknown=False))  # (not known: the next test)
    def check(msg):
        signals = {f.name: (int(getattr(msg, f.name)) if f.enum else getattr(msg, f.name))
                   for f in cls.FIELDS}
        ours = p.encode_payload(msg)
        theirs = DB.encode_message(frame.frame_id, signals, scaling=True, strict=True)
        assert ours == bytes(theirs)
        decoded = DB.decode_message(frame.frame_id, ours, decode_choices=False)
        for f in cls.FIELDS:
            assert decoded[f.name] == pytest.approx(int(getattr(msg, f.name)) if f.enum else
                                                    getattr(msg, f.name), rel=1e-6,
                                                    abs=f.scale / 2)

    check()


def test_register_map_is_consistent():
    ids = [q.id for q in params.PARAMS]
    assert len(ids) == len(set(ids))
    for q in params.PARAMS:
        assert q.minimum <= q.default <= q.maximum, q.name
    hard = {q.name: q for q in params.HARD_LIMITS}
    assert params.lookup("current_limit").maximum <= hard["current_hard_limit"].default
    assert params.lookup("tension_limit").maximum <= hard["tension_hard_limit"].default
    assert params.lookup("hold_tension_limit").maximum <= hard["tension_hard_limit"].default
    with pytest.raises(p.FieldError, match="watchdog_timeout"):
        params.lookup("watchdog_timeout").check(math.inf)
    with pytest.raises(p.FieldError, match="integer"):
        params.lookup("node_id").check(1.5)


def test_names_print_as_words():
    assert str(p.Fault.WATCHDOG | p.Fault.STRING_BREAK) == "STRING_BREAK|WATCHDOG"
    assert str(p.Fault(0)) == "NONE"
    assert str(p.State.HOLDING) == "HOLDING" and str(p.NackReason.NOT_HOMED) == "NOT_HOMED"


def test_spec_prints_the_register_map_as_it_is():
    """SPEC's register table is the map's own rendering: a range narrowed in the code and not
    in the document (or the reverse) fails here."""
    spec = (pathlib.Path(p.__file__).parent / "SPEC.md").read_text()
    assert params.markdown_table() in spec


def test_the_preset_depths_reach_the_deepest_depth_limit_of_any_register_sheet():
    """``DEEPEST_DEPTH`` is the depth at the stroke's hard fraction of the deepest sheet the
    sheet registers describe, over every corner of their box (the depth grows with the
    sheet's width and length and does not depend on its stiffnesses)."""
    from firmware_model.sheet.kirigami import Sheet
    fraction = params.lookup("stroke_hard_fraction").default
    lx, ly = params.lookup("sheet_lx0"), params.lookup("sheet_ly0")
    deepest = max(
        float(sheet.depth(fraction * sheet.dx_max))
        for sheet in (Sheet("corner", "-", 1e-4, 1e-3, lx0=a, ly0=b, kx=171.78, ky=9.25)
                      for a in (lx.minimum, lx.maximum) for b in (ly.minimum, ly.maximum)))
    assert deepest <= params.DEEPEST_DEPTH < deepest + 0.1e-3
    for name in ("open_depth", "close_depth"):
        par = params.lookup(name)
        assert par.maximum == params.DEEPEST_DEPTH and par.bound == "depth_limit"


@pytest.mark.parametrize("cls, name", [(c, f.name) for c in p.message_types().values()
                                       for f in c.FIELDS if f.unknown])
def test_not_known_travels_in_band_and_a_dbc_reader_sees_its_code(cls, name):
    """A field that may be "not known" carries NaN through our codec, and a ``.dbc`` reader
    (cantools) sees the raw code the signal's comment names, outside the signal's range."""
    f = next(g for g in cls.FIELDS if g.name == name)
    values = {g.name: (math.nan if g is f else
                       (next(iter(g.enum)) if g.enum else g.physical_range()[0]))
              for g in cls.FIELDS}
    msg = cls(**values)
    payload = p.encode_payload(msg)
    assert math.isnan(getattr(p.decode_payload(cls.ID, payload), name))
    frame = DB.get_message_by_frame_id(p.arbitration_id(p.DEFAULT_NODE_ID, cls.ID))
    raw = DB.decode_message(frame.frame_id, payload, scaling=False)[name]
    signal = frame.get_signal_by_name(name)
    assert "not known" in signal.comment
    if f.is_float:
        assert math.isnan(raw)
    else:
        assert raw == f.unknown_raw and not signal.minimum <= raw * f.scale <= signal.maximum
