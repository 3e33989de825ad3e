"""Force-scaled designs: a mechanism that matches S times a muscle's passive curve.

A muscle stronger than the actuator (a soleus, F0 ≈ 3.5 kN, against a 196 N tension
sensor) cannot be matched at full scale, and a weak one may use a fraction of the
actuator's range. A design at force scale S fits the mechanism to S·F_PE over the fit
range (:func:`nseca.design.target.passive_force` with ``force_scale``), and every later
stage emulates the muscle S times as strong (F0' = S·F0), so the virtual muscle and its
passive mechanism agree (:class:`~nseca.sim.experiments.setup.ExperimentSetup`'s
``force_scale``, read from the design file).

:func:`auto_force_scale` finds the **largest** S at which the optimized design matches
the scaled curve to :data:`ACCURACY` (RMSE ≤ 3 % of the scaled peak S·F_PE(hi)) within
the bounds — the envelope, the spring sensor's travel and the tension the sensor and the
motor hold (``capacity``: F_c(hi) ≤ capacity), and the peak tension the hardware needs
(``min_peak_tension``). The search starts at the largest scale the capacity admits,
S_max = capacity / F_PE(hi) (capped at :data:`~nseca.design.target.FORCE_SCALE_MAX`),
steps down by :data:`STEP` (0.8) until the accuracy holds, then bisects (in log S) between the
last failing and the first passing scale to :data:`RESOLUTION`; the answer is rounded
down to three significant digits and designed once more at that scale.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from nseca.design.bounds import DesignBounds
from nseca.design.metrics import DEFAULT_POINTS
from nseca.design.ranges import FitRange
from nseca.design.result import DesignResult
from nseca.design.target import FORCE_SCALE_MAX, check_force_scale, passive_force
from nseca.errors import DomainError
from nseca.muscle import Muscle

#: Accuracy a force-scaled design must reach: RMSE ≤ 3 % of the scaled peak (issue 17).
ACCURACY = 0.03
#: Smallest force scale the search tries.
SCALE_MIN = 1e-3
#: Factor between the scales of the downward search.
STEP = 0.8
#: Relative width at which the bisection stops (1 %).
RESOLUTION = 0.01


def relative_rmse(design: DesignResult, peak: float) -> float:
    """The design's RMSE over the scaled peak S·F_PE(hi) (``peak``: F_PE(hi) at S = 1)."""
    return float(design.rmse) / (design.force_scale * peak)


def _round_down(x: float, digits: int = 3) -> float:
    e = math.floor(math.log10(x)) - digits + 1
    return math.floor(x / 10.0**e) * 10.0**e


def auto_force_scale(muscle: Muscle, fit_range: FitRange, target: str = "fiber", *,
                     bounds: DesignBounds | None = None, seed: int = 0, n_starts: int = 4,
                     n_points: int = DEFAULT_POINTS, accuracy: float = ACCURACY
                     ) -> DesignResult:
    """The design at the largest force scale S that matches S·F_PE to ``accuracy``
    (module docstring). DomainError if the muscle has no passive force over the range,
    or no scale in [:data:`SCALE_MIN`, S_max] reaches the accuracy (naming the best)."""
    from nseca.design.optimize import check_reachable, default_bounds, optimize_design

    b = default_bounds() if bounds is None else bounds
    check_reachable(fit_range, b)
    peak = float(np.max(passive_force(muscle, fit_range.grid(n_points), target)))
    name = muscle.params.name
    if not peak > 0.0:
        raise DomainError(f"{name}: the passive force is 0 over the fit range "
                          f"{fit_range.lo:.6g}-{fit_range.hi:.6g} m: no force scale makes a "
                          "curve to match (choose a range where the muscle is stretched)")
    s_max = min(FORCE_SCALE_MAX, b.capacity / peak) if math.isfinite(b.capacity) \
        else FORCE_SCALE_MAX
    tried: dict[float, DesignResult] = {}

    def design(s: float) -> DesignResult:
        if s not in tried:
            tried[s] = optimize_design(muscle, fit_range, target, bounds=b, seed=seed,
                                       n_starts=n_starts, n_points=n_points, force_scale=s)
        return tried[s]

    def good(s: float) -> bool:
        try:
            return relative_rmse(design(s), peak) <= accuracy
        except DomainError:  # no feasible design at this scale
            return False

    s_bad, s_ok = math.inf, s_max
    while not good(s_ok):
        s_bad, s_ok = s_ok, s_ok * STEP
        if s_ok < SCALE_MIN:
            best = min(tried.values(), key=lambda d: relative_rmse(d, peak), default=None)
            what = (f"the best is {100 * relative_rmse(best, peak):.3g} % at S = "
                    f"{best.force_scale:.4g}" if best is not None else "no design is feasible")
            raise DomainError(f"{name}: no force scale in [{SCALE_MIN:g}, {s_max:.4g}] matches "
                              f"the passive curve to {100 * accuracy:g} % of its scaled peak "
                              f"within the bounds ({what}); relax the bounds or shorten the "
                              "range")
    while math.isfinite(s_bad) and s_bad / s_ok > 1.0 + RESOLUTION:
        mid = math.sqrt(s_ok * s_bad)
        if good(mid):
            s_ok = mid
        else:
            s_bad = mid
    s = check_force_scale(max(_round_down(s_ok), SCALE_MIN))
    result = design(s) if good(s) else design(s_ok)
    note = (f"force scale S = {result.force_scale:.6g} found automatically: the largest that "
            f"matches S·F_PE to RMSE ≤ {100 * accuracy:g} % of the scaled peak "
            f"({100 * relative_rmse(result, peak):.3g} % here) within the bounds "
            f"(search from S_max = {s_max:.4g}, {len(tried)} designs)")
    return dataclasses.replace(result, notes=(*result.notes, note))
