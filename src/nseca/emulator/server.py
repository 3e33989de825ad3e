"""The device emulator: the simulated rig behind a pseudo-terminal, in real time, speaking
the board's side of the link through the board's own C state machine.

:class:`Emulator` opens a pty (the host opens its slave path like a USB CDC port), and
runs one loop on absolute deadlines of :func:`time.monotonic_ns` (docs/emulator.md,
"Timing"). Each control period k (1 ms):

- at the period start: the rig's sensor sample (:meth:`.Rig.sense`), the emulated board's
  own checks (a spring ADC that stopped converting, a locked rotor), then
  ``nl_device_tick`` (:meth:`nseca.link.native.Device.tick`: the watchdog, the unplugged
  sensor and over-current checks, FAULT frames and the ``SAMPLE``, docs/protocol.md,
  "Safety on the board") and the frames go out;
- at each of the n_sub plant-step boundaries (the period start included): the bytes the
  host sent are read (non-blocking) and fed to ``nl_device_receive`` (replies go out),
  then one RK4 substep is integrated with the driver at ``nl_device_motor_current``.

So a command is applied from the first plant-step boundary after it arrives (latency
quantized to h = dt/n_sub), or, with a fixed ``command_latency``, queued until that long
after the SAMPLE it answers (``MOTOR_COMMAND.sample_seq``). A fresh rig holds its static
start until the run's first armed command (:mod:`.rig`).

The device clock (``SAMPLE.time_us``, the times given to the C code) is the loop's
schedule — an ideal crystal: a late period delays frames, it does
not bend the board's time. A late loop catches up (periods run back to back); it never
skips one, so the plant's time and the board's stay equal.

Writes to the pty never block: frames the pty cannot take stay queued whole (at most
:data:`PENDING_CAP` bytes) and later ones are dropped whole and counted. Link faults pass
through :class:`.LinkInjector`, events through the loop (:mod:`nseca.emulator.faults`).
"""

from __future__ import annotations

import contextlib
import gc
import math
import os
import signal
import threading
import time
import tty
from collections import deque
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from nseca.actuator.kernels import Y
from nseca.actuator.plant import Plant
from nseca.actuator.stepper import MAX_LATENCY_PERIODS, check_latency, latency_steps
from nseca.emulator.faults import FaultPlan, LinkInjector
from nseca.emulator.rig import INITIAL_TENSION, Rig
from nseca.errors import ParameterError
from nseca.interface import SENSOR_CHANNELS
from nseca.link.messages import NO_SAMPLE_SEQ, STATUS_MOTOR_ENABLED, FaultCode
from nseca.link.native import Device
from nseca.pacing import normal_priority, reduce_timer_slack, request_realtime, sleep_until

#: ``HELLO.firmware_id`` of the emulator (ASCII "EMU1", little-endian on the wire).
FIRMWARE_ID = 0x31554D45
#: ``HELLO.name``.
FIRMWARE_NAME = "nseca-emulator"
#: The board's watchdog [ms] (docs/protocol.md, "Safety on the board").
WATCHDOG_MS = 20
#: Busy-wait before a period start [ns] (sleep until then; the SAMPLE's deadline).
SPIN_NS = 150_000
#: Busy-wait before the other plant-step boundaries [ns] (only the command latency rides
#: on them: a shorter spin keeps the emulator's CPU use down).
SUBSTEP_SPIN_NS = 40_000
#: Bytes the emulator keeps for a pty that does not take them (a board's TX FIFO); frames
#: beyond it are dropped whole and counted.
PENDING_CAP = 1024
#: The emulated board's stuck-ADC check: periods without a new spring conversion that
#: latch SPRING_SENSOR_STUCK.
STUCK_PERIODS = 3
#: The emulated driver's locked-rotor check: no encoder motion for this long [s] ...
SEIZE_TIME_S = 0.010
#: ... while |current reference| exceeds this fraction of the driver's limit.
SEIZE_CURRENT_FRACTION = 0.25
#: The encoder's plausibility check: a change of speed within one period larger than
#: this factor times the largest the rotor's inertia allows (peak motor torque plus the
#: tension sensor's full range at the wheel) latches MOTOR_SEIZED (detail: the change
#: in counts per period).
DECEL_MARGIN = 1.5
#: Lateness histogram: 1 µs bins up to this many µs (later ones in the last bin; the
#: maximum is kept exactly).
_LATE_BINS = 200_000
C = SENSOR_CHANNELS.index

#: Columns of the ``--log`` CSV (one row per control period).
LOG_COLUMNS = ("time_us", "run", "tick", "late_us", "theta_m", "omega_m", "current",
               "drv_int", "xi", "spring_true", "tension_true", "spring_m", "encoder",
               "current_m", "tension_m", "iref", "enabled", "fault")


@dataclass
class Timing:
    """The emulator's own timing: lateness of each period start against its deadline."""

    period_s: float
    hist: np.ndarray = field(default_factory=lambda: np.zeros(_LATE_BINS + 1, np.int64))
    max_ns: int = 0
    late_periods: int = 0  #: periods started more than one period late
    realtime: bool = False  #: the loop ran under SCHED_FIFO

    def add(self, late_ns: int, period_ns: int) -> None:
        us = late_ns // 1000
        self.hist[us if us < _LATE_BINS else _LATE_BINS] += 1
        if late_ns > self.max_ns:
            self.max_ns = late_ns
        if late_ns > period_ns:
            self.late_periods += 1

    def percentile(self, q: float) -> float:
        """Nearest-rank ``q``-th percentile of the lateness [s] (µs resolution)."""
        n = int(self.hist.sum())
        if n == 0:
            return math.nan
        rank = max(1, math.ceil(n * q / 100.0))
        us = int(np.searchsorted(np.cumsum(self.hist), rank))
        return min(us * 1e-6, self.max_ns * 1e-9) if us >= _LATE_BINS else us * 1e-6

    def to_dict(self) -> dict[str, Any]:
        return {"period_s": self.period_s, "periods": int(self.hist.sum()),
                "p50_late_s": self.percentile(50), "p99_late_s": self.percentile(99),
                "max_late_s": self.max_ns * 1e-9, "late_periods": self.late_periods,
                "realtime": self.realtime}


@dataclass
class EmulatorStats:
    """What an emulator run did (``nseca emulate --json``)."""

    pty: str = ""
    stopped: str = ""
    periods: int = 0
    runs: int = 0
    frames_sent: int = 0
    bytes_sent: int = 0
    frames_dropped: int = 0
    bytes_dropped: int = 0
    faults: list[dict[str, Any]] = field(default_factory=list)
    events: list[dict[str, Any]] = field(default_factory=list)
    run_starts_us: list[int] = field(default_factory=list)
    timing: Timing | None = None
    rx: dict[str, int] = field(default_factory=dict)
    injected: dict[str, int] = field(default_factory=dict)
    plan: dict[str, Any] = field(default_factory=dict)
    #: armed motor commands by the plant step at which they took effect, counted from
    #: the SAMPLE they answer (index j: from j·h after it; the last bin,
    #: (MAX_LATENCY_PERIODS + 1)·n_sub: that many periods or more)
    command_steps: list[int] = field(default_factory=list)
    plant_step_s: float = math.nan

    def command_latency(self) -> float:
        """The median latency [s] from a SAMPLE to the driver applying the command that
        answers it, in whole plant steps (what ``mcu.command_latency`` gives a simulation
        of this link); NaN before any armed command."""
        c = np.asarray(self.command_steps, dtype=float)
        if not c.sum():
            return math.nan
        j = int(np.searchsorted(np.cumsum(c), 0.5 * c.sum()))
        return j * self.plant_step_s

    def to_dict(self) -> dict[str, Any]:
        return {"pty": self.pty, "stopped": self.stopped, "periods": self.periods,
                "ticks": self.periods, "runs": self.runs, "frames_sent": self.frames_sent,
                "bytes_sent": self.bytes_sent, "frames_dropped": self.frames_dropped,
                "bytes_dropped": self.bytes_dropped, "faults_latched": len(self.faults),
                "faults": self.faults, "events": self.events,
                "run_starts_us": self.run_starts_us,
                "timing": self.timing.to_dict() if self.timing else None,
                "rx": self.rx, "injected": self.injected, "plan": self.plan,
                "command_steps": self.command_steps,
                "command_latency_s": self.command_latency()}


class _Log:
    """The emulator's true state per period, in preallocated chunks."""

    CHUNK = 65_536

    def __init__(self) -> None:
        self.chunks: list[np.ndarray] = []
        self.n = 0

    def row(self) -> np.ndarray:
        i = self.n % self.CHUNK
        if i == 0:
            self.chunks.append(np.empty((self.CHUNK, len(LOG_COLUMNS))))
        self.n += 1
        return self.chunks[-1][i]

    def array(self) -> np.ndarray:
        if not self.chunks:
            return np.empty((0, len(LOG_COLUMNS)))
        return np.concatenate(self.chunks)[: self.n]


class Emulator:
    """The board and its rig behind a pty (module docstring).

    ``plant`` is the true plant — its cable end fixed, or moved by its load (a
    :class:`~nseca.actuator.PrescribedEnd`: the motion starts with each run's first armed
    motor command, and every SAMPLE carries the end's position); a fresh :class:`.Rig` at rest at
    ``initial_tension`` [N] starts at power-up and on every ``HELLO_REQUEST`` (a new run;
    a real rig keeps its state). ``current_limit_a`` is the driver's own limit (the
    ``CONFIG`` may only lower it), ``encoder_cpr`` and ``sample_rate_hz`` go into the
    ``HELLO``. ``faults`` is the plan of injected faults, ``seed`` the sensor noise's.
    ``command_latency`` [s]: a motor command takes effect no earlier than this after the
    SAMPLE it answers (``MOTOR_COMMAND.sample_seq``; queued until the plant step at or
    after it; a later one applies as it comes; at most 5 control periods) — a board that
    applies commands at a fixed delay, so that a simulation with the same
    ``mcu.command_latency`` sees the same plant (0: as they come).
    ``EmulatorStats.command_steps`` counts when they took effect.
    """

    def __init__(self, plant: Plant, *, faults: FaultPlan | None = None,
                 initial_tension: float = INITIAL_TENSION, seed: int = 0,
                 current_limit_a: float | None = None, encoder_cpr: int | None = None,
                 sample_rate_hz: int | None = None, watchdog_ms: int = WATCHDOG_MS,
                 duration_hint: float = 60.0, log: bool = False,
                 command_latency: float = 0.0) -> None:
        prof = plant.profile
        self.plant = plant
        self.command_latency = float(command_latency)
        self.plan = faults or FaultPlan()
        self.initial_tension = float(initial_tension)
        self.seed = int(seed)
        self.duration_hint = float(duration_hint)
        self.current_limit_a = float(prof.driver.current_limit if current_limit_a is None
                                     else current_limit_a)
        self.encoder_cpr = int(prof.encoder.counts_per_rev if encoder_cpr is None
                               else encoder_cpr)
        self.sample_rate_hz = round(prof.mcu.control_rate if sample_rate_hz is None
                                    else sample_rate_hz)
        self.watchdog_ms = int(watchdog_ms)
        self.rig = self._new_rig()  # checks initial_tension before any pty is opened
        check_latency(self.command_latency, self.rig.dt, "command_latency")
        if abs(self.rig.dt * self.sample_rate_hz - 1.0) > 1e-9:
            raise ParameterError("sample_rate_hz", self.sample_rate_hz,
                                 f"1/{self.rig.dt:g} s (the plant's control period)")
        self._warm_up()
        self.device = Device(firmware_id=FIRMWARE_ID, encoder_cpr=self.encoder_cpr,
                             sample_rate_hz=self.sample_rate_hz, watchdog_ms=self.watchdog_ms,
                             name=FIRMWARE_NAME, current_limit_a=self.current_limit_a)
        self.injector = LinkInjector(self.plan)
        self.stats = EmulatorStats(plan=self.plan.to_dict())
        self._log = _Log() if log else None
        self.master = -1
        self.slave = -1
        self.path = ""
        self._pending = bytearray()
        self._stop: str | None = None
        self._seq = -1  # the seq of the latest SAMPLE (the C device counts alike)

    # ---- set-up -------------------------------------------------------------------------
    def _new_rig(self) -> Rig:
        return Rig(self.plant, initial_tension=self.initial_tension, seed=self.seed,
                   duration_hint=self.duration_hint)

    def _warm_up(self) -> None:
        """Load the compiled kernels before the clock starts (a throw-away rig)."""
        rig = Rig(self.plant, initial_tension=self.initial_tension, seed=self.seed,
                  duration_hint=0.01)
        rig.sense()
        rig.start_motion()
        rig.integrate_substep(0, rig.actuate(0.0, True), True)

    def open(self) -> str:
        """Open the pty: the slave raw (the emulator keeps it open, so the pty survives a
        host that closes and reopens it), the master non-blocking. Returns the slave's
        path, the port the host opens."""
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)
        os.set_blocking(self.master, False)
        self.path = os.ttyname(self.slave)
        self.stats.pty = self.path
        return self.path

    def close(self) -> None:
        """Close the pty (the host's reads then fail: the port vanished)."""
        for fd in (self.master, self.slave):
            if fd >= 0:
                with contextlib.suppress(OSError):
                    os.close(fd)
        self.master = self.slave = -1

    def stop(self, reason: str = "stopped") -> None:
        """Ask the loop to end after the current period (thread- and signal-safe)."""
        self._stop = reason

    # ---- output -------------------------------------------------------------------------
    def _flush(self, now_s: float) -> None:
        """Write what is due to the pty without blocking. Bytes it does not take stay
        queued; beyond :data:`PENDING_CAP` the newest whole frames are dropped (a frame
        already begun is always finished, so the host never sees a torn frame)."""
        data = self.injector.due(now_s)
        pending = self._pending
        st = self.stats
        if data:
            pending += data
        if not pending:
            return
        if self.master >= 0:
            try:
                n = os.write(self.master, pending)
            except BlockingIOError:
                n = 0
            except OSError:  # the pty is gone
                n = 0
                st.bytes_dropped += len(pending)
                st.frames_dropped += pending.count(0)
                pending.clear()
            if n:
                st.bytes_sent += n
                st.frames_sent += pending.count(0, 0, n)
                del pending[:n]
        if len(pending) > PENDING_CAP:
            cut = pending.rfind(0, 0, PENDING_CAP) + 1 or pending.find(0) + 1
            st.frames_dropped += pending.count(0, cut)
            st.bytes_dropped += len(pending) - cut
            del pending[cut:]

    # ---- the loop -----------------------------------------------------------------------
    def run(self, duration: float | None = None, *, realtime: bool = True) -> EmulatorStats:
        """Serve until ``duration`` real seconds have passed (None: until :meth:`stop`, a
        SIGTERM or Ctrl-C); ``stats.stopped`` says why it ended. The pty stays open
        (:meth:`close`), except after a ``disconnect`` event. ``realtime``: run the loop
        under ``SCHED_FIFO`` where the OS allows it (:func:`request_realtime`)."""
        if self.master < 0:
            self.open()
        reduce_timer_slack()
        gc.collect()
        gc.freeze()  # the collector no longer walks the libraries' objects in the loop
        fifo = request_realtime() if realtime else False
        handlers = {}
        if threading.current_thread() is threading.main_thread():
            for sig, why in ((signal.SIGTERM, "signal"), (signal.SIGINT, "interrupt")):
                handlers[sig] = signal.signal(sig, lambda *_a, w=why: self.stop(w))
        try:
            self._loop(duration)
        finally:
            if fifo:
                normal_priority()
            gc.unfreeze()
            for sig, h in handlers.items():
                signal.signal(sig, h)
        if self.stats.timing is not None:
            self.stats.timing.realtime = fifo
        st = self.stats
        st.rx = self.device.rx_stats
        st.injected = dict(vars(self.injector.counts))
        st.runs = self.device.hello_requests
        return st

    def _loop(self, duration: float | None) -> None:
        dev, rig, st = self.device, self.rig, self.stats
        n_sub = rig.n_sub
        dt_ns = round(rig.dt * 1e9)
        sub_ns = [j * dt_ns // n_sub for j in range(n_sub)]
        st.timing = timing = Timing(rig.dt)
        st.plant_step_s = rig.h
        st.command_steps = steps = [0] * ((MAX_LATENCY_PERIODS + 1) * n_sub + 1)
        last_cmd = dev.command_seq
        # a command takes effect no earlier than this many plant steps after its sample
        min_steps = latency_steps(self.command_latency, rig.h)
        # commands waiting for their phase: (plant step of effect, current ref, enabled)
        queue: deque[tuple[int, float, bool]] = deque()
        applied = False  # whether the driver is enabled (as applied)
        limit = self.current_limit_a
        seize_i = SEIZE_CURRENT_FRACTION * limit
        seize_periods = max(1, math.ceil(SEIZE_TIME_S / rig.dt - 1e-9))
        # the encoder's plausibility check: no rotor changes speed faster than its peak
        # torque and the largest load (the tension sensor's range at the wheel) allow
        prof = rig.stepper.plant.profile
        tau_max = (prof.motor.torque_constant * limit
                   + prof.tension_sensor.range * prof.wheel.radius / prof.reducer.ratio)
        max_counts_change = (DECEL_MARGIN * tau_max / prof.motor_inertia_total * rig.dt
                             * rig.dt * prof.encoder.counts_per_rev / (2 * math.pi))
        last_delta: int | None = None
        events = list(self.plan.events)
        pending_events: list = []
        hellos = dev.hello_requests
        run_k: int | None = None  # device period at which the current run began
        reset = False
        stuck: float | None = None  # the frozen spring reading
        missed = 0
        unplugged = False
        last_spring = math.nan
        last_enc: int | None = None
        stall = 0
        fault = 0
        master = self.master
        log = self._log
        read = os.read
        t0 = time.monotonic_ns() + 1_000_000
        end = None if duration is None else t0 + round(duration * 1e9)
        k = 0
        iref = 0.0
        enabled = False
        while True:
            base = t0 + k * dt_ns
            dev_base_ns = k * dt_ns
            for j in range(n_sub):
                deadline = base + sub_ns[j]
                now = sleep_until(deadline, SPIN_NS if j == 0 else SUBSTEP_SPIN_NS)
                dev_ns = dev_base_ns + sub_ns[j]
                dev_us = dev_ns // 1000
                dev_s = dev_ns * 1e-9
                if j == 0:
                    if reset:  # a new run: a fresh rig at rest, the events re-armed
                        reset = False
                        self.rig = rig = self._new_rig()
                        run_k = k
                        st.run_starts_us.append(dev_us)
                        pending_events = list(events)
                        stuck, missed, unplugged, last_enc, stall = None, 0, False, None, 0
                        last_delta = None
                    t_run = None if run_k is None else (k - run_k) * rig.dt
                    while pending_events and t_run is not None and \
                            pending_events[0].t <= t_run + 1e-9:
                        ev = pending_events.pop(0)
                        st.events.append({"kind": ev.kind, "t": ev.t, "time_us": dev_us})
                        if ev.kind == "disconnect":
                            self._flush(dev_s)
                            self.close()
                            st.stopped = "disconnect"
                            st.periods = k
                            return
                        if ev.kind == "stuck-sensor":
                            stuck = last_spring
                        elif ev.kind == "unplug-sensor":
                            unplugged = True
                        elif ev.kind == "seize-motor":
                            rig.seize()
                    timing.add(now - deadline, dt_ns)
                    spring, enc, cur, tension = rig.sense()
                    if unplugged:
                        spring = math.nan
                    elif stuck is not None:  # the ADC stopped converting
                        spring = stuck
                        missed += 1
                        if missed >= STUCK_PERIODS:  # re-latches after a CLEAR_FAULT
                            self.injector.send(dev.fault(FaultCode.SPRING_SENSOR_STUCK,
                                                         missed, dev_us), dev_s, t_run)
                    last_spring = spring
                    # the encoder's plausibility check (a rotor that stops dead)
                    delta = None if last_enc is None else enc - last_enc
                    if (delta is not None and last_delta is not None
                            and abs(delta - last_delta) > max_counts_change):
                        self.injector.send(dev.fault(FaultCode.MOTOR_SEIZED,
                                                     abs(delta - last_delta), dev_us),
                                           dev_s, t_run)
                    last_delta = delta
                    # the driver's locked-rotor check
                    if enc != last_enc:
                        stall = 0
                    elif abs(dev.motor_current) > seize_i:
                        stall += 1
                        if stall >= seize_periods:
                            self.injector.send(dev.fault(FaultCode.MOTOR_SEIZED,
                                                         stall * dt_ns // 1000, dev_us),
                                               dev_s, t_run)
                    else:
                        stall = 0
                    last_enc = enc
                    self.injector.send(dev.tick(dev_us, spring, enc, cur, tension,
                                                rig.end_position()), dev_s, t_run)
                    self._seq = (self._seq + 1) & 0xFFFFFFFF  # this SAMPLE's seq
                    code = dev.fault_code
                    if code != fault:
                        if code:
                            st.faults.append({"time_us": dev_us, "code": code,
                                              "name": FaultCode(code).name})
                        fault = code
                    if log is not None:
                        self._log_row(log, dev_us, k, run_k, now - deadline, rig,
                                      (spring, enc, cur, tension), iref, enabled, code)
                else:
                    t_run = None if run_k is None else (k - run_k) * rig.dt
                try:
                    data = read(master, 4096)
                except BlockingIOError:
                    data = b""
                except OSError:  # pragma: no cover - the slave is ours: not expected
                    data = b""
                if data:
                    self.injector.send(dev.receive(data, dev_us), dev_s, t_run)
                    cmd_seq = dev.command_seq
                    if cmd_seq != last_cmd and dev.status & STATUS_MOTOR_ENABLED:
                        age = self._command_age(dev.command_sample_seq, j, n_sub)
                        if min_steps:  # takes effect min_steps after its sample, or now
                            queue.append((k * n_sub + j + max(0, min_steps - age),
                                          rig.actuate(dev.motor_current, True), True))
                        steps[min(max(age, min_steps), len(steps) - 1)] += 1
                    last_cmd = cmd_seq
                    if dev.hello_requests != hellos:
                        hellos = dev.hello_requests
                        reset = True
                    code = dev.fault_code
                    if code != fault:
                        if code:
                            st.faults.append({"time_us": dev_us, "code": code,
                                              "name": FaultCode(code).name})
                        fault = code
                self._flush(dev_s)
                enabled = bool(dev.status & STATUS_MOTOR_ENABLED)
                if enabled and run_k is not None and not rig.motion_started:
                    # a moving end starts at the sample the run's first command answers
                    # (MOTOR_COMMAND.sample_seq, protocol 1.1; the device's sample seq
                    # is its period count), else now
                    lag = self._sample_lag(dev.command_sample_seq)
                    rig.start_motion(None if lag is None else rig.k - lag)
                    # until the command takes effect the driver holds the static start
                    # (its holding current), as the simulation's held reference does
                    iref, applied = float(rig.state[Y.current]), True
                if not enabled or not min_steps:  # as it comes (a release: at once)
                    iref = rig.actuate(dev.motor_current, enabled)
                    applied = enabled
                    queue.clear()
                else:
                    while queue and queue[0][0] <= k * n_sub + j:
                        _, iref, applied = queue.popleft()
                rig.integrate_substep(j, iref, applied)
            rig.end_period()
            k += 1
            if self._stop is not None:
                st.stopped = self._stop
                break
            if end is not None and now >= end:
                st.stopped = "duration"
                break
        st.periods = k

    def _log_row(self, log: _Log, dev_us: int, k: int, run_k: int | None, late_ns: int,
                 rig: Rig, meas: tuple[float, int, float, float], iref: float,
                 enabled: bool, code: int) -> None:
        y = rig.state
        true = rig.true_readings()
        r = log.row()
        r[:] = (dev_us, self.device.hello_requests if run_k is not None else 0, rig.k,
                late_ns * 1e-3, y[Y.theta], y[Y.omega], y[Y.current], y[Y.drv_int], y[Y.xi],
                true[C.spring_deflection], true[C.tension], meas[0],
                meas[1], meas[2], meas[3], iref, 1.0 if enabled else 0.0, code)

    def _sample_lag(self, answered: int) -> int | None:
        """Periods since the SAMPLE ``answered`` (MOTOR_COMMAND.sample_seq, modulo 2³²);
        None when not given (a 1.0 host) or not one of the last MAX_LATENCY_PERIODS."""
        if answered == NO_SAMPLE_SEQ:
            return None
        lag = (self._seq - answered) & 0xFFFFFFFF
        return lag if lag <= MAX_LATENCY_PERIODS else None

    def _command_age(self, answered: int, j: int, n_sub: int) -> int:
        """A command's age [plant steps] at step ``j`` since the SAMPLE it answers; for a
        1.0 host's (no sample_seq): this period's SAMPLE, or the previous one for a read
        right after a SAMPLE went out (j = 0)."""
        lag = self._sample_lag(answered)
        if lag is None:
            return j if j else n_sub
        return lag * n_sub + j

    def log_array(self) -> np.ndarray:
        """The per-period log (columns :data:`LOG_COLUMNS`; empty without ``log=True``)."""
        return self._log.array() if self._log is not None else np.empty((0, len(LOG_COLUMNS)))
