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
"""

from __future__ import annotations

import csv
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy.optimize import least_squares

from nseca.errors import ConvergenceError, FileFormatError, ParameterError
from nseca.mechanism import PulleyFriction

#: Starting point of the fit: the paper's values (§5.2).
PAPER_START = (-0.4077, -0.603, 0.247)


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
    def friction(self) -> PulleyFriction:
        """The fit as a :class:`PulleyFriction` (Eq. 19–21 with the physical clamp)."""
        return PulleyFriction(self.u, self.v, self.w)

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
    c = np.asarray(command, dtype=float).ravel()
    m = np.asarray(measured, dtype=float).ravel()
    if c.shape != m.shape:
        raise ParameterError("measured", m.shape, f"as many values as command {c.shape}")
    if c.size < 3:
        raise ParameterError("command", c.size, "≥ 3 (command, measured) pairs to fit u, v, w")
    for name, arr in (("command", c), ("measured", m)):
        bad = ~(np.isfinite(arr) & (arr > 0))
        if np.any(bad):
            raise ParameterError(name, float(arr[bad][0]), "finite tensions > 0 N")
    return c, m


def _fit(c: np.ndarray, m: np.ndarray, sign: float, branch: str,
         x0: tuple[float, float, float]) -> FrictionFit:
    def model(x: np.ndarray) -> np.ndarray:
        u, v, w = x
        return m * (1.0 - sign * (u * np.power(m, v) + w))

    def resid(x: np.ndarray) -> np.ndarray:
        return model(x) - c

    best = None
    for start in (x0, (x0[0], -1.0, x0[2]), (-x0[0], 0.5, 0.0), (0.0, -0.5, 0.1)):
        try:
            r = least_squares(resid, np.asarray(start, dtype=float), method="trf",
                              bounds=([-1e3, -5.0, -10.0], [1e3, 5.0, 10.0]),
                              x_scale="jac", xtol=1e-14, ftol=1e-14, gtol=1e-14,
                              max_nfev=5000)
        except ValueError:
            continue
        if best is None or r.cost < best.cost:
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
    first row); blank lines and lines starting with ``#`` are skipped. Errors name the
    file, the line and the problem (:class:`~nseca.errors.FileFormatError`).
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
        if not (math.isfinite(a) and math.isfinite(b) and a > 0 and b > 0):
            raise FileFormatError(p, f"line {lineno}",
                                  f"tensions must be finite and > 0 N, got {cells!r}")
        cmd.append(a)
        meas.append(b)
    if len(cmd) < 3:
        raise FileFormatError(p, "<data>", f"need ≥ 3 (command, measured) rows, found {len(cmd)}")
    return np.array(cmd), np.array(meas)


def compensation_errors(fit: FrictionFit | PulleyFriction, command: Any,
                        measured: Any) -> dict[str, float]:
    """Errors of the raw pairs (before) and of Eq. 21 applied to the commands (after):
    max |measured − command| and max |measured − compensate(command)| [N], and the
    largest relative error before [%]."""
    fr = fit.friction if isinstance(fit, FrictionFit) else fit
    c, m = _check_pairs(command, measured)
    before = np.abs(m - c)
    after = np.abs(m - np.asarray(fr.compensate(c)))
    return {"max_error_before_n": float(before.max()),
            "max_error_before_pct": float(100 * np.max(before / m)),
            "max_error_after_n": float(after.max())}
