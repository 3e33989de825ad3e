"""The host's end of the device link over a real pseudo-terminal: the board side of each
test writes frames into the pty's master (by hand, or through the board's own C state
machine, ``nseca.link.native.Device``), the host reads them with pyserial."""

from __future__ import annotations

import contextlib
import math
import os
import threading
import time
import tty

import pytest

from nseca.device import DeviceLink, HardwareActuator, LinkError
from nseca.device.link import open_port
from nseca.hardware import HardwareProfile
from nseca.interface import MotorCommand
from nseca.link import (
    Fault,
    Hello,
    MotorCommandMsg,
    Sample,
    StreamDecoder,
    decode_message,
    encode_message,
    native,
)


@pytest.fixture
def pty_pair():
    master, slave = os.openpty()
    tty.setraw(slave)
    path = os.ttyname(slave)
    yield master, path
    for fd in (master, slave):
        with contextlib.suppress(OSError):
            os.close(fd)


def _sample(seq: int, time_us: int | None = None, encoder: int = 0) -> Sample:
    return Sample(seq, 1000 * seq if time_us is None else time_us, 0.004, encoder, 0.1,
                  5.0, 0, 0)


def _poll_until(link: DeviceLink, cond, timeout: float = 2.0) -> None:
    end = time.monotonic() + timeout
    while not cond():
        link.poll()
        assert time.monotonic() < end, "timed out"
        time.sleep(0.001)


def test_lost_duplicated_and_bad_frames_are_counted(pty_pair):
    master, path = pty_pair
    link = DeviceLink(open_port(path))
    bad = bytearray(encode_message(_sample(3)))
    bad[5] ^= 0x10
    stream = b"".join(encode_message(_sample(s)) for s in (0, 1, 2)) + bytes(bad) + b"".join(
        encode_message(_sample(s)) for s in (4, 4, 5))
    os.write(master, stream)
    _poll_until(link, lambda: link.latest is not None and link.latest.seq == 5)
    assert link.stats.samples == 5
    assert link.stats.lost == 1  # seq 3 (its frame was corrupted)
    assert link.stats.duplicated == 1
    assert link.stats.bad_frames == 1
    link.close()


def test_faults_are_collected(pty_pair):
    master, path = pty_pair
    link = DeviceLink(open_port(path))
    os.write(master, encode_message(Fault(123, 1, 20_000)))
    _poll_until(link, lambda: link.new_faults)
    assert link.new_faults == [Fault(123, 1, 20_000)]
    assert link.stats.faults == [{"code": 1, "detail": 20_000, "time_us": 123}]
    link.close()


class _Board(threading.Thread):
    """The board's C state machine behind the pty's master, answering as it would."""

    def __init__(self, master: int, limit: float = 6.0, hello: Hello | None = None):
        super().__init__(daemon=True)
        self.master, self.hello = master, hello
        self.dev = native.Device(firmware_id=7, encoder_cpr=4000, current_limit_a=limit)
        self.stop = threading.Event()
        self.received = StreamDecoder()
        self.commands: list[MotorCommandMsg] = []
        os.set_blocking(master, False)

    def run(self) -> None:
        t0 = time.monotonic_ns()
        next_tick = 0
        while not self.stop.is_set():
            now = (time.monotonic_ns() - t0) // 1000
            try:
                data = os.read(self.master, 4096)
            except BlockingIOError:
                data = b""
            except OSError:
                return
            try:  # the test may close the pty while this thread still writes
                if data:
                    for t, p in self.received.feed(data):
                        m = decode_message(t, p)
                        if isinstance(m, MotorCommandMsg):
                            self.commands.append(m)
                    if self.hello is not None:
                        os.write(self.master, encode_message(self.hello))
                    else:
                        out = self.dev.receive(data, now)
                        if out:
                            os.write(self.master, out)
                if now >= next_tick:
                    os.write(self.master, self.dev.tick(now, 0.004, 1000, 0.05, 5.0))
                    next_tick += 1000
            except OSError:
                return
            time.sleep(0.0002)


def test_handshake_with_the_boards_c_state_machine(pty_pair):
    master, path = pty_pair
    board = _Board(master)
    board.start()
    prof = HardwareProfile.default()
    act = HardwareActuator(DeviceLink(open_port(path)), prof)
    try:
        act.connect()
        assert act.link.hello.firmware_id == 7
        s = act.read()
        assert s.motor_angle == pytest.approx(2 * math.pi * 1000 / 4000)
        assert s.spring_deflection == pytest.approx(0.004)
        # not armed: a command goes out as a release
        act.command(MotorCommand(1.0, True))
        _poll_until(act.link, lambda: len(board.commands) >= 1)
        assert board.commands[-1].mode == 0 and board.dev.motor_current == 0.0
        act.arm()
        act.command(MotorCommand(1.0, True))
        _poll_until(act.link, lambda: board.dev.motor_current > 0.5)
        assert board.commands[-1].mode == 1
    finally:
        act.close()
        end = time.monotonic() + 2.0
        while board.commands[-1].mode != 0 and time.monotonic() < end:
            time.sleep(0.001)
        board.stop.set()
    assert board.commands[-1].mode == 0  # closing released the motor


def test_a_rejected_configuration_is_an_error(pty_pair):
    master, path = pty_pair
    board = _Board(master, limit=1.0)  # the profile asks for its 3 A driver limit
    board.start()
    link = DeviceLink(open_port(path))
    try:
        with pytest.raises(LinkError, match="rejected the configuration"):
            link.handshake(b"12345678", 3.0)
    finally:
        link.close()
        board.stop.set()


def test_another_major_version_is_refused(pty_pair):
    master, path = pty_pair
    board = _Board(master, hello=Hello(2, 0, 1, 4000, 1000, 20, "future"))
    board.start()
    link = DeviceLink(open_port(path))
    try:
        with pytest.raises(LinkError, match=r"speaks protocol 2\.0"):
            link.handshake(b"12345678", 3.0)
    finally:
        link.close()
        board.stop.set()


def test_silence_is_a_clear_error(pty_pair):
    _, path = pty_pair
    link = DeviceLink(open_port(path))
    with pytest.raises(LinkError, match=r"did not answer with Hello within 0\.2 s"):
        link.handshake(b"12345678", 3.0, timeout=0.2)
    link.close()


def test_a_vanished_port_is_a_link_error(pty_pair):
    master, path = pty_pair
    link = DeviceLink(open_port(path))
    os.close(master)
    with pytest.raises(LinkError, match="vanished"):
        for _ in range(100):
            link.poll()
            link.command(0.0, False)
            time.sleep(0.001)
    link.close()


def test_device_time_unwraps_and_rebases(pty_pair):
    master, path = pty_pair
    act = HardwareActuator(DeviceLink(open_port(path)), HardwareProfile.default())
    start = 2**32 - 1500
    for k in range(4):
        os.write(master, encode_message(_sample(k, (start + 1000 * k) % 2**32)))
    _poll_until(act.link, lambda: act.link.latest is not None and act.link.latest.seq == 3)
    # read() sees only the latest sample; the unwrap needs every one in order
    act2 = HardwareActuator(act.link, HardwareProfile.default())
    times = []
    for k in range(4):
        act.link.latest = _sample(k, (start + 1000 * k) % 2**32)
        times.append(act2.read().t)
    assert times == pytest.approx([0.0, 0.001, 0.002, 0.003])
    act2.rebase()
    assert act2.read().t == 0.0
    act.link.close()


def test_open_port_names_the_flag():
    with pytest.raises(LinkError, match=r"--port '/dev/nseca-no-such-port'"):
        open_port("/dev/nseca-no-such-port")
