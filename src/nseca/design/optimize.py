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

Method: seeded multi-start SLSQP (scipy) on the geometry scaled to [0, 1] — a, b and, if
c is free, c — with the spring rate projected out (variable projection): the tension is
linear in k, F_c = k·g(Δl; a, b, c), so for a geometry the best k is the least-squares k
clipped to the rates the bounds allow, [max(k_min, min_peak_tension/g(0)),
min(k_max, capacity/g(hi))] (a geometry where that interval is empty is infeasible, a
constraint); every other constraint is geometric. The objective (the log of the squared
error, so the stopping tolerance is relative), the constraints and their exact gradients
are the closed forms of Eq. 9–14 at the target extensions themselves, without the
mechanism API's argument checks (ξ(Δl) from the closed form of Eq. 14: F_c within 2e-14
of the peak tension over the realistic box, 4e-10 at the plausible extreme a = 0.5 m,
c = 1 mm). Where the best k is held by two of its bounds at once (k_max and the
capacity, say) the reduced objective has a kink; a start that reaches one, or ends
unconverged, is finished by a polish over (k, geometry) with those bounds as smooth
constraints, and the polished geometry again gets its best k. The starts are the centre
of the box plus ``n_starts − 1`` (default 3; ``n_starts`` in [1, 64]) points drawn by
``numpy.random.default_rng(seed)``, so a seed gives the same design every time. The
reported metrics are recomputed exactly through
:meth:`TriangularSpringMechanism.tension_from_extension`, the active constraints from
exact slacks.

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
from nseca.design.target import check_force_scale, passive_force, validate_target
from nseca.errors import DomainError, ParameterError
from nseca.mechanism import TriangularSpringMechanism
from nseca.muscle import Muscle

#: Constraint slack (relative) under which a constraint is reported active.
ACTIVE_TOL = 1e-5
#: Constraint violation (relative) tolerated in the optimizer's answer.
_FEAS_TOL = 1e-7
#: SLSQP's options for the reduced problem from each start (``ftol``: relative, on the log
#: of the squared error) and for the polish (relative to the squared error at its start).
_REDUCED_OPTIONS = {"maxiter": 100, "ftol": 1e-12}
_POLISH_OPTIONS = {"maxiter": 100, "ftol": 1e-14}
#: Relative distance of two bounds of k under which the reduced problem hands over to the
#: polish (:class:`_KinkStop`).
_KINK_RTOL = 1e-2
#: Floor of the relative mean squared error in the log objective (an RMSE of 1e-15 of the
#: target's scale: rounding).
_FLOOR = 1e-30
#: Scaled distance from a bound under which a variable of the answer is put on it, and
#: the rise of the log objective (a relative rise of the squared error: rounding) allowed
#: for that.
_SNAP = 1e-9
_SNAP_FTOL = 1e-13
#: Allowed numbers of SLSQP starts: one start takes ≈ 5–30 ms; 4 (the default) already
#: finds the same optimum from different seeds, 64 is ample for a search, and more would
#: not improve the design.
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
    """The design problem for one target curve and one set of bounds (module docstring).

    Two formulations over the same closed forms (:class:`_Curve`), with exact gradients:

    - the **reduced** one (variable projection): the variables are the geometry — a, b
      and, if free, c, scaled to [0, 1] over their boxes — and each geometry gets its best
      spring rate in closed form, so k is not a variable;
    - the **full** one, for the polish: (u, geometry) with k = k_min·(k_max/k_min)^u
      and the capacity and peak-tension constraints on k explicitly. Where the best k sits
      on two of its bounds at once (k_max and the capacity, say) the reduced objective has
      a kink that SLSQP crosses only slowly; in the full problem that is a vertex of
      smooth constraints, which it settles in a few steps.
    """

    def __init__(self, extension: np.ndarray, target: np.ndarray, bounds: DesignBounds):
        self.dl = extension
        self.target = target
        self.bounds = bounds
        self.names = tuple(n for n in bounds.variables if n != "k")
        self.lo = np.array([bounds.box(n)[0] for n in self.names])
        self.span = np.array([bounds.box(n)[1] - bounds.box(n)[0] for n in self.names])
        self._index = [("a", "b", "c").index(n) for n in self.names]
        self.hi_dl = float(extension[-1])
        self.scale = max(float(np.sqrt(np.mean(target * target))), 1e-9)
        self._norm = 1.0 / (extension.size * self.scale**2)
        self._full_norm = self._norm  # set by full_start
        self._log_k = (math.log(bounds.k_min), math.log(bounds.k_max / bounds.k_min))
        self._cache: dict[bytes, _Curve] = {}

    # -- the reduced problem (x: the scaled geometry) -----------------------------------

    def params(self, x: np.ndarray) -> dict[str, float]:
        """a, b, c [m] of the scaled geometry ``x`` (clipped to the box)."""
        p = {"c": self.bounds.c_min}
        for i, n in enumerate(self.names):
            u = float(x[i])
            p[n] = float(self.lo[i] + self.span[i]) if u >= 1.0 else \
                float(self.lo[i] + max(u, 0.0) * self.span[i])
        return p

    def curve(self, x: np.ndarray) -> _Curve:
        """The geometry of ``x`` with its best spring rate (a few points cached: SLSQP asks
        for the objective, the constraints and their gradients at the same point)."""
        key = np.asarray(x, dtype=float).tobytes()
        cv = self._cache.get(key)
        if cv is None:
            p = self.params(x)
            cv = _Curve(p["a"], p["b"], p["c"], self.dl, self.target, self.bounds)
            if len(self._cache) >= 8:
                self._cache.clear()
            self._cache[key] = cv
        return cv

    def mechanism(self, x: np.ndarray) -> TriangularSpringMechanism:
        cv = self.curve(x)
        return TriangularSpringMechanism(cv.k, cv.a, cv.b, cv.c)

    def _to_x(self, d_theta: np.ndarray) -> np.ndarray:
        """d/d(a, b, c) → d/dx (the scaled geometry)."""
        return d_theta[..., self._index] * self.span

    def objective(self, x: np.ndarray) -> float:
        """log of the mean squared error / scale² (the RMSE², made dimensionless) at the
        best k: SLSQP's ``ftol`` is then a relative precision of the error, which matters
        for a curve matched to 1e-4 of its scale (a flat valley stops an absolute
        criterion early)."""
        return math.log(self.curve(x).sse * self._norm + _FLOOR)

    def objective_grad(self, x: np.ndarray) -> np.ndarray:
        cv = self.curve(x)
        d_sse = 2.0 * (cv.k * (cv.dg() @ cv.err) + cv.dk() * float(cv.g @ cv.err))
        return self._to_x(d_sse) * (self._norm / (cv.sse * self._norm + _FLOOR))

    def _geometric(self, cv: _Curve) -> list[float]:
        b = self.bounds
        out = [(cv.stroke - self.hi_dl) / self.hi_dl]
        if math.isfinite(b.height_max):
            out.append((b.height_max - cv.b - cv.c) / b.height_max)
        if math.isfinite(b.max_deflection):
            out.append((b.max_deflection - (cv.b - cv.xi_hi)) / b.max_deflection)
        return out

    def _geometric_jac(self, cv: _Curve) -> list[np.ndarray]:
        b = self.bounds
        rows = [cv.d_stroke() / self.hi_dl]
        if math.isfinite(b.height_max):
            rows.append(np.array([0.0, -1.0, -1.0]) / b.height_max)
        if math.isfinite(b.max_deflection):
            rows.append((cv.dxi()[:, -1] - np.array([0.0, 1.0, 0.0])) / b.max_deflection)
        return rows

    @property
    def _k_limited(self) -> bool:
        return math.isfinite(self.bounds.capacity) or self.bounds.min_peak_tension > 0.0

    def constraints(self, x: np.ndarray) -> np.ndarray:
        """Scaled inequality constraints, feasible where all are ≥ 0: stroke, height_max
        and max_deflection (when finite), and the spring-rate interval log(k_hi/k_lo)
        (when a capacity or a minimum peak tension applies; :class:`_Curve`)."""
        cv = self.curve(x)
        out = self._geometric(cv)
        if self._k_limited:
            out.append(math.log(cv.k_hi / cv.k_lo))
        return np.array(out)

    def constraints_jac(self, x: np.ndarray) -> np.ndarray:
        cv = self.curve(x)
        rows = self._geometric_jac(cv)
        if self._k_limited:
            rows.append(cv.dk_hi() / cv.k_hi - cv.dk_lo() / cv.k_lo)
        return self._to_x(np.array(rows))

    # -- the full problem (z: u and the scaled geometry) --------------------------------

    def _k(self, z: np.ndarray) -> float:
        return math.exp(self._log_k[0] + min(max(float(z[0]), 0.0), 1.0) * self._log_k[1])

    def full_start(self, x: np.ndarray) -> np.ndarray:
        """z of the reduced point ``x`` with its best k; the full objective is the squared
        error relative to that point's."""
        cv = self.curve(x)
        self._full_norm = 1.0 / max(cv.sse, 1e-300)
        u = (math.log(cv.k) - self._log_k[0]) / self._log_k[1] if self._log_k[1] > 0.0 \
            else 0.5
        return np.concatenate([[min(max(u, 0.0), 1.0)], x])

    def full_objective(self, z: np.ndarray) -> float:
        cv = self.curve(z[1:])
        err = self._k(z) * cv.g - self.target
        return float(err @ err) * self._full_norm

    def full_objective_grad(self, z: np.ndarray) -> np.ndarray:
        cv = self.curve(z[1:])
        k = self._k(z)
        err = k * cv.g - self.target
        du = 2.0 * float(cv.g @ err) * k * self._log_k[1]
        return np.concatenate([[du], self._to_x(2.0 * k * (cv.dg() @ err))]) * self._full_norm

    def full_constraints(self, z: np.ndarray) -> np.ndarray:
        cv = self.curve(z[1:])
        k, b = self._k(z), self.bounds
        out = self._geometric(cv)
        if math.isfinite(b.capacity):
            out.append((b.capacity - k * cv.g_hi) / b.capacity)
        if b.min_peak_tension > 0.0:
            out.append((k * cv.g0 - b.min_peak_tension) / b.min_peak_tension)
        return np.array(out)

    def full_constraints_jac(self, z: np.ndarray) -> np.ndarray:
        cv = self.curve(z[1:])
        k, b = self._k(z), self.bounds
        dk = k * self._log_k[1]
        rows = [np.concatenate([[0.0], self._to_x(r)]) for r in self._geometric_jac(cv)]
        if math.isfinite(b.capacity):
            rows.append(np.concatenate([[-cv.g_hi * dk], self._to_x(-k * cv.dg()[:, -1])])
                        / b.capacity)
        if b.min_peak_tension > 0.0:
            rows.append(np.concatenate([[cv.g0 * dk], self._to_x(k * cv.dg0())])
                        / b.min_peak_tension)
        return np.array(rows)

    # -- the answer ---------------------------------------------------------------------

    def constraint_names(self) -> list[str]:
        b = self.bounds
        names = ["stroke"]
        names += ["height_max"] if math.isfinite(b.height_max) else []
        names += ["max_deflection"] if math.isfinite(b.max_deflection) else []
        names += ["capacity"] if math.isfinite(b.capacity) else []
        names += ["min_peak_tension"] if b.min_peak_tension > 0.0 else []
        return names

    def active(self, x: np.ndarray, mech: TriangularSpringMechanism) -> tuple[str, ...]:
        """Names of the bounds and constraints active at the solution (exact slacks): k's
        bounds (k_min, k_max), the geometry's box, then the constraints."""
        b = self.bounds
        active = []
        if b.k_max > b.k_min:  # slack relative to k's box, as for the scaled geometry
            if (mech.k - b.k_min) / (b.k_max - b.k_min) <= ACTIVE_TOL:
                active.append("k_min")
            elif (b.k_max - mech.k) / (b.k_max - b.k_min) <= ACTIVE_TOL:
                active.append("k_max")
        for i, n in enumerate(self.names):
            if self.span[i] > 0 and x[i] <= ACTIVE_TOL:
                active.append(f"{n}_min")  # a_min: the minimum pulley spacing
            elif self.span[i] > 0 and x[i] >= 1.0 - ACTIVE_TOL:
                # b at the spring sensor's travel rather than at b_max
                sensor = n == "b" and self.bounds.sensor_travel < self.bounds.b_max
                active.append("sensor_travel" if sensor else f"{n}_max")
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


class _Curve:
    """One geometry (a, b, c) at the target extensions Δl, with its best spring rate.

    The closed forms of :mod:`nseca.mechanism.triangular`, without its argument checks
    (the optimizer's values are valid by construction):

    - ξ(Δl) from the ellipse of Eq. 14 (B_c lies on the ellipse with foci A_c and C_c and
      R₁ + R₂ = L = R₁(b) + R₂(b) − Δl: t = ξ + c/2 = (L/2)·√((L² − 4a² − c²)/(L² − c²))),
      in [0, b]: exact but for rounding, which it loses digits to only where c ≪ a
      (module docstring; the mechanism refines it by Newton's method, unneeded here);
      past the stroke ξ = 0: the curve is held at its peak there (the stroke constraint
      keeps the answer covering the range);
    - g(ξ) = F_c/k = (b − ξ)/S(ξ), S = ξ/R₁ + (ξ + c)/R₂ (Eq. 9–12); g(0) = b·√(a²+c²)/c;
    - the stroke Δl(0) = b·[b/(R₁(b) + a) + (b + 2c)/(R₂(b) + √(a²+c²))].

    F_c = k·g is linear in k and Δl does not depend on k, so the squared error is a convex
    parabola in k and the best k of the geometry is the least-squares one clipped to the
    spring rates the bounds allow, [k_lo, k_hi] = [max(k_min, min_peak_tension/g(0)),
    min(k_max, capacity/g(ξ(hi)))] (every other constraint is geometric). The interval is
    empty (k_lo > k_hi) where no spring rate meets the capacity and the peak tension
    together: the reduced problem's constraint log(k_hi/k_lo) ≥ 0.

    The derivatives in (a, b, c) (:meth:`dg`, :meth:`dxi`, ...; arrays with a first axis
    of 3) take ξ implicitly through Δl(ξ, a, b, c) = const: S·dξ = ∂(R₁(b) + R₂(b) − R₁ −
    R₂), and dξ = 0 past the stroke.
    """

    def __init__(self, a: float, b: float, c: float, dl: np.ndarray, target: np.ndarray,
                 bounds: DesignBounds):
        self.a, self.b, self.c = a, b, c
        a2 = a * a
        self.r1b = r1b = math.hypot(a, b)
        self.r2b = r2b = math.hypot(a, b + c)
        self.r20 = r20 = math.hypot(a, c)
        self.stroke = b * (b / (r1b + a) + (b + 2.0 * c) / (r2b + r20))
        # the closed form (ufuncs rather than np.clip: this runs thousands of times)
        length = (r1b + r2b) - dl
        l2 = length * length
        q = (l2 - (4.0 * a2 + c * c)) / (l2 - c * c)
        xi = np.minimum(np.maximum(0.5 * length * np.sqrt(np.maximum(q, 0.0)) - 0.5 * c,
                                   0.0), b)
        self.beyond = beyond = dl >= self.stroke
        self.any_beyond = bool(beyond[-1])  # dl ascending: any point beyond has the last
        if self.any_beyond:
            xi[beyond] = 0.0
        self.xi = xi
        self.r1 = r1 = np.sqrt(a2 + xi * xi)
        self.xc = xc = xi + c
        self.r2 = r2 = np.sqrt(a2 + xc * xc)
        self.s = s = xi / r1 + xc / r2
        self.bx = bx = b - xi
        self.g = g = bx / s
        self.xi_hi = float(xi[-1])
        self.g0 = g0 = b * r20 / c
        self.g_hi = g_hi = float(g[-1])
        mpt = bounds.min_peak_tension / g0
        cap = bounds.capacity / g_hi if g_hi > 0.0 else math.inf
        self.mpt_side = mpt > bounds.k_min  # k_lo is the peak tension's, not k_min
        self.cap_side = cap < bounds.k_max  # k_hi is the capacity's, not k_max
        self.k_lo = mpt if self.mpt_side else bounds.k_min
        self.k_hi = cap if self.cap_side else bounds.k_max
        gg = float(g @ g)
        k_ls = float(g @ target) / gg if gg > 0.0 else self.k_lo
        self.clip = 1 if k_ls > self.k_hi else (-1 if k_ls < self.k_lo else 0)
        self.k = self.k_hi if self.clip == 1 else (self.k_lo if self.clip == -1 else k_ls)
        self.err = err = self.k * g - target
        self.sse = float(err @ err)
        self._dxi: np.ndarray | None = None
        self._dg: np.ndarray | None = None

    def dxi(self) -> np.ndarray:
        """dξ/d(a, b, c) at each extension, shape (3, n)."""
        if self._dxi is None:
            a, b, c = self.a, self.b, self.c
            inv_s = 1.0 / self.s
            d = np.empty((3, self.xi.size))
            np.multiply((a / self.r1b + a / self.r2b) - a / self.r1 - a / self.r2, inv_s,
                        out=d[0])
            np.multiply(b / self.r1b + (b + c) / self.r2b, inv_s, out=d[1])
            np.multiply((b + c) / self.r2b - self.xc / self.r2, inv_s, out=d[2])
            if self.any_beyond:
                d[:, self.beyond] = 0.0
            self._dxi = d
        return self._dxi

    def dg(self) -> np.ndarray:
        """dg/d(a, b, c) at each extension, shape (3, n)."""
        if self._dg is None:
            a, xi, xc, bx = self.a, self.xi, self.xc, self.bx
            inv_s2 = 1.0 / (self.s * self.s)
            i1, i2 = 1.0 / (self.r1 * self.r1 * self.r1), 1.0 / (self.r2 * self.r2 * self.r2)
            a2 = a * a
            bx_s2 = bx * inv_s2
            # ∂g/∂ξ = −(S + (b − ξ)·∂S/∂ξ)/S², ∂S/∂ξ = a²/R₁³ + a²/R₂³
            g_xi = -(self.s * inv_s2 + bx_s2 * (a2 * (i1 + i2)))
            dg = g_xi * self.dxi()
            dg[0] += bx_s2 * (a * (xi * i1 + xc * i2))  # −(b − ξ)·∂S/∂a / S²
            dg[1] += 1.0 / self.s
            dg[2] -= bx_s2 * (a2 * i2)  # ∂S/∂c = a²/R₂³
            self._dg = dg
        return self._dg

    def dg0(self) -> np.ndarray:
        """dg(0)/d(a, b, c), g(0) = b·√(a²+c²)/c."""
        a, b, c, r20 = self.a, self.b, self.c, self.r20
        return np.array([b * a / (c * r20), r20 / c, -b * a * a / (c * c * r20)])

    def d_stroke(self) -> np.ndarray:
        a, b, c = self.a, self.b, self.c
        return np.array([a / self.r1b + a / self.r2b - 1.0 - a / self.r20,
                         b / self.r1b + (b + c) / self.r2b, (b + c) / self.r2b - c / self.r20])

    def dk_lo(self) -> np.ndarray:
        return -self.k_lo * self.dg0() / self.g0 if self.mpt_side else np.zeros(3)

    def dk_hi(self) -> np.ndarray:
        return -self.k_hi * self.dg()[:, -1] / self.g_hi if self.cap_side else np.zeros(3)

    def dk(self) -> np.ndarray:
        """d(best k)/d(a, b, c): 0 for the least-squares k (∂sse/∂k = 0 there)."""
        return self.dk_hi() if self.clip == 1 else (self.dk_lo() if self.clip == -1
                                                    else np.zeros(3))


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
    best_x, best_f = None, math.inf
    reduced = {"jac": prob.objective_grad, "method": "SLSQP",
               "bounds": [(0.0, 1.0)] * len(prob.names), "options": _REDUCED_OPTIONS,
               "constraints": [{"type": "ineq", "fun": prob.constraints,
                                "jac": prob.constraints_jac}]}
    full = {"jac": prob.full_objective_grad, "method": "SLSQP",
            "bounds": [(0.0, 1.0)] * (len(prob.names) + 1), "options": _POLISH_OPTIONS,
            "constraints": [{"type": "ineq", "fun": prob.full_constraints,
                             "jac": prob.full_constraints_jac}]}
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore", RuntimeWarning)
        for x0 in prob.starts(seed, n_starts):
            kink = _KinkStop(prob)
            res = minimize(prob.objective, x0, callback=kink, **reduced)
            x = np.clip(res.x, 0.0, 1.0)
            best_x, best_f = _better(prob, x, best_x, best_f)
            if kink.hit or res.status != 0:
                # polish in the full problem, then take that geometry's best k: no worse
                # than the polish's own k where that is feasible, and within the spring
                # rates the bounds allow
                res = minimize(prob.full_objective, prob.full_start(x), **full)
                best_x, best_f = _better(prob, np.clip(res.x[1:], 0.0, 1.0), best_x, best_f)
    if best_x is None:
        raise DomainError("no design within the bounds satisfies every constraint "
                          f"({', '.join(prob.constraint_names())}); relax the bounds")
    # a variable within _SNAP of its bound: exactly on it (a = a_min, not a_min + 1 ulp)
    # unless that is worse by more than rounding
    snapped = np.where(best_x <= _SNAP, 0.0, np.where(best_x >= 1.0 - _SNAP, 1.0, best_x))
    best_x, best_f = _better(prob, snapped, best_x, best_f + _SNAP_FTOL)
    mech = prob.mechanism(best_x)
    return mech, prob.active(best_x, mech)


class _KinkStop:
    """SLSQP callback: stops the reduced problem at the kink of its objective
    (:class:`_Problem`), where its best k is held by two bounds at once — k_max and the
    capacity, or k_min and the peak tension: when an iterate holds k on one of them
    within :data:`_KINK_RTOL` of the other, or on the other one than the last iterate."""

    def __init__(self, prob: _Problem) -> None:
        self.prob = prob
        self.hit = False
        self._last: tuple[int, bool] | None = None

    def __call__(self, x: np.ndarray) -> None:
        cv = self.prob.curve(np.clip(x, 0.0, 1.0))
        b = self.prob.bounds
        if cv.clip == 1:
            side, other = cv.cap_side, (b.k_max if cv.cap_side else b.capacity / cv.g_hi)
        elif cv.clip == -1:
            side, other = cv.mpt_side, (b.k_min if cv.mpt_side
                                        else b.min_peak_tension / cv.g0)
        else:
            self._last = None
            return
        flipped = self._last is not None and self._last == (cv.clip, not side)
        self._last = (cv.clip, side)
        if flipped or abs(other - cv.k) <= _KINK_RTOL * cv.k:
            self.hit = True
            raise StopIteration


def _better(prob: _Problem, x: np.ndarray, best_x: np.ndarray | None,
            best_f: float) -> tuple[np.ndarray | None, float]:
    """(x, its objective) if x is feasible and better than the best so far, else the best
    so far."""
    if np.min(prob.constraints(x)) < -_FEAS_TOL:
        return best_x, best_f
    f = prob.objective(x)
    return (x, f) if f < best_f else (best_x, best_f)


def optimize_design(muscle: Muscle, fit_range: FitRange | None = None, target: str = "fiber", *,
                    bounds: DesignBounds | None = None, seed: int = 0, n_starts: int = 4,
                    n_points: int = DEFAULT_POINTS, force_scale: float = 1.0) -> DesignResult:
    """Design the mechanism whose passive curve best matches ``muscle``'s (see module doc).

    ``bounds`` default to :func:`default_bounds` (the realistic box on the default hardware).
    ``force_scale`` S: the mechanism matches S times the passive curve
    (:func:`nseca.design.target.check_force_scale`: a number in (0, 1000]; the result
    records it).

    ``n_starts`` must be an integer in [1, 64] (:data:`STARTS_RANGE`), ``seed`` ≥ 0; both
    are checked before any work (ParameterError)."""
    check_starts(n_starts, seed)
    check_points(n_points)
    validate_target(target)
    force_scale = check_force_scale(force_scale)
    b = default_bounds() if bounds is None else bounds
    fr = default_fit_range(muscle, target) if fit_range is None else fit_range
    check_reachable(fr, b)
    dl = fr.grid(n_points)
    tf = passive_force(muscle, dl, target, force_scale)
    mech, active = fit_mechanism(dl, tf, b, seed=seed, n_starts=n_starts)
    return DesignResult.from_fit(mech, evaluate_fit(mech, dl, tf), muscle=muscle.params.name,
                                 method="optimize", target=target, fit_range=fr,
                                 active_constraints=active, bounds=b, seed=seed,
                                 force_scale=force_scale)


def design_all(muscles: dict | Iterable, fit_range: FitRange | None = None,
               target: str = "fiber", **kwargs) -> list[DesignResult]:
    """:func:`optimize_design` for every muscle (a dict name → Muscle, or an iterable)."""
    items = muscles.values() if isinstance(muscles, dict) else muscles
    return [optimize_design(m, fit_range, target, **kwargs) for m in items]
