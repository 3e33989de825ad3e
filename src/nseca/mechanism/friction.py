"""Load-dependent pulley friction of the NSECA and its compensation (paper §4.1, Eq. 19–21).

Two tensions: ``F_c1``, the tension at the cable end (what a load or the BSLS-1 sensor
sees), and ``F_c``, the tension the spring mechanism sees (what ξ measures through
Eq. 9–13). The pulleys lose the fraction

    k1 = (F_c1 − F_c)/F_c1                      (Eq. 19)
    k1 = u·F_c1^v + w                           (Eq. 20, fitted; paper: u = −0.4077,
                                                 v = −0.603, w = 0.247)

so F_c = F_c1·(1 − k1(F_c1)) (forward) and F_c1 = F_c/(1 − k1(F_c1)) (Eq. 21, implicit).

Low- and high-force rule (a modelling decision, documented here and in the tests).
Eq. 20 is a curve fit; taken literally it leaves the physical range 0 ≤ k1 < 1. With the
paper's fit k1 < 0 below the crossover F_c1* = (−w/u)^(1/v) ≈ 2.2958 N, and k1 → −∞ as
F_c1 → 0 (v < 0): the pulleys would *amplify* the force, F_c > F_c1, which passive
pulleys cannot do; other fits can reach k1 ≥ 1 (the spring would see no or negative
tension). So the model uses the **effective** coefficient

    k1_eff(F_c1) = clip(u·F_c1^v + w, 0, k1_max),   0 < k1_max < 1 (default 0.9),

"friction cannot amplify a force, and cannot swallow all of it". Where Eq. 20 is negative
(for the paper's fit: below the crossover) this makes the friction model the identity
(F_c = F_c1; compensation does nothing), and the loss F_c1·k1_eff goes to 0 with the
load, as a loss must; it equals the alternative rule "no compensation below a low-force
threshold" with the threshold at the crossover, where both are continuous. The forward map
F_c1 ↦ F_c1·(1 − k1_eff) is then continuous, passes through 0 and grows without bound;
construction checks (in closed form) that it is strictly increasing, so its inverse
:meth:`PulleyFriction.compensate` is unique and ``compensate(spring_side_tension(F)) == F``
to rounding. For the paper's fit the forward slope is 0.753 + 0.162·F_c1^−0.603 > 0 above
the crossover and 1 below it. The raw Eq. 20 stays available as :meth:`PulleyFriction.k1`.
The model is the paper's: static, one value per tension (no direction of motion, no
hysteresis; the plant may add those). SI units: N.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from nseca.errors import DomainError, ParameterError
from nseca.mechanism._checks import (
    as_array,
    fields_from_dict,
    out,
    real_parameter,
    real_scalar,
)
from nseca.mechanism._solve import newton_bracketed, newton_bracketed_scalar

_OWNER = "PulleyFriction"
_EPS = float(np.finfo(float).eps)

FloatOrArray = float | np.ndarray


@dataclass(frozen=True)
class PulleyFriction:
    """Pulley friction k1(F_c1) = u·F_c1^v + w (Eq. 20), with ``u`` [N^−v], ``v`` and ``w``
    dimensionless, and the physical clamp ``k1_max`` (module docstring).

    Validated on construction (:class:`~nseca.errors.ParameterError`): u, v, w finite reals;
    0 < k1_max < 1; and the clamped forward map F_c1 ↦ F_c1·(1 − k1_eff(F_c1)) strictly
    increasing. That last rule is checked exactly: on the unclamped range its slope is
    1 − w − (1 + v)·z with z = u·F_c1^v, which is linear in z, so it suffices to check the
    two ends of the z-interval where 0 < k1 < k1_max.
    """

    u: float
    v: float
    w: float
    k1_max: float = 0.9

    def __post_init__(self) -> None:
        for name in ("u", "v", "w"):
            object.__setattr__(
                self, name, real_parameter(_OWNER, name, getattr(self, name), "finite")
            )
        k1_max = real_parameter(_OWNER, "k1_max", self.k1_max, "0 < k1_max < 1")
        if not 0.0 < k1_max < 1.0:
            raise ParameterError("k1_max", self.k1_max, "0 < k1_max < 1", owner=_OWNER)
        object.__setattr__(self, "k1_max", k1_max)
        self._check_monotone()
        object.__setattr__(self, "_pieces", self._build_pieces())

    # -- named sets and serialization -----------------------------------------------------

    @classmethod
    def paper(cls) -> PulleyFriction:
        """The paper's fit (§5.2, Fig. 10): u = −0.4077, v = −0.603, w = 0.247."""
        return cls(u=-0.4077, v=-0.603, w=0.247)

    def scaled(self, share: float) -> PulleyFriction:
        """The fit with its loss scaled by ``share`` ∈ [0, 1]: k1 → share·k1 (u, w scaled,
        v kept): the dissipative share β of the loss (docs/twin.md). ``share`` = 1 returns
        ``self``."""
        if not (math.isfinite(share) and 0.0 <= share <= 1.0):
            raise ParameterError("share", share, "in [0, 1]", owner=_OWNER)
        if share == 1.0:
            return self
        return PulleyFriction(self.u * share, self.v, self.w * share, self.k1_max)

    def to_dict(self) -> dict[str, float]:
        """``{"u", "v", "w", "k1_max"}``."""
        return {"u": self.u, "v": self.v, "w": self.w, "k1_max": self.k1_max}

    @classmethod
    def from_dict(cls, d: Any) -> PulleyFriction:
        """Build from ``{"u", "v", "w"}`` (``"k1_max"`` optional); a missing, unknown or
        non-numeric key raises :class:`~nseca.errors.ParameterError` naming it."""
        return cls(**fields_from_dict(_OWNER, d, ("u", "v", "w"), ("k1_max",)))

    # -- characteristic values ------------------------------------------------------------

    @property
    def crossover_tension(self) -> float | None:
        """End tension F_c1* [N] where Eq. 20 crosses k1 = 0, (−w/u)^(1/v); None if it never
        does. For the paper's fit F_c1* ≈ 2.2958 N: below it k1 < 0 and the model is the
        identity."""
        return self._level_tension(0.0)

    @property
    def saturation_tension(self) -> float | None:
        """End tension [N] where Eq. 20 reaches k1 = k1_max; None if it never does."""
        return self._level_tension(self.k1_max)

    # -- Eq. 19–21 ------------------------------------------------------------------------

    def k1(self, end_tension: ArrayLike) -> FloatOrArray:
        """Raw Eq. 20, k1 = u·F_c1^v + w (dimensionless), F_c1 ≥ 0 [N]. Unclamped: it can
        be negative or ≥ 1 (±inf at F_c1 = 0 when v < 0); see :meth:`effective_k1`."""
        f, scalar = self._arg(end_tension, "k1", "end_tension")
        return out(self._power(f, scalar) + self.w, scalar)

    def effective_k1(self, end_tension: ArrayLike) -> FloatOrArray:
        """k1 clipped to [0, k1_max]: the coefficient the model uses (module docstring)."""
        f, scalar = self._arg(end_tension, "effective_k1", "end_tension")
        return out(self._k1_eff(f, scalar), scalar)

    def spring_side_tension(self, end_tension: ArrayLike) -> FloatOrArray:
        """F_c = F_c1·(1 − k1_eff(F_c1)) [N] (Eq. 19 with Eq. 20): the tension the spring
        mechanism sees when the cable end carries ``end_tension`` [N] ≥ 0."""
        f, scalar = self._arg(end_tension, "spring_side_tension", "end_tension")
        return out(f * (1.0 - self._k1_eff(f, scalar)), scalar)

    def dspring_side_tension(self, end_tension: ArrayLike) -> FloatOrArray:
        """dF_c/dF_c1 (dimensionless) of :meth:`spring_side_tension`: 1 − k1_eff − u·v·F_c1^v
        where Eq. 20 is unclamped, 1 − k1_eff where clamped (one-sided at the kinks)."""
        f, scalar = self._arg(end_tension, "dspring_side_tension", "end_tension")
        z = self._power(f, scalar)
        k1 = z + self.w
        k1c = self._k1_eff(f, scalar)
        if scalar:
            return 1.0 - k1c - (self.v * z if 0.0 < k1 < self.k1_max else 0.0)
        return out(1.0 - k1c - np.where((k1 > 0) & (k1 < self.k1_max), self.v * z, 0.0), False)

    def compensate(self, spring_tension: ArrayLike) -> FloatOrArray:
        """End tension F_c1 [N] from the spring-side tension F_c [N] ≥ 0 (Eq. 21):
        the root of F_c1·(1 − k1_eff(F_c1)) = F_c.

        Exact inverse of :meth:`spring_side_tension` (≤ 1e-12 relative; measured: a few
        ulp for the paper's fit), by pieces: Eq. 20 is monotone in F_c1, so the crossover
        and the saturation tension split the F_c1 axis into at most three pieces, located
        for each F_c by the forward images of those break points. On a clamped piece
        k1_eff is a constant k and F_c1 = F_c/(1 − k) in closed form (the identity below
        the crossover). On the smooth piece, f(F_c1) = (1 − w)F_c1 − u·F_c1^(1+v) − F_c is
        strictly increasing and of one convexity (f'' = −u·v·(1 + v)·F_c1^(v−1)), so
        Newton's method started at the proper end of the closed-form bracket
        max(F_c, piece start) ≤ F_c1 ≤ min(F_c/(1 − k1_max), piece end) (from
        0 ≤ k1_eff ≤ k1_max) converges monotonically, safeguarded by bisection.
        """
        f, scalar = self._arg(spring_tension, "compensate", "spring_tension")
        if scalar:
            return self._compensate1(f)
        flat = f.ravel()
        result = np.empty_like(flat)
        images = [p[1] for p in self._pieces]
        piece = np.searchsorted(images, flat, side="right") - 1
        for j, (lo_b, _, hi_b, k_const) in enumerate(self._pieces):
            sel = np.flatnonzero(piece == j)
            if sel.size == 0:
                continue
            target = flat[sel]
            if k_const is not None:
                result[sel] = target / (1.0 - k_const)
                continue
            lo = np.maximum(target, lo_b)
            hi = np.minimum(target / (1.0 - self.k1_max), hi_b)

            def residual(x: np.ndarray, idx: np.ndarray, t=target) -> tuple[np.ndarray, ...]:
                return self._free_residual(x, t[idx], False)

            result[sel] = newton_bracketed(
                residual,
                lo if self._concave else hi,
                lo,
                hi,
                4 * _EPS * hi,
                f"{_OWNER}.compensate",
            )
        return out(np.where(flat == 0, 0.0, result).reshape(f.shape), False)

    # -- internals ------------------------------------------------------------------------
    # Each formula has a scalar path (pure Python, for one sample per call as a control
    # loop makes) and an array path; both compute the same expressions.

    def _arg(self, value: ArrayLike, method: str, name: str) -> tuple[Any, bool]:
        x = real_scalar(value)
        if x is not None:
            if 0.0 <= x < math.inf:
                return x, True
            bad = x
        else:
            arr, scalar = as_array(f"{_OWNER}.{method}", name, value)
            ok = (arr >= 0) & np.isfinite(arr)
            if np.all(ok):
                return arr, scalar
            bad = float(arr[~ok].flat[0]) if arr.ndim else float(arr)
        why = " (a cable cannot push)" if bad < 0 else ""
        raise DomainError(
            f"{_OWNER}.{method}: {name} = {bad!r} N is outside the allowed interval "
            f"[0.0, inf) N, finite{why}"
        )

    def _power(self, f: Any, scalar: bool) -> Any:
        """u·F^v, with F = 0 giving u·(+inf, 1 or 0) for v (<, =, >) 0 and 0·inf = 0."""
        if self.u == 0.0:
            return 0.0 if scalar else np.zeros_like(f)
        if scalar:
            if f == 0.0 and self.v < 0.0:
                return math.copysign(math.inf, self.u)
            return self.u * f**self.v
        with np.errstate(divide="ignore"):
            return self.u * np.power(f, self.v)

    def _k1_eff(self, f: Any, scalar: bool) -> Any:
        k1 = self._power(f, scalar) + self.w
        if scalar:
            return min(max(k1, 0.0), self.k1_max)
        return np.clip(k1, 0.0, self.k1_max)

    def _free_residual(self, x: Any, target: Any, scalar: bool) -> tuple[Any, Any, Any]:
        """f = (1 − w)x − u·x^(1+v) − target on the unclamped piece, f' and f's noise."""
        z = self._power(x, scalar)
        f = x * (1.0 - self.w - z) - target
        noise = 4 * _EPS * (x * (abs(1.0 - self.w) + abs(z)) + target)
        return f, 1.0 - self.w - (1.0 + self.v) * z, noise

    def _compensate1(self, fc: float) -> float:
        if fc == 0.0:
            return 0.0
        j = len(self._pieces) - 1
        while fc < self._pieces[j][1]:
            j -= 1
        lo_b, _, hi_b, k_const = self._pieces[j]
        if k_const is not None:
            return fc / (1.0 - k_const)
        lo = max(fc, lo_b)
        hi = min(fc / (1.0 - self.k1_max), hi_b)
        return newton_bracketed_scalar(
            lambda x: self._free_residual(x, fc, True),
            lo if self._concave else hi,
            lo,
            hi,
            4 * _EPS * hi,
            f"{_OWNER}.compensate",
        )

    @property
    def _concave(self) -> bool:
        """Whether F_c1·(1 − k1) is concave on the unclamped piece (f'' ≤ 0)."""
        return -self.u * self.v * (1.0 + self.v) <= 0.0

    def _build_pieces(self) -> tuple[tuple[float, float, float, float | None], ...]:
        """(start, forward image of start, end, constant k1_eff or None) per piece of the
        F_c1 axis, split where Eq. 20 crosses 0 and k1_max."""
        inner = sorted(t for t in (self.crossover_tension, self.saturation_tension) if t)
        breaks = [0.0, *inner, math.inf]
        pieces = []
        for lo_b, hi_b in itertools.pairwise(breaks):
            k1 = self._power(_interior(lo_b, hi_b), True) + self.w
            k_const = None if 0.0 < k1 < self.k1_max else min(max(k1, 0.0), self.k1_max)
            image = lo_b * (1.0 - self._k1_eff(lo_b, True)) if lo_b > 0 else 0.0
            pieces.append((lo_b, image, hi_b, k_const))
        return tuple(pieces)

    def _level_tension(self, level: float) -> float | None:
        """F with u·F^v + w = level, or None if Eq. 20 never takes that value."""
        if self.u == 0.0 or self.v == 0.0:
            return None
        ratio = (level - self.w) / self.u
        if not ratio > 0.0:
            return None
        try:
            value = ratio ** (1.0 / self.v)
        except OverflowError:  # beyond the float range: never reached
            return None
        return value if math.isfinite(value) and value > 0 else None

    def _check_monotone(self) -> None:
        if self.u == 0.0 or self.v == 0.0:
            return  # k1 constant: the forward map is linear with slope 1 − k1_eff > 0
        z_lo, z_hi = (0.0, math.inf) if self.u > 0 else (-math.inf, 0.0)
        z_lo, z_hi = max(z_lo, -self.w), min(z_hi, self.k1_max - self.w)
        if not z_lo < z_hi:
            return  # Eq. 20 is always clamped: piecewise linear, slopes 1 and 1 − k1_max
        slope = [1.0 - self.w - (1.0 + self.v) * z for z in (z_lo, z_hi)]
        if min(slope) < 0.0 or max(slope) <= 0.0:
            raise ParameterError(
                "(u, v, w)",
                (self.u, self.v, self.w),
                "a fit whose forward map F_c1·(1 − k1_eff(F_c1)) is strictly increasing "
                f"(its slope 1 − w − (1 + v)·u·F_c1^v reaches {min(slope):.6g} where "
                f"0 < k1 < {self.k1_max})",
                owner=_OWNER,
            )


def _interior(lo: float, hi: float) -> float:
    """A point strictly inside (lo, hi), 0 ≤ lo < hi ≤ inf."""
    if math.isinf(hi):
        return 1.0 if lo == 0.0 else 2.0 * lo
    return 0.5 * hi if lo == 0.0 else math.sqrt(lo * hi)
