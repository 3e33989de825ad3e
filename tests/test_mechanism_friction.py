"""Pulley friction (paper Eq. 19–21): the paper's fit, the documented low-force rule
(k1 clamped to [0, k1_max]: identity below the crossover), and the exact inverse."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from nseca.errors import DomainError, ParameterError
from nseca.mechanism import DEFAULT_MECHANISM, PulleyFriction

PAPER = PulleyFriction.paper()
U, V, W = -0.4077, -0.603, 0.247
EPS = np.finfo(float).eps


def test_paper_fit_values_and_dict():
    assert (PAPER.u, PAPER.v, PAPER.w) == (U, V, W)
    assert PulleyFriction.from_dict(PAPER.to_dict()) == PAPER
    assert PulleyFriction.from_dict({"u": U, "v": V, "w": W}) == PAPER  # k1_max optional
    assert PAPER.k1_max == 0.9


def test_crossover_of_the_paper_fit():
    """k1 = 0 at F_c1* = (−w/u)^(1/v) = (0.247/0.4077)^(−1/0.603) ≈ 2.2958 N (≈ 2.30 N in
    docs/conventions.md, "Reading: Eq. 19–21 at low force")."""
    f_star = (W / -U) ** (1 / V)
    assert PAPER.crossover_tension == pytest.approx(f_star, rel=1e-15)
    assert PAPER.crossover_tension == pytest.approx(2.2958, abs=1e-4)
    assert abs(PAPER.k1(PAPER.crossover_tension)) < 1e-15  # rounding of u·F^v + w
    assert PAPER.k1(0.99 * f_star) < 0 < PAPER.k1(1.01 * f_star)
    assert PAPER.saturation_tension is None  # k1 < w = 0.247 < k1_max for every force
    assert PAPER.k1(0.0) == -math.inf  # v < 0: k1 → −∞ as F_c1 → 0


def test_k1_is_eq20_and_effective_k1_clamps():
    f = np.array([0.1, 1.0, 2.0, 3.0, 10.0, 25.0, 100.0])
    np.testing.assert_allclose(PAPER.k1(f), U * f**V + W, rtol=1e-15)
    np.testing.assert_allclose(PAPER.effective_k1(f), np.clip(U * f**V + W, 0, 0.9), rtol=1e-15)
    assert PAPER.effective_k1(0.0) == 0.0


def test_forward_is_identity_below_crossover_and_eq19_above():
    low = np.linspace(0, PAPER.crossover_tension, 50)
    assert np.array_equal(PAPER.spring_side_tension(low), low)  # exactly: friction can't amplify
    assert np.array_equal(PAPER.compensate(low), low)
    high = np.array([2.5, 5.0, 20.0, 24.5, 60.0])
    fc = PAPER.spring_side_tension(high)
    # Eq. 19: k1 = (F_c1 − F_c)/F_c1 reproduces Eq. 20 above the crossover
    np.testing.assert_allclose((high - fc) / high, U * high**V + W, rtol=1e-13)
    # Eq. 21: F_c1 = F_c/(1 − k1(F_c1)), the implicit equation, holds for the solution
    f1 = PAPER.compensate(fc)
    np.testing.assert_allclose(f1, fc / (1 - (U * f1**V + W)), rtol=1e-14)


def test_forward_slope_and_monotonicity():
    """Closed-form slope 1 − w − (1 + v)·u·F^v above the crossover, 1 below; the map
    is strictly increasing on a dense log grid."""
    f = np.geomspace(1e-6, 1e4, 20001)
    fc = PAPER.spring_side_tension(f)
    assert np.all(np.diff(fc) > 0)
    above = f[f > PAPER.crossover_tension * 1.001]
    np.testing.assert_allclose(
        PAPER.dspring_side_tension(above), 1 - W - (1 + V) * U * above**V, rtol=1e-14
    )
    h = 1e-6 * above
    fd = (PAPER.spring_side_tension(above + h) - PAPER.spring_side_tension(above - h)) / (2 * h)
    np.testing.assert_allclose(PAPER.dspring_side_tension(above), fd, rtol=1e-8)  # FD error
    assert PAPER.dspring_side_tension(1.0) == 1.0


def test_round_trips_exact():
    """compensate ∘ spring_side_tension = id and the converse, to ≤ 1e-12 relative
    (measured: a few ulp), from 1 µN to 10 kN, across the kink at the crossover."""
    f1 = np.concatenate([np.geomspace(1e-6, 1e4, 4001), [PAPER.crossover_tension]])
    np.testing.assert_allclose(PAPER.compensate(PAPER.spring_side_tension(f1)), f1, rtol=1e-12)
    fc = np.geomspace(1e-6, 1e4, 4001)
    np.testing.assert_allclose(PAPER.spring_side_tension(PAPER.compensate(fc)), fc, rtol=1e-12)
    assert PAPER.compensate(0.0) == 0.0
    assert type(PAPER.compensate(3.0)) is float
    assert PAPER.compensate(np.ones((2, 3))).shape == (2, 3)


def test_compensation_with_the_default_mechanism():
    """Eq. 21 as the paper writes it: F_c1(ξ) = F_c(ξ)/(1 − k1), with F_c from Eq. 9–12."""
    xi = np.linspace(0, DEFAULT_MECHANISM.b, 31)
    fc = DEFAULT_MECHANISM.tension(xi)
    f1 = PAPER.compensate(fc)
    k1 = PAPER.effective_k1(f1)
    np.testing.assert_allclose(f1 * (1 - k1), fc, rtol=1e-13, atol=1e-300)
    assert np.all(f1 >= fc)  # compensation never lowers the estimate


def test_constant_and_saturating_fits():
    lin = PulleyFriction(u=0.0, v=-0.6, w=0.2)
    assert lin.crossover_tension is None
    assert lin.spring_side_tension(10.0) == pytest.approx(8.0, rel=1e-15)
    assert lin.compensate(8.0) == pytest.approx(10.0, rel=1e-15)
    # k1 = 0.5·F^0.1 grows past k1_max = 0.9 at F = 1.8^10 ≈ 357 N, then F_c = 0.1·F_c1
    # (slope 1 − 1.1·k1 stays > 0 up to k1_max: accepted)
    sat = PulleyFriction(u=0.5, v=0.1, w=0.0)
    assert sat.saturation_tension == pytest.approx(1.8**10, rel=1e-13)
    assert sat.spring_side_tension(1000.0) == pytest.approx(100.0, rel=1e-15)
    f1 = np.geomspace(1e-3, 1e4, 2001)
    assert np.all(np.diff(sat.spring_side_tension(f1)) > 0)
    np.testing.assert_allclose(sat.compensate(sat.spring_side_tension(f1)), f1, rtol=1e-12)


def test_non_monotone_fits_are_rejected_and_really_are_non_monotone():
    """u = 0.5, v = 2, w = 0: slope 1 − 3·u·F² < 0 once k1 > 1/3 (< k1_max): rejected."""
    with pytest.raises(ParameterError, match=r"PulleyFriction\.\(u, v, w\) = \(0\.5, 2\.0, 0\.0\)"):
        PulleyFriction(u=0.5, v=2.0, w=0.0)
    f = np.linspace(0.5, 1.3, 81)
    fc = f * (1 - np.clip(0.5 * f**2, 0, 0.9))  # the forward map it would have
    assert np.any(np.diff(fc) < 0)
    # k1 = 0.05·F^0.5 reaches 0.9 with slope 1 − 1.5·k1 < 0 beyond k1 = 2/3
    with pytest.raises(ParameterError, match="strictly increasing"):
        PulleyFriction(u=0.05, v=0.5, w=0.0)
    f = np.linspace(100, 300, 81)
    assert np.any(np.diff(f * (1 - np.clip(0.05 * f**0.5, 0, 0.9))) < 0)


@pytest.mark.parametrize(
    ("field", "bad"),
    [
        ("u", math.nan),
        ("v", math.inf),
        ("w", "0.2"),
        ("u", True),
        ("k1_max", 1.0),
        ("k1_max", 0.0),
        ("k1_max", -0.5),
    ],
)
def test_invalid_parameters(field, bad):
    d = {**PAPER.to_dict(), field: bad}
    with pytest.raises(ParameterError) as exc:
        PulleyFriction(**d)
    assert f"PulleyFriction.{field}" in str(exc.value) and repr(bad) in str(exc.value)


def test_from_dict_errors():
    with pytest.raises(ParameterError, match=r"PulleyFriction\.w .*<missing>"):
        PulleyFriction.from_dict({"u": U, "v": V})
    with pytest.raises(ParameterError, match=r"PulleyFriction\.x = 1"):
        PulleyFriction.from_dict({"u": U, "v": V, "w": W, "x": 1})


def test_domain_errors():
    with pytest.raises(DomainError, match=r"end_tension = -1\.0 N .*cannot push"):
        PAPER.spring_side_tension(-1.0)
    with pytest.raises(DomainError, match=r"spring_tension = nan N"):
        PAPER.compensate([1.0, math.nan])
    with pytest.raises(DomainError, match=r"end_tension = inf N"):
        PAPER.k1(math.inf)


fits = st.builds(
    lambda u, v, w: (u, v, w),
    st.floats(-2.0, 2.0),
    st.floats(-1.5, 1.5),
    st.floats(-0.5, 0.95),
)


@settings(deadline=None, max_examples=80)
@given(fit=fits)
def test_accepted_fits_are_monotone_and_invert_exactly(fit):
    """Soundness of the closed-form monotonicity rule: every accepted fit has a strictly
    increasing forward map (dense log grid) and an exact inverse (≤ 1e-12 relative)."""
    try:
        fr = PulleyFriction(*fit)
    except ParameterError:
        assume(False)
        return
    f1 = np.geomspace(1e-4, 1e4, 3001)
    fc = fr.spring_side_tension(f1)
    assert np.all(np.diff(fc) > 0)
    np.testing.assert_allclose(fr.compensate(fc), f1, rtol=1e-12)


def test_scalar_and_array_paths_agree():
    fc = np.concatenate([np.geomspace(1e-3, 100, 40), [PAPER.crossover_tension]])
    for name in ("k1", "effective_k1", "spring_side_tension", "dspring_side_tension", "compensate"):
        fn = getattr(PAPER, name)
        one = np.array([fn(float(v)) for v in fc])
        np.testing.assert_allclose(one, fn(fc), rtol=4 * EPS, err_msg=name)
    with pytest.raises(DomainError, match=r"spring_tension = -2\.0 N"):
        PAPER.compensate(-2.0)
    assert PAPER.compensate(np.float32(5.0)) == pytest.approx(PAPER.compensate(5.0), rel=1e-15)
