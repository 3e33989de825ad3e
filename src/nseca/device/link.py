"""The host's end of the device link (docs/protocol.md): a serial port, the handshake, the
sample stream and motor commands.

:class:`DeviceLink` never blocks longer than asked: :meth:`DeviceLink.poll` reads what the
port holds now (non-blocking), decodes it (:class:`~nseca.link.StreamDecoder`) and counts
what a lossless log needs to know — samples received, lost (gaps in ``SAMPLE.seq``) and
duplicated, bad frames by reason, unknown types — and the FAULT messages the board sent.
"""

from __future__ import annotations

import contextlib
import time
from collections import deque
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import Any

from nseca.errors import NsecaError
from nseca.link import (
    PROTOCOL_MAJOR,
    Config,
    ConfigAck,
    Fault,
    Hello,
    HelloRequest,
    Message,
    MotorCommandMsg,
    Sample,
    StreamDecoder,
    Unknown,
    decode_message,
    encode_message,
)
from nseca.link.frames import CodecError
from nseca.link.messages import NO_SAMPLE_SEQ


class LinkError(NsecaError, RuntimeError):
    """The device link failed: the port cannot be opened or vanished, the board does not
    answer or speaks another major version, or it rejected the configuration."""


@dataclass
class LinkStats:
    """What the link saw (``nseca run --json``'s ``link``)."""

    samples: int = 0
    lost: int = 0
    duplicated: int = 0
    crc_errors: int = 0
    cobs_errors: int = 0
    short_frames: int = 0
    overflows: int = 0
    malformed: int = 0
    unknown_types: int = 0
    faults: list[dict[str, int]] = field(default_factory=list)

    @property
    def bad_frames(self) -> int:
        """Every frame dropped by the decoder."""
        return self.crc_errors + self.cobs_errors + self.short_frames + self.overflows

    def to_dict(self) -> dict[str, Any]:
        return {**asdict(self), "bad_frames": self.bad_frames}


def open_port(port: str, *, baudrate: int = 2_000_000) -> Any:
    """A pyserial port for ``port`` (a device path such as ``/dev/ttyACM0`` or a pty, or a
    pyserial URL), non-blocking; :class:`LinkError` naming ``--port`` if it cannot open."""
    import serial

    try:
        return serial.serial_for_url(port, baudrate=baudrate, timeout=0, write_timeout=0.05)
    except (serial.SerialException, OSError, ValueError) as exc:
        raise LinkError(f"--port {port!r}: cannot open the serial port ({exc})") from None


class DeviceLink:
    """A connected board: ``port`` is an open pyserial port (:func:`open_port`).

    ``on_sample`` (optional) sees every SAMPLE as it is decoded, before anything else —
    the place for a lossless log.
    """

    def __init__(self, port: Any, *, on_sample: Callable[[Sample, float], None] | None = None,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.port = port
        self.on_sample = on_sample
        self.clock = clock
        self.decoder = StreamDecoder()
        self.stats = LinkStats()
        self.hello: Hello | None = None
        self.latest: Sample | None = None
        self.latest_at = float("nan")
        self.new_faults: list[Fault] = []
        #: new SAMPLEs (not duplicates) with their arrival times, in order, for a loop
        #: that steps once per sample (:func:`nseca.sim.realtime.run_realtime`)
        self.pending: deque[tuple[Sample, float]] = deque(maxlen=4096)
        self._last_seq: int | None = None
        self._seq = 0
        self._replies: list[Message] = []
        self.closed = False

    # ---- receiving ------------------------------------------------------------------

    def poll(self) -> int:
        """Read and decode what the port holds now; returns the number of new SAMPLEs.
        :class:`LinkError` when the port vanished."""
        import serial

        try:
            n = self.port.in_waiting
            data = self.port.read(n) if n else b""
        except (serial.SerialException, OSError) as exc:
            self.closed = True
            raise LinkError(f"the serial port vanished ({exc})") from None
        if not data:
            return 0
        now = self.clock()
        new = 0
        for type_, payload in self.decoder.feed(data):
            try:
                msg = decode_message(type_, payload)
            except CodecError:
                self.stats.malformed += 1
                continue
            if isinstance(msg, Sample):
                new += self._sample(msg, now)
            elif isinstance(msg, Fault):
                self.stats.faults.append({"code": msg.code, "detail": msg.detail,
                                          "time_us": msg.time_us})
                self.new_faults.append(msg)
            elif isinstance(msg, Unknown):
                self.stats.unknown_types += 1
            else:
                self._replies.append(msg)
        s = self.decoder.stats
        self.stats.crc_errors, self.stats.cobs_errors = s.crc_errors, s.cobs_errors
        self.stats.short_frames, self.stats.overflows = s.short_frames, s.overflows
        return new

    def _sample(self, msg: Sample, now: float) -> int:
        if self.on_sample is not None:
            self.on_sample(msg, now)
        last = self._last_seq
        if last is not None and msg.seq <= last:
            self.stats.duplicated += 1
            return 0
        if last is not None:
            self.stats.lost += msg.seq - last - 1
        self._last_seq = msg.seq
        self.stats.samples += 1
        self.latest, self.latest_at = msg, now
        self.pending.append((msg, now))
        return 1

    def wait_readable(self, timeout: float) -> bool:
        """Sleep until the port has bytes to read or ``timeout`` s passed (``select`` on
        its descriptor: the kernel wakes the thread when data arrives, and the thread
        does not hold a core meanwhile — a spinning real-time thread can starve the
        kernel worker that moves a pty's or a USB port's bytes); True when readable."""
        import select

        try:
            fd = self.port.fileno()
        except (AttributeError, OSError, ValueError, Exception):  # a URL port: no descriptor
            time.sleep(min(timeout, 0.0002))
            return bool(getattr(self.port, "in_waiting", 0))
        try:
            ready, _, _ = select.select([fd], [], [], max(0.0, timeout))
        except (OSError, ValueError):
            return True  # let poll() report the vanished port
        return bool(ready)

    def wait_for(self, kind: type[Message], timeout: float) -> Message:
        """The next reply of type ``kind`` (HELLO, CONFIG_ACK …) within ``timeout`` s."""
        end = self.clock() + timeout
        while True:
            for i, msg in enumerate(self._replies):
                if isinstance(msg, kind):
                    return self._replies.pop(i)
            if self.clock() > end:
                raise LinkError(f"the board did not answer with {kind.__name__} within "
                                f"{timeout:g} s (is --port the actuator's board?)")
            self.poll()
            time.sleep(0.0005)

    def wait_for_sample(self, timeout: float) -> Sample:
        """The next new SAMPLE within ``timeout`` s."""
        end = self.clock() + timeout
        while True:
            if self.poll():
                assert self.latest is not None
                return self.latest
            if self.clock() > end:
                raise LinkError(f"no SAMPLE from the board within {timeout:g} s")
            time.sleep(0.0002)

    # ---- sending --------------------------------------------------------------------

    def send(self, msg: Message) -> None:
        """Frame and write ``msg``; :class:`LinkError` when the port vanished."""
        import serial

        try:
            self.port.write(encode_message(msg))
        except serial.SerialTimeoutException as exc:  # back-pressure: the port lives
            raise LinkError(f"the serial port did not take a frame in time ({exc})") from None
        except (serial.SerialException, OSError) as exc:
            self.closed = True
            raise LinkError(f"the serial port vanished ({exc})") from None

    def handshake(self, profile_hash: bytes, current_limit: float, timeout: float = 1.0
                  ) -> Hello:
        """HELLO_REQUEST → HELLO (same major version), CONFIG → CONFIG_ACK accepted
        (docs/protocol.md, "Handshake")."""
        self.port.reset_input_buffer()
        self.send(HelloRequest())
        hello = self.wait_for(Hello, timeout)
        assert isinstance(hello, Hello)
        if hello.major != PROTOCOL_MAJOR:
            raise LinkError(f"the board speaks protocol {hello.major}.{hello.minor}, this "
                            f"host {PROTOCOL_MAJOR}.x: update the host or the firmware")
        self.hello = hello
        self.send(Config(profile_hash, float(current_limit)))
        ack = self.wait_for(ConfigAck, timeout)
        assert isinstance(ack, ConfigAck)
        if ack.profile_hash != profile_hash or ack.status != 0:
            raise LinkError(f"the board rejected the configuration (status {ack.status}; "
                            f"current limit {current_limit:g} A above its driver's?)")
        return hello

    def command(self, current: float, enabled: bool, sample_seq: int = NO_SAMPLE_SEQ) -> int:
        """Send one MOTOR_COMMAND (mode 1 with ``current`` [A] when ``enabled``, else
        release) answering the SAMPLE ``sample_seq``; returns its ``seq``."""
        self._seq += 1
        self.send(MotorCommandMsg(self._seq, 1 if enabled else 0,
                                  float(current) if enabled else 0.0, sample_seq))
        return self._seq

    def release(self) -> None:
        """Release the motor (best effort: a vanished port is already safe — the board's
        watchdog releases it)."""
        try:
            for _ in range(3):
                self.command(0.0, False)
        except LinkError:
            pass

    def close(self) -> None:
        """Release the motor (always tried) and close the port."""
        self.release()
        self.closed = True
        with contextlib.suppress(Exception):  # closing a vanished port must not raise
            self.port.close()
