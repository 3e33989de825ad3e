"""Rates checked where a controller meets a plant (docs/architecture.md,
"The controller–actuator seam").

A discrete controller is built for one control period: its PID integrates and
differentiates with that step, and its per-tick table (references, feedforward) has one
row per period, indexed by tick k = round(t/dt). Run on a plant ticking at another period
it would play its table at the wrong speed and integrate with the wrong step, silently.
So:

* a controller declares its period as ``dt`` [s] (:class:`~nseca.interface.Controller`;
  every controller of nseca does, a wrapper such as
  :class:`~nseca.sim.experiments.faults.SensorFault` is looked through to the controller
  it wraps, its ``controller`` attribute);
* a per-tick table declares the period it was sampled at: :class:`SampledTable`, what
  :func:`nseca.control.reference.build_table` returns. A
  :class:`~nseca.control.pid.CompiledController` keeps a contiguous float64 view of the
  table it was given, and that view's ``base`` is the :class:`SampledTable`, so the
  period is still found on ``controller.table``;
* :func:`check_rates` refuses, before any work, a controller or a table whose period is
  not the plant's control period, with a :class:`~nseca.errors.ParameterError` naming
  both values. :func:`nseca.sim.engine.simulate` calls it.

A controller or table that declares no period is not checked (nothing to compare).
Periods agree when they are equal to a relative 1e-9 (``1/1000`` and ``0.001``).
"""

from __future__ import annotations

import math
import numbers
from typing import Any

import numpy as np

from nseca.errors import ParameterError

#: Relative tolerance of two equal periods.
RATE_TOLERANCE = 1e-9


class SampledTable(np.ndarray):
    """A per-tick table (rows = control ticks) that knows the period ``dt`` [s] it was
    sampled at. It owns its data (so views of it, such as the contiguous copy-free view a
    :class:`~nseca.control.pid.CompiledController` keeps, have it as their ``base``);
    slices keep ``dt``; it pickles with ``dt``."""

    dt: float | None

    def __new__(cls, data: Any, dt: float) -> SampledTable:
        src = np.asarray(data, dtype=np.float64)
        obj = np.ndarray.__new__(cls, src.shape, dtype=np.float64)
        obj[...] = src
        obj.dt = check_period("dt", dt, "SampledTable")
        return obj

    def __array_finalize__(self, obj: Any) -> None:
        self.dt = getattr(obj, "dt", None)

    def __reduce__(self):
        fn, args, state = super().__reduce__()
        return fn, args, (state, self.dt)

    def __setstate__(self, state):
        base, dt = state
        super().__setstate__(base)
        self.dt = dt


def check_period(field: str, value: Any, owner: str | None = None) -> float:
    """``value`` as a float if it is a finite period > 0 s, else ParameterError."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not (
            math.isfinite(value) and value > 0):
        raise ParameterError(field, value, "a control period > 0 s", owner=owner)
    return float(value)


def table_period(table: Any) -> float | None:
    """The period [s] a per-tick table was sampled at, or None if it does not say (the
    table itself or the array it is a view of is a :class:`SampledTable`)."""
    for obj in (table, getattr(table, "base", None)):
        if isinstance(obj, SampledTable) and obj.dt is not None:
            return float(obj.dt)
    return None


def controller_period(controller: Any) -> float | None:
    """The period [s] ``controller`` declares (its ``dt``; for a wrapper without one, the
    wrapped ``controller``'s), or None."""
    seen = set()
    c = controller
    while c is not None and id(c) not in seen:
        seen.add(id(c))
        dt = getattr(c, "dt", None)
        if isinstance(dt, numbers.Real) and not isinstance(dt, bool):
            return float(dt)
        c = getattr(c, "controller", None)
    return None


def same_period(a: float, b: float) -> bool:
    """Whether two periods agree (relative :data:`RATE_TOLERANCE`)."""
    return math.isclose(a, b, rel_tol=RATE_TOLERANCE, abs_tol=0.0)


def check_table(table: Any, dt: float, *, owner: str | None = None,
                what: str = "the control period") -> None:
    """Refuse a table sampled at another period than ``dt`` [s] (if it declares one)."""
    t_dt = table_period(table)
    if t_dt is not None and not same_period(t_dt, dt):
        raise ParameterError(
            "table.dt", t_dt,
            f"{what} {dt:g} s (the table was sampled every {t_dt:g} s and would play at "
            f"{t_dt / dt:.4g}× its speed; rebuild it with dt = {dt:g} s)", owner=owner)


def check_rates(controller: Any, dt: float, *, owner: str | None = "simulate") -> None:
    """Refuse ``controller`` on a plant whose control period is ``dt`` [s] when the
    controller, or the per-tick table it runs on, declares another period.

    The :class:`~nseca.errors.ParameterError` names both: e.g. ``simulate.controller.dt =
    0.002 is not allowed: must be the plant's control period 0.001 s (ForceController was
    built for a 0.002 s period: its table would play at 2× its speed ...)``.
    """
    dt = check_period("dt", dt, owner)
    name = type(controller).__name__
    c_dt = controller_period(controller)
    if c_dt is not None and not same_period(c_dt, dt):
        raise ParameterError(
            "controller.dt", c_dt,
            f"the plant's control period {dt:g} s ({name} was built for a {c_dt:g} s "
            f"period: its table would play at {c_dt / dt:.4g}× its speed and its PID "
            f"would integrate with the wrong step; build it with dt = {dt:g} s or simulate "
            f"with dt = {c_dt:g} s)", owner=owner)
    seen = set()
    c = controller
    while c is not None and id(c) not in seen:  # the controller and what it wraps
        seen.add(id(c))
        tab = getattr(c, "table", None)
        if tab is not None:
            check_table(tab, dt, owner=owner, what=f"{name}'s and the plant's control period")
        c = getattr(c, "controller", None)
