"""Small numba kernels of the controllers: table interpolation, the play (stick-band)
operator of pulley friction, and a time-optimal braking-curve trajectory limiter.
SI units."""

from __future__ import annotations

import math

import numba as nb
import numpy as np

_JIT = {"cache": True, "nogil": True, "error_model": "numpy"}


@nb.njit(**_JIT)
def interp_uniform(p, p0, n, xmax, x):
    """Linear interpolation of the table p[p0:p0+n] sampled uniformly on [0, xmax] at x
    (clamped to the ends; the last segment's slope beyond xmax)."""
    if x <= 0.0:
        return p[p0]
    h = xmax / (n - 1)
    u = x / h
    j = int(u)
    if j >= n - 1:
        slope = (p[p0 + n - 1] - p[p0 + n - 2]) / h
        return p[p0 + n - 1] + slope * (x - xmax)
    f = u - j
    return p[p0 + j] * (1.0 - f) + p[p0 + j + 1] * f


@nb.njit(**_JIT)
def play_operator(lower, upper, x0):
    """y_k = clip(y_{k−1}, lower_k, upper_k), y_{−1} = x0: the stick band of dry friction
    (the spring-side tension stays put until the end tension leaves the band)."""
    n = lower.shape[0]
    y = np.empty(n)
    prev = x0
    for k in range(n):
        v = prev
        if v < lower[k]:
            v = lower[k]
        if v > upper[k]:
            v = upper[k]
        y[k] = v
        prev = v
    return y


@nb.njit(**_JIT)
def braking_curve_limiter(target, dt, vmax, amax, s0):
    """Follow ``target`` (per tick) as fast as speed ``vmax`` and acceleration ``amax``
    allow, without overshoot: commanded speed sign(e)·min(vmax, √(2·amax·|e|)) (the
    time-optimal braking curve), reached at ≤ amax. Returns the limited sequence."""
    n = target.shape[0]
    s = np.empty(n)
    pos = s0
    vel = 0.0
    for k in range(n):
        e = target[k] - pos
        # speed that still stops at the target with deceleration amax (discrete-time safe)
        vb = math.sqrt(2.0 * amax * abs(e) + (0.5 * amax * dt) ** 2) - 0.5 * amax * dt
        vc = min(vmax, vb)
        if e < 0:
            vc = -vc
        dv = vc - vel
        lim = amax * dt
        if dv > lim:
            dv = lim
        elif dv < -lim:
            dv = -lim
        vel += dv
        step = vel * dt
        if (e >= 0 and step > e) or (e < 0 and step < e):
            step = e
            vel = e / dt
        pos += step
        s[k] = pos
    return s
