"""``nseca reproduce`` end to end: the report folder, summary.json, and the page in Chromium."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from browser import artifacts_dir, dump_dom, page_facts, screenshot, visible_text
from nseca.cli import main
from nseca.cli.reproduce_cmd import format_table
from nseca.errors import ParameterError
from nseca.report.pipeline import Context, Stage, StageOutput, run_stages
from nseca.report.reproduce import reproduce
from nseca.report.stages import STAGES


@pytest.fixture(scope="module")
def report(tmp_path_factory) -> tuple[Path, dict]:
    out = tmp_path_factory.mktemp("rep") / "nseca-report"
    # the ensemble stage has tests of its own (tests/test_report_ensemble.py)
    code = main(["reproduce", "--out", str(out), "--ensemble", "0"])
    summary = json.loads((out / "summary.json").read_text())
    return out, {"code": code, **summary}


def test_every_stage_runs_and_is_summarized(report):
    out, summary = report
    assert summary["failed_stages"] == []
    assert summary["code"] == 0
    assert list(summary["stages"]) == [s.name for s in STAGES]
    for name, st in summary["stages"].items():
        assert st["status"] == ("skipped" if name == "ensemble" else "ok")
        for fig in st["figures"]:
            for ext in ("png", "svg", "csv"):
                path = out / fig["files"][ext]
                assert path.is_file() and path.stat().st_size > 100, path
            assert fig["caption"]


def test_the_report_links_the_datasheet_of_its_design(report):
    out, summary = report
    links = {link["label"]: link["path"] for link in summary["stages"]["datasheet"]["links"]}
    html_path, pdf_path = out / links["Datasheet (HTML)"], out / links["Datasheet (PDF)"]
    assert html_path.is_file() and pdf_path.read_bytes().startswith(b"%PDF")
    index = (out / "index.html").read_text(encoding="utf-8")
    assert "href='datasheet/datasheet.html'" in index
    # the datasheet is of the design the experiments ran on
    design = (out / "data" / "design_optimized.toml").read_text(encoding="utf-8")
    sheet = html_path.read_text(encoding="utf-8")
    k = float(next(line for line in design.splitlines() if line.startswith("k ")).split("=")[1])
    assert f"{k:.4g}" in sheet or f"{k:.0f}" in sheet


def test_paper_table_has_numbers(report):
    _, summary = report
    rows = summary["paper_table"]
    assert rows
    for row in rows:
        # every row has at least one number computed by this run (limits rows: the bound)
        assert any(row[k] is not None for k in ("nseca_paper", "nseca_improved", "bound")), row


def test_report_renders_in_chromium(report):
    out, summary = report
    dom = dump_dom(out / "index.html")
    n_fig = sum(len(s["figures"]) for s in summary["stages"].values())
    assert f'data-images-total="{n_fig}"' in dom
    assert f'data-images-loaded="{n_fig}"' in dom
    assert 'id="paper-table"' in dom and 'id="stages"' in dom
    for name, st in summary["stages"].items():
        if st["status"] == "ok":
            assert f'id="metrics-{name}"' in dom
    shot = screenshot(out / "index.html", out / "screenshot.png")
    assert shot.stat().st_size > 10_000


#: A raw metric key (``max_error_before_n``), never in the visible text.
RAW_KEY = re.compile(r"[a-z]+_[a-z_]+_(n|s|pct|hz)\b")


@pytest.mark.parametrize("size", ["1280,1000", "900,1000"])
def test_the_front_page_answers_on_one_screen(report, size, tmp_path):
    # issue 15: every image loads, nothing is wider than the window, every stage has its
    # section and every ok one its key numbers, the at-a-glance table above the fold
    out, summary = report
    facts = page_facts(out / "index.html", size)
    n_fig = sum(len(s["figures"]) for s in summary["stages"].values())
    assert facts["images-total"] == facts["images-loaded"] == str(n_fig)
    assert facts["overflow"] == "0", facts["overflow-what"]
    assert facts["sections"] == str(len(summary["stages"]))
    ok = [n for n, st in summary["stages"].items() if st["status"] == "ok"]
    assert facts["sections-with-keys"] == str(len(ok))
    assert 0 < int(facts["glance-bottom"]) <= 1000, facts["glance-bottom"]
    shot = artifacts_dir(tmp_path) / f"reproduce_index_{size.replace(',', 'x')}.png"
    screenshot(out / "index.html", shot, size)
    print(f"screenshot of the first screen: {shot}")
    assert shot.stat().st_size > 10_000


def test_no_raw_key_in_the_visible_page(report):
    out, summary = report
    dom = dump_dom(out / "index.html")
    visible = visible_text(dom)
    raw = RAW_KEY.search(visible)
    assert raw is None, visible[max(0, raw.start() - 200):raw.end() + 200]
    # each note once: the paper-step note of the limits only in the limits section
    sections = dict(re.findall(r'<section class="stage" id="([^"]+)">(.*?)</section>', dom,
                               re.S))
    assert set(sections) == set(summary["stages"])
    paper_step = [n for n, body in sections.items()
                  if "paper step: 20 N reached" in visible_text(body)]
    assert paper_step == ["limits"]
    for name, body in sections.items():
        assert 'class="key-numbers"' in body or summary["stages"][name]["status"] != "ok"


def test_the_terminal_table_fits_100_columns(report):
    _, summary = report
    text = format_table(summary["paper_table"], seed=0)
    lines = text.splitlines()
    assert max(len(line) for line in lines) <= 100
    assert not any(RAW_KEY.search(line) for line in lines)
    assert any(line.startswith("Step: settling time (2 % band)") for line in lines)
    assert "—: no value" in " ".join(lines)


def test_failed_stage_is_reported_and_others_still_run(tmp_path):
    def boom(ctx: Context, out: Path) -> StageOutput:
        raise RuntimeError("sensor cable cut")

    def fine(ctx: Context, out: Path) -> StageOutput:
        return StageOutput({"x": 1.0})

    stages = [Stage("a", "A", "§0", boom), Stage("b", "B", "§0", fine)]
    res = run_stages(stages, Context(), tmp_path)
    assert [r.status for r in res] == ["failed", "ok"]
    assert "sensor cable cut" in res[0].error
    result = reproduce(tmp_path / "rep", stages=stages)
    summary = json.loads((tmp_path / "rep" / "summary.json").read_text())
    assert summary["failed_stages"] == ["a"] == result.failed
    assert "sensor cable cut" in (tmp_path / "rep" / "index.html").read_text()


def test_a_failed_run_never_replaces_a_report(tmp_path):
    target = tmp_path / "rep"
    ok = reproduce(target, stages=[Stage("b", "B", "§0", lambda c, o: StageOutput({"x": 1.0}))])
    assert ok.out == target and ok.kept_beside is None
    before = {p.name: p.read_bytes() for p in target.iterdir()}

    def boom(ctx: Context, out: Path) -> StageOutput:
        raise RuntimeError("sensor cable cut")

    bad = reproduce(target, stages=[Stage("a", "A", "§0", boom)])
    assert bad.failed == ["a"] and bad.kept_beside == target
    assert {p.name: p.read_bytes() for p in target.iterdir()} == before
    assert bad.out.parent == tmp_path and bad.out.name.startswith("rep.failed-")
    summary = json.loads((bad.out / "summary.json").read_text())
    assert summary["out"] == str(bad.out) and summary["failed_stages"] == ["a"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rep", bad.out.name]


def test_interrupted_run_leaves_previous_report(tmp_path):
    target = tmp_path / "rep"
    reproduce(target, stages=[Stage("b", "B", "§0", lambda c, o: StageOutput({"x": 1.0}))])
    before = (target / "summary.json").read_text()

    def interrupt(ctx: Context, out: Path) -> StageOutput:
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        reproduce(target, stages=[Stage("k", "K", "§0", interrupt)])
    assert (target / "summary.json").read_text() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rep"]


def test_two_workers_split_the_stages_and_keep_every_one():
    from nseca.report.reproduce import SECOND_LANE, _lanes

    names = [s.name for s in STAGES]
    first, second = _lanes(names, 2)
    assert sorted(first + second) == sorted(names)
    assert set(second) == set(SECOND_LANE) & set(names)
    assert first == [n for n in names if n not in SECOND_LANE]  # order kept
    assert _lanes(names, 1) == [names]
    with pytest.raises(ParameterError, match="workers"):
        reproduce("unused", workers=0)


def test_physical_limits_are_computed_once_per_run(tmp_path, monkeypatch):
    # every experiment stage reports its ratio to the limits: they come from ctx.shared,
    # computed by the first stage that needs them, not again by each stage
    import nseca.sim.experiments.limits as limits_mod
    from nseca.report.stages import _experiment
    from nseca.sim.experiments import REGISTRY

    calls = []
    real = limits_mod.run_limits

    def counting(setup):
        calls.append(setup)
        return real(setup)

    monkeypatch.setattr(limits_mod, "run_limits", counting)
    ctx = Context()
    for _ in range(3):
        out = _experiment(REGISTRY["limits"])(ctx, tmp_path)
        assert out.metrics["limits"]["min_step_time_s"] > 0
    assert len(calls) == 1
