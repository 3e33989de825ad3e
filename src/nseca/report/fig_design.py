"""Figures of the design layer: Fig. 6 (L9 curves), Fig. 13 (muscle vs designed mechanism)
and the size–accuracy trade-off.

Each function draws with matplotlib (Agg), saves ``STEM.png`` and ``STEM.svg`` and the data
it plotted as ``STEM.csv`` in ``directory`` (each file atomically, through
:func:`nseca.report.figures.save_figure`) and returns the :class:`FigureFiles`.
Extensions beyond a mechanism's stroke (its hard stop) have no force: NaN in the CSV, and
the curve ends there with a marker.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from nseca.design.metrics import mechanism_force
from nseca.design.orthogonal import L9Result
from nseca.design.result import DesignResult
from nseca.design.target import passive_force, rest_length
from nseca.design.tradeoff import TradeoffResult
from nseca.report.figures import FigureFiles, save_figure  # selects the Agg backend

import matplotlib.pyplot as plt  # isort: skip


def _curve_grid(hi: float, n: int = 301) -> np.ndarray:
    return np.linspace(0.0, 1.1 * hi, n)


def plot_l9(result: L9Result, directory: str | Path, stem: str = "fig6_l9_curves",
            muscle=None) -> FigureFiles:
    """Fig. 6: the nine L9 groups' passive curves and the paper's stated set over the
    muscle's passive curve, against actuator extension. ``muscle`` (optional) extends the
    muscle curve past the fit range; without it only the fit range's samples are drawn."""
    dl = _curve_grid(result.fit_range.hi)
    data: dict[str, np.ndarray] = {"extension_m": dl}
    if muscle is not None:
        data["muscle_N"] = passive_force(muscle, dl, result.target)
    fig, ax = plt.subplots(figsize=(7.5, 5.0))
    x_mm = dl * 1e3
    cmap = plt.get_cmap("tab10")
    for g in result.groups:
        f = mechanism_force(g.mechanism, dl)
        data[f"group{g.group}_N"] = f
        style = "-" if g.group == result.best else "--"
        lw = 2.2 if g.group == result.best else 1.0
        m = g.mechanism
        label = (f"{g.group}: k={m.k:.0f}, a={m.a * 1e3:.0f}, b={m.b * 1e3:.0f} mm"
                 + ("" if g.metrics.covers_range else " (stroke short)")
                 + (" best" if g.group == result.best else ""))
        ax.plot(x_mm, f, style, lw=lw, color=cmap(g.group - 1), label=label)
        if not g.metrics.covers_range:
            ax.plot(g.metrics.stroke * 1e3, m.peak_tension, "x", color=cmap(g.group - 1))
    ps = result.paper_stated
    f = mechanism_force(ps.mechanism, dl)
    data["paper_stated_N"] = f
    ax.plot(x_mm, f, ":", color="0.3", lw=1.5, label="paper's stated set (4250, 25, 25 mm)")
    if not ps.metrics.covers_range:
        ax.plot(ps.metrics.stroke * 1e3, ps.mechanism.peak_tension, "x", color="0.3")
    if muscle is not None:
        ax.plot(x_mm, data["muscle_N"], color="red", lw=2.5, label=f"{result.muscle} passive")
    else:
        ax.plot(result.extension * 1e3, result.target_force, color="red", lw=2.5,
                label=f"{result.muscle} passive")
    ax.axvspan(result.fit_range.lo * 1e3, result.fit_range.hi * 1e3, color="0.92", zorder=0)
    ax.set_xlabel("actuator extension beyond rest length Δl [mm]")
    ax.set_ylabel("passive force [N]")
    ymax = 1.6 * float(np.max(result.target_force))
    ax.set_ylim(0.0, max(ymax, 1.0))
    ax.set_title(f"L9(3⁴) orthogonal test, {result.muscle} ({result.target}); "
                 f"best: group {result.best}")
    ax.legend(fontsize=7, loc="upper left")
    return save_figure(fig, directory, stem, paper_figure="Fig. 6", data=data,
                       caption=f"Passive force–extension curves of the nine L9 groups of "
                               f"Table 1 and the paper's stated set against {result.muscle}'s "
                               f"passive curve; shaded: fit range; x: hard stop at the stroke.")


def plot_design(design: DesignResult, muscle, directory: str | Path,
                stem: str = "fig13_passive_design") -> FigureFiles:
    """Fig. 13: the muscle's passive force and the designed mechanism's cable tension
    against actuator length (rest length l_opt, or the slack length for the musculotendon
    target); zero tension below the rest length."""
    l_rest = rest_length(muscle, design.target)
    hi = design.fit_range.hi
    dl = np.linspace(-0.25 * hi, 1.1 * hi, 301)
    muscle_f = passive_force(muscle, np.maximum(dl, 0.0), design.target)
    mech_f = mechanism_force(design.mechanism, dl)
    data = {"length_m": l_rest + dl, "extension_m": dl, "muscle_N": muscle_f,
            "mechanism_N": mech_f}
    fig, ax = plt.subplots(figsize=(7.0, 4.5))
    ax.plot(l_rest + dl, muscle_f, color="red", lw=2.0, label=f"{design.muscle} passive (Hill)")
    m = design.mechanism
    ax.plot(l_rest + dl, mech_f, color="black", lw=1.5,
            label=f"mechanism k={m.k:.0f} N/m, a={m.a * 1e3:.1f}, b={m.b * 1e3:.1f}, "
                  f"c={m.c * 1e3:.1f} mm")
    ax.axvspan(l_rest + design.fit_range.lo, l_rest + hi, color="0.92", zorder=0)
    ax.axvline(l_rest, color="0.5", lw=0.8)
    ax.set_xlabel("actuator length [m]")
    ax.set_ylabel("passive force [N]")
    ax.set_title(f"{design.method}: RMSE {design.rmse:.3g} N, max error "
                 f"{design.max_error:.3g} N over the fit range")
    ax.legend(fontsize=8, loc="upper left")
    return save_figure(fig, directory, stem, paper_figure="Fig. 13", data=data,
                       caption=f"{design.muscle}'s passive force and the designed mechanism's "
                               f"tension against actuator length (rest length {l_rest:.4f} m);"
                               " shaded: fit range.")


def plot_tradeoff(result: TradeoffResult, directory: str | Path,
                  stem: str = "design_tradeoff") -> FigureFiles:
    """The size–accuracy trade-off: best RMSE (and max error) against the envelope size."""
    size = np.array([r.size for r in result.rows])
    rmse = np.array([r.rmse for r in result.rows])
    maxe = np.array([r.max_error for r in result.rows])
    feas = np.array([r.feasible for r in result.rows])
    data = {"size_m": size, "feasible": feas.astype(float),
            "rmse_N": np.where(feas, rmse, np.nan), "max_error_N": np.where(feas, maxe, np.nan),
            **{f"{p}{u}": np.array([getattr(r, p) for r in result.rows])
               for p, u in (("k", "_N_per_m"), ("a", "_m"), ("b", "_m"), ("c", "_m"))}}
    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    ax.plot(size[feas] * 1e3, rmse[feas], "o-", color="black", label="RMSE")
    ax.plot(size[feas] * 1e3, maxe[feas], "s--", color="0.5", label="max error")
    if np.any(~feas):
        ax.plot(size[~feas] * 1e3, np.zeros(int(np.sum(~feas))), "x", color="red",
                label="infeasible (stroke < range)")
    ax.set_xlabel("envelope size s [mm] (a ≤ s, b + c ≤ s)")
    ax.set_ylabel("error over the fit range [N]")
    ax.set_ylim(bottom=0.0)
    ax.set_title(f"{result.muscle}: size–accuracy trade-off")
    ax.legend(fontsize=8)
    return save_figure(fig, directory, stem, data=data,
                       caption=f"Best RMSE and maximum error of a mechanism matched to "
                               f"{result.muscle}'s passive curve as the square size envelope "
                               "grows; x: no mechanism in the envelope reaches the fit range.")
