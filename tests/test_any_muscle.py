"""Every muscle, end to end: muscle → design → hardware check → experiments → virtual muscle.

Parametrized over the six arm26 muscles (three of them pennated): the muscle's own design
over its own motion fits the default hardware, its design file runs in the experiments,
and its own activation profile drives a short contraction of its own virtual muscle. A
Thelen muscle nseca has never seen (new name, new parameters, pennated) comes from a
user's ``.osim`` and goes through the same chain, down to ``nseca reproduce``.
"""

from __future__ import annotations

import dataclasses
import json
import re
from pathlib import Path

import numpy as np
import pytest

from nseca.activation import BUILTIN_PROFILE_MUSCLES, profile_for
from nseca.design import optimize_design
from nseca.design.ranges import default_fit_range
from nseca.hardware import HardwareProfile
from nseca.hardware.limits import RATED_FORCE, SAFETY_FRACTION
from nseca.muscle import find_muscle
from nseca.sim.experiments.contraction import run_contraction
from nseca.sim.experiments.setup import ExperimentSetup, load_setup

ARM26 = ("TRIlong", "TRIlat", "TRImed", "BIClong", "BICshort", "BRA")
MOTION = {"coordinate": "r_elbow_flex", "from_deg": 0.0, "to_deg": 90.0}


@pytest.fixture(scope="module")
def designs():
    """Each arm26 muscle's optimized design over the paper's elbow motion (0–90°)."""
    return {n: optimize_design(find_muscle(n, None),
                               default_fit_range(find_muscle(n, None), **MOTION))
            for n in ARM26}


def test_every_arm26_muscle_has_a_builtin_profile():
    assert set(ARM26) == set(BUILTIN_PROFILE_MUSCLES)


@pytest.mark.parametrize("name", ARM26)
def test_design_fits_the_default_hardware(name, designs, tmp_path):
    """The design's spring travel is within the KSF50's (b + offset ≤ stroke), its peak
    tension renders the rated force within the safety limit, and its file loads into an
    experiment setup on the default profile (the plant picks a stable RK4 step)."""
    d = designs[name]
    prof = HardwareProfile.default()
    m = d.mechanism
    assert m.b + prof.spring_sensor.offset <= prof.spring_sensor.stroke + 1e-12
    assert m.peak_tension * SAFETY_FRACTION >= RATED_FORCE
    assert m.stroke >= d.fit_range.hi
    d.save(tmp_path / "d.toml")
    setup = load_setup(design=str(tmp_path / "d.toml"))
    assert setup.muscle_name == name
    assert setup.plant().stable_substeps() >= prof.mcu.plant_substeps


@pytest.mark.parametrize("name", ARM26)
def test_a_short_contraction_of_the_muscles_own_profile(name, designs):
    """The first 1.2 s of the muscle's own profile on its own design: the render names
    the muscle and the mechanism, its peak is the rated force by the force scale's
    definition, and nothing trips the supervisor."""
    muscle = find_muscle(name, None)
    prof = profile_for(name)
    assert prof.muscle == name
    keep = prof.time <= 1.2
    fields = {f.name: getattr(prof, f.name) for f in dataclasses.fields(prof)}
    short = dataclasses.replace(prof, **{k: v[keep] for k, v in fields.items()
                                         if isinstance(v, np.ndarray) and v.shape ==
                                         prof.time.shape})
    setup = ExperimentSetup(mechanism=designs[name].mechanism, muscle=muscle)
    r = run_contraction(setup, "improved", short, preroll=0.3)
    d = r.to_dict()
    assert d["muscle"]["muscle"] == name
    assert d["mechanism"] == designs[name].mechanism.to_dict()
    assert r.fault.get("fault", "ok") == "ok"
    # s_F = min(S, 50 N / the profile's peak Hill force at scale 1) with the design's S = 1:
    # the rated force, unless that would render the muscle stronger than its design (the
    # run's peak is at the true, not the planned, length: within a few percent)
    s = d["muscle"]["force_scale"]
    assert d["muscle"]["design_force_scale"] == 1.0 and s == d["force_scale"] <= 1.0
    assert d["muscle"]["scale_agrees_with_mechanism"] == (s == 1.0)
    if s < 1.0:
        assert d["peak_reference_n"] == pytest.approx(RATED_FORCE, rel=0.05)
    else:
        assert d["peak_reference_n"] <= 1.05 * RATED_FORCE
    assert np.isfinite(d["rmse_n"]) and d["rmse_n"] < 0.1 * RATED_FORCE


# ------------------------------------------------------------------ a user's model
def _user_model(tmp_path: Path) -> Path:
    """arm26 with BRA renamed FLEXOR_X, 1.6× stronger, longer fibers, pennated 0.3 rad."""
    text = (Path(__file__).parent / "data" / "opensim" / "arm26.osim").read_text()
    text = text.replace('"BRA"', '"FLEXOR_X"').replace(">BRA-", ">FLEXOR_X-").replace(
        '"BRA-', '"FLEXOR_X-')
    start = text.index('<Thelen2003Muscle name="FLEXOR_X">')
    end = text.index("</Thelen2003Muscle>", start)
    block = text[start:end]
    for tag, value in (("max_isometric_force", "1580"), ("optimal_fiber_length", "0.0952"),
                       ("pennation_angle_at_optimal", "0.3")):
        block = re.sub(rf"<{tag}>[^<]*</{tag}>", f"<{tag}>{value}</{tag}>", block)
    path = tmp_path / "user_arm.osim"
    path.write_text(text[:start] + block + text[end:])
    return path


def test_a_new_pennated_muscle_of_a_user_model_is_read_as_written(tmp_path):
    m = find_muscle("FLEXOR_X", _user_model(tmp_path))
    assert m.params.max_isometric_force == 1580.0
    assert m.params.pennation_angle_at_optimal == 0.3


@pytest.mark.timeout(900)
def test_reproduce_a_new_pennated_muscle_of_a_user_model(tmp_path):
    """Acceptance: every stage ok for a muscle nseca has never seen, and the report names
    it, its design and its force scale everywhere."""
    pytest.importorskip("opensim")
    from nseca.report.reproduce import reproduce

    osim = _user_model(tmp_path)
    # no ensemble stage (its own tests: tests/test_report_ensemble.py)
    res = reproduce(tmp_path / "report", muscle="FLEXOR_X", osim=osim, seed=0, ensemble=0)
    assert res.failed == [], {s.name: s.error for s in res.stages if s.status != "ok"}
    summary = json.loads((res.out / "summary.json").read_text())
    design = summary["stages"]["design"]["metrics"]["optimized"]
    assert summary["stages"]["design"]["metrics"]["muscle"] == "FLEXOR_X"
    assert "user_arm.osim" in summary["stages"]["design"]["metrics"]["fit_range_source"]
    k = design["mechanism"]["k"] if "mechanism" in design else design["k"]
    for stage in ("passive", "contraction", "isometric", "quick-release"):
        notes = " ".join(summary["stages"][stage]["notes"])
        assert "FLEXOR_X" in notes and f"k = {k:.6g}" in notes, stage
    assert summary["stages"]["design"]["metrics"]["force_scale"] == design["force_scale"] == 1
    assert "force scale S = 1" in " ".join(summary["stages"]["design"]["notes"])
    contraction = summary["stages"]["contraction"]["metrics"]["improved"]
    # rendered at min(S = 1, 50 N / the profile's peak): 22 N at its own scale; the RMSE
    # within the actuator's accuracy, 3 % of the rated 50 N (docs/conventions.md)
    assert contraction["force_scale"] <= 1.0
    assert contraction["rmse_n"] <= 0.03 * RATED_FORCE
    csv = next((res.out / "figures").glob("fig15_contraction*.csv"), None) or next(
        (res.out / "figures").glob("contraction_improved*.csv"))
    assert csv.read_text().splitlines()[0].startswith("# FLEXOR_X of user_arm.osim")
