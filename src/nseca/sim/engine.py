"""The fixed-step simulation engine: a discrete controller against the plant.

Timing: the controller runs every ``dt`` (default the profile's 1 kHz); the plant is
integrated between ticks by ``substeps`` classical RK4 steps of h = dt/substeps with
the command held (zero-order hold), so the control instants are step boundaries and the
right-hand side is continuous inside every step (the slack cable's max(0, ·) and the
supply clamp are continuous). Why RK4: the plant's fast modes (electrical L/R, driver
current loop, pulley relaxation, friction regularization — :meth:`Plant.fastest_modes`)
are at most ≈ 5.9·10³ /s with the default profile (the armature–driver–rotor mode,
complex: λ ≈ −3750 ± 2830j /s; the others real), inside RK4's stability region at the
default h = 1/3 ms (77 % of the largest step that keeps the margin), and RK4's 4th order
keeps the energy balance (≈ 1e-4 of the input) and the reference comparison tight at 4
right-hand-side evaluations per step; an implicit scheme would need Newton iterations
for no gain at this stiffness (and the quasi-static pulley was chosen precisely so that
no stiff pulley-mass mode exists). Before a run the step is checked against RK4's
stability region shrunk by 2.5/2.785 for every mode (|λ|·h ≤ 2.5 for a real mode;
ParameterError naming the step, the limit and the mode), and the load against the
rig's stroke.

Per tick k (t_k = k·dt), both for Python and compiled controllers:

1. the sensors sample the true state (noise from ``seed``, quantization, range limits,
   per-sensor delays in ticks) → SensorSample;
2. the controller computes a MotorCommand (``reset`` first at k = 0);
3. the row is logged (command, sample, true state at t_k);
4. the plant advances to t_k+1 under the command (not after the last row).

A controller may end a run before ``duration``: a compiled one whose
:meth:`~nseca.control.pid.CompiledController.end_spec` names an output (a rig script's
``done``) ends it that many ticks after the output first exceeds 0.5 — the log then
has fewer rows, the same ones the full run would have begun with.

Both loops run the plant's one tick (:mod:`nseca.actuator.stepper`: ``plant_sense``,
``plant_actuate``, ``plant_integrate``). A :class:`~nseca.control.pid.CompiledController`
runs inside one compiled loop (its kernel is the same function its Python ``step`` calls;
results are bit-identical to the Python path). The loop is one function of the kernels
(:func:`tick_loop`, the kernels passed as arguments), which numba cannot keep in its
on-disk cache; so each kernel the package runs has a cached loop of its own
(:func:`register_loop`: the force, virtual-muscle and motor-position controllers here,
the rig script in :mod:`nseca.sim.experiments.identify_rig`) and a fresh process loads
it instead of compiling the loop again (seconds per kernel); any other kernel runs in
:func:`tick_loop` itself, compiled on first use. Before the loop the controller's
:meth:`~nseca.control.pid.CompiledController.prepare` sees the first sample. Any other
:class:`~nseca.interface.Controller` runs through a
:class:`~nseca.actuator.stepper.SimulatedActuator` (read → step → command → advance).
Deterministic for a given seed.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import numba as nb
import numpy as np

from nseca.actuator import kernels as kn
from nseca.actuator.plant import Plant
from nseca.actuator.stepper import (
    PlantStepper,
    SimulatedActuator,
    plant_actuate,
    plant_integrate,
    plant_sense,
    plant_timing,
)
from nseca.control import force as _force
from nseca.control import position as _position
from nseca.control.pid import CompiledController
from nseca.control.rates import check_rates
from nseca.emulation import controller as _vm
from nseca.errors import DomainError, ParameterError
from nseca.interface import COMMAND, MEASUREMENT, SENSOR_CHANNELS, Controller
from nseca.sim.memory import check_run_memory
from nseca.sim.runlog import RunLog

#: RunLog columns of the sensor sample (:data:`~nseca.interface.SENSOR_CHANNELS`).
MEAS_COLUMNS = tuple(f"meas_{name}" for name in SENSOR_CHANNELS.fields)

M = MEASUREMENT.index
CMD = COMMAND.index
Y = kn.Y
DC = kn.DC


# inline: a cached loop that calls it with its kernels as globals holds no reference to
# the kernels' Python objects (numba refuses to cache those)
@nb.njit(cache=False, nogil=True, inline="always")
def tick_loop(kernel, reset_kernel, plant, control, logs, n_ticks):
    """The tick loop of a compiled controller: ``plant`` = the stepper's
    :meth:`~nseca.actuator.stepper.PlantStepper.tick_args`, ``control`` = the controller's
    (state, params, table, out, end) (``end``: :meth:`CompiledController.end_spec
    <nseca.control.pid.CompiledController.end_spec>`), ``logs`` = :func:`_log_buffers`.
    Returns (the first tick with a non-finite command or −1, the last row run: n_ticks,
    or ``end[1]`` ticks after the controller's output ``end[0]`` first exceeded 0.5)."""
    cstate, cparams, ctable, out, end = control
    log_y, log_meas, log_out, log_iref, log_x = logs
    y, p, sp, traj, noise, hist, delays, work, n_sub, h, dt = plant  # TICK_ARGS
    meas = np.zeros(log_meas.shape[1])
    end_output = int(end[0])
    last = n_ticks
    for k in range(n_ticks + 1):
        x_end = plant_sense(k, meas, y, p, sp, traj, noise, hist, delays, n_sub, dt)  # 1.
        if k == 0:
            reset_kernel(meas[M.t], k, meas, cstate, cparams, ctable)
        kernel(meas[M.t], k, meas, cstate, cparams, ctable, out)              # 2. control
        iref = plant_actuate(p, out[CMD.current], out[CMD.enabled])           # 3. actuate
        for q in range(y.shape[0]):
            log_y[k, q] = y[q]
        for q in range(meas.shape[0]):
            log_meas[k, q] = meas[q]
        for q in range(out.shape[0]):
            log_out[k, q] = out[q]
        log_iref[k] = iref
        log_x[k] = x_end
        if not abs(out[CMD.current]) < math.inf:  # NaN or ±inf: stop, as the Python path does
            return k, k
        if end_output >= 0 and last == n_ticks and out[end_output] > 0.5:
            last = min(n_ticks, k + int(end[1]))
        if k >= last:
            return -1, k
        plant_integrate(k, iref, out[CMD.enabled], y, p, traj, work, n_sub, h)  # 4.
    return -1, n_ticks


#: The generic loop (kept under its old name).
_run_compiled = tick_loop

#: Cached loops by (kernel, reset_kernel) (:func:`register_loop`).
_LOOPS: dict[tuple[Any, Any], Callable[..., int]] = {}


def register_loop(kernel: Any, reset_kernel: Any, loop: Callable[..., int]) -> None:
    """Run controllers with these kernels in ``loop(plant, control, logs, n_ticks)``
    (returning :func:`tick_loop`'s pair): a
    module-level ``@njit(cache=True)`` function that returns
    ``tick_loop(kernel, reset_kernel, plant, control, logs, n_ticks)`` with the kernels as
    its globals (so numba caches it; the same machine code as :func:`tick_loop`)."""
    _LOOPS[(kernel, reset_kernel)] = loop


def compiled_loop(kernel: Any, reset_kernel: Any) -> Callable[..., int]:
    """The loop ``(plant, control, logs, n_ticks) -> (first bad tick or −1, last row)``
    for these kernels: the registered cached one, else :func:`tick_loop` bound to
    them."""
    loop = _LOOPS.get((kernel, reset_kernel))
    if loop is not None:
        return loop
    return lambda plant, control, logs, n_ticks: tick_loop(kernel, reset_kernel, plant,
                                                           control, logs, n_ticks)


@nb.njit(cache=True, nogil=True)
def _force_loop(plant, control, logs, n_ticks):
    """:func:`tick_loop` of :class:`~nseca.control.force.ForceController` (cached)."""
    return tick_loop(_force.force_kernel, _force.force_reset, plant, control, logs, n_ticks)


@nb.njit(cache=True, nogil=True)
def _vm_loop(plant, control, logs, n_ticks):
    """:func:`tick_loop` of :class:`~nseca.emulation.VirtualMuscleController` (cached)."""
    return tick_loop(_vm.vm_kernel, _vm.vm_reset, plant, control, logs, n_ticks)


@nb.njit(cache=True, nogil=True)
def _position_loop(plant, control, logs, n_ticks):
    """:func:`tick_loop` of :class:`~nseca.control.position.MotorPositionController`
    (cached)."""
    return tick_loop(_position._kernel, _position._reset, plant, control, logs, n_ticks)


register_loop(_force.force_kernel, _force.force_reset, _force_loop)
register_loop(_vm.vm_kernel, _vm.vm_reset, _vm_loop)
register_loop(_position._kernel, _position._reset, _position_loop)


def _python_loop(stepper: PlantStepper, controller: Controller, n_ticks: int,
                 diag: tuple[str, ...], log_y: np.ndarray, log_meas: np.ndarray,
                 log_out: np.ndarray, log_iref: np.ndarray, log_x: np.ndarray) -> int:
    """The tick loop of a Python controller, through the Actuator seam (the same tick:
    ``read`` senses, ``advance`` actuates and integrates); ends as :func:`tick_loop` does
    on a compiled controller's end output. Returns the last row run."""
    act = SimulatedActuator.from_stepper(stepper)
    get_diag = getattr(controller, "last_diagnostics", None)
    end = _end_spec(controller)
    last = n_ticks
    for k in range(n_ticks + 1):
        sample = act.read()
        if k == 0:
            controller.reset(sample)
        cmd = controller.step(sample)
        act.command(cmd)
        log_y[k] = stepper.y
        log_meas[k] = stepper.measure()
        log_out[k, CMD.current] = cmd.current
        log_out[k, CMD.enabled] = 1.0 if cmd.enabled else 0.0
        if diag and get_diag is not None:
            log_out[k, COMMAND.size:] = get_diag()
        log_iref[k] = stepper.actuate(cmd.current, cmd.enabled)
        log_x[k] = stepper.x_end()
        if end[0] >= 0 and last == n_ticks and log_out[k, int(end[0])] > 0.5:
            last = min(n_ticks, k + int(end[1]))
        if k >= last:
            return k
        act.advance()
    return n_ticks


def _end_spec(controller: Any) -> np.ndarray:
    """The controller's end output and delay (:meth:`CompiledController.end_spec
    <nseca.control.pid.CompiledController.end_spec>`; none for other controllers)."""
    spec = getattr(controller, "end_spec", None)
    return spec() if callable(spec) else np.array([-1.0, 0.0])


def _log_buffers(n_rows: int, n_diag: int) -> tuple[np.ndarray, ...]:
    """Zeroed per-tick buffers: states, measurements, controller outputs (command,
    diagnostics), applied current reference, end position."""
    return (np.zeros((n_rows, kn.PLANT_STATE.size)), np.zeros((n_rows, MEASUREMENT.size)),
            np.zeros((n_rows, COMMAND.size + n_diag)), np.zeros(n_rows), np.zeros(n_rows))


def _row_bytes(n_diag: int) -> int:
    """Bytes per logged tick, counted generously: the loop's buffers, the stepper's
    per-tick noise and trajectory tables, the RunLog's columns and their derived copies."""
    loop = kn.PLANT_STATE.size + MEASUREMENT.size + COMMAND.size + n_diag + 2
    return 8 * (3 * loop + 64)


def _diag_names(controller: Any) -> tuple[str, ...]:
    names = getattr(controller, "output_names", None)
    if names is None:
        names = getattr(controller, "diagnostic_names", ())
    return tuple(names)


def simulate(plant: Plant, controller: Controller, duration: float, *,
             dt: float | None = None, substeps: int | str | None = None,
             initial_tension: float = 0.0, initial_state: np.ndarray | None = None,
             seed: int = 0, compiled: bool | None = None,
             meta: dict[str, Any] | None = None) -> RunLog:
    """Run ``controller`` against ``plant`` for ``duration`` seconds; return a RunLog.

    Parameters
    ----------
    plant:
        the true plant (profile, mechanism, friction, load).
    controller:
        a :class:`~nseca.interface.Controller`; a
        :class:`~nseca.control.pid.CompiledController` runs in the compiled loop unless
        ``compiled=False``.
    duration:
        simulated time [s]; N = round(duration/dt) control periods, N + 1 rows.
    dt, substeps:
        control period [s] and RK4 plant steps per period (defaults: the profile's
        ``mcu`` group: 1 ms, 3); ``substeps="auto"``: the profile's, or more if the
        plant's fast modes need it (Monte Carlo over stiffer variants).
    initial_tension:
        static initial state at this cable tension [N] (:meth:`Plant.initial_state`),
        unless ``initial_state`` (a full state vector) is given.
    seed:
        seed of the sensor noise.
    """
    if isinstance(duration, bool) or not isinstance(duration, (int, float)) or not (
            math.isfinite(duration) and duration > 0):
        raise ParameterError("duration", duration, "a finite time > 0 s")
    dt_, n_sub, _h = plant_timing(plant, dt, substeps)
    n_ticks = round(duration / dt_)
    if n_ticks < 1:
        raise ParameterError("duration", duration, f"≥ one control period ({dt_} s)")
    if not isinstance(controller, Controller):
        raise ParameterError("controller", controller,
                             "an object with reset(sample) and step(sample) (Controller)")
    check_rates(controller, dt_)  # the controller's (and its table's) period = the plant's
    diag = _diag_names(controller)
    check_run_memory(n_ticks + 1, _row_bytes(len(diag)), field="duration", value=duration,
                     per_unit=1.0 / dt_, unit="s")
    plant.check_load(n_ticks * dt_)
    use_compiled = isinstance(controller, CompiledController) if compiled is None else compiled
    if use_compiled and not isinstance(controller, CompiledController):
        raise ParameterError("compiled", compiled, "False for a non-compiled controller")
    stepper = PlantStepper(plant, dt=dt_, substeps=n_sub, initial_tension=initial_tension,
                           state=initial_state, seed=seed, duration_hint=n_ticks * dt_)
    stepper._ensure(n_ticks + 1)
    log_y, log_meas, log_out, log_iref, log_x = _log_buffers(n_ticks + 1, len(diag))
    wall0 = time.perf_counter()
    if use_compiled:
        c: CompiledController = controller  # type: ignore[assignment]
        c.state[:] = 0.0
        c.out[:] = 0.0
        c.prepare(stepper.measure().copy())  # the sample tick 0 of the loop senses
        bad, last = compiled_loop(c.kernel, c.reset_kernel)(
            stepper.tick_args(), (c.state, c.params, c.table, c.out, _end_spec(c)),
            (log_y, log_meas, log_out, log_iref, log_x), n_ticks)
        if bad >= 0:
            raise DomainError(f"the controller commanded a non-finite current "
                              f"{float(log_out[bad, CMD.current])!r} A at t = "
                              f"{bad * dt_:.6g} s")
    else:
        last = _python_loop(stepper, controller, n_ticks, diag, log_y, log_meas, log_out,
                            log_iref, log_x)
    wall = time.perf_counter() - wall0
    if last < n_ticks:  # the controller ended the run
        log_y, log_meas, log_out, log_iref, log_x = (
            a[:last + 1] for a in (log_y, log_meas, log_out, log_iref, log_x))
    return _make_log(plant, controller, dt_, n_sub, seed, log_y, log_meas, log_out, log_iref,
                     log_x, diag, wall, use_compiled, meta)


def _make_log(plant: Plant, controller: Any, dt: float, n_sub: int, seed: int,
              log_y: np.ndarray, log_meas: np.ndarray, log_out: np.ndarray,
              log_iref: np.ndarray, log_x: np.ndarray,
              diag: tuple[str, ...], wall: float, compiled: bool,
              meta: dict[str, Any] | None) -> RunLog:
    derived = np.zeros((log_y.shape[0], kn.DERIVED_COLUMNS.size))
    kn.derived_columns(log_y, plant.params, log_x, log_iref,
                       log_out[:, CMD.enabled].copy(), derived)
    cols: dict[str, np.ndarray] = {
        "t": np.arange(log_y.shape[0]) * dt,
        "cmd_current": log_out[:, CMD.current],
        "cmd_enabled": log_out[:, CMD.enabled],
        "i_ref": log_iref,
    }
    for name, column in zip(SENSOR_CHANNELS.fields, MEAS_COLUMNS, strict=True):
        cols[column] = log_meas[:, MEASUREMENT.offset(name)]
    cols.update({
        "theta": log_y[:, Y.theta], "omega": log_y[:, Y.omega],
        "current": log_y[:, Y.current], "voltage": derived[:, DC.voltage],
        "drv_int": log_y[:, Y.drv_int],
        "xi": log_y[:, Y.xi], "spring_deflection": plant.mechanism.b - log_y[:, Y.xi],
        "extension": derived[:, DC.extension], "spring_tension": derived[:, DC.spring_tension],
        "tension": derived[:, DC.tension], "cable_stretch": derived[:, DC.cable_stretch],
        "x_end": log_x,
        "v_end": (log_y[:, Y.v_end] if plant.load.dynamic
                  else _v_end(plant, log_y.shape[0], dt)),
    })
    energy = kn.PLANT_STATE.start_of(kn.PLANT_ENERGY)
    for i, name in enumerate(kn.PLANT_ENERGY.names):
        cols[name] = log_y[:, energy + i]
    cols["stored"] = derived[:, DC.stored]
    for q, name in enumerate(diag):
        cols[f"ctrl_{name}"] = log_out[:, COMMAND.size + q]
    m = {"dt": dt, "substeps": n_sub, "plant_step": dt / n_sub, "seed": seed,
         "controller": type(controller).__name__, "compiled": compiled,
         "wall_time": wall, "plant": plant.to_dict()}
    if meta:
        m.update(meta)
    return RunLog(cols, m)


def _v_end(plant: Plant, n_rows: int, dt: float) -> np.ndarray:
    return plant.load.sample(np.arange(n_rows) * dt)[:, kn.LS.v_end]
