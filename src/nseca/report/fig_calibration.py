"""The calibration figure of the report (issue 12, docs/twin.md): per calibration target
(the paper's §5.2 results of Fig. 9–12), the paper's value, the calibration fit's own
value, the twin's and the dissipative variant's, with the ``paper`` controller.

Drawn in the report's one style (:mod:`nseca.report.figures`: the paper's value in the
paper-value colour, the ``paper`` controller's runs in its colour, one legend below the
panels) and saved by
:func:`nseca.report.figures.save_figure` (PNG, SVG and the plotted numbers as CSV,
atomically). The report's ``calibration`` stage draws it
(:mod:`nseca.report.calibration_stage`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from nseca.report.figures import (
    COLORS,
    PAPER_LINE,
    FigureFiles,
    declared_label,
    legend_below,
    new_figure,
    quantity_label,
    save_figure,
    styled,
)

#: Colours of the series: paper, calibration fit, twin (the ``paper`` controller's
#: colour), variant.
COLOURS = {"paper": COLORS["paper_value"], "fit": "#4d4d4d", "twin": COLORS["paper"],
           "variant": "#a6761d"}


def _finite(v: float | None) -> bool:
    return v is not None and math.isfinite(v)


@styled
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
    fig, axes = new_figure(rows, cols, height=0.6 + 2.5 * rows, squeeze=False)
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
            ax.axhline(value, **PAPER_LINE)
            ax.annotate(f"≤ {value:g}", (1.0, value), xycoords=("axes fraction", "data"),
                        ha="right", va="bottom", fontsize=7, color=COLORS["paper_value"])
        ax.set_xticks(range(len(cats)))
        ax.set_xticklabels([c[0] for c in cats], fontsize=7, rotation=20, ha="right",
                           rotation_mode="anchor")
        unit = t.get("unit", "")
        ax.set_ylabel(quantity_label(name, unit), fontsize=8)
        where = t.get("figure", "")
        title = declared_label(name) or name
        ax.set_title(f"{where}: {title}" if where else title, fontsize=8)
        ax.tick_params(axis="y", labelsize=7)
        ax.grid(False, axis="x")
        for key, v in (("target", value), ("scale", scale), ("fit", t.get("model")),
                       ("twin", twin.get(name)), (variant, variant_values.get(name))):
            data[f"{name}:{key}"] = [math.nan if v is None else float(v)]
        data[f"{name}:upper"] = [1.0 if upper else 0.0]
    for k in range(n, rows * cols):
        axes[k // cols][k % cols].set_axis_off()
    fig.suptitle("Calibration targets (§5.2, Fig. 9–12), `paper` controller")
    handles: list[tuple[object, str]] = [
        (Patch(color=COLOURS["paper"]), "paper: reported value (error bar ± one scale)"),
        (Line2D([], [], **PAPER_LINE), "paper: upper bound")]
    if has_fit:
        handles.append((Patch(color=COLOURS["fit"]), "calibration fit (profile's record)"))
    handles += [(Patch(color=COLOURS["twin"]), f"twin ({twin_repeats} repeats)"),
                (Patch(color=COLOURS["variant"]), f"{variant} variant ({variant_repeats} "
                                                  "repeats)")]
    legend_below(fig, [h for h, _ in handles], [lab for _, lab in handles], ncol=3)
    fit = ("the calibration fit's own value (dark grey, from the profile's record: the "
           "calibration's setup and repeats), " if has_fit else "")
    caption = (
        "Per calibration target, the `paper` controller: the paper's value (purple bar, "
        "error bar ± one scale = one unit of residual; a purple dashed line where the paper "
        f"gives only an upper bound), {fit}this run's twin (blue, {twin_repeats} staircase "
        f"repeats) and the {variant} variant (brown, {variant_repeats} staircase repeats), "
        "same mechanism, seeds and plant draw. \"no value\": the run gave none (a step that "
        "never reached or never settled).")
    return save_figure(fig, directory, stem, data=data, caption=caption,
                       paper_figure="Fig. 9–12 (calibration targets)")
