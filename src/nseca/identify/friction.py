"""Identification of the pulley friction (paper §5.2, Eq. 19–20, Fig. 9–10).

Data: pairs (command, measured) — the force loop holds the spring-side tension F_c (what
the displacement sensor and the mechanism model say) at the ``command`` [N], and the
tension sensor measures the end tension F_c1 = ``measured`` [N]. Eq. 19 gives
k1 = (F_c1 − F_c)/F_c1 per point, and Eq. 20, k1 = u·F_c1^v + w, is fitted by nonlinear
least squares (:func:`scipy.optimize.least_squares`) on the force residual
F_c1·(1 − u·F_c1^v − w) − F_c [N] (k1 residuals weighted by F_c1, so every point counts
in newtons as the paper's errors do).

The unloading branch (tension approached from above; friction reversed) has the form
F_c = F_c1·(1 + k1u(F_c1)), k1u = u·F_c1^v + w, fitted the same way
(:func:`fit_unloading_friction`).

Repeats are combined with the paper's trimmed mean (:func:`trimmed_mean`: the largest and
the smallest value dropped). :func:`read_pairs_csv` reads a user's CSV of pairs.
SI units: N.

What can be identified (checked before fitting, by :func:`fit_friction` and, naming the file
and the line, by :func:`read_pairs_csv`):

- every tension, command and measured, in :data:`TENSION_RANGE` = [0.001, 1e5] N: a cable
  cannot push (> 0), a tension sensor resolves no less than ≈ 1 mN (the BSLS-1: 0.06 N),
  and 1e5 N is the largest tension-sensor range a hardware profile accepts (so F_c1^v
  stays far from overflow for every v the fit allows, |v| ≤ 5);
- at least :data:`MIN_LEVELS` = 4 distinct command levels and 4 distinct measured levels:
  Eq. 20 has 3 parameters (u, v, w), so 3 levels are always fitted exactly (RMSE 0, nothing
  identified) and fewer leave them undetermined; repeats at a level are fine.
"""

from __future__ import annotations

import csv
import math
import os
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy.optimize import least_squares

from nseca.errors import ConvergenceError, FileFormatError, ParameterError
from nseca.mechanism import PulleyFriction, UnloadingFriction

#: Starting point of the fit: the paper's values (§5.2).
PAPER_START = (-0.4077, -0.603, 0.247)
#: Plausible tensions [N] of friction data (see the module docstring).
TENSION_RANGE = (1e-3, 1e5)
#: Fewest distinct levels (of command and of measured) that identify u, v, w.
MIN_LEVELS = 4
_TENSION_ALLOWED = "a tension in [0.001, 100000] N (finite; a cable cannot push)"


def _levels_problem(name: str, values: np.ndarray) -> str | None:
    """Why ``values`` cannot identify Eq. 20 (too few distinct levels), or None."""
    levels = np.unique(values)
    if levels.size >= MIN_LEVELS:
        return None
    shown = ", ".join(f"{x:g}" for x in levels)
    what = "no variation" if levels.size == 1 else f"only {levels.size} distinct values"
    return (f"{what} in {values.size} rows ({shown} N): need >= {MIN_LEVELS} distinct "
            f"{name} levels to identify the 3 parameters u, v, w of Eq. 20")


@dataclass(frozen=True)
class FrictionFit:
    """Result of a friction fit (Eq. 20): ``u`` [N^−v], ``v``, ``w``; ``branch``
    ("loading" or "unloading"); residual RMS and maximum [N]; the data used."""

    u: float
    v: float
    w: float
    branch: str
    rmse_n: float
    max_residual_n: float
    n_points: int
    command: tuple[float, ...] = field(repr=False)
    measured: tuple[float, ...] = field(repr=False)
    message: str = ""

    @property
    def friction(self) -> PulleyFriction | UnloadingFriction:
        """The fit as the controller's model uses it: a loading fit as a
        :class:`PulleyFriction` (Eq. 19–21 with the physical clamp; ParameterError if it
        cannot compensate, :meth:`compensation_problem`), an unloading fit as an
        :class:`~nseca.mechanism.UnloadingFriction` (signed, clipped to ±k1_max; it never
        compensates, so the loading branch's monotonicity rule does not apply)."""
        if self.branch == "unloading":
            return UnloadingFriction(self.u, self.v, self.w)
        return PulleyFriction(self.u, self.v, self.w)

    def compensation_problem(self) -> str | None:
        """Why Eq. 21 cannot compensate with this fit, or None if it can.

        Only a loading fit compensates (Eq. 21). A loading fit whose forward map
        F_c1·(1 − k1_eff(F_c1)) is not strictly increasing (e.g. data where the measured
        tension grows while the command falls) has no unique inverse; the fit itself may
        still be exact.
        """
        if self.branch != "loading":
            return "Eq. 21 compensates the loading branch only"
        try:
            PulleyFriction(self.u, self.v, self.w)
        except ParameterError as exc:
            return f"Eq. 21 cannot invert the fitted friction: {exc}"
        return None

    def k1_data(self) -> np.ndarray:
        """Per-point coefficient: (F_c1 − F_c)/F_c1 (loading) or (F_c − F_c1)/F_c1."""
        c = np.asarray(self.command)
        m = np.asarray(self.measured)
        return (m - c) / m if self.branch == "loading" else (c - m) / m

    def to_dict(self) -> dict[str, Any]:
        return {"u": self.u, "v": self.v, "w": self.w, "branch": self.branch,
                "rmse_n": self.rmse_n, "max_residual_n": self.max_residual_n,
                "n_points": self.n_points, "command_n": list(self.command),
                "measured_n": list(self.measured), "message": self.message}


def trimmed_mean(values: Any, axis: int = 0) -> np.ndarray:
    """Mean with the largest and the smallest value dropped (the paper's Fig. 9 rule);
    needs ≥ 3 values along ``axis``."""
    a = np.asarray(values, dtype=float)
    if a.shape[axis] < 3:
        raise ParameterError("values", a.shape[axis], "≥ 3 repeats for a trimmed mean")
    s = np.sort(a, axis=axis)
    return np.take(s, range(1, a.shape[axis] - 1), axis=axis).mean(axis=axis)


def _check_pairs(command: Any, measured: Any) -> tuple[np.ndarray, np.ndarray]:
    """The pairs as float arrays, or ParameterError naming the column (and row, 0-based)."""
    try:
        c = np.asarray(command, dtype=float).ravel()
        m = np.asarray(measured, dtype=float).ravel()
    except (TypeError, ValueError):
        raise ParameterError("command, measured", "non-numeric values",
                             "arrays of tensions in N") from None
    if c.shape != m.shape:
        raise ParameterError("measured", m.shape, f"as many values as command {c.shape}")
    lo, hi = TENSION_RANGE
    for name, arr in (("command", c), ("measured", m)):
        bad = ~(np.isfinite(arr) & (arr >= lo) & (arr <= hi))
        if np.any(bad):
            i = int(np.flatnonzero(bad)[0])
            raise ParameterError(f"{name}[{i}]", float(arr[i]), _TENSION_ALLOWED)
    if c.size < MIN_LEVELS:
        raise ParameterError("command", f"{c.size} pairs",
                             f">= {MIN_LEVELS} (command, measured) pairs at distinct levels "
                             "to identify the 3 parameters u, v, w of Eq. 20")
    for name, arr in (("command", c), ("measured", m)):
        levels = np.unique(arr)
        if levels.size < MIN_LEVELS:
            what = "no variation" if levels.size == 1 else f"{levels.size} distinct"
            raise ParameterError(f"{name} levels", [float(x) for x in levels],
                                 f">= {MIN_LEVELS} distinct values to identify the 3 "
                                 f"parameters u, v, w of Eq. 20 ({arr.size} rows, {what})")
    return c, m


#: Eq. 20's parameter bounds (u, v, w) and the fit's tolerances and evaluation limit.
_LOWER = np.array([-1e3, -5.0, -10.0])
_UPPER = np.array([1e3, 5.0, 10.0])
_TOL = 1e-14
_MAX_NFEV = 5000


def _least_squares_trf(fun: Any, jac: Any, x0: np.ndarray, lb: np.ndarray, ub: np.ndarray
                       ) -> Any:
    """``scipy.optimize.least_squares(fun, x0, jac=jac, method="trf", bounds=(lb, ub),
    x_scale="jac", xtol=ftol=gtol=1e-14, max_nfev=5000)``, the same iterations and numbers
    (the same ``trf`` routine on the same arrays), without its per-call wrappers (the
    memoizing ``VectorFunction``, the argument checks: a fit's starts are valid), which
    cost as much as the iterations on Eq. 20's 3 parameters and ≈ 13 levels. Falls back to
    ``least_squares`` itself where scipy's private ``trf`` is not there as expected.
    Raises ValueError like it for residuals not finite at the start."""
    if _TRF is None:
        return least_squares(fun, x0, jac=jac, method="trf", bounds=(lb, ub), x_scale="jac",
                             xtol=_TOL, ftol=_TOL, gtol=_TOL, max_nfev=_MAX_NFEV)
    trf, strictly_feasible, messages = _TRF
    x0 = np.atleast_1d(x0).astype(float)
    if not np.all((x0 >= lb) & (x0 <= ub)):
        raise ValueError("Initial guess is outside of provided bounds")
    x0 = strictly_feasible(x0, lb, ub)
    f0 = np.atleast_1d(fun(x0.copy()))
    if not np.all(np.isfinite(f0)):
        raise ValueError("Residuals are not finite in the initial point.")
    j0 = np.atleast_2d(jac(x0.copy()))

    def f(x: np.ndarray) -> np.ndarray:
        return np.atleast_1d(fun(x.copy()))

    def j(x: np.ndarray) -> np.ndarray:
        return np.atleast_2d(jac(x.copy()))

    r = trf(f, j, x0, f0, j0, lb, ub, _TOL, _TOL, _TOL, _MAX_NFEV, "jac", None, "exact",
            {}, 0, callback=None)
    r.message = messages[r.status]
    r.success = r.status > 0
    return r


def _private_trf() -> tuple[Any, Any, Any] | None:
    """scipy's ``trf`` (the routine ``least_squares`` runs for ``method="trf"``), its
    start projection and messages, if importable with the expected signature."""
    try:
        import inspect

        from scipy.optimize._lsq.common import make_strictly_feasible
        from scipy.optimize._lsq.least_squares import TERMINATION_MESSAGES
        from scipy.optimize._lsq.trf import trf
    except ImportError:
        return None
    params = list(inspect.signature(trf).parameters)
    expected = ["fun", "jac", "x0", "f0", "J0", "lb", "ub", "ftol", "xtol", "gtol",
                "max_nfev", "x_scale", "loss_function", "tr_solver", "tr_options", "verbose"]
    if params[:len(expected)] != expected:
        return None
    return trf, make_strictly_feasible, TERMINATION_MESSAGES


_TRF = _private_trf()


#: The exponents v the projected start scans (:func:`_projected_start`).
_V_GRID = np.linspace(_LOWER[1], _UPPER[1], 401)


def _projected_start(c: np.ndarray, m: np.ndarray, sign: float
                     ) -> tuple[float, float, float] | None:
    """The global least-squares (u, v, w) of Eq. 20 by variable projection: for a fixed
    v the model m·(1 − s·(u·m^v + w)) is linear in u and w, so each v of a grid over the
    bounds has its exact best (u, w) (a 2×2 normal system) and cost; the best v is refined
    by a golden-section search between its grid neighbours. Returns None where no v gives
    (u, w) within the bounds (the multi-start fit then runs). The trust-region fit that
    follows only polishes this point: one start instead of four, and no local minimum of
    the ill-conditioned (u, v) valley is mistaken for the fit."""
    y = c - m  # = −s·(u·m^(v+1) + w·m)

    def solve(v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        a1 = -sign * m[None, :] * np.power(m[None, :], v[:, None])  # ∂/∂u
        a2 = -sign * m  # ∂/∂w
        g11 = np.sum(a1 * a1, axis=1)
        g12 = a1 @ a2
        g22 = float(a2 @ a2)
        b1 = a1 @ y
        b2 = float(a2 @ y)
        det = g11 * g22 - g12 * g12
        u = (b1 * g22 - g12 * b2) / det
        w = (g11 * b2 - g12 * b1) / det
        r = a1 * u[:, None] + a2[None, :] * w[:, None] - y[None, :]
        cost = np.sum(r * r, axis=1)
        ok = (np.isfinite(cost) & (np.abs(det) > 1e-300) & (u >= _LOWER[0])
              & (u <= _UPPER[0]) & (w >= _LOWER[2]) & (w <= _UPPER[2]))
        return np.where(ok, cost, np.inf), u, w

    cost, _u, _w = solve(_V_GRID)
    i = int(np.argmin(cost))
    if not np.isfinite(cost[i]):
        return None
    lo, hi = _V_GRID[max(i - 1, 0)], _V_GRID[min(i + 1, _V_GRID.size - 1)]
    g = 0.5 * (math.sqrt(5.0) - 1.0)
    for _ in range(40):  # golden section on [lo, hi]: 40 steps shrink it by 1e-8
        a, b = hi - g * (hi - lo), lo + g * (hi - lo)
        ca, cb = solve(np.array([a, b]))[0]
        if ca <= cb:
            hi = b
        else:
            lo = a
    v = np.array([0.5 * (lo + hi), _V_GRID[i]])
    cv, uv, wv = solve(v)
    j = int(np.argmin(cv))
    return float(uv[j]), float(v[j]), float(wv[j])


def _fit(c: np.ndarray, m: np.ndarray, sign: float, branch: str,
         x0: tuple[float, float, float]) -> FrictionFit:
    def model(x: np.ndarray) -> np.ndarray:
        u, v, w = x
        return m * (1.0 - sign * (u * np.power(m, v) + w))

    def resid(x: np.ndarray) -> np.ndarray:
        return model(x) - c

    def jac(x: np.ndarray) -> np.ndarray:
        # d/du, d/dv, d/dw of m·(1 − s·(u·m^v + w)) − c, in closed form
        u, v, _w = x
        mv = m * np.power(m, v)
        return np.column_stack([-sign * mv, -sign * u * mv * np.log(m), -sign * m])

    best = None
    # Tensions within TENSION_RANGE and |v| <= 5 keep every term finite; errstate and the
    # filter keep a trial step of the optimizer from leaking numpy warnings regardless.
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        vp = _projected_start(c, m, sign)
        starts = (vp,) if vp is not None else (
            x0, (x0[0], -1.0, x0[2]), (-x0[0], 0.5, 0.0), (0.0, -0.5, 0.1))
        for start in starts:
            try:
                r = _least_squares_trf(resid, jac, np.asarray(start, dtype=float),
                                       _LOWER, _UPPER)
            except ValueError:
                continue
            if np.isfinite(r.cost) and (best is None or r.cost < best.cost):
                best = r
        if best is None or not np.all(np.isfinite(best.x)):
            raise ConvergenceError(f"friction fit ({branch}) did not converge")
        res = resid(best.x)
    return FrictionFit(u=float(best.x[0]), v=float(best.x[1]), w=float(best.x[2]),
                       branch=branch, rmse_n=float(np.sqrt(np.mean(res**2))),
                       max_residual_n=float(np.max(np.abs(res))), n_points=int(c.size),
                       command=tuple(float(x) for x in c),
                       measured=tuple(float(x) for x in m), message=str(best.message))


def fit_friction(command: Any, measured: Any,
                 x0: tuple[float, float, float] = PAPER_START) -> FrictionFit:
    """Fit Eq. 20 to loading pairs (command F_c [N], measured F_c1 [N]) (module docstring)."""
    c, m = _check_pairs(command, measured)
    return _fit(c, m, 1.0, "loading", x0)


def fit_unloading_friction(command: Any, measured: Any,
                           x0: tuple[float, float, float] = PAPER_START) -> FrictionFit:
    """Fit F_c = F_c1·(1 + u·F_c1^v + w) to unloading pairs (module docstring)."""
    c, m = _check_pairs(command, measured)
    return _fit(c, m, -1.0, "unloading", x0)


def read_pairs_csv(path: str | os.PathLike[str]) -> tuple[np.ndarray, np.ndarray]:
    """Read (command, measured) pairs [N] from a CSV file.

    Two columns per row, comma separated; an optional first header row (any non-numeric
    first row); blank lines and lines starting with ``#`` are skipped. Every problem is a
    :class:`~nseca.errors.FileFormatError` naming the file and the line (and column) or
    the column: a value outside [0.001, 1e5] N (``line 5, column measured``), fewer than 4
    distinct levels in a column (``column command``; the data cannot identify u, v, w).
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8-sig")
    except OSError as exc:
        raise FileFormatError(p, "<file>", f"cannot read: {exc.strerror or exc}") from exc
    except UnicodeDecodeError as exc:
        raise FileFormatError(p, "<file>", "not a UTF-8 text file") from exc
    cmd: list[float] = []
    meas: list[float] = []
    first = True
    lo, hi = TENSION_RANGE
    for lineno, row in enumerate(csv.reader(text.splitlines()), start=1):
        if not row or not "".join(row).strip() or row[0].lstrip().startswith("#"):
            continue
        cells = [x.strip() for x in row]
        if len(cells) != 2:
            raise FileFormatError(p, f"line {lineno}",
                                  f"expected 2 columns (command, measured), got {len(cells)}")
        try:
            a, b = float(cells[0]), float(cells[1])
        except ValueError:
            if first:
                first = False
                continue  # header row
            raise FileFormatError(p, f"line {lineno}",
                                  f"non-numeric value in {cells!r}") from None
        first = False
        for column, text_value, value in (("command", cells[0], a), ("measured", cells[1], b)):
            if not (math.isfinite(value) and lo <= value <= hi):
                raise FileFormatError(p, f"line {lineno}, column {column}",
                                      f"{text_value} is not allowed: must be {_TENSION_ALLOWED}")
        cmd.append(a)
        meas.append(b)
    if len(cmd) < MIN_LEVELS:
        raise FileFormatError(p, "<data>",
                              f"need >= {MIN_LEVELS} (command, measured) rows at distinct "
                              f"levels to identify the 3 parameters u, v, w of Eq. 20, found "
                              f"{len(cmd)}")
    c, m = np.array(cmd), np.array(meas)
    for column, arr in (("command", c), ("measured", m)):
        problem = _levels_problem(column, arr)
        if problem:
            raise FileFormatError(p, f"column {column}", problem)
    return c, m


def compensation_errors(fit: FrictionFit | PulleyFriction, command: Any,
                        measured: Any) -> dict[str, float]:
    """Errors of the raw pairs (before) and of Eq. 21 applied to the commands (after):
    max |measured − command| and max |measured − compensate(command)| [N], and the
    largest relative error before [%]. ParameterError if the pairs are not identifiable
    data (as for :func:`fit_friction`) or the fit cannot compensate
    (:meth:`FrictionFit.compensation_problem` says why)."""
    c, m = _check_pairs(command, measured)
    if isinstance(fit, FrictionFit):
        problem = fit.compensation_problem()
        if problem is not None:
            raise ParameterError("fit", fit.branch, f"a fit Eq. 21 can apply ({problem})",
                                 owner="compensation_errors")
        fr = fit.friction
    else:
        fr = fit
    before = np.abs(m - c)
    after = np.abs(m - np.asarray(fr.compensate(c)))
    return {"max_error_before_n": float(before.max()),
            "max_error_before_pct": float(100 * np.max(before / m)),
            "max_error_after_n": float(after.max())}
