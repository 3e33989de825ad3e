"""Compiled (numba) fused kernel for large arrays of fiber states.

The NumPy expressions in :mod:`nseca.muscle.model` are the reference; this kernel computes
the same numbers in one pass per element (no temporaries), which is what makes 10⁶ fiber
states fast. It is compiled on first use (cached on disk) and only used for large arrays;
a test checks it against the NumPy path.
"""

from __future__ import annotations

import math

import numpy as np

_KERNEL = None


def _build():
    import numba

    @numba.njit(cache=True, nogil=True)
    def fiber_force_kernel(lm, vm, a, k, out):  # pragma: no cover - compiled
        # k: f0, inv_lopt, inv_vmax_lopt, inv_gamma, kpe_e0, inv_em1_kpe, a_min,
        #    inv_af, flen, d, fv0, w0, inv_slope, h, sin_max
        f0 = k[0]
        inv_lopt = k[1]
        inv_vl = k[2]
        inv_gamma = k[3]
        kpe_e0 = k[4]
        inv_em1 = k[5]
        a_min = k[6]
        inv_af = k[7]
        flen = k[8]
        d = k[9]
        fv0 = k[10]
        w0 = k[11]
        inv_slope = k[12]
        h = k[13]
        sin_max = k[14]
        pennated = out.shape[0] > 7
        for i in range(lm.shape[0]):
            ai = min(max(a[i], a_min), 1.0)
            x = lm[i] * inv_lopt - 1.0
            fal = math.exp(-(x * x) * inv_gamma)
            fpe = math.expm1(kpe_e0 * x) * inv_em1 if x > 0.0 else 0.0
            w = vm[i] * inv_vl / (0.25 + 0.75 * ai)
            if w <= 0.0:
                fv = (1.0 + w) / (1.0 - w * inv_af) if w > -1.0 else 0.0
            elif w < w0:
                fv = (flen * w + d) / (w + d)
            else:
                fv = fv0 + (w - w0) * inv_slope
            act = ai * fal * fv * f0
            pas = fpe * f0
            out[0, i] = ai
            out[1, i] = fal
            out[2, i] = fv
            out[3, i] = fpe
            out[4, i] = act
            out[5, i] = pas
            out[6, i] = act + pas
            if pennated:
                s = min(h / lm[i], sin_max)
                out[7, i] = math.asin(s)
                out[8, i] = (act + pas) * math.sqrt(1.0 - s * s)

    return fiber_force_kernel


def fiber_force(c, lm: np.ndarray, vm: np.ndarray, a: np.ndarray) -> tuple[np.ndarray, ...]:
    """(a, f_l, f_v, f_PE, F_CE, F_PE, total, φ, total·cos φ) for flat float arrays."""
    global _KERNEL
    if _KERNEL is None:
        _KERNEL = _build()
    k = c.fvk
    consts = np.array([c.f0, c.inv_lopt, c.inv_vmax_lopt, c.inv_gamma, c.kpe_e0,
                       c.inv_em1_kpe, c.a_min, 1.0 / k.af, k.flen, k.d, k.fv0, k.w0,
                       1.0 / k.slope, c.h, c.sin_max])
    pennated = c.h > 0.0
    out = np.empty((9 if pennated else 7, lm.shape[0]))
    _KERNEL(lm, vm, a, consts, out)
    if pennated:
        return tuple(out)
    return (*out, np.zeros(lm.shape[0]), out[6])


_EQ_KERNEL = None


def _build_equilibrium():
    import numba

    @numba.njit(cache=True, nogil=True)
    def residual(lce, lmt, a, fv, k):  # pragma: no cover - compiled
        # k: inv_lopt, inv_lts, h, sin_max, inv_gamma, kpe_e0, inv_em1_kpe, e_toe, k_lin,
        #    f_toe, k_toe_e, f_toe_c
        inv_lopt = k[0]
        inv_lts = k[1]
        h = k[2]
        if h > 0.0:
            s = min(h / lce, k[3])
            cos = math.sqrt(1.0 - s * s)
            dcos = h * h / (lce * lce * lce * cos) if h / lce < k[3] else 0.0
        else:
            cos = 1.0
            dcos = 0.0
        x = lce * inv_lopt - 1.0
        fal = math.exp(-(x * x) * k[4])
        dfal = -2.0 * x * k[4] * fal
        if x > 0.0:
            ez = math.exp(k[5] * x)
            fpe = (ez - 1.0) * k[6]
            dfpe = k[5] * ez * k[6]
        else:
            fpe = 0.0
            dfpe = 0.0
        eps = (lmt - lce * cos) * inv_lts - 1.0
        if eps > k[7]:
            fse = k[8] * (eps - k[7]) + k[9]
            dfse = k[8]
        elif eps > 0.0:
            et = math.exp(k[10] * eps)
            fse = k[11] * (et - 1.0)
            dfse = k[11] * k[10] * et
        else:
            fse = 0.0
            dfse = 0.0
        fm = a * fal * fv + fpe
        r = fm * cos - fse
        dr = (a * fv * dfal + dfpe) * inv_lopt * cos + fm * dcos + dfse * inv_lts / cos
        return r, dr

    @numba.njit(cache=True, nogil=True)
    def solve(lmt, a, fv, k, lo0, ftol, xtol, maxit, x_out):  # pragma: no cover
        h = k[2]
        lts = 1.0 / k[1]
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
            eg = k[7] + (f - k[9]) / k[8] if f > k[9] else math.log1p(f / k[11]) / k[10]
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
    """Compiled per-state safeguarded Newton at fixed f_v (the NumPy solver's iteration)."""
    global _EQ_KERNEL
    if _EQ_KERNEL is None:
        _EQ_KERNEL = _build_equilibrium()
    consts = np.array([c.inv_lopt, c.inv_lts, c.h, c.sin_max, c.inv_gamma, c.kpe_e0,
                       c.inv_em1_kpe, c.e_toe, c.k_lin, c.f_toe, c.k_toe_e, c.f_toe_c])
    x = np.empty_like(lmt)
    it = _EQ_KERNEL(lmt, a, np.ascontiguousarray(fv, dtype=float), consts, lo, ftol, xtol,
                    maxit, x)
    return x, int(it)
