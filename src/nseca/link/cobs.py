"""Consistent Overhead Byte Stuffing (Cheshire & Baker, IEEE/ACM Trans. Networking 7(2),
1999): a byte string without zeros, one byte longer per 254 bytes, from any byte string.

The encoding splits the input at its zeros; each run of up to 254 non-zero bytes is
preceded by a code byte = its length + 1 (0xFF: a full 254-byte run with no zero after
it). A zero of the input is implied at the end of every run whose code is not 0xFF,
except the last.
"""

from __future__ import annotations


class CobsError(ValueError):
    """Bytes that are not a valid COBS encoding."""


def encode(data: bytes) -> bytes:
    """COBS-encode ``data`` (no trailing delimiter); the result has no zero byte."""
    out = bytearray()
    start = 0
    n = len(data)
    while True:
        end = data.find(0, start, min(start + 254, n))
        if end < 0:
            end = min(start + 254, n)
            out.append(end - start + 1)
            out += data[start:end]
            if end - start == 254 and end < n:
                start = end
                continue
            return bytes(out)
        out.append(end - start + 1)
        out += data[start:end]
        start = end + 1


def decode(data: bytes) -> bytes:
    """Invert :func:`encode`; :class:`CobsError` for a zero byte or a run past the end."""
    out = bytearray()
    i, n = 0, len(data)
    while i < n:
        code = data[i]
        if code == 0:
            raise CobsError(f"zero byte at offset {i} inside a COBS frame")
        end = i + code
        if end > n:
            raise CobsError(f"COBS run of {code - 1} bytes at offset {i} passes the frame's "
                            f"end ({n} bytes)")
        run = data[i + 1:end]
        if 0 in run:
            raise CobsError(f"zero byte inside the COBS run at offset {i}")
        out += run
        i = end
        if code != 0xFF and i < n:
            out.append(0)
    return bytes(out)
