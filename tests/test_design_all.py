"""``nseca design --all``: one row per muscle of a model, whatever happens to the others.

A synthetic model (arm26 plus a muscle no stroke can follow and a muscle of another type)
checks the rows, their reasons, the exit status and the JSON; the gait model's 92 muscles
check that a real model is listed whole. The models need OpenSim for their motion.
"""

from __future__ import annotations

import copy
import json
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from nseca.cli import main
from nseca.design import DesignRow, load_design, passive_force
from nseca.design.batch import DESIGNED, INFEASIBLE, SKIPPED, design_rows
from nseca.errors import DomainError
from nseca.muscle import ARM26_MUSCLES, get_muscle
from nseca.muscle.osim import BUILTIN_MODELS
from shared_data import OPENSIM_DATA

GAIT = OPENSIM_DATA / "subject01_gait2392_scaled.osim"

#: Thelen2003Muscle properties a Millard2012EquilibriumMuscle does not have.
THELEN_ONLY = ("FmaxTendonStrain", "FmaxMuscleStrain", "KshapeActive", "KshapePassive", "Af",
               "Flen", "fv_linear_extrap_threshold", "activation_time_constant",
               "deactivation_time_constant", "minimum_activation", "maximum_pennation_angle")


def synthetic_model(path: Path) -> Path:
    """arm26 plus LONG_X (a Thelen muscle with l_opt 0.4 m that the elbow never stretches:
    its fallback range, where its passive force along the tendon reaches 0.1·F0, ends at
    ≈ 0.28·l_opt = 112 mm, beyond the 83.7 mm the default bounds' stroke reaches) and
    MILL_X (BRA as a Millard2012EquilibriumMuscle)."""
    tree = ET.parse(BUILTIN_MODELS["arm26"])
    objs = tree.getroot().find("Model/ForceSet/objects")
    by_name = {e.get("name"): e for e in objs}
    long_x = copy.deepcopy(by_name["TRImed"])
    long_x.set("name", "LONG_X")
    long_x.find("optimal_fiber_length").text = "0.4"
    long_x.find("tendon_slack_length").text = "0.05"
    mill = copy.deepcopy(by_name["BRA"])
    mill.tag = "Millard2012EquilibriumMuscle"
    mill.set("name", "MILL_X")
    for tag in THELEN_ONLY:
        for e in mill.findall(tag):
            mill.remove(e)
    objs.extend([long_x, mill])
    tree.write(path)
    return path


def run(capsys, *argv):
    code = main(["design", *argv])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def synth(tmp_path_factory):
    pytest.importorskip("opensim")
    return synthetic_model(tmp_path_factory.mktemp("synth") / "synth.osim")


def test_rows_of_a_model_with_infeasible_and_unsupported_muscles(capsys, synth, tmp_path):
    out_dir = tmp_path / "designs"
    code, out, err = run(capsys, "--all", "--osim", str(synth), "--json", "--out", str(out_dir))
    assert code == 0, err
    doc = json.loads(out)
    rows = {d["muscle"]: d for d in doc["muscles"]}
    assert list(rows) == [*ARM26_MUSCLES_IN_FILE, "LONG_X", "MILL_X"]
    assert doc["summary"] == {DESIGNED: 6, INFEASIBLE: 1, SKIPPED: 1}
    for name in ARM26_MUSCLES:
        d = rows[name]
        assert d["status"] == DESIGNED and d["force_scale"] == 1.0 and d["rmse"] >= 0
        # the row is the design file's content
        assert load_design(out_dir / f"{name}.toml").rmse == d["rmse"]
        # the RMSE as a fraction of the (scaled) muscle curve's peak, at the range's end
        peak = d["force_scale"] * float(passive_force(get_muscle(name), [d["range"][1]])[0])
        assert d["target_peak_n"] == pytest.approx(peak, rel=1e-12)
        assert d["rmse_percent_of_peak"] == pytest.approx(100 * d["rmse"] / peak, rel=1e-12)
    long_x = rows["LONG_X"]
    assert long_x["status"] == INFEASIBLE and "beyond every stroke" in long_x["reason"]
    # the reason names the range and where it came from
    assert long_x["range_source"].startswith("fallback") and long_x["range"][1] > 0.1
    mill = rows["MILL_X"]
    assert mill["status"] == SKIPPED and mill["type"] == "Millard2012EquilibriumMuscle"
    assert sorted(p.name for p in out_dir.iterdir() if p.suffix == ".toml") == sorted(
        f"{n}.toml" for n in ARM26_MUSCLES)


#: arm26's muscles in file order.
ARM26_MUSCLES_IN_FILE = ("TRIlong", "TRIlat", "TRImed", "BIClong", "BICshort", "BRA")


def test_text_table_and_exit_status_when_none_can_be_designed(capsys, synth):
    code, out, _ = run(capsys, "--all", "--osim", str(synth))
    assert code == 0
    lines = out.splitlines()
    assert lines[0] == "8 muscles: 6 designed, 1 infeasible, 1 skipped"
    assert any(line.startswith("LONG_X") and "infeasible" in line for line in lines)
    assert any(line.startswith("MILL_X") and "skipped" in line
               and "Millard2012EquilibriumMuscle" in line for line in lines)
    # a range no stroke reaches: every muscle infeasible, exit status 2, rows still listed
    code, out, _ = run(capsys, "--all", "--osim", str(synth), "--range", "0:0.2", "--json")
    assert code == 2
    doc = json.loads(out)
    assert doc["summary"] == {DESIGNED: 0, INFEASIBLE: 7, SKIPPED: 1}
    assert all("beyond every stroke" in d["reason"] for d in doc["muscles"]
               if d["status"] == INFEASIBLE)


def test_force_scale_auto_per_muscle(capsys, synth):
    """--all --force-scale auto: each designed muscle gets its own largest scale, shown in
    the row, and matches its scaled curve to 3 % of the scaled peak."""
    code, out, _ = run(capsys, "--all", "--osim", str(synth), "--force-scale", "auto",
                       "--json", "--starts", "1")
    assert code == 0
    docs = json.loads(out)["muscles"]
    rows = [d for d in docs if d["status"] == DESIGNED]
    assert len(rows) >= 4 and len({d["force_scale"] for d in rows}) > 1
    for d in rows:
        assert d["rmse_percent_of_peak"] <= 3.0 + 1e-9
    # a curve no scale matches within the envelope (TRIlong over the shoulder's 59 mm)
    # is infeasible with the best accuracy found as the reason
    for d in docs:
        if d["status"] == INFEASIBLE and d["muscle"] != "LONG_X":
            assert "no force scale" in d["reason"] and "the best is" in d["reason"]


def test_design_rows_library_keeps_going_and_reports_range_errors():
    """The library loop: a fit range that raises makes its row infeasible with the message;
    the others are designed."""
    muscles = {n: get_muscle(n) for n in ("BIClong", "BRA")}

    def fit_range(m):
        if m.name == "BRA":
            raise DomainError("BRA: no motion")
        from nseca.design import default_fit_range
        return default_fit_range(m)

    def design(m, fr):
        from nseca.design import optimize_design
        return optimize_design(m, fr, n_starts=1)

    rows = design_rows(muscles, design, fit_range, skipped=[("X", "RigidTendonMuscle")])
    assert [r.status for r in rows] == [DESIGNED, INFEASIBLE, SKIPPED]
    assert isinstance(rows[0], DesignRow) and rows[0].design.muscle == "BIClong"
    assert rows[1].reason == "BRA: no motion" and rows[2].muscle_type == "RigidTendonMuscle"


@pytest.mark.skipif(not GAIT.exists(), reason="gait model missing")
def test_every_muscle_of_the_gait_model_is_listed(capsys):
    pytest.importorskip("opensim")
    code, out, _ = run(capsys, "--all", "--osim", str(GAIT), "--json", "--starts", "1")
    assert code == 0
    doc = json.loads(out)
    assert len(doc["muscles"]) == 92 and doc["summary"][DESIGNED] >= 60
    by = {d["muscle"]: d for d in doc["muscles"]}
    # sartorius's fiber travel is beyond every stroke: a row with the reason
    assert by["sar_r"]["status"] == INFEASIBLE and "stroke" in by["sar_r"]["reason"]
    for d in doc["muscles"]:
        assert d["status"] in (DESIGNED, INFEASIBLE)
        assert (d["status"] == DESIGNED) == ("reason" not in d)
