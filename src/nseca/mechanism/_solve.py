"""A vectorized, bracket-safeguarded Newton solver for strictly increasing scalar maps."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from nseca.errors import ConvergenceError

#: Evaluates ``(f(x), f'(x))`` elementwise for the active elements ``idx``.
_EPS4 = 4 * float(np.finfo(float).eps)

Residual = Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]


def newton_bracketed(
    residual: Residual,
    x0: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    tol: np.ndarray,
    where: str,
    ftol: np.ndarray | float = 0.0,
    max_iter: int = 200,
) -> np.ndarray:
    """Solve ``f(x) = 0`` elementwise for ``f`` strictly increasing on ``[lo, hi]``.

    ``f(lo) <= 0 <= f(hi)`` must hold (a closed-form bracket the caller proves). Each step is
    a Newton step; a step that would leave the current bracket, or that would not at least
    halve the step before it (as in Numerical Recipes' ``rtsafe``), is replaced by
    bisection, and the bracket shrinks on every evaluation, so the iteration cannot diverge
    or cycle, even at kinks of ``f``. An element
    stops when its step is at most ``tol`` (absolute) or its residual is exactly 0; after a
    Newton step below ``tol`` the remaining error is of order ``step²`` (quadratic
    convergence), so ``tol`` of a few ulp gives results exact to rounding.

    Raises :class:`ConvergenceError` naming the first unconverged value after ``max_iter``.
    """
    x = np.array(x0, dtype=float, copy=True).ravel()
    lo = np.array(lo, dtype=float, copy=True).ravel()
    hi = np.array(hi, dtype=float, copy=True).ravel()
    tol = np.broadcast_to(np.asarray(tol, dtype=float), x.shape).ravel()
    ftol = np.broadcast_to(np.asarray(ftol, dtype=float), x.shape).ravel()
    dx_old = np.abs(hi - lo)
    active = np.arange(x.size)
    for _ in range(max_iter):
        if active.size == 0:
            return x
        xa = x[active]
        res = residual(xa, active)
        f, df = res[0], res[1]
        noise = res[2] if len(res) > 2 else ftol[active]
        neg = f < 0
        pos = f > 0
        lo_a = np.where(neg, xa, lo[active])
        hi_a = np.where(pos, xa, hi[active])
        lo[active] = lo_a
        hi[active] = hi_a
        with np.errstate(divide="ignore", invalid="ignore"):
            x_new = xa - f / df
        quiet = np.abs(f) <= noise
        outside = ~((x_new >= lo_a) & (x_new <= hi_a))  # NaN too
        # at the noise level a step past the bracket means the root is at its end: clip
        x_new = np.where(quiet & outside, np.clip(x_new, lo_a, hi_a), x_new)
        slow = (
            (np.abs(2.0 * f) > np.abs(dx_old[active] * df))
            & ~quiet
            & ~(np.abs(x_new - xa) <= tol[active])  # a step below tol is the last one
        )
        bad = (outside & ~quiet) | slow
        x_new = np.where(bad, 0.5 * (lo_a + hi_a), x_new)
        step = np.abs(x_new - xa)
        x_new = np.where(f == 0, xa, x_new)
        x[active] = x_new
        dx_old[active] = step
        width = hi_a - lo_a
        done = (
            (f == 0)
            | (((step <= tol[active]) | quiet) & ~bad)
            | (width <= _EPS4 * np.maximum(np.abs(lo_a), np.abs(hi_a)))
            | (width <= 1e-3 * tol[active])
        )
        active = active[~done]
    if active.size:
        i = int(active[0])
        raise ConvergenceError(
            f"{where}: no convergence after {max_iter} iterations at element {i} "
            f"(x = {x[i]!r}, bracket [{lo[i]!r}, {hi[i]!r}])"
        )
    return x


def newton_bracketed_scalar(
    residual: Callable[[float], tuple[float, ...]],
    x0: float,
    lo: float,
    hi: float,
    tol: float,
    where: str,
    ftol: float = 0.0,
    max_iter: int = 200,
) -> float:
    """Scalar twin of :func:`newton_bracketed` (same rules, pure Python: no array overhead
    for the one-sample-per-step calls of a control loop)."""
    x, dx_old = x0, abs(hi - lo)
    for _ in range(max_iter):
        res = residual(x)
        f, df = res[0], res[1]
        noise = res[2] if len(res) > 2 else ftol
        if f == 0.0:
            return x
        if f < 0.0:
            lo = x
        else:
            hi = x
        x_new = x - f / df if df != 0.0 else math.nan
        quiet = abs(f) <= noise
        outside = not lo <= x_new <= hi
        if quiet and outside:
            x_new = min(max(x_new, lo), hi)
        slow = abs(2.0 * f) > abs(dx_old * df) and not quiet and not abs(x_new - x) <= tol
        bad = (outside and not quiet) or slow
        if bad:
            x_new = 0.5 * (lo + hi)
        step = abs(x_new - x)
        x, dx_old = x_new, step
        width = hi - lo
        if (
            ((step <= tol or quiet) and not bad)
            or width <= _EPS4 * max(abs(lo), abs(hi))
            or width <= 1e-3 * tol
        ):
            return x
    raise ConvergenceError(
        f"{where}: no convergence after {max_iter} iterations (x = {x!r}, bracket [{lo!r}, {hi!r}])"
    )
