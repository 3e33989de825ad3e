"""The fit range: the actuator extensions [m] over which a mechanism must match a muscle.

The actuator's rest length is the muscle's rest state (l_opt for the fiber target, the
slack state l_opt·cos φ0 + l_ts for the musculotendon target, see
:mod:`nseca.design.target`); the fit range is measured as extension beyond it.

Default ranges, in this order:

1. **arm26 table** — a muscle of OpenSim's arm26 model (same name and same l_opt, slack
   length as the model): ``[0, max length − rest length]`` over the elbow 0°→90° sweep
   stored in :mod:`nseca.design.arm26_ranges` (computed once with OpenSim by
   ``scripts/design_arm26_ranges.py``). BIClong's fiber goes 0.1157 → 0.1486 m: 0–32.9 mm.
2. **passive-force fallback** — a muscle not in that table (a user's ``.osim``), or a muscle
   that never extends beyond its rest state in the sweep (TRIlat and TRImed: their fibers
   stay shorter than l_opt between 0° and 90°, so their passive force is zero over the
   whole motion and there is nothing to fit): ``[0, Δl*]`` where Δl* is the extension at
   which the target passive force reaches ``FALLBACK_PASSIVE_FORCE`` = 0.1·F0. For Thelen's
   curve with k_PE = 4, ε0 = 0.6 that is 0.278·l_opt of fiber extension. The chosen rule is
   recorded in :attr:`FitRange.source` and printed by the CLI.

A user can always pass an explicit range (``--range LO:HI``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from nseca.design.arm26_ranges import ARM26_LENGTHS, ARM26_SWEEP
from nseca.design.target import TARGETS, passive_force, rest_length, validate_target
from nseca.errors import DomainError, ParameterError
from nseca.muscle import Muscle

#: Target passive force (normalized to F0) at the end of the fallback range.
FALLBACK_PASSIVE_FORCE = 0.1

#: Relative tolerance for recognizing a muscle as the arm26 one (l_opt and slack length).
_MATCH_RTOL = 1e-9


@dataclass(frozen=True)
class FitRange:
    """Closed extension interval ``[lo, hi]`` [m] with ``0 ≤ lo < hi``, and where it came from."""

    lo: float
    hi: float
    source: str = "user"

    def __post_init__(self) -> None:
        for name in ("lo", "hi"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)) \
                    or not math.isfinite(float(value)):
                raise ParameterError(name, value, "a finite number of metres", "FitRange")
            object.__setattr__(self, name, float(value))
        if self.lo < 0.0:
            raise ParameterError("lo", self.lo, ">= 0 m (extension beyond the rest length)",
                                 "FitRange")
        if self.hi <= self.lo:
            raise ParameterError("hi", self.hi, f"> lo = {self.lo!r} m", "FitRange")
        if self.hi > 1.0:
            raise ParameterError("hi", self.hi, "<= 1 m (an actuator extension)", "FitRange")

    def grid(self, n: int = 201) -> np.ndarray:
        """``n`` evenly spaced extensions from lo to hi inclusive [m]."""
        return np.linspace(self.lo, self.hi, int(n))

    def as_tuple(self) -> tuple[float, float]:
        return (self.lo, self.hi)

    def to_dict(self) -> dict:
        return {"lo": self.lo, "hi": self.hi, "source": self.source}


def parse_range(text: str) -> FitRange:
    """Parse ``"LO:HI"`` (metres) into a :class:`FitRange`; ParameterError if malformed."""
    allowed = "'LO:HI' in metres with 0 <= LO < HI, e.g. '0:0.033'"
    if not isinstance(text, str) or text.count(":") != 1:
        raise ParameterError("range", text, allowed)
    lo_s, hi_s = (p.strip() for p in text.split(":"))
    try:
        lo, hi = float(lo_s), float(hi_s)
    except ValueError:
        raise ParameterError("range", text, allowed) from None
    if not (math.isfinite(lo) and math.isfinite(hi)) or lo < 0.0 or hi <= lo or hi > 1.0:
        raise ParameterError("range", text, allowed + " and HI <= 1")
    return FitRange(lo, hi, source="user (--range)")


def _arm26_row(muscle: Muscle) -> dict[str, float] | None:
    p = muscle.params
    row = ARM26_LENGTHS.get(p.name)
    if row is None:
        return None
    slack = p.optimal_fiber_length * math.cos(p.pennation_angle_at_optimal) \
        + p.tendon_slack_length
    same = math.isclose(row["optimal_fiber_length"], p.optimal_fiber_length,
                        rel_tol=_MATCH_RTOL) and math.isclose(row["slack_length"], slack,
                                                              rel_tol=_MATCH_RTOL)
    return row if same else None


def fallback_extension(muscle: Muscle, target: str = "fiber",
                       force_fraction: float = FALLBACK_PASSIVE_FORCE) -> float:
    """Extension [m] beyond the rest state where the passive target force = fraction·F0."""
    validate_target(target)
    if not (0.0 < force_fraction < 1.0):
        raise ParameterError("force_fraction", force_fraction, "in (0, 1)")
    f_goal = force_fraction * muscle.params.max_isometric_force

    def gap(dl: float) -> float:
        return float(passive_force(muscle, np.array([dl]), target)[0]) - f_goal

    hi = 0.05 * rest_length(muscle, target)
    while gap(hi) < 0.0:
        hi *= 2.0
        if hi > 2.0 * rest_length(muscle, target):
            raise DomainError(f"{muscle.params.name}: the passive {target} force never "
                              f"reaches {force_fraction}·F0; pass an explicit range")
    return float(brentq(gap, 0.0, hi, xtol=1e-12, rtol=1e-12))


def default_fit_range(muscle: Muscle, target: str = "fiber") -> FitRange:
    """The default fit range of ``muscle`` for ``target`` (see the module docstring)."""
    validate_target(target)
    row = _arm26_row(muscle)
    name = muscle.params.name
    if row is not None:
        if target == "fiber":
            hi = row["fiber_length_max"] - row["optimal_fiber_length"]
            what = f"fiber {row['optimal_fiber_length']:.4f} -> {row['fiber_length_max']:.4f} m"
        else:
            hi = row["mt_length_max"] - row["slack_length"]
            what = f"musculotendon {row['slack_length']:.4f} -> {row['mt_length_max']:.4f} m"
        if hi > 1e-4:
            return FitRange(0.0, hi, source=f"arm26 motion ({ARM26_SWEEP}): {what}")
        reason = (f"{name} never extends beyond its rest state in the arm26 motion "
                  f"(max {what.split()[0]} length "
                  f"{row['fiber_length_max' if target == 'fiber' else 'mt_length_max']:.4f} m)")
    else:
        reason = f"{name} is not an arm26 muscle"
    hi = fallback_extension(muscle, target)
    return FitRange(0.0, hi, source=f"fallback: {reason}; range ends where the passive "
                                    f"force reaches {FALLBACK_PASSIVE_FORCE}·F0")


__all__ = ["FALLBACK_PASSIVE_FORCE", "TARGETS", "FitRange", "default_fit_range",
           "fallback_extension", "parse_range"]
