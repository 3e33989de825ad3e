"""The report's calibration section (issue 12, docs/twin.md): the calibration record of the
run's profile (targets, fitted values with intervals, residuals) and the twin beside the
dissipative variant (§5.2, Fig. 9–12), its figure, and its place among the stages."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from nseca.hardware import HardwareProfile
from nseca.report import calibration_stage as cs
from nseca.report.fig_calibration import plot_calibration
from nseca.report.html import build_index
from nseca.report.pipeline import StageResult
from nseca.report.stages import STAGES, paper_table
from nseca.sim.experiments.setup import ExperimentSetup

#: A calibration record as ``nseca calibrate`` writes it (Calibration.to_dict).
RECORD = {
    "source": "the paper's reported results (§5.2, Fig. 9-12)",
    "targets_file": "paper (nseca/data/calibration)",
    "provenance": "calibrated to the paper's reported results",
    "parameters": {
        "path.dissipative_share": {"value": 0.15, "low": 0.09, "high": 0.22, "note": ""},
        "paper_controller.kp": {"value": 2.0e-4, "low": 1.0e-5, "high": 4.1e-4,
                                "note": "the interval ends at the parameter's bound"},
    },
    "residuals": [
        {"name": "friction.max_error_before_n", "target": 4.4629, "kind": "equal",
         "scale": 0.3, "model": 4.6, "residual": (4.6 - 4.4629) / 0.3, "source": "Fig. 9"},
        {"name": "step.first_reach_s", "target": 0.65, "kind": "equal", "scale": 0.04,
         "model": 0.61, "residual": (0.61 - 0.65) / 0.04, "source": "Fig. 11"},
        {"name": "sine.peak_error_n", "target": 1.5, "kind": "upper", "scale": 0.1,
         "model": 1.2, "residual": 0.0, "source": "Fig. 12"},
    ],
    "chi2": 1.2,
    "evaluations": 57,
}


def _fake_runs(setup, repeats):
    """run_profile's shape with numbers that say which plant they come from."""
    base = 1.0 if setup.profile.path.dissipative_share == 1.0 else 0.0
    return {c: {name: base + k + (0.5 if c == "improved" else 0.0)
                for k, name in enumerate(cs.COMPARED)} for c in ("paper", "improved")}


def test_the_stage_sits_after_the_design_and_before_the_experiments():
    names = [s.name for s in STAGES]
    assert names[:3] == ["muscle", "design", "calibration"]
    stage = STAGES[2]
    assert stage.paper_ref == "§5.2, Fig. 9–12 (calibration, docs/twin.md)"


def test_a_calibrated_profile_shows_values_intervals_residuals_and_both_plants(
        tmp_path, monkeypatch):
    monkeypatch.setattr(cs, "run_profile", _fake_runs)
    prof = dataclasses.replace(HardwareProfile.default(), calibration=RECORD)
    setup = ExperimentSetup(profile=prof, seed=3, plant_seed=2)
    out = cs.stage_calibration(setup, tmp_path, subject="BIClong · group 7")
    m = out.metrics
    assert m["calibrated"] is True
    assert m["calibration.chi2"] == 1.2 and m["calibration.evaluations"] == 57
    assert m["calibration.targets_file"] == RECORD["targets_file"]
    for key, p in RECORD["parameters"].items():
        for field in ("value", "low", "high"):
            assert m[f"parameter.{key}.{field}"] == p[field]
    # the profile's current value beside the fitted one (here the defaults: equal)
    assert m["parameter.path.dissipative_share.profile_value"] == prof.path.dissipative_share
    for r in RECORD["residuals"]:
        assert m[f"target.{r['name']}.value"] == r["target"]
        assert m[f"target.{r['name']}.model"] == r["model"]
        assert m[f"target.{r['name']}.residual"] == r["residual"]
    # part 2: both plants, both controllers, every compared metric
    for plant, base in (("twin", 0.0), ("dissipative", 1.0)):
        for k, name in enumerate(cs.COMPARED):
            assert m[f"{plant}.paper.{name}"] == base + k
            assert m[f"{plant}.improved.{name}"] == base + k + 0.5
    assert m["dissipative.repeats"] == cs.VARIANT_REPEATS
    # χ² on this run's values against the record's three targets
    twin = _fake_runs(setup, 0)["paper"]
    want = sum(((twin[r["name"]] - r["target"]) / r["scale"]) ** 2
               for r in RECORD["residuals"] if r["kind"] == "equal")
    want += max(0.0, (twin["sine.peak_error_n"] - 1.5) / 0.1) ** 2
    assert m["twin.paper.chi2_to_targets"] == pytest.approx(want)
    # the table rows: the dissipative variant's, in the paper table's format
    rows = m["table_rows"]
    assert [r["experiment"].split()[0] + "." + r["metric"].split()[0] for r in rows] \
        == list(cs.COMPARED)
    first = rows[0]
    assert first["experiment"] == "friction (dissipative variant)"
    assert first["paper_reported"] == 4.4629 and first["unit"] == "N"
    assert (first["paper"], first["improved"]) == (1.0, 1.5)
    sine = rows[-1]
    assert sine["paper_reported"] is None and "≤ 1.5" in sine["metric"]
    # the notes: the record, the values with intervals, the residuals, the compact table
    text = "\n".join(out.notes)
    assert out.notes[0] == "BIClong · group 7"
    assert "not calibrated" not in text
    assert "path.dissipative_share = 0.15 (95 % interval 0.09 … 0.22)" in text
    assert "the interval ends at the parameter's bound" in text
    assert "step.first_reach_s: target 0.65 s (scale 0.04), model 0.61, residual -1" in text
    assert "χ² = 1.2 after 57 evaluations" in text
    step = next(n for n in out.notes if n.startswith("Fig. 11 step.first_reach_s"))
    assert step == ("Fig. 11 step.first_reach_s [s]: paper 0.65 · twin: 3 / 3.5 · "
                    "dissipative: 4 / 4.5")
    # the figure, and the section in the HTML report and the paper table
    (fig,) = out.figures
    assert fig.files["png"].stat().st_size > 10_000 and fig.files["csv"].is_file()
    assert fig.paper_figure.startswith("Fig. 9–12")
    res = StageResult("calibration", cs.TITLE, cs.PAPER_REF, "ok", 0.1, m, out.figures,
                      out.notes)
    page = build_index([res], paper_table([res]), tmp_path, title="t")
    assert "id='metrics-calibration'" in page and "parameter.path.dissipative_share.low" in page
    quantities = [r["quantity"] for r in paper_table([res])]
    assert "step (dissipative variant): first_reach_s" in quantities


def test_a_profile_edited_after_its_calibration_says_so(tmp_path, monkeypatch):
    monkeypatch.setattr(cs, "run_profile", _fake_runs)
    prof = dataclasses.replace(HardwareProfile.default().replace(
        **{"path.dissipative_share": 0.3}), calibration=RECORD)
    out = cs.stage_calibration(ExperimentSetup(profile=prof), tmp_path)
    assert out.metrics["parameter.path.dissipative_share.profile_value"] == 0.3
    assert any("differs from its record" in n and "path.dissipative_share is 0.3" in n
               for n in out.notes)


def test_an_uncalibrated_profile_says_so_and_still_compares_the_plants(tmp_path):
    # the real runs on a profile without a record (the default carries the twin's)
    setup = ExperimentSetup(profile=dataclasses.replace(HardwareProfile.default(),
                                                        calibration=None))
    assert setup.profile.calibration is None
    out = cs.stage_calibration(setup, tmp_path)
    m = out.metrics
    assert m["calibrated"] is False
    assert any("this profile is not calibrated" in n.lower() for n in out.notes)
    assert not any(k.startswith("parameter.") for k in m)
    # the shipped paper targets stand in: their values, no model or residual
    assert m["target.friction.max_error_before_n.value"] == 4.4629
    assert "target.friction.max_error_before_n.model" not in m
    for plant in ("twin", "dissipative"):
        for ctl in ("paper", "improved"):
            for name in ("friction.max_error_before_n", "friction.max_error_after_n",
                         "step.first_reach_s", "sine.peak_error_n"):
                v = m[f"{plant}.{ctl}.{name}"]
                assert math.isfinite(v) and v >= 0, (plant, ctl, name, v)
            assert f"{plant}.{ctl}.step.settling_time_s" in m
            assert f"{plant}.{ctl}.step.overshoot_n" in m
    # the friction before compensation does not depend on the controller (one staircase)
    assert m["twin.paper.friction.max_error_before_n"] \
        == m["twin.improved.friction.max_error_before_n"]
    # the twin's numbers are the step and sine stages' own (same setup, same model)
    from nseca.sim.experiments.sine import run_sine
    from nseca.sim.experiments.step import run_step

    assert m["twin.paper.step.first_reach_s"] == run_step(setup, "paper").metrics[
        "first_reach_s"]
    assert m["twin.improved.sine.peak_error_n"] == run_sine(setup, "improved").metrics[
        "peak_error_n"]
    # the plants differ: the variant's stick band breaks the paper controller's sine
    assert m["dissipative.paper.sine.peak_error_n"] > m["twin.paper.sine.peak_error_n"]
    assert len(m["table_rows"]) == len(cs.COMPARED)
    (fig,) = out.figures
    for ext in ("png", "svg", "csv"):
        assert fig.files[ext].stat().st_size > 100
    assert "calibration fit" not in fig.caption  # no record: no fit series


def test_the_variant_is_the_named_dissipative_profile_on_the_same_setup():
    setup = ExperimentSetup(seed=4, plant_seed=7, muscle="TRIlong", force_scale=1.0)
    v = cs.variant_setup(setup)
    assert v.profile.to_dict() == HardwareProfile.variant("dissipative").to_dict()
    assert v.profile.calibration is None
    for field in ("mechanism", "seed", "plant_seed", "muscle", "true_friction",
                  "spring_rate_error", "force_scale"):
        assert getattr(v, field) == getattr(setup, field), field


def test_k1_against_eq20_is_zero_on_the_paper_curve():
    from nseca.mechanism import PulleyFriction

    t = np.linspace(3.0, 26.0, 12)
    f = t * (1 - np.asarray(PulleyFriction.paper().k1(t)))  # Eq. 19 solved for F
    assert cs.k1_rms_to_eq20(f, t) == pytest.approx(0.0, abs=1e-12)
    assert cs.k1_rms_to_eq20(f, t * 1.1) > 0.05
    assert math.isnan(cs.k1_rms_to_eq20([2.0], [math.nan]))


def test_an_upper_target_counts_only_above_its_bound():
    targets = [{"name": "sine.peak_error_n", "target": 1.5, "kind": "upper", "scale": 0.1}]
    assert cs.chi2_to_targets(targets, {"sine.peak_error_n": 1.0}) == 0.0
    assert cs.chi2_to_targets(targets, {"sine.peak_error_n": 1.7}) == pytest.approx(4.0)
    assert cs.chi2_to_targets(targets, {}) is None


def test_the_figure_is_written_with_units_and_no_value_marks(tmp_path: Path):
    targets = cs.record_targets(RECORD)
    assert [t["unit"] for t in targets] == ["N", "s", "N"]
    assert [t["figure"] for t in targets] == ["Fig. 9", "Fig. 11", "Fig. 12"]
    fig = plot_calibration(targets, {"friction.max_error_before_n": 4.5,
                                     "step.first_reach_s": math.nan},
                           {"friction.max_error_before_n": 5.6, "sine.peak_error_n": 7.5},
                           tmp_path, stem="cal")
    for ext in ("png", "svg", "csv"):
        assert fig.files[ext].stat().st_size > 100
    assert "calibration fit" in fig.caption and "3 staircase repeats" in fig.caption
    head, row = fig.files["csv"].read_text().splitlines()
    cols = dict(zip(head.split(","), row.split(","), strict=True))
    assert float(cols["step.first_reach_s:target"]) == 0.65
    assert float(cols["sine.peak_error_n:upper"]) == 1.0
    assert cols["step.first_reach_s:twin"] == "nan"
    assert float(cols["friction.max_error_before_n:fit"]) == 4.6


def test_the_report_stage_reads_the_record_of_a_profile_file(tmp_path, monkeypatch):
    # reproduce --profile FILE: the record survives the TOML file, the stage reads it
    from nseca.report.pipeline import Context, run_stages

    monkeypatch.setattr(cs, "run_profile", _fake_runs)
    path = tmp_path / "twin.toml"
    dataclasses.replace(HardwareProfile.default(), calibration=RECORD).save(path)
    (res,) = run_stages([STAGES[2]], Context(profile=path), tmp_path / "rep")
    assert res.status == "ok", res.error
    assert res.metrics["calibration.chi2"] == 1.2
    assert res.metrics["target.step.first_reach_s.residual"] == pytest.approx(-1.0)
    assert res.notes[0].startswith("BIClong")  # the run's subject first, as every stage
    assert (tmp_path / "rep" / "figures" / "calibration.png").stat().st_size > 10_000
