"""High-accuracy reference for the engine: the same plant equations integrated by
scipy's ``solve_ivp`` (Radau, rtol 1e-10 by default), the command held piecewise
constant per control period (each period is one ``solve_ivp`` call, so the command
steps are integration boundaries, as in the engine).

* :func:`replay_reference` — open loop: integrate a given per-tick current reference
  sequence (e.g. the ``i_ref`` column of an engine RunLog) and return the states at
  the ticks. This isolates the integrator error from the controller.
* :func:`simulate_reference` — closed loop: the controller in the loop with the same
  sensor model (same noise for the same seed), the plant advanced by ``solve_ivp``.
  The benchmark's baseline.
* :class:`CurrentReplay` — a compiled controller that outputs a per-tick current table.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numba as nb
import numpy as np
from scipy.integrate import solve_ivp

from nseca.actuator import kernels as kn
from nseca.actuator.plant import Plant
from nseca.control.pid import CompiledController, table_row
from nseca.errors import ConvergenceError, ParameterError
from nseca.interface import COMMAND, Controller
from nseca.layout import Layout
from nseca.sim import engine
from nseca.sim.runlog import RunLog

#: Absolute tolerances per state (scaled to each state's size; rtol does the rest).
ATOL = kn.PLANT_STATE.pack({
    "theta": 1e-9, "omega": 1e-7, "current": 1e-12, "drv_int": 1e-15, "xi": 1e-14,
    "x_end": 1e-14, "v_end": 1e-12, "e_in": 1e-13, "w_out": 1e-13, "d_copper": 1e-13,
    "d_motor": 1e-13, "d_gear": 1e-13, "d_pulley": 1e-13})
LS = kn.LS
CMD = COMMAND.index
#: The per-tick table of :class:`CurrentReplay`.
REPLAY_TABLE = Layout("ReplayTable", ["current"])
RT = REPLAY_TABLE.index


def _fun(plant: Plant, iref: float, enabled: float = 1.0):
    p = plant.params
    load = plant.load
    dy = kn.PLANT_STATE.zeros()

    def f(t: float, y: np.ndarray) -> np.ndarray:
        row = load.sample(np.array([t]))[0]
        kn.rhs(y, p, iref, row[LS.x_end], row[LS.v_end], row[LS.f_ext], dy, enabled)
        return dy.copy()

    return f


def _integrate_period(plant: Plant, y: np.ndarray, t0: float, t1: float, iref: float,
                      rtol: float, method: str, enabled: float = 1.0) -> np.ndarray:
    sol = solve_ivp(_fun(plant, iref, enabled), (t0, t1), y, method=method, rtol=rtol, atol=ATOL,
                    t_eval=None, dense_output=False)
    if not sol.success:
        raise ConvergenceError(f"solve_ivp ({method}) failed on [{t0:.6g}, {t1:.6g}] s: "
                               f"{sol.message}; state {y.tolist()}")
    return sol.y[:, -1]


def replay_reference(plant: Plant, i_ref: np.ndarray, dt: float, initial_state: np.ndarray,
                     *, rtol: float = 1e-10, method: str = "Radau") -> np.ndarray:
    """States (len(i_ref), PLANT_STATE.size) at ticks 0..N−1 from integrating the plant with current
    reference ``i_ref[k]`` [A] held over [k·dt, (k+1)·dt) (the last value is not used)."""
    i_ref = np.asarray(i_ref, dtype=float)
    if i_ref.ndim != 1 or i_ref.size < 2 or not np.all(np.isfinite(i_ref)):
        raise ParameterError("i_ref", i_ref.shape, "≥ 2 finite currents, one per tick")
    if not (rtol > 0 and math.isfinite(dt) and dt > 0):
        raise ParameterError("(dt, rtol)", (dt, rtol), "positive")
    out = np.zeros((i_ref.size, kn.PLANT_STATE.size))
    y = np.array(initial_state, dtype=float)
    out[0] = y
    for k in range(i_ref.size - 1):
        y = _integrate_period(plant, y, k * dt, (k + 1) * dt, float(i_ref[k]), rtol, method)
        out[k + 1] = y
    return out


class _ReferenceStepper(engine.PlantStepper):
    """A PlantStepper whose advance() is solve_ivp over one control period."""

    rtol = 1e-10
    method = "Radau"

    def advance(self, current: float, enabled: bool = True) -> float:
        self.measure()
        self._ensure(self.k + 2)
        iref = self.actuate(current, enabled)
        self.y = _integrate_period(self.plant, self.y, self.k * self.dt, (self.k + 1) * self.dt,
                                   iref, self.rtol, self.method, 1.0 if enabled else 0.0)
        self.k += 1
        return iref


def simulate_reference(plant: Plant, controller: Controller, duration: float, *,
                       dt: float | None = None, initial_tension: float = 0.0,
                       initial_state: np.ndarray | None = None, seed: int = 0,
                       rtol: float = 1e-10, method: str = "Radau") -> RunLog:
    """Closed-loop run like :func:`~nseca.sim.engine.simulate`, the plant integrated by
    ``solve_ivp`` (same sensors, same noise for the same seed)."""
    dt_ = plant.profile.control_period if dt is None else float(dt)
    n_ticks = round(duration / dt_)
    if n_ticks < 1:
        raise ParameterError("duration", duration, f"≥ one control period ({dt_} s)")
    plant.check_load(n_ticks * dt_)
    stepper = _ReferenceStepper(plant, dt=dt_, initial_tension=initial_tension,
                                state=initial_state, seed=seed, duration_hint=n_ticks * dt_)
    stepper.rtol = rtol
    stepper.method = method
    diag = engine._diag_names(controller)
    log_y, log_meas, log_out, log_iref, log_x = engine._log_buffers(n_ticks + 1, len(diag))
    wall0 = time.perf_counter()
    engine._python_loop(stepper, controller, n_ticks, diag, log_y, log_meas, log_out,
                        log_iref, log_x)
    wall = time.perf_counter() - wall0
    meta: dict[str, Any] = {"integrator": f"solve_ivp {method} rtol={rtol}"}
    return engine._make_log(plant, controller, dt_, stepper.n_sub, seed, log_y, log_meas, log_out,
                            log_iref, log_x, diag, wall, False, meta)


@nb.njit(cache=True)
def _replay_kernel(t, k, meas, state, params, table, out):
    out[CMD.current] = table[table_row(table, k), RT.current]
    out[CMD.enabled] = 1.0


@nb.njit(cache=True)
def _replay_reset(t, k, meas, state, params, table):
    pass


class CurrentReplay(CompiledController):
    """Outputs ``currents[k]`` [A] at tick k (held after the end): open-loop commands."""

    def __init__(self, currents: np.ndarray, dt: float) -> None:
        c = np.asarray(currents, dtype=float)
        if c.ndim != 1 or c.size < 1 or not np.all(np.isfinite(c)):
            raise ParameterError("currents", c.shape, "a 1-D array of finite currents",
                                 owner="CurrentReplay")
        super().__init__(_replay_kernel, _replay_reset, np.zeros(1), 1, dt, c[:, None])
