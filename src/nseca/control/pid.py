"""Discrete PID (Fig. 7 inner loops) and the compiled-controller mechanism.

**PID.** u = P + I + D + ff, clamped to [u_min, u_max]:

* P = k_p·(β·r − y)           (setpoint weight β, default 1)
* D = k_d·d, d_n = a·d_{n−1} − (1 − a)·(y_n − y_{n−1})/T_s, a = T_f/(T_f + T_s):
  the backward-Euler discretization of k_d·s/(T_f·s + 1) acting on −y ("derivative on
  measurement", no setpoint kick) or on e = r − y (``derivative_on="error"``);
* I_{n+1} = I_n + k_i·T_s·e_n (forward Euler), with anti-windup
  ``"backcalc"`` (+ T_s/T_t·(u − v), v the unclamped output; default T_t = √(T_i·T_d),
  or T_i for PI), ``"clamp"`` (conditional integration: no integration while saturated
  in the error's direction) or ``"none"``;
* bumpless gain changes (:meth:`PID.set_gains`): I absorbs the jump of P and D so the
  output is continuous; bumpless start (:meth:`PID.reset` with ``output=``).

The arithmetic lives in numba kernels (:func:`pid_update`, :func:`pid_reset`,
:func:`pid_set_gains`) over a state slice and a parameter slice, so the same code runs
in a Python :class:`PID`, inside a :class:`CompiledController`'s kernel, and on hardware.

**Compiled controllers.** A :class:`CompiledController` is a
:class:`~nseca.interface.Controller` whose arithmetic is a numba ``@njit`` function::

    kernel(t, k, meas, state, params, table, out) -> None
    reset_kernel(t, k, meas, state, params, table) -> None

``meas`` is the :data:`~nseca.interface.MEASUREMENT` vector (the fields of
:class:`~nseca.interface.SensorSample`); ``state`` (float64[:]) is the controller's
memory, ``params`` (float64[:]) its constants — each declared once as a
:class:`~nseca.layout.Layout`, a composed controller nesting its parts' layouts (the PID
slices :data:`PID_PARAMS`, :data:`PID_STATE`) —, ``table`` (float64[:, :]) per-tick inputs
(references; row ``k`` = tick k = round(t/dt), clamp with :func:`table_row`), ``out``
(float64[:]) = the :data:`~nseca.interface.COMMAND` (current [A], enabled 1.0/0.0), then
the diagnostics (:func:`output_layout`). Its Python
:meth:`~CompiledController.step` calls the kernel (that is the code a hardware backend
runs); the simulation engine calls the same kernel inside its compiled loop.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numba as nb
import numpy as np

from nseca.errors import ParameterError
from nseca.interface import COMMAND, MEASUREMENT, MotorCommand, SensorSample
from nseca.layout import Layout

_JIT = {"cache": True, "nogil": True, "error_model": "numpy"}

#: A PID's parameter slice: gains k_p, k_i, k_d, derivative filter T_f [s], period T_s
#: [s], output limits, setpoint weight β, anti-windup mode (AW_*), tracking time T_t [s],
#: derivative on the error (1) or on the measurement (0).
PID_PARAMS = Layout("PidParams", ["kp", "ki", "kd", "tf", "dt", "u_min", "u_max",
                                  "setpoint_weight", "antiwindup", "tracking_time",
                                  "derivative_on_error"])
#: A PID's state slice: integral I, filtered derivative d, previous measurement and error,
#: last clamped and unclamped outputs, started (1/0), last setpoint.
PID_STATE = Layout("PidState", ["integral", "derivative", "y_prev", "e_prev", "output",
                                "unclamped", "started", "setpoint"])
PP = PID_PARAMS.index
PS = PID_STATE.index
_NPS = PID_STATE.size

AW_NONE, AW_CLAMP, AW_BACKCALC = 0.0, 1.0, 2.0
_AW = {"none": AW_NONE, "clamp": AW_CLAMP, "backcalc": AW_BACKCALC}


@nb.njit(**_JIT)
def pid_update(s, s0, p, p0, r, y, ff):
    """One PID period: returns the clamped output u and updates state slice s[s0:].

    ``p[p0:]`` holds the parameters (:data:`PID_PARAMS`), ``s[s0:]`` the state
    (:data:`PID_STATE`), ``r`` the setpoint, ``y`` the
    measurement, ``ff`` a feedforward added before the clamp.
    """
    kp = p[p0 + PP.kp]
    ki = p[p0 + PP.ki]
    kd = p[p0 + PP.kd]
    ts = p[p0 + PP.dt]
    e = r - y
    if s[s0 + PS.started] < 0.5:
        s[s0 + PS.y_prev] = y
        s[s0 + PS.e_prev] = e
        s[s0 + PS.started] = 1.0
    a = p[p0 + PP.tf] / (p[p0 + PP.tf] + ts)
    if p[p0 + PP.derivative_on_error] > 0.5:
        slope = (e - s[s0 + PS.e_prev]) / ts
    else:
        slope = -(y - s[s0 + PS.y_prev]) / ts
    d = a * s[s0 + PS.derivative] + (1.0 - a) * slope
    s[s0 + PS.derivative] = d
    v = kp * (p[p0 + PP.setpoint_weight] * r - y) + s[s0 + PS.integral] + kd * d + ff
    u = min(max(v, p[p0 + PP.u_min]), p[p0 + PP.u_max])
    aw = p[p0 + PP.antiwindup]
    di = ki * ts * e
    if aw == AW_BACKCALC:
        di += ts / p[p0 + PP.tracking_time] * (u - v)
    elif aw == AW_CLAMP and ((v > p[p0 + PP.u_max] and e > 0.0)
                             or (v < p[p0 + PP.u_min] and e < 0.0)):
        di = 0.0
    s[s0 + PS.integral] += di
    s[s0 + PS.y_prev] = y
    s[s0 + PS.e_prev] = e
    s[s0 + PS.output] = u
    s[s0 + PS.unclamped] = v
    s[s0 + PS.setpoint] = r
    return u


@nb.njit(**_JIT)
def pid_track(s, s0, p, p0, lo, hi):
    """Tracking anti-windup against an outer saturation: if the last clamped output u
    (``s[s0:]``, after :func:`pid_update`) lies outside [``lo``, ``hi``] — the range a
    downstream loop actually realizes — back-calculate the integral by
    (T_s/T_t)·(clip(u, lo, hi) − u), with the PID's own tracking time T_t. Returns
    clip(u, lo, hi) − u (0 inside the range, which leaves the state untouched)."""
    u = s[s0 + PS.output]
    w = min(max(u, lo), hi)
    du = w - u
    if du != 0.0:
        s[s0 + PS.integral] += p[p0 + PP.dt] / p[p0 + PP.tracking_time] * du
    return du


@nb.njit(**_JIT)
def pid_reset(s, s0, p, p0, r, y, u0):
    """Bumpless start: clear the state and set I so the next output (same r, y, no
    derivative) equals ``u0`` (clamped to the limits)."""
    for q in range(_NPS):
        s[s0 + q] = 0.0
    u0 = min(max(u0, p[p0 + PP.u_min]), p[p0 + PP.u_max])
    s[s0 + PS.integral] = u0 - p[p0 + PP.kp] * (p[p0 + PP.setpoint_weight] * r - y)
    s[s0 + PS.y_prev] = y
    s[s0 + PS.e_prev] = r - y
    s[s0 + PS.output] = u0
    s[s0 + PS.unclamped] = u0
    s[s0 + PS.setpoint] = r
    s[s0 + PS.started] = 1.0


@nb.njit(**_JIT)
def pid_set_gains(s, s0, p, p0, kp, ki, kd):
    """Bumpless gain change: I absorbs the change of P and D at the last (r, y)."""
    r = s[s0 + PS.setpoint]
    y = s[s0 + PS.y_prev]
    beta = p[p0 + PP.setpoint_weight]
    s[s0 + PS.integral] += ((p[p0 + PP.kp] - kp) * (beta * r - y)
                       + (p[p0 + PP.kd] - kd) * s[s0 + PS.derivative])
    p[p0 + PP.kp] = kp
    p[p0 + PP.ki] = ki
    p[p0 + PP.kd] = kd


def _gain(owner: str, name: str, value: float, *, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(name, value, "a real number", owner=owner)
    v = float(value)
    if not math.isfinite(v) or v < 0 or (positive and v == 0):
        raise ParameterError(name, value, "finite and > 0" if positive else "finite and ≥ 0",
                             owner=owner)
    return v


def pid_params(kp: float, ki: float = 0.0, kd: float = 0.0, *, dt: float,
               tf: float | None = None, output_limits: tuple[float, float] = (-math.inf,
                                                                                math.inf),
               antiwindup: str = "backcalc", tracking_time: float | None = None,
               setpoint_weight: float = 1.0, derivative_on: str = "measurement",
               owner: str = "PID") -> np.ndarray:
    """Validated PID parameter slice (:data:`PID_PARAMS`), units of the loop.

    ``tf``: derivative filter time constant [s] (default T_d/10 = k_d/(10 k_p), at least
    one period; 0 allowed: unfiltered); ``tracking_time`` T_t [s] for back-calculation
    (default √(T_i·T_d), or T_i without D).
    """
    kp = _gain(owner, "kp", kp)
    ki = _gain(owner, "ki", ki)
    kd = _gain(owner, "kd", kd)
    dt = _gain(owner, "dt", dt, positive=True)
    if tf is None:
        tf = max(kd / (10.0 * kp), dt) if kp > 0 and kd > 0 else dt
    tf = _gain(owner, "tf", tf)
    lo, hi = output_limits
    if not (isinstance(lo, (int, float)) and isinstance(hi, (int, float))) or math.isnan(lo) \
            or math.isnan(hi) or not lo < hi:
        raise ParameterError("output_limits", output_limits, "(u_min, u_max) with u_min < u_max",
                             owner=owner)
    if antiwindup not in _AW:
        raise ParameterError("antiwindup", antiwindup, f"one of {sorted(_AW)}", owner=owner)
    if tracking_time is None:
        ti = kp / ki if ki > 0 else math.inf
        td = kd / kp if kp > 0 else 0.0
        tracking_time = math.sqrt(ti * td) if td > 0 and math.isfinite(ti) else ti
        if not math.isfinite(tracking_time) or tracking_time <= 0:
            tracking_time = dt
        tracking_time = max(tracking_time, dt)
    tt = _gain(owner, "tracking_time", tracking_time, positive=True)
    if tt < dt:
        raise ParameterError("tracking_time", tt, f"≥ dt = {dt} s (stable back-calculation)",
                             owner=owner)
    beta = float(setpoint_weight)
    if not math.isfinite(beta):
        raise ParameterError("setpoint_weight", setpoint_weight, "finite", owner=owner)
    if derivative_on not in ("measurement", "error"):
        raise ParameterError("derivative_on", derivative_on, "'measurement' or 'error'",
                             owner=owner)
    return PID_PARAMS.pack({
        "kp": kp, "ki": ki, "kd": kd, "tf": tf, "dt": dt, "u_min": float(lo),
        "u_max": float(hi), "setpoint_weight": beta, "antiwindup": _AW[antiwindup],
        "tracking_time": tt, "derivative_on_error": derivative_on == "error"}, owner=owner)


class PID:
    """A discrete PID controller (module docstring) for one loop, run from Python.

    >>> pid = PID(kp=2.0, ki=1.0, dt=0.001, output_limits=(-1, 1))
    >>> u = pid.update(setpoint=1.0, measurement=0.0)
    """

    def __init__(self, kp: float, ki: float = 0.0, kd: float = 0.0, *, dt: float,
                 tf: float | None = None,
                 output_limits: tuple[float, float] = (-math.inf, math.inf),
                 antiwindup: str = "backcalc", tracking_time: float | None = None,
                 setpoint_weight: float = 1.0, derivative_on: str = "measurement") -> None:
        self.params = pid_params(kp, ki, kd, dt=dt, tf=tf, output_limits=output_limits,
                                 antiwindup=antiwindup, tracking_time=tracking_time,
                                 setpoint_weight=setpoint_weight, derivative_on=derivative_on)
        self.state = PID_STATE.zeros()

    @property
    def kp(self) -> float:
        return float(self.params[PP.kp])

    @property
    def ki(self) -> float:
        return float(self.params[PP.ki])

    @property
    def kd(self) -> float:
        return float(self.params[PP.kd])

    @property
    def dt(self) -> float:
        return float(self.params[PP.dt])

    @property
    def integral(self) -> float:
        """The integral term I (in output units)."""
        return float(self.state[PS.integral])

    @property
    def output(self) -> float:
        """The last (clamped) output."""
        return float(self.state[PS.output])

    def update(self, setpoint: float, measurement: float, feedforward: float = 0.0) -> float:
        """One period: the clamped output."""
        return float(pid_update(self.state, 0, self.params, 0, float(setpoint),
                                float(measurement), float(feedforward)))

    def reset(self, setpoint: float = 0.0, measurement: float = 0.0,
              output: float = 0.0) -> None:
        """Restart bumplessly: the next output at (setpoint, measurement) is ``output``."""
        pid_reset(self.state, 0, self.params, 0, float(setpoint), float(measurement),
                  float(output))

    def set_gains(self, kp: float | None = None, ki: float | None = None,
                  kd: float | None = None) -> None:
        """Change gains without a jump of the output (bumpless)."""
        kp = self.kp if kp is None else _gain("PID", "kp", kp)
        ki = self.ki if ki is None else _gain("PID", "ki", ki)
        kd = self.kd if kd is None else _gain("PID", "kd", kd)
        pid_set_gains(self.state, 0, self.params, 0, kp, ki, kd)


# =====================================================================================
# Compiled controllers
# =====================================================================================

M = MEASUREMENT.index
CMD = COMMAND.index


def output_layout(name: str, diagnostics: Sequence[str]) -> Layout:
    """A compiled controller's ``out`` vector: the :data:`~nseca.interface.COMMAND`, then
    the diagnostics (logged as ``ctrl_<name>`` columns)."""
    return Layout(name, [COMMAND, *diagnostics])


@nb.njit(**_JIT)
def table_row(table, k):
    """Row index for tick ``k``, clamped to the table (the last row holds)."""
    n = table.shape[0]
    if k < 0:
        return 0
    if k >= n:
        return n - 1
    return k


def sample_to_meas(sample: SensorSample, out: np.ndarray) -> np.ndarray:
    """Fill a :data:`~nseca.interface.MEASUREMENT` vector from a sample."""
    out[M.t] = sample.t
    out[M.spring_deflection] = sample.spring_deflection
    out[M.motor_angle] = sample.motor_angle
    out[M.motor_current] = sample.motor_current
    out[M.tension] = sample.tension
    return out


class CompiledController:
    """Base of controllers whose arithmetic is a numba kernel (module docstring).

    Parameters
    ----------
    kernel, reset_kernel:
        ``@njit(cache=True)`` functions with the signatures above.
    params:
        float64 constants of the kernel.
    state_size:
        the float64 state's :class:`~nseca.layout.Layout` or length (zeroed before
        ``reset_kernel``).
    dt:
        control period [s]; tick k = round(t/dt) indexes ``table``.
    table:
        float64 (n_ticks, n_columns) per-tick inputs (references), or None.
    output_names:
        names of the diagnostics after the command in ``out`` (logged as ``ctrl_<name>``
        columns), or the whole ``out`` layout (:func:`output_layout`).
    """

    def __init__(self, kernel: Callable, reset_kernel: Callable, params: np.ndarray,
                 state_size: int | Layout, dt: float, table: np.ndarray | None = None,
                 output_names: Sequence[str] | Layout = ()) -> None:
        self.kernel = kernel
        self.reset_kernel = reset_kernel
        self.params = np.ascontiguousarray(params, dtype=np.float64)
        self.state = np.zeros(state_size.size if isinstance(state_size, Layout)
                              else int(state_size))
        if isinstance(output_names, Layout):
            if output_names.fields[:COMMAND.size] != COMMAND.fields:
                raise ParameterError("output_names", output_names,
                                     f"a layout starting with {list(COMMAND.fields)}",
                                     owner=type(self).__name__)
            output_names = output_names.fields[COMMAND.size:]
        self.dt = _gain(type(self).__name__, "dt", dt, positive=True)
        if table is None:
            table = np.zeros((1, 1))
        table = np.ascontiguousarray(table, dtype=np.float64)
        if table.ndim == 1:
            table = table[:, None]
        if table.ndim != 2 or table.shape[0] < 1 or table.shape[1] < 1:
            raise ParameterError("table", table.shape, "a 2-D array (ticks, columns)",
                                 owner=type(self).__name__)
        self.table = table
        self.output_names = tuple(output_names)
        self.out = np.zeros(COMMAND.size + len(self.output_names))
        self._meas = MEASUREMENT.zeros()
        #: The output (a name of ``output_names``) that ends a run once it exceeds 0.5,
        #: and the ticks the run goes on after that (:meth:`end_spec`); None: runs last
        #: their duration.
        self.end_output: str | None = None
        self.end_delay = 0

    def end_spec(self) -> np.ndarray:
        """(index in ``out`` of :attr:`end_output` or −1, :attr:`end_delay` ticks): what
        the engine's loop ends a run on (:func:`nseca.sim.engine.tick_loop`)."""
        if self.end_output is None:
            return np.array([-1.0, 0.0])
        if self.end_output not in self.output_names:
            raise ParameterError("end_output", self.end_output,
                                 f"one of the outputs {list(self.output_names)}",
                                 owner=type(self).__name__)
        if isinstance(self.end_delay, bool) or not isinstance(self.end_delay, int) or \
                self.end_delay < 0:
            raise ParameterError("end_delay", self.end_delay, "an integer ≥ 0 (ticks)",
                                 owner=type(self).__name__)
        return np.array([float(COMMAND.size + self.output_names.index(self.end_output)),
                         float(self.end_delay)])

    def tick(self, t: float) -> int:
        """Tick index of time ``t`` [s]: round(t/dt)."""
        return math.floor(t / self.dt + 0.5)

    def prepare(self, meas: np.ndarray) -> None:
        """Python-side set-up from the first sample (the :data:`~nseca.interface.MEASUREMENT`
        vector) before ``reset_kernel`` runs on it: :meth:`reset` calls it, and so does
        the engine before its compiled loop (with the sample the loop's first tick will
        see). A subclass may fill a parameter that needs more than the kernel can compute
        (default: nothing)."""

    def reset(self, sample: SensorSample) -> None:
        """Zero the state, :meth:`prepare` and run ``reset_kernel`` on the first sample."""
        self.state[:] = 0.0
        self.out[:] = 0.0
        m = sample_to_meas(sample, self._meas)
        self.prepare(m)
        self.reset_kernel(m[M.t], self.tick(m[M.t]), m, self.state, self.params, self.table)

    def step(self, sample: SensorSample) -> MotorCommand:
        """Run the kernel once (the code a hardware loop runs) and return its command."""
        m = sample_to_meas(sample, self._meas)
        self.kernel(m[M.t], self.tick(m[M.t]), m, self.state, self.params, self.table,
                    self.out)
        return MotorCommand(float(self.out[CMD.current]), bool(self.out[CMD.enabled] > 0.5))

    def last_diagnostics(self) -> tuple[float, ...]:
        """The diagnostics after the command in ``out`` of the last step, in
        ``output_names`` order."""
        return tuple(float(x) for x in self.out[COMMAND.size:])
