"""The messages of the device link and their payloads (docs/protocol.md, "Byte order,
types and sizes"): little-endian, fixed layouts, SI units, the motor angle in encoder
counts.

Each message type is a frozen dataclass with its wire ``TYPE`` and ``struct`` layout.
:func:`encode_message` gives its frame; :func:`decode_message` reads a payload back,
accepting a longer payload than it knows (a newer minor version's extra fields are
ignored) and rejecting a shorter one.
"""

from __future__ import annotations

import enum
import hashlib
import json
import math
import struct
from dataclasses import dataclass, fields
from functools import cache
from typing import Any, ClassVar

from nseca.link.frames import CodecError, encode_frame

PROTOCOL_MAJOR = 1
PROTOCOL_MINOR = 1


class FaultCode(enum.IntEnum):
    """``FAULT.code`` (docs/protocol.md, field notes)."""

    WATCHDOG = 1
    SPRING_SENSOR_STUCK = 2
    SPRING_SENSOR_UNPLUGGED = 3
    MOTOR_SEIZED = 4
    OVER_CURRENT = 5
    BAD_FRAMES = 6


#: ``SAMPLE.status`` bits.
STATUS_MOTOR_ENABLED = 1 << 0
STATUS_SPRING_VALID = 1 << 1
STATUS_TENSION_VALID = 1 << 2
STATUS_FAULT_LATCHED = 1 << 3
STATUS_CONFIGURED = 1 << 4
STATUS_END_VALID = 1 << 5  # protocol 1.1
#: ``MOTOR_COMMAND.sample_seq`` when the host does not say which SAMPLE it answers.
NO_SAMPLE_SEQ = 0xFFFFFFFF


@cache
def _field_names(cls: type) -> tuple[str, ...]:
    return tuple(f.name for f in fields(cls))


@dataclass(frozen=True)
class Message:
    """Base of the link's messages: ``TYPE`` (the wire type byte) and ``LAYOUT`` (its
    payload as a little-endian :mod:`struct` format, fields in declaration order)."""

    TYPE: ClassVar[int] = -1
    LAYOUT: ClassVar[str] = "<"
    #: The payload of protocol 1.0 when a later minor version appended fields (None: the
    #: same): a payload of that length decodes with the appended fields at their defaults.
    LAYOUT_1_0: ClassVar[str | None] = None

    def payload(self) -> bytes:
        """The payload bytes."""
        values = [v.encode("ascii") if isinstance(v, str) else v
                  for v in (getattr(self, f) for f in _field_names(type(self)))]
        try:
            return struct.pack(self.LAYOUT, *values)
        except (struct.error, UnicodeEncodeError) as exc:
            raise CodecError(f"{type(self).__name__}: a field does not fit its wire "
                             f"type ({self.LAYOUT}): {exc}") from None

    @classmethod
    def from_payload(cls, payload: bytes) -> Message:
        """The message of ``payload`` (extra trailing bytes ignored; a protocol 1.0
        payload, :attr:`LAYOUT_1_0`, with the fields added since at their defaults)."""
        layout = cls.LAYOUT
        size = struct.calcsize(layout)
        if len(payload) < size and cls.LAYOUT_1_0 is not None:
            layout = cls.LAYOUT_1_0
            size = struct.calcsize(layout)
        if len(payload) < size:
            raise CodecError(f"{cls.__name__} (type 0x{cls.TYPE:02X}) payload of "
                             f"{len(payload)} bytes: at least {size}")
        values: list[Any] = list(struct.unpack(layout, payload[:size]))
        values = [v.rstrip(b"\x00").decode("ascii", "replace") if isinstance(v, bytes)
                  and cls._is_text() else v for v in values]
        return cls(*values)

    @classmethod
    def _is_text(cls) -> bool:
        return False


@dataclass(frozen=True)
class HelloRequest(Message):
    """Host → device: the host's protocol version."""

    TYPE: ClassVar[int] = 0x01
    LAYOUT: ClassVar[str] = "<BB"
    major: int = PROTOCOL_MAJOR
    minor: int = PROTOCOL_MINOR


@dataclass(frozen=True)
class Hello(Message):
    """Device → host: its protocol version, firmware, encoder resolution (counts per motor
    revolution), sample rate [Hz], watchdog timeout [ms] and firmware name (≤ 16 ASCII)."""

    TYPE: ClassVar[int] = 0x81
    LAYOUT: ClassVar[str] = "<BBIIHH16s"
    major: int
    minor: int
    firmware_id: int
    encoder_cpr: int
    sample_rate_hz: int
    watchdog_ms: int
    name: str

    @classmethod
    def _is_text(cls) -> bool:
        return True


@dataclass(frozen=True)
class Config(Message):
    """Host → device: the hardware profile's hash (:func:`profile_hash`) and the driver
    current limit [A] the board enforces."""

    TYPE: ClassVar[int] = 0x02
    LAYOUT: ClassVar[str] = "<8sf"
    profile_hash: bytes
    current_limit_a: float


@dataclass(frozen=True)
class ConfigAck(Message):
    """Device → host: the accepted (status 0) or rejected (1) configuration's hash."""

    TYPE: ClassVar[int] = 0x82
    LAYOUT: ClassVar[str] = "<8sB"
    profile_hash: bytes
    status: int


@dataclass(frozen=True)
class MotorCommandMsg(Message):
    """Host → device: command ``seq``, mode (0 release, 1 current), current [A] and
    (protocol 1.1) the ``seq`` of the SAMPLE it answers (:data:`NO_SAMPLE_SEQ`: not
    given, as from a 1.0 host)."""

    TYPE: ClassVar[int] = 0x03
    LAYOUT: ClassVar[str] = "<IBfI"
    LAYOUT_1_0: ClassVar[str | None] = "<IBf"
    seq: int
    mode: int
    current_a: float
    sample_seq: int = 0xFFFFFFFF


@dataclass(frozen=True)
class Heartbeat(Message):
    """Host → device (0x04) or device → host (0x84): the sender's clock [µs]."""

    TYPE: ClassVar[int] = 0x04
    LAYOUT: ClassVar[str] = "<I"
    time_us: int


@dataclass(frozen=True)
class DeviceHeartbeat(Heartbeat):
    """Device → host heartbeat."""

    TYPE: ClassVar[int] = 0x84


@dataclass(frozen=True)
class ClearFault(Message):
    """Host → device: acknowledge the latched fault ``code`` (:class:`FaultCode`)."""

    TYPE: ClassVar[int] = 0x05
    LAYOUT: ClassVar[str] = "<B"
    code: int


@dataclass(frozen=True)
class Sample(Message):
    """Device → host, 1 kHz: sample ``seq``, device clock [µs], spring compression [m]
    (NaN: no valid reading), encoder counts, motor current [A], tension [N] (NaN: absent),
    the last applied command's ``seq``, the status bits (``STATUS_*``) and (protocol 1.1)
    the cable end's position [m] from the rig's load-side sensor (NaN: none; a 1.0 board
    sends none)."""

    TYPE: ClassVar[int] = 0x85
    LAYOUT: ClassVar[str] = "<IIfiffIHf"
    LAYOUT_1_0: ClassVar[str | None] = "<IIfiffIH"
    seq: int
    time_us: int
    spring_m: float
    encoder: int
    current_a: float
    tension_n: float
    command_seq: int
    status: int
    end_m: float = math.nan


@dataclass(frozen=True)
class Fault(Message):
    """Device → host: a latched fault — device clock [µs], :class:`FaultCode`, detail."""

    TYPE: ClassVar[int] = 0x86
    LAYOUT: ClassVar[str] = "<IBI"
    time_us: int
    code: int
    detail: int


@dataclass(frozen=True)
class Unknown:
    """A message of a type this version does not know (ignored, counted by the host)."""

    type: int
    payload: bytes


#: Every message type by its wire type byte.
TYPES: dict[int, type[Message]] = {cls.TYPE: cls for cls in (
    HelloRequest, Hello, Config, ConfigAck, MotorCommandMsg, Heartbeat, DeviceHeartbeat,
    ClearFault, Sample, Fault)}


def encode_message(msg: Message) -> bytes:
    """The frame of ``msg`` (docs/protocol.md, "Framing")."""
    return encode_frame(msg.TYPE, msg.payload())


def decode_message(type_: int, payload: bytes) -> Message | Unknown:
    """The message of a decoded frame's ``type_`` and ``payload``; :class:`Unknown` for a
    type this version does not know, :class:`CodecError` for a short payload."""
    cls = TYPES.get(type_)
    if cls is None:
        return Unknown(type_, bytes(payload))
    return cls.from_payload(payload)


def profile_hash(profile: Any) -> bytes:
    """The first 8 bytes of the SHA-256 of the profile's canonical form (``CONFIG``): its
    ``to_dict()`` as JSON with sorted keys, no spaces, floats in Python's shortest
    round-trip form — the same parts give the same hash, whatever file they came from."""
    text = json.dumps(profile.to_dict(), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).digest()[:8]
