"""Compiled (numba) fused kernel for large arrays of fiber states.

The NumPy expressions in :mod:`nseca.muscle.model` are the reference; this kernel computes
the same numbers in one pass per element (no temporaries), which is what makes 10⁶ fiber
states fast. The curves themselves are :mod:`nseca.muscle.kernels` (one compiled
definition, shared with the virtual muscle). It is compiled on first use (cached on disk)
and only used for large arrays; a test checks it against the NumPy path.
"""

from __future__ import annotations

import math

import numpy as np

from nseca.layout import Layout

_KERNEL = None

#: Constants of the fused fiber-force kernel (one muscle).
FIBER_CONSTANTS = Layout("FiberConstants", [
    "f0", "inv_lopt", "inv_vmax_lopt", "gamma", "kpe", "e0", "a_min", "af", "flen", "d",
    "fv0", "w0", "slope", "h", "sin_max"])
#: Rows of the fused kernel's output (per state): the clamped activation, f_l, f_v, f_PE,
#: F_CE, F_PE, their sum [N], and for a pennated muscle φ [rad] and the force along the
#: tendon [N].
FIBER_ROWS = Layout("FiberForceRows", [
    "activation", "fal", "fv", "fpe", "active", "passive", "total", "phi", "along"])
#: Rows of a muscle without pennation (φ = 0, the force along the tendon is the total).
PLAIN_ROWS = FIBER_ROWS.offset("phi")

#: Constants of the compiled equilibrium solver (one muscle).
EQUILIBRIUM_CONSTANTS = Layout("EquilibriumConstants", [
    "inv_lopt", "inv_lts", "h", "sin_max", "gamma", "kpe", "e0", "e_toe", "k_lin", "f_toe",
    "k_toe_e", "f_toe_c"])


def fiber_constants(c) -> np.ndarray:
    """:data:`FIBER_CONSTANTS` of :class:`~nseca.muscle.constants.MuscleConstants` ``c``."""
    k = c.fvk
    return FIBER_CONSTANTS.pack({
        "f0": c.f0, "inv_lopt": c.inv_lopt, "inv_vmax_lopt": c.inv_vmax_lopt,
        "gamma": c.gamma, "kpe": c.kpe, "e0": c.e0m, "a_min": c.a_min, "af": k.af,
        "flen": k.flen, "d": k.d, "fv0": k.fv0, "w0": k.w0, "slope": k.slope, "h": c.h,
        "sin_max": c.sin_max})


def _build():
    import numba

    from nseca.muscle import kernels as mk

    F = FIBER_CONSTANTS.index
    R = FIBER_ROWS.index

    @numba.njit(cache=True, nogil=True)
    def fiber_force_kernel(lm, vm, a, k, out):  # pragma: no cover - compiled
        pennated = out.shape[0] > R.phi
        for i in range(lm.shape[0]):
            ai = min(max(a[i], k[F.a_min]), 1.0)
            ln = lm[i] * k[F.inv_lopt]
            fal = mk.active_force_length(ln, k[F.gamma])
            fpe = mk.passive_force_length(ln, k[F.kpe], k[F.e0])
            fv = mk.force_velocity(vm[i] * k[F.inv_vmax_lopt], ai, k[F.af], k[F.flen],
                                  k[F.d], k[F.fv0], k[F.w0], k[F.slope])
            act = ai * fal * fv * k[F.f0]
            pas = fpe * k[F.f0]
            out[R.activation, i] = ai
            out[R.fal, i] = fal
            out[R.fv, i] = fv
            out[R.fpe, i] = fpe
            out[R.active, i] = act
            out[R.passive, i] = pas
            out[R.total, i] = act + pas
            if pennated:
                s = min(k[F.h] / lm[i], k[F.sin_max])
                out[R.phi, i] = math.asin(s)
                out[R.along, i] = (act + pas) * math.sqrt(1.0 - s * s)

    return fiber_force_kernel


def fiber_force(c, lm: np.ndarray, vm: np.ndarray, a: np.ndarray) -> tuple[np.ndarray, ...]:
    """(a, f_l, f_v, f_PE, F_CE, F_PE, total, φ, total·cos φ) for flat float arrays."""
    global _KERNEL
    if _KERNEL is None:
        _KERNEL = _build()
    consts = fiber_constants(c)
    pennated = c.h > 0.0
    out = np.empty((FIBER_ROWS.size if pennated else PLAIN_ROWS, lm.shape[0]))
    _KERNEL(lm, vm, a, consts, out)
    if pennated:
        return tuple(out)
    return (*out, np.zeros(lm.shape[0]), out[FIBER_ROWS.index.total])


_EQ_KERNEL = None


def _build_equilibrium():
    import numba

    from nseca.muscle import kernels as mk

    E = EQUILIBRIUM_CONSTANTS.index

    @numba.njit(cache=True, nogil=True)
    def residual(lce, lmt, a, fv, k):  # pragma: no cover - compiled
        h = k[E.h]
        if h > 0.0:
            s = min(h / lce, k[E.sin_max])
            cos = math.sqrt(1.0 - s * s)
            dcos = h * h / (lce * lce * lce * cos) if h / lce < k[E.sin_max] else 0.0
        else:
            cos = 1.0
            dcos = 0.0
        ln = lce * k[E.inv_lopt]
        fal = mk.active_force_length(ln, k[E.gamma])
        dfal = mk.active_force_length_slope(ln, k[E.gamma])
        fpe = mk.passive_force_length(ln, k[E.kpe], k[E.e0])
        dfpe = mk.passive_force_length_slope(ln, k[E.kpe], k[E.e0])
        eps = (lmt - lce * cos) * k[E.inv_lts] - 1.0
        fse = mk.tendon_force_length(eps, k[E.e_toe], k[E.k_lin])
        dfse = mk.tendon_force_length_slope(eps, k[E.e_toe], k[E.k_lin])
        fm = a * fal * fv + fpe
        r = fm * cos - fse
        dr = (a * fv * dfal + dfpe) * k[E.inv_lopt] * cos + fm * dcos + dfse * k[E.inv_lts] / cos
        return r, dr

    @numba.njit(cache=True, nogil=True)
    def solve(lmt, a, fv, k, lo0, ftol, xtol, maxit, x_out):  # pragma: no cover
        h = k[E.h]
        lts = 1.0 / k[E.inv_lts]
        worst = 0
        for i in range(lmt.shape[0]):
            lat = lmt[i] - lts
            hi = math.sqrt(lat * lat + h * h)
            lo = lo0
            r_hi, _ = residual(hi, lmt[i], a[i], fv[i], k)
            if r_hi <= ftol:
                x_out[i] = hi
                continue
            # guess: the tendon carries the fiber force at hi (one fixed-point step)
            f = max(r_hi, 0.0)
            eg = (k[E.e_toe] + (f - k[E.f_toe]) / k[E.k_lin] if f > k[E.f_toe]
                  else math.log1p(f / k[E.f_toe_c]) / k[E.k_toe_e])
            lg = lmt[i] - lts * (1.0 + eg)
            x = math.sqrt(max(lg, 0.0) ** 2 + h * h)
            if not (lo < x < hi):
                x = 0.5 * (lo + hi)
            it = 0
            while it < maxit:
                it += 1
                r, dr = residual(x, lmt[i], a[i], fv[i], k)
                if abs(r) <= ftol:
                    break
                if r < 0.0:
                    lo = x
                else:
                    hi = x
                if hi - lo <= xtol:
                    break
                step = x - r / dr if dr != 0.0 else math.nan
                x = step if math.isfinite(step) and lo < step < hi else 0.5 * (lo + hi)
            x_out[i] = x
            worst = max(worst, it)
        return worst

    return solve


def equilibrium_fiber_length(c, lmt: np.ndarray, a: np.ndarray, fv: np.ndarray, lo: float,
                             ftol: float, xtol: float, maxit: int) -> tuple[np.ndarray, int]:
    """Compiled per-state safeguarded Newton at fixed f_v (the NumPy solver's iteration).

    ``lo`` is the shortest fiber l_min, where each state's residual must be < 0: the
    states clamped there (:mod:`nseca.muscle.equilibrium`) are decided before and not
    passed.
    """
    global _EQ_KERNEL
    if _EQ_KERNEL is None:
        _EQ_KERNEL = _build_equilibrium()
    consts = EQUILIBRIUM_CONSTANTS.pack({
        "inv_lopt": c.inv_lopt, "inv_lts": c.inv_lts, "h": c.h, "sin_max": c.sin_max,
        "gamma": c.gamma, "kpe": c.kpe, "e0": c.e0m, "e_toe": c.e_toe, "k_lin": c.k_lin,
        "f_toe": c.f_toe, "k_toe_e": c.k_toe_e, "f_toe_c": c.f_toe_c})
    x = np.empty_like(lmt)
    it = _EQ_KERNEL(lmt, a, np.ascontiguousarray(fv, dtype=float), consts, lo, ftol, xtol,
                    maxit, x)
    return x, int(it)
