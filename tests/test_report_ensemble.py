"""The report's ``ensemble`` stage (issue 13): ensemble.json, the strip plots and the front
table's nominal and p95 columns, on a tiny ensemble (2 drawn plants).

The experiment stages are stand-ins here (their declared table rows with made-up values:
the full stages run in tests/test_report_reproduce.py); the ensemble stage is the real one
on the report's setup.
"""

from __future__ import annotations

import csv
import json
import math
import re
from pathlib import Path

import pytest

from browser import dump_dom
from nseca.cli import main
from nseca.cli.reproduce_cmd import _print_table
from nseca.report.ensemble_stage import EXPERIMENTS, headline_metrics
from nseca.report.pipeline import Context, Stage, StageOutput
from nseca.report.reproduce import reproduce
from nseca.report.stages import ENSEMBLE_KEYS, STAGES, paper_table
from nseca.sim.experiments.registry import REGISTRY
from nseca.sim.goals import GOALS, Goal, goal_for

ENSEMBLE = next(s for s in STAGES if s.name == "ensemble")
N = 2
#: A raw metric key (``max_error_before_n``), never in the visible text.
RAW_KEY = r"[a-z]+_[a-z_]+_(n|s|pct|hz)\b"


def _stand_in(name: str) -> Stage:
    """A stage with ``name``'s declared table rows and made-up values."""
    entry = REGISTRY[name]

    def run(ctx: Context, out: Path) -> StageOutput:
        rows = [{"experiment": name, "metric": r.metric, "unit": entry.metric(r.metric).unit,
                 "paper_reported": r.paper, "paper": 1.0 + k, "improved": 0.5 + k,
                 "bound": None} for k, r in enumerate(entry.rows)]
        return StageOutput({"table_rows": rows})

    return Stage(name, entry.title, entry.paper.ref, run)


STAND_INS = [_stand_in(n) for n in ("limits", *EXPERIMENTS)]


@pytest.fixture(scope="module")
def report(tmp_path_factory) -> tuple[Path, dict, dict]:
    out = tmp_path_factory.mktemp("ens") / "rep"
    result = reproduce(out, stages=[*STAND_INS, ENSEMBLE], ensemble=N, seed=0, workers=1)
    summary = json.loads((out / "summary.json").read_text())
    ens = json.loads((out / "ensemble.json").read_text())
    return out, summary, ens | {"_table": result.table}


def test_the_stage_writes_ensemble_json_and_the_strip_plots(report):
    out, summary, ens = report
    st = summary["stages"]["ensemble"]
    assert summary["failed_stages"] == [] and st["status"] == "ok"
    assert ens["n"] == N and ens["seed"] == 0 and tuple(ens["experiments"]) == EXPERIMENTS
    assert set(ens["controllers"]) == {"paper", "improved"}
    for c, docs in ens["controllers"].items():
        assert set(docs) == set(EXPERIMENTS)
        for name, d in docs.items():
            assert d["controller"] == c and d["n"] == N and len(d["plants"]) == N
            assert set(headline_metrics(name)) <= set(d["metrics"])
    # one call per controller: the plants are the same draws for both
    seeds = {c: [p["plant_seed"] for p in d["step"]["plants"]]
             for c, d in ens["controllers"].items()}
    assert seeds["paper"] == seeds["improved"]
    assert [f["stem"] for f in st["figures"]] == [f"ensemble_{n}" for n in EXPERIMENTS]
    for fig in st["figures"]:
        for ext in ("png", "svg", "csv"):
            path = out / fig["files"][ext]
            assert path.is_file() and path.stat().st_size > 100, path
    dom = dump_dom(out / "index.html")
    n_fig = sum(len(s["figures"]) for s in summary["stages"].values())
    assert f'data-images-loaded="{n_fig}"' in dom and f"p95 of {N} drawn" in dom


def test_table_rows_carry_the_ensembles_nominal_and_p95(report):
    _, summary, ens = report
    table = summary["paper_table"]
    assert table == json.loads(json.dumps(ens["_table"]))  # summary.json holds the table
    seen = set()
    for row in table:
        assert set(ENSEMBLE_KEYS) <= set(row)
        exp, _, metric = row["quantity"].partition(": ")
        if exp not in EXPERIMENTS or metric not in headline_metrics(exp):
            assert row["paper_p95"] is None and row["improved_p95"] is None, row
            continue
        seen.add((exp, metric))
        for c in ("paper", "improved"):
            s = ens["controllers"][c][exp]["metrics"][metric]
            assert row[f"{c}_nominal"] == s["nominal"] and row[f"{c}_p95"] == s["p95"]
            assert row[f"{c}_unmeasured"] == s["unmeasured"]
            assert row["abs"] == bool(s.get("abs"))
        goal = goal_for(exp, metric)
        if goal is None:
            assert row["goal"] is None and row["goal_met"] is None
        else:
            assert row["goal"] == goal.limit
            assert row["goal_met"] == goal.met(row["improved_p95"], row["improved_unmeasured"])
            # a goal's metric is measured on these plants: not a None passing as equal
            assert row["improved_nominal"] is not None and row["improved_p95"] is not None
    assert seen == {(e, m) for e in EXPERIMENTS for m in headline_metrics(e)}
    assert set(GOALS) <= seen  # every goal has its row (step's goal metrics included)
    by = {r["quantity"]: r for r in table}
    assert by["step: steady_state_error_n"]["abs"]  # signed: nominal and p95 of |x|


def test_the_strip_plot_csv_holds_every_plants_value(report):
    out, summary, ens = report
    figs = {f["stem"]: f for f in summary["stages"]["ensemble"]["figures"]}
    for name in EXPERIMENTS:
        text = (out / figs[f"ensemble_{name}"]["files"]["csv"]).read_text().splitlines()
        rows = list(csv.DictReader(line for line in text if not line.startswith("#")))
        assert [float(r["plant"]) for r in rows] == list(range(N))
        for c in ("paper", "improved"):
            d = ens["controllers"][c][name]
            for metric in headline_metrics(name):
                absolute = d["metrics"][metric].get("abs", False)
                col = f"{c}:|{metric}|" if absolute else f"{c}:{metric}"
                want = [math.nan if p["metrics"][metric] is None
                        else abs(p["metrics"][metric]) if absolute else p["metrics"][metric]
                        for p in d["plants"]]
                got = [float(r[col]) for r in rows]
                assert got == pytest.approx(want, nan_ok=True), (name, col)


def test_ensemble_0_skips_the_stage_and_leaves_the_table_as_before(tmp_path):
    with_stage = reproduce(tmp_path / "a", stages=[*STAND_INS, ENSEMBLE], ensemble=0)
    without = reproduce(tmp_path / "b", stages=STAND_INS, ensemble=0)
    st = with_stage.stages[-1]
    assert st.name == "ensemble" and st.status == "skipped" and "--ensemble 0" in st.notes[0]
    assert with_stage.failed == [] and not (tmp_path / "a" / "ensemble.json").exists()
    assert with_stage.table == without.table
    assert not any(k in r for r in with_stage.table for k in ENSEMBLE_KEYS)
    assert "skipped" in (tmp_path / "a" / "index.html").read_text()


def test_the_terminal_table_fits_100_columns(report, capsys):
    _, summary, ens = report
    _print_table(ens["_table"], seed=0)
    text = capsys.readouterr().out
    lines = text.splitlines()
    assert max(len(line) for line in lines) <= 100
    head = lines[0].split()
    assert head[:2] == ["quantity", "paper"] and "I p95" in lines[0] and "goal" in head
    assert "—: no value" in " ".join(lines)  # the legend explains it
    # the headline rows by their human labels, no raw key
    row = next(line for line in lines if line.startswith("Step: settling time ÷ min step"))
    p95 = summary["paper_table"]
    want = next(r for r in p95 if r["quantity"] == "step: settling_over_bound")
    assert f"{want['improved_p95']:.4g}" in row and ("✓" in row or "✗" in row)
    assert not any(re.search(RAW_KEY, line) for line in lines)
    # without the ensemble: one column per controller, still within 100 columns
    _print_table(paper_table([]))
    text = capsys.readouterr().out
    assert text.startswith("quantity") and max(map(len, text.splitlines())) <= 100


def test_goals_are_issue_13s():
    want = {("step", "settling_over_bound"): 1.2, ("step", "overshoot_pct_of_step"): 1.0,
            ("step", "steady_state_error_pct"): 0.5, ("sine", "peak_error_n"): 0.5,
            ("contraction", "rmse_n"): 1.0, ("isometric", "rmse_n"): 0.2}
    assert {k: g.limit for k, g in GOALS.items()} == want
    assert all(g.controller == "improved" and g.statistic == "p95" for g in GOALS.values())
    g = Goal("sine", "peak_error_n", 0.5, "N")
    assert g.met(0.5) and g.met(0.1) and g.met(0.51) is False
    assert g.met(None) is None and g.met(math.nan) is None
    assert g.label == "≤ 0.5 N"


def test_ensemble_flags_are_checked(capsys):
    assert main(["reproduce", "--ensemble", "-1", "--out", "unused"]) == 2
    assert main(["reproduce", "--ensemble-seed", "x", "--out", "unused"]) == 2
    assert "--ensemble" in capsys.readouterr().err
