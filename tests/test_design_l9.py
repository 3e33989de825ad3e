"""The L9(3⁴) orthogonal test (paper §3.3, Table 1) and the fit metrics, against an
independent evaluation of the mechanism: Eq. 14 inverted with scipy brentq and Eq. 9–12
(F_c = k(b − ξ)/(cos α + cos β)) written out here."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

from nseca.design import L9_ARRAY, TABLE1_LEVELS, evaluate_fit, l9_test, passive_force
from nseca.mechanism import TriangularSpringMechanism
from nseca.muscle import get_muscle


def stroke(k, a, b, c):
    """Eq. 14 at ξ = 0."""
    return math.hypot(a, b) + math.hypot(a, b + c) - a - math.hypot(a, c)


def tension_at_extension(k, a, b, c, dl):
    """Independent: solve Eq. 14 for ξ with brentq, then Eq. 9–12."""
    s0 = math.hypot(a, b) + math.hypot(a, b + c)
    if dl == 0:
        return 0.0
    xi = brentq(lambda x: s0 - math.hypot(a, x) - math.hypot(a, x + c) - dl, 0.0, b,
                xtol=1e-15, rtol=1e-15)
    return k * (b - xi) / (xi / math.hypot(a, xi) + (xi + c) / math.hypot(a, xi + c))


@pytest.fixture(scope="module")
def biclong():
    return get_muscle("BIClong")


@pytest.fixture(scope="module")
def l9(biclong):
    return l9_test(biclong)


def test_standard_l9_array_is_orthogonal():
    rows = np.array(L9_ARRAY)
    assert rows.shape == (9, 4)
    assert [tuple(r[:3]) for r in rows] == [(1, 1, 1), (1, 2, 2), (1, 3, 3), (2, 1, 2),
                                            (2, 2, 3), (2, 3, 1), (3, 1, 3), (3, 2, 1),
                                            (3, 3, 2)]
    for i, j in itertools.combinations(range(4), 2):  # every level pair exactly once
        assert sorted(zip(rows[:, i], rows[:, j], strict=True)) == \
            sorted(itertools.product((1, 2, 3), repeat=2))


def test_l9_reproduces_table1_structure(l9):
    assert [g.group for g in l9.groups] == list(range(1, 10))
    for g, row in zip(l9.groups, L9_ARRAY, strict=True):
        m = g.mechanism
        assert (m.k, m.a, m.b, m.c) == (TABLE1_LEVELS["k"][row[0] - 1],
                                        TABLE1_LEVELS["a"][row[1] - 1],
                                        TABLE1_LEVELS["b"][row[2] - 1], 0.01)
    g7 = l9.groups[6].mechanism
    # row 7 = (3, 1, 3): docs/conventions.md, "Erratum: Table 1 and group 7"
    assert g7 == TriangularSpringMechanism.paper_group7()
    assert l9.paper_stated.mechanism == TriangularSpringMechanism.paper_stated()


def test_l9_metrics_against_independent_evaluation(biclong, l9):
    dl = l9.extension
    target = 624.3 * np.where(dl > 0, np.expm1(4 * (dl / 0.1157) / 0.6) / math.expm1(4), 0)
    np.testing.assert_allclose(l9.target_force, target, rtol=1e-12, atol=1e-12)
    rmses = {}
    for g in (*l9.groups, l9.paper_stated):
        m = g.mechanism
        s = stroke(m.k, m.a, m.b, m.c)
        assert g.metrics.stroke == pytest.approx(s, rel=1e-13)  # same formula, rounding only
        assert g.metrics.covers_range == (s >= dl[-1])
        inside = dl <= s
        f = np.array([tension_at_extension(m.k, m.a, m.b, m.c, x) for x in dl[inside]])
        err = f - target[inside]
        ref = math.sqrt(np.mean(err**2))
        # brentq to 1e-15 vs the library's Newton to ~1e-12: agree to 1e-9 relative
        assert g.metrics.rmse_covered == pytest.approx(ref, rel=1e-9)
        assert g.metrics.max_error_covered == pytest.approx(np.max(np.abs(err)), rel=1e-9)
        if s >= dl[-1]:
            assert g.metrics.rmse == g.metrics.rmse_covered
            rmses[g.group] = ref
        else:  # the hard stop: no force beyond the stroke, error unbounded, flagged
            assert math.isinf(g.metrics.rmse) and math.isinf(g.metrics.max_error)
            assert g.metrics.covered_fraction == pytest.approx(s / dl[-1], rel=1e-12)
    rmses.pop(0, None)
    assert l9.best == min(rmses, key=rmses.get)
    assert l9.best_covers_range


def test_paper_stated_set_does_not_cover_biclong_range(l9):
    """The paper's stated (4250, 0.025, 0.025, 0.01) is not a Table 1 level set
    (docs/conventions.md, "Erratum: Table 1 and group 7"). Its stroke (26.4 mm) ends
    before BIClong's 32.9 mm range; group 7 of the standard array covers it."""
    ps = l9.paper_stated
    assert ps.mechanism.a not in TABLE1_LEVELS["a"]
    assert ps.metrics.stroke == pytest.approx(stroke(4250, 0.025, 0.025, 0.01), rel=1e-13)
    assert not ps.metrics.covers_range and math.isinf(ps.metrics.rmse)
    assert l9.groups[6].metrics.covers_range
    # even over the part it covers, the stated set fits worse than every covering group
    worst_covering = max(g.metrics.rmse for g in l9.groups if g.metrics.covers_range)
    assert ps.metrics.rmse_covered > worst_covering
    d = l9.to_dict()
    assert d["best"] == l9.best and len(d["groups"]) == 9
    assert d["paper_stated"]["covers_range"] is False


def test_l9_design_result(l9):
    d = l9.to_design()
    assert d.mechanism == l9.best_group.mechanism and d.method == f"l9 group {l9.best}"
    assert d.rmse == l9.best_group.metrics.rmse
    short = l9.to_design(1)
    assert not short.covers_range and short.notes


mechanisms = st.builds(TriangularSpringMechanism, k=st.floats(500.0, 2e4),
                       a=st.floats(0.005, 0.06), b=st.floats(0.005, 0.06),
                       c=st.floats(0.005, 0.03))


@settings(deadline=None, max_examples=30)
@given(m=mechanisms, frac=st.floats(0.1, 1.0))
def test_a_mechanism_fits_its_own_curve(m, frac):
    """Identity: a mechanism matches its own tension curve (RMSE ≈ 0, R² = 1)."""
    dl = np.linspace(0.0, frac * m.stroke, 51)
    xi = np.array([brentq(lambda x, d=d: m.extension(x) - d, 0.0, m.b, xtol=1e-16)
                   for d in dl])
    target = m.tension(xi)
    r = evaluate_fit(m, dl, target)
    assert r.covers_range and r.covered_fraction == 1.0
    # both sides are the same curve; inverse errors ~1e-12 relative of the peak
    assert r.rmse <= 1e-9 * m.peak_tension and r.max_error <= 1e-9 * m.peak_tension
    assert r.r_squared == pytest.approx(1.0, abs=1e-12)
    assert r.peak_force == pytest.approx(float(target[-1]), rel=1e-9)


def test_musculotendon_target_l9(biclong):
    r = l9_test(biclong, target="musculotendon")
    assert r.target == "musculotendon"
    np.testing.assert_array_equal(r.target_force,
                                  passive_force(biclong, r.extension, "musculotendon"))
    assert 1 <= r.best <= 9


def test_evaluate_design_matches_l9_group(biclong, l9):
    from nseca.design import evaluate_design

    d = evaluate_design(TriangularSpringMechanism.paper_group7(), biclong)
    assert d.rmse == l9.groups[6].metrics.rmse and d.covers_range
    s = evaluate_design(TriangularSpringMechanism.paper_stated(), biclong)
    assert not s.covers_range and "does not cover" in s.notes[0]


def test_range_analysis(l9):
    ra = l9.range_analysis()
    scores = {g.group: g.metrics.rmse_covered for g in l9.groups}
    # K_k1 = mean over groups 1–3 (k level 1), K_a1 over groups 1, 4, 7, K_b1 over 1, 6, 8
    assert ra["k"]["level_means"][0] == pytest.approx(np.mean([scores[i] for i in (1, 2, 3)]),
                                                      rel=1e-15)
    assert ra["a"]["level_means"][0] == pytest.approx(np.mean([scores[i] for i in (1, 4, 7)]),
                                                      rel=1e-15)
    assert ra["b"]["level_means"][0] == pytest.approx(np.mean([scores[i] for i in (1, 6, 8)]),
                                                      rel=1e-15)
    for f in "kab":
        means = ra[f]["level_means"]
        assert ra[f]["range"] == max(means) - min(means)
        assert means[ra[f]["best_level"] - 1] == min(means)
    assert sorted(ra["order"]) == ["a", "b", "k"]
