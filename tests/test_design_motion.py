"""The default fit range from the model's own motion (nseca.design.motion, design.ranges).

Against OpenSim 4.6 itself (the shipped arm26 table equals a fresh OpenSim sweep; a raw
OpenSim equilibrium written out here; the live sweep — OpenSim's path lengths, nseca's
fiber equilibrium — against both), the no-OpenSim table path (OpenSim hidden by patching
its importer), a user's .osim (a renamed, changed muscle gets its range from the motion),
the errors, and the command line's --coordinate/--from/--to.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
from types import SimpleNamespace

import numpy as np
import pytest

import nseca.activation.opensim_so as opensim_so
from nseca.cli import main
from nseca.design import FALLBACK_PASSIVE_FORCE, default_fit_range, passive_force
from nseca.design import motion as motion_mod
from nseca.design.motion import MotionSweep, sweep_muscle, tabulate
from nseca.errors import DomainError, ParameterError
from nseca.muscle import ARM26_MUSCLES, get_muscle, load_osim
from nseca.muscle.osim import BUILTIN_MODELS

ARM26 = BUILTIN_MODELS["arm26"]
TABLE = ARM26.parent / "arm26_sweeps.json"
HAVE_OPENSIM = opensim_so.opensim_available()
needs_opensim = pytest.mark.skipif(not HAVE_OPENSIM, reason="needs the opensim package")


def one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())


@pytest.fixture
def no_opensim(monkeypatch):
    """OpenSim's Python API as if it were not installed."""
    def missing():
        raise opensim_so.OpenSimUnavailableError("no module named 'opensim' (test)")

    monkeypatch.setattr(opensim_so, "import_opensim", missing)


@pytest.fixture(params=["opensim", "table"])
def path(request, monkeypatch):
    """Both ways to the arm26 motion: OpenSim itself, and the shipped table."""
    if request.param == "opensim":
        if not HAVE_OPENSIM:
            pytest.skip("needs the opensim package")
    else:
        request.getfixturevalue("no_opensim")
    return request.param


@pytest.fixture
def custom_osim(tmp_path):
    """arm26 with BIClong renamed MYbic and its fiber and tendon changed: l_opt 0.1157 →
    0.1250 m, l_ts 0.2723 → 0.2600 m (the path, so the musculotendon length, unchanged)."""
    text = ARM26.read_text()
    for old, new in (('<Thelen2003Muscle name="BIClong">', '<Thelen2003Muscle name="MYbic">'),
                     ("<optimal_fiber_length>0.1157</optimal_fiber_length>",
                      "<optimal_fiber_length>0.1250</optimal_fiber_length>"),
                     ("<tendon_slack_length>0.2723</tendon_slack_length>",
                      "<tendon_slack_length>0.2600</tendon_slack_length>")):
        assert text.count(old) == 1, old
        text = text.replace(old, new)
    p = tmp_path / "custom.osim"
    p.write_text(text)
    return p


def _custom_muscle(path):
    with pytest.warns(Warning):  # the file's old minimum_activation, reported
        return load_osim(path)["MYbic"]


# -- sweeps ------------------------------------------------------------------------------

def test_biclong_default_sweep(path):
    s = sweep_muscle("BIClong")
    assert isinstance(s, MotionSweep) and s.model == "arm26" and s.muscle == "BIClong"
    assert s.coordinate == "r_elbow_flex" and s.default_coordinate
    assert (s.from_deg, s.to_deg) == (0.0, 130.0)
    assert s.angle_deg.shape == s.fiber_length.shape == s.mt_length.shape == (131,)
    assert np.all(np.abs(np.diff(s.angle_deg)) <= 1.0 + 1e-12)
    assert (s.angle_deg[0], s.angle_deg[-1]) == (0.0, 130.0)
    # the fiber is longest with the elbow straight: 0.1486 m (docs/conventions.md,
    # "BIClong": about 0.149 m at 0°, to 1 mm)
    k = int(np.argmax(s.fiber_length))
    assert s.angle_deg[k] == 0.0 and s.fiber_length[k] == pytest.approx(0.14858, abs=1e-5)
    assert s.fiber_length[90] == pytest.approx(0.100, abs=1e-3)
    # BIClong crosses both joints; the elbow changes it most (MT 83.9 mm against 49.5 mm)
    ch = s.length_changes
    assert set(ch) == {"r_shoulder_elev", "r_elbow_flex"}
    assert ch["r_elbow_flex"] == pytest.approx(0.0839, abs=1e-4)
    assert ch["r_elbow_flex"] > ch["r_shoulder_elev"] > 0.04
    assert np.ptp(s.mt_length) == pytest.approx(ch["r_elbow_flex"], rel=1e-12)
    assert "(default coordinate: largest musculotendon length change" in s.source
    assert "r_elbow_flex 0–130°" in s.source and "activation 0.01" in s.source
    if path == "opensim":
        assert s.source.startswith("OpenSim 4.6 path lengths on arm26.osim with nseca's "
                                   "fiber equilibrium (nseca.muscle.Muscle.equilibrium)")
    else:
        assert s.source.startswith("nseca's shipped OpenSim 4.6 table for arm26")
    with pytest.raises(ValueError):  # the arrays are read-only (a cached sweep is shared)
        s.fiber_length[0] = 0.0


def test_default_coordinates_of_the_arm26_muscles(path):
    expected = {"BIClong": "r_elbow_flex", "BICshort": "r_elbow_flex", "BRA": "r_elbow_flex",
                "TRIlong": "r_shoulder_elev", "TRIlat": "r_elbow_flex",
                "TRImed": "r_elbow_flex"}
    for name, coord in expected.items():
        s = sweep_muscle(name)
        assert s.coordinate == coord, name
        crossed = {c for c, v in s.length_changes.items() if v > motion_mod.CROSSING_M}
        # TRIlat, TRImed and BRA cross the elbow only
        assert crossed == ({"r_elbow_flex"} if name in ("TRIlat", "TRImed", "BRA")
                           else {"r_elbow_flex", "r_shoulder_elev"}), name
    tri = sweep_muscle("TRIlong")
    assert (tri.from_deg, tri.to_deg, tri.angle_deg.size) == (-90.0, 180.0, 271)
    assert tri.length_changes["r_shoulder_elev"] == pytest.approx(0.0868, abs=1e-4)
    assert "r_shoulder_elev −90–180°" in tri.source


def test_explicit_coordinate_and_angles(path):
    s = sweep_muscle("BIClong", coordinate="r_elbow_flex", from_deg=0, to_deg=90)
    assert not s.default_coordinate and s.length_changes is None
    assert "default coordinate" not in s.source and "r_elbow_flex 0–90°" in s.source
    np.testing.assert_array_equal(s.angle_deg, np.arange(91.0))
    full = sweep_muscle("BIClong", coordinate="r_elbow_flex")
    np.testing.assert_allclose(s.fiber_length, full.fiber_length[:91], rtol=0, atol=1e-9)
    odd = sweep_muscle("BIClong", "arm26", "r_elbow_flex", 12.5, 77.25)
    assert odd.angle_deg[0] == 12.5 and odd.angle_deg[-1] == 77.25
    assert odd.angle_deg.size == 66 and np.all(np.diff(odd.angle_deg) <= 1.0)
    back = sweep_muscle("BIClong", coordinate="r_elbow_flex", from_deg=90, to_deg=0)
    np.testing.assert_allclose(back.fiber_length, s.fiber_length[::-1], rtol=0, atol=1e-9)
    shoulder = sweep_muscle("BIClong", coordinate="r_shoulder_elev", to_deg=0)
    assert (shoulder.from_deg, shoulder.to_deg) == (-90.0, 0.0)


@pytest.mark.parametrize(("kwargs", "field", "words"), [
    ({"muscle": "NoSuch"}, "muscle", ["TRIlong", "BIClong", "BRA", "arm26"]),
    ({"coordinate": "r_knee"}, "coordinate", ["r_shoulder_elev", "r_elbow_flex"]),
    ({"coordinate": "r_elbow_flex", "from_deg": -10}, "from_deg", ["-10", "[0, 130] deg"]),
    ({"coordinate": "r_elbow_flex", "to_deg": 131}, "to_deg", ["131", "[0, 130] deg"]),
    ({"from_deg": 200}, "from_deg", ["200", "r_elbow_flex", "[0, 130] deg"]),
    ({"coordinate": "r_shoulder_elev", "to_deg": 181}, "to_deg", ["[-90, 180] deg"]),
    ({"from_deg": math.nan}, "from_deg", ["nan"]),
    ({"to_deg": True}, "to_deg", ["True"]),
    ({"to_deg": "90"}, "to_deg", ["'90'"]),
    ({"from_deg": 30, "to_deg": 30}, "to_deg", ["30", "different"]),
])
def test_errors_name_the_field_and_what_exists(path, kwargs, field, words):
    kwargs = {"muscle": "BIClong", **kwargs}
    with pytest.raises(ParameterError) as exc:
        sweep_muscle(**kwargs)
    assert exc.value.field == field
    msg = one_line(exc.value)
    for w in words:
        assert w in msg, (w, msg)


def test_a_translational_or_locked_coordinate_is_refused():
    c = motion_mod._Coordinate
    model = SimpleNamespace(name="m.osim", coordinates={
        "knee": c("knee", True, 0.0, 120.0, 0.0, False),
        "tx": c("tx", False, math.nan, math.nan, 0.0, False),
        "wrist": c("wrist", True, -80.0, 80.0, 0.0, True)})
    with pytest.raises(ParameterError, match="rotational coordinate") as exc:
        motion_mod._coordinate(model, "tx")
    assert exc.value.field == "coordinate" and "knee" in one_line(exc.value)
    with pytest.raises(ParameterError, match="locked"):
        motion_mod._coordinate(model, "wrist")
    assert motion_mod._coordinate(model, "knee").hi_deg == 120.0


# -- the shipped table -------------------------------------------------------------------

def test_table_is_for_the_packaged_model_and_compact():
    doc = json.loads(TABLE.read_text())
    assert doc["model_sha256"] == hashlib.sha256(ARM26.read_bytes()).hexdigest()
    assert doc["muscles"] == list(ARM26_MUSCLES_IN_FILE)
    assert doc["activation"] == 0.01 and doc["max_step_deg"] == 1.0
    assert [(c["name"], c["range_deg"], c["angle_deg"]["n"]) for c in doc["coordinates"]] == [
        ("r_shoulder_elev", [-90.0, 180.0], 271), ("r_elbow_flex", [0.0, 130.0], 131)]
    for c in doc["coordinates"]:
        for key in ("fiber_length", "mt_length"):
            for v in c[key].values():
                assert all(round(x, 9) == x for x in v)  # rounded to 1e-9 m
    assert TABLE.stat().st_size < 80_000


#: arm26.osim's muscle order (the table keeps it).
ARM26_MUSCLES_IN_FILE = ("TRIlong", "TRIlat", "TRImed", "BIClong", "BICshort", "BRA")


@needs_opensim
def test_shipped_table_equals_a_fresh_opensim_sweep():
    fresh = tabulate("arm26")
    shipped = json.loads(TABLE.read_text())
    assert fresh["model_sha256"] == shipped["model_sha256"]
    assert fresh["muscles"] == shipped["muscles"]
    for a, b in zip(fresh["coordinates"], shipped["coordinates"], strict=True):
        assert {k: a[k] for k in ("name", "motion_type", "range_deg", "default", "locked",
                                  "angle_deg")} == \
            {k: b[k] for k in ("name", "motion_type", "range_deg", "default", "locked",
                               "angle_deg")}
        for key in ("fiber_length", "mt_length"):
            for m in shipped["muscles"]:
                # the same OpenSim computation, rounded to 1e-9 m
                np.testing.assert_allclose(a[key][m], b[key][m], rtol=0, atol=1e-9,
                                           err_msg=f"{a['name']} {key} {m}")


@needs_opensim
def test_table_against_a_raw_opensim_equilibrium(no_opensim, tmp_path):
    """Independent of nseca's sweep code: OpenSim's equilibrium written out here at a few
    poses, against the table path (OpenSim hidden from nseca)."""
    import opensim

    opensim.Logger.setLevelString("error")
    opensim.Logger.removeFileSink()
    text = ARM26.read_text()
    text = re.sub(r"<minimum_activation>[^<]*<", "<minimum_activation>0.01<", text)
    text = re.sub(r"<min_control>[^<]*<", "<min_control>0.01<", text)
    (tmp_path / "arm26.osim").write_text(text)
    model = opensim.Model(str(tmp_path / "arm26.osim"))
    state = model.initSystem()
    coords = model.getCoordinateSet()
    muscles = model.getMuscles()
    for shoulder, elbow in ((0, 0), (0, 90), (0, 130), (111, 0), (-90, 0)):
        coords.get("r_shoulder_elev").setValue(state, math.radians(shoulder))
        coords.get("r_elbow_flex").setValue(state, math.radians(elbow))
        for i in range(muscles.getSize()):
            muscles.get(i).setActivation(state, 0.01)
        model.equilibrateMuscles(state)
        for i in range(muscles.getSize()):
            m = muscles.get(i)
            if shoulder == 0:
                s = sweep_muscle(m.getName(), coordinate="r_elbow_flex")
                k = elbow
            else:
                if elbow != 0:
                    continue
                s = sweep_muscle(m.getName(), coordinate="r_shoulder_elev")
                k = shoulder + 90
            assert s.angle_deg[k] == (elbow if shoulder == 0 else shoulder)
            # OpenSim's own tolerance and the table's 1e-9 m rounding
            assert s.fiber_length[k] == pytest.approx(m.getFiberLength(state), abs=2e-9)
            assert s.mt_length[k] == pytest.approx(m.getLength(state), abs=2e-9)


@needs_opensim
def test_live_sweep_against_the_shipped_table():
    """The live sweep (OpenSim's path lengths, nseca's equilibrium) against the table
    (OpenSim's own equilibrium, rounded to 1e-9 m), every muscle × coordinate at every
    degree. Tolerances: musculotendon lengths 1e-9 m (the same path geometry; the
    table's rounding is ≤ 5e-10 m); fiber lengths 2e-9 m (that rounding plus the two
    equilibria's difference: nseca balances the forces to 1e-10·F0, OpenSim to its own
    tolerance; measured 7e-10 m in all, 4e-10 m against OpenSim unrounded)."""
    doc = json.loads(TABLE.read_text())
    for c in doc["coordinates"]:
        for m in doc["muscles"]:
            s = sweep_muscle(m, coordinate=c["name"])
            assert s.source.startswith("OpenSim 4.6 path lengths on arm26.osim"), m
            np.testing.assert_allclose(s.mt_length, c["mt_length"][m], rtol=0, atol=1e-9,
                                       err_msg=f"{c['name']} {m}")
            np.testing.assert_allclose(s.fiber_length, c["fiber_length"][m], rtol=0,
                                       atol=2e-9, err_msg=f"{c['name']} {m}")


@needs_opensim
def test_crossing_screen_and_length_changes():
    """Crossers are read over the full 1° grid: their changes are the table's (1e-9 m: its
    rounding); a coordinate a muscle does not cross changes it by nothing (≤ CROSSING_M
    between the screening angles; arm26's: rounding, < 1e-15 m)."""
    live = motion_mod._model("arm26")
    assert isinstance(live, motion_mod._LiveModel)
    table = motion_mod._table_model("arm26")
    for m in ARM26_MUSCLES_IN_FILE:
        got, ref = live.mt_changes(m), table.mt_changes(m)
        assert set(got) == set(ref) == {"r_shoulder_elev", "r_elbow_flex"}
        for c in got:
            if ref[c] > motion_mod.CROSSING_M:
                assert got[c] == pytest.approx(ref[c], abs=1e-9), (m, c)
            else:
                assert 0.0 <= got[c] < 1e-15, (m, c)
    # the screening reads every muscle at SCREEN_ANGLES angles, the full grid only the
    # crossers: BRA, TRIlat and TRImed do not cross the shoulder
    crossers = live._crossers("r_shoulder_elev")
    assert sorted(live.muscles[i] for i in crossers) == ["BIClong", "BICshort", "TRIlong"]
    assert all(row.size == 271 for row in crossers.values())
    idx = motion_mod._screen_index(271)
    assert idx.size == motion_mod.SCREEN_ANGLES == 9 and (idx[0], idx[-1]) == (0, 270)
    assert set(np.diff(idx)) <= {33, 34, 35}


@needs_opensim
def test_nseca_equilibrium_failure_falls_back_to_opensim_for_that_muscle(monkeypatch):
    """A muscle whose nseca equilibrium finds no solution gets OpenSim's own equilibrium
    (and says so); the other muscles keep nseca's."""
    from nseca.errors import ConvergenceError
    from nseca.muscle.model import Muscle

    motion_mod._live.cache_clear()
    real = Muscle.equilibrium

    def failing(self, mt_length, activation, *args, **kwargs):
        if self.params.name == "BRA":
            raise ConvergenceError("no equilibrium (test)")
        return real(self, mt_length, activation, *args, **kwargs)

    monkeypatch.setattr(Muscle, "equilibrium", failing)
    try:
        bra = sweep_muscle("BRA")
        bic = sweep_muscle("BIClong")
        assert bra.source.startswith("OpenSim 4.6 equilibrium on arm26.osim, r_elbow_flex")
        assert bic.source.startswith("OpenSim 4.6 path lengths on arm26.osim")
        shipped = json.loads(TABLE.read_text())["coordinates"][1]
        assert shipped["name"] == "r_elbow_flex"
        # OpenSim's computation: the table's, to its rounding
        np.testing.assert_allclose(bra.fiber_length, shipped["fiber_length"]["BRA"], rtol=0,
                                   atol=1e-9)
    finally:
        monkeypatch.undo()
        motion_mod._live.cache_clear()


@needs_opensim
def test_live_caches_stay_bounded(monkeypatch):
    """Many different motions: the per-motion caches are emptied at their bounds (made
    small here), and a sweep after that is the same."""
    monkeypatch.setattr(motion_mod, "_MAX_SWEEPS", 3)
    monkeypatch.setattr(motion_mod, "_MAX_MOTIONS", 2)
    monkeypatch.setattr(motion_mod, "_MAX_EQUILIBRIA", 2)
    motion_mod._live.cache_clear()
    try:
        live = motion_mod._model("arm26")
        first = sweep_muscle("BIClong", coordinate="r_elbow_flex", from_deg=0, to_deg=90)
        for k in range(8):
            sweep_muscle("BIClong", coordinate="r_elbow_flex", from_deg=k + 1, to_deg=90)
            assert len(live._sweeps) <= 3 and len(live._motions) <= 2
            live._opensim_equilibrium("r_elbow_flex", np.array([0.0, k + 1.0]))
            assert len(live._equilibria) <= 2
        again = sweep_muscle("BIClong", coordinate="r_elbow_flex", from_deg=0, to_deg=90)
        np.testing.assert_array_equal(again.fiber_length, first.fiber_length)
    finally:
        motion_mod._live.cache_clear()


def test_table_refuses_another_model(monkeypatch, no_opensim):
    motion_mod._read_table.cache_clear()
    motion_mod._table_model.cache_clear()
    monkeypatch.setattr(motion_mod, "_sha256", lambda p: "0" * 64)
    try:
        with pytest.raises(Exception, match="regenerate it with scripts/design_arm26_ranges"):
            sweep_muscle("BIClong")
    finally:
        monkeypatch.undo()
        motion_mod._read_table.cache_clear()
        motion_mod._table_model.cache_clear()


# -- default fit ranges ------------------------------------------------------------------

def test_default_ranges_of_the_arm26_muscles(path):
    bic = default_fit_range(get_muscle("BIClong"))
    assert bic.lo == 0.0 and bic.hi == pytest.approx(0.0329, abs=1e-4)  # as before: 32.9 mm
    s = sweep_muscle("BIClong")
    assert bic.hi == float(s.fiber_length.max()) - 0.1157  # no pennation: l_m − l_opt
    assert bic.source.startswith("arm26 motion: fiber 0.1157 -> 0.1486 m at r_elbow_flex 0°")
    assert s.source in bic.source
    mt = default_fit_range(get_muscle("BIClong"), "musculotendon")
    assert mt.hi == pytest.approx(float(s.mt_length.max()) - (0.1157 + 0.2723), abs=1e-15)
    # every muscle: with the default coordinate only TRImed never passes l_opt (over the
    # elbow's 0–130° its fiber reaches 0.1131 m < 0.1138 m); TRIlat does, at 130°
    for name in ARM26_MUSCLES:
        fr = default_fit_range(get_muscle(name))
        assert fr.source.startswith("fallback" if name == "TRImed" else "arm26 motion"), name
    tri = default_fit_range(get_muscle("TRIlong"))
    assert "r_shoulder_elev 111°" in tri.source and "projected on the tendon" in tri.source
    assert 0.055 < tri.hi < 0.065


def test_fallback_only_when_the_motion_never_extends_the_muscle(path):
    """Over the elbow's 0–90° TRIlat and TRImed stay shorter than l_opt: the range ends
    where the passive force reaches 0.1·F0, and the source says why."""
    kw = {"coordinate": "r_elbow_flex", "from_deg": 0, "to_deg": 90}
    for name in ("TRIlat", "TRImed"):
        m = get_muscle(name)
        s = sweep_muscle(name, **kw)
        assert s.fiber_length.max() < m.params.optimal_fiber_length
        fr = default_fit_range(m, **kw)
        assert fr.source.startswith(f"fallback: {name}'s fiber never extends beyond its "
                                    "rest length (l_opt = 0.1138 m)")
        assert "passive force is zero over the whole motion" in fr.source
        assert "r_elbow_flex 0–90°" in fr.source
        f = float(passive_force(m, fr.hi))
        assert f == pytest.approx(FALLBACK_PASSIVE_FORCE * m.params.max_isometric_force,
                                  rel=1e-9)
    for name in ("BIClong", "BICshort", "BRA", "TRIlong"):
        assert default_fit_range(get_muscle(name), **kw).source.startswith("arm26 motion")


def test_a_changed_muscle_is_not_given_the_models_fiber_lengths(path):
    import dataclasses

    bic = get_muscle("BIClong")
    longer = dataclasses.replace(bic, params=dataclasses.replace(
        bic.params, optimal_fiber_length=0.12))
    with pytest.raises(ParameterError) as exc:
        default_fit_range(longer)
    msg = one_line(exc.value)
    assert exc.value.field == "muscle" and "optimal_fiber_length 0.12" in msg
    assert "0.1157" in msg and "--range" in msg
    # the musculotendon length is the model's geometry: the name is enough
    assert default_fit_range(longer, "musculotendon").source.startswith("arm26 motion")
    # F0 does not set the fiber length in the sweep
    stronger = dataclasses.replace(bic, params=dataclasses.replace(
        bic.params, max_isometric_force=700.0))
    assert default_fit_range(stronger).hi == default_fit_range(bic).hi


# -- a user's model ----------------------------------------------------------------------

@needs_opensim
def test_user_osim_muscle_gets_its_range_from_the_motion(custom_osim):
    m = _custom_muscle(custom_osim)
    assert m.params.optimal_fiber_length == 0.125
    fr = default_fit_range(m)  # the model the muscle was read from
    assert fr.source.startswith("custom.osim motion: fiber 0.1250 -> ")
    assert "OpenSim 4.6 path lengths on custom.osim with nseca's fiber equilibrium" in fr.source
    s = sweep_muscle("MYbic", custom_osim)
    assert s.model == "custom.osim" and s.coordinate == "r_elbow_flex"
    assert fr.hi == float(s.fiber_length.max()) - 0.125
    # same path as BIClong's (mt unchanged), a longer fiber and shorter tendon
    ref = sweep_muscle("BIClong")
    np.testing.assert_allclose(s.mt_length, ref.mt_length, rtol=0, atol=1e-12)
    assert s.fiber_length.max() > ref.fiber_length.max() + 0.005
    assert default_fit_range(m, osim=custom_osim).hi == fr.hi
    # the built-in model has no MYbic: named, with what there is
    with pytest.raises(ParameterError, match="TRIlong") as exc:
        default_fit_range(m, osim="arm26")
    assert exc.value.field == "muscle"


def test_user_osim_without_opensim_needs_opensim_or_a_range(custom_osim, no_opensim):
    m = _custom_muscle(custom_osim)
    for call in (lambda: sweep_muscle("MYbic", custom_osim), lambda: default_fit_range(m)):
        with pytest.raises(DomainError) as exc:
            call()
        msg = one_line(exc.value)
        assert "custom.osim" in msg and "pip install 'nseca[opensim]'" in msg
        assert "--range LO:HI" in msg
    # the built-in model's sweeps ship with nseca, wherever its muscle came from
    with pytest.warns(Warning):
        builtin = load_osim("arm26")["BIClong"]
    assert default_fit_range(builtin).source.startswith(
        "arm26 motion: fiber 0.1157 -> 0.1486 m at r_elbow_flex 0°; nseca's shipped")


# -- the command line --------------------------------------------------------------------

def run(capsys, *argv):
    code = main(["design", *argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_cli_motion_flags(capsys, path):
    code, out, _ = run(capsys, "TRIlat", "--coordinate", "r_elbow_flex", "--from", "0",
                       "--to", "90", "--json", "--starts", "1")
    assert code == 0
    doc = json.loads(out)
    assert doc["range_source"].startswith("fallback: TRIlat's fiber never extends")
    code, out, _ = run(capsys, "BIClong", "--method", "l9")
    assert code == 0
    line = out.splitlines()[1]
    assert line.startswith("  fit range 0.00 mm to 32.88 mm (arm26 motion: fiber 0.1157")
    assert "default coordinate" in line


@pytest.mark.parametrize(("argv", "flag", "words"), [
    (["--range", "0:0.03", "--coordinate", "r_elbow_flex"], "--coordinate", ["--range"]),
    (["--range", "0:0.03", "--from", "10"], "--from", ["omitted with --range"]),
    (["--coordinate", "r_wrist"], "--coordinate", ["r_shoulder_elev, r_elbow_flex"]),
    (["--from", "-20"], "--from", ["-20", "r_elbow_flex", "[0, 130] deg"]),
    (["--coordinate", "r_shoulder_elev", "--to", "200"], "--to", ["[-90, 180] deg"]),
])
def test_cli_motion_errors_name_the_flag(capsys, argv, flag, words):
    code, out, err = run(capsys, "BIClong", *argv)
    assert code == 2 and out == "" and err.count("\n") == 1
    assert err.startswith(f"nseca design: error: {flag} = ")
    for w in words:
        assert w in err


def test_cli_all_needs_a_coordinate_for_angles(capsys):
    code, _, err = run(capsys, "--all", "--to", "90")
    assert code == 2 and "--to = 90.0" in err and "--coordinate" in err


def test_cli_user_osim_without_opensim(capsys, custom_osim, no_opensim):
    code, out, err = run(capsys, "MYbic", "--osim", str(custom_osim))
    assert code == 2 and out == ""
    assert "pip install 'nseca[opensim]'" in err and "--range LO:HI" in err
    code, out, _ = run(capsys, "MYbic", "--osim", str(custom_osim), "--range", "0:0.03",
                       "--starts", "1")
    assert code == 0 and "user (--range)" in out
