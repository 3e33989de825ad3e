"""Fit a twin's uncertain parameters to targets, with a profile-likelihood interval per
parameter (docs/twin.md).

The objective is χ²(θ) = Σ r_i(θ)², r_i the targets' scaled residuals
(:meth:`Target.residual <nseca.calibrate.targets.Target.residual>`), each ``scale`` read
as one standard deviation. The metrics are sampled at 1 ms and read through the tension
sensor's noise, so χ² is rough on small scales: :func:`calibrate` searches with
Nelder–Mead inside the bounds (a log axis for gains), restarted once from its best point,
then polishes with SciPy's bounded trust-region least squares (forward differences of 2 %
of each range). The 95 % interval of parameter j is where its profile χ²_j(θ_j) stays
within 3.84 (χ², one degree of freedom) of the optimum: θ_j is stepped out from the
optimum (steps from the linearized standard error) and the crossing bisected; at each
trial θ_j the other parameters are re-fitted by two Gauss–Newton steps with the optimum's
Jacobian (each step one exact evaluation), which is exact for one parameter and, for
several, the profile of the model linearized in the others only. A bound reached first
is the interval's end (the targets do not constrain the parameter further: ``note``
says so).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from scipy.optimize import least_squares

from nseca.calibrate.targets import TargetSet
from nseca.calibrate.twin import evaluate
from nseca.errors import ParameterError

#: Finite-difference step of the Jacobian, as a fraction of each parameter's range.
FD_STEP = 0.02
#: Δχ² of a two-sided 95 % interval for one parameter.
DELTA_CHI2_95 = 3.841458820694124


@dataclass(frozen=True)
class Parameter:
    """A calibrated profile value: key ``group.field``, bounds, log axis (gains)."""

    key: str
    lo: float
    hi: float
    log: bool = False

    def to_z(self, x: float) -> float:
        return math.log(x) if self.log else x

    def from_z(self, z: float) -> float:
        return math.exp(z) if self.log else z

    @property
    def z_bounds(self) -> tuple[float, float]:
        return self.to_z(self.lo), self.to_z(self.hi)


#: The parameters ``nseca calibrate`` may fit, by key (docs/twin.md).
PARAMETERS: dict[str, Parameter] = {p.key: p for p in (
    Parameter("path.dissipative_share", 0.0, 1.0),
    Parameter("path.spring_rate_error", -0.3, 0.5),
    Parameter("path.sensor_offset", -2e-3, 2e-3),
    Parameter("path.sensor_gain_error", -0.1, 0.1),
    Parameter("path.sheath_friction", 0.0, 0.5),
    Parameter("motor.coulomb_friction", 1e-5, 1e-2, log=True),
    Parameter("paper_controller.kp", 1e-5, 2e-3, log=True),
    Parameter("paper_controller.ki", 1e-4, 0.2, log=True),
)}
#: What the paper's targets calibrate by default.
DEFAULT_PARAMETERS = ("path.dissipative_share", "path.spring_rate_error",
                      "path.sensor_offset", "paper_controller.kp", "paper_controller.ki")


@dataclass(frozen=True)
class Interval:
    """A parameter's fitted value and 95 % profile-likelihood interval."""

    key: str
    value: float
    low: float
    high: float
    note: str = ""

    def to_dict(self) -> dict[str, Any]:
        return {"value": self.value, "low": self.low, "high": self.high, "note": self.note}


@dataclass(frozen=True)
class Calibration:
    """Result of :func:`calibrate`: fitted values with intervals, the model's value and
    residual on each target, χ², evaluations used."""

    parameters: tuple[Interval, ...]
    targets: TargetSet
    model_values: dict[str, float]
    chi2: float
    evaluations: int
    provenance: str
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def values(self) -> dict[str, float]:
        return {p.key: p.value for p in self.parameters}

    def residuals(self) -> list[dict[str, Any]]:
        return [{"name": t.name, "target": t.value, "kind": t.kind, "scale": t.scale,
                 "model": self.model_values.get(t.name, math.nan),
                 "residual": t.residual(self.model_values.get(t.name, math.nan)),
                 "source": t.source} for t in self.targets.targets]

    def to_dict(self) -> dict[str, Any]:
        return {"source": self.targets.source, "targets_file": self.targets.path,
                "provenance": self.provenance,
                "parameters": {p.key: p.to_dict() for p in self.parameters},
                "residuals": self.residuals(), "chi2": self.chi2,
                "evaluations": self.evaluations, **self.extra}


def check_parameters(keys: tuple[str, ...] | list[str]) -> tuple[Parameter, ...]:
    out = []
    for k in keys:
        if k not in PARAMETERS:
            raise ParameterError("parameter", k, f"one of {', '.join(PARAMETERS)}",
                                 owner="calibrate")
        out.append(PARAMETERS[k])
    if not out or len(set(keys)) != len(keys):
        raise ParameterError("parameters", list(keys), "one or more distinct keys",
                             owner="calibrate")
    return tuple(out)


class _Objective:
    """r(z) of a setup whose profile takes the parameters' values; counts evaluations."""

    def __init__(self, setup: Any, targets: TargetSet, params: tuple[Parameter, ...],
                 repeats: int, progress: Callable[[str], None] | None) -> None:
        self.setup, self.targets, self.params = setup, targets, params
        self.repeats, self.progress = repeats, progress
        self.count = 0
        self._cache: dict[tuple[float, ...], tuple[np.ndarray, dict[str, float]]] = {}

    def values(self, z: np.ndarray) -> dict[str, float]:
        return {p.key: p.from_z(float(v)) for p, v in zip(self.params, z, strict=True)}

    def run(self, z: np.ndarray) -> tuple[np.ndarray, dict[str, float]]:
        key = tuple(float(v) for v in z)
        if key not in self._cache:
            prof = self.setup.profile.replace(**self.values(np.asarray(z)))
            m = evaluate(replace(self.setup, profile=prof), self.targets.names, self.repeats)
            r = np.array([t.residual(m[t.name]) for t in self.targets.targets])
            self._cache[key] = (r, m)
            self.count += 1
            if self.progress is not None and self.count % 10 == 0:
                self.progress(f"{self.count} evaluations, χ² = {float(r @ r):.4g}")
        return self._cache[key]

    def __call__(self, z: np.ndarray) -> np.ndarray:
        return self.run(z)[0]


def _minimize(obj: _Objective, z0: np.ndarray, free: np.ndarray, fixed: np.ndarray,
              max_nfev: int) -> tuple[np.ndarray, float]:
    """Least squares over the ``free`` coordinates (the rest held at ``fixed``)."""
    lo = np.array([p.z_bounds[0] for p in obj.params])
    hi = np.array([p.z_bounds[1] for p in obj.params])
    if not np.any(free):
        r = obj(fixed)
        return fixed, float(r @ r)

    def fun(zf: np.ndarray) -> np.ndarray:
        z = fixed.copy()
        z[free] = zf
        return obj(z)

    width = hi[free] - lo[free]

    def jac(zf: np.ndarray) -> np.ndarray:
        return _differences(fun, zf, lo[free], hi[free])

    sol = least_squares(fun, np.clip(z0[free], lo[free], hi[free]), jac=jac,
                        bounds=(lo[free], hi[free]), x_scale=width, max_nfev=max_nfev,
                        method="trf")
    z = fixed.copy()
    z[free] = sol.x
    r = obj(z)
    return z, float(r @ r)


def calibrate(setup: Any, targets: TargetSet,
              keys: tuple[str, ...] | list[str] = DEFAULT_PARAMETERS, *, repeats: int = 1,
              intervals: bool = True, max_nfev: int = 40,
              progress: Callable[[str], None] | None = None) -> Calibration:
    """Fit the profile values ``keys`` of ``setup``'s profile to ``targets`` (module
    docstring), starting from the profile's current values."""
    params = check_parameters(keys)
    obj = _Objective(setup, targets, params, repeats, progress)
    start = {p.key: float(_get(setup.profile, p.key)) for p in params}
    for p in params:  # the search starts at the profile's value: inside the bounds
        if not p.lo <= start[p.key] <= p.hi:
            raise ParameterError(p.key, start[p.key], f"in [{p.lo:g}, {p.hi:g}] to be "
                                 "calibrated (the profile's value is the search's start)",
                                 owner="calibrate")
    z0 = np.array([p.to_z(start[p.key]) for p in params])
    allfree = np.ones(len(params), dtype=bool)
    zbest = _simplex(obj, z0, max_nfev * len(params))
    zbest = _simplex(obj, zbest, max_nfev * len(params))  # restart: NM stalls on rough χ²
    zbest, chi2 = _minimize(obj, zbest, allfree, zbest.copy(), max_nfev)
    out = []
    jac = _jacobian(obj, zbest) if intervals else None
    for j, p in enumerate(params):
        lo, hi, note = (_profile_interval(obj, zbest, chi2, j, jac) if jac is not None
                        else (math.nan, math.nan, "intervals not computed"))
        out.append(Interval(p.key, p.from_z(float(zbest[j])), lo, hi, note))
    # the recorded residuals are the twin's as the experiments run it (ten staircase
    # repeats), not the search's
    from nseca.sim.experiments.identification import REPEATS

    fitted = replace(setup, profile=setup.profile.replace(**obj.values(zbest)))
    m = evaluate(fitted, targets.names, max(repeats, REPEATS))
    r = np.array([t.residual(m[t.name]) for t in targets.targets])
    return Calibration(tuple(out), targets, m, float(r @ r), obj.count,
                       provenance=f"calibrated to {targets.source} ({targets.path})",
                       extra={"search_chi2": chi2, "search_repeats": repeats,
                              "plant_seed": setup.plant_seed, "seed": int(setup.seed)})


def _jacobian(obj: _Objective, z: np.ndarray) -> np.ndarray:
    """Forward-difference Jacobian of r at z over every parameter (:func:`_differences`)."""
    lo = np.array([p.z_bounds[0] for p in obj.params])
    hi = np.array([p.z_bounds[1] for p in obj.params])
    return _differences(obj, z, lo, hi)


def _differences(fun: Callable[[np.ndarray], np.ndarray], z: np.ndarray, lo: np.ndarray,
                 hi: np.ndarray) -> np.ndarray:
    """Forward differences of ``fun`` at z, a step of :data:`FD_STEP` of each range
    [lo, hi] (inward at the upper bound): the metrics are sampled at 1 ms and 2 mN, so
    relative steps of a value near 0 (an offset, β) would see only their quantization."""
    r0 = fun(z)
    out = np.empty((r0.size, z.size))
    for k in range(z.size):
        h = FD_STEP * (hi[k] - lo[k])
        if z[k] + h > hi[k]:
            h = -h
        zk = z.copy()
        zk[k] += h
        out[:, k] = (fun(zk) - r0) / h
    return out


def _simplex(obj: _Objective, z0: np.ndarray, max_evals: int) -> np.ndarray:
    """A derivative-free start for the least squares: Nelder–Mead on χ² within the
    bounds (the metrics are sampled at 1 ms and read through noise, so χ² is rough on
    the scale a finite-difference Jacobian sees)."""
    from scipy.optimize import minimize

    lo = np.array([p.z_bounds[0] for p in obj.params])
    hi = np.array([p.z_bounds[1] for p in obj.params])
    width = hi - lo

    def chi2(y: np.ndarray) -> float:
        r = obj(np.clip(lo + y * width, lo, hi))
        return float(r @ r)

    y0 = np.clip((z0 - lo) / width, 0.0, 1.0)
    simplex = np.vstack([y0] + [y0 + np.where(np.arange(y0.size) == k,
                                             0.1 if y0[k] < 0.9 else -0.1, 0.0)
                                for k in range(y0.size)])
    sol = minimize(chi2, y0, method="Nelder-Mead", bounds=[(0.0, 1.0)] * y0.size,
                   options={"initial_simplex": simplex, "maxfev": max_evals,
                            "xatol": 1e-3, "fatol": 1e-3})
    return np.clip(lo + sol.x * width, lo, hi)


def _profile_interval(obj: _Objective, zbest: np.ndarray, chi2: float, j: int,
                      jac: np.ndarray) -> tuple[float, float, str]:
    """The 95 % profile-likelihood interval of parameter j (module docstring)."""
    p = obj.params[j]
    zlo, zhi = p.z_bounds
    others = np.arange(zbest.size) != j
    jo = jac[:, others]
    lo_b = np.array([q.z_bounds[0] for q in obj.params])
    hi_b = np.array([q.z_bounds[1] for q in obj.params])

    def profile(zj: float) -> float:
        z = zbest.copy()
        z[j] = zj
        for _ in range(2):  # Gauss–Newton on the others, the optimum's Jacobian
            r = obj(z)
            if jo.shape[1]:
                step = np.linalg.lstsq(jo, -r, rcond=None)[0]
                z_new = z.copy()
                z_new[others] = np.clip(z[others] + step, lo_b[others], hi_b[others])
                if float(obj(z_new) @ obj(z_new)) < float(r @ r):
                    z = z_new
        r = obj(z)
        return float(r @ r) - chi2

    # the first step: 2 linearized standard errors of θ_j (the others free), at least 1 %
    # and at most 25 % of the range
    try:
        cov = np.linalg.pinv(jac.T @ jac)
        se = math.sqrt(max(cov[j, j], 0.0))
    except np.linalg.LinAlgError:
        se = math.inf
    step0 = min(max(2.0 * se, 0.01 * (zhi - zlo)), 0.25 * (zhi - zlo))
    ends, notes = [], []
    for side in (-1.0, 1.0):
        bound = zlo if side < 0 else zhi
        inside, step, crossed = zbest[j], step0, None
        for _ in range(6):
            trial = inside + side * step
            if (trial - bound) * side >= 0:
                trial = bound
            if profile(trial) > DELTA_CHI2_95:
                crossed = trial
                break
            inside = trial
            if trial == bound:
                break
            step *= 2.0
        if crossed is None:
            ends.append(p.from_z(inside))
            notes.append(f"{'lower' if side < 0 else 'upper'} end at the "
                         f"{'bound' if inside == bound else 'search limit'}: not constrained "
                         "further by these targets")
            continue
        a, b = inside, crossed  # a inside, b outside
        for _ in range(3):
            mid = 0.5 * (a + b)
            if profile(mid) > DELTA_CHI2_95:
                b = mid
            else:
                a = mid
        ends.append(p.from_z(0.5 * (a + b)))
    lo_v, hi_v = sorted(ends)
    return lo_v, hi_v, "; ".join(notes)


def _get(profile: Any, key: str) -> float:
    group, _, name = key.partition(".")
    return float(getattr(getattr(profile, group), name))
