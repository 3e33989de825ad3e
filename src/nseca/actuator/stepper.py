"""The plant's tick, in one place: sense → (the controller) → actuate → integrate.

One control period of the plant, compiled, shared by every loop that runs it — the
engine's compiled loop (:func:`nseca.sim.engine.simulate`), its Python loop and
:class:`SimulatedActuator` (the hardware-style loop, and a hardware loop's simulated
twin):

1. :func:`plant_sense` — the sensors sample the true state at tick k (noise, quantization,
   range limits, per-sensor delays): the :data:`~nseca.interface.MEASUREMENT` vector;
2. the controller computes its command from the sample (a compiled kernel, or any
   :class:`~nseca.interface.Controller` from Python);
3. :func:`plant_actuate` — the driver takes the command: the current reference clamped to
   its limit, 0 when released;
4. :func:`plant_integrate` — the plant's equations (:mod:`nseca.actuator.kernels`,
   Eq. 14, 17–23) advance by ``n_sub`` fixed RK4 steps to tick k + 1 under the held
   command.

The tick functions take the plant's arrays they need, named and ordered as in
:data:`TICK_ARGS`; :class:`PlantStepper` holds them (the true state, the sampled load,
the noise and the sensor history) and gives them all as ``tick_args()``. Each takes only
what it uses, because a call from Python pays for every argument (the
:class:`SimulatedActuator` path calls them from Python every period). SI units.
"""

from __future__ import annotations

import math
from typing import Any

import numba as nb
import numpy as np

from nseca.actuator import kernels as kn
from nseca.actuator.loads import FixedEnd
from nseca.actuator.plant import Plant
from nseca.errors import DomainError, ParameterError
from nseca.interface import MEASUREMENT, SENSOR_CHANNELS, MotorCommand, SensorSample

_JIT = {"cache": True, "nogil": True, "fastmath": False, "error_model": "numpy"}
# the tick functions are inlined into the loops that call them (no per-call array
# reference counting inside the engine's compiled loop)
_JIT_TICK = dict(_JIT, inline="always")

#: The plant's arrays and timing, in the order of :meth:`PlantStepper.tick_args` (and of
#: the tick functions' arguments): the state, the plant and sensor parameters, the load on
#: the half-step grid, the noise per tick, the sensor history, the sensor delays [ticks],
#: the RK4 scratch rows, the RK4 steps per period, the RK4 step [s] and the control
#: period [s].
TICK_ARGS = ("y", "p", "sp", "traj", "noise", "hist", "delays", "work", "n_sub", "h", "dt")

M = MEASUREMENT.index
Y = kn.Y
P = kn.P
LS = kn.LS
W = kn.W
#: The longest command latency the plant models [control periods] (its history of
#: commands lives in the RK4 work array's ``held`` row: two slots per tick).
MAX_LATENCY_PERIODS = 5


@nb.njit(**_JIT_TICK)
def plant_end_position(k, y, p, traj, n_sub):
    """The true cable-end position at tick ``k`` [m] (the state's for a dynamic load)."""
    if p[P.load_kind] == kn.LOAD_DYNAMIC:
        return y[Y.x_end]
    return traj[2 * n_sub * k, LS.x_end]


@nb.njit(**_JIT_TICK)
def plant_sense(k, meas, y, p, sp, traj, noise, hist, delays, n_sub, dt):
    """1. The sensor sample of tick ``k`` into ``meas`` (:data:`MEASUREMENT`). Returns
    the true cable-end position at tick k [m] (for the log; no sensor reads it)."""
    kn.measure_tick(y, p, sp, traj, noise, hist, delays, k, 2 * n_sub * k, dt, meas)
    return plant_end_position(k, y, p, traj, n_sub)


@nb.njit(**_JIT_TICK)
def plant_actuate(p, current, enabled):
    """3. The driver's current reference [A] for a command (``enabled`` ≥ 0.5: driving):
    clamped to ±limit, 0 when released or not a number."""
    return kn.applied_current(p, current, enabled)


@nb.njit(**_JIT_TICK)
def latency_steps(latency, h):
    """A command latency [s] in whole plant steps of ``h``, rounded up (the driver takes a
    new reference at a step boundary)."""
    return math.ceil(latency / h - 1e-9)


def check_latency(latency: float, dt: float, field: str) -> None:
    """Refuse a command latency beyond :data:`MAX_LATENCY_PERIODS` control periods of
    ``dt`` (or negative, or not finite), naming ``field``."""
    most = MAX_LATENCY_PERIODS * dt
    if not (math.isfinite(latency) and 0.0 <= latency <= most * (1.0 + 1e-9)):
        raise ParameterError(field, latency, f"in [0, {most:g}] s (at most "
                             f"{MAX_LATENCY_PERIODS} control periods)")


@nb.njit(**_JIT_TICK)
def plant_integrate(k, iref, enabled, y, p, traj, work, n_sub, h):
    """4. Advance ``y`` from tick ``k`` to k + 1 with the driver at ``iref`` (released if
    ``enabled`` < 0.5): ``n_sub`` RK4 steps of ``h``. With a command latency
    (``mcu.command_latency``, rounded up to d whole steps, at most
    :data:`MAX_LATENCY_PERIODS` periods) the command of tick c drives the steps from
    c·n_sub + d on: step j of this period takes the command of L = ⌈(d − j)/n_sub⌉ ticks
    ago (``work[held]`` keeps the last ones, newest first) — a zero-order hold delayed by
    d·h. A release (``enabled`` 0) is delayed alike; the emulated board releases at once
    (its own safety), so a run that releases differs there."""
    en = 1.0 if enabled >= 0.5 else 0.0
    lat = p[P.command_latency]
    if lat <= 0.0:
        kn.rk4_steps(y, p, iref, traj, 2 * n_sub * k, h, n_sub, work, en)
        return
    d = min(MAX_LATENCY_PERIODS * n_sub, latency_steps(lat, h))
    held = work[W.held]
    j = 0
    while j < n_sub:  # runs of steps driven by one command: lag falls as j grows
        lag = (d - j + n_sub - 1) // n_sub if d > j else 0
        end = n_sub if lag == 0 else min(n_sub, d - (lag - 1) * n_sub)
        if lag == 0:
            kn.rk4_steps(y, p, iref, traj, 2 * n_sub * k + 2 * j, h, end - j, work, en)
        else:
            kn.rk4_steps(y, p, held[2 * lag - 2], traj, 2 * n_sub * k + 2 * j, h, end - j,
                         work, held[2 * lag - 1])
        j = end
    for q in range(2 * MAX_LATENCY_PERIODS - 1, 1, -1):  # the history, one tick older
        held[q] = held[q - 2]
    held[0] = iref
    held[1] = en


def plant_timing(plant: Plant, dt: float | None, substeps: int | str | None
                 ) -> tuple[float, int, float]:
    """(control period, plant steps per period, plant step) — validated, and the plant step
    checked against the integrator's stability region (:meth:`Plant.check_step`).

    ``substeps`` None (the default) lets the plant choose its own stable step: the
    profile's ``mcu.plant_substeps`` is the minimum, raised to what RK4 needs for this
    mechanism (:meth:`Plant.stable_substeps`; a stiff design needs more). An explicit
    integer is used as given (and refused if unstable); ``"auto"`` is the same as None."""
    dt = plant.profile.control_period if dt is None else dt
    if isinstance(dt, bool) or not isinstance(dt, (int, float)) or not (math.isfinite(dt)
                                                                       and dt > 0):
        raise ParameterError("dt", dt, "a control period > 0 s")
    n = substeps
    if n is None or (isinstance(n, str) and n == "auto"):
        n = plant.stable_substeps(float(dt))
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ParameterError("substeps", n, "an integer ≥ 1 (plant steps per control period) "
                             "or 'auto'")
    h = dt / int(n)
    plant.check_step(h)
    check_latency(plant.profile.mcu.command_latency, dt, "mcu.command_latency")
    return float(dt), int(n), h


class PlantStepper:
    """Tick-by-tick stepping of a :class:`Plant` (used by :class:`SimulatedActuator` and
    :func:`~nseca.sim.engine.simulate`): holds the true state, the sampled load, the noise
    and the sensor history, and runs the tick functions on them. Extends its precomputed
    arrays when run past ``duration_hint``.

    ``load_start``: the tick at which the load's trajectory (its t = 0) begins; before it
    the load holds its t = 0 sample at rest (v_end = 0). ``None``: not yet —
    :meth:`start_load` starts it (the emulated rig starts a contraction's motion at the
    first armed command, not at the connection)."""

    def __init__(self, plant: Plant, *, dt: float | None = None,
                 substeps: int | str | None = None,
                 initial_tension: float = 0.0, state: np.ndarray | None = None,
                 seed: int = 0, duration_hint: float = 10.0,
                 load_start: int | None = 0) -> None:
        self.plant = plant
        self.load_start = load_start
        self.dt, self.n_sub, self.h = plant_timing(plant, dt, substeps)
        self.p = plant.params
        self.sp = plant.sensor_params
        self.delays = np.array(plant.sensor_delays, dtype=np.int64)
        ny = kn.PLANT_STATE.size
        if state is None:
            self.y = plant.initial_state(initial_tension)
        else:
            self.y = np.array(state, dtype=float).copy()
            if self.y.shape != (ny,) or not np.all(np.isfinite(self.y)):
                raise ParameterError("state", self.y.shape, f"{ny} finite values")
        self.k = 0
        self._rng = np.random.default_rng(seed)
        self._n_ticks = 0
        self.traj = np.zeros((1, kn.LOAD_SAMPLE.size))
        self.noise = np.zeros((0, kn.SENSOR_NOISE.size))
        self.hist = np.zeros((0, SENSOR_CHANNELS.size))
        self._ensure(max(1, math.ceil(duration_hint / self.dt - 1e-9)) + 1)
        self.work = np.zeros((kn.RK4_WORK.size, ny))
        # the driver's reference before the first command: the start's holding current
        self.work[W.held, 0:2 * MAX_LATENCY_PERIODS:2] = self.y[kn.Y.current]
        self.work[W.held, 1:2 * MAX_LATENCY_PERIODS:2] = 1.0
        self._meas = MEASUREMENT.zeros()
        self._measured_k = -1
        self._x_end = math.nan

    def _ensure(self, n_ticks: int) -> None:
        """Make the arrays cover ticks 0..n_ticks (load grid of h/2 up to t = n_ticks·dt)."""
        if n_ticks <= self._n_ticks:
            return
        if self._n_ticks:
            n_ticks = max(n_ticks, 2 * self._n_ticks)  # grow geometrically when stepping on
        t_grid = np.arange(2 * self.n_sub * n_ticks + 1) * (0.5 * self.h)
        self._load_rows = np.ascontiguousarray(self.plant.load.sample(t_grid))
        self.traj = self._started(self._load_rows)
        extra = n_ticks + 1 - self.noise.shape[0]
        self.noise = np.vstack([self.noise,
                                self._rng.standard_normal((extra, kn.SENSOR_NOISE.size))])
        self.hist = np.vstack([self.hist, np.zeros((extra, SENSOR_CHANNELS.size))])
        self._n_ticks = n_ticks

    def _started(self, rows: np.ndarray) -> np.ndarray:
        """The load rows on the h/2 grid with the trajectory begun at :attr:`load_start`
        (its first row held, at rest, before that)."""
        if self.load_start == 0 or isinstance(self.plant.load, FixedEnd):
            return rows  # (a fixed end's rows are all alike: no copy at a run's start)
        n = rows.shape[0]
        i0 = n if self.load_start is None else min(n, 2 * self.n_sub * self.load_start)
        out = np.empty_like(rows)
        out[:i0] = rows[0]
        out[:i0, LS.v_end] = 0.0
        out[i0:] = rows[:n - i0]
        return out

    def start_load(self, k: int | None = None) -> None:
        """Begin the load's trajectory at tick ``k`` (default: the current tick — its
        substeps still to come follow the trajectory from its t = 0, whose position is
        the held one). A tick in the past (the emulated rig learns of a run's start a
        period or so late) shifts the trajectory there: the end is where the trajectory
        has it now (a contraction's preroll holds still then)."""
        k = self.k if k is None else int(k)
        if k < 0:
            raise ParameterError("k", k, "a tick ≥ 0", owner="PlantStepper.start_load")
        self.load_start = k
        self.traj = self._started(self._load_rows)

    def tick_args(self) -> tuple[Any, ...]:
        """The plant's arrays and timing for the tick functions (:data:`TICK_ARGS`)."""
        return (self.y, self.p, self.sp, self.traj, self.noise, self.hist, self.delays,
                self.work, self.n_sub, self.h, self.dt)

    @property
    def t(self) -> float:
        return self.k * self.dt

    def x_end(self) -> float:
        """Cable-end position now [m] (the true one, for logs and tests)."""
        if self._measured_k == self.k:
            return self._x_end
        return float(plant_end_position(self.k, self.y, self.p, self.traj, self.n_sub))

    def measure(self) -> np.ndarray:
        """1. The sensor sample at the current tick (:data:`MEASUREMENT`; computed once
        per tick)."""
        if self._measured_k != self.k:
            self._ensure(self.k + 1)
            self._x_end = float(plant_sense(self.k, self._meas, self.y, self.p, self.sp,
                                            self.traj, self.noise, self.hist, self.delays,
                                            self.n_sub, self.dt))
            self._measured_k = self.k
        return self._meas

    def actuate(self, current: float, enabled: bool = True) -> float:
        """3. The driver's current reference [A] for a command."""
        return float(plant_actuate(self.p, float(current), 1.0 if enabled else 0.0))

    def advance(self, current: float, enabled: bool = True) -> float:
        """3–4. Take the command and integrate one control period; returns the applied
        current reference."""
        if not math.isfinite(current):
            raise DomainError(f"the controller commanded a non-finite current {current!r} A "
                              f"at t = {self.t:.6g} s")
        self.measure()  # the sample of this tick must exist before time moves on
        self._ensure(self.k + 2)
        iref = self.actuate(current, enabled)
        plant_integrate(self.k, iref, 1.0 if enabled else 0.0, self.y, self.p, self.traj,
                        self.work, self.n_sub, self.h)
        self.k += 1
        return iref


class SimulatedActuator:
    """The simulated plant behind the :class:`~nseca.interface.Actuator` seam.

    ``read()`` gives the latest :class:`SensorSample` (taken at the current control tick,
    with the profile's noise, quantization, range limits and delays), ``command()``
    latches a :class:`MotorCommand` (zero-order hold), ``time()`` is the simulated clock.
    The simulated clock runs only in :meth:`advance`, which integrates the plant over
    one control period with the latched command — the place where a hardware loop waits
    for its next tick. A controller loop is therefore::

        s = act.read(); act.command(ctrl.step(s)); act.advance()

    ``enabled=False`` puts the driver in its released state: its current loop regulates
    to zero current (no torque, motor free). Noise is drawn from ``seed``.
    """

    def __init__(self, plant: Plant, *, dt: float | None = None, substeps: int | None = None,
                 initial_tension: float = 0.0, state: np.ndarray | None = None,
                 seed: int = 0, duration_hint: float = 10.0) -> None:
        if isinstance(plant, Plant):  # a trajectory leaving the rig's travel: refuse now
            plant._check_travel(duration_hint)
        self.plant = plant
        self._stepper = PlantStepper(plant, dt=dt, substeps=substeps,
                                     initial_tension=initial_tension, state=state,
                                     seed=seed, duration_hint=duration_hint)
        self._cmd = MotorCommand(0.0, True)

    @classmethod
    def from_stepper(cls, stepper: PlantStepper) -> SimulatedActuator:
        """Wrap an existing :class:`PlantStepper`."""
        act = cls.__new__(cls)
        act.plant = stepper.plant
        act._stepper = stepper
        act._cmd = MotorCommand(0.0, True)
        return act

    def read(self) -> SensorSample:
        m = self._stepper.measure()
        return SensorSample(t=float(m[M.t]), spring_deflection=float(m[M.spring_deflection]),
                            motor_angle=float(m[M.motor_angle]),
                            motor_current=float(m[M.motor_current]),
                            tension=float(m[M.tension]))

    def command(self, cmd: MotorCommand) -> None:
        self._cmd = cmd

    def time(self) -> float:
        return self._stepper.t

    def advance(self) -> None:
        """Integrate one control period with the latched command."""
        self._stepper.advance(self._cmd.current, self._cmd.enabled)

    @property
    def state(self) -> np.ndarray:
        """The true plant state (for logging and tests; a controller never reads it)."""
        return self._stepper.y.copy()
