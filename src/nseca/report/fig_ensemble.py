"""Strip plots of an ensemble (issue 13): each headline metric over the drawn plants.

One figure per experiment, one panel per headline metric (the experiment's table rows),
both controllers side by side: every drawn plant a dot, the nominal plant a diamond, the
nearest-rank p95 in the metric's bad direction a bar, the issue-13 goal of the improved
controller's p95 (:data:`nseca.sim.goals.GOALS`) a dashed line where one exists, and the
paper's reported value (the experiment's table row, ``Row.paper`` in
:mod:`nseca.sim.experiments`) a purple dashed line where the paper gives one. A signed
metric (``better == "zero"``) is shown as its magnitude |x|, as the ensemble's statistics
are. Plants where the metric could not be measured (NaN) are counted in the panel.

The CSV holds what the dots show: a ``plant`` column (the index into ``ensemble.json``'s
``plants`` of each controller, in plant order) and one column per controller and metric,
``CONTROLLER:METRIC`` (``CONTROLLER:|METRIC|`` for a signed one), every drawn plant's value.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from nseca.report.figures import (
    COLORS as ROLE_COLORS,
)
from nseca.report.figures import (
    FigureFiles,
    controller_color,
    legend_below,
    new_figure,
    paper_hline,
    quantity_label,
    save_figure,
    styled,
)
from nseca.sim.experiments.registry import REGISTRY
from nseca.sim.goals import goal_for

#: Dot colours per controller (the report's one colour per controller).
COLORS = {"paper": ROLE_COLORS["paper"], "improved": ROLE_COLORS["improved"]}


def metric_label(name: str, summary: Mapping[str, Any]) -> str:
    """``name``, or ``|name|`` when the ensemble's statistics are of its magnitude."""
    return f"|{name}|" if summary.get("abs") else name


def plant_values(doc: Mapping[str, Any], metric: str) -> np.ndarray:
    """Every drawn plant's ``metric`` from an ensemble's ``to_dict(members=True)``, as the
    statistics see it (the magnitude of a signed metric); NaN where unmeasured."""
    x = np.array([math.nan if p["metrics"][metric] is None else p["metrics"][metric]
                  for p in doc["plants"]], dtype=float)
    return np.abs(x) if doc["metrics"][metric].get("abs") else x


def _jitter(n: int) -> np.ndarray:
    """Fixed horizontal offsets of ``n`` dots (the same picture on every run)."""
    return np.random.default_rng(0).uniform(-0.16, 0.16, n)


def paper_values(experiment: str) -> dict[str, float]:
    """The paper's reported value of each of ``experiment``'s table rows that has one
    (``Row.paper``); empty for an experiment the registry does not know."""
    try:
        rows = REGISTRY[experiment].rows
    except KeyError:
        return {}
    return {r.metric: float(r.paper) for r in rows if r.paper is not None}


@styled
def plot_ensemble(experiment: str, docs: Mapping[str, Mapping[str, Any]],
                  metrics: Sequence[str], directory: str | Path, stem: str | None = None
                  ) -> FigureFiles:
    """The strip plot of ``experiment`` (module docstring) from ``docs``: controller →
    that controller's ``EnsembleResult.to_dict(members=True)`` for ``experiment``;
    ``metrics``: the panels (headline metrics), in order."""
    stem = stem or f"ensemble_{experiment}"
    controllers = list(docs)
    first = docs[controllers[0]]
    n = int(first["n"])
    ncols = min(3, len(metrics))
    nrows = math.ceil(len(metrics) / ncols)
    fig, axes = new_figure(nrows, ncols, height=0.9 + 2.6 * nrows, squeeze=False)
    data: dict[str, Any] = {"plant": np.arange(n, dtype=float)}
    jitter = _jitter(n)
    paper = paper_values(experiment)
    for k, metric in enumerate(metrics):
        ax = axes[k // ncols][k % ncols]
        s0 = first["metrics"][metric]
        label = metric_label(metric, s0)
        for i, c in enumerate(controllers):
            s = docs[c]["metrics"][metric]
            y = plant_values(docs[c], metric)
            data[f"{c}:{label}"] = y
            ok = np.isfinite(y)
            ax.plot(i + jitter[ok], y[ok], "o", ms=4, alpha=0.6, color=controller_color(c),
                    label=f"drawn plant ({c})")
            if s["nominal"] is not None:
                ax.plot(i, s["nominal"], "D", ms=8, mfc="none", mec="k", mew=1.4,
                        label="nominal plant")
            if s["p95"] is not None:
                ax.hlines(s["p95"], i - 0.3, i + 0.3, color="k", lw=2,
                          label="p95 (nearest rank, bad direction)")
        goal = goal_for(experiment, metric)
        if goal is not None:
            ax.axhline(goal.limit, color=ROLE_COLORS["goal"], ls="--", lw=1.1,
                       label="goal of the improved p95 (issue 13)")
            ax.annotate(goal.label, (1.0, goal.limit), xycoords=("axes fraction", "data"),
                        ha="right", va="bottom", fontsize=7, color=ROLE_COLORS["goal"])
        if metric in paper:
            v = abs(paper[metric]) if s0.get("abs") else paper[metric]
            paper_hline(ax, v, "reported value")
            ax.annotate(f"paper {v:g}", (0.0, v), xycoords=("axes fraction", "data"),
                        ha="left", va="bottom", fontsize=7, color=ROLE_COLORS["paper_value"])
        ticks = [c + (f"\n({docs[c]['metrics'][metric]['unmeasured']} unmeasured)"
                      if docs[c]["metrics"][metric].get("unmeasured") else "")
                 for c in controllers]
        ax.set_xticks(range(len(controllers)), ticks)
        ax.set_xlim(-0.6, len(controllers) - 0.4)
        ax.grid(False, axis="x")
        unit = s0.get("unit", "")
        ax.set_ylabel(quantity_label(label, unit))
    for k in range(len(metrics), nrows * ncols):
        axes[k // ncols][k % ncols].set_visible(False)
    fig.suptitle(f"ensemble: {experiment} over {n} drawn plants (seed {first['seed']}) and "
                 "the nominal plant")
    legend_below(fig, ncol=3)
    drawn = [m for m in metrics if m in paper]
    paper_note = (f" Purple dashed: the paper's reported value ({', '.join(drawn)})."
                  if drawn else " The paper reports none of these metrics.")
    return save_figure(
        fig, directory, stem, data=data,
        caption=f"{experiment}: each headline metric over {n} plants drawn from the "
                "profile's tolerances, both controllers (each plant its own identification): "
                "dots the drawn plants, diamond the nominal plant, bar the nearest-rank p95 "
                "in the metric's bad direction, gold dashed the issue-13 goal of the improved "
                f"controller's p95 where one exists.{paper_note} |x|: a signed metric's "
                "magnitude; \"N unmeasured\" under a controller: plants where the metric "
                "could not be measured (no dot).")
