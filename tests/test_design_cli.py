"""``nseca design`` end to end (in process), and the design figures' data."""

from __future__ import annotations

import csv
import json
import re

import numpy as np
import pytest

from nseca.cli import main
from nseca.design import (
    DesignBounds,
    l9_test,
    load_design,
    mechanism_force,
    optimize_design,
    passive_force,
    size_tradeoff,
)
from nseca.io.outguard import MARKER
from nseca.muscle import ARM26_MUSCLES, get_muscle
from nseca.report import fig_design
from shared_data import OPENSIM_DATA

DATA = OPENSIM_DATA


def run(capsys, *argv):
    code = main(["design", *argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_optimize_json_and_file(capsys, tmp_path):
    out_file = tmp_path / "design.toml"
    code, out, _ = run(capsys, "BIClong", "--json", "--out", str(out_file))
    assert code == 0
    doc = json.loads(out)
    for key in ("k", "a", "b", "c", "rmse", "max_error", "range"):
        assert key in doc
    direct = optimize_design(get_muscle("BIClong"))
    assert (doc["k"], doc["a"], doc["b"], doc["c"]) == (direct.k, direct.a, direct.b, direct.c)
    assert doc["rmse"] == direct.rmse and doc["range"] == list(direct.fit_range.as_tuple())
    assert load_design(out_file).mechanism == direct.mechanism
    assert doc["design_file"] == str(out_file)


def test_l9_json(capsys):
    code, out, _ = run(capsys, "BIClong", "--method", "l9", "--json")
    assert code == 0
    doc = json.loads(out)
    ref = l9_test(get_muscle("BIClong"))
    assert doc["best"] == ref.best
    assert len(doc["groups"]) == 9
    for g, r in zip(doc["groups"], ref.groups, strict=True):
        assert {k: g[k] for k in "kabc"} == r.mechanism.to_dict()
        assert g["covers_range"] == r.metrics.covers_range
        # non-covering groups have an infinite RMSE, printed as null (strict JSON)
        assert g["rmse"] == (r.metrics.rmse if r.metrics.covers_range else None)
    assert doc["paper_stated"]["a"] == 0.025 and doc["paper_stated"]["covers_range"] is False


def test_text_output(capsys):
    code, out, _ = run(capsys, "BIClong", "--envelope", "table1")
    assert code == 0 and "BIClong: optimize" in out and "k_min" in out
    code, out, _ = run(capsys, "BIClong", "--method", "l9")
    assert code == 0 and re.search(r"best: group \d", out) and "paper" in out


@pytest.mark.parametrize("argv", [
    ["--range", "0.03"],
    ["--range", "0:abc"],
    ["--range", "0.05:0.01"],
    ["--envelope", "a_min=-0.01"],               # impossible geometry
    ["--envelope", "table1", "--range", "0:0.06"],  # beyond every stroke the bounds allow
    ["--envelope", "bogus=1"],
])
def test_bad_input_is_an_error_and_writes_nothing(capsys, tmp_path, argv):
    out_file = tmp_path / "d.toml"
    plots = tmp_path / "plots"
    code, out, err = run(capsys, "BIClong", *argv, "--out", str(out_file),
                         "--plot", str(plots))
    assert code == 2 and out == ""
    assert err.startswith("nseca design: error:")
    named = {"--range": "range", "--envelope": "envelope"}[argv[0]]
    if "0:0.06" in argv:
        assert "beyond every stroke" in err and "0.0487" in err
    elif "a_min=-0.01" in argv:
        assert "a_min = -0.01" in err
    else:
        assert named in err
    assert not out_file.exists() and not plots.exists()
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(("argv", "flag"), [
    (["--method", "l9", "--envelope", "k_max=9000"], "--envelope"),
    (["--method", "l9", "--free-c"], "--free-c"),
    (["--sizes", "0.04,0.05"], "--sizes"),
])
def test_options_that_would_be_ignored_are_errors(capsys, argv, flag):
    code, out, err = run(capsys, "BIClong", *argv)
    assert code == 2 and out == "" and f"{flag} = " in err and "omitted" in err


def test_unknown_muscle(capsys):
    code, _, err = run(capsys, "NotAMuscle")
    assert code == 2 and "NotAMuscle" in err


def test_all_with_osim(capsys, tmp_path):
    assert (DATA / "arm26.osim").exists(), f"OpenSim test data missing: {DATA}"
    out_dir = tmp_path / "designs"
    code, out, err = run(capsys, "--all", "--osim", str(DATA / "arm26.osim"), "--json",
                         "--out", str(out_dir))
    assert code == 0
    # the old file's minimum_activation/min_control: a one-line note, not a raw warning
    assert err.startswith("nseca design: note: ") and "min_control" in err
    docs = json.loads(out)["muscles"]
    assert sorted(d["muscle"] for d in docs) == sorted(ARM26_MUSCLES)
    assert sorted(p.name for p in out_dir.iterdir()) == sorted(
        [MARKER, *(f"{n}.toml" for n in ARM26_MUSCLES)])
    for d in docs:
        assert d["covers_range"] and d["rmse"] >= 0
        assert load_design(out_dir / f"{d['muscle']}.toml").rmse == d["rmse"]
    # each muscle's range from the model's motion over its default coordinate; only TRImed
    # never passes l_opt there (its fiber reaches 0.1131 m < 0.1138 m at 130°)
    fallback = [d["muscle"] for d in docs if d["range_source"].startswith("fallback")]
    assert fallback == ["TRImed"]
    assert all(d["range_source"].startswith("arm26.osim motion: ") for d in docs
               if d["muscle"] != "TRImed")


def test_tradeoff_cli(capsys, tmp_path):
    figs = tmp_path / "figs"
    code, out, _ = run(capsys, "BIClong", "--tradeoff", "--sizes", "0.03,0.05", "--json",
                       "--plot", str(figs))
    assert code == 0
    doc = json.loads(out)
    assert [r["size"] for r in doc["rows"]] == [0.03, 0.05]
    assert doc["rows"][0]["feasible"] is False and doc["rows"][1]["rmse"] > 0
    assert (figs / "design_tradeoff_BIClong.png").stat().st_size > 0
    # the folder is marked as nseca's, so a second run may write into it again
    assert run(capsys, "BIClong", "--tradeoff", "--sizes", "0.05", "--plot", str(figs))[0] == 0


def _csv(path):
    with open(path) as fh:
        rows = list(csv.DictReader(fh))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


def test_figures_write_what_they_plot(tmp_path):
    bic = get_muscle("BIClong")
    l9 = l9_test(bic)
    f6 = fig_design.plot_l9(l9, tmp_path, muscle=bic)
    for ext in ("png", "svg", "csv"):
        assert f6.files[ext].exists() and f6.files[ext].stat().st_size > 0
    data = _csv(f6.files["csv"])
    dl = data["extension_m"]
    np.testing.assert_array_equal(data["muscle_N"], passive_force(bic, dl))
    for g in l9.groups:
        np.testing.assert_array_equal(data[f"group{g.group}_N"],
                                      mechanism_force(g.mechanism, dl))
        beyond = dl > g.metrics.stroke
        assert np.all(np.isnan(data[f"group{g.group}_N"][beyond]))  # hard stop: no force
    d = optimize_design(bic, bounds=DesignBounds.table1())
    f13 = fig_design.plot_design(d, bic, tmp_path)
    data = _csv(f13.files["csv"])
    # length = l_opt + Δl, to rounding of the sum (1e-15 m)
    np.testing.assert_allclose(data["length_m"] - 0.1157, data["extension_m"], atol=1e-15)
    assert np.all(data["mechanism_N"][data["extension_m"] < 0] == 0)  # slack cable
    inside = (data["extension_m"] >= 0) & (data["extension_m"] <= d.stroke)
    np.testing.assert_array_equal(
        data["mechanism_N"][inside],
        d.mechanism.tension_from_extension(data["extension_m"][inside]))
    tr = size_tradeoff(bic, sizes=(0.03, 0.05), fit_range=d.fit_range)
    ft = fig_design.plot_tradeoff(tr, tmp_path)
    data = _csv(ft.files["csv"])
    assert np.isnan(data["rmse_N"][0]) and data["rmse_N"][1] == tr.rows[1].rmse


def test_a_failure_while_writing_leaves_no_partial_output(capsys, tmp_path, monkeypatch):
    """--all --out DIR --plot DIR: if writing fails half-way (here: the third figure), the
    new directories do not appear at all (they are built aside and moved in whole)."""
    calls = []
    real = fig_design.plot_design

    def flaky(*args, **kwargs):
        calls.append(1)
        if len(calls) == 3:
            raise OSError(28, "No space left on device")
        return real(*args, **kwargs)

    monkeypatch.setattr(fig_design, "plot_design", flaky)
    code = main(["design", "--all", "--json", "--out", str(tmp_path / "designs"),
                 "--plot", str(tmp_path / "figs")])
    assert code == 2
    assert "No space left on device" in capsys.readouterr().err
    assert len(calls) == 3
    assert list(tmp_path.iterdir()) == []  # no designs/, no figs/, no temporary leftovers


def test_a_failing_figure_writes_no_design_file(capsys, tmp_path, monkeypatch):
    def broken(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(fig_design, "plot_design", broken)
    code = main(["design", "BIClong", "--out", str(tmp_path / "d.toml"),
                 "--plot", str(tmp_path / "figs")])
    assert code == 2
    assert "No space left on device" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []
