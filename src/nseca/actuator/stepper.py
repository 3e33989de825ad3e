"""Tick-by-tick stepping of the plant: one control period at a time under a held command.

:class:`PlantStepper` holds the true state, the sampled load, the sensor noise and the
sensor history, and integrates the plant's equations (:mod:`nseca.actuator.kernels`,
fixed-step RK4, Eq. 14, 17–23) over one control period. It is the machinery under both
:class:`~nseca.actuator.plant.SimulatedActuator` (the hardware-style loop) and the
engine's :func:`nseca.sim.engine.simulate`. SI units.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from nseca.actuator import kernels as kn
from nseca.errors import DomainError, ParameterError

if TYPE_CHECKING:
    from nseca.actuator.plant import Plant


def plant_timing(plant: Plant, dt: float | None, substeps: int | str | None
            ) -> tuple[float, int, float]:
    """(control period, plant steps per period, plant step) — validated, and the plant step
    checked against the integrator's stability region (:meth:`Plant.check_step`)."""
    dt = plant.profile.control_period if dt is None else dt
    if isinstance(dt, bool) or not isinstance(dt, (int, float)) or not (math.isfinite(dt)
                                                                       and dt > 0):
        raise ParameterError("dt", dt, "a control period > 0 s")
    n = plant.profile.mcu.plant_substeps if substeps is None else substeps
    if isinstance(n, str) and n == "auto":
        n = plant.stable_substeps(float(dt))
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ParameterError("substeps", n, "an integer ≥ 1 (plant steps per control period) "
                             "or 'auto'")
    h = dt / int(n)
    plant.check_step(h)
    return float(dt), int(n), h


class PlantStepper:
    """Tick-by-tick stepping of a :class:`Plant` (used by :class:`SimulatedActuator` and
    :func:`simulate`): holds the true state, the sampled load, the noise and the sensor
    history. Extends its precomputed arrays when run past ``duration_hint``."""

    def __init__(self, plant: Plant, *, dt: float | None = None,
                 substeps: int | str | None = None,
                 initial_tension: float = 0.0, state: np.ndarray | None = None,
                 seed: int = 0, duration_hint: float = 10.0) -> None:
        self.plant = plant
        self.dt, self.n_sub, self.h = plant_timing(plant, dt, substeps)
        self.p = plant.params
        self.sp = plant.sensor_params
        self.delays = np.array(plant.sensor_delays, dtype=np.int64)
        if state is None:
            self.y = plant.initial_state(initial_tension)
        else:
            self.y = np.array(state, dtype=float).copy()
            if self.y.shape != (kn.NY,) or not np.all(np.isfinite(self.y)):
                raise ParameterError("state", self.y.shape, f"{kn.NY} finite values")
        self.k = 0
        self._rng = np.random.default_rng(seed)
        self._n_ticks = 0
        self.traj = np.zeros((1, 3))
        self.noise = np.zeros((0, 3))
        self.hist = np.zeros((0, 4))
        self._ensure(max(1, math.ceil(duration_hint / self.dt - 1e-9)) + 1)
        self._work = np.zeros((6, kn.NY))
        self._meas = np.zeros(kn.NMEAS)
        self._measured_k = -1

    def _ensure(self, n_ticks: int) -> None:
        """Make the arrays cover ticks 0..n_ticks (load grid of h/2 up to t = n_ticks·dt)."""
        if n_ticks <= self._n_ticks:
            return
        if self._n_ticks:
            n_ticks = max(n_ticks, 2 * self._n_ticks)  # grow geometrically when stepping on
        t_grid = np.arange(2 * self.n_sub * n_ticks + 1) * (0.5 * self.h)
        self.traj = np.ascontiguousarray(self.plant.load.sample(t_grid))
        extra = n_ticks + 1 - self.noise.shape[0]
        self.noise = np.vstack([self.noise, self._rng.standard_normal((extra, 3))])
        self.hist = np.vstack([self.hist, np.zeros((extra, 4))])
        self._n_ticks = n_ticks

    @property
    def t(self) -> float:
        return self.k * self.dt

    def x_end(self) -> float:
        """Cable-end position now [m]."""
        if self.plant.load.dynamic:
            return float(self.y[kn.Y_X])
        return float(self.traj[2 * self.n_sub * self.k, 0])

    def measure(self) -> np.ndarray:
        """Sensor sample at the current tick (computed once per tick)."""
        if self._measured_k != self.k:
            self._ensure(self.k + 1)
            kn.measure_tick(self.y, self.p, self.sp, self.traj, self.noise, self.hist,
                           self.delays, self.k, 2 * self.n_sub * self.k, self.dt, self._meas)
            self._measured_k = self.k
        return self._meas

    def advance(self, current: float, enabled: bool = True) -> float:
        """Integrate one control period with the command; returns the applied i_ref."""
        if not math.isfinite(current):
            raise DomainError(f"the controller commanded a non-finite current {current!r} A "
                              f"at t = {self.t:.6g} s")
        self.measure()  # the sample of this tick must exist before time moves on
        self._ensure(self.k + 2)
        iref = kn.applied_current(self.p, float(current), 1.0 if enabled else 0.0)
        kn.rk4_steps(self.y, self.p, iref, self.traj, 2 * self.n_sub * self.k, self.h,
                     self.n_sub, self._work, 1.0 if enabled else 0.0)
        self.k += 1
        return iref
