"""The soft real-time host loop: a controller against a real (or emulated) actuator at the
control rate, with lossless logging and the safe state on every failure.

:func:`run_realtime` is the hardware twin of :func:`nseca.sim.engine.simulate`: the same
:class:`~nseca.interface.Controller` (the compiled kernels run through their Python
``step``, the same function the compiled loop calls), one controller step per board
sample, in order, and a :class:`~nseca.sim.runlog.RunLog` with the columns the
experiments' metrics read (row k: the sample of device time k·period). The board's
clock is the master: its k-th sample is expected at ``anchor + k·period`` on the host's
monotonic clock (``anchor``: the first sample's arrival, following a drifting board
clock), and tick k's deadline is ``phase_s`` (300 µs) later. Per tick:

1. sleep until the deadline, then spin (:mod:`nseca.pacing`); how late the loop woke is
   the tick's **jitter** (the loop's own timing);
2. read what the link holds (every SAMPLE goes to the sample log first); if the sample
   is not there yet, sleep on the port (``select``: a spinning real-time thread could
   starve the kernel worker that delivers a pty's or a USB port's bytes) until it comes;
   how late it was handled after its deadline is its **sample latency**;
3. the safety checks (:class:`RealtimeSafety`): a FAULT from the board, no sample for
   ``link_timeout_s`` (link lost), a burst of bad frames, a sample handled more than
   ``max_lag_s`` late or too many missed deadlines in the last second, the port
   vanished, Ctrl-C — each ends the run in the safe state (motor released, the log
   closed) with its reason;
4. the controller's step on each new sample in order and its MOTOR_COMMAND (which
   names the sample it answers); a lost sample leaves its row holding the previous one
   (``stale_ticks``). Before the clock runs, a compiled controller is stepped once (its
   kernels loaded), and the controller is reset on the sample before tick 0's (the rig
   at rest: the same state), so that the reset's cost (0.1–0.8 ms) does not delay the
   run's first command;
5. a deadline is missed when the command leaves after the next tick's deadline.

The **sample log** (``samples.csv``) gets every SAMPLE the link decoded, with its
sequence number, device time, host arrival time and values, as it arrives: flushed every
``flush_s`` and fsynced every second, so a crash loses at most the last second. It is
written in place as the run goes (the one exception to nseca's whole-or-nothing
outputs: a log must survive a crash) into a folder claimed by the output guard.
"""

from __future__ import annotations

import contextlib
import gc
import math
import os
import signal
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from nseca.actuator.kernels import Y
from nseca.errors import NsecaError, ParameterError
from nseca.interface import COMMAND, MotorCommand
from nseca.link.messages import STATUS_FAULT_LATCHED
from nseca.pacing import (
    normal_priority,
    percentile,
    reduce_timer_slack,
    request_realtime,
    sleep_until,
)
from nseca.sim.engine import _diag_names, _end_spec
from nseca.sim.runlog import RunLog

SAMPLE_COLUMNS = ("host_time_s", "seq", "device_time_us", "spring_m", "encoder",
                  "current_a", "tension_n", "command_seq", "status", "end_m")

FAULT_NAMES = {1: "watchdog", 2: "spring sensor stuck", 3: "spring sensor unplugged",
               4: "motor seized", 5: "over-current", 6: "bad frames at the board"}


@dataclass(frozen=True)
class RealtimeSafety:
    """When the host loop gives up and releases the motor.

    Attributes
    ----------
    link_timeout_s:
        no new SAMPLE for this long → "link lost" (12 ms: twelve samples; the board's own
        watchdog releases the motor 20 ms after the last command in any case).
    bad_frame_burst:
        this many bad frames (CRC, COBS, overflow) within ``bad_frame_window_s`` → "bad
        frames".
    max_lag_s:
        a tick that starts this late after its deadline → "missed deadlines" (the loop
        catches up on shorter stalls: late ticks run back to back on the newest sample).
    max_missed_per_s:
        more missed deadlines than this within the last second → "missed deadlines".
    """

    link_timeout_s: float = 0.012
    bad_frame_burst: int = 10
    bad_frame_window_s: float = 0.1
    max_lag_s: float = 0.010
    max_missed_per_s: int = 50

    def __post_init__(self) -> None:
        for name in ("link_timeout_s", "bad_frame_window_s", "max_lag_s"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ParameterError(name, v, "a finite time > 0 s", owner="RealtimeSafety")
        for name in ("bad_frame_burst", "max_missed_per_s"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ParameterError(name, v, "an integer ≥ 1", owner="RealtimeSafety")


@dataclass
class LoopStats:
    """The loop's timing (``nseca run --json``'s ``loop``)."""

    period_s: float
    ticks: int = 0
    p50_jitter_s: float = math.nan
    p99_jitter_s: float = math.nan
    max_jitter_s: float = math.nan
    missed_deadlines: int = 0
    #: control periods whose sample never came (lost on the link): no controller step
    stale_ticks: int = 0
    #: how late each sample was handled after its deadline (the board's and the link's
    #: delays, and the loop's): p99 and max [s]
    p99_sample_latency_s: float = math.nan
    max_sample_latency_s: float = math.nan
    loop_compute_p99_s: float = math.nan
    realtime_priority: bool = False

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


@dataclass
class RealtimeResult:
    """A hardware run: its log (:class:`RunLog`, the columns of ``simulate`` that a board
    measures, plus ``dev_seq``, ``dev_time``, ``jitter``), the link's and the loop's
    statistics, and why it stopped (None: it ran its whole duration)."""

    log: RunLog
    link: dict[str, Any]
    loop: LoopStats
    stop_reason: str | None = None
    stop_device_time_s: float | None = None
    events: list[str] = field(default_factory=list)
    #: the device clock [µs] of the run's first tick (its t = 0)
    t0_device_us: int | None = None
    #: host seconds from the newest sample's arrival to the safe state (a stop's latency
    #: on the host: how long the link was silent or broken before the motor was released)
    stop_after_last_sample_s: float | None = None

    @property
    def safe_stop(self) -> bool:
        return self.stop_reason is not None


class SampleLog:
    """Every SAMPLE as it arrives, to ``path`` (CSV with a ``#`` header): flushed every
    ``flush_s`` by the loop, fsynced every second by the log's own thread."""

    def __init__(self, path: str | os.PathLike[str], meta: dict[str, Any],
                 flush_s: float = 0.1) -> None:
        import json

        self.path = Path(path)
        self._f = open(self.path, "w", encoding="utf-8", newline="\n")  # noqa: SIM115
        for k, v in meta.items():
            self._f.write(f"# {k}: {json.dumps(v, default=str)}\n")
        self._f.write(",".join(SAMPLE_COLUMNS) + "\n")
        self._flush_s = flush_s
        self._last_flush = time.monotonic()
        self.rows = 0
        self._fd = self._f.fileno()
        self._closing = threading.Event()
        self._syncer = threading.Thread(target=self._sync_loop, name="nseca-log-fsync",
                                        daemon=True)
        self._syncer.start()

    def write(self, s: Any, host_time: float) -> None:
        self._f.write(f"{host_time!r},{s.seq},{s.time_us},{s.spring_m!r},{s.encoder},"
                      f"{s.current_a!r},{s.tension_n!r},{s.command_seq},{s.status},"
                      f"{s.end_m!r}\n")
        self.rows += 1

    def tick(self, now: float) -> None:
        """Flush on schedule (called once per loop tick: a write into the page cache).
        The fsync runs in the log's own thread every second (:meth:`_sync_loop`): it can
        take tens of ms when the disk is busy, which no control period may wait for."""
        if now - self._last_flush >= self._flush_s:
            self._f.flush()
            self._last_flush = now

    def _sync_loop(self) -> None:
        while not self._closing.wait(1.0):
            with contextlib.suppress(OSError, ValueError):
                os.fsync(self._fd)

    def event(self, text: str) -> None:
        self._f.write(f"# event: {text}\n")

    def close(self) -> None:
        self._closing.set()
        self._syncer.join()
        if not self._f.closed:
            self._f.flush()
            os.fsync(self._f.fileno())
            self._f.close()


class _Interrupt:
    """Ctrl-C turned into a flag the loop checks each tick (main thread only)."""

    def __init__(self) -> None:
        self.hit = False
        self._old: Any = None

    def __enter__(self) -> _Interrupt:
        try:
            self._old = signal.signal(signal.SIGINT, self._handler)
        except ValueError:  # not the main thread: Ctrl-C is the caller's business
            self._old = None
        return self

    def _handler(self, *_: object) -> None:
        self.hit = True

    def __exit__(self, *exc: object) -> None:
        if self._old is not None:
            signal.signal(signal.SIGINT, self._old)


def _diag_getter(controller: Any) -> tuple[tuple[str, ...], Callable[[], Any] | None]:
    names = _diag_names(controller)  # the engine's: the same ctrl_<name> columns
    out = getattr(controller, "out", None)
    if out is not None and names:
        return names, lambda: out[COMMAND.size:COMMAND.size + len(names)]
    get = getattr(controller, "last_diagnostics", None)
    return (names, get) if get is not None and names else ((), None)


def run_realtime(actuator: Any, controller: Any, duration: float, *, period: float,
                 log_dir: str | os.PathLike[str] | None = None,
                 safety: RealtimeSafety | None = None, realtime: bool = True,
                 phase_s: float = 300e-6, meta: dict[str, Any] | None = None,
                 progress: Callable[[float], None] | None = None) -> RealtimeResult:
    """Run ``controller`` on ``actuator`` (a connected
    :class:`~nseca.device.HardwareActuator`) for ``duration`` s of device time at
    ``period`` s per sample (module docstring); each tick's deadline ``phase_s`` after
    its sample's expected arrival. ``log_dir``: where ``samples.csv`` goes
    (None: no sample log). ``realtime``: ask for ``SCHED_FIFO``
    (:func:`nseca.pacing.request_realtime`). ``progress(t)`` is called about every 0.5 s
    of run time. A compiled controller that names an end output
    (:meth:`~nseca.control.pid.CompiledController.end_spec`: a rig script) ends the run
    that many ticks after it, as in the simulation.
    """
    if not (isinstance(duration, (int, float)) and math.isfinite(duration) and duration > 0):
        raise ParameterError("duration", duration, "a finite time > 0 s")
    if not (isinstance(period, (int, float)) and math.isfinite(period) and period > 0):
        raise ParameterError("period", period, "a finite time > 0 s")
    safety = RealtimeSafety() if safety is None else safety
    link = actuator.link
    n_ticks = round(duration / period)
    names, get_diag = _diag_getter(controller)
    # a compiled controller may end its run (CompiledController.end_spec: a rig script
    # ends SCRIPT_TAIL after its last segment), as the simulation's loop ends it
    end_out, end_delay = _end_spec(controller)
    end_col = 11 + int(end_out) - COMMAND.size if end_out >= 0 and get_diag else -1
    end_k = -1
    rows = np.full((n_ticks + 1, 11 + len(names)), np.nan)
    jitter = np.zeros(n_ticks + 1)
    wake = np.full(n_ticks + 1, np.nan)  # NaN: a tick that did not sleep (catch-up)
    compute = np.zeros(n_ticks + 1)
    samples_log = None
    if log_dir is not None:
        samples_log = SampleLog(Path(log_dir) / "samples.csv",
                                {"nseca-samples": 1, **(meta or {})})
        link.on_sample = samples_log.write
    stats = LoopStats(period_s=period)
    events: list[str] = []
    stop: str | None = None
    stop_t: float | None = None
    k_done = -1
    t0_us: int | None = None
    stop_lag: float | None = None
    before: dict[str, Any] = _counters(link.stats.to_dict())
    gc.collect()
    gc.freeze()  # the collector does not walk the libraries' objects during the loop
    gc_was = gc.isenabled()
    gc.disable()  # no collection pause inside a period; collected after the run
    # other Python threads of the process (a GUI, a client library's event loop) hold
    # the GIL up to the switch interval (5 ms by default): hand it over within 50 µs
    switch = sys.getswitchinterval()
    sys.setswitchinterval(5e-5)
    prio = request_realtime() if realtime else False
    stats.realtime_priority = prio
    reduce_timer_slack()
    period_ns = round(period * 1e9)
    phase_ns = round(phase_s * 1e9)
    intr = _Interrupt().__enter__()  # left after the cleanup: a second Ctrl-C waits
    try:
        link.wait_for_sample(1.0)
        if hasattr(controller, "kernel"):  # load (or compile) the kernels before t0
            warm = actuator.read()
            controller.reset(warm)
            controller.step(warm)
        while link.poll():  # the backlog of the warm-up, decoded before the clock runs
            pass
        link.pending.clear()
        # the controller starts from the state at rest: reset on the newest sample before
        # the clock runs (a reset costs 0.1–0.8 ms; on tick 0 it made the run's first
        # command a period late, which a latency-sensitive controller carries on)
        link.wait_for_sample(1.0)
        while link.poll():
            pass
        actuator.rebase_at(link.pending[-1][0])
        controller.reset(actuator.sample_of(link.pending[-1][0]))
        link.pending.clear()
        link.wait_for_sample(1.0)
        while link.poll():  # a burst (the board catching up): start on its newest
            pass
        first = link.pending[-1][0]
        link.pending.clear()
        before = _counters(link.stats.to_dict())
        before["samples"] -= 1  # the first one is the run's
        t0_us = first.time_us
        actuator.rebase_at(first)
        # host time (ns) of device time 0: the earliest arrival seen, tracking drift
        anchor = time.monotonic_ns()
        missed_at: list[int] = []
        ticks_per_s = max(1, round(1.0 / period))
        next_progress = 0.5
        k = 0
        todo: list[tuple[Any, float]] = [(first, anchor * 1e-9)]
        while k <= n_ticks:
            if not todo:
                # the tick's deadline: phase_s after the sample's expected arrival;
                # sleep, then spin (the sample is normally there by then)
                expected = anchor + (k * period_ns)
                deadline = expected + phase_ns
                woke = sleep_until(deadline)
                wake[k] = (woke - deadline) * 1e-9
                give_up = expected + round(safety.link_timeout_s * 1e9)
                reason = None
                try:
                    link.poll()
                except Exception as exc:  # LinkError: the port vanished
                    reason = f"link lost: {exc}"
                if len(link.pending) > 1:  # behind the board (its clock runs fast)
                    anchor -= period_ns // 100
                # not there yet: sleep on the port until it comes (select: the thread
                # gives its core back to the kernel worker that delivers the bytes)
                while reason is None and not link.pending:
                    link.wait_readable((give_up - time.monotonic_ns()) * 1e-9)
                    try:
                        link.poll()
                    except Exception as exc:  # LinkError: the port vanished
                        reason = f"link lost: {exc}"
                        break
                    if link.pending or link.new_faults or intr.hit or _bad_burst(link,
                                                                                safety):
                        break
                    if time.monotonic_ns() > give_up:
                        silent = time.monotonic() - link.latest_at
                        reason = (f"link lost: no sample for {1e3 * silent:.1f} ms "
                                  f"(limit {1e3 * safety.link_timeout_s:g} ms)")
                        break
                reason = reason or _safety_reason(link, intr, safety)
                if reason is not None:
                    stop, stop_t = reason, actuator.time()
                    break
                todo = list(link.pending)
                link.pending.clear()
            s, _arrived = todo.pop(0)
            if s.status & STATUS_FAULT_LATCHED:  # its FAULT frame may have been lost
                stop = reason_of_latched(link)
                stop_t = actuator.time()
                break
            sample = actuator.sample_of(s)
            kk = round(sample.t / period)
            if kk > n_ticks:
                break
            if kk < k:  # cannot happen with seq order; be safe
                continue
            # latency of this sample's processing after its place on the grid
            start = time.monotonic_ns()
            late = start - (anchor + kk * period_ns + phase_ns)
            if late > 0:
                anchor += late // 1000  # follow a slow drift of the board's clock
            late = max(late, 0)
            jitter[kk] = late * 1e-9
            if late * 1e-9 > safety.max_lag_s:
                stop = (f"missed deadlines: sample {kk} handled {1e3 * late * 1e-9:.1f} "
                        f"ms late (limit {1e3 * safety.max_lag_s:g} ms)")
                stop_t = sample.t
                break
            stats.stale_ticks += kk - k  # samples that never came (lost) left gaps
            cmd: MotorCommand = controller.step(sample)
            try:
                actuator.command(cmd)
            except Exception as exc:  # LinkError
                stop, stop_t = f"link lost: {exc}", sample.t
                break
            done = time.monotonic_ns()
            compute[kk] = (done - start) * 1e-9
            row = rows[kk]
            row[0] = kk * period
            row[1] = cmd.current
            row[2] = 1.0 if actuator.last_command.enabled else 0.0
            row[3] = sample.spring_deflection
            row[4] = sample.motor_angle
            row[5] = sample.motor_current
            row[6] = sample.tension
            row[7] = s.seq
            row[8] = sample.t
            row[9] = jitter[kk]
            row[10] = s.end_m
            if get_diag is not None:
                row[11:] = get_diag()
            k_done, k = kk, kk + 1
            if done > anchor + (kk + 1) * period_ns + phase_ns:
                stats.missed_deadlines += 1
                missed_at.append(kk)
                while missed_at[0] <= kk - ticks_per_s:
                    missed_at.pop(0)
                if len(missed_at) > safety.max_missed_per_s:
                    stop = (f"missed deadlines: {len(missed_at)} in the last second "
                            f"(limit {safety.max_missed_per_s})")
                    stop_t = sample.t
                    break
            if samples_log is not None:
                samples_log.tick(done * 1e-9)
            if progress is not None and kk * period >= next_progress:
                progress(kk * period)
                next_progress += 0.5
            if end_col >= 0:
                if end_k < 0 and row[end_col] > 0.5:
                    end_k = kk + int(end_delay)
                if 0 <= end_k <= kk:
                    break
    finally:
        link.release()
        if stop is not None:
            stop_lag = time.monotonic() - link.latest_at
        if prio:
            normal_priority()
        if gc_was:
            gc.enable()
        gc.unfreeze()
        sys.setswitchinterval(switch)
        if stop is not None:
            events.append(f"safe state: {stop}")
        if samples_log is not None:
            for e in events:
                samples_log.event(e)
            samples_log.close()
            link.on_sample = None
        intr.__exit__(None, None, None)
    n = k_done + 1
    stats.ticks = n
    if n:
        w = [x for x in wake[:n] if x == x]  # the ticks that slept to their deadline
        stats.p50_jitter_s = percentile(w, 50)
        stats.p99_jitter_s = percentile(w, 99)
        stats.max_jitter_s = float(max(w)) if w else math.nan
        j = list(jitter[:n])
        stats.p99_sample_latency_s = percentile(j, 99)
        stats.max_sample_latency_s = float(max(j))
        stats.loop_compute_p99_s = percentile(list(compute[:n]), 99)
    r = _hold_gaps(rows[:n])
    cols = {"t": np.arange(n) * period, "cmd_current": r[:, 1], "cmd_enabled": r[:, 2],
            "meas_spring_deflection": r[:, 3], "meas_motor_angle": r[:, 4],
            "meas_motor_current": r[:, 5], "meas_tension": r[:, 6],
            "tension": r[:, 6], "dev_seq": r[:, 7], "dev_time": r[:, 8], "jitter": r[:, 9]}
    if n and np.any(np.isfinite(r[:, 10])):
        # the rig's load-side sensor (SAMPLE.end_m): the end's position, its velocity by
        # central differences (for references computed at the measured end)
        cols["x_end"] = r[:, 10]
        cols["v_end"] = np.gradient(r[:, 10], period) if n > 1 else np.zeros(n)
    for q, name in enumerate(names):
        cols[f"ctrl_{name}"] = r[:, 11 + q]
    m = {"dt": period, "controller": type(controller).__name__, "hardware": True,
         "stop_reason": stop, "tension_source": "tension sensor (BSLS-1)"}
    if meta:
        m.update(meta)
    return RealtimeResult(RunLog(cols, m), _since(link.stats.to_dict(), before), stats, stop,
                          stop_t, events, t0_us, stop_lag)


def _hold_gaps(rows: np.ndarray) -> np.ndarray:
    """Rows of control periods whose sample never came (lost on the link) hold the
    previous row (what the controller and the board had then); ``dev_seq`` stays NaN
    there, marking the gap."""
    out = rows.copy()
    for k in range(1, out.shape[0]):
        if np.isnan(out[k, 7]):
            out[k] = out[k - 1]
            out[k, 7] = np.nan
    return out


def _safety_reason(link: Any, intr: _Interrupt, safety: RealtimeSafety) -> str | None:
    """A FAULT from the board, a burst of bad frames or Ctrl-C (None: carry on)."""
    if link.new_faults:
        return _fault_reason(link.new_faults.pop(0))
    if intr.hit:
        return "interrupted (Ctrl-C)"
    burst = _bad_burst(link, safety)
    if burst:
        return f"bad frames: {burst} in {1e3 * safety.bad_frame_window_s:g} ms"
    return None


def _bad_burst(link: Any, safety: RealtimeSafety) -> int:
    """The bad frames of the last ``bad_frame_window_s`` when they reach the burst limit
    (0 otherwise)."""
    bad = link.stats.bad_frames
    now = time.monotonic()
    hist = link.__dict__.setdefault("_bad_history", [])
    hist.append((now, bad))
    while hist and hist[0][0] < now - safety.bad_frame_window_s:
        hist.pop(0)
    n = bad - hist[0][1]
    return n if n >= safety.bad_frame_burst else 0


def _fault_reason(f: Any) -> str:
    """The stop reason for the board's FAULT message ``f``."""
    return (f"device fault: {FAULT_NAMES.get(f.code, f'code {f.code}')} "
            f"(detail {f.detail}) at device time {f.time_us} µs")


def reason_of_latched(link: Any) -> str:
    """The stop reason for a SAMPLE with the fault-latched bit (the FAULT frame's code when
    it came, else only that the board latched one)."""
    if link.new_faults:
        return _fault_reason(link.new_faults.pop(0))
    return "device fault: latched on the board (its FAULT frame did not arrive)"


def _counters(d: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in d.items() if isinstance(v, int)} | {
        "faults": len(d.get("faults", ()))}


def _since(now: dict[str, Any], before: dict[str, Any]) -> dict[str, Any]:
    """The link's counters over the run: ``now`` minus the ``before`` of its first tick."""
    out = {k: (v - before.get(k, 0) if isinstance(v, int) else v) for k, v in now.items()}
    out["faults"] = list(now.get("faults", ()))[before.get("faults", 0):]
    return out


class SafeStateError(NsecaError):
    """A device run ended in the safe state before its end (its reason in the message);
    :attr:`result` holds what was measured up to then."""

    def __init__(self, result: RealtimeResult) -> None:
        self.result = result
        super().__init__(f"the run ended in the safe state: {result.stop_reason}")


class DeviceRunner:
    """An experiment's runner on a device (:attr:`ExperimentSetup.runner`): each run of
    the experiment goes to :func:`run_realtime` on ``actuator``.

    A run at a fixed cable end needs a rig that holds it; a run whose load moves the end
    (the contraction's :class:`~nseca.actuator.PrescribedEnd`) needs a rig that moves it
    along the same trajectory from the run's first armed command and reports the end's
    position (``SAMPLE.end_m``: checked within ``end_tolerance`` m of the run's start;
    ``nseca emulate --motion contraction``); the log then has the measured ``x_end`` and
    ``v_end``. The run's initial tension (``initial_tension``, or that of a static
    ``initial_state``) is checked against the tension sensor (within
    ``preload_tolerance`` N) before the motor is commanded. At a fixed end, with a
    ``preload`` (``preload(tension, target)`` → a controller that brings the cable from
    the sensor's reading to the run's tension: :class:`~nseca.sim.experiments.
    identify_rig.RigPreload`), a rig that is not there is first preloaded by a run of
    its own (``meta["phase"] = "preload"``); without one, or for a moving end (whose rig
    starts its motion at the first armed command), preload the rig by hand (``nseca
    emulate --initial-tension`` or ``--motion``); a tension sensor that reads no value
    (NaN, or no sample yet) is refused, never preloaded. Every run's :class:`RealtimeResult`
    (a preload's too) is kept in :attr:`results`; a run that ended in the safe state
    raises :class:`SafeStateError`.
    """

    def __init__(self, actuator: Any, *, log_dir: str | os.PathLike[str] | None = None,
                 safety: RealtimeSafety | None = None, realtime: bool = True,
                 preload_tolerance: float = 1.0, end_tolerance: float = 1e-3,
                 progress: Callable[[float], None] | None = None,
                 preload: Callable[[float, float], Any] | None = None) -> None:
        self.actuator = actuator
        self.preload = preload
        self.log_dir = None if log_dir is None else Path(log_dir)
        self.safety = safety
        self.realtime = realtime
        self.preload_tolerance = preload_tolerance
        self.end_tolerance = end_tolerance
        self.progress = progress
        self.results: list[RealtimeResult] = []

    def _check_end(self, plant: Any, s: Any, initial_state: Any,
                   meta: dict[str, Any] | None) -> None:
        """A run whose load moves the end needs a rig that moves it: the board reports
        the end's position (SAMPLE.end_m, protocol 1.1) at the run's start position."""
        name = (meta or {}).get("experiment", "this experiment")
        end = math.nan if s is None else float(s.end_m)
        start = (float(initial_state[Y.x_end]) if initial_state is not None
                 else plant.load.initial_position())
        if not math.isfinite(end):
            raise ParameterError(
                "experiment", name, "a rig that moves the cable end and reports its "
                "position (SAMPLE.end_m, protocol 1.1): this board reports none (on the "
                f"emulator: nseca emulate --motion {name})")
        if not abs(end - start) <= self.end_tolerance:
            raise ParameterError(
                "cable end position", f"{1e3 * end:.4g} mm",
                f"within {1e3 * self.end_tolerance:g} mm of the run's start "
                f"{1e3 * start:.4g} mm: the rig's motion is not this run's (start the "
                f"emulator with the same --design and --profile: nseca emulate --motion "
                f"{name})")

    def __call__(self, plant: Any, controller: Any, duration: float, *,
                 initial_tension: float = 0.0, initial_state: Any = None, seed: int = 0,
                 meta: dict[str, Any] | None = None, **_: Any) -> RunLog:
        from nseca.actuator.loads import FixedEnd

        link = self.actuator.link
        link.poll()
        s = link.latest
        moving = not isinstance(plant.load, FixedEnd)
        if initial_state is not None:  # a static start (Plant.initial_state)
            initial_tension = float(plant.mechanism.tension(initial_state[Y.xi]))
        if moving:
            self._check_end(plant, s, initial_state, meta)
        tension = math.nan if s is None else float(s.tension_n)
        off = not abs(tension - initial_tension) <= self.preload_tolerance
        if off and self.preload is not None and not moving and math.isfinite(tension):
            pre = self.preload(tension, initial_tension)
            self._run(plant, pre, float(pre.max_duration) + 0.1,
                      {"phase": "preload", "preload_n": initial_tension}, seed)
            link.poll()
            tension = math.nan if link.latest is None else float(link.latest.tension_n)
            off = not abs(tension - initial_tension) <= self.preload_tolerance
        if off:
            how = ("the tension sensor reads no value" if not math.isfinite(tension) else
                   "the preload run ended there" if self.preload is not None and not moving
                   else "preload the rig (nseca emulate --initial-tension "
                   f"{initial_tension:.3g}{' or --motion' if moving else ''})")
            raise ParameterError(
                "initial tension", f"{tension:.3g} N",
                f"within {self.preload_tolerance:g} N of the run's preload "
                f"{initial_tension:.3g} N: {how}")
        return self._run(plant, controller, duration, meta, seed).log

    def _run(self, plant: Any, controller: Any, duration: float,
             meta: dict[str, Any] | None, seed: int) -> RealtimeResult:
        """One :func:`run_realtime` on the device, its log in ``runK`` of the log folder."""
        run_dir = None
        if self.log_dir is not None:
            run_dir = self.log_dir / f"run{len(self.results)}"
            run_dir.mkdir(parents=True, exist_ok=True)
        period = float(getattr(controller, "dt", plant.profile.control_period))
        hello = getattr(self.actuator.link, "hello", None)
        if hello is not None and abs(period * hello.sample_rate_hz - 1.0) > 1e-6:
            raise ParameterError("control period", f"{period:g} s",
                                 f"the board's sample period 1/{hello.sample_rate_hz} s "
                                 "(HELLO.sample_rate_hz): the controller runs once per sample")
        result = run_realtime(self.actuator, controller, duration, period=period,
                              log_dir=run_dir, safety=self.safety, realtime=self.realtime,
                              meta={**(meta or {}), "seed": seed}, progress=self.progress)
        self.results.append(result)
        if result.stop_reason is not None:
            raise SafeStateError(result)
        return result
