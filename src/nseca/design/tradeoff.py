"""The size–accuracy trade-off: the best RMSE as the size envelope grows.

For each envelope size s [m] the mechanism must fit a square box: a ≤ s (width) and
b + c ≤ s (height; ``b_max`` is set to s so that only the height binds); every other
bound (k, a_min, c, max_deflection, capacity) is taken from the base
:class:`DesignBounds`. Each size is optimized with
:func:`nseca.design.optimize.fit_mechanism` (same seed). A size whose largest stroke
does not reach the fit range is reported as infeasible (``feasible = False``, RMSE inf,
the reason in ``reason``) rather than skipped.

Checked before any work: every size is a length in [1 mm, 0.5 m]
(:data:`~nseca.design.bounds.LENGTH_RANGE`) that fits the base bounds (> a_min,
≥ b_min + c_min), at most :data:`MAX_SIZES` sizes, ``n_starts`` in [1, 64]. If **no** size
reaches the fit range (every largest stroke is too short) a ParameterError names ``sizes``,
the values and the smallest size that would reach it (:func:`smallest_size`, bisection on
the largest stroke, which grows with the size); if every reachable size still fails the
other constraints, a DomainError says so. A trade-off with no feasible size has nothing
to show.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from nseca.design.bounds import LENGTH_RANGE, DesignBounds
from nseca.design.metrics import DEFAULT_POINTS, check_points, evaluate_fit
from nseca.design.optimize import check_starts, fit_mechanism
from nseca.design.ranges import FitRange, default_fit_range
from nseca.design.target import passive_force, validate_target
from nseca.errors import DomainError, ParameterError
from nseca.muscle import Muscle

#: Default envelope sizes [m].
DEFAULT_SIZES = tuple(np.round(np.arange(0.03, 0.0801, 0.005), 4).tolist())
#: The most envelope sizes one trade-off evaluates (each is one optimization).
MAX_SIZES = 256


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
    if isinstance(size, bool) or not isinstance(size, (int, float, np.floating)) \
            or size not in LENGTH_RANGE:
        raise ParameterError("size", size, f"an envelope size {LENGTH_RANGE.allowed()}")
    if size <= base.a_min:
        raise ParameterError("size", size, f"> a_min = {base.a_min!r} m")
    if size < base.b_min + base.c_min:
        raise ParameterError("size", size,
                             f">= b_min + c_min = {base.b_min + base.c_min!r} m")
    return base.replace(a_max=float(size), b_max=float(size), height_max=float(size),
                        c_max=max(base.c_min, min(base.c_max, float(size) - base.b_min)))


def smallest_size(reach: float, base: DesignBounds) -> float | None:
    """The smallest square envelope side [m] (within :data:`LENGTH_RANGE`) whose largest
    stroke reaches the extension ``reach`` [m], to 1e-6 m; None if even 0.5 m does not.

    The largest stroke grows with the size (a stays at a_min while b and c may grow), so
    bisection finds it.
    """
    lo = max(float(np.nextafter(base.a_min, math.inf)), base.b_min + base.c_min)
    hi = LENGTH_RANGE.hi
    if lo > hi or envelope_bounds(hi, base).max_stroke()[0] < reach:
        return None
    if envelope_bounds(lo, base).max_stroke()[0] >= reach:
        return lo
    while hi - lo > 1e-6:
        mid = 0.5 * (lo + hi)
        if envelope_bounds(mid, base).max_stroke()[0] >= reach:
            hi = mid
        else:
            lo = mid
    return hi


def _check_sizes(sizes, base: DesignBounds) -> list[float]:
    """The sizes as floats, each valid for ``base`` (ParameterError naming ``sizes``)."""
    try:
        values = list(sizes)
    except TypeError:
        raise ParameterError("sizes", sizes, "a sequence of envelope sizes in m") from None
    if not values:
        raise ParameterError("sizes", sizes, "at least one envelope size in m")
    if len(values) > MAX_SIZES:
        raise ParameterError("sizes", f"{len(values)} sizes",
                             f"at most {MAX_SIZES} envelope sizes (one optimization each)")
    for s in values:
        try:
            envelope_bounds(s, base)
        except ParameterError as exc:
            raise ParameterError("sizes", s, exc.allowed) from None
    return [float(s) for s in values]


def size_tradeoff(muscle: Muscle, sizes=DEFAULT_SIZES, fit_range: FitRange | None = None,
                  target: str = "fiber", *, base: DesignBounds | None = None, seed: int = 0,
                  n_starts: int = 4, n_points: int = DEFAULT_POINTS,
                  progress=None) -> TradeoffResult:
    """Best RMSE for each envelope size in ``sizes`` (ascending) — see the module doc.

    ``progress`` optionally wraps the iteration over sizes (e.g. a progress bar). Raises
    ParameterError (naming ``sizes`` and the smallest size needed) when no size reaches
    the fit range, DomainError when every reachable size fails another constraint.
    """
    validate_target(target)
    check_starts(n_starts, seed)
    check_points(n_points)
    base = DesignBounds.realistic() if base is None else base
    values = _check_sizes(sizes, base)
    fr = default_fit_range(muscle, target) if fit_range is None else fit_range
    strokes = [envelope_bounds(s, base).max_stroke()[0] for s in values]
    if max(strokes) < fr.hi:
        need = smallest_size(fr.hi, base)
        big = values[int(np.argmax(strokes))]
        short = (f"the fit range's end {fr.hi * 1e3:.2f} mm (at {big!r} m the largest "
                 f"stroke is {max(strokes) * 1e3:.2f} mm)")
        if need is None:
            raise ParameterError("sizes", values,
                                 f"sizes that include one whose largest stroke reaches {short}, "
                                 f"but no size "
                                 f"up to {LENGTH_RANGE.hi:g} m does: shorten the range or "
                                 "lower a_min")
        raise ParameterError("sizes", values,
                             f"sizes that include one >= {need:.4g} m, the smallest square "
                             f"envelope whose largest stroke reaches {short}")
    dl = fr.grid(n_points)
    tf = passive_force(muscle, dl, target)
    stroke_of = dict(zip(values, strokes, strict=True))
    rows = []
    for s in (progress(values) if progress else values):
        bounds = envelope_bounds(s, base)
        max_stroke = stroke_of[s]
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
    if not any(r.feasible for r in rows):
        last = rows[-1]
        raise DomainError(f"size_tradeoff: no envelope size in {values} m gives a feasible "
                          f"design (at {last.size!r} m: {last.reason})")
    return TradeoffResult(muscle.params.name, target, fr, tuple(rows))
