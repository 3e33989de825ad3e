"""The compiled copies of the mechanism's formulas (nseca.actuator.kernels) against the
mechanism API (nseca.mechanism), and the plant's friction law properties."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from nseca.actuator import Plant
from nseca.actuator import kernels as kn
from nseca.mechanism import PulleyFriction, TriangularSpringMechanism

mechs = st.builds(TriangularSpringMechanism, k=st.floats(100.0, 1e5), a=st.floats(1e-3, 0.2),
                  b=st.floats(1e-3, 0.2), c=st.floats(1e-3, 0.2))


@settings(deadline=None, max_examples=60)
@given(m=mechs, frac=st.floats(0.0, 1.0))
def test_kernels_match_mechanism_api(m, frac):
    xi = frac * m.b
    # 1e-12 relative: both are the same closed forms, rounding differs
    # (the API's Δl is cancellation-free, the kernel's is Eq. 14 as printed: 1e-15·√(a²+b²))
    assert abs(kn.mech_tension(xi, m.k, m.a, m.b, m.c) - m.tension(xi)) <= 1e-12 * m.peak_tension
    scale = np.hypot(m.a, m.b + m.c)
    assert abs(kn.mech_extension(xi, m.a, m.b, m.c) - m.extension(xi)) <= 1e-14 * scale
    assert abs(kn.mech_cos_sum(xi, m.a, m.c) - (m.cos_alpha(xi) + m.cos_beta(xi))) <= 1e-14


@settings(deadline=None, max_examples=30)
@given(m=mechs, frac=st.floats(0.05, 0.95))
def test_dcos_sum_is_the_derivative(m, frac):
    xi = frac * m.b
    h = 1e-6 * m.b
    fd = (kn.mech_cos_sum(xi + h, m.a, m.c) - kn.mech_cos_sum(xi - h, m.a, m.c)) / (2 * h)
    # central difference, error O(h²·C''') ≪ 1e-5 relative
    assert abs(kn.mech_dcos_sum(xi, m.a, m.c) - fd) <= 1e-5 * abs(fd) + 1e-9


def test_friction_loss_matches_pulley_friction():
    fr = PulleyFriction.paper()
    f = np.concatenate([np.linspace(0.0, 5.0, 501), np.geomspace(5.0, 300.0, 200)])
    ref = f - fr.spring_side_tension(f)  # ΔT = F_c1 − F_c (Eq. 19)
    got = np.array([kn.friction_loss(x, fr.u, fr.v, fr.w, fr.k1_max) for x in f])
    np.testing.assert_allclose(got, ref, rtol=1e-13, atol=1e-13)
    # identity below the crossover (≈ 2.297 N): friction cannot amplify
    assert np.all(got[f < fr.crossover_tension] == 0.0)


def test_pulley_friction_opposes_sliding_and_matches_eq21_while_loading():
    plant = Plant()  # paper fit + 0.3 N rod friction
    p = plant.params
    m = plant.mechanism
    rng = np.random.default_rng(1)
    for _ in range(500):
        xi = rng.uniform(0, m.b)
        t = rng.uniform(0, 60)
        xid, g = kn.pulley_rate(xi, t, p)
        fr = g - xid * p[kn.P.pulley_damping]  # the friction force
        assert fr * xid >= 0.0  # dissipative: opposes the pulley's motion
        assert g * xid >= 0.0  # total pulley loss (friction + damping) ≥ 0
    # quasi-static loading (spring compressing at a steady 1 mm/s, ≫ the regularization
    # speed δ/(2c_p) ≈ 2e-5 m/s): the force balance gives
    # F = F_c(ξ) + ΔT(F) + F_rod/C + c_p·v/C, i.e. Eq. 19–21 plus rod friction and damping.
    fr_paper = plant.friction  # the true friction: β × the paper fit
    v = 1e-3
    for f_end in (1.0, 5.0, 20.0, 40.0):
        lo, hi = 0.0, m.b
        for _ in range(100):  # bisection on ξ for ξ' = −v
            xi = 0.5 * (lo + hi)
            if kn.pulley_rate(xi, f_end, p)[0] < -v:  # ξ' decreases with ξ
                hi = xi
            else:
                lo = xi
        cs = m.cos_alpha(xi) + m.cos_beta(xi)
        expected = (m.tension(xi) + (f_end - fr_paper.spring_side_tension(f_end)) + 0.3 / cs
                    + p[kn.P.pulley_damping] * v / cs)
        # remaining: the dead zone's smoothing, δ²/(8·c_p·v) ≈ 3e-6 N at 40 N: < 1e-4 N
        assert abs(f_end - expected) < 1e-4


def test_sensed_length_is_eq18_from_the_readings():
    from nseca.mechanism import TriangularSpringMechanism
    from nseca.mechanism import kernels as mk

    m = TriangularSpringMechanism.paper_group7()
    rn = 0.003 / 100.0
    for defl, theta in ((0.004, -12.0), (-1e-4, 3.0), (m.b + 1e-3, 0.0)):
        xi = min(max(m.b - defl, 0.0), m.b)  # readings outside [0, b] are clipped
        assert mk.xi_from_reading(defl, m.b) == xi
        # Eq. 18: Δl_mt = r·θ/k_gear + Δl(ξ), against the NumPy mechanism (1e-15 m: rounding)
        expect = rn * theta + float(m.extension(xi))
        assert abs(mk.sensed_mt_length(defl, theta, rn, m.a, m.b, m.c) - expect) < 1e-15
