"""The moving pulley's viscous damping from sliding ramps at two rates.

While the pulley slides at speed ξ̇ its quasi-static balance (docs/architecture.md, the
plant's pulley: c_p·ξ̇ + fr(g) = g) puts the end tension off the static friction branch
by the damping's share:

    T(F_c, Ḟ_c) = T_static(F_c) ± c_p·|ξ̇|/S,   |ξ̇| = |Ḟ_c|/|dF_c/dξ|

(+ loading, − unloading; S = cos α + cos β, Eq. 10–11; F_c the spring-side tension,
Eq. 9–12). So at a level F_c a ramp of the spring-side tension at rate r measures
T_static ± c_p·λ·r with the lever λ = 1/(|dF_c/dξ|·S) [m/N] of the controller's
mechanism. Two ramps at rates r₁ ≠ r₂ separate the two: per level the difference of the
two measurements is ± c_p·λ·(r₁ − r₂), so one c_p (the same pulley on both branches) is
the least-squares fit of every level's difference (:func:`fit_pulley_damping`), and the
static branch is what is left of each measurement. A single ramp's branch carries the
damping at its own speed, which the pulley loses as soon as it stops: the end tension
then drops by c_p·λ·r below what that branch predicts.
SI units: N, m, s.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from nseca.errors import ParameterError


@dataclass(frozen=True)
class DampingFit:
    """The pulley damping and the static branches of two sliding ramps.

    ``pulley_damping`` c_p [N·s/m] (≥ 0); ``loading``/``unloading``: the static end tension
    per level [N] (NaN where a ramp did not measure it); ``rmse_n``: RMS of the
    differences' residuals [N] (how well one c_p explains every level); ``n_points``: the
    differences fitted."""

    pulley_damping: float
    loading: np.ndarray
    unloading: np.ndarray
    rmse_n: float
    n_points: int

    def to_dict(self) -> dict[str, Any]:
        return {"pulley_damping_n_s_per_m": self.pulley_damping, "rmse_n": self.rmse_n,
                "n_points": self.n_points}


def damping_lever(mechanism: Any, spring_tension: Any) -> np.ndarray:
    """λ(F_c) = 1/(|dF_c/dξ|·S) [m/N] of ``mechanism`` at spring-side tensions F_c
    (module docstring; :meth:`TriangularSpringMechanism.damping_lever
    <nseca.mechanism.TriangularSpringMechanism.damping_lever>`): the end tension a damping
    c_p adds per N/s of spring-side rate; NaN at and above the mechanism's peak tension
    (no ξ gives it)."""
    f = np.asarray(spring_tension, dtype=float)
    f = np.where(f < mechanism.peak_tension, f, np.nan)
    if not np.any(np.isfinite(f)):
        return np.full(f.shape, np.nan)
    out = np.full(f.shape, np.nan)
    inside = np.isfinite(f)
    out[inside] = np.asarray(mechanism.damping_lever(mechanism.xi_from_tension(f[inside])),
                             dtype=float)
    return out


def fit_pulley_damping(lever: Any, rates: Any, loading: Any, unloading: Any
                       ) -> DampingFit:
    """c_p and the static branches (module docstring) from ramps at ``rates`` (r₁, r₂)
    [N/s]: ``loading``/``unloading`` the end tensions [N] measured per rate (rows) and
    level (columns), ``lever`` the levels' λ [m/N] (:func:`damping_lever`). Levels a ramp
    did not measure or without a lever (NaN) are left out of the fit. Raises
    ParameterError for rates that are not two distinct positive values or shapes that do
    not match."""
    r = np.asarray(rates, dtype=float)
    lam = np.asarray(lever, dtype=float)
    up = np.asarray(loading, dtype=float)
    down = np.asarray(unloading, dtype=float)
    if r.shape != (2,) or not np.all(np.isfinite(r) & (r > 0)) or r[0] == r[1]:
        raise ParameterError("rates", r.tolist(), "two distinct ramp rates > 0 N/s")
    for name, a in (("loading", up), ("unloading", down)):
        if a.shape != (2, lam.size):
            raise ParameterError(name, a.shape, f"(2 rates, {lam.size} levels)")
    if np.any(lam[np.isfinite(lam)] <= 0):
        raise ParameterError("lever", lam.tolist(), "values > 0 m/N (NaN: a level left out)")
    dr = r[0] - r[1]
    # per level and branch: difference = sign·c_p·λ·(r₁ − r₂)
    x = np.concatenate([lam * dr, -lam * dr])
    d = np.concatenate([up[0] - up[1], down[0] - down[1]])
    ok = np.isfinite(d) & np.isfinite(x)
    if not np.any(ok):
        cp = 0.0
        rmse = float("nan")
    else:
        cp = max(0.0, float(np.dot(x[ok], d[ok]) / np.dot(x[ok], x[ok])))
        rmse = float(np.sqrt(np.mean((d[ok] - cp * x[ok]) ** 2)))
    shift = cp * lam[None, :] * r[:, None]
    return DampingFit(pulley_damping=cp, loading=_mean_over_rates(up - shift),
                      unloading=_mean_over_rates(down + shift), rmse_n=rmse,
                      n_points=int(np.count_nonzero(ok)))


def _mean_over_rates(a: np.ndarray) -> np.ndarray:
    """Per level (column), the mean of the rates' finite values (NaN if none)."""
    n = np.sum(np.isfinite(a), axis=0)
    total = np.nansum(a, axis=0)
    return np.where(n > 0, total / np.maximum(n, 1), np.nan)
