"""Issue 15, item 2: figures that read like a paper's.

Every figure the report makes (Fig. 2, the design figures, the calibration figure, each
experiment's figure and the ensemble strip plots) is drawn on results of quick runs and
checked as it is saved (:func:`nseca.report.figures.watch`): no legend covers a plotted
point, every axis is labelled "quantity [unit]", and the paper's reported values are
drawn (labelled "paper: …") where the paper gives them. The checks themselves are tested
on figures made to fail them.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from nseca.report import fig_calibration, fig_design, fig_ensemble, fig_muscle
from nseca.report.experiment_figures import FIGURES, figures_for
from nseca.report.figures import (
    COLORS,
    DPI,
    WIDTH,
    Seen,
    axis_label_problems,
    legend_overlaps,
    legend_right,
    new_figure,
    paper_hline,
    quantity_label,
    style,
    subject,
    watch,
)

#: Quick options of each experiment (fewer periods, frequencies and steps than the report).
QUICK = {"sine": {"periods": 2}, "passive": {"n_steps": 6},
         "bode": {"frequencies": (0.5, 2.0, 8.0), "large_frequencies": (0.5, 2.0)}}

#: What the paper reports, per figure, that the figure must draw (legend text, "paper: …").
PAPER_DRAWN = {
    "friction": ("paper: largest error before", "paper: error after", "paper: fit"),
    "step": ("paper: 20 N reached 0.65 s", "paper: settling", "paper: overshoot 0.166 N"),
    "limits": ("paper: 20 N reached 0.65 s",),
    "sine": ("paper: peak error within ±1.5 N",),
    "contraction": ("paper: ± RMSE 3.3483 N",),
    "fig6_l9_curves": ("paper: stated set",),
    "calibration": ("paper: reported value", "paper: upper bound"),
    "ensemble_step": ("paper: reported value",),
    "ensemble_sine": ("paper: reported value",),
    "ensemble_contraction": ("paper: reported value",),
}


def _ensemble_docs(experiment: str) -> tuple[dict, list[str]]:
    """Stand-in ensemble documents (3 drawn plants, one unmeasured) of both controllers."""
    from nseca.report.ensemble_stage import headline_metrics
    from nseca.sim.experiments.registry import REGISTRY

    metrics = list(headline_metrics(experiment))
    entry = REGISTRY[experiment]
    docs = {}
    for c, scale in (("paper", 1.0), ("improved", 0.7)):
        summaries, plants = {}, [{"metrics": {}} for _ in range(3)]
        for k, m in enumerate(metrics):
            vals = [scale * (1.0 + 0.1 * k + 0.05 * j) for j in range(3)]
            vals[2] = None if k == 0 else vals[2]
            for p, v in zip(plants, vals, strict=True):
                p["metrics"][m] = v
            summaries[m] = {"nominal": vals[0], "p95": max(v for v in vals if v is not None),
                            "unmeasured": int(vals[2] is None),
                            "unit": entry.metric(m).unit, "better": "lower"}
        docs[c] = {"n": 3, "seed": 0, "metrics": summaries, "plants": plants}
    return docs, metrics


@pytest.fixture(scope="module")
def seen(tmp_path_factory) -> dict[str, Seen]:
    """Every figure the report makes, drawn on quick runs, as saved (stem → Seen)."""
    from nseca.design import DesignBounds, l9_test, optimize_design, size_tradeoff
    from nseca.muscle import get_muscle
    from nseca.sim.experiments import run_experiment
    from nseca.sim.experiments.setup import ExperimentSetup

    out = tmp_path_factory.mktemp("figs")
    bic = get_muscle("BIClong")
    setup = ExperimentSetup()
    with watch() as saved, subject("BIClong at force scale 1 · mechanism k = 1834.42 N/m, "
                                   "a = 0.05 m, b = 0.0452307 m, c = 0.01 m"):
        fig_muscle.save_force_composition(bic, out)
        l9 = l9_test(bic)
        fig_design.plot_l9(l9, out, muscle=bic)
        d = optimize_design(bic, bounds=DesignBounds.table1())
        fig_design.plot_design(d, bic, out)
        fig_design.plot_tradeoff(size_tradeoff(bic, sizes=(0.02, 0.05), fit_range=d.fit_range),
                                 out)
        for entry in FIGURES:
            kw = QUICK.get(entry.name, {})
            res = (run_experiment(entry.name, setup, "paper", **kw) if entry.controlled
                   else run_experiment(entry.name, setup, **kw))
            figures_for(res, out, entry.name)
        targets = [
            {"name": "friction.max_error_before_n", "target": 4.4629, "kind": "equal",
             "scale": 0.5, "model": 4.6, "unit": "N", "figure": "Fig. 9"},
            {"name": "step.first_reach_s", "target": 0.65, "kind": "equal", "scale": 0.05,
             "model": 0.7, "unit": "s", "figure": "Fig. 11"},
            {"name": "sine.peak_error_n", "target": 1.5, "kind": "upper", "scale": 0.1,
             "model": None, "unit": "N", "figure": "Fig. 12"}]
        fig_calibration.plot_calibration(
            targets, {"friction.max_error_before_n": 4.5, "step.first_reach_s": math.nan,
                      "sine.peak_error_n": 1.2},
            {"friction.max_error_before_n": 5.6, "sine.peak_error_n": 1.7}, out)
        from nseca.report.ensemble_stage import EXPERIMENTS

        for name in EXPERIMENTS:
            docs, metrics = _ensemble_docs(name)
            fig_ensemble.plot_ensemble(name, docs, metrics, out)
    return {s.files.stem: s for s in saved}


def test_every_report_figure_is_checked(seen):
    from nseca.report.ensemble_stage import EXPERIMENTS

    want = {"fig2_force_composition", "fig6_l9_curves", "fig13_passive_design",
            "design_tradeoff", "calibration", *(e.name for e in FIGURES),
            *(f"ensemble_{n}" for n in EXPERIMENTS)}
    assert want <= set(seen)


def test_no_legend_covers_the_data_and_every_axis_has_a_unit(seen):
    problems = {stem: s.problems for stem, s in seen.items() if s.problems}
    assert problems == {}


@pytest.mark.parametrize("stem", sorted(PAPER_DRAWN))
def test_the_papers_values_are_drawn_where_the_paper_gives_them(seen, stem):
    texts = seen[stem].legend_texts
    for want in PAPER_DRAWN[stem]:
        assert any(t.startswith(want) for t in texts), (stem, want, texts)


def test_captions_say_what_is_drawn(seen):
    f6 = seen["fig6_l9_curves"]
    assert "x: the hard stop" in f6.files.caption
    assert "hard stop (end of the stroke)" in f6.legend_texts  # the x markers are drawn
    for stem, s in seen.items():
        drawn = any(t.startswith("paper:") for t in s.legend_texts)
        assert drawn == (stem in PAPER_DRAWN), stem
        if not drawn and not stem.startswith("ensemble_"):
            # a figure with no paper value says so, or the paper has no number there
            assert "paper" not in s.files.caption or "no" in s.files.caption, stem


def test_every_png_is_the_pages_width(seen):
    from PIL import Image

    for stem, s in seen.items():
        w, _ = Image.open(s.files.files["png"]).size
        assert 0.85 * WIDTH * DPI <= w <= 1100, (stem, w)


# --- the checks fail where they should ---------------------------------------------------

def _line_figure(inside: bool):
    with style():
        fig, ax = new_figure()
        x = np.linspace(0.0, 10.0, 50)
        ax.plot(x, x, label="data")
        ax.plot([0.0, 10.0], [9.0, 9.0], label="straight")
        ax.set_xlabel("time [s]")
        ax.set_ylabel("force")
        if inside:
            ax.legend(loc="center")
        else:
            legend_right(ax)
        return fig


def test_the_overlap_check_finds_a_legend_over_the_data():
    assert legend_overlaps(_line_figure(inside=True))
    assert legend_overlaps(_line_figure(inside=False)) == []


def test_the_overlap_check_sees_the_subject_line_under_a_legend():
    with style():
        fig, ax = new_figure()
        ax.plot([0.0, 1.0], [0.0, 1.0], label="data")
        leg = fig.legend(loc="lower center")
        fig.text(0.5, 0.01, "BIClong · mechanism k = 1834 N/m", ha="center", va="bottom")
    assert leg is not None and any("figure text" in p for p in legend_overlaps(fig))


def test_the_overlap_check_sees_a_long_straight_segment():
    with style():
        fig, ax = new_figure()
        ax.plot([0.0, 10.0], [5.0, 5.0], label="two points only")  # ends far from the box
        ax.set_xlim(0, 10)
        ax.set_ylim(0, 10)
        ax.legend(loc="center")
    assert legend_overlaps(fig)


def test_the_label_check_wants_a_unit():
    problems = axis_label_problems(_line_figure(inside=False))
    assert len(problems) == 1 and "'force' has no unit" in problems[0]


def test_style_helpers():
    # a registered experiment's metric: its declared label; any other key made readable
    assert quantity_label("step.settling_time_s", "s") == "Settling time (2 % band) [s]"
    assert quantity_label("foo.settling_time_s", "s") == "settling time [s]"
    assert quantity_label("|steady_state_error_n|", "N") == "|steady state error| [N]"
    assert quantity_label("settling_over_bound", "") == "settling over bound [-]"
    with style():
        fig, ax = new_figure()
        line = paper_hline(ax, 1.5, "peak error within ±1.5 N")
    assert line.get_label().startswith("paper: ") and line.get_color() == COLORS["paper_value"]
    assert fig.get_size_inches()[0] == WIDTH


def test_figures_write_their_csv_beside_them(seen):
    for stem, s in seen.items():
        assert Path(s.files.files["csv"]).stat().st_size > 10, stem
