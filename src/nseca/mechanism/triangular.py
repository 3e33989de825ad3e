"""The triangular pulley–spring mechanism of the NSECA (paper §3.2, Eq. 9–16, Fig. 5).

Geometry (Fig. 5): the cable runs from pulley A_c over pulley B_c (on the spring's guide
rod) to pulley C_c. ``a`` is the horizontal distance of A_c and C_c from B_c, ``c`` the
vertical distance A_c–C_c, ``ξ`` the current vertical distance A_c–B_c and ``b`` its value
with the spring unloaded. The two cable segments have lengths

    R₁(ξ) = √(a² + ξ²)   (A_c B_c, angle β to the vertical, Eq. 11: cos β = ξ/R₁)
    R₂(ξ) = √(a² + (ξ + c)²)   (B_c C_c, angle α, Eq. 10: cos α = (ξ + c)/R₂)

and the spring (rate ``k``) pushes with F_e = k(b − ξ) (Eq. 12), balanced by the cable
tension on both segments: F_e = F_c (cos α + cos β) (Eq. 9). Pulling the cable out by Δl
compresses the spring from ξ = b (unloaded) towards ξ = 0 (Eq. 14).

Monotonicity (proof, also checked densely in the tests). Write S(ξ) = cos α + cos β.
dS/dξ = a²/R₁³ + a²/R₂³ > 0 and S(0) = c/√(a² + c²) > 0, so S is positive and strictly
increasing on [0, b]. Hence

* Δl(ξ) = ∫_ξ^b S ds is strictly decreasing (dΔl/dξ = −S < 0) and concave (−S' < 0);
* F_c(ξ) = k(b − ξ)/S(ξ) is the product of two positive strictly decreasing factors on
  [0, b), so it is strictly decreasing on [0, b] for **every** valid parameter set;
  the tangent stiffness dF_c/dΔl = k(S + (b − ξ)S')/S³ is positive everywhere.

So F_c ↔ ξ ↔ Δl are bijections between [0, peak_tension], [0, b] and [0, stroke], and
every inverse below is unique. SI units throughout: N, m, N/m, J, rad.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from nseca.errors import ConvergenceError, DomainError, ParameterError
from nseca.mechanism._checks import (
    as_array,
    check_interval,
    check_scalar,
    fields_from_dict,
    out,
    real_parameter,
    real_scalar,
)
from nseca.mechanism._solve import newton_bracketed, newton_bracketed_scalar

_OWNER = "TriangularSpringMechanism"
_EPS = float(np.finfo(float).eps)
#: Newton steps before an inverse gives up (as :func:`nseca.mechanism._solve.newton_bracketed`).
_MAX_ITER = 200
_FIELDS = ("k", "a", "b", "c")
_UNITS = {"k": "N/m", "a": "m", "b": "m", "c": "m"}

FloatOrArray = float | np.ndarray
Hypot = Callable[[Any, Any], Any]


@dataclass(frozen=True)
class TriangularSpringMechanism:
    """Triangular pulley–spring mechanism (Eq. 9–16): spring rate ``k`` [N/m] and geometry
    ``a``, ``b``, ``c`` [m] as in Fig. 5.

    Rules enforced on construction (:class:`~nseca.errors.ParameterError` naming the
    field, the value and the rule):

    * every value is a finite real number (not a bool, not NaN/inf);
    * ``k > 0``: a spring that pushes;
    * ``a > 0``: B_c is off the line A_c–C_c; with ``a = 0`` the segments are vertical,
      cos α = cos β = 1 and the mechanism is a plain linear spring with a kink at ξ = 0;
    * ``b > 0``: a non-empty stroke;
    * ``c > 0``: S(0) = c/√(a² + c²) > 0, so the peak tension k·b·√(a² + c²)/c is finite.

    These rules are exactly what makes Eq. 9–16 well defined and every inverse unique
    (see the module docstring). Practical limits (a minimum pulley spacing such as the
    paper's a ≥ 0.01 m, the spring's solid length, the sensor's 50 mm stroke) belong to the
    design layer, not here.
    """

    k: float
    a: float
    b: float
    c: float

    def __post_init__(self) -> None:
        for name in _FIELDS:
            value = real_parameter(_OWNER, name, getattr(self, name), f"> 0 {_UNITS[name]}")
            if not value > 0:
                raise _positive_error(name, getattr(self, name))
            object.__setattr__(self, name, value)
        a, b, c = self.a, self.b, self.c
        # cached constants (not dataclass fields: equality and repr use k, a, b, c only)
        object.__setattr__(self, "_r1b", math.hypot(a, b))
        object.__setattr__(self, "_r2b", math.hypot(a, b + c))
        object.__setattr__(self, "_s0", c / math.hypot(a, c))
        object.__setattr__(self, "_sb", b / self._r1b + (b + c) / self._r2b)
        object.__setattr__(self, "_stroke", self._extension(0.0, math.hypot))
        object.__setattr__(self, "_peak", self._tension(0.0, math.hypot))

    # -- named parameter sets -------------------------------------------------------------

    @classmethod
    def paper_group7(cls) -> TriangularSpringMechanism:
        """Row 7 of the standard L9(3⁴) array over Table 1: levels (3, 1, 3) =
        (k, a, b, c) = (4250 N/m, 0.01 m, 0.03 m, 0.01 m). The project's default."""
        return cls(k=4250.0, a=0.01, b=0.03, c=0.01)

    @classmethod
    def paper_stated(cls) -> TriangularSpringMechanism:
        """The set the paper's text states for group 7 (§3.3, §5.3):
        (4250 N/m, 0.025 m, 0.025 m, 0.01 m); a = 0.025 m is not a level of Table 1."""
        return cls(k=4250.0, a=0.025, b=0.025, c=0.01)

    # -- serialization --------------------------------------------------------------------

    def to_dict(self) -> dict[str, float]:
        """``{"k": N/m, "a": m, "b": m, "c": m}``."""
        return {name: float(getattr(self, name)) for name in _FIELDS}

    @classmethod
    def from_dict(cls, d: Any) -> TriangularSpringMechanism:
        """Build from ``{"k", "a", "b", "c"}``; a missing, unknown or non-numeric key raises
        :class:`~nseca.errors.ParameterError` naming it."""
        return cls(**fields_from_dict(_OWNER, d, _FIELDS))

    # -- characteristic values ------------------------------------------------------------

    @property
    def max_spring_deflection(self) -> float:
        """b [m]: the spring deflection at full compression (ξ = 0)."""
        return self.b

    @property
    def stroke(self) -> float:
        """Δl(0) [m] (Eq. 14): the cable extension at full spring compression.

        Bit-identical to ``extension(0.0)``."""
        return self._stroke

    @property
    def peak_tension(self) -> float:
        """F_c(0) = k·b·√(a² + c²)/c [N]: the tension at full spring compression.

        Bit-identical to ``tension(0.0)``, so that value is inside the inverses' domain."""
        return self._peak

    # -- geometry (Eq. 10, 11) ------------------------------------------------------------

    def cos_alpha(self, xi: ArrayLike) -> FloatOrArray:
        """cos α = (ξ + c)/√(a² + (ξ + c)²) (Eq. 10); α is the angle of B_c C_c to the
        vertical. ``xi`` [m] in [0, b]."""
        x, hyp, scalar = self._xi(xi, "cos_alpha")
        return out((x + self.c) / hyp(self.a, x + self.c), scalar)

    def cos_beta(self, xi: ArrayLike) -> FloatOrArray:
        """cos β = ξ/√(a² + ξ²) (Eq. 11); β is the angle of A_c B_c to the vertical.
        ``xi`` [m] in [0, b]."""
        x, hyp, scalar = self._xi(xi, "cos_beta")
        return out(x / hyp(self.a, x), scalar)

    def alpha(self, xi: ArrayLike) -> FloatOrArray:
        """α [rad] (Eq. 10), computed as atan2(a, ξ + c)."""
        x, _, scalar = self._xi(xi, "alpha")
        return out(np.arctan2(self.a, x + self.c), scalar)

    def beta(self, xi: ArrayLike) -> FloatOrArray:
        """β [rad] (Eq. 11), computed as atan2(a, ξ); β = π/2 at ξ = 0."""
        x, _, scalar = self._xi(xi, "beta")
        return out(np.arctan2(self.a, x), scalar)

    # -- forces and energy (Eq. 9, 12) ----------------------------------------------------

    def spring_force(self, xi: ArrayLike) -> FloatOrArray:
        """F_e = k(b − ξ) [N] (Eq. 12)."""
        x, _, scalar = self._xi(xi, "spring_force")
        return out(self.k * (self.b - x), scalar)

    def spring_energy(self, xi: ArrayLike) -> FloatOrArray:
        """½k(b − ξ)² [J]: the elastic energy stored in the spring."""
        x, _, scalar = self._xi(xi, "spring_energy")
        return out(0.5 * self.k * (self.b - x) ** 2, scalar)

    def tension(self, xi: ArrayLike) -> FloatOrArray:
        """Cable tension F_c(ξ) [N] from Eq. 9–12 (the corrected Eq. 13; the form in Eq. 21):

            F_c = k(b − ξ)·√((a² + ξ²)(a² + (ξ + c)²))
                  / (ξ(√(a² + (ξ + c)²) + √(a² + ξ²)) + c·√(a² + ξ²))

        Exactly 0 at ξ = b. The expression has no singularity on [0, b] (the denominator is
        at least c·a > 0); its value at ξ = 0, the limit of ξ → 0⁺, is the peak tension
        k·b·√(a² + c²)/c. Strictly decreasing in ξ (module docstring).
        """
        x, hyp, scalar = self._xi(xi, "tension")
        return out(self._tension(x, hyp), scalar)

    def dtension_dxi(self, xi: ArrayLike) -> FloatOrArray:
        """dF_c/dξ = −k(S + (b − ξ)S')/S² [N/m], S = cos α + cos β, S' = a²/R₁³ + a²/R₂³.
        Negative on [0, b]."""
        x, hyp, scalar = self._xi(xi, "dtension_dxi")
        s, ds = self._s_ds(x, hyp)
        return out(-self.k * (s + (self.b - x) * ds) / (s * s), scalar)

    # -- extension (Eq. 14) ---------------------------------------------------------------

    def extension(self, xi: ArrayLike) -> FloatOrArray:
        """Cable extension Δl(ξ) [m] (Eq. 14):

            Δl = √(a² + b²) + √(a² + (b + c)²) − √(a² + ξ²) − √(a² + (ξ + c)²),

        evaluated without cancellation as (b − ξ)·[(b + ξ)/(R₁(b) + R₁(ξ))
        + (b + ξ + 2c)/(R₂(b) + R₂(ξ))]. 0 at ξ = b, the stroke at ξ = 0.
        """
        x, hyp, scalar = self._xi(xi, "extension")
        return out(self._extension(x, hyp), scalar)

    def dextension_dxi(self, xi: ArrayLike) -> FloatOrArray:
        """dΔl/dξ = −(cos α + cos β) [m/m] (derivative of Eq. 14)."""
        x, hyp, scalar = self._xi(xi, "dextension_dxi")
        return out(-self._s_ds(x, hyp)[0], scalar)

    # -- stiffness (Eq. 15, 16) -----------------------------------------------------------

    def tangent_stiffness(self, xi: ArrayLike) -> FloatOrArray:
        """dF_c/dΔl = (dF_c/dξ)/(dΔl/dξ) = k(S + (b − ξ)S')/S³ [N/m]: the incremental
        stiffness a force controller and a designer need. Positive on [0, b]."""
        x, hyp, scalar = self._xi(xi, "tangent_stiffness")
        s, ds = self._s_ds(x, hyp)
        return out(self.k * (s + (self.b - x) * ds) / s**3, scalar)

    def damping_lever(self, xi: ArrayLike) -> FloatOrArray:
        """λ = 1/(K·S²) = 1/(|dF_c/dξ|·S) [m/N], K the tangent stiffness, S = cos α + cos β:
        a pulley sliding at ξ̇ while the spring-side tension changes at Ḟ_c = (dF_c/dξ)·ξ̇
        has a viscous damping c_p put c_p·|ξ̇|/S = c_p·λ·|Ḟ_c| of end tension beside its
        static friction branch (the quasi-static pulley, c_p·ξ̇ + fr(g) = g, Eq. 9–12)."""
        x, hyp, scalar = self._xi(xi, "damping_lever")
        s, ds = self._s_ds(x, hyp)
        return out(s / (self.k * (s + (self.b - x) * ds)), scalar)

    def secant_stiffness(self, xi: ArrayLike) -> FloatOrArray:
        """The paper's equivalent stiffness K_m = F_c/Δl [N/m] (Eq. 15–16).

        Computed as k/(S·G) with Δl = (b − ξ)G (no 0/0): at ξ = b it takes its limit
        value k/S(b)², which equals the tangent stiffness at b.
        """
        x, hyp, scalar = self._xi(xi, "secant_stiffness")
        s, _ = self._s_ds(x, hyp)
        return out(self.k / (s * self._g(x, hyp)), scalar)

    # -- inverses -------------------------------------------------------------------------

    def xi_from_tension(self, tension: ArrayLike, rod_friction: float = 0.0
                        ) -> FloatOrArray:
        """ξ [m] with F_c(ξ) = ``tension`` [N], tension ∈ [0, peak_tension]; with a
        ``rod_friction`` F_rod ≥ 0 [N] (the guide rods' Coulomb friction, which the
        cables' pull along the rods, S(ξ) = cos α + cos β times theirs, must overcome
        while the spring is being compressed) the ξ with F_c(ξ) + F_rod/S(ξ) = tension
        (b where tension·S(b) ≤ F_rod: too little pull to move the slider).

        Solves F·S(ξ) − k(b − ξ) − F_rod = 0 (concave and strictly increasing in ξ) by
        Newton's method, safeguarded by the closed-form bracket b − (F·S(b) − F_rod)/k ≤ ξ
        ≤ b − (F·S(0) − F_rod)/k (from S(0) ≤ S ≤ S(b)) and started at its left end,
        where Newton converges monotonically. The result reproduces ``tension`` to ≤
        1e-12 relative, down to an absolute floor of about k·ulp(b)/S(b) ≤
        eps·peak_tension set by the float spacing of ξ near b. Arrays are solved by the
        compiled :func:`nseca.mechanism.kernels.xi_from_tension_into` (the same iteration
        with √(a² + ξ²) for the hypotenuses: within a few ulp of the scalar path, 3× the
        NumPy version's speed on the 2 500–20 000-point tables a force plan inverts).
        """
        f, scalar = self._tension_arg(tension, "xi_from_tension")
        rod = real_scalar(rod_friction)
        if rod is None or not (math.isfinite(rod) and rod >= 0.0):
            raise ParameterError("rod_friction", rod_friction, "a finite force ≥ 0 N",
                                 owner=f"{_OWNER}.xi_from_tension")
        return out(self._xi_from_tension(f, scalar, rod), scalar)

    def xi_from_extension(self, extension: ArrayLike) -> FloatOrArray:
        """ξ [m] with Δl(ξ) = ``extension`` [m], extension ∈ [0, stroke].

        Closed form of Eq. 14 (the points of the y-axis whose distances to A_c and C_c add
        up to L = R₁(b) + R₂(b) − Δl): with t = ξ + c/2,
        t = (L/2)·√((L² − 4a² − c²)/(L² − c²)). It loses digits when c ≪ a near ξ = 0, so
        it is only the start of Newton's method on extension − Δl(ξ) (convex, strictly
        increasing in ξ), safeguarded by the bracket b − Δl/S(0) ≤ ξ ≤ b − Δl/S(b); after
        one step the iterates approach the root monotonically from the right.
        Reproduces ``extension`` to ≤ 1e-12 relative (floor ≈ ulp(b)·S(b) ≤ eps·stroke).
        """
        dl, scalar = self._extension_arg(extension, "xi_from_extension")
        return out(self._xi_from_extension(dl, scalar), scalar)

    def tension_from_extension(self, extension: ArrayLike) -> FloatOrArray:
        """F_c [N] at cable extension Δl [m] ∈ [0, stroke]: F_c(ξ(Δl))."""
        dl, scalar = self._extension_arg(extension, "tension_from_extension")
        hyp = math.hypot if scalar else np.hypot
        return out(self._tension(self._xi_from_extension(dl, scalar), hyp), scalar)

    def extension_from_tension(self, tension: ArrayLike) -> FloatOrArray:
        """Δl [m] at cable tension F_c [N] ∈ [0, peak_tension]: Δl(ξ(F_c))."""
        f, scalar = self._tension_arg(tension, "extension_from_tension")
        hyp = math.hypot if scalar else np.hypot
        return out(self._extension(self._xi_from_tension(f, scalar), hyp), scalar)

    # -- internals ------------------------------------------------------------------------
    # Every formula below works on floats (with math.hypot: the fast path for one sample
    # per call, as a control loop makes) and on arrays (with np.hypot).

    def _xi(self, xi: ArrayLike, method: str) -> tuple[Any, Hypot, bool]:
        x = real_scalar(xi)
        if x is not None:
            return check_scalar(f"{_OWNER}.{method}", "xi", x, 0.0, self.b, "m"), math.hypot, True
        arr, _ = as_array(f"{_OWNER}.{method}", "xi", xi)
        arr = check_interval(f"{_OWNER}.{method}", "xi", arr, 0.0, self.b, "m")
        return arr, np.hypot, arr.ndim == 0

    def _tension_arg(self, tension: ArrayLike, method: str) -> tuple[Any, bool]:
        where = f"{_OWNER}.{method}"
        f = real_scalar(tension)
        if f is not None:
            if f < 0:
                raise _negative_tension(where, f, self._peak)
            return check_scalar(where, "tension", f, 0.0, self._peak, "N"), True
        arr, _ = as_array(where, "tension", tension)
        if np.any(arr < 0):
            raise _negative_tension(where, float(arr[arr < 0].flat[0]), self._peak)
        return check_interval(where, "tension", arr, 0.0, self._peak, "N"), arr.ndim == 0

    def _extension_arg(self, extension: ArrayLike, method: str) -> tuple[Any, bool]:
        where = f"{_OWNER}.{method}"
        dl = real_scalar(extension)
        if dl is not None:
            return check_scalar(where, "extension", dl, 0.0, self._stroke, "m"), True
        arr, _ = as_array(where, "extension", extension)
        return check_interval(where, "extension", arr, 0.0, self._stroke, "m"), arr.ndim == 0

    def _s_ds(self, x: Any, hyp: Hypot) -> tuple[Any, Any]:
        """S = cos α + cos β and dS/dξ = a²/R₁³ + a²/R₂³."""
        r1 = hyp(self.a, x)
        r2 = hyp(self.a, x + self.c)
        a2 = self.a * self.a
        return x / r1 + (x + self.c) / r2, a2 / r1**3 + a2 / r2**3

    def _tension(self, x: Any, hyp: Hypot) -> Any:
        r1 = hyp(self.a, x)
        r2 = hyp(self.a, x + self.c)
        return self.k * (self.b - x) * r1 * r2 / (x * (r2 + r1) + self.c * r1)

    def _g(self, x: Any, hyp: Hypot) -> Any:
        """G(ξ) = Δl/(b − ξ), finite at ξ = b where it equals S(b)."""
        b, c = self.b, self.c
        return (b + x) / (self._r1b + hyp(self.a, x)) + (b + x + 2 * c) / (
            self._r2b + hyp(self.a, x + c)
        )

    def _extension(self, x: Any, hyp: Hypot) -> Any:
        return (self.b - x) * self._g(x, hyp)

    def _xi_from_tension(self, f: Any, scalar: bool, rod: float = 0.0) -> Any:
        k, b = self.k, self.b
        where = f"{_OWNER}.xi_from_tension"
        tol, ftol = 4 * _EPS * b, 4 * _EPS * k * b
        if scalar:
            f = float(f)
            if f * self._sb <= rod:  # F = 0 without rod friction
                return b
            if rod == 0.0 and f >= self._peak:
                return 0.0
            lo = min(max(b - (f * self._sb - rod) / k, 0.0), b)
            hi = min(max(b - (f * self._s0 - rod) / k, 0.0), b)

            def residual1(x: float) -> tuple[float, float]:
                s, ds = self._s_ds(x, math.hypot)
                return f * s - k * (b - x) - rod, f * ds + k

            return newton_bracketed_scalar(residual1, lo, lo, hi, tol, where, ftol)
        from nseca.mechanism import kernels  # numba: imported when an array is solved

        flat = np.ascontiguousarray(f, dtype=float).ravel()
        xi = np.empty_like(flat)
        bad = kernels.xi_from_tension_into(flat, k, self.a, b, self.c, self._sb, self._s0,
                                           self._peak, rod, tol, ftol, _MAX_ITER, xi)
        if bad >= 0:
            raise ConvergenceError(
                f"{where}: no convergence after {_MAX_ITER} iterations at element {bad} "
                f"(tension {flat[bad]!r} N, ξ = {xi[bad]!r})")
        return xi.reshape(np.shape(f))

    def _xi_from_extension(self, dl: Any, scalar: bool) -> Any:
        a, b, c = self.a, self.b, self.c
        where = f"{_OWNER}.xi_from_extension"
        tol, ftol = 4 * _EPS * b, 4 * _EPS * self._stroke
        if scalar:
            d = float(dl)
            if d == 0.0:
                return b
            if d >= self._stroke:
                return 0.0
            lo = min(max(b - d / self._s0, 0.0), b)
            hi = min(max(b - d / self._sb, 0.0), b)
            length = self._r1b + self._r2b - d
            l2 = length * length
            t = 0.5 * length * math.sqrt(max((l2 - 4 * a * a - c * c) / (l2 - c * c), 0.0))
            guess = min(max(t - 0.5 * c, lo), hi)
            x0 = guess - (d - self._extension(guess, math.hypot)) / self._s_ds(guess, math.hypot)[0]

            def residual1(x: float) -> tuple[float, float]:
                return d - self._extension(x, math.hypot), self._s_ds(x, math.hypot)[0]

            x0 = min(max(x0, lo), hi)
            return newton_bracketed_scalar(residual1, x0, lo, hi, tol, where, ftol)
        flat = dl.ravel()
        lo = np.clip(b - flat / self._s0, 0.0, b)
        hi = np.clip(b - flat / self._sb, 0.0, b)
        length = self._r1b + self._r2b - flat
        l2 = length * length
        t = 0.5 * length * np.sqrt(np.clip((l2 - 4 * a * a - c * c) / (l2 - c * c), 0.0, None))
        guess = np.clip(t - 0.5 * c, lo, hi)
        # one Newton step from the closed form lands right of the root (f is convex), from
        # where Newton's method decreases monotonically onto it without overshooting
        step = (flat - self._extension(guess, np.hypot)) / self._s_ds(guess, np.hypot)[0]
        x0 = np.clip(guess - step, lo, hi)

        def residual(x: np.ndarray, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            return flat[idx] - self._extension(x, np.hypot), self._s_ds(x, np.hypot)[0]

        xi = newton_bracketed(residual, x0, lo, hi, tol, where, ftol)
        xi = np.where(flat == 0, b, np.where(flat >= self._stroke, 0.0, xi))
        return xi.reshape(dl.shape)


def _negative_tension(where: str, value: float, peak: float) -> DomainError:
    return DomainError(
        f"{where}: tension = {value!r} N is negative (a cable cannot push); allowed "
        f"interval [0.0, {peak!r}] N"
    )


def _positive_error(name: str, value: object) -> ParameterError:
    return ParameterError(name, value, f"finite and > 0 {_UNITS[name]}", owner=_OWNER)


#: The project's default mechanism: group 7 of the standard L9 array
#: (docs/conventions.md, "Erratum: Table 1 and group 7").
DEFAULT_MECHANISM = TriangularSpringMechanism.paper_group7()
