"""The board's state machine in C (``firmware/nseca_link.c``, docs/protocol.md, "Safety on
the board"): handshake, configuration, motor commands, the 20 ms watchdog, latched
faults and the SAMPLE stream — driven through ctypes, every frame read back with the
host's Python codec (so both sides of the link are exercised against each other)."""

from __future__ import annotations

import math
import struct

import pytest

from nseca.link import (
    ClearFault,
    Config,
    ConfigAck,
    DeviceHeartbeat,
    Fault,
    FaultCode,
    Heartbeat,
    Hello,
    HelloRequest,
    MotorCommandMsg,
    Sample,
    StreamDecoder,
    decode_message,
    encode_message,
    native,
)
from nseca.link.messages import (
    STATUS_CONFIGURED,
    STATUS_END_VALID,
    STATUS_FAULT_LATCHED,
    STATUS_MOTOR_ENABLED,
    STATUS_SPRING_VALID,
    STATUS_TENSION_VALID,
)

LIMIT = 3.0
HASH = bytes(range(8))


def _messages(frames: bytes) -> list:
    return [decode_message(t, p) for t, p in StreamDecoder().feed(frames)]


def _device() -> native.Device:
    return native.Device(firmware_id=0x1234, encoder_cpr=4096, name="test-board",
                         current_limit_a=LIMIT)


def _tick(dev: native.Device, t_us: int, spring: float = 0.002, current: float = 0.0
          ) -> list:
    return _messages(dev.tick(t_us, spring, 100, current, 5.0))


def _configured(limit: float = 2.0) -> native.Device:
    dev = _device()
    assert _messages(dev.receive(encode_message(Config(HASH, limit)), 0)) == [
        ConfigAck(HASH, 0)]
    return dev


def test_handshake_and_heartbeat():
    dev = _device()
    [hello] = _messages(dev.receive(encode_message(HelloRequest()), 10))
    assert hello == Hello(1, 1, 0x1234, 4096, 1000, 20, "test-board")
    assert dev.hello_requests == 1
    assert _messages(dev.receive(encode_message(Heartbeat(1)), 77)) == [DeviceHeartbeat(77)]


def test_motor_stays_released_until_configured():
    dev = _device()
    dev.receive(encode_message(MotorCommandMsg(1, 1, 1.0)), 0)
    assert dev.motor_current == 0.0
    [sample] = _tick(dev, 1000)
    assert isinstance(sample, Sample) and not sample.status & STATUS_MOTOR_ENABLED
    assert sample.command_seq == 1  # the command was received, not applied
    assert math.isnan(sample.end_m) and not sample.status & STATUS_END_VALID


def test_the_cable_end_position_travels_in_the_sample():
    """Protocol 1.1: the rig's load-side position sensor, with its status bit; the C
    packing equals the Python one byte for byte."""
    dev = _device()
    frames = dev.tick(1000, 0.002, 100, 0.0, 5.0, 0.0875)
    [sample] = _messages(frames)
    assert sample.status & STATUS_END_VALID
    assert sample.end_m == struct.unpack("<f", struct.pack("<f", 0.0875))[0]
    assert frames == encode_message(sample)


def test_config_rejects_a_limit_above_the_drivers():
    dev = _device()
    assert _messages(dev.receive(encode_message(Config(HASH, LIMIT * 2)), 0)) == [
        ConfigAck(HASH, 1)]
    assert not dev.status & STATUS_CONFIGURED


def test_commands_are_applied_and_clamped_to_the_configured_limit():
    dev = _configured(limit=2.0)
    dev.receive(encode_message(MotorCommandMsg(5, 1, 1.5)), 100)
    assert dev.motor_current == pytest.approx(1.5)
    dev.receive(encode_message(MotorCommandMsg(6, 1, -9.0)), 200)
    assert dev.motor_current == pytest.approx(-2.0)
    dev.receive(encode_message(MotorCommandMsg(7, 1, math.nan)), 300)
    assert dev.motor_current == 0.0
    [s] = _tick(dev, 1000)
    assert s.command_seq == 7 and s.status & STATUS_CONFIGURED
    assert s.status & STATUS_SPRING_VALID and s.status & STATUS_TENSION_VALID
    dev.receive(encode_message(MotorCommandMsg(8, 0, 1.0)), 1100)
    assert dev.motor_current == 0.0 and not dev.status & STATUS_MOTOR_ENABLED


def test_samples_carry_the_readings_and_count_up():
    dev = _device()
    out = [_tick(dev, 1000 * k, spring=0.001 * k)[0] for k in range(5)]
    assert [s.seq for s in out] == [0, 1, 2, 3, 4]
    assert [s.time_us for s in out] == [0, 1000, 2000, 3000, 4000]
    assert out[3].spring_m == pytest.approx(0.003) and out[3].encoder == 100


def test_watchdog_releases_the_motor_after_20_ms_without_a_command():
    dev = _configured()
    dev.receive(encode_message(MotorCommandMsg(1, 1, 1.0)), 1_000)
    assert [type(m) for m in _tick(dev, 20_999)] == [Sample]  # 19.999 ms: still on
    assert dev.motor_current == pytest.approx(1.0)
    fault, sample = _tick(dev, 21_000)
    assert fault == Fault(21_000, FaultCode.WATCHDOG, 20_000)
    assert dev.motor_current == 0.0
    assert sample.status & STATUS_FAULT_LATCHED and not sample.status & STATUS_MOTOR_ENABLED
    # latched: commands are ignored until the host clears that very fault
    dev.receive(encode_message(MotorCommandMsg(2, 1, 1.0)), 22_000)
    assert dev.motor_current == 0.0
    dev.receive(encode_message(ClearFault(FaultCode.OVER_CURRENT)), 22_500)
    dev.receive(encode_message(MotorCommandMsg(3, 1, 1.0)), 22_600)
    assert dev.motor_current == 0.0
    dev.receive(encode_message(ClearFault(FaultCode.WATCHDOG)), 23_000)
    dev.receive(encode_message(MotorCommandMsg(4, 1, 1.0)), 23_100)
    assert dev.motor_current == pytest.approx(1.0) and dev.fault_code == 0


def test_watchdog_sleeps_while_released_and_survives_the_clock_wrap():
    dev = _configured()
    assert [type(m) for m in _tick(dev, 500_000)] == [Sample]  # released: no watchdog
    start = 2**32 - 5_000
    dev.receive(encode_message(MotorCommandMsg(1, 1, 0.5)), start)
    assert [type(m) for m in _tick(dev, 10_000)] == [Sample]  # 15 ms later, wrapped
    assert [type(m) for m in _tick(dev, 15_000)] == [Fault, Sample]  # 20 ms later


def test_unplugged_spring_sensor_and_over_current_latch_faults():
    dev = _configured()
    dev.receive(encode_message(MotorCommandMsg(1, 1, 1.0)), 0)
    fault, sample = _tick(dev, 1000, spring=math.nan)
    assert fault.code == FaultCode.SPRING_SENSOR_UNPLUGGED and dev.motor_current == 0.0
    assert math.isnan(sample.spring_m) and not sample.status & STATUS_SPRING_VALID
    dev2 = _configured(limit=2.0)
    dev2.receive(encode_message(MotorCommandMsg(1, 1, 1.0)), 0)
    assert [type(m) for m in _tick(dev2, 1000, current=2.5)] == [Sample]  # within 1.25×+0.1
    fault, _ = _tick(dev2, 2000, current=2.7)
    assert fault.code == FaultCode.OVER_CURRENT and fault.detail == 2700


def test_a_burst_of_bad_frames_latches_a_fault():
    dev = _configured()
    dev.receive(encode_message(MotorCommandMsg(1, 1, 1.0)), 0)
    good = bytearray(encode_message(MotorCommandMsg(2, 1, 1.0)))
    good[3] ^= 0x40
    out = _messages(dev.receive(bytes(good) * 9, 100))
    assert out == [] and dev.motor_current == pytest.approx(1.0)  # 9: below the burst
    out = _messages(dev.receive(bytes(good), 200))
    assert out == [Fault(200, FaultCode.BAD_FRAMES, 10)] and dev.motor_current == 0.0
    assert dev.rx_stats == {"frames": 2, "cobs_errors": 10, "crc_errors": 0,
                            "short_frames": 0, "overflows": 0, "unknown_types": 0,
                            "malformed": 0}


def test_first_fault_is_kept():
    dev = _configured()
    assert _messages(dev.fault(FaultCode.MOTOR_SEIZED, 3, 50)) == [
        Fault(50, FaultCode.MOTOR_SEIZED, 3)]
    assert dev.fault(FaultCode.WATCHDOG, 0, 60) == b""
    assert dev.fault_code == FaultCode.MOTOR_SEIZED


def test_malformed_and_unknown_messages_change_nothing():
    from nseca.link import encode_frame

    dev = _configured()
    dev.receive(encode_frame(MotorCommandMsg.TYPE, b"\x01\x02"), 0)  # short payload
    dev.receive(encode_frame(0x7F, b"\x01"), 0)
    assert dev.motor_current == 0.0 and dev.fault_code == 0
    stats = dev.rx_stats
    assert (stats["frames"], stats["malformed"], stats["unknown_types"]) == (3, 1, 1)


def test_the_board_keeps_which_sample_the_last_command_answers():
    """Protocol 1.1's MOTOR_COMMAND.sample_seq (the emulated rig starts a contraction's
    motion at that sample); a 1.0 host's 9-byte command leaves it 'not given'."""
    dev = _configured()
    assert dev.command_sample_seq == 0xFFFFFFFF
    dev.receive(encode_message(MotorCommandMsg(1, 1, 0.2, 41)), 100)
    assert dev.command_sample_seq == 41 and dev.motor_current == pytest.approx(0.2)
    from nseca.link import encode_frame

    dev.receive(encode_frame(MotorCommandMsg.TYPE, MotorCommandMsg(2, 1, 0.3).payload()[:9]),
                200)
    assert dev.command_sample_seq == 0xFFFFFFFF and dev.motor_current == pytest.approx(0.3)
