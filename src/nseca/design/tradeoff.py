"""The size–accuracy trade-off: the best RMSE as the size envelope grows.

For each envelope size s [m] the mechanism must fit a square box: a ≤ s (width) and
b + c ≤ s (height; ``b_max`` is set to s so that only the height binds); every other
bound (k, a_min, c, max_deflection, capacity) is taken from the base
:class:`DesignBounds`. Each size is optimized with
:func:`nseca.design.optimize.fit_mechanism` (same seed). A size whose largest stroke
does not reach the fit range is reported as infeasible (``feasible = False``, RMSE inf,
the reason in ``reason``) rather than skipped.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from nseca.design.bounds import DesignBounds
from nseca.design.metrics import DEFAULT_POINTS, evaluate_fit
from nseca.design.optimize import fit_mechanism
from nseca.design.ranges import FitRange, default_fit_range
from nseca.design.target import passive_force, validate_target
from nseca.errors import DomainError, ParameterError
from nseca.muscle import Muscle

#: Default envelope sizes [m].
DEFAULT_SIZES = tuple(np.round(np.arange(0.03, 0.0801, 0.005), 4).tolist())


@dataclass(frozen=True)
class TradeoffRow:
    """The best design within a square envelope of side ``size`` [m]."""

    size: float
    feasible: bool
    rmse: float
    max_error: float
    k: float
    a: float
    b: float
    c: float
    stroke: float
    """The design's stroke [m]; for an infeasible size the largest stroke in the envelope."""
    active_constraints: tuple[str, ...]
    reason: str = ""

    def to_dict(self) -> dict:
        return {"size": self.size, "feasible": self.feasible, "rmse": self.rmse,
                "max_error": self.max_error, "k": self.k, "a": self.a, "b": self.b,
                "c": self.c, "stroke": self.stroke,
                "active_constraints": list(self.active_constraints), "reason": self.reason}


@dataclass(frozen=True)
class TradeoffResult:
    muscle: str
    target: str
    fit_range: FitRange
    rows: tuple[TradeoffRow, ...]

    def to_dict(self) -> dict:
        return {"muscle": self.muscle, "target": self.target, "method": "tradeoff",
                "range": list(self.fit_range.as_tuple()), "range_source": self.fit_range.source,
                "envelope": "a <= size, b + c <= size", "rows": [r.to_dict() for r in self.rows]}

    def table(self) -> str:
        """The trade-off as a text table (sizes and lengths in mm, forces in N)."""
        head = (f"{'size/mm':>8} {'rmse/N':>8} {'max/N':>8} {'k/(N/m)':>9} {'a/mm':>6} "
                f"{'b/mm':>6} {'c/mm':>6} {'stroke/mm':>9}  active")
        lines = [head]
        for r in self.rows:
            if not r.feasible:
                lines.append(f"{r.size * 1e3:8.1f} {'-':>8} {'-':>8}  infeasible: {r.reason}")
                continue
            lines.append(f"{r.size * 1e3:8.1f} {r.rmse:8.3f} {r.max_error:8.3f} {r.k:9.1f} "
                         f"{r.a * 1e3:6.2f} {r.b * 1e3:6.2f} {r.c * 1e3:6.2f} "
                         f"{r.stroke * 1e3:9.2f}  {', '.join(r.active_constraints)}")
        return "\n".join(lines)


def envelope_bounds(size: float, base: DesignBounds) -> DesignBounds:
    """``base`` restricted to a square envelope of side ``size`` [m]."""
    if not (isinstance(size, (int, float)) and math.isfinite(size)) or size <= base.a_min:
        raise ParameterError("size", size, f"a finite length > a_min = {base.a_min!r} m")
    if size < base.b_min + base.c_min:
        raise ParameterError("size", size,
                             f">= b_min + c_min = {base.b_min + base.c_min!r} m")
    return base.replace(a_max=float(size), b_max=float(size), height_max=float(size),
                        c_max=min(base.c_max, float(size) - base.b_min))


def size_tradeoff(muscle: Muscle, sizes=DEFAULT_SIZES, fit_range: FitRange | None = None,
                  target: str = "fiber", *, base: DesignBounds | None = None, seed: int = 0,
                  n_starts: int = 4, n_points: int = DEFAULT_POINTS,
                  progress=None) -> TradeoffResult:
    """Best RMSE for each envelope size in ``sizes`` (ascending) — see the module doc.

    ``progress`` optionally wraps the iteration over sizes (e.g. a progress bar).
    """
    validate_target(target)
    base = DesignBounds.realistic() if base is None else base
    fr = default_fit_range(muscle, target) if fit_range is None else fit_range
    dl = fr.grid(n_points)
    tf = passive_force(muscle, dl, target)
    values = [float(s) for s in sizes]
    if not values:
        raise ParameterError("sizes", sizes, "at least one envelope size in m")
    rows = []
    for s in (progress(values) if progress else values):
        bounds = envelope_bounds(s, base)
        max_stroke = bounds.max_stroke()[0]
        if max_stroke < fr.hi:
            rows.append(TradeoffRow(s, False, math.inf, math.inf, math.nan, math.nan, math.nan,
                                    math.nan, max_stroke, (),
                                    f"largest stroke {max_stroke * 1e3:.2f} mm < fit range "
                                    f"{fr.hi * 1e3:.2f} mm"))
            continue
        try:
            mech, active = fit_mechanism(dl, tf, bounds, seed=seed, n_starts=n_starts)
        except DomainError as exc:
            rows.append(TradeoffRow(s, False, math.inf, math.inf, math.nan, math.nan,
                                    math.nan, math.nan, max_stroke, (), str(exc)))
            continue
        m = evaluate_fit(mech, dl, tf)
        rows.append(TradeoffRow(s, True, m.rmse, m.max_error, mech.k, mech.a, mech.b, mech.c,
                                m.stroke, active))
    return TradeoffResult(muscle.params.name, target, fr, tuple(rows))
