"""index.html's builder on constructed stage results (no simulation): the at-a-glance
table above the fold, one section per stage with its key numbers, each note once, no raw
key in the visible text, and the page in headless Chromium at two window sizes."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from PIL import Image

from browser import artifacts_dir, dump_dom, page_facts, screenshot, visible_text
from nseca.cli.reproduce_cmd import format_table
from nseca.report.figures import FigureFiles
from nseca.report.html import build_index, humanize
from nseca.report.pipeline import KeyNumber, KeyTable, StageResult
from nseca.report.stages import (
    HEADLINE,
    STAGES,
    design_key_numbers,
    experiment_key_numbers,
    headline_rows,
    paper_table,
)
from nseca.sim.experiments.registry import REGISTRY
from nseca.sim.experiments.spec import Metric, default_label

#: A raw metric key (``max_error_before_n``), never in the visible text.
RAW_KEY = re.compile(r"[a-z]+_[a-z_]+_(n|s|pct|hz)\b")
SUBJECT = "BIClong at force scale 1 · mechanism k = 1834 N/m, a = 0.05 m, b = 0.045 m"
SHARED = "paper step: 20 N reached 0.65 s after the command; the bound is 0.481 s here"


def _figure(tmp_path: Path, stem: str) -> FigureFiles:
    png = tmp_path / "figures" / f"{stem}.png"
    png.parent.mkdir(exist_ok=True)
    Image.new("RGB", (1400, 500), (200, 220, 240)).save(png)  # wider than the page
    return FigureFiles(stem, f"{stem}: peak_error_smoothed_n beside the raw record",
                       "Fig. 11", {"png": png})


def _run(entry_name: str, values: dict[str, float]) -> dict[str, dict]:
    return {c: {**values, "subject": SUBJECT} for c in ("paper", "improved")}


def _results(tmp_path: Path) -> list[StageResult]:
    """muscle failed, design and step ok, ensemble skipped: every kind of section."""
    stage = {s.name: s for s in STAGES}
    step = REGISTRY["step"]
    docs = _run("step", {m.name: 0.5 for m in step.metrics})
    table_rows = [{"experiment": "step", "metric": r.metric, "unit": step.metric(r.metric).unit,
                   "paper_reported": r.paper, "bound": 0.48, "bound_name": "min step time",
                   "paper": 0.6, "improved": 0.5, "paper_ratio_to_bound": None,
                   "improved_ratio_to_bound": None} for r in step.rows]
    design_metrics = {"muscle": "BIClong", "force_scale": 1.0, "fit_range_m": [0.0, 0.0329],
                      "l9_best_group": 5, "l9_best_rmse_n": 3.35, "group7_rmse_n": 6.84,
                      "improvement_vs_best_l9": 3.2,
                      "optimized": {"k": 1834.4, "a": 0.05, "b": 0.0452, "c": 0.01,
                                    "rmse": 1.03}}
    return [
        StageResult("muscle", stage["muscle"].title, stage["muscle"].paper_ref, "failed",
                    0.1, error="RuntimeError: no muscle today",
                    notes=["Traceback (most recent call last):\n  RuntimeError"],
                    paper_summary=stage["muscle"].paper_summary),
        StageResult("design", stage["design"].title, stage["design"].paper_ref, "ok", 0.2,
                    design_metrics, [], ["Best L9 group: 5.", SHARED],
                    paper_summary=stage["design"].paper_summary,
                    key_numbers=design_key_numbers(design_metrics)),
        StageResult("step", step.title, step.paper.ref, "ok", 0.3,
                    {**docs, "table_rows": table_rows}, [_figure(tmp_path, "step_paper")],
                    [SUBJECT, SHARED, "step, paper: settling_time_s 0.6 s"],
                    paper_summary=step.paper.summary,
                    key_numbers=experiment_key_numbers(step, docs)),
        StageResult("ensemble", stage["ensemble"].title, stage["ensemble"].paper_ref,
                    "skipped", 0.0, notes=["skipped: --ensemble 0 (no drawn plants)"],
                    paper_summary=stage["ensemble"].paper_summary),
    ]


@pytest.fixture
def page(tmp_path: Path) -> tuple[Path, str, list[StageResult]]:
    results = _results(tmp_path)
    text = build_index(results, paper_table(results), tmp_path, title="nseca — test",
                       header_notes=["Every number below was computed by this run."])
    path = tmp_path / "index.html"
    path.write_text(text)
    return path, text, results


def test_metric_labels_default_from_the_key():
    assert default_label("max_error_before_n") == "Max error before"
    assert default_label("velocity_rmse_m_s") == "Velocity rmse"
    assert default_label("u") == "U"
    assert Metric("rise_time_s", "s", "…").label == "Rise time"
    assert Metric("rise_time_s", "s", "…", label="Rise 10 → 90 %").label == "Rise 10 → 90 %"
    # every experiment has the paper's summary; no label is a raw key
    for e in REGISTRY:
        assert e.paper.summary, e.name
        for m in e.metrics:
            assert m.label and not RAW_KEY.search(m.label) and "_" not in m.label[:3], m
    for stage in STAGES:
        assert stage.paper_summary, stage.name


def test_every_stage_gets_a_section_and_every_ok_one_its_key_numbers(page):
    _, text, results = page
    sections = re.findall(r"<section class='stage' id='([^']+)'>(.*?)</section>", text, re.S)
    assert [name for name, _ in sections] == [r.name for r in results]
    body = dict(sections)
    for r in results:
        assert "What the paper did and found" in body[r.name]
        assert r.paper_summary[:40] in body[r.name]
        assert ("class='key-numbers'" in body[r.name]) == (r.status == "ok"), r.name
    assert "Stage failed: RuntimeError: no muscle today" in body["muscle"]
    assert "<details><summary>Traceback" in body["muscle"]  # not in the visible text
    assert "Skipped: skipped: --ensemble 0" in body["ensemble"]
    assert "id='metrics-step'" in body["step"] and "id='metrics-design'" in body["design"]
    assert "<details><summary>All metrics" in body["step"]


def test_each_note_once_and_the_subject_at_the_top(page):
    _, text, _ = page
    first, _, rest = text.partition("<section")
    assert text.count(html_escape(SHARED)) == 1  # in the design section, not again in step
    assert html_escape(SHARED) in rest.split("<section")[1]  # design's section
    assert SUBJECT not in visible_text(rest)  # said by the run sentence at the top
    assert "k = 1834 N/m" in first


def test_the_glance_table_has_the_headline_rows_with_labels(page):
    _, text, results = page
    rows = headline_rows(paper_table(results))
    assert [(r["stage"], r["metric"]) for r in rows] == [
        k for k in HEADLINE if k[0] in ("design", "step")]
    glance = text.split("<div id='glance'>", 1)[1].split("</div>", 1)[0]
    assert "Design: passive-curve RMSE, best L9 group" in glance
    assert "mechanism alone, no controller" in glance  # the design row is not a controller's
    assert "Step: settling time (2 % band)" in glance and "href='#step'" in glance
    assert "—: no value" in glance and "ctl: controller" in glance
    assert "≤ 1.2 ?" in glance  # a goal no ensemble assessed


def test_no_raw_key_in_the_visible_text(page):
    _, text, _ = page
    visible = visible_text(text)
    assert not RAW_KEY.search(visible), RAW_KEY.search(visible)
    assert "peak error, smoothed" in visible  # the caption's key, by its label
    assert "settling time (2 % band) 0.6 s" in visible  # and the note's
    assert humanize("friction.max_error_before_n: 4.4 N") == (
        "friction: max error before compensation: 4.4 N")


def test_key_numbers_check_their_columns():
    with pytest.raises(ValueError, match="2 values for 1 columns"):
        KeyTable(("nseca",), (KeyNumber("x", (1.0, 2.0)),))


def test_the_terminal_table_fits_100_columns_with_labels(page):
    _, _, results = page
    for table in (paper_table(results), paper_table([])):
        lines = format_table(table).splitlines()
        assert max(len(line) for line in lines) <= 100
        assert not any(RAW_KEY.search(line) for line in lines)
        assert "—: no value" in " ".join(lines)


@pytest.mark.parametrize("size", ["1280,1000", "900,1000"])
def test_the_page_in_chromium(page, size, tmp_path):
    path, _, results = page
    facts = page_facts(path, size)
    assert facts["images-total"] == facts["images-loaded"] == "1"
    assert facts["overflow"] == "0", facts["overflow-what"]
    assert facts["sections"] == str(len(results))
    assert facts["sections-with-keys"] == str(sum(r.status == "ok" for r in results))
    assert 0 < int(facts["glance-bottom"]) <= 1000
    shot = artifacts_dir(tmp_path) / f"test_report_html_{size.replace(',', 'x')}.png"
    screenshot(path, shot, size)
    print(f"screenshot: {shot}")
    assert shot.stat().st_size > 5_000
    assert "Design: passive-curve RMSE" in dump_dom(path, size)


def html_escape(text: str) -> str:
    import html

    return html.escape(text)
