"""Compiled (numba) copies of the mechanism's formulas (Eq. 9–14) and of the pulley
friction of Eq. 19–20, for the plant's and the controllers' compiled loops.

The one compiled copy; tested against :mod:`nseca.mechanism`'s NumPy implementation
(tests/test_actuator_kernels.py). Scalars in, scalars out; SI units.
"""

from __future__ import annotations

import math

import numba as nb

_JIT = {"cache": True, "nogil": True, "fastmath": False, "error_model": "numpy"}


@nb.njit(**_JIT)
def mech_tension(xi, k, a, b, c):
    """F_c(ξ) [N] (Eq. 9–12; docs/conventions.md, "Erratum: Eq. 13"). ξ = 0: the limit."""
    ra = math.sqrt(a * a + xi * xi)
    rc = math.sqrt(a * a + (xi + c) * (xi + c))
    return k * (b - xi) * ra * rc / (xi * (rc + ra) + c * ra)


@nb.njit(**_JIT)
def mech_extension(xi, a, b, c):
    """Δl(ξ) [m] (Eq. 14)."""
    return (math.sqrt(a * a + b * b) + math.sqrt(a * a + (b + c) * (b + c))
            - math.sqrt(a * a + xi * xi) - math.sqrt(a * a + (xi + c) * (xi + c)))


@nb.njit(**_JIT)
def mech_cos_sum(xi, a, c):
    """cos α + cos β (Eq. 10–11) = −dΔl/dξ."""
    return ((xi + c) / math.sqrt(a * a + (xi + c) * (xi + c))
            + xi / math.sqrt(a * a + xi * xi))


@nb.njit(**_JIT)
def mech_dcos_sum(xi, a, c):
    """d(cos α + cos β)/dξ [1/m] = a²/ρ_α³ + a²/ρ_β³."""
    ra = math.sqrt(a * a + xi * xi)
    rc = math.sqrt(a * a + (xi + c) * (xi + c))
    return a * a / (rc * rc * rc) + a * a / (ra * ra * ra)


@nb.njit(**_JIT)
def friction_loss(tension, u, v, w, k1max):
    """ΔT = F_c1 − F_c = F_c1·k1_eff(F_c1) [N] (Eq. 19–20 with the clip of
    :class:`nseca.mechanism.PulleyFriction`: k1_eff = clip(u·F^v + w, 0, k1_max))."""
    if tension <= 0.0:
        return 0.0
    k1 = u * math.exp(v * math.log(tension)) + w
    if k1 < 0.0:
        k1 = 0.0
    elif k1 > k1max:
        k1 = k1max
    return k1 * tension


@nb.njit(**_JIT)
def clip_xi(xi, b):
    """ξ clipped to the mechanism's domain [0, b] [m]."""
    if xi < 0.0:
        return 0.0
    if xi > b:
        return b
    return xi


@nb.njit(**_JIT)
def xi_from_reading(deflection, b):
    """Spring state ξ [m] from a displacement-sensor reading of the spring's deflection
    b − ξ, clipped to [0, b] (noise and the sensor's bow may push it outside)."""
    return clip_xi(b - deflection, b)


@nb.njit(**_JIT)
def sensed_mt_length(deflection, theta, rn, a, b, c):
    """Eq. 18 solved for the total displacement Δl_mt = r·θ_m/k_gear + Δl(ξ) [m] from the
    spring-deflection reading [m] and the motor angle θ_m [rad]; ``rn`` = r/k_gear [m/rad].
    The cable's own stretch is not included."""
    return rn * theta + mech_extension(xi_from_reading(deflection, b), a, b, c)


#: 4 ulp of 1 (the bracket-width stop of :func:`nseca.mechanism._solve.newton_bracketed`).
_EPS4 = 4.0 * 2.220446049250313e-16


@nb.njit(**_JIT)
def xi_from_tension_into(tension, k, a, b, c, s_b, s_0, peak, rod, tol, ftol, max_iter,
                         out):
    """ξ [m] with F_c(ξ) + F_rod/S(ξ) = F for each F of ``tension`` into ``out``: the
    root of F·S(ξ) − k(b − ξ) − F_rod (concave, strictly increasing) by the safeguarded
    Newton iteration of :func:`nseca.mechanism._solve.newton_bracketed_scalar` (the same
    rules, step for step), on the bracket b − (F·S(b) − F_rod)/k ≤ ξ ≤ b − (F·S(0) −
    F_rod)/k started at its left end (:meth:`TriangularSpringMechanism.xi_from_tension`);
    ``s_b``, ``s_0``: S(b), S(0). ξ = b where F·S(b) ≤ F_rod, 0 at F ≥ ``peak`` without
    rod friction. Returns −1, or the index of the first element that did not converge in
    ``max_iter`` steps (its ``out`` then holds the last iterate)."""
    a2 = a * a
    for j in range(tension.size):
        f = tension[j]
        if f * s_b <= rod:
            out[j] = b
            continue
        if rod == 0.0 and f >= peak:
            out[j] = 0.0
            continue
        lo = min(max(b - (f * s_b - rod) / k, 0.0), b)
        hi = min(max(b - (f * s_0 - rod) / k, 0.0), b)
        x = lo
        dx_old = abs(hi - lo)
        done = False
        for _ in range(max_iter):
            r1 = math.sqrt(a2 + x * x)
            r2 = math.sqrt(a2 + (x + c) * (x + c))
            res = f * (x / r1 + (x + c) / r2) - k * (b - x) - rod
            df = f * (a2 / (r1 * r1 * r1) + a2 / (r2 * r2 * r2)) + k
            if res == 0.0:
                done = True
                break
            if res < 0.0:
                lo = x
            else:
                hi = x
            x_new = x - res / df if df != 0.0 else math.nan
            quiet = abs(res) <= ftol
            outside = not (lo <= x_new <= hi)
            if quiet and outside:
                x_new = min(max(x_new, lo), hi)
            slow = (abs(2.0 * res) > abs(dx_old * df) and not quiet
                    and not abs(x_new - x) <= tol)
            bad = (outside and not quiet) or slow
            if bad:
                x_new = 0.5 * (lo + hi)
            step = abs(x_new - x)
            x = x_new
            dx_old = step
            width = hi - lo
            if (((step <= tol or quiet) and not bad) or width <= _EPS4 * max(abs(lo), abs(hi))
                    or width <= 1e-3 * tol):
                done = True
                break
        out[j] = x
        if not done:
            return j
    return -1
