"""nseca calibrate (docs/twin.md): targets, the profile's calibration record, and the fit
recovering a twin's value from targets it produced (a closed loop of the method)."""

from __future__ import annotations

import dataclasses
import math
import tomllib

import pytest

from nseca.calibrate import Target, calibrate, evaluate, load_targets
from nseca.calibrate.targets import TargetSet
from nseca.errors import FileFormatError
from nseca.hardware import HardwareProfile
from nseca.sim.experiments.setup import ExperimentSetup


def test_paper_targets_are_the_papers_numbers():
    ts = load_targets("paper")
    by = {t.name: t for t in ts.targets}
    assert by["friction.max_error_before_n"].value == 4.4629  # Fig. 9
    assert by["friction.max_error_after_n"].kind == "upper"
    assert by["friction.max_error_after_n"].value == 0.5
    assert by["step.first_reach_s"].value == pytest.approx(0.82 - 0.17)  # Fig. 11
    assert by["step.settling_time_s"].value == 0.7
    assert by["step.overshoot_n"].value == 0.166
    assert by["sine.peak_error_n"].kind == "upper"  # Fig. 12: "within 1.5 N"
    assert all(t.source for t in ts.targets)


def test_target_residual_definitions():
    eq = Target("step.first_reach_s", 0.65, 0.05)
    assert eq.residual(0.75) == pytest.approx(2.0)
    assert eq.residual(0.55) == pytest.approx(-2.0)
    up = Target("sine.peak_error_n", 1.5, 0.1, "upper")
    assert up.residual(1.2) == 0.0
    assert up.residual(1.7) == pytest.approx(2.0)
    assert eq.residual(math.nan) == 10.0  # an unmeasurable metric is far off, not ignored


@pytest.mark.parametrize("body, key", [
    ("", "target"),
    ('[[target]]\nname = "nope"\nvalue = 1\nscale = 1\n', "target[0].name"),
    ('[[target]]\nname = "step.overshoot_n"\nvalue = 1\nscale = 0\n', "target[0].scale"),
    ('[[target]]\nname = "step.overshoot_n"\nvalue = "x"\nscale = 1\n', "target[0].value"),
    ('[[target]]\nname = "step.overshoot_n"\nvalue = 1\nscale = 1\nkind = "lower"\n',
     "target[0].kind"),
    ('[[target]]\nname = "step.overshoot_n"\nvalue = 1\nscale = 1\nunit = "N"\n',
     "target[0].unit"),
    ("[[target]\n", "<toml>"),
])
def test_bad_target_files_name_the_key(tmp_path, body, key):
    p = tmp_path / "t.toml"
    p.write_text(body)
    with pytest.raises(FileFormatError) as err:
        load_targets(p)
    assert key in str(err.value) and str(p) in str(err.value)


def test_profile_carries_its_calibration_through_toml():
    record = {"source": "s", "provenance": "calibrated to s",
              "parameters": {"path.dissipative_share": {"value": 0.2, "low": 0.1,
                                                        "high": 0.3, "note": ""}},
              "residuals": [{"name": "step.overshoot_n", "model": 0.1, "residual": -0.6}],
              "chi2": 0.36}
    prof = dataclasses.replace(HardwareProfile.default().replace(
        **{"path.dissipative_share": 0.2}), calibration=record)
    text = prof.to_toml()
    assert "calibrated to s: 95 % interval [0.1, 0.3]" in text
    back = HardwareProfile.from_dict(tomllib.loads(text))
    assert back == prof and back.calibration == record


def test_calibrate_recovers_a_spring_rate_error_it_was_not_told():
    # the "rig": the twin with e = 0.08; its targets are its own Fig. 9 numbers. Starting
    # from e = 0.2 the fit must find 0.08 within 1 % of the rate, and the 95 % interval
    # must contain it.
    truth = 0.08
    rig = ExperimentSetup(profile=HardwareProfile.default().replace(
        **{"path.spring_rate_error": truth}), plant_seed=None)
    names = ("friction.max_error_before_n", "friction.k1_rms_to_eq20")
    measured = evaluate(rig, names, 10)  # as the calibration records its residuals
    ts = TargetSet(tuple(Target(n, measured[n], s) for n, s in zip(names, (0.05, 0.005),
                                                                    strict=True)),
                   "a synthetic rig", "<test>")
    start = dataclasses.replace(rig, profile=rig.profile.replace(
        **{"path.spring_rate_error": 0.2}))
    cal = calibrate(start, ts, ("path.spring_rate_error",), repeats=10, max_nfev=20)
    (p,) = cal.parameters
    assert abs(p.value - truth) < 0.01
    assert p.low <= truth <= p.high and p.low < p.value < p.high
    assert cal.chi2 < 0.5
