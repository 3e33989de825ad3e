"""The device link between the host and the NSECA's board (docs/protocol.md).

- :mod:`nseca.link.cobs` — Consistent Overhead Byte Stuffing;
- :mod:`nseca.link.frames` — frames: COBS, CRC-32, the 0x00 delimiter, a stream decoder;
- :mod:`nseca.link.messages` — the message types and their little-endian payloads;
- :mod:`nseca.link.native` — the board's C codec (``firmware/nseca_link.c``) compiled
  with the system's C compiler and driven through :mod:`ctypes`.
"""

from __future__ import annotations

from nseca.link.frames import (
    MAX_BODY,
    CodecError,
    StreamDecoder,
    crc32,
    decode_frame,
    encode_frame,
)
from nseca.link.messages import (
    PROTOCOL_MAJOR,
    PROTOCOL_MINOR,
    ClearFault,
    Config,
    ConfigAck,
    DeviceHeartbeat,
    Fault,
    FaultCode,
    Heartbeat,
    Hello,
    HelloRequest,
    Message,
    MotorCommandMsg,
    Sample,
    Unknown,
    decode_message,
    encode_message,
    profile_hash,
)

__all__ = [
    "MAX_BODY", "PROTOCOL_MAJOR", "PROTOCOL_MINOR", "ClearFault", "CodecError", "Config",
    "ConfigAck", "DeviceHeartbeat", "Fault", "FaultCode", "Heartbeat", "Hello",
    "HelloRequest", "Message",
    "MotorCommandMsg", "Sample", "StreamDecoder", "Unknown", "crc32", "decode_frame",
    "decode_message", "encode_frame", "encode_message", "profile_hash",
]
