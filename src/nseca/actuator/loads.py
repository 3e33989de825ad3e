"""What the cable's end is attached to (the load), SI units.

Sign convention (docs/conventions.md, "Signs"): the end position ``x`` is the actuator
length change Δl_mt [m], growing when the cable is pulled out; the cable tension pulls the
end inward.

* :class:`FixedEnd` — isometric: the end is clamped at ``position``.
* :class:`PrescribedEnd` — the end follows a length trajectory (the arm moving): sampled
  arrays ``(t, x)`` (interpolated by a C² cubic spline, velocity its derivative) or a
  callable ``x(t)`` (optional ``velocity(t)``; else a central difference).
* :class:`MassSpringLoad` — a mass ``m`` on a spring ``k_L`` (rest position ``x0``) and
  damper ``c_L``, plus an optional external force profile: m·ẍ = F_ext − F + k_L(x0 − x)
  − c_L·ẋ.
* :class:`ExternalForce` — an external force profile on a (small) end mass: a
  :class:`MassSpringLoad` without spring.

Force profiles: a constant, sampled arrays ``(t, F)`` (linear interpolation) or a
callable ``F(t)``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.interpolate import CubicSpline

from nseca.errors import DomainError, ParameterError, finite_real
from nseca.layout import Layout

TimeFunction = Callable[[np.ndarray], np.ndarray]

#: One row of :meth:`Load.sample`: end position [m], end velocity [m/s] (kinematic loads)
#: and the external force on a dynamic load [N].
LOAD_SAMPLE = Layout("LoadSample", ["x_end", "v_end", "f_ext"])
LS = LOAD_SAMPLE.index


def _call_vectorized(fn: Callable, t: np.ndarray, name: str) -> np.ndarray:
    try:
        out = np.asarray(fn(t), dtype=float)
        if out.shape == t.shape:
            return out
    except (TypeError, ValueError):
        pass
    out = np.array([float(fn(float(x))) for x in t])
    if out.shape != t.shape:
        raise ParameterError(name, fn, "a function of time returning one value per time")
    return out


def _time_arrays(t: Any, x: Any, owner: str, name: str) -> tuple[np.ndarray, np.ndarray]:
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    if t.ndim != 1 or x.shape != t.shape or t.size < 2:
        raise ParameterError(name, f"arrays of shapes {t.shape}, {x.shape}",
                             "two 1-D arrays (t, value) of equal length ≥ 2", owner=owner)
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(x))):
        raise ParameterError(name, "non-finite samples", "finite times and values", owner=owner)
    if np.any(np.diff(t) <= 0):
        raise ParameterError(f"{name}.t", t, "strictly increasing times", owner=owner)
    return t, x


@dataclass(frozen=True)
class ForceProfile:
    """An external force F(t) [N]: constant, sampled (t, F) or callable."""

    value: Any = 0.0

    def __post_init__(self) -> None:
        v = self.value
        if callable(v):
            return
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            if not math.isfinite(float(v)):
                raise ParameterError("force", v, "a finite force in N", owner="ForceProfile")
            return
        if isinstance(v, (tuple, list)) and len(v) == 2:
            _time_arrays(v[0], v[1], "ForceProfile", "force")
            return
        raise ParameterError("force", v, "a number, a (t, F) pair of arrays or a callable F(t)",
                             owner="ForceProfile")

    def __call__(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        v = self.value
        if callable(v):
            return _call_vectorized(v, t, "force")
        if isinstance(v, (int, float)):
            return np.full_like(t, float(v))
        tt, ff = _time_arrays(v[0], v[1], "ForceProfile", "force")
        return np.interp(t, tt, ff)

    def check_covers(self, duration: float) -> None:
        v = self.value
        if isinstance(v, (tuple, list)):
            tt = np.asarray(v[0], dtype=float)
            if tt[0] > 0.0 or tt[-1] < duration:
                raise ParameterError("force.t", (tt[0], tt[-1]),
                                     f"samples covering [0, {duration}] s", owner="ForceProfile")


class Load:
    """Base class of cable-end loads."""

    #: True when the end is a mass whose motion is integrated.
    dynamic: bool = False

    def initial_position(self) -> float:
        """End position [m] at t = 0."""
        raise NotImplementedError

    def sample(self, t: np.ndarray) -> np.ndarray:
        """(len(t), :data:`LOAD_SAMPLE`.size) array of (x_end, v_end, f_ext) at times ``t``
        [s]."""
        raise NotImplementedError

    def mass_spring(self) -> tuple[float, float, float, float]:
        """(mass, stiffness, damping, rest position) of a dynamic load."""
        return (1.0, 0.0, 0.0, 0.0)

    def position_range(self, duration: float) -> tuple[float, float]:
        """Lowest and highest end position over [0, duration] (kinematic loads)."""
        x = self.sample(np.linspace(0.0, duration, 2001))[:, LS.x_end]
        return float(x.min()), float(x.max())

    def validate(self, duration: float) -> None:
        """Raise before a run if the load cannot be evaluated over [0, duration] s."""

    def to_dict(self) -> dict[str, Any]:
        return {"type": type(self).__name__}


@dataclass(frozen=True)
class FixedEnd(Load):
    """Isometric: the cable end clamped at ``position`` [m]."""

    position: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "position",
                           finite_real("FixedEnd", "position", self.position, "in m"))

    def initial_position(self) -> float:
        return float(self.position)

    def sample(self, t: np.ndarray) -> np.ndarray:
        out = np.zeros((len(t), LOAD_SAMPLE.size))
        out[:, LS.x_end] = self.position
        return out

    def position_range(self, duration: float) -> tuple[float, float]:
        return float(self.position), float(self.position)

    def to_dict(self) -> dict[str, Any]:
        return {"type": "FixedEnd", "position": self.position}


@dataclass(frozen=True)
class PrescribedEnd(Load):
    """The end follows a length trajectory x(t) [m].

    ``trajectory``: a ``(t, x)`` pair of arrays (C² cubic spline through the samples,
    natural ends; held constant outside) or a callable ``x(t)``; ``velocity``: optional
    callable ẋ(t) for a callable trajectory (else a central difference, step 1e-6 s).
    """

    trajectory: Any
    velocity: Any = None
    _spline: Any = field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        tr = self.trajectory
        if callable(tr):
            if self.velocity is not None and not callable(self.velocity):
                raise ParameterError("velocity", self.velocity, "a callable v(t) or None",
                                     owner="PrescribedEnd")
            return
        if isinstance(tr, (tuple, list)) and len(tr) == 2:
            t, x = _time_arrays(tr[0], tr[1], "PrescribedEnd", "trajectory")
            object.__setattr__(self, "_spline", CubicSpline(t, x, bc_type="natural"))
            return
        raise ParameterError("trajectory", tr, "a (t, x) pair of arrays or a callable x(t)",
                             owner="PrescribedEnd")

    def _t_range(self) -> tuple[float, float] | None:
        if self._spline is None:
            return None
        return float(self._spline.x[0]), float(self._spline.x[-1])

    def sample(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        out = np.zeros((len(t), LOAD_SAMPLE.size))
        if self._spline is not None:
            t0, t1 = self._t_range()
            tc = np.clip(t, t0, t1)
            out[:, LS.x_end] = self._spline(tc)
            out[:, LS.v_end] = np.where((t >= t0) & (t <= t1), self._spline(tc, 1), 0.0)
        else:
            out[:, LS.x_end] = _call_vectorized(self.trajectory, t, "trajectory")
            if self.velocity is not None:
                out[:, LS.v_end] = _call_vectorized(self.velocity, t, "velocity")
            else:
                dt = 1e-6
                out[:, LS.v_end] = (_call_vectorized(self.trajectory, t + dt, "trajectory")
                             - _call_vectorized(self.trajectory, t - dt, "trajectory")) / (2 * dt)
        if not np.all(np.isfinite(out)):
            raise DomainError("PrescribedEnd: the trajectory gives non-finite values")
        return out

    def initial_position(self) -> float:
        return float(self.sample(np.array([0.0]))[0, LS.x_end])

    def validate(self, duration: float) -> None:
        rng = self._t_range()
        if rng is not None and (rng[0] > 0.0 or rng[1] < duration):
            raise ParameterError("trajectory.t", rng, f"samples covering [0, {duration}] s",
                                 owner="PrescribedEnd")
        self.sample(np.linspace(0.0, duration, 11))

    def position_range(self, duration: float) -> tuple[float, float]:
        t = np.linspace(0.0, duration, 4001)
        if self._spline is not None:
            t = np.union1d(t, self._spline.x[self._spline.x <= duration])
        x = self.sample(t)[:, LS.x_end]
        return float(x.min()), float(x.max())

    def to_dict(self) -> dict[str, Any]:
        return {"type": "PrescribedEnd",
                "trajectory": "samples" if self._spline is not None else "callable"}


@dataclass(frozen=True)
class MassSpringLoad(Load):
    """A mass [kg] on a spring [N/m] and damper [N·s/m] with rest position [m], plus an
    external force profile [N]: m·ẍ = F_ext(t) − F + k_L(x0 − x) − c_L·ẋ.

    ``initial_position`` defaults to the rest position; the mass starts at rest.
    """

    mass: float = 0.1
    stiffness: float = 0.0
    damping: float = 0.0
    rest_position: float = 0.0
    force: Any = 0.0
    start_position: float | None = None
    dynamic = True

    def __post_init__(self) -> None:
        owner = type(self).__name__
        for name, lo, open_ in (("mass", 0.0, True), ("stiffness", 0.0, False),
                                ("damping", 0.0, False)):
            v = getattr(self, name)
            if (isinstance(v, bool) or not isinstance(v, (int, float))
                    or not math.isfinite(v) or (v <= lo if open_ else v < lo)):
                raise ParameterError(name, v, f"finite, {'>' if open_ else '≥'} {lo}",
                                     owner=owner)
        object.__setattr__(self, "rest_position",
                           finite_real(owner, "rest_position", self.rest_position, "in m"))
        if self.start_position is not None:
            object.__setattr__(self, "start_position", finite_real(
                owner, "start_position", self.start_position, "in m, or None"))
        if not isinstance(self.force, ForceProfile):
            object.__setattr__(self, "force", ForceProfile(self.force))

    def initial_position(self) -> float:
        return float(self.rest_position if self.start_position is None else self.start_position)

    def sample(self, t: np.ndarray) -> np.ndarray:
        out = np.zeros((len(t), LOAD_SAMPLE.size))
        out[:, LS.f_ext] = self.force(np.asarray(t, dtype=float))
        return out

    def mass_spring(self) -> tuple[float, float, float, float]:
        return (float(self.mass), float(self.stiffness), float(self.damping),
                float(self.rest_position))

    def validate(self, duration: float) -> None:
        self.force.check_covers(duration)
        f = self.force(np.linspace(0.0, duration, 11))
        if not np.all(np.isfinite(f)):
            raise DomainError(f"{type(self).__name__}: the force profile is not finite")

    def position_range(self, duration: float) -> tuple[float, float]:
        x = self.initial_position()
        return x, x

    def to_dict(self) -> dict[str, Any]:
        return {"type": type(self).__name__, "mass": self.mass, "stiffness": self.stiffness,
                "damping": self.damping, "rest_position": self.rest_position}


@dataclass(frozen=True)
class ExternalForce(MassSpringLoad):
    """An external force profile F_ext(t) [N] acting on the end mass (default 50 g: the
    load cell and its shackle), damping [N·s/m]; no spring."""

    mass: float = 0.05
