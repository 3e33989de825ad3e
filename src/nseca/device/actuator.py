"""The hardware :class:`~nseca.interface.Actuator`: the controller–actuator seam over the
device link (docs/architecture.md, "The controller–actuator seam"; docs/protocol.md).

``read()`` gives the board's latest SAMPLE as a :class:`~nseca.interface.SensorSample` (SI
units; the encoder counts as θ_m = 2π·counts/encoder_cpr; the device clock unwrapped from
its 32-bit µs counter, from the first sample on), ``command()`` sends a MOTOR_COMMAND,
``time()`` is the device clock of the latest sample. Nothing moves unless the actuator is
armed (:meth:`HardwareActuator.arm`, ``nseca run --arm``): until then every command is
sent as a release. As a context manager it connects (handshake) on entry and releases the
motor and closes the port on exit, whatever ended the block.
"""

from __future__ import annotations

import math
from typing import Any

from nseca.device.link import DeviceLink, LinkError
from nseca.interface import MotorCommand, SensorSample
from nseca.link import ClearFault, FaultCode, Sample, profile_hash
from nseca.link.messages import NO_SAMPLE_SEQ, STATUS_FAULT_LATCHED


class HardwareActuator:
    """A real (or emulated) NSECA behind ``link``, configured for ``profile`` (its hash
    and driver current limit go to the board in the handshake)."""

    def __init__(self, link: DeviceLink, profile: Any) -> None:
        self.link = link
        self.profile = profile
        self.armed = False
        self._cpr = int(profile.encoder.counts_per_rev)
        self._t0_us: int | None = None
        self._wraps = 0
        self._last_us = 0
        self.last_command = MotorCommand(0.0, False)
        self._answering = NO_SAMPLE_SEQ  # the SAMPLE the next command answers
        #: a fault an earlier run left latched was cleared at :meth:`connect`
        self.cleared_at_connect = False

    def connect(self, timeout: float = 1.0) -> None:
        """Handshake (HELLO, CONFIG with the profile's hash and current limit) and the
        first SAMPLE."""
        hello = self.link.handshake(profile_hash(self.profile),
                                    float(self.profile.driver.current_limit), timeout)
        if hello.encoder_cpr:
            self._cpr = int(hello.encoder_cpr)
        s = self.link.wait_for_sample(timeout)
        if s.status & STATUS_FAULT_LATCHED:
            # a fault latched before this connection (an earlier run's): the user starting
            # a new run acknowledges it; one that latches again (its cause is still
            # there) is refused
            for code in FaultCode:
                self.link.send(ClearFault(int(code)))
            self.link.pending.clear()
            s = self.link.wait_for_sample(timeout)
            s = self.link.wait_for_sample(timeout)
            if s.status & STATUS_FAULT_LATCHED:
                raise LinkError("the board keeps a fault latched after CLEAR_FAULT (its "
                                "cause is still there: a stuck or unplugged sensor, a "
                                "seized motor?)")
            self.cleared_at_connect = True

    def rebase(self) -> None:
        """Make the latest sample's device time t = 0 (a run's first tick: the compiled
        controllers index their reference tables by round(t/dt))."""
        s = self.link.latest
        if s is not None:
            self.rebase_at(s)

    def rebase_at(self, s: Sample) -> None:
        """Make ``s``'s device time t = 0."""
        self._t0_us, self._last_us, self._wraps = s.time_us, s.time_us, 0

    def arm(self) -> None:
        """Let commands move the motor (``nseca run --arm``)."""
        self.armed = True

    def __enter__(self) -> HardwareActuator:
        self.connect()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Release the motor and close the link."""
        self.armed = False
        self.link.close()

    def _device_time(self, s: Sample) -> float:
        if self._t0_us is None:
            self._t0_us = s.time_us
            self._last_us = s.time_us
        if s.time_us < self._last_us:
            self._wraps += 1
        self._last_us = s.time_us
        return (s.time_us + (self._wraps << 32) - self._t0_us) * 1e-6

    def read(self) -> SensorSample:
        """The latest SAMPLE (poll the link first: :meth:`DeviceLink.poll`)."""
        s = self.link.latest
        if s is None:
            return SensorSample(0.0, math.nan, 0.0, 0.0, math.nan)
        return self.sample_of(s)

    def sample_of(self, s: Sample) -> SensorSample:
        """A board's SAMPLE as the seam's :class:`SensorSample` (call in arrival order:
        the device clock is unwrapped as it goes); the next :meth:`command` answers it."""
        self._answering = s.seq
        return SensorSample(t=self._device_time(s), spring_deflection=float(s.spring_m),
                            motor_angle=2.0 * math.pi * s.encoder / self._cpr,
                            motor_current=float(s.current_a), tension=float(s.tension_n))

    def command(self, cmd: MotorCommand) -> None:
        """Send ``cmd`` (a release while not armed)."""
        enabled = bool(cmd.enabled) and self.armed
        self.last_command = MotorCommand(float(cmd.current) if enabled else 0.0, enabled)
        self.link.command(cmd.current, enabled, self._answering)

    def time(self) -> float:
        """Device time of the latest sample [s] since the first one."""
        s = self.link.latest
        return 0.0 if s is None else (s.time_us + (self._wraps << 32) - (self._t0_us or 0)
                                      ) * 1e-6
