"""The calibration figure of the report (issue 12, docs/twin.md): per calibration target
(the paper's §5.2 results of Fig. 9–12), the paper's value, the calibration fit's own
value, the twin's and the dissipative variant's, with the ``paper`` controller.

Drawn like :mod:`nseca.report.fig_control` (matplotlib, Agg) and saved by
:func:`nseca.report.figures.save_figure` (PNG, SVG and the plotted numbers as CSV,
atomically). The report's ``calibration`` stage draws it
(:mod:`nseca.report.calibration_stage`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from nseca.report.figures import FigureFiles, save_figure  # selects the Agg backend

import matplotlib.pyplot as plt  # isort: skip

#: Colours of the series: paper, calibration fit, twin, variant.
COLOURS = {"paper": "0.55", "fit": "C2", "twin": "C0", "variant": "C3"}


def _finite(v: float | None) -> bool:
    return v is not None and math.isfinite(v)


def plot_calibration(targets: Sequence[Mapping[str, Any]], twin: Mapping[str, float],
                     variant_values: Mapping[str, float], directory: str | Path,
                     stem: str = "calibration", *, twin_repeats: int = 10,
                     variant_repeats: int = 3, variant: str = "dissipative") -> FigureFiles:
    """Fig. 9–12's calibration targets, one small panel per target with its unit.

    ``targets``: dicts with ``name`` (``experiment.metric``), ``target`` (the paper's
    value), ``kind`` (``"equal"``, or ``"upper"``: the paper gives a bound, drawn as a
    dashed line), ``scale`` (one unit of residual, the paper bar's error bar) and
    ``model`` (the calibration record's value, None without a record), ``unit`` and
    ``figure`` (the paper figure the target comes from, e.g. ``"Fig. 11"``). ``twin`` and
    ``variant_values``: ``{experiment.metric: value}`` of the ``paper`` controller on the
    twin and on the variant (a missing or NaN value, e.g. a step that never settles, is
    drawn as "no value")."""
    n = len(targets)
    cols = min(4, max(1, n))
    rows = max(1, math.ceil(n / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(3.1 * cols, 2.9 * rows), squeeze=False)
    has_fit = any(_finite(t.get("model")) for t in targets)
    data: dict[str, list[float]] = {}
    for k, t in enumerate(targets):
        ax = axes[k // cols][k % cols]
        name = t["name"]
        value, scale = t.get("target"), t.get("scale")
        upper = t.get("kind") == "upper"
        cats: list[tuple[str, float | None, str]] = []
        if not upper:
            cats.append(("paper", value, COLOURS["paper"]))
        if has_fit:
            cats.append(("fit", t.get("model"), COLOURS["fit"]))
        cats += [("twin", twin.get(name), COLOURS["twin"]),
                 (variant, variant_values.get(name), COLOURS["variant"])]
        for j, (label, v, colour) in enumerate(cats):
            if _finite(v):
                err = scale if label == "paper" and _finite(scale) else None
                ax.bar(j, v, color=colour, yerr=err, capsize=4 if err else 0, width=0.7)
            else:
                ax.text(j, 0.0, "no value", rotation=90, ha="center", va="bottom",
                        fontsize=7, color=colour)
        if upper and _finite(value):
            ax.axhline(value, color="k", ls="--", lw=1.2,
                       label=f"paper: ≤ {value:g}")
            ax.legend(fontsize=7, loc="upper left")
        ax.set_xticks(range(len(cats)))
        ax.set_xticklabels([c[0] for c in cats], fontsize=7)
        unit = t.get("unit", "")
        ax.set_ylabel(f"[{unit}]" if unit else "value", fontsize=8)
        where = t.get("figure", "")
        ax.set_title(f"{where}: {name}" if where else name, fontsize=8)
        ax.tick_params(axis="y", labelsize=7)
        for key, v in (("target", value), ("scale", scale), ("fit", t.get("model")),
                       ("twin", twin.get(name)), (variant, variant_values.get(name))):
            data[f"{name}:{key}"] = [math.nan if v is None else float(v)]
        data[f"{name}:upper"] = [1.0 if upper else 0.0]
    for k in range(n, rows * cols):
        axes[k // cols][k % cols].set_axis_off()
    fig.suptitle("Calibration targets (§5.2, Fig. 9–12), `paper` controller", fontsize=10)
    fig.tight_layout()
    fit = ("the calibration fit's own value (green, from the profile's record: the "
           "calibration's setup and repeats), " if has_fit else "")
    caption = (
        "Per calibration target, the `paper` controller: the paper's value (grey bar, "
        "error bar ± one scale = one unit of residual; a dashed black line where the paper "
        f"gives only an upper bound), {fit}this run's twin (blue, {twin_repeats} staircase "
        f"repeats) and the {variant} variant (red, {variant_repeats} staircase repeats), "
        "same mechanism, seeds and plant draw. \"no value\": the run gave none (a step that "
        "never reached or never settled).")
    return save_figure(fig, directory, stem, data=data, caption=caption,
                       paper_figure="Fig. 9–12 (calibration targets)")
