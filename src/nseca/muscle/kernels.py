"""The Thelen 2003 curves, compiled once (numba): the one definition every compiled path uses.

The muscle's fast paths (:mod:`nseca.muscle._kernels`: the fused fiber-force kernel and the
equilibrium solver) and the virtual muscle's per-tick Hill force
(:func:`nseca.emulation.hill.hill_total`) call these scalar functions; numba inlines them.
Each is written with the same operations as its NumPy reference in
:mod:`nseca.muscle.curves` (the readable, vectorized API), so the two agree to the last
bits of ``exp``/``expm1`` (NumPy's SIMD routines and the C library's differ by an ulp);
``tests/test_muscle_kernels.py`` checks them against each other. Normalized quantities:
``ln`` = l_m/l_opt, ``v_norm`` = v_m/(v_max·l_opt) (shortening negative), tendon strain
``eps`` = (l_t − l_ts)/l_ts; forces in units of F0.
"""

from __future__ import annotations

import math

import numba as nb

from nseca.muscle.curves import TENDON_F_TOE, TENDON_K_TOE

_JIT = {"cache": True, "nogil": True, "error_model": "numpy"}

#: F_toe/(e^{k_toe} − 1) of the tendon's toe region (Thelen 2003, OpenSim).
_TOE_SCALE = TENDON_F_TOE / math.expm1(TENDON_K_TOE)


@nb.njit(**_JIT)
def active_force_length(ln: float, gamma: float) -> float:
    """Eq. 5: f_l = exp(−(l_m/l_opt − 1)²/γ)."""
    x = ln - 1.0
    return math.exp(-(x * x) / gamma)


@nb.njit(**_JIT)
def active_force_length_slope(ln: float, gamma: float) -> float:
    """d f_l/d(l_m/l_opt) = −2(l_m/l_opt − 1)/γ · f_l."""
    x = ln - 1.0
    return -2.0 * x / gamma * math.exp(-(x * x) / gamma)


@nb.njit(**_JIT)
def passive_force_length(ln: float, kpe: float, e0: float) -> float:
    """Thelen's passive curve (the paper's Eq. 8 corrected, docs/conventions.md,
    "Erratum: Eq. 8"): (exp(k_PE·(l_m/l_opt − 1)/ε0) − 1)/(exp(k_PE) − 1), 0 at or below
    l_opt."""
    z = ln - 1.0
    if z < 0.0:
        z = 0.0
    return math.expm1(kpe * z / e0) / math.expm1(kpe)


@nb.njit(**_JIT)
def passive_force_length_slope(ln: float, kpe: float, e0: float) -> float:
    """d f_PE/d(l_m/l_opt): (k_PE/ε0)·exp(k_PE(l_m/l_opt − 1)/ε0)/(exp(k_PE) − 1) above
    l_opt, else 0."""
    z = ln - 1.0
    if z <= 0.0:
        return 0.0
    return (kpe / e0) * math.exp(kpe * z / e0) / math.expm1(kpe)


@nb.njit(**_JIT)
def tendon_force_length(eps: float, e_toe: float, k_lin: float) -> float:
    """Thelen's tendon: 0 for ε ≤ 0, the exponential toe up to ε_toe, then linear."""
    if eps > e_toe:
        return k_lin * (eps - e_toe) + TENDON_F_TOE
    if eps > 0.0:
        return _TOE_SCALE * math.expm1(TENDON_K_TOE * eps / e_toe)
    return 0.0


@nb.njit(**_JIT)
def tendon_force_length_slope(eps: float, e_toe: float, k_lin: float) -> float:
    """d f_SE/dε of :func:`tendon_force_length`."""
    if eps > e_toe:
        return k_lin
    if eps > 0.0:
        return _TOE_SCALE * (TENDON_K_TOE / e_toe) * math.exp(TENDON_K_TOE * eps / e_toe)
    return 0.0


@nb.njit(**_JIT)
def force_velocity(v_norm: float, a: float, af: float, flen: float, d: float, fv0: float,
                   w0: float, slope: float) -> float:
    """Eq. 6 in OpenSim's Thelen form: w = v_norm/(0.25 + 0.75·a); concentric
    (1 + w)/(1 − w/A_f) for w ≤ 0 (0 below −1), eccentric (f_len·w + d)/(w + d) up to w0,
    then linear with ``slope`` (dw/df_v) past f_v0 = threshold·f_len. ``d``, ``fv0``,
    ``w0``, ``slope``: :class:`nseca.muscle.curves._FvConstants`."""
    w = v_norm / (0.25 + 0.75 * a)
    if w <= 0.0:
        wc = w if w > -1.0 else -1.0
        return (1.0 + wc) / (1.0 - wc / af)
    if w < w0:
        return (flen * w + d) / (w + d)
    return fv0 + (w - w0) / slope


@nb.njit(**_JIT)
def force_velocity_slope(v_norm: float, a: float, af: float, flen: float, d: float,
                         w0: float, slope: float) -> float:
    """d f_v/d v_norm of :func:`force_velocity`."""
    s = 0.25 + 0.75 * a
    w = v_norm / s
    if w <= 0.0:
        if w <= -1.0:
            return 0.0
        q = 1.0 - w / af
        return (1.0 + 1.0 / af) / (q * q) / s
    if w < w0:
        return d * (flen - 1.0) / ((w + d) ** 2) / s
    return 1.0 / slope / s
