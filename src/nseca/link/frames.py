"""Frames of the device link (docs/protocol.md, "Framing"): ``COBS(type payload crc) 0x00``.

The CRC is CRC-32/ISO-HDLC over type and payload, appended little-endian — :func:`zlib.crc32`
computes it, and the board's C codec has its own implementation, checked against it.
:class:`StreamDecoder` turns a byte stream into bodies whose CRC holds; it never raises on
bad bytes (it counts them), so a receiver survives any line noise.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass

from nseca.errors import NsecaError
from nseca.link import cobs

#: The largest body (type, payload and CRC) in bytes; longer frames are dropped.
MAX_BODY = 64
#: The largest COBS-encoded body: one overhead byte per 254 body bytes (one for 64).
MAX_ENCODED = MAX_BODY + 1
#: The shortest body: the type byte and the CRC.
MIN_BODY = 5


class CodecError(NsecaError, ValueError):
    """Bytes that are not a valid frame or message of the device link; the message says
    which rule they break (docs/protocol.md)."""


def crc32(data: bytes) -> int:
    """CRC-32/ISO-HDLC of ``data`` (check value of ``b"123456789"``: 0xCBF43926)."""
    return zlib.crc32(data) & 0xFFFFFFFF


def encode_frame(type_: int, payload: bytes) -> bytes:
    """The frame of one message: ``COBS(type payload crc32) 0x00``."""
    if not 0 <= type_ <= 0xFF:
        raise CodecError(f"message type {type_!r} is not a byte (0..255)")
    body = bytes([type_]) + bytes(payload)
    if len(body) + 4 > MAX_BODY:
        raise CodecError(f"payload of {len(payload)} bytes: a body may hold at most "
                         f"{MAX_BODY - 5} payload bytes")
    body += crc32(body).to_bytes(4, "little")
    return cobs.encode(body) + b"\x00"


def decode_frame(frame: bytes) -> tuple[int, bytes]:
    """``(type, payload)`` of one frame (its trailing 0x00 optional); :class:`CodecError`
    when it is not COBS, too short or too long, or its CRC fails."""
    if frame.endswith(b"\x00"):
        frame = frame[:-1]
    if len(frame) > MAX_ENCODED:
        raise CodecError(f"frame of {len(frame)} encoded bytes: at most {MAX_ENCODED}")
    try:
        body = cobs.decode(frame)
    except cobs.CobsError as exc:
        raise CodecError(f"not a COBS frame: {exc}") from None
    if len(body) < MIN_BODY:
        raise CodecError(f"body of {len(body)} bytes: at least {MIN_BODY} (type and CRC)")
    if len(body) > MAX_BODY:
        raise CodecError(f"body of {len(body)} bytes: at most {MAX_BODY}")
    crc = int.from_bytes(body[-4:], "little")
    if crc32(body[:-4]) != crc:
        raise CodecError(f"CRC mismatch: frame says 0x{crc:08X}, body gives "
                         f"0x{crc32(body[:-4]):08X}")
    return body[0], body[1:-4]


@dataclass
class DecoderStats:
    """What a :class:`StreamDecoder` dropped, by reason, and what it accepted."""

    frames: int = 0
    cobs_errors: int = 0
    crc_errors: int = 0
    short_frames: int = 0
    overflows: int = 0

    @property
    def errors(self) -> int:
        """Every dropped frame."""
        return self.cobs_errors + self.crc_errors + self.short_frames + self.overflows


class StreamDecoder:
    """Bytes in, ``(type, payload)`` of every valid frame out, in order.

    Bytes up to each 0x00 delimiter form one frame; an invalid frame is counted in
    :attr:`stats` and dropped, an empty one ignored. A frame longer than
    :data:`MAX_ENCODED` bytes is dropped as soon as it passes that length (the bytes up to
    its delimiter are discarded without being stored).
    """

    def __init__(self) -> None:
        self._buf = bytearray()
        self._overflow = False
        self.stats = DecoderStats()

    def feed(self, data: bytes) -> list[tuple[int, bytes]]:
        """The messages completed by ``data`` (possibly none)."""
        out: list[tuple[int, bytes]] = []
        start = 0
        while True:
            end = data.find(0, start)
            if end < 0:
                self._append(data[start:])
                return out
            self._append(data[start:end])
            msg = self._finish()
            if msg is not None:
                out.append(msg)
            start = end + 1

    def _append(self, chunk: bytes) -> None:
        if self._overflow:
            return
        self._buf += chunk
        if len(self._buf) > MAX_ENCODED:
            self._overflow = True
            self._buf.clear()

    def _finish(self) -> tuple[int, bytes] | None:
        frame, overflow = bytes(self._buf), self._overflow
        self._buf.clear()
        self._overflow = False
        if overflow:
            self.stats.overflows += 1
            return None
        if not frame:
            return None
        try:
            body = cobs.decode(frame)
        except cobs.CobsError:
            self.stats.cobs_errors += 1
            return None
        if len(body) < MIN_BODY:
            self.stats.short_frames += 1
            return None
        if crc32(body[:-4]) != int.from_bytes(body[-4:], "little"):
            self.stats.crc_errors += 1
            return None
        self.stats.frames += 1
        return body[0], body[1:-4]
