"""Activation profiles without OpenSim: the built-in profiles, files, validation, stroke.

References: the paper's numbers for BIClong in arm26 (docs/conventions.md, "BIClong":
fiber ≈ 0.149 m at elbow 0°), the built-in motion (elbow 0° → 90° → 0° in 4 s, paper §5.4),
closed-form motion profiles, and the files' own contents on round trips.
"""

from __future__ import annotations

import importlib.resources
import json
import math
import stat
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nseca.activation import (
    BUILTIN_PROFILE_FILES,
    BUILTIN_PROFILE_MOTION,
    BUILTIN_PROFILE_MUSCLES,
    ActivationProfile,
    JointMotion,
    default_profile,
    load_profile,
    profile_for,
    shape_profile,
    validate_stroke,
)
from nseca.cli import main
from nseca.errors import DomainError, FileFormatError, ParameterError
from shared_data import ARM26, OPENSIM_DATA

DATA = OPENSIM_DATA
REF_ACT = DATA / "std_Thelen2003Muscle_arm26_StaticOptimization_activation.sto"
ROOT = Path(__file__).resolve().parents[1]
#: arm26's muscles, in the model's order (tests/data/opensim/arm26.osim).
ARM26_ORDER = ("TRIlong", "TRIlat", "TRImed", "BIClong", "BICshort", "BRA")


def _profile(**kw) -> ActivationProfile:
    t = np.linspace(0.0, 1.0, 11)
    base = {"time": t, "activation": 0.1 + 0.5 * t, "muscle": "BIClong",
            "fiber_length": 0.15 - 0.05 * t, "mt_length": 0.42 - 0.05 * t}
    base.update(kw)
    return ActivationProfile(**base)


# ---------------------------------------------------------------- built-in profiles
def test_default_profile_loads_without_opensim():
    # A fresh interpreter in which `import opensim` fails: every built-in must still load.
    code = (
        "import sys; sys.modules['opensim'] = None\n"
        "from nseca.activation import BUILTIN_PROFILE_MUSCLES, default_profile\n"
        "p = default_profile(); print(p.n_samples, p.muscle, float(p.activation.max()))\n"
        "print(*[default_profile(m).muscle for m in BUILTIN_PROFILE_MUSCLES])\n"
        "assert 'opensim' not in [m for m in sys.modules if sys.modules[m] is not None]\n")
    lines = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                           check=True, timeout=60).stdout.splitlines()
    out = lines[0].split()
    assert out[0] == "201" and out[1] == "BIClong"
    assert 0.0 < float(out[2]) <= 1.0
    assert tuple(lines[1].split()) == ARM26_ORDER


def test_builtin_profile_names():
    assert BUILTIN_PROFILE_MUSCLES == ARM26_ORDER  # every arm26 muscle, the model's order
    assert set(BUILTIN_PROFILE_FILES) == set(ARM26_ORDER)
    paper = JointMotion("r_elbow_flex", 0.0, 90.0, 4.0, round_trip=True,
                        shape="minimum_jerk", rate_hz=50.0)
    assert paper == BUILTIN_PROFILE_MOTION


@pytest.mark.parametrize("muscle", ARM26_ORDER)
def test_every_builtin_profile_loads_and_is_the_paper_motion(muscle):
    p = default_profile(muscle)
    assert p is default_profile(muscle)  # cached
    assert p.muscle == muscle and p.coordinate_name == "r_elbow_flex"
    assert p.fiber_length is not None and p.mt_length is not None
    assert p.fiber_velocity is not None and p.mt_velocity is not None
    assert p.n_samples == 201  # 4 s at 50 Hz, both ends
    assert p.time[0] == 0.0 and p.time[-1] == pytest.approx(4.0, abs=1e-12)
    assert p.coordinate.max() == pytest.approx(90.0, abs=1e-9)
    assert p.coordinate[0] == pytest.approx(0.0, abs=1e-9)
    # OpenSim 4.6's activation floor 0.01 (Static Optimization's lower bound) up to 1.
    assert p.activation.min() >= 0.01 - 1e-9 and p.activation.max() <= 1.0
    assert (p.fiber_length > 0).all() and (p.fiber_length < p.mt_length).all()
    assert p.source.startswith("OpenSim 4.6 Static Optimization on arm26.osim, r_elbow_flex "
                               "0 -> 90 -> 0 deg in 4 s")
    # One Static Optimization for all six: the same time grid, motion, source and notes.
    ref = default_profile()
    np.testing.assert_array_equal(p.time, ref.time)
    np.testing.assert_array_equal(p.coordinate, ref.coordinate)
    assert p.source == ref.source and p.notes == ref.notes


def test_builtin_profiles_follow_the_anatomy():
    """Flexing the elbow shortens the flexors (BIClong, BICshort, BRA) and stretches the
    extensors (triceps) — the musculotendon lengths are geometry; each muscle has its own."""
    mid = int(np.argmax(default_profile().coordinate))  # 90 deg
    for m in ARM26_ORDER:
        lmt = default_profile(m).mt_length
        if m.startswith("TRI"):
            assert lmt[mid] > lmt[0] + 0.02, m
        else:
            assert lmt[mid] < lmt[0] - 0.02, m
    spans = {m: float(np.ptp(default_profile(m).fiber_length)) for m in ARM26_ORDER}
    assert len(set(spans.values())) == len(ARM26_ORDER)  # no muscle got another's trajectory


def test_builtin_profile_files_are_package_data():
    pkg = importlib.resources.files("nseca")
    for m, rel in BUILTIN_PROFILE_FILES.items():
        path = Path(str(pkg.joinpath(*rel.split("/"))))
        assert path.is_file(), rel
        assert path.name == f"arm26_{m}_elbow.csv"
        assert stat.S_IMODE(path.stat().st_mode) == 0o644, rel
    # the old single BIClong file is gone
    assert not (ROOT / "src" / "nseca" / "data" / ("biclong" + "_elbow_activation.csv")).exists()


@pytest.mark.parametrize("bad", ["biceps", "biclong", "", None, "arm26_BIClong_elbow"])
def test_unknown_builtin_profile_names_the_choices(bad):
    with pytest.raises(ParameterError) as exc:
        default_profile(bad)
    e = exc.value
    assert e.field == "muscle" and e.value == bad
    for m in ARM26_ORDER:
        assert m in str(e)


def test_profile_for_builtin_needs_no_opensim(monkeypatch):
    monkeypatch.setitem(sys.modules, "opensim", None)  # `import opensim` → ImportError
    for m in ARM26_ORDER:
        assert profile_for(m) is default_profile(m)
        assert profile_for(m, "arm26") is default_profile(m)
        # the test data's copy of arm26 is byte for byte the packaged one
        assert profile_for(m, ARM26, start_deg=0, end_deg=90, duration_s=4) \
            is default_profile(m)
    # a name that is not an arm26 muscle: refused without running anything
    with pytest.raises(ParameterError) as exc:
        profile_for("FLEXOR_X")
    assert exc.value.field == "muscle" and "BRA" in str(exc.value)


def test_profile_for_beyond_the_builtins_needs_opensim(monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "opensim", None)  # `import opensim` → ImportError
    user = tmp_path / "my_arm.osim"
    user.write_text(ARM26.read_text(encoding="utf-8").replace(
        '<Thelen2003Muscle name="BRA">', '<Thelen2003Muscle name="FLEXOR_X">'),
        encoding="utf-8")
    for args, kw in ((("FLEXOR_X", user), {}),  # a user's model
                     (("BIClong",), {"end_deg": 60.0}),  # another motion
                     (("BIClong", "arm26"), {"round_trip": False}),
                     (("BRA",), {"duration_s": 2.0})):
        with pytest.raises(DomainError) as exc:
            profile_for(*args, **kw)
        msg = str(exc.value)
        assert args[0] in msg and "OpenSim" in msg, msg
        assert "pip install 'nseca[opensim]'" in msg and "activation file" in msg, msg
    # a missing model file is named as such, OpenSim or not
    with pytest.raises(FileFormatError, match=r"arm26\.osim: file: does not exist.*'arm26'"):
        profile_for("BIClong", tmp_path / "arm26.osim")
    # the motion's own checks come first
    with pytest.raises(ParameterError) as exc:
        profile_for("BIClong", end_deg=0.0)
    assert exc.value.field == "end_deg"


def test_default_profile_matches_the_paper_motion():
    p = default_profile()
    assert p.muscle == "BIClong" and p.coordinate_name == "r_elbow_flex"
    assert 100 <= p.n_samples <= 400
    assert p.duration == pytest.approx(4.0, abs=1e-12)
    # elbow 0° → 90° → 0° (paper §5.4)
    assert p.coordinate[0] == pytest.approx(0.0, abs=1e-9)
    assert p.coordinate[-1] == pytest.approx(0.0, abs=1e-9)
    assert p.coordinate.max() == pytest.approx(90.0, abs=1e-9)
    assert p.time[np.argmax(p.coordinate)] == pytest.approx(2.0, abs=1e-9)
    # docs/conventions.md, "BIClong": the fiber is about 0.149 m at elbow 0° (arm hanging).
    # OpenSim gives 0.1486 m at the floor activation 0.01 and 0.1484 m at the profile's
    # 0.03: 1 mm.
    assert p.fiber_length[0] == pytest.approx(0.149, abs=1e-3)
    # Same section: about 0.100 m at 90°; that is at activation 0.01 (OpenSim: 0.1006 m). With
    # the SO activation ≈ 0.23 at 90° the tendon stretches and the fiber is 0.0966 m, so
    # allow 5 mm here (the exact value is checked against OpenSim in the regeneration test).
    assert p.fiber_length[np.argmax(p.coordinate)] == pytest.approx(0.100, abs=5e-3)
    # The biceps works against gravity: its activation is higher with the elbow flexed
    # (mid-motion) than with the arm hanging at the ends, and peaks during flexion.
    i_peak = int(np.argmax(p.activation))
    assert 0.0 < p.time[i_peak] < 2.0
    assert p.activation[i_peak] > 3 * p.activation[0]
    # SO's activation floor in OpenSim 4.6
    assert p.activation.min() >= 0.01 - 1e-9
    assert any("minimum_activation 0 -> 0.01" in n for n in p.notes)


def test_profile_arrays_are_read_only():
    p = default_profile()
    with pytest.raises(ValueError):
        p.activation[0] = 0.5
    with pytest.raises(AttributeError):
        p.muscle = "x"  # frozen


def test_activation_at_interpolates_and_refuses_outside():
    p = _profile()
    assert p.activation_at(0.25) == pytest.approx(0.1 + 0.5 * 0.25, rel=1e-12)  # linear data
    with pytest.raises(DomainError, match=r"t = 1.5 s is outside.*\[0.0, 1.0\]"):
        p.activation_at(1.5)


# ---------------------------------------------------------------------- round trips
@pytest.mark.parametrize("suffix", [".csv", ".sto"])
def test_save_load_round_trip(tmp_path, suffix):
    p = default_profile()
    path = p.save(tmp_path / f"prof{suffix}")
    q = load_profile(path)
    assert q.muscle == p.muscle and q.coordinate_name == p.coordinate_name
    assert q.notes == p.notes and q.source == p.source
    # CSV keeps 10 significant digits (relative 5e-11); .sto 17 (exact).
    rtol = 1e-10 if suffix == ".csv" else 0.0
    for name in ("time", "activation", "fiber_length", "mt_length", "fiber_velocity",
                 "mt_velocity", "coordinate"):
        np.testing.assert_allclose(getattr(q, name), getattr(p, name), rtol=rtol, atol=1e-15)


def test_save_is_atomic_and_checks_suffix(tmp_path):
    with pytest.raises(ParameterError, match=r"\.csv or \.sto"):
        default_profile().save(tmp_path / "x.txt")
    assert list(tmp_path.iterdir()) == []


def test_loads_opensim_static_optimization_file():
    assert DATA.is_dir(), f"OpenSim test data missing: {DATA} (see its NOTICE.md)"
    p = load_profile(REF_ACT, muscle="BIClong")
    assert p.muscle == "BIClong" and p.fiber_length is None
    assert p.n_samples == 121
    # First BIClong value of OpenSim's reference file, as printed in it.
    assert p.activation[0] == pytest.approx(0.00660003280968077690, rel=1e-15)
    with pytest.raises(FileFormatError, match=r"could be a muscle's activation.*'BIClong'"):
        load_profile(REF_ACT)
    with pytest.raises(FileFormatError, match=r"no activation column for muscle 'XX'"):
        load_profile(REF_ACT, muscle="XX")


# ----------------------------------------------------------------------- bad inputs
CSV_HEAD = "# muscle: BIClong\ntime_s,activation,fiber_length_m\n"


@pytest.mark.parametrize(
    ("body", "element", "problem"),
    [
        ("time_s,activation,foo\n0,0.1,1\n1,0.2,2\n", "line 1: columns",
         "unknown column(s) ['foo']"),
        ("time_s,fiber_length_m\n0,0.1\n1,0.2\n", "line 1: columns",
         "missing required column(s) ['activation']"),
        (CSV_HEAD + "0,0.1,0.15\n1,1.2,0.14\n", "column 'activation', data row 2 (time 1.0 s)",
         "value 1.2 is not allowed: must be in [0, 1]"),
        (CSV_HEAD + "0,-0.1,0.15\n1,0.2,0.14\n", "column 'activation', data row 1 (time 0.0 s)",
         "value -0.1"),
        (CSV_HEAD + "0,0.1,0.15\n1,nan,0.14\n", "column 'activation', data row 2 (time 1.0 s)",
         "value nan is not allowed: must be finite"),
        (CSV_HEAD + "0,0.1,0.15\n0.5,0.1,0.15\n0.4,0.2,0.14\n", "column 'time_s', data row 3",
         "value 0.4 is not allowed: must be strictly increasing"),
        (CSV_HEAD + "0,0.1,0.15\n1,0.2,-0.14\n",
         "column 'fiber_length_m', data row 2 (time 1.0 s)",
         "must be > 0 m"),
        (CSV_HEAD + "0,0.1,0.15\n1,0.2,abc\n", "line 4, column 'fiber_length_m'",
         "'abc' is not a number"),
        (CSV_HEAD + "0,0.1,0.15\n1,0.2\n", "line 4", "2 values but 3 columns"),
        (CSV_HEAD, "data", "no data rows"),
        ("# only comments\n", "header", "no column header line"),
    ],
)
def test_bad_csv_names_file_column_and_value(tmp_path, body, element, problem):
    path = tmp_path / "bad.csv"
    path.write_text(body)
    with pytest.raises(FileFormatError) as exc:
        load_profile(path)
    assert str(path) in str(exc.value)
    assert exc.value.element == element
    assert problem in str(exc.value)


def test_bad_sto_activation_names_column(tmp_path):
    path = tmp_path / "bad.sto"
    path.write_text("x\nendheader\ntime\tBIClong\n0\t0.1\n0.1\t1.5\n")
    with pytest.raises(FileFormatError) as exc:
        load_profile(path, muscle="BIClong")
    assert exc.value.element == "column 'BIClong', data row 2 (time 0.1 s)"
    assert "1.5 is not allowed: must be in [0, 1]" in str(exc.value)


def test_wrong_suffix_and_wrong_muscle(tmp_path):
    with pytest.raises(FileFormatError, match=r"must end in \.csv, \.sto or \.mot"):
        load_profile(tmp_path / "a.txt")
    path = default_profile().save(tmp_path / "p.csv")
    with pytest.raises(FileFormatError, match="for 'BIClong', not 'BRA'"):
        load_profile(path, muscle="BRA")


@pytest.mark.parametrize(
    ("kw", "field", "allowed"),
    [
        ({"activation": np.full(11, 1.01)}, "activation[0]", "in [0, 1]"),
        ({"activation": np.full(10, 0.5)}, "activation", "1-D array of 11 values"),
        ({"time": np.zeros(11)}, "time[1]", "strictly increasing"),
        ({"fiber_length": np.full(11, np.nan)}, "fiber_length[0]", "finite"),
        ({"muscle": ""}, "muscle", "non-empty"),
    ],
)
def test_constructor_validation_names_field(kw, field, allowed):
    with pytest.raises(ParameterError) as exc:
        _profile(**kw)
    assert exc.value.field == field
    assert f"ActivationProfile.{field}" in str(exc.value) and allowed in str(exc.value)


# --------------------------------------------------------------------------- stroke
def test_stroke_check_on_default_profile():
    p = default_profile()
    lo, hi = float(p.fiber_length.min()), float(p.fiber_length.max())
    span = hi - lo
    res = validate_stroke(p, rest_length=lo, stroke=0.06)
    assert res.span == pytest.approx(span, rel=1e-12)
    assert res.excursion_min == pytest.approx(0.0, abs=1e-15)
    assert res.excursion_max == pytest.approx(span, rel=1e-12)
    assert res.margin == pytest.approx(0.0, abs=1e-15)  # the shortest length sits at x = 0
    # The paper's KSF50 potentiometer has 50 mm of stroke; BIClong's fiber travels about
    # 52 mm in this motion, so the check must refuse it before anything runs.
    assert span > 0.05
    with pytest.raises(DomainError, match=r"spans 0\.05\d+ m .* stroke is only 0\.05 m"):
        validate_stroke(p, rest_length=lo, stroke=0.05)


def test_stroke_interval_errors_name_time_and_length():
    p = _profile()  # fiber 0.15 → 0.10 m, musculotendon 0.42 → 0.37 m
    res = validate_stroke(p, 0.125, (-0.03, 0.03))
    assert (res.excursion_min, res.excursion_max) == pytest.approx((-0.025, 0.025))
    with pytest.raises(DomainError, match=r"fiber_length = 0\.15 m at t = 0 s .* beyond its "
                       r"stroke \[0, 0\.05\] m"):
        validate_stroke(p, 0.095, 0.05)  # span 0.05 m fits, but it is shifted by 5 mm
    with pytest.raises(DomainError, match=r"mt_length = 0\.37 m at t = 1 s"):
        validate_stroke(p, 0.38, 0.06, length="mt_length")
    with pytest.raises(DomainError, match="has no fiber_length trajectory"):
        validate_stroke(_profile(fiber_length=None), 0.1, 0.06)


@pytest.mark.parametrize(
    ("args", "field"),
    [((0.0, 0.05), "rest_length"), ((0.1, -0.05), "stroke"), ((0.1, (0.02, 0.01)), "stroke"),
     ((0.1, (1, 2, 3)), "stroke"), ((0.1, 0.05, "tendon"), "length")],
)
def test_stroke_bad_arguments(args, field):
    kwargs = {"length": args[2]} if len(args) == 3 else {}
    with pytest.raises(ParameterError) as exc:
        validate_stroke(_profile(), args[0], args[1], **kwargs)
    assert exc.value.field == field and "validate_stroke" in str(exc.value)


# --------------------------------------------------------------------------- motion
@settings(deadline=None, max_examples=40)
@given(st.sampled_from(["minimum_jerk", "raised_cosine"]), st.floats(0.0, 1.0))
def test_shape_is_a_smooth_monotone_move(shape, s):
    p, dp = shape_profile(np.array([0.0, s, 1.0]), shape)
    assert p[0] == 0.0 and p[2] == pytest.approx(1.0, abs=1e-15)
    assert 0.0 <= p[1] <= 1.0 and dp[1] >= 0.0
    # dp/ds against a central difference (step 1e-6: truncation ~1e-11, rounding ~1e-10)
    h = 1e-6
    if h <= s <= 1 - h:
        pp, _ = shape_profile(np.array([s - h, s + h]), shape)
        assert dp[1] == pytest.approx((pp[1] - pp[0]) / (2 * h), abs=1e-7)
    # symmetry of both moves: p(1 - s) = 1 - p(s)
    q, _ = shape_profile(np.array([1.0 - s]), shape)
    assert q[0] == pytest.approx(1.0 - p[1], abs=1e-12)


def test_minimum_jerk_closed_form_midpoint_speed():
    m = JointMotion("r_elbow_flex", 0.0, 90.0, 4.0, round_trip=True, rate_hz=50)
    t, q, qd = m.sample()
    assert t.shape == (201,) and q[100] == pytest.approx(90.0)
    # peak speed of a minimum-jerk move: 1.875 · amplitude / T (T = 2 s per half)
    assert qd.max() == pytest.approx(1.875 * 90.0 / 2.0, rel=1e-12)
    assert qd[50] == pytest.approx(1.875 * 90.0 / 2.0, rel=1e-12)
    np.testing.assert_allclose(q, q[::-1], atol=1e-12)  # the return retraces the move
    assert math.isclose(qd[0], 0.0, abs_tol=1e-12) and math.isclose(qd[-1], 0.0, abs_tol=1e-12)


@pytest.mark.parametrize(
    ("kw", "field"),
    [({"duration_s": 0.0}, "duration_s"), ({"end_deg": 0.0}, "end_deg"),
     ({"shape": "step"}, "shape"), ({"rate_hz": 0.5}, "rate_hz"),
     ({"start_deg": math.nan}, "start_deg"), ({"coordinate": ""}, "coordinate")],
)
def test_motion_bad_inputs(kw, field):
    base = {"coordinate": "r_elbow_flex", "start_deg": 0.0, "end_deg": 90.0, "duration_s": 4.0}
    base.update(kw)
    with pytest.raises(ParameterError) as exc:
        JointMotion(**base)
    assert exc.value.field == field and f"JointMotion.{field}" in str(exc.value)


# ------------------------------------------------------------------------------ CLI
def test_cli_default_json_and_out(tmp_path, capsys):
    out = tmp_path / "a.csv"
    assert main(["activation", "--json", "--out", str(out)]) == 0
    res = json.loads(capsys.readouterr().out)
    p = default_profile()
    assert res["summary"]["activation_peak"] == pytest.approx(float(p.activation.max()))
    assert res["out"] == str(out) and res["fixes"] == []
    np.testing.assert_allclose(load_profile(out).activation, p.activation, rtol=1e-10)


def test_cli_builtin_profile_of_any_arm26_muscle(capsys):
    assert main(["activation", "--muscle", "TRIlat", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["summary"]["muscle"] == "TRIlat"
    assert res["summary"]["activation_peak"] == pytest.approx(
        float(default_profile("TRIlat").activation.max()))
    assert main(["activation", "--muscle", "Nope"]) == 2
    err = capsys.readouterr().err
    assert "--muscle = 'Nope'" in err and "BICshort" in err and "--osim or --input" in err


def test_cli_reads_sto_and_refuses_motion_options_without_osim(capsys):
    assert DATA.is_dir(), f"OpenSim test data missing: {DATA} (see its NOTICE.md)"
    assert main(["activation", "--input", str(REF_ACT), "--muscle", "BRA", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["summary"]["muscle"] == "BRA"
    assert main(["activation", "--to", "45"]) == 2
    assert "--to = 45.0 is not allowed: must be used only with --osim" in capsys.readouterr().err
    assert main(["activation", "--out", "x.txt"]) == 2
    assert "--out = 'x.txt'" in capsys.readouterr().err
