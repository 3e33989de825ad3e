"""How well a mechanism's passive curve matches a target over the fit range.

All metrics are computed exactly through the mechanism's API
(:meth:`TriangularSpringMechanism.tension_from_extension`, Eq. 9–14) on an evenly spaced
grid of the fit range.

**Beyond the stroke.** A mechanism whose stroke Δl(0) is shorter than the fit range is at
its hard stop there (ξ = 0, spring fully compressed): the cable cannot extend further, so
the mechanism has no force–extension curve at those extensions and cannot emulate the
muscle there at all. Such points are never dropped silently: the design is flagged
``covers_range = False``, its full-range ``rmse`` and ``max_error`` are **infinite** (and
``r_squared`` undefined, NaN → ``null`` in JSON), and the same metrics over the part the
stroke does cover are reported beside them as ``rmse_covered`` / ``max_error_covered``
together with ``covered_fraction`` (the fraction of the range's length covered).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import ArrayLike

from nseca.errors import ParameterError
from nseca.mechanism import TriangularSpringMechanism

#: Points of the evaluation grid over the fit range.
DEFAULT_POINTS = 201


@dataclass(frozen=True)
class FitMetrics:
    """Fit of a mechanism to a target over a range; forces in N, lengths in m."""

    rmse: float
    """Root-mean-square tension error over the whole range [N]; inf if not covered."""
    max_error: float
    """Largest absolute tension error over the whole range [N]; inf if not covered."""
    r_squared: float
    """1 − SS_res/SS_tot over the whole range; NaN if not covered."""
    covers_range: bool
    """Whether the stroke reaches the end of the fit range."""
    covered_fraction: float
    """(min(stroke, hi) − lo)/(hi − lo), clipped to [0, 1]."""
    rmse_covered: float
    """RMSE over the grid points within the stroke [N] (NaN if none)."""
    max_error_covered: float
    """Largest absolute error over the grid points within the stroke [N] (NaN if none)."""
    stroke: float
    """The mechanism's stroke Δl(0) [m]."""
    peak_force: float
    """Largest tension over the (covered) fit range, F_c at min(hi, stroke) [N]."""
    n_points: int

    def to_dict(self) -> dict:
        return asdict(self)


def _rmse(err: np.ndarray) -> float:
    return float(np.sqrt(np.mean(err * err))) if err.size else math.nan


def _maxabs(err: np.ndarray) -> float:
    return float(np.max(np.abs(err))) if err.size else math.nan


def mechanism_force(mechanism: TriangularSpringMechanism, extension: ArrayLike) -> np.ndarray:
    """Tension [N] at ``extension`` [m]; NaN beyond the stroke (the hard stop), 0 below 0."""
    dl = np.asarray(extension, dtype=float)
    out = np.full(dl.shape, np.nan)
    inside = (dl >= 0.0) & (dl <= mechanism.stroke)
    out[dl < 0.0] = 0.0  # a slack cable carries no tension
    if np.any(inside):
        out[inside] = mechanism.tension_from_extension(dl[inside])
    return out


def evaluate_fit(mechanism: TriangularSpringMechanism, extension: np.ndarray,
                 target_force: np.ndarray) -> FitMetrics:
    """Metrics of ``mechanism`` against ``target_force`` [N] sampled at ``extension`` [m].

    ``extension`` is the evaluation grid (evenly spaced over the fit range, ascending).
    """
    dl = np.asarray(extension, dtype=float)
    target = np.asarray(target_force, dtype=float)
    stroke = float(mechanism.stroke)
    lo, hi = float(dl[0]), float(dl[-1])
    inside = dl <= stroke
    covers = bool(stroke >= hi)
    force = mechanism_force(mechanism, dl[inside])
    err = force - target[inside]
    rmse_c, max_c = _rmse(err), _maxabs(err)
    if covers:
        ss_tot = float(np.sum((target - target.mean()) ** 2))
        r2 = 1.0 - float(np.sum(err * err)) / ss_tot if ss_tot > 0 else math.nan
        rmse, max_error = rmse_c, max_c
    else:
        rmse = max_error = math.inf
        r2 = math.nan
    covered = min(max((min(stroke, hi) - lo) / (hi - lo), 0.0), 1.0)
    peak = float(mechanism.tension_from_extension(min(hi, stroke))) if stroke >= lo else 0.0
    return FitMetrics(rmse=rmse, max_error=max_error, r_squared=r2, covers_range=covers,
                      covered_fraction=covered, rmse_covered=rmse_c, max_error_covered=max_c,
                      stroke=stroke, peak_force=peak, n_points=int(dl.size))


#: Allowed numbers of grid points over the fit range (≥ 3 for a curve; beyond 100 001 the
#: metrics do not change and the memory grows).
POINTS_RANGE = (3, 100001)


def check_points(n_points: object) -> int:
    """``n_points`` if it is an integer in :data:`POINTS_RANGE`, else ParameterError."""
    lo, hi = POINTS_RANGE
    if isinstance(n_points, bool) or not isinstance(n_points, (int, np.integer)) \
            or not lo <= n_points <= hi:
        raise ParameterError("n_points", n_points, f"an integer in [{lo}, {hi}]")
    return int(n_points)
