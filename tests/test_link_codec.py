"""The device link's codecs (docs/protocol.md): the host's Python codec and the board's C
codec (compiled with the system's C compiler), each against published check values and
against each other byte for byte, and both decoders fuzzed.

Independent references: COBS's published examples (Cheshire & Baker's encoding as
tabulated on Wikipedia's "Consistent Overhead Byte Stuffing"), CRC-32/ISO-HDLC's check
value 0xCBF43926 (the CRC catalogue), and :func:`zlib.crc32`.
"""

from __future__ import annotations

import contextlib
import math
import struct

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nseca.link import (
    MAX_BODY,
    ClearFault,
    CodecError,
    Config,
    ConfigAck,
    DeviceHeartbeat,
    Fault,
    Heartbeat,
    Hello,
    HelloRequest,
    MotorCommandMsg,
    Sample,
    StreamDecoder,
    Unknown,
    cobs,
    crc32,
    decode_frame,
    decode_message,
    encode_frame,
    encode_message,
    native,
)
from nseca.link.messages import NO_SAMPLE_SEQ

# Wikipedia's table of COBS examples: (input, encoding without the delimiter)
_RUN = bytes(range(1, 255))  # 01 .. FE, 254 bytes
COBS_EXAMPLES = [
    (b"\x00", b"\x01\x01"),
    (b"\x00\x00", b"\x01\x01\x01"),
    (b"\x00\x11\x00", b"\x01\x02\x11\x01"),
    (b"\x11\x22\x00\x33", b"\x03\x11\x22\x02\x33"),
    (b"\x11\x22\x33\x44", b"\x05\x11\x22\x33\x44"),
    (b"\x11\x00\x00\x00", b"\x02\x11\x01\x01\x01"),
    (_RUN, b"\xff" + _RUN),
    (b"\x00" + _RUN, b"\x01\xff" + _RUN),
    (_RUN + b"\xff", b"\xff" + _RUN + b"\x02\xff"),
    (bytes(range(2, 256)) + b"\x00", b"\xff" + bytes(range(2, 256)) + b"\x01\x01"),
    (bytes(range(3, 256)) + b"\x00\x01", b"\xfe" + bytes(range(3, 256)) + b"\x02\x01"),
]


@pytest.mark.parametrize(("raw", "encoded"), COBS_EXAMPLES)
def test_cobs_published_examples(raw, encoded):
    assert cobs.encode(raw) == encoded
    assert native.cobs_encode(raw) == encoded
    assert cobs.decode(encoded) == raw


@given(st.binary(max_size=600))
def test_cobs_round_trip_and_no_zero(data):
    enc = cobs.encode(data)
    assert 0 not in enc
    assert len(enc) <= len(data) + len(data) // 254 + 1
    assert cobs.decode(enc) == data
    assert native.cobs_encode(data) == enc


def test_crc_check_value():
    # CRC-32/ISO-HDLC check value of the ASCII digits 1..9 (the CRC catalogue)
    assert crc32(b"123456789") == 0xCBF43926
    assert native.crc32(b"123456789") == 0xCBF43926


@given(st.binary(max_size=200))
def test_c_crc_equals_zlib(data):
    import zlib

    assert native.crc32(data) == zlib.crc32(data)


_u32 = st.integers(0, 2**32 - 1)
_u16 = st.integers(0, 2**16 - 1)
_u8 = st.integers(0, 255)
_i32 = st.integers(-(2**31), 2**31 - 1)
# values a float32 holds exactly, so the round trip compares equal
_f32 = st.floats(width=32, allow_nan=False)
_hash = st.binary(min_size=8, max_size=8)

MESSAGES = st.one_of(
    st.builds(HelloRequest, _u8, _u8),
    st.builds(Hello, _u8, _u8, _u32, _u32, _u16, _u16,
              st.text(alphabet="abcdefghijklmnopqrstuvwxyz0123456789-", max_size=16)),
    st.builds(Config, _hash, _f32),
    st.builds(ConfigAck, _hash, _u8),
    st.builds(MotorCommandMsg, _u32, _u8, _f32, _u32),
    st.builds(Heartbeat, _u32),
    st.builds(DeviceHeartbeat, _u32),
    st.builds(ClearFault, _u8),
    st.builds(Sample, _u32, _u32, _f32, _i32, _f32, _f32, _u32, _u16, _f32),
    st.builds(Fault, _u32, _u8, _u32),
)


@given(MESSAGES)
def test_every_message_round_trips_and_both_codecs_frame_it_alike(msg):
    frame = encode_message(msg)
    assert frame.endswith(b"\x00") and 0 not in frame[:-1]
    assert native.encode_frame(msg.TYPE, msg.payload()) == frame
    assert decode_message(*decode_frame(frame)) == msg
    # each decoder accepts the other's frames
    assert native.Decoder().feed(frame) == [(msg.TYPE, msg.payload())]
    assert StreamDecoder().feed(native.encode_frame(msg.TYPE, msg.payload())) == [
        (msg.TYPE, msg.payload())]


def test_payload_sizes_are_the_documented_ones():
    # docs/protocol.md's table of types and sizes
    sizes = {HelloRequest: 2, Hello: 30, Config: 12, ConfigAck: 9, MotorCommandMsg: 13,
             Heartbeat: 4, ClearFault: 1, Sample: 34, Fault: 9}
    for cls, size in sizes.items():
        assert struct.calcsize(cls.LAYOUT) == size, cls.__name__
    frame = encode_message(Sample(0, 0, 0.0, 0, 0.0, 0.0, 0, 0, 0.0))
    assert len(frame) == 41  # 39 bytes of body, 1 COBS overhead, the delimiter
    assert struct.calcsize(Sample.LAYOUT_1_0) == 30  # protocol 1.0's SAMPLE


def test_protocol_1_0_payloads_decode_without_the_fields_1_1_appended():
    """Minor 1 appended ``end_m`` to SAMPLE: a 1.0 board's 30-byte SAMPLE is still read
    (docs/protocol.md, "Versioning"), its end position NaN; 29 bytes are malformed."""
    msg = Sample(7, 8, 0.01, -5, 0.1, 20.0, 6, 3, 0.125)
    old = msg.payload()[:30]
    back = decode_message(Sample.TYPE, old)
    assert math.isnan(back.end_m)
    assert back == Sample(7, 8, back.spring_m, -5, back.current_a, 20.0, 6, 3, back.end_m)
    assert decode_message(Sample.TYPE, msg.payload()).end_m == 0.125
    with pytest.raises(CodecError, match=r"payload of 29 bytes: at least 30"):
        decode_message(Sample.TYPE, old[:29])
    # MOTOR_COMMAND: 1.1 appended the SAMPLE it answers; a 1.0 host's 9 bytes say none
    cmd = MotorCommandMsg(3, 1, 0.5, 77)
    assert decode_message(cmd.TYPE, cmd.payload()) == cmd
    assert decode_message(cmd.TYPE, cmd.payload()[:9]) == MotorCommandMsg(3, 1, 0.5)
    assert MotorCommandMsg(3, 1, 0.5).sample_seq == NO_SAMPLE_SEQ


def test_newer_minor_versions_extra_fields_are_ignored_shorter_payloads_rejected():
    msg = Fault(5, 1, 20_000)
    assert decode_message(Fault.TYPE, msg.payload() + b"\x01\x02") == msg
    with pytest.raises(CodecError, match=r"Fault .*payload of 8 bytes: at least 9"):
        decode_message(Fault.TYPE, msg.payload()[:-1])
    assert decode_message(0x7E, b"\x01") == Unknown(0x7E, b"\x01")


def test_oversized_payload_and_bad_type_are_refused_by_both_encoders():
    with pytest.raises(CodecError, match="at most 59 payload bytes"):
        encode_frame(0x85, bytes(MAX_BODY))
    assert native.encode_frame(0x85, bytes(MAX_BODY)) == b""
    with pytest.raises(CodecError, match="not a byte"):
        encode_frame(256, b"")


def test_one_shot_decoder_names_what_is_wrong():
    frame = encode_message(Heartbeat(7))
    bad = bytearray(frame)
    bad[2] ^= 0x01
    with pytest.raises(CodecError, match="CRC mismatch"):
        decode_frame(bytes(bad))
    with pytest.raises(CodecError, match="at least 5"):
        decode_frame(cobs.encode(b"\x04\x01") + b"\x00")
    with pytest.raises(CodecError, match="not a COBS frame"):
        decode_frame(b"\x09\x01\x02")


def _stats(d: StreamDecoder) -> dict[str, int]:
    s = d.stats
    return {"frames": s.frames, "cobs_errors": s.cobs_errors, "crc_errors": s.crc_errors,
            "short_frames": s.short_frames, "overflows": s.overflows}


@settings(max_examples=400)
@given(st.lists(st.one_of(st.binary(max_size=90), MESSAGES.map(encode_message)),
                max_size=12),
       st.lists(st.integers(1, 40), max_size=6))
def test_fuzzed_streams_both_decoders_agree_never_raise_and_check_every_crc(parts, cuts):
    data = b"".join(parts)
    py, c = StreamDecoder(), native.Decoder()
    # the same bytes, fed in arbitrary chunks
    got, pos = [], 0
    for n in [*cuts, len(data)]:
        got += py.feed(data[pos:pos + n])
        pos += n
    got += py.feed(data[pos:])
    assert got == c.feed(data)
    assert _stats(py) == c.stats
    # every frame handed over is exactly what the one-shot decoder (which checks the CRC
    # and says why not) accepts among the stream's delimited pieces
    pieces = data.split(b"\x00")[:-1]
    accepted = []
    for piece in pieces:
        if not piece or len(piece) > 65:
            continue
        with contextlib.suppress(CodecError):
            accepted.append(decode_frame(piece))
    assert got == accepted


@settings(max_examples=300)
@given(MESSAGES, st.data())
def test_a_corrupted_byte_never_yields_a_frame(msg, data):
    frame = bytearray(encode_message(msg))
    i = data.draw(st.integers(0, len(frame) - 2), label="byte")
    frame[i] ^= data.draw(st.integers(1, 255), label="flip")
    for dec in (StreamDecoder(), native.Decoder()):
        assert dec.feed(bytes(frame)) == []


def test_long_garbage_is_dropped_without_being_buffered_and_the_stream_resyncs():
    msg = Sample(1, 2, 0.01, 5, 0.1, 20.0, 1, 3)
    data = bytes(range(1, 256)) * 4 + b"\x00" + encode_message(msg)
    for dec in (StreamDecoder(), native.Decoder()):
        assert dec.feed(data) == [(msg.TYPE, msg.payload())]
    py = StreamDecoder()
    py.feed(data)
    assert py.stats.overflows == 1 and len(py._buf) == 0


def test_nan_sensor_readings_travel_as_nan():
    msg = Sample(1, 2, math.nan, 5, 0.1, math.nan, 1, 0)
    back = decode_message(*decode_frame(encode_message(msg)))
    assert math.isnan(back.spring_m) and math.isnan(back.tension_n)
