"""The continuous constrained design: better than the L9 test, constraints honoured,
deterministic, reproducible from its TOML file, clear errors before any work."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nseca.design import (
    DesignBounds,
    FitRange,
    evaluate_fit,
    l9_test,
    load_design,
    optimize_design,
    parse_envelope,
    passive_force,
    size_tradeoff,
)
from nseca.design import optimize as optimize_mod
from nseca.design.optimize import default_bounds, fit_mechanism
from nseca.errors import DomainError, ParameterError
from nseca.mechanism import TriangularSpringMechanism
from nseca.muscle import get_muscle


@pytest.fixture(scope="module")
def biclong():
    return get_muscle("BIClong")


@pytest.fixture(scope="module")
def l9(biclong):
    return l9_test(biclong)


@pytest.fixture(scope="module")
def realistic(biclong):
    return optimize_design(biclong, bounds=DesignBounds.realistic())


def test_optimizer_beats_l9_under_table1_bounds(biclong, l9):
    d = optimize_design(biclong, bounds=DesignBounds.table1())
    assert d.rmse < l9.best_group.metrics.rmse
    m = d.mechanism
    assert 3750 <= m.k <= 4250 and 0.01 <= m.a <= 0.02 and 0.02 <= m.b <= 0.03 and m.c == 0.01
    assert d.covers_range and d.stroke >= d.fit_range.hi
    # independent check of optimality: no point of a 9×9×9 grid over Table 1's box that
    # covers the range does better (exact metrics on both sides)
    dl = d.fit_range.grid()
    tf = passive_force(biclong, dl)
    grid = itertools.product(np.linspace(3750, 4250, 9), np.linspace(0.01, 0.02, 9),
                             np.linspace(0.02, 0.03, 9))
    best_grid = min(evaluate_fit(TriangularSpringMechanism(k, a, b, 0.01), dl, tf).rmse
                    for k, a, b in grid)
    assert d.rmse <= best_grid * (1 + 1e-6)


def test_optimizer_3x_better_with_realistic_envelope(realistic, l9):
    m = realistic.mechanism
    assert m.k <= 20000 and m.a <= 0.05 and m.b <= 0.05 and m.a >= 0.01
    assert 3 * realistic.rmse <= l9.best_group.metrics.rmse
    assert realistic.max_error < l9.best_group.metrics.max_error
    assert realistic.r_squared > 0.99
    assert "a_max" in realistic.active_constraints  # a wider triangle always helps here


def test_design_file_round_trip_reproduces_the_curve(realistic, tmp_path, biclong):
    path = realistic.save(tmp_path / "design.toml")
    loaded = load_design(path)
    assert loaded.mechanism == realistic.mechanism  # bit-identical floats
    assert loaded.to_dict() == realistic.to_dict()
    dl = np.linspace(0.0, realistic.fit_range.hi, 1001)
    np.testing.assert_array_equal(loaded.mechanism.tension_from_extension(dl),
                                  realistic.mechanism.tension_from_extension(dl))
    again = evaluate_fit(loaded.mechanism, loaded.fit_range.grid(),
                         passive_force(biclong, loaded.fit_range.grid()))
    assert again.rmse == realistic.rmse and again.max_error == realistic.max_error


def test_deterministic_for_a_seed(biclong, realistic):
    again = optimize_design(biclong, bounds=DesignBounds.realistic(), seed=0)
    assert again.mechanism == realistic.mechanism
    other = optimize_design(biclong, bounds=DesignBounds.realistic(), seed=7, n_starts=2)
    # a different seed finds the same optimum (to the optimizer's tolerance, 1e-4 rel)
    assert other.rmse == pytest.approx(realistic.rmse, rel=1e-4)


def test_constraints_are_honoured(biclong):
    fr = FitRange(0.0, 0.03)
    tf_max = float(passive_force(biclong, 0.03))
    cap = 0.9 * tf_max
    d = optimize_design(biclong, fr, bounds=DesignBounds.realistic(capacity=cap))
    assert d.peak_force <= cap * (1 + 1e-6) and "capacity" in d.active_constraints
    d = optimize_design(biclong, fr, bounds=DesignBounds.realistic(max_deflection=0.02))
    m = d.mechanism
    deflection = m.b - float(m.xi_from_extension(0.03))
    assert deflection <= 0.02 * (1 + 1e-6) and "max_deflection" in d.active_constraints
    d = optimize_design(biclong, fr, bounds=DesignBounds.realistic(height_max=0.04))
    assert d.b + d.c <= 0.04 * (1 + 1e-9) and "height_max" in d.active_constraints
    d = optimize_design(biclong, fr, bounds=DesignBounds.realistic(c_min=0.005, c_max=0.02))
    assert 0.005 <= d.c <= 0.02 and d.stroke >= 0.03


def test_unreachable_range_detected_before_optimizing(biclong):
    # Table 1's largest stroke: a = 0.01, b = 0.03, c = 0.01 (closed form of Eq. 14)
    s = math.hypot(0.01, 0.03) + math.hypot(0.01, 0.04) - 0.01 - math.hypot(0.01, 0.01)
    with pytest.raises(DomainError, match="beyond every stroke") as err:
        optimize_design(biclong, FitRange(0.0, 0.06), bounds=DesignBounds.table1())
    assert f"{s!r}"[:8] in str(err.value)
    assert DesignBounds.table1().max_stroke()[0] == pytest.approx(s, rel=1e-14)


def test_impossible_bounds():
    with pytest.raises(ParameterError, match=r"DesignBounds\.a_min = -0\.01"):
        DesignBounds(a_min=-0.01)
    with pytest.raises(ParameterError, match=r"k_max = 100\.0.*k_min"):
        DesignBounds(k_min=3000.0, k_max=100.0)
    with pytest.raises(ParameterError, match="height_max"):
        DesignBounds(height_max=0.01)  # b_min + c_min = 0.015 m cannot fit
    with pytest.raises(ParameterError, match="b_max"):
        DesignBounds(b_max=float("nan"))
    with pytest.raises(ParameterError, match="envelope"):
        parse_envelope("huge")
    with pytest.raises(ParameterError, match="wide"):
        parse_envelope("wide=3")
    with pytest.raises(ParameterError, match="k_max"):
        parse_envelope("table1,k_max=abc")
    b = parse_envelope("table1,capacity=100,c=0.012")
    assert (b.k_max, b.capacity, b.c_min, b.c_max) == (4250.0, 100.0, 0.012, 0.012)


def test_size_tradeoff(biclong, realistic, l9):
    r = size_tradeoff(biclong, sizes=(0.03, 0.045, 0.06))
    rows = r.rows
    assert not rows[0].feasible and math.isinf(rows[0].rmse)
    assert rows[0].stroke < r.fit_range.hi and "largest stroke" in rows[0].reason
    assert rows[1].feasible and rows[2].feasible
    assert rows[2].rmse < rows[1].rmse  # a larger envelope cannot be worse
    for row in rows[1:]:
        assert row.a <= row.size * (1 + 1e-12) and row.b + row.c <= row.size * (1 + 1e-9)
    assert "infeasible" in r.table()
    assert r.to_dict()["rows"][0]["feasible"] is False


@settings(deadline=None, max_examples=6)
@given(lo=st.floats(0.0, 0.01), hi=st.floats(0.015, 0.045))
def test_optimizer_no_worse_than_group7_for_any_range(biclong, lo, hi):
    """Property: group 7 (4250, 0.01, 0.03, 0.01) lies inside the realistic bounds and
    covers every range up to its 48.7 mm stroke, so the optimum cannot be worse."""
    fr = FitRange(lo, hi)
    d = optimize_design(biclong, fr, n_starts=2)
    g7 = evaluate_fit(TriangularSpringMechanism.paper_group7(), fr.grid(),
                      passive_force(biclong, fr.grid()))
    assert d.covers_range and d.stroke >= hi
    # parametric objective vs exact metric: 1e-6 relative slack
    assert d.rmse <= g7.rmse * (1 + 1e-6)


def test_bad_optimizer_arguments(biclong):
    with pytest.raises(ParameterError, match="seed = -1"):
        optimize_design(biclong, seed=-1)
    with pytest.raises(ParameterError, match="n_starts = 0"):
        optimize_design(biclong, n_starts=0)
    with pytest.raises(ParameterError, match="target = 'tendon'"):
        optimize_design(biclong, target="tendon")


#: The previous optimizer's answers on the default bounds (commit 2958092: SLSQP over the
#: scaled (k, a, b) with finite differences and the curve interpolated on a ξ grid), RMSE
#: [N] over these ranges (each muscle's default range to 0.01 mm): the variable-projection
#: optimizer must do at least as well on every one.
PREVIOUS_RMSE = [
    ("BIClong", 0.03288, 1.033399935799099),
    ("BICshort", 0.01592, 0.10933776034373396),
    ("BRA", 0.00773, 0.024929688135038378),
    ("TRIlong", 0.05939, 21.126701863958758),
    ("TRIlat", 0.00429, 0.011377728982690311),
    ("TRImed", 0.032, 0.9534709365186294),
]


@pytest.mark.parametrize(("name", "hi", "previous"), PREVIOUS_RMSE)
def test_no_worse_than_the_previous_optimizer(name, hi, previous):
    d = optimize_design(get_muscle(name), FitRange(0.0, hi))
    assert d.covers_range and d.rmse <= previous


def test_spring_rate_on_two_bounds_at_once():
    """k_max and the capacity both hold k (the kink of the reduced problem, finished by the
    polish): both reported, the capacity honoured, better than the previous optimizer's
    6.269786 N (which stopped short of the capacity)."""
    tri = get_muscle("TRIlong")
    b = default_bounds().replace(k_max=2000.0, capacity=80.0)
    d = optimize_design(tri, FitRange(0.0, 0.04), bounds=b)
    assert {"k_max", "capacity", "sensor_travel"} <= set(d.active_constraints)
    assert d.mechanism.k == pytest.approx(2000.0, rel=1e-12)
    assert d.peak_force <= 80.0 * (1 + 1e-9)
    assert d.rmse < 6.2697


def test_answer_on_a_bound_is_exactly_the_bound(biclong):
    """A variable that ends within 1e-9 (scaled) of its bound is put on it: Table 1's
    corner for BICshort is (3750, 0.01, 0.03, 0.01) exactly."""
    d = optimize_design(get_muscle("BICshort"), FitRange(0.0, 0.0159),
                        bounds=DesignBounds.table1())
    assert d.mechanism == TriangularSpringMechanism(3750.0, 0.01, 0.03, 0.01)
    assert d.active_constraints == ("k_min", "a_min", "b_max")


def _central(f, x, h=1e-7):
    return np.array([(f(x + h * e) - f(x - h * e)) / (2 * h) for e in np.eye(x.size)]).T


@pytest.mark.parametrize("bounds", [
    default_bounds(),
    DesignBounds.realistic(c_min=0.005, c_max=0.02, max_deflection=0.02, height_max=0.06),
    default_bounds().replace(c_min=0.005, c_max=0.02, capacity=20.0),
])
def test_exact_gradients(biclong, bounds):
    """The reduced and the full problem's gradients against central differences, at points
    where the best k is free and where it sits on a bound."""
    dl = FitRange(0.0, 0.033).grid()
    prob = optimize_mod._Problem(dl, passive_force(biclong, dl), bounds)
    rng = np.random.default_rng(3)
    for x in rng.uniform(0.05, 0.95, (4, len(prob.names))):
        np.testing.assert_allclose(prob.objective_grad(x), _central(prob.objective, x),
                                   rtol=1e-5, atol=1e-6)
        np.testing.assert_allclose(prob.constraints_jac(x), _central(prob.constraints, x),
                                   rtol=1e-5, atol=1e-6)
        z = prob.full_start(x)
        z[0] = min(max(z[0], 0.05), 0.95)
        np.testing.assert_allclose(prob.full_objective_grad(z),
                                   _central(prob.full_objective, z), rtol=1e-5, atol=1e-6)
        np.testing.assert_allclose(prob.full_constraints_jac(z),
                                   _central(prob.full_constraints, z), rtol=1e-5, atol=1e-6)


def test_closed_form_curve_is_the_mechanisms(biclong):
    """The optimizer's unchecked closed forms (ξ(Δl), F_c, the stroke) against the
    mechanism's API."""
    dl = FitRange(0.0, 0.04).grid()
    for a, b, c in ((0.01, 0.03, 0.01), (0.05, 0.048, 0.01), (0.02, 0.005, 0.02)):
        cv = optimize_mod._Curve(a, b, c, dl, passive_force(biclong, dl), default_bounds())
        mech = TriangularSpringMechanism(cv.k, a, b, c)
        assert cv.stroke == pytest.approx(mech.stroke, rel=1e-14)
        inside = dl <= mech.stroke
        np.testing.assert_allclose(cv.k * cv.g[inside],
                                   mech.tension_from_extension(dl[inside]), rtol=1e-11)
        np.testing.assert_allclose(cv.g[~inside], cv.g0, rtol=1e-14)  # held at the peak


def test_cost_of_a_design(biclong, monkeypatch):
    """About 60–150 curve evaluations per design with the default 4 starts (the previous
    optimizer: ≈ 1400): guards the speed without timing it."""
    count = [0]
    init = optimize_mod._Curve.__init__

    def counted(self, *args, **kwargs):
        count[0] += 1
        init(self, *args, **kwargs)

    monkeypatch.setattr(optimize_mod._Curve, "__init__", counted)
    dl = FitRange(0.0, 0.03288).grid()
    fit_mechanism(dl, passive_force(biclong, dl))
    assert count[0] <= 300
