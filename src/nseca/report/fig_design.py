"""Figures of the design layer: Fig. 6 (L9 curves), Fig. 13 (muscle vs designed mechanism)
and the size–accuracy trade-off.

Each function draws with matplotlib (Agg), saves ``STEM.png`` and ``STEM.svg`` and the data
it plotted as ``STEM.csv`` in ``directory`` (each file atomically, through
:func:`nseca.report.figures.save_figure`) and returns the :class:`FigureFiles`.
Extensions beyond a mechanism's stroke (its hard stop) have no force: NaN in the CSV, and
the curve ends there; Fig. 6 marks each hard stop with an ``x`` (on the curve, or at the
plot's top edge when the curve has left the plot before its stroke ends).

Drawn in the report's one style (:mod:`nseca.report.figures`): the muscle in the
reference colour, the paper's stated set in the paper-value colour, legends outside the
axes. The paper gives no RMSE per L9 group (Table 1 lists the levels only), so none is
drawn.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from nseca.design.metrics import mechanism_force
from nseca.design.orthogonal import L9Result
from nseca.design.result import DesignResult
from nseca.design.target import passive_force, rest_length
from nseca.design.tradeoff import TradeoffResult
from nseca.report.figures import (
    COLORS,
    PAPER_LINE,
    FigureFiles,
    legend_right,
    new_figure,
    save_figure,
    styled,
)

#: The nine L9 groups' colours: tab10 without its red (the muscle's colour).
GROUP_COLORS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b", "#e377c2",
                "#7f7f7f", "#bcbd22", "#17becf")


def _curve_grid(hi: float, n: int = 301) -> np.ndarray:
    return np.linspace(0.0, 1.1 * hi, n)


@styled
def plot_l9(result: L9Result, directory: str | Path, stem: str = "fig6_l9_curves",
            muscle=None) -> FigureFiles:
    """Fig. 6: the nine L9 groups' passive curves and the paper's stated set over the
    muscle's passive curve, against actuator extension. ``muscle`` (optional) extends the
    muscle curve past the fit range; without it only the fit range's samples are drawn."""
    dl = _curve_grid(result.fit_range.hi)
    data: dict[str, np.ndarray] = {"extension_m": dl}
    if muscle is not None:
        data["muscle_N"] = passive_force(muscle, dl, result.target)
    fig, ax = new_figure(height=4.6)
    x_mm = dl * 1e3
    ymax = max(1.6 * float(np.max(result.target_force)), 1.0)
    ax.set_ylim(0.0, ymax)
    stops: list[tuple[float, float, str]] = []
    for g in result.groups:
        f = mechanism_force(g.mechanism, dl)
        data[f"group{g.group}_N"] = f
        best = g.group == result.best
        m = g.mechanism
        colour = "black" if best else GROUP_COLORS[g.group - 1]
        label = (f"{g.group}: k={m.k:.0f} N/m, a={m.a * 1e3:.0f}, b={m.b * 1e3:.0f} mm"
                 + ("" if g.metrics.covers_range else " (stroke short)")
                 + (" — best" if best else ""))
        ax.plot(x_mm, f, "-" if best else "--", lw=2.2 if best else 1.0, color=colour,
                label=label)
        if not g.metrics.covers_range:
            stops.append((g.metrics.stroke * 1e3, m.peak_tension, colour))
    ps = result.paper_stated
    f = mechanism_force(ps.mechanism, dl)
    data["paper_stated_N"] = f
    ax.plot(x_mm, f, label="paper: stated set (k=4250 N/m, a=25, b=25 mm)",
            **{**PAPER_LINE, "ls": ":", "lw": 1.8})
    if not ps.metrics.covers_range:
        stops.append((ps.metrics.stroke * 1e3, ps.mechanism.peak_tension,
                      COLORS["paper_value"]))
    for k, (xs, fs, colour) in enumerate(stops):
        ax.plot([xs], [min(fs, 0.985 * ymax)], "x", ms=7, mew=1.6, color=colour,
                clip_on=False, label="hard stop (end of the stroke)" if k == 0 else None)
    if muscle is not None:
        ax.plot(x_mm, data["muscle_N"], color=COLORS["reference"], lw=2.5,
                label=f"{result.muscle} passive (Hill)")
    else:
        ax.plot(result.extension * 1e3, result.target_force, color=COLORS["reference"],
                lw=2.5, label=f"{result.muscle} passive (Hill)")
    ax.axvspan(result.fit_range.lo * 1e3, result.fit_range.hi * 1e3, color="0.93", zorder=0,
               label="fit range")
    ax.set_xlabel("actuator extension beyond rest length Δl [mm]")
    ax.set_ylabel("passive force [N]")
    ax.set_title(f"L9(3⁴) orthogonal test, {result.muscle} ({result.target}); "
                 f"best: group {result.best}")
    legend_right(ax)
    short = "the stated set and " if not ps.metrics.covers_range else ""
    return save_figure(fig, directory, stem, paper_figure="Fig. 6", data=data,
                       caption=f"Passive force–extension curves of the nine L9 groups of "
                               f"Table 1 (dashed; the best group {result.best} solid black) "
                               f"and the paper's stated set (purple dotted) against "
                               f"{result.muscle}'s passive curve (red); shaded: the fit "
                               f"range. x: the hard stop at the end of the stroke of "
                               f"{short}each group whose stroke is shorter than the fit "
                               "range, on its curve, or at the top edge (at the stroke's "
                               "extension) where the curve has left the plot before. The "
                               "paper gives no RMSE per group, so none is drawn.")


@styled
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
    fig, ax = new_figure(height=3.8)
    ax.plot(l_rest + dl, muscle_f, color=COLORS["reference"], lw=2.0,
            label=f"{design.muscle} passive (Hill)")
    m = design.mechanism
    ax.plot(l_rest + dl, mech_f, color="black", lw=1.5,
            label=f"mechanism k={m.k:.0f} N/m,\na={m.a * 1e3:.1f}, b={m.b * 1e3:.1f}, "
                  f"c={m.c * 1e3:.1f} mm")
    ax.axvspan(l_rest + design.fit_range.lo, l_rest + hi, color="0.93", zorder=0,
               label="fit range")
    ax.axvline(l_rest, color="0.5", lw=0.8, label=f"rest length {l_rest:.4f} m")
    ax.set_xlabel("actuator length [m]")
    ax.set_ylabel("passive force [N]")
    ax.set_title(f"{design.method}: RMSE {design.rmse:.3g} N, max error "
                 f"{design.max_error:.3g} N over the fit range")
    legend_right(ax)
    return save_figure(fig, directory, stem, paper_figure="Fig. 13", data=data,
                       caption=f"{design.muscle}'s passive force (red) and the designed "
                               f"mechanism's tension (black) against actuator length; grey "
                               f"vertical line: the rest length ({l_rest:.4f} m), below "
                               "which the cable is slack; shaded: the fit range.")


@styled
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
    fig, ax = new_figure(height=3.6)
    ax.plot(size[feas] * 1e3, rmse[feas], "o-", color="black", label="RMSE")
    ax.plot(size[feas] * 1e3, maxe[feas], "s--", color=COLORS["secondary"], label="max error")
    if np.any(~feas):
        ax.plot(size[~feas] * 1e3, np.zeros(int(np.sum(~feas))), "x", ms=7, mew=1.6,
                color="black", clip_on=False, label="infeasible (stroke < fit range)")
    ax.set_xlabel("envelope size s [mm] (a ≤ s, b + c ≤ s)")
    ax.set_ylabel("error over the fit range [N]")
    ax.set_ylim(bottom=0.0)
    ax.set_title(f"{result.muscle}: size–accuracy trade-off")
    legend_right(ax)
    infeasible = ("; x at zero: no mechanism in the envelope reaches the fit range"
                  if np.any(~feas) else "")
    return save_figure(fig, directory, stem, data=data,
                       caption=f"Best RMSE (circles) and maximum error (squares, dashed) "
                               f"of a mechanism matched to {result.muscle}'s passive curve "
                               f"as the square size envelope grows{infeasible}. The paper "
                               "gives no number for this trade-off.")
