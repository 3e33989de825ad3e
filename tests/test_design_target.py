"""Design target and fit ranges: against closed forms and an independent series-equilibrium
solve (scipy brentq); the ranges from the model's motion against OpenSim are in
tests/test_design_motion.py."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

from nseca.design import (
    FALLBACK_PASSIVE_FORCE,
    FitRange,
    default_fit_range,
    fallback_extension,
    parse_range,
    passive_force,
    rest_length,
)
from nseca.errors import ParameterError
from nseca.muscle import get_muscle, load_osim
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


def test_default_ranges_of_the_arm26_muscles():
    bic = default_fit_range(get_muscle("BIClong"))
    assert bic.lo == 0.0
    assert bic.hi == pytest.approx(0.033, abs=5e-4)  # the brief's "0 to about 33 mm"
    assert bic.source.startswith("arm26 motion: fiber 0.1157 -> 0.1486 m")
    mt = default_fit_range(get_muscle("BIClong"), "musculotendon")
    assert mt.source.startswith("arm26 motion: musculotendon 0.3880 -> 0.4246 m")
    elbow = {"coordinate": "r_elbow_flex", "from_deg": 0, "to_deg": 90}
    for name in ("TRIlat", "TRImed"):  # never beyond l_opt between 0° and 90°: fallback
        m = get_muscle(name)
        fr = default_fit_range(m, **elbow)
        assert fr.source.startswith("fallback") and "never extends" in fr.source
        # the range ends where the target passive force (along the tendon, at the
        # actuator's map) is 0.1·F0 (brentq tolerance 1e-12)
        assert float(passive_force(m, fr.hi)) == pytest.approx(
            FALLBACK_PASSIVE_FORCE * m.params.max_isometric_force, rel=1e-9)
    # without pennation the closed form of f_PE = 0.1: l/l_opt = 1 + ε0/k_PE·ln(1 + 0.1·
    # (e^k_PE − 1)) (BIClong's fallback, were its motion never to stretch it)
    bic = get_muscle("BIClong")
    l_norm = 1 + 0.6 / 4 * math.log1p(FALLBACK_PASSIVE_FORCE * math.expm1(4.0))
    assert fallback_extension(bic) == pytest.approx((l_norm - 1) * 0.1157, rel=1e-9)


def test_user_osim_muscle_gets_the_range_of_its_own_model(tmp_path):
    assert OSIM.exists(), f"OpenSim test data missing: {DATA} (see its NOTICE.md)"
    pytest.importorskip("opensim")
    text = OSIM.read_text().replace("<optimal_fiber_length>0.1157</optimal_fiber_length>",
                                    "<optimal_fiber_length>0.1200</optimal_fiber_length>")
    path = tmp_path / "custom.osim"
    path.write_text(text)
    with pytest.warns(Warning):
        muscles = load_osim(path)
    fr = default_fit_range(muscles["BIClong"])  # custom.osim's motion, not arm26's
    assert fr.source.startswith("custom.osim motion: fiber 0.1200 -> ")
    assert "OpenSim 4.6 path lengths on custom.osim with nseca's fiber equilibrium" in fr.source
    # the built-in arm26's BIClong is another muscle: refused, not given its lengths
    with pytest.raises(ParameterError, match=r"optimal_fiber_length 0\.12"):
        default_fit_range(muscles["BIClong"], osim="arm26")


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
