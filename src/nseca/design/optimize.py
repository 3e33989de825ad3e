"""Continuous constrained design of the mechanism (k, a, b, and c on request).

Minimizes the RMSE between the mechanism's cable tension F_c(Δl) (Eq. 9–14) and the
muscle's passive force over the fit range (:mod:`nseca.design.target`), subject to the
bounds of :class:`~nseca.design.bounds.DesignBounds`:

- box bounds on k, a, b, c (a ≥ a_min: the minimum pulley spacing);
- size envelope: a ≤ a_max, b + c ≤ height_max;
- stroke Δl(0) ≥ hi (the mechanism must reach the end of the fit range);
- spring deflection over the fit range b − ξ(hi) ≤ max_deflection;
- peak tension over the fit range F_c(hi) ≤ capacity;
- the hardware (:meth:`DesignBounds.for_hardware`): b ≤ sensor_travel (a box bound) and the
  tension at full compression F_c(0) ≥ min_peak_tension.

Method: seeded multi-start SLSQP (scipy) on the parameters scaled to [0, 1]. The starts are
the centre of the box plus ``n_starts − 1`` (default 3; ``n_starts`` in [1, 64]) points drawn by
``numpy.random.default_rng(seed)``, so a seed gives the same design every time. For speed
the objective evaluates the curve parametrically — F_c(ξ) and Δl(ξ) on a fixed ξ grid
through the mechanism's API, F_c interpolated linearly at the target extensions (error ≤ 3e-5 of
the peak tension) — while the reported metrics are recomputed exactly through
:meth:`TriangularSpringMechanism.tension_from_extension`.

Before optimizing, the fit range is checked against the largest stroke the bounds allow
(:meth:`DesignBounds.max_stroke`): beyond it no design exists and a DomainError says so.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Iterable

import numpy as np
from scipy.optimize import minimize

from nseca.design.bounds import DesignBounds
from nseca.design.metrics import DEFAULT_POINTS, check_points, evaluate_fit
from nseca.design.ranges import FitRange, default_fit_range
from nseca.design.result import DesignResult
from nseca.design.target import passive_force, validate_target
from nseca.errors import DomainError, ParameterError
from nseca.mechanism import TriangularSpringMechanism
from nseca.muscle import Muscle

#: ξ samples (fraction of b) for the parametric curve inside the objective; denser near
#: ξ = 0 (the stiff end of the curve).
_XI_FRACTIONS = 1.0 - np.cos(np.linspace(0.0, np.pi / 2, 320))
#: Constraint slack (relative) under which a constraint is reported active.
ACTIVE_TOL = 1e-5
#: Constraint violation (relative) tolerated in the optimizer's answer.
_FEAS_TOL = 1e-7
#: Allowed numbers of SLSQP starts: one start takes ≈ 0.1–1 s; 4 (the default) already
#: finds the same optimum from different seeds, 64 is ample for a search, and more would
#: run for minutes without improving the design.
STARTS_RANGE = (1, 64)


def check_starts(n_starts: object, seed: object = 0) -> None:
    """ParameterError unless ``n_starts`` is an integer in :data:`STARTS_RANGE` and ``seed``
    an integer ≥ 0 (checked before any work)."""
    lo, hi = STARTS_RANGE
    if isinstance(n_starts, bool) or not isinstance(n_starts, (int, np.integer)) \
            or not lo <= n_starts <= hi:
        raise ParameterError("n_starts", n_starts,
                             f"an integer in [{lo}, {hi}] (optimizer starts; default 4)")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ParameterError("seed", seed, "an integer >= 0")


class _Problem:
    """The scaled optimization problem for one target curve and one set of bounds."""

    def __init__(self, extension: np.ndarray, target: np.ndarray, bounds: DesignBounds):
        self.dl = extension
        self.target = target
        self.bounds = bounds
        self.names = bounds.variables
        self.lo = np.array([bounds.box(n)[0] for n in self.names])
        self.span = np.array([bounds.box(n)[1] - bounds.box(n)[0] for n in self.names])
        self.hi_dl = float(extension[-1])
        self.scale = max(float(np.sqrt(np.mean(target * target))), 1e-9)
        self._last: tuple[bytes, tuple] | None = None

    def params(self, x: np.ndarray) -> dict[str, float]:
        p = dict(zip(self.names, self.lo + np.clip(x, 0.0, 1.0) * self.span, strict=True))
        p.setdefault("c", self.bounds.c_min)
        return {k: float(v) for k, v in p.items()}

    def mechanism(self, x: np.ndarray) -> TriangularSpringMechanism:
        p = self.params(x)
        return TriangularSpringMechanism(p["k"], p["a"], p["b"], p["c"])

    def curve(self, x: np.ndarray) -> tuple[TriangularSpringMechanism, np.ndarray, np.ndarray]:
        """Mechanism, and its (Δl, F_c) sampled on the ξ grid, Δl ascending (cached: SLSQP
        asks for the objective and the constraints at the same point)."""
        key = np.asarray(x, dtype=float).tobytes()
        if self._last is not None and self._last[0] == key:
            return self._last[1]
        mech = self.mechanism(x)
        xi = mech.b * _XI_FRACTIONS
        value = (mech, mech.extension(xi)[::-1], mech.tension(xi)[::-1])
        self._last = (key, value)
        return value

    def objective(self, x: np.ndarray) -> float:
        """Mean squared error / scale² (the RMSE², made dimensionless)."""
        _, e, f = self.curve(x)
        err = np.interp(self.dl, e, f) - self.target  # past the stroke: held at the peak
        return float(np.mean(err * err)) / self.scale**2

    def constraints(self, x: np.ndarray) -> np.ndarray:
        """Scaled inequality constraints, feasible where all are ≥ 0 (order:
        :meth:`constraint_names`). F_c(hi) and ξ(hi) are interpolated on the ξ grid
        (≤ 3e-5 of the peak tension); the reported values are exact."""
        mech, e, f = self.curve(x)
        b = self.bounds
        out = [(mech.stroke - self.hi_dl) / self.hi_dl]
        if math.isfinite(b.height_max):
            out.append((b.height_max - mech.b - mech.c) / b.height_max)
        if math.isfinite(b.max_deflection):
            xi_hi = float(np.interp(self.hi_dl, e, (mech.b * _XI_FRACTIONS)[::-1]))
            out.append((b.max_deflection - (mech.b - xi_hi)) / b.max_deflection)
        if math.isfinite(b.capacity):
            out.append((b.capacity - float(np.interp(self.hi_dl, e, f))) / b.capacity)
        if b.min_peak_tension > 0.0:
            out.append((mech.peak_tension - b.min_peak_tension) / b.min_peak_tension)
        return np.array(out)

    def constraint_names(self) -> list[str]:
        b = self.bounds
        names = ["stroke"]
        names += ["height_max"] if math.isfinite(b.height_max) else []
        names += ["max_deflection"] if math.isfinite(b.max_deflection) else []
        names += ["capacity"] if math.isfinite(b.capacity) else []
        names += ["min_peak_tension"] if b.min_peak_tension > 0.0 else []
        return names

    def active(self, x: np.ndarray, mech: TriangularSpringMechanism) -> tuple[str, ...]:
        """Names of the bounds and constraints active at the solution (exact slacks)."""
        active = []
        for i, n in enumerate(self.names):
            if self.span[i] > 0 and x[i] <= ACTIVE_TOL:
                active.append(f"{n}_min")  # a_min: the minimum pulley spacing
            elif self.span[i] > 0 and x[i] >= 1.0 - ACTIVE_TOL:
                # b at the spring sensor's travel rather than at b_max
                sensor = n == "b" and self.bounds.sensor_travel < self.bounds.b_max
                active.append("sensor_travel" if sensor else f"{n}_max")
        b = self.bounds
        xi_hi = float(mech.xi_from_extension(min(self.hi_dl, mech.stroke)))
        slacks = {"stroke": (mech.stroke - self.hi_dl) / self.hi_dl,
                  "height_max": (b.height_max - mech.b - mech.c) / b.height_max,
                  "max_deflection": (b.max_deflection - (mech.b - xi_hi)) / b.max_deflection,
                  "capacity": (b.capacity - float(mech.tension(xi_hi))) / b.capacity,
                  "min_peak_tension": (mech.peak_tension - b.min_peak_tension)
                  / max(b.min_peak_tension, 1e-300)}
        active += [n for n in self.constraint_names() if slacks[n] <= ACTIVE_TOL]
        return tuple(active)

    def starts(self, seed: int, n_starts: int) -> np.ndarray:
        rng = np.random.default_rng(seed)
        pts = [np.full(len(self.names), 0.5)]
        pts += list(rng.random((max(n_starts - 1, 0), len(self.names))))
        return np.array(pts)


def default_bounds() -> DesignBounds:
    """The bounds a design gets by default: :meth:`DesignBounds.realistic` on the default
    hardware profile (:meth:`DesignBounds.for_hardware`), so that a design runs in every
    experiment on that profile."""
    from nseca.hardware import HardwareProfile

    return DesignBounds.realistic().for_hardware(HardwareProfile.default())


def check_reachable(fit_range: FitRange, bounds: DesignBounds) -> None:
    """DomainError if the fit range extends beyond every stroke the bounds allow."""
    stroke, mech = bounds.max_stroke()
    if fit_range.hi > stroke:
        raise DomainError(
            f"fit range hi = {fit_range.hi!r} m is beyond every stroke the bounds allow: "
            f"the largest is {stroke!r} m (a = {mech.a!r}, b = {mech.b!r}, c = {mech.c!r} m); "
            + ("raise b_max/height_max/c_max, lower a_min, or shorten the range"
               if bounds.sensor_travel >= bounds.b_max else
               f"b is held to the spring sensor's travel {bounds.sensor_travel!r} m "
               "(spring_sensor.stroke − offset): size a longer sensor (nseca design ... "
               "--profile-out FILE), lower a_min, or shorten the range"))


def fit_mechanism(extension: np.ndarray, target_force: np.ndarray,
                  bounds: DesignBounds | None = None, *, seed: int = 0,
                  n_starts: int = 4) -> tuple[TriangularSpringMechanism, tuple[str, ...]]:
    """Best mechanism for the target curve ``target_force`` [N] at ``extension`` [m].

    Returns the mechanism and the names of the active bounds/constraints. Raises
    DomainError if the range is unreachable within the bounds or no start reaches a
    feasible design.
    """
    check_starts(n_starts, seed)
    b = default_bounds() if bounds is None else bounds
    dl = np.asarray(extension, dtype=float)
    tf = np.asarray(target_force, dtype=float)
    if dl.ndim != 1 or dl.size < 3 or dl.shape != tf.shape or not np.all(np.diff(dl) > 0):
        raise ParameterError("extension", f"array of shape {dl.shape}",
                             "an ascending 1-D grid of >= 3 points matching target_force")
    if not np.all(np.isfinite(tf)):
        raise ParameterError("target_force", "non-finite values", "finite forces in N")
    check_reachable(FitRange(float(dl[0]), float(dl[-1])), b)
    prob = _Problem(dl, tf, b)
    cons = [{"type": "ineq", "fun": prob.constraints}]
    box = [(0.0, 1.0)] * len(prob.names)
    best_x, best_f = None, math.inf
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        for x0 in prob.starts(seed, n_starts):
            res = minimize(prob.objective, x0, method="SLSQP", bounds=box, constraints=cons,
                           options={"maxiter": 300, "ftol": 1e-14})
            x = np.clip(res.x, 0.0, 1.0)
            if np.min(prob.constraints(x)) < -_FEAS_TOL:
                continue
            f = prob.objective(x)
            if f < best_f:
                best_x, best_f = x, f
    if best_x is None:
        raise DomainError("no design within the bounds satisfies every constraint "
                          f"({', '.join(prob.constraint_names())}); relax the bounds")
    mech = prob.mechanism(best_x)
    return mech, prob.active(best_x, mech)


def optimize_design(muscle: Muscle, fit_range: FitRange | None = None, target: str = "fiber", *,
                    bounds: DesignBounds | None = None, seed: int = 0, n_starts: int = 4,
                    n_points: int = DEFAULT_POINTS) -> DesignResult:
    """Design the mechanism whose passive curve best matches ``muscle``'s (see module doc).

    ``bounds`` default to :func:`default_bounds` (the realistic box on the default hardware).

    ``n_starts`` must be an integer in [1, 64] (:data:`STARTS_RANGE`), ``seed`` ≥ 0; both
    are checked before any work (ParameterError)."""
    check_starts(n_starts, seed)
    check_points(n_points)
    validate_target(target)
    b = default_bounds() if bounds is None else bounds
    fr = default_fit_range(muscle, target) if fit_range is None else fit_range
    check_reachable(fr, b)
    dl = fr.grid(n_points)
    tf = passive_force(muscle, dl, target)
    mech, active = fit_mechanism(dl, tf, b, seed=seed, n_starts=n_starts)
    return DesignResult.from_fit(mech, evaluate_fit(mech, dl, tf), muscle=muscle.params.name,
                                 method="optimize", target=target, fit_range=fr,
                                 active_constraints=active, bounds=b, seed=seed)


def design_all(muscles: dict | Iterable, fit_range: FitRange | None = None,
               target: str = "fiber", **kwargs) -> list[DesignResult]:
    """:func:`optimize_design` for every muscle (a dict name → Muscle, or an iterable)."""
    items = muscles.values() if isinstance(muscles, dict) else muscles
    return [optimize_design(m, fit_range, target, **kwargs) for m in items]
