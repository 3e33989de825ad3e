"""The triangular pulley–spring mechanism (paper §3.2, Eq. 9–16) against independent
references: the printed Eq. 14 evaluated naively, finite differences, the principle of
virtual work (work–energy identity, scipy quad), and closed-form limits."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad

from nseca.errors import DomainError, ParameterError
from nseca.mechanism import DEFAULT_MECHANISM, TriangularSpringMechanism

EPS = np.finfo(float).eps
SETS = [TriangularSpringMechanism.paper_group7(), TriangularSpringMechanism.paper_stated()]

params = st.builds(
    TriangularSpringMechanism,
    k=st.floats(100.0, 1e5),
    a=st.floats(1e-3, 0.2),
    b=st.floats(1e-3, 0.2),
    c=st.floats(1e-3, 0.2),
)


def eq14_naive(m, xi):
    """Eq. 14 exactly as printed (independent of the library's cancellation-free form)."""
    a, b, c = m.a, m.b, m.c
    return (
        math.sqrt(a * a + b * b)
        + math.sqrt(a * a + (b + c) ** 2)
        - np.sqrt(a * a + xi**2)
        - np.sqrt(a * a + (xi + c) ** 2)
    )


def eq13_printed(m, xi):
    """Eq. 13 as printed in the paper (with its typo √(a² + c²) for √(a² + ξ²))."""
    a, b, c, k = m.a, m.b, m.c, m.k
    r1 = np.sqrt(a * a + xi**2)
    r2 = np.sqrt(a * a + (xi + c) ** 2)
    rac = math.sqrt(a * a + c * c)
    return k * (b - xi) * r1 * r2 / (xi * (r2 + rac) + c * rac)


# --- named sets, construction, serialization ---------------------------------------------


def test_named_sets_and_default():
    assert TriangularSpringMechanism.paper_group7().to_dict() == {
        "k": 4250.0,
        "a": 0.01,
        "b": 0.03,
        "c": 0.01,
    }
    assert TriangularSpringMechanism.paper_stated().to_dict() == {
        "k": 4250.0,
        "a": 0.025,
        "b": 0.025,
        "c": 0.01,
    }
    assert TriangularSpringMechanism.paper_group7() == DEFAULT_MECHANISM
    assert DEFAULT_MECHANISM.max_spring_deflection == 0.03


@pytest.mark.parametrize("field", ["k", "a", "b", "c"])
@pytest.mark.parametrize("bad", [0.0, -0.01, math.nan, math.inf, -math.inf, True, "0.01", None])
def test_invalid_parameters_are_rejected(field, bad):
    d = DEFAULT_MECHANISM.to_dict()
    d[field] = bad
    with pytest.raises(ParameterError) as exc:
        TriangularSpringMechanism(**d)
    msg = str(exc.value)
    assert f"TriangularSpringMechanism.{field}" in msg
    assert repr(bad) in msg
    assert exc.value.field == field


def test_frozen_and_dict_round_trip():
    m = TriangularSpringMechanism(k=4000, a=np.float32(0.015), b=0.02, c=0.01)
    assert all(type(v) is float for v in m.to_dict().values())
    assert TriangularSpringMechanism.from_dict(m.to_dict()) == m
    with pytest.raises(AttributeError):
        m.k = 1.0  # type: ignore[misc]


def test_from_dict_names_missing_unknown_and_non_numeric_fields():
    with pytest.raises(ParameterError, match=r"TriangularSpringMechanism\.b .*<missing>"):
        TriangularSpringMechanism.from_dict({"k": 4250, "a": 0.01, "c": 0.01})
    with pytest.raises(ParameterError, match=r"TriangularSpringMechanism\.kk = 1"):
        TriangularSpringMechanism.from_dict({**DEFAULT_MECHANISM.to_dict(), "kk": 1})
    with pytest.raises(ParameterError, match=r"TriangularSpringMechanism\.a = 'wide'"):
        TriangularSpringMechanism.from_dict({**DEFAULT_MECHANISM.to_dict(), "a": "wide"})
    with pytest.raises(ParameterError, match="mapping"):
        TriangularSpringMechanism.from_dict([4250, 0.01, 0.03, 0.01])


# --- limits and closed forms -------------------------------------------------------------


@pytest.mark.parametrize("m", SETS)
def test_limits(m):
    a, b, c, k = m.a, m.b, m.c, m.k
    assert m.tension(b) == 0.0  # exactly: the factor (b − ξ) is 0
    assert m.extension(b) == 0.0
    assert m.secant_stiffness(0.0) > 0
    # F_c(0) = k·b·√(a² + c²)/c, the limit ξ → 0⁺ (rounding only: 4 ulp)
    assert m.tension(0.0) == pytest.approx(k * b * math.sqrt(a * a + c * c) / c, rel=4 * EPS)
    assert m.peak_tension == pytest.approx(m.tension(0.0), rel=4 * EPS)
    # stroke = Eq. 14 at ξ = 0 (naive form loses ≤ ~10 ulp of the largest term here)
    assert m.stroke == pytest.approx(eq14_naive(m, 0.0), rel=1e-14)
    # Eq. 10–11 against the angles
    xi = np.linspace(0, b, 7)
    np.testing.assert_allclose(np.cos(m.alpha(xi)), m.cos_alpha(xi), rtol=1e-15, atol=1e-16)
    np.testing.assert_allclose(np.cos(m.beta(xi)), m.cos_beta(xi), rtol=1e-15, atol=1e-16)
    assert m.beta(0.0) == pytest.approx(math.pi / 2, rel=1e-15)
    # Eq. 9: F_e = F_c (cos α + cos β), Eq. 12: F_e = k (b − ξ)
    np.testing.assert_allclose(
        m.tension(xi) * (m.cos_alpha(xi) + m.cos_beta(xi)), m.spring_force(xi), rtol=1e-14
    )
    np.testing.assert_allclose(m.spring_energy(xi), 0.5 * k * (b - xi) ** 2, rtol=1e-15)


def test_default_numbers():
    """Group 7 characteristic values, from the closed forms evaluated independently here."""
    m = DEFAULT_MECHANISM
    # peak = 4250·0.03·√2 = 180.312 N; stroke = √(1e-4+9e-4) + √(1e-4+16e-4) − 0.01 − √2e-4
    assert m.peak_tension == pytest.approx(4250 * 0.03 * math.sqrt(2), rel=1e-15)
    stroke = math.sqrt(1e-3) + math.sqrt(1.7e-3) - 0.01 - math.sqrt(2e-4)
    assert m.stroke == pytest.approx(stroke, rel=1e-13)  # naive form: cancellation ~1e-15


def test_scalar_in_float_out_and_shapes_preserved():
    m = DEFAULT_MECHANISM
    assert type(m.tension(0.01)) is float
    assert type(m.xi_from_tension(10.0)) is float
    grid = np.linspace(0, m.b, 12).reshape(3, 4)
    for f in (m.tension, m.extension, m.tangent_stiffness, m.secant_stiffness, m.alpha):
        assert f(grid).shape == (3, 4)
    assert m.xi_from_tension(m.tension(grid)).shape == (3, 4)
    assert m.xi_from_extension(np.zeros((2, 0))).shape == (2, 0)


# --- Eq. 13's typo -----------------------------------------------------------------------


@pytest.mark.parametrize("m", SETS)
def test_eq13_as_printed_is_a_typo(m):
    """Eq. 13 as printed agrees with Eq. 9–12 only at ξ = c (where √(a² + ξ²) = √(a² + c²))
    and at ξ = b (both 0); elsewhere it differs, and it violates the work–energy identity."""
    assert eq13_printed(m, m.c) == pytest.approx(m.tension(m.c), rel=1e-14)
    assert eq13_printed(m, m.b) == m.tension(m.b) == 0.0
    xi = np.array([0.0, 0.3 * m.c, 0.5 * (m.c + m.b)])
    rel = np.abs(eq13_printed(m, xi) / m.tension(xi) - 1)
    assert np.all(rel > 0.01), rel  # at least 1 % apart away from ξ = c
    # work done by the printed tension from ξ = b to ξ = 0 is not the spring energy: off by
    # > 1e-3 (the errors either side of ξ = c partly cancel), vs ≤ 1e-12 for the correct form
    work13 = quad(lambda s: eq13_printed(m, s) * (-m.dextension_dxi(s)), 0.0, m.b)[0]
    assert abs(work13 / m.spring_energy(0.0) - 1) > 1e-3


# --- derivatives, energy, stiffness ------------------------------------------------------


@pytest.mark.parametrize("m", SETS)
def test_dextension_dxi_against_finite_differences(m):
    """dΔl/dξ = −(cos α + cos β) vs central differences of the naive Eq. 14.
    Step h = 1e-5·b: truncation ~h²·S''/6 ≈ 1e-10 relative, rounding ~eps·|Δl|/h ≈ 1e-11."""
    h = 1e-5 * m.b
    xi = np.linspace(h, m.b - h, 41)
    fd = (eq14_naive(m, xi + h) - eq14_naive(m, xi - h)) / (2 * h)
    np.testing.assert_allclose(m.dextension_dxi(xi), fd, rtol=1e-8)
    np.testing.assert_allclose(
        m.dextension_dxi(xi), -(m.cos_alpha(xi) + m.cos_beta(xi)), rtol=1e-15
    )
    # and the cancellation-free Eq. 14 equals the naive one (naive loses ~eps·L/Δl)
    np.testing.assert_allclose(
        m.extension(xi), eq14_naive(m, xi), rtol=0, atol=16 * EPS * (m.a + m.b + m.c)
    )


@pytest.mark.parametrize("m", SETS)
def test_tension_is_virtual_work_derivative(m):
    """Principle of virtual work: F_c = −(dE/dξ)/(dΔl/dξ), E = ½k(b − ξ)², both derivatives
    by central differences of independent formulas (naive Eq. 14). Tolerance 1e-7: FD."""
    h = 1e-5 * m.b
    xi = np.linspace(h, m.b - h, 31)
    energy = lambda s: 0.5 * m.k * (m.b - s) ** 2  # noqa: E731
    fd = -(energy(xi + h) - energy(xi - h)) / (eq14_naive(m, xi + h) - eq14_naive(m, xi - h))
    np.testing.assert_allclose(m.tension(xi), -fd, rtol=1e-7)


@pytest.mark.parametrize("m", SETS)
def test_tangent_stiffness_against_finite_differences(m):
    """dF_c/dΔl vs central differences of tension over extension, and dF_c/dξ vs FD.
    h = 1e-6·b: truncation ≲ 1e-9 relative, rounding ≲ 1e-9; tolerance 1e-7."""
    h = 1e-6 * m.b
    xi = np.linspace(h, m.b - h, 41)
    fd = (m.tension(xi + h) - m.tension(xi - h)) / (m.extension(xi + h) - m.extension(xi - h))
    np.testing.assert_allclose(m.tangent_stiffness(xi), fd, rtol=1e-7)
    fd_xi = (m.tension(xi + h) - m.tension(xi - h)) / (2 * h)
    np.testing.assert_allclose(m.dtension_dxi(xi), fd_xi, rtol=1e-7)


@pytest.mark.parametrize("m", SETS)
def test_secant_stiffness(m):
    """K_m = F_c/Δl (Eq. 16) inside, and its ξ → b limit equals the tangent stiffness."""
    xi = np.linspace(0, 0.9 * m.b, 10)
    np.testing.assert_allclose(m.secant_stiffness(xi), m.tension(xi) / m.extension(xi), rtol=1e-14)
    assert m.secant_stiffness(m.b) == pytest.approx(m.tangent_stiffness(m.b), rel=1e-15)
    # continuity towards the limit: K_m(b − δ) → K_m(b) linearly in δ
    near = m.secant_stiffness(m.b * (1 - 1e-9))
    assert near == pytest.approx(m.secant_stiffness(m.b), rel=1e-7)


def _work_energy_check(m, xis):
    """∫_b^ξ F_c dΔl = ½k(b − ξ)²: quad over ξ with dΔl/dξ, and quad over Δl with the
    inverse F_c(Δl). quad's own error estimate is ≤ 1e-13 here; tolerance 1e-9 relative."""
    for xi in xis:
        energy = m.spring_energy(xi)
        w_xi = quad(lambda s: m.tension(s) * m.dextension_dxi(s), m.b, xi, epsabs=0, epsrel=1e-12)[
            0
        ]
        assert w_xi == pytest.approx(energy, rel=1e-9)
        w_dl = quad(
            m.tension_from_extension, 0.0, m.extension(xi), epsabs=0, epsrel=1e-12, limit=200
        )[0]
        assert w_dl == pytest.approx(energy, rel=1e-9)


@pytest.mark.parametrize("m", SETS)
def test_work_energy_identity(m):
    _work_energy_check(m, [0.0, 0.1 * m.b, 0.5 * m.b, 0.97 * m.b])


# --- monotonicity and inverses -----------------------------------------------------------


def _check_monotone_and_inverses(m):
    xi = np.linspace(0.0, m.b, 2001)
    f = m.tension(xi)
    dl = m.extension(xi)
    assert np.all(np.diff(f) < 0), "F_c must be strictly decreasing in ξ"
    assert np.all(np.diff(dl) < 0), "Δl must be strictly decreasing in ξ"
    assert np.all(m.tangent_stiffness(xi) > 0)
    # ξ → F → ξ and ξ → Δl → ξ: ≤ 1e-12·b (the inverse's conditioning is ≤ ~eps·b·S(b)/S(0))
    np.testing.assert_allclose(m.xi_from_tension(f), xi, rtol=0, atol=1e-12 * m.b)
    np.testing.assert_allclose(m.xi_from_extension(dl), xi, rtol=0, atol=1e-12 * m.b)
    # F → ξ → F and Δl → ξ → Δl: ≤ 1e-12 relative, with an absolute floor of
    # 4·eps·peak (≥ k·ulp(b)/S(b): the float spacing of ξ near b limits any inverse)
    ft = np.linspace(0.0, m.peak_tension, 1001)
    np.testing.assert_allclose(
        m.tension(m.xi_from_tension(ft)), ft, rtol=1e-12, atol=4 * EPS * m.peak_tension
    )
    dlt = np.linspace(0.0, m.stroke, 1001)
    np.testing.assert_allclose(
        m.extension(m.xi_from_extension(dlt)), dlt, rtol=1e-12, atol=4 * EPS * m.stroke
    )
    # the composite F(Δl) inherits the conditioning of Δl → F: an input error of ~eps·stroke
    # moves F by K_t·eps·stroke (K_t = tangent stiffness, ≫ F/Δl near ξ = 0 when c ≪ a)
    err = np.abs(m.tension_from_extension(dl) - f)
    bound = 1e-12 * f + 4 * EPS * (m.peak_tension + m.tangent_stiffness(xi) * m.stroke)
    assert np.all(err <= bound), np.max(err / bound)
    np.testing.assert_allclose(
        m.extension_from_tension(m.tension_from_extension(dlt)),
        dlt,
        rtol=1e-12,
        atol=8 * EPS * m.stroke,
    )
    # exact endpoints
    assert m.xi_from_tension(0.0) == m.b and m.xi_from_tension(m.peak_tension) == 0.0
    assert m.xi_from_extension(0.0) == m.b and m.xi_from_extension(m.stroke) == 0.0


@pytest.mark.parametrize("m", SETS)
def test_monotone_and_inverses_named_sets(m):
    _check_monotone_and_inverses(m)


def test_inverse_of_tiny_tension_is_relatively_exact():
    """Near ξ = b the inverse keeps relative accuracy until ξ's float spacing binds."""
    m = DEFAULT_MECHANISM
    for f in (1e-3, 1e-6):
        assert m.tension(m.xi_from_tension(f)) == pytest.approx(f, rel=1e-9)


@pytest.mark.parametrize("m", SETS)
def test_inverse_with_rod_friction_balances_the_rods_pull(m):
    """ξ with F_c(ξ) + F_rod/S(ξ) = F (the slider just moving against the rods' Coulomb
    friction): the balance holds to 1e-12 on arrays and scalars alike, F_rod = 0 is the
    plain inverse bit for bit, and too little pull leaves the slider at ξ = b."""
    rod = 0.3
    f = np.linspace(0.0, 0.999 * m.peak_tension, 2001)
    xi = m.xi_from_tension(f, rod_friction=rod)
    s = m.cos_alpha(xi) + m.cos_beta(xi)
    moving = f * (m.cos_alpha(m.b) + m.cos_beta(m.b)) > rod
    np.testing.assert_allclose((m.tension(xi) + rod / s)[moving], f[moving], rtol=1e-12,
                               atol=8 * EPS * m.peak_tension)
    assert np.all(xi[~moving] == m.b) and np.all(np.diff(xi) <= 0)
    assert [m.xi_from_tension(float(x), rod_friction=rod) for x in f[::100]] == \
        pytest.approx(xi[::100], rel=1e-13, abs=4 * EPS * m.b)
    np.testing.assert_array_equal(m.xi_from_tension(f, rod_friction=0.0),
                                  m.xi_from_tension(f))
    for bad in (-0.1, math.nan, math.inf, "0.3"):
        with pytest.raises(ParameterError, match="rod_friction"):
            m.xi_from_tension(f, rod_friction=bad)


@settings(deadline=None, max_examples=60)
@given(m=params)
def test_properties_over_parameter_domain(m):
    """k ∈ [100, 1e5] N/m, a, b, c ∈ [1e-3, 0.2] m: monotone, inverses exact, energy."""
    _check_monotone_and_inverses(m)
    assert m.secant_stiffness(m.b) == pytest.approx(m.tangent_stiffness(m.b), rel=1e-14)


@settings(deadline=None, max_examples=15)
@given(m=params, frac=st.floats(0.0, 1.0))
def test_work_energy_over_parameter_domain(m, frac):
    _work_energy_check(m, [frac * m.b])


# --- domain errors -----------------------------------------------------------------------


def test_domain_errors_name_value_and_interval():
    m = DEFAULT_MECHANISM
    with pytest.raises(DomainError, match=r"tension: xi = 0\.031 m .*\[0\.0, 0\.03\] m"):
        m.tension(0.031)
    with pytest.raises(DomainError, match=r"xi = -1e-09 m"):
        m.extension(np.array([0.0, -1e-9]))
    with pytest.raises(DomainError, match=r"xi = nan"):
        m.tangent_stiffness(math.nan)
    with pytest.raises(DomainError, match=r"tension = -0\.5 N is negative \(a cable cannot push"):
        m.xi_from_tension(-0.5)
    with pytest.raises(DomainError, match=r"tension = 200\.0 N .*\[0\.0, 180\.31\d*\] N"):
        m.extension_from_tension([10.0, 200.0])
    with pytest.raises(DomainError, match=r"extension = 0\.05 m .*\[0\.0, 0\.0487\d*\] m"):
        m.xi_from_extension(0.05)
    with pytest.raises(DomainError, match=r"extension = -0\.001 m"):
        m.tension_from_extension(-0.001)
    with pytest.raises(DomainError, match=r"xi = 'abc' is not a real number"):
        m.tension("abc")


@pytest.mark.parametrize("m", SETS)
def test_scalar_and_array_paths_agree(m):
    """One-sample calls take a pure-Python path (math.hypot); it matches the array path
    to a few ulp (both evaluate the same expressions; hypot may round differently)."""
    xi = np.linspace(0, m.b, 23)
    f = m.tension(xi)
    dl = m.extension(xi)
    for name, arg in [
        ("tension", xi),
        ("extension", xi),
        ("tangent_stiffness", xi),
        ("secant_stiffness", xi),
        ("dtension_dxi", xi),
        ("cos_alpha", xi),
        ("cos_beta", xi),
        ("spring_force", xi),
        ("alpha", xi),
        ("xi_from_tension", f),
        ("extension_from_tension", f),
        ("xi_from_extension", dl),
        ("tension_from_extension", dl),
    ]:
        fn = getattr(m, name)
        one = np.array([fn(float(v)) for v in arg])
        np.testing.assert_allclose(one, fn(arg), rtol=8 * EPS, atol=8 * EPS * m.b, err_msg=name)
    assert type(m.tension(np.float64(0.01))) is float
    assert type(m.tension(0)) is float  # int accepted
    assert m.tension(np.array(0.01)) == pytest.approx(m.tension(0.01), rel=4 * EPS)


def test_rounding_slack_at_upper_ends():
    """Values above an upper end by ≤ 16 ulp are rounding (clipped), more is an error."""
    m = DEFAULT_MECHANISM
    assert m.xi_from_extension(m.stroke * (1 + 4 * EPS)) == 0.0
    assert m.xi_from_tension(np.array([m.peak_tension * (1 + 4 * EPS)]))[0] == 0.0
    with pytest.raises(DomainError, match="extension"):
        m.xi_from_extension(m.stroke * (1 + 1e-12))
    with pytest.raises(DomainError, match=r"tension = -1e-300 N is negative"):
        m.xi_from_tension(-1e-300)


@pytest.mark.parametrize("m", SETS)
@pytest.mark.parametrize("rod", [0.0, 0.7])
def test_array_inverse_is_the_scalar_inverse(m, rod):
    """The compiled array inverse (kernels.xi_from_tension_into) runs the scalar path's
    safeguarded Newton iteration with √(a² + ξ²) in place of hypot: both stop within a few
    ulp of the root, so they agree to 1e-13 relative (or 16 ulp of b near ξ = 0, where the
    root is small); the special cases (ξ = b below the rods' friction, 0 at the peak) are
    the same values."""
    f = np.concatenate([np.linspace(0.0, m.peak_tension, 3001), [m.peak_tension]])
    arr = m.xi_from_tension(f, rod_friction=rod)
    one = np.array([m.xi_from_tension(float(x), rod_friction=rod) for x in f])
    np.testing.assert_allclose(arr, one, rtol=1e-13, atol=16 * EPS * m.b)
    assert np.array_equal(arr == m.b, one == m.b) and np.array_equal(arr == 0.0, one == 0.0)


def test_array_inverse_reports_the_element_that_did_not_converge():
    """With too few Newton steps the kernel returns the first unconverged index (the
    caller's ConvergenceError names it); with enough, −1."""
    from nseca.mechanism import kernels

    m = DEFAULT_MECHANISM
    f = np.array([0.0, 10.0, 20.0])
    out = np.empty(3)
    args = (m.k, m.a, m.b, m.c, m._sb, m._s0, m.peak_tension, 0.0, 4 * EPS * m.b,
            4 * EPS * m.k * m.b)
    assert kernels.xi_from_tension_into(f, *args, 1, out) == 1  # F = 0 needs no step
    assert kernels.xi_from_tension_into(f, *args, 200, out) == -1
    np.testing.assert_allclose(m.tension(out[1:]), f[1:], rtol=1e-12)
