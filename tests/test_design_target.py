"""Design target and fit ranges: against closed forms, an independent series-equilibrium
solve (scipy brentq) and OpenSim 4.6 (the arm26 range table)."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

from nseca.design import (
    FALLBACK_PASSIVE_FORCE,
    FitRange,
    default_fit_range,
    parse_range,
    passive_force,
    rest_length,
)
from nseca.design.arm26_ranges import ARM26_LENGTHS
from nseca.errors import ParameterError
from nseca.muscle import ARM26_MUSCLES, get_muscle, load_osim
from shared_data import OPENSIM_DATA

DATA = OPENSIM_DATA
OSIM = DATA / "arm26.osim"


def thelen_fpe(l_norm, k_pe=4.0, e0=0.6):
    """Thelen's passive curve (docs/conventions.md, "Erratum: Eq. 8"), written out anew."""
    l_norm = np.asarray(l_norm, dtype=float)
    return np.where(l_norm > 1.0, np.expm1(k_pe * (l_norm - 1.0) / e0) / math.expm1(k_pe), 0.0)


@pytest.fixture(scope="module")
def biclong():
    return get_muscle("BIClong")


def test_fiber_target_is_thelen_passive_curve(biclong):
    dl = np.linspace(-0.01, 0.05, 61)
    f = passive_force(biclong, dl, "fiber")
    # closed form, identical up to rounding: 1e-12 relative + 1e-12 N
    np.testing.assert_allclose(f, 624.3 * thelen_fpe((0.1157 + dl) / 0.1157),
                               rtol=1e-12, atol=1e-12)
    assert rest_length(biclong, "fiber") == 0.1157


def test_musculotendon_target_solves_series_equilibrium(biclong):
    """Independent reference: fiber and tendon in series with pennation 0 — find the fiber
    length where F0·f_PE(l_f/l_opt) = tendon force of the strain (l_mt − l_f − l_ts)/l_ts
    by brentq on the library's curves (not its equilibrium solver)."""
    p = biclong.params
    l_s = rest_length(biclong, "musculotendon")
    assert l_s == pytest.approx(0.1157 + 0.2723, rel=1e-15)
    dl = np.array([0.0, 0.005, 0.015, 0.03, 0.04])
    got = passive_force(biclong, dl, "musculotendon")
    for d, f in zip(dl, got, strict=True):
        lmt = l_s + d

        def gap(lf, lmt=lmt):
            strain = (lmt - lf - p.tendon_slack_length) / p.tendon_slack_length
            return (p.max_isometric_force * float(thelen_fpe(lf / p.optimal_fiber_length))
                    - p.max_isometric_force * float(biclong.tendon_force_length(strain)))

        lf = brentq(gap, p.optimal_fiber_length, p.optimal_fiber_length + d + 1e-12,
                    xtol=1e-15) if d > 0 else p.optimal_fiber_length
        ref = p.max_isometric_force * float(thelen_fpe(lf / p.optimal_fiber_length))
        # equilibrium solver tolerance (~1e-10 N residual) dominates: 1e-7 relative
        assert f == pytest.approx(ref, rel=1e-7, abs=1e-8)
    # the tendon takes up part of the stretch, so the musculotendon curve is softer
    assert np.all(got[1:] < passive_force(biclong, dl[1:], "fiber"))


def test_arm26_table_against_opensim(tmp_path):
    assert OSIM.exists(), f"OpenSim test data missing: {DATA} (see its NOTICE.md)"
    import opensim

    opensim.Logger.setLevelString("error")
    opensim.Logger.removeFileSink()
    text = OSIM.read_text()
    text = re.sub(r"<minimum_activation>[^<]*<", "<minimum_activation>0.01<", text)
    text = re.sub(r"<min_control>[^<]*<", "<min_control>0.01<", text)
    (tmp_path / "arm26.osim").write_text(text)
    model = opensim.Model(str(tmp_path / "arm26.osim"))
    state = model.initSystem()
    coords = model.getCoordinateSet()
    muscles = model.getMuscles()
    mt_lengths: dict[str, list[float]] = {}
    fiber_lengths: dict[str, list[float]] = {}
    for deg, key in ((0, "fiber_length_at_0deg"), (90, "fiber_length_at_90deg")):
        coords.get("r_shoulder_elev").setValue(state, 0.0)
        coords.get("r_elbow_flex").setValue(state, math.radians(deg))
        for i in range(muscles.getSize()):
            muscles.get(i).setActivation(state, 0.01)
        model.equilibrateMuscles(state)
        for i in range(muscles.getSize()):
            m = muscles.get(i)
            # same OpenSim computation as the script: equal to OpenSim's tolerance, 1e-9
            assert ARM26_LENGTHS[m.getName()][key] == pytest.approx(m.getFiberLength(state),
                                                                   rel=1e-9)
            mt_lengths.setdefault(m.getName(), []).append(m.getLength(state))
            fiber_lengths.setdefault(m.getName(), []).append(m.getFiberLength(state))
    # the range ends the design uses (the sweep's maxima) are the motion's ends: each
    # muscle's length is monotone in the elbow angle over 0–90° in arm26
    for name, row in ARM26_LENGTHS.items():
        assert row["mt_length_max"] == pytest.approx(max(mt_lengths[name]), rel=1e-9)
        assert row["mt_length_min"] == pytest.approx(min(mt_lengths[name]), rel=1e-9)
        assert row["fiber_length_max"] == pytest.approx(max(fiber_lengths[name]), rel=1e-9)
    # docs/conventions.md, "BIClong": the fiber is about 0.149 m at 0° and 0.100 m at 90°
    # (to 1 mm)
    row = ARM26_LENGTHS["BIClong"]
    assert row["fiber_length_at_0deg"] == pytest.approx(0.149, abs=1e-3)
    assert row["fiber_length_at_90deg"] == pytest.approx(0.100, abs=1e-3)


def test_default_ranges_of_the_arm26_muscles():
    assert set(ARM26_LENGTHS) == set(ARM26_MUSCLES)
    bic = default_fit_range(get_muscle("BIClong"))
    assert bic.lo == 0.0
    assert bic.hi == ARM26_LENGTHS["BIClong"]["fiber_length_max"] - 0.1157
    assert bic.hi == pytest.approx(0.033, abs=5e-4)  # the brief's "0 to about 33 mm"
    assert "arm26" in bic.source
    mt = default_fit_range(get_muscle("BIClong"), "musculotendon")
    assert mt.hi == ARM26_LENGTHS["BIClong"]["mt_length_max"] - (0.1157 + 0.2723)
    for name in ("TRIlat", "TRImed"):  # never beyond l_opt between 0° and 90°: fallback
        m = get_muscle(name)
        assert ARM26_LENGTHS[name]["fiber_length_max"] < m.params.optimal_fiber_length
        fr = default_fit_range(m)
        assert fr.source.startswith("fallback") and "never extends" in fr.source
        # closed form of f_PE = 0.1: l/l_opt = 1 + ε0/k_PE·ln(1 + 0.1·(e^k_PE − 1))
        l_norm = 1 + 0.6 / 4 * math.log1p(FALLBACK_PASSIVE_FORCE * math.expm1(4.0))
        assert fr.hi == pytest.approx((l_norm - 1) * m.params.optimal_fiber_length, rel=1e-9)


def test_user_osim_muscle_uses_the_fallback(tmp_path):
    assert OSIM.exists(), f"OpenSim test data missing: {DATA} (see its NOTICE.md)"
    text = OSIM.read_text().replace("<optimal_fiber_length>0.1157</optimal_fiber_length>",
                                    "<optimal_fiber_length>0.1200</optimal_fiber_length>")
    path = tmp_path / "custom.osim"
    path.write_text(text)
    with pytest.warns(Warning):
        muscles = load_osim(path)
    fr = default_fit_range(muscles["BIClong"])
    assert "not an arm26 muscle" in fr.source
    f = float(passive_force(muscles["BIClong"], fr.hi))
    assert f == pytest.approx(0.1 * 624.3, rel=1e-9)  # brentq tolerance 1e-12


@pytest.mark.parametrize("text", ["abc", "0.03", "0.03:0.01", "-0.01:0.02", "nan:0.1",
                                  "0:inf", "0:x", "1:2:3", ""])
def test_malformed_range(text):
    with pytest.raises(ParameterError, match="range") as err:
        parse_range(text)
    assert repr(text) in str(err.value)


def test_fit_range_validation():
    with pytest.raises(ParameterError, match=r"FitRange\.hi = 0\.01"):
        FitRange(0.02, 0.01)
    with pytest.raises(ParameterError, match="lo"):
        FitRange(-0.001, 0.01)
    with pytest.raises(ParameterError, match="hi"):
        FitRange(0.0, float("nan"))


@settings(deadline=None, max_examples=40)
@given(lo=st.floats(0.0, 0.05), width=st.floats(1e-4, 0.05))
def test_parse_range_round_trip(lo, width):
    hi = lo + width
    fr = parse_range(f"{lo!r}:{hi!r}")
    assert (fr.lo, fr.hi) == (lo, hi)
    g = fr.grid(11)
    assert g[0] == lo and g[-1] == pytest.approx(hi, rel=1e-15) and np.all(np.diff(g) > 0)


def test_musculotendon_target_is_passive_despite_activation_floor(biclong):
    """A muscle fixed for OpenSim 4.6 (minimum_activation = 0.01) has the same passive
    target: zero force at the slack length, identical curve (the floor is removed)."""
    import dataclasses

    floored = dataclasses.replace(
        biclong, params=dataclasses.replace(biclong.params, minimum_activation=0.01))
    dl = np.linspace(0.0, 0.035, 8)
    got = passive_force(floored, dl, "musculotendon")
    assert got[0] == pytest.approx(0.0, abs=1e-9)
    np.testing.assert_array_equal(got, passive_force(biclong, dl, "musculotendon"))
