"""The board's C codec (``firmware/nseca_link.c``, docs/protocol.md) on the host: compiled
once with the system's C compiler into nseca's cache folder and driven through
:mod:`ctypes` — for the cross-checks of the test suite and for ``nseca emulate``, which
can speak the device side of the link through the very code a board runs.

The library is built with ``cc -std=c99 -O2 -Wall -Wextra -Werror -pedantic`` (``$CC``
overrides the compiler) into ``<cache>/native/nseca_link-<hash16>.so``, ``hash16`` from
the C sources, so an edited source is rebuilt and a stale one never loaded. The C structs
are opaque here: buffers of ``nl_*_sizeof()`` bytes.
"""

from __future__ import annotations

import ctypes
import hashlib
import math
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

from nseca.errors import NsecaError

FIRMWARE = Path(__file__).with_name("firmware")
SOURCES = (FIRMWARE / "nseca_link.c", FIRMWARE / "nseca_link.h")
CFLAGS = ("-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic", "-shared", "-fPIC")

_LIB: ctypes.CDLL | None = None


class NativeCodecError(NsecaError, RuntimeError):
    """The C codec cannot be built here (no C compiler, or it failed)."""


def _compiler() -> str:
    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if not cc:
        raise NativeCodecError("no C compiler for the device codec: install gcc (Debian: "
                                "apt-get install gcc) or set $CC")
    return cc


def library_path() -> Path:
    """Where the compiled library for these sources lives (built or not)."""
    from nseca._numba_cache import cache_root

    h = hashlib.sha256()
    for src in SOURCES:
        h.update(src.name.encode() + b"\0" + src.read_bytes())
    h.update(" ".join(CFLAGS).encode())
    return Path(cache_root()) / "native" / f"nseca_link-{h.hexdigest()[:16]}.so"


def build() -> Path:
    """Compile the C codec if it is not yet built; returns the library's path."""
    path = library_path()
    if path.exists():
        return path
    cc = _compiler()
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(suffix=".so", dir=path.parent)
    os.close(fd)
    try:
        proc = subprocess.run([cc, *CFLAGS, "-o", tmp, str(SOURCES[0])],
                              capture_output=True, text=True, check=False)
        if proc.returncode != 0:
            raise NativeCodecError(f"{cc} failed to build {SOURCES[0].name} "
                                    f"({proc.returncode}): {proc.stderr.strip()[-2000:]}")
        os.replace(tmp, path)  # whole or not at all, also against a concurrent build
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return path


def _declare(lib: ctypes.CDLL) -> None:
    u8p, vp, sz, u32 = ctypes.c_char_p, ctypes.c_void_p, ctypes.c_size_t, ctypes.c_uint32
    sigs = {
        "nl_crc32": (u32, [u8p, sz]),
        "nl_cobs_encode": (sz, [u8p, sz, vp]),
        "nl_cobs_decode": (ctypes.c_int, [u8p, sz, vp, sz]),
        "nl_encode_frame": (sz, [ctypes.c_uint8, u8p, sz, vp, sz]),
        "nl_decoder_init": (None, [vp]),
        "nl_decoder_push": (ctypes.c_int, [vp, ctypes.c_uint8, vp]),
        "nl_decoder_stats": (None, [vp, vp]),
        "nl_decoder_sizeof": (sz, []),
        "nl_device_sizeof": (sz, []),
        "nl_device_init": (None, [vp, vp, ctypes.c_float]),
        "nl_device_receive": (sz, [vp, u8p, sz, u32, vp, sz]),
        "nl_device_fault": (sz, [vp, ctypes.c_uint8, u32, u32, vp, sz]),
        "nl_device_tick": (sz, [vp, u32, vp, vp, sz]),
        "nl_device_motor_current": (ctypes.c_float, [vp]),
        "nl_device_status": (ctypes.c_uint16, [vp]),
        "nl_device_fault_code": (ctypes.c_uint8, [vp]),
        "nl_device_hello_requests": (u32, [vp]),
        "nl_device_command_sample_seq": (u32, [vp]),
        "nl_device_command_seq": (u32, [vp]),
        "nl_device_rx_stats": (None, [vp, vp]),
    }
    for name, (res, args) in sigs.items():
        fn = getattr(lib, name)
        fn.restype, fn.argtypes = res, args


def lib() -> ctypes.CDLL:
    """The loaded C codec (built on first use)."""
    global _LIB
    if _LIB is None:
        loaded = ctypes.CDLL(str(build()))
        _declare(loaded)
        _LIB = loaded
    return _LIB


#: nl_frame_t: type, len, payload[59].
class _Frame(ctypes.Structure):
    _fields_ = [("type", ctypes.c_uint8), ("len", ctypes.c_uint8),
                ("payload", ctypes.c_uint8 * 59)]


class _Sensors(ctypes.Structure):
    _fields_ = [("spring_m", ctypes.c_float), ("encoder", ctypes.c_int32),
                ("current_a", ctypes.c_float), ("tension_n", ctypes.c_float),
                ("end_m", ctypes.c_float)]


class _Hello(ctypes.Structure):
    _fields_ = [("major", ctypes.c_uint8), ("minor", ctypes.c_uint8),
                ("firmware_id", ctypes.c_uint32), ("encoder_cpr", ctypes.c_uint32),
                ("sample_rate_hz", ctypes.c_uint16), ("watchdog_ms", ctypes.c_uint16),
                ("name", ctypes.c_char * 16)]


#: The names of :attr:`Device.rx_stats`, in ``nl_device_rx_stats``'s order.
RX_STATS = ("frames", "cobs_errors", "crc_errors", "short_frames", "overflows",
            "unknown_types", "malformed")

_TX_CAP = 8 * 67  # room for several replies of one call, each a whole frame


def crc32(data: bytes) -> int:
    """The C codec's CRC-32."""
    return int(lib().nl_crc32(data, len(data)))


def cobs_encode(data: bytes) -> bytes:
    """The C codec's COBS encoding."""
    out = ctypes.create_string_buffer(len(data) + len(data) // 254 + 2)
    n = lib().nl_cobs_encode(data, len(data), out)
    return out.raw[:n]


def encode_frame(type_: int, payload: bytes) -> bytes:
    """The C codec's frame of one message (``b""`` when it refuses the payload)."""
    out = ctypes.create_string_buffer(67)
    n = lib().nl_encode_frame(type_, payload, len(payload), out, len(out))
    return out.raw[:n]


class Decoder:
    """The C codec's stream decoder: bytes in, ``(type, payload)`` of valid frames out."""

    def __init__(self) -> None:
        self._lib = lib()
        self._d = ctypes.create_string_buffer(self._lib.nl_decoder_sizeof())
        self._lib.nl_decoder_init(self._d)
        self._frame = _Frame()

    def feed(self, data: bytes) -> list[tuple[int, bytes]]:
        out = []
        push, d, fr = self._lib.nl_decoder_push, self._d, ctypes.byref(self._frame)
        for b in data:
            if push(d, b, fr):
                out.append((self._frame.type, bytes(self._frame.payload[:self._frame.len])))
        return out

    @property
    def stats(self) -> dict[str, int]:
        arr = (ctypes.c_uint32 * 5)()
        self._lib.nl_decoder_stats(self._d, arr)
        return dict(zip(("frames", "cobs_errors", "crc_errors", "short_frames", "overflows"),
                        arr, strict=True))


class Device:
    """The board's protocol state machine (``nl_device_t``) from the C codec."""

    def __init__(self, *, firmware_id: int, encoder_cpr: int, sample_rate_hz: int = 1000,
                 watchdog_ms: int = 20, name: str = "nseca", current_limit_a: float):
        from nseca.link.messages import PROTOCOL_MAJOR, PROTOCOL_MINOR

        self._lib = lib()
        self._dev = ctypes.create_string_buffer(self._lib.nl_device_sizeof())
        hello = _Hello(PROTOCOL_MAJOR, PROTOCOL_MINOR, firmware_id, encoder_cpr,
                       sample_rate_hz, watchdog_ms, name.encode("ascii")[:16])
        self._lib.nl_device_init(self._dev, ctypes.byref(hello), current_limit_a)
        self._tx = ctypes.create_string_buffer(_TX_CAP)

    def receive(self, data: bytes, now_us: int) -> bytes:
        """Feed received bytes; the reply frames."""
        n = self._lib.nl_device_receive(self._dev, data, len(data), now_us & 0xFFFFFFFF,
                                        self._tx, _TX_CAP)
        return self._tx.raw[:n]

    def tick(self, now_us: int, spring_m: float, encoder: int, current_a: float,
             tension_n: float, end_m: float = math.nan) -> bytes:
        """One sample period: the frames to send (FAULTs, then the SAMPLE); ``end_m``:
        the rig's cable-end position [m] (NaN: the rig has no such sensor)."""
        s = _Sensors(spring_m, encoder, current_a, tension_n, end_m)
        n = self._lib.nl_device_tick(self._dev, now_us & 0xFFFFFFFF, ctypes.byref(s),
                                     self._tx, _TX_CAP)
        return self._tx.raw[:n]

    def fault(self, code: int, detail: int, now_us: int) -> bytes:
        """Latch ``code`` (the motor released); its FAULT frame (``b""`` if one is
        already latched)."""
        n = self._lib.nl_device_fault(self._dev, code, detail, now_us & 0xFFFFFFFF,
                                      self._tx, _TX_CAP)
        return self._tx.raw[:n]

    @property
    def motor_current(self) -> float:
        """The current the driver applies now [A] (0 when released)."""
        return float(self._lib.nl_device_motor_current(self._dev))

    @property
    def status(self) -> int:
        """``SAMPLE.status`` bits of the device's state (sensor bits 0)."""
        return int(self._lib.nl_device_status(self._dev))

    @property
    def command_seq(self) -> int:
        """The ``seq`` of the last MOTOR_COMMAND received (0 before any)."""
        return int(self._lib.nl_device_command_seq(self._dev))

    @property
    def command_sample_seq(self) -> int:
        """The SAMPLE ``seq`` the last MOTOR_COMMAND answers (0xFFFFFFFF: not given)."""
        return int(self._lib.nl_device_command_sample_seq(self._dev))

    @property
    def hello_requests(self) -> int:
        """HELLO_REQUESTs received so far (a host that (re)connects sends one)."""
        return int(self._lib.nl_device_hello_requests(self._dev))

    @property
    def rx_stats(self) -> dict[str, int]:
        """The board's receiver counters (``nl_device_rx_stats``): its decoder's frames,
        cobs_errors, crc_errors, short_frames and overflows, then unknown_types and
        malformed (docs/protocol.md, "Framing" and "Versioning")."""
        arr = (ctypes.c_uint32 * 7)()
        self._lib.nl_device_rx_stats(self._dev, arr)
        return dict(zip(RX_STATS, arr, strict=True))

    @property
    def fault_code(self) -> int:
        """The latched fault (0 none)."""
        return int(self._lib.nl_device_fault_code(self._dev))
