"""Musculotendon equilibrium and fiber force: identities, convergence range, errors."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nseca.errors import ConvergenceError, ParameterError
from nseca.muscle import ARM26_MUSCLES, EquilibriumResult, get_muscle, model
from nseca.muscle.equilibrium import FORCE_TOLERANCE

BIC = get_muscle("BIClong")
P = BIC.params


def _mt_length_for(m, ln, a):
    """Musculotendon length whose isometric equilibrium has fiber l_norm (closed form)."""
    p = m.params
    lm = ln * p.optimal_fiber_length
    phi = m.pennation_angle(lm)
    f = (a * m.active_force_length(ln) + m.passive_force_length(ln)) * math.cos(phi)
    return lm * math.cos(phi) + p.tendon_slack_length * (1 + m.tendon_strain_from_force(f))


@settings(deadline=None, max_examples=80)
@given(st.sampled_from(ARM26_MUSCLES), st.floats(0.5, 1.8), st.floats(0.01, 1.0))
def test_equilibrium_recovers_the_state_and_balances_forces(name, ln, a):
    m = get_muscle(name)
    lmt = _mt_length_for(m, ln, a)
    eq = m.equilibrium(lmt, a)
    # residual below the solver tolerance (1e-10·F0)
    assert abs(eq.residual) <= FORCE_TOLERANCE * m.params.max_isometric_force * (1 + 1e-9)
    # independent balance check from the returned fields (Eq. 2 and Eq. 1)
    cos = math.cos(eq.pennation_angle)
    assert eq.fiber_force * cos == pytest.approx(eq.tendon_force, rel=1e-9, abs=1e-7)
    assert eq.fiber_length * cos + eq.tendon_length == pytest.approx(lmt, rel=1e-14)
    # the fiber length we built the state from (1e-8: the force tolerance over the
    # series stiffness)
    assert eq.normalized_fiber_length == pytest.approx(ln, rel=1e-7)
    assert math.isfinite(eq.fiber_length) and eq.iterations < 40


def test_vectorized_over_the_physiological_grid():
    ln = np.linspace(0.5, 1.8, 40)
    a = np.array([0.01, 0.1, 0.5, 1.0])
    lmt = np.array([[_mt_length_for(BIC, x, y) for x in ln] for y in a])
    eq = BIC.equilibrium(lmt, a[:, None])
    assert isinstance(eq, EquilibriumResult)
    assert eq.fiber_length.shape == (4, 40)
    assert np.allclose(eq.normalized_fiber_length, ln[None, :], rtol=1e-7)
    assert np.all(np.isfinite(eq.tendon_force))
    d = eq.to_dict()
    assert set(d) >= {"fiber_length", "tendon_force", "active_fiber_force",
                      "passive_fiber_force", "pennation_angle", "fiber_velocity", "residual"}


def test_activation_zero_is_passive_and_degenerate_states_are_handled():
    # BIClong keeps arm26's minimum_activation 0: activation 0 means a passive muscle
    assert P.minimum_activation == 0.0
    rest = P.optimal_fiber_length + P.tendon_slack_length
    eq = BIC.equilibrium(rest, 0.0)
    assert eq.tendon_force == 0.0 and eq.fiber_length == pytest.approx(P.optimal_fiber_length)
    slack = BIC.equilibrium(rest - 0.02, 0.0)  # everything slack: tendon at its slack length
    assert slack.tendon_force == 0.0 and slack.tendon_length == pytest.approx(
        P.tendon_slack_length)
    stretched = BIC.equilibrium(rest + 0.04, 0.0)
    assert stretched.active_fiber_force == 0.0 and stretched.tendon_force > 0
    assert stretched.passive_fiber_force == pytest.approx(stretched.tendon_force, rel=1e-9)


def test_rigid_tendon_is_the_papers_simplification():
    lmt = np.array([0.35, 0.38, 0.42])
    r = BIC.equilibrium(lmt, 1.0, tendon="rigid")
    assert np.array_equal(r.fiber_length, lmt - P.tendon_slack_length)
    f = BIC.fiber_force(r.fiber_length, 0.0, 1.0)
    assert np.allclose(r.tendon_force, f.total_force, rtol=1e-15)
    # pennated: l_m·cos φ = l_mt − l_ts with constant thickness l_opt·sin φ0
    tri = get_muscle("TRIlong")
    rt = tri.equilibrium(0.30, 0.5, tendon="rigid")
    h = tri.params.optimal_fiber_length * math.sin(tri.params.pennation_angle_at_optimal)
    assert rt.fiber_length == pytest.approx(math.hypot(0.30 - tri.params.tendon_slack_length, h))
    assert math.sin(rt.pennation_angle) * rt.fiber_length == pytest.approx(h, rel=1e-12)


def test_velocity_rigid_and_compliant():
    # rigid: the fiber moves with the musculotendon; shortening lowers the force (Eq. 6)
    iso = BIC.equilibrium(0.40, 1.0, tendon="rigid")
    sh = BIC.equilibrium(0.40, 1.0, velocity=-0.2, tendon="rigid")
    assert sh.fiber_velocity == -0.2 and sh.tendon_force < iso.tendon_force
    assert sh.force_velocity_multiplier == pytest.approx(
        BIC.force_velocity(-0.2 / (10 * P.optimal_fiber_length), 1.0))
    # compliant: the fiber takes only its share of the speed (series stiffnesses)
    c = BIC.equilibrium(0.40, 1.0, velocity=-0.2)
    assert -0.2 < c.fiber_velocity < 0 and abs(c.residual) < 1e-6


def test_states_without_a_balance_are_clamped_at_the_shortest_fiber():
    """Straight BIClong: l_min = 0 (OpenSim's h/sin φ_max with h = 0). A musculotendon
    shorter than the tendon slack length, or one where a(·f_l(0)) exceeds the tendon
    force, holds the fiber at l_min as OpenSim 4.6 does (tests/test_equilibrium_clamp.py
    compares with OpenSim): no fiber velocity, f_v = 1, no active or total fiber force,
    and the residual is the force the bound carries."""
    assert BIC.constants.lmin == 0.0
    lts, f0 = P.tendon_slack_length, P.max_isometric_force
    lmt = np.array([0.27, lts, lts + 1e-4, 0.40])
    eq = BIC.equilibrium(lmt, 1.0)
    assert eq.clamped.tolist() == [True, True, True, False]
    assert eq.bound.tolist() == ["minimum_fiber_length"] * 3 + [""]
    c = slice(0, 3)
    assert np.all(eq.fiber_length[c] == 0.0) and np.all(eq.pennation_angle[c] == 0.0)
    assert np.array_equal(eq.tendon_length[c], lmt[c])
    strain = lmt[c] / lts - 1.0
    assert np.allclose(eq.tendon_strain[c], strain, rtol=1e-12, atol=1e-15)
    assert np.allclose(eq.tendon_force[c], f0 * BIC.tendon_force_length(strain), rtol=1e-15)
    assert eq.tendon_force[0] == eq.tendon_force[1] == 0.0 and eq.tendon_force[2] > 0
    for name in ("fiber_velocity", "active_fiber_force", "fiber_force", "passive_fiber_force"):
        assert np.all(getattr(eq, name)[c] == 0.0), name
    assert np.all(eq.force_velocity_multiplier[c] == 1.0)
    fal0 = BIC.active_force_length(0.0)
    assert np.allclose(eq.residual[c], fal0 * f0 - eq.tendon_force[c], rtol=1e-14)
    assert np.all(eq.residual[c] > 0) and abs(eq.residual[3]) < 1e-6
    # the same with a speed: shortening or lengthening, the tendon does not pull it longer
    ev = BIC.equilibrium(lmt, 1.0, velocity=[-0.3, 0.3, -0.3, 0.3])
    assert ev.clamped.tolist() == [True, True, True, False]
    assert np.all(ev.fiber_velocity[c] == 0.0)
    d = eq.to_dict()
    assert d["clamped"] is eq.clamped and d["bound"] is eq.bound
    # a speed split that alternates (at l_min the fiber takes the whole shortening, which
    # unloads it; balanced above, the tendon is slack and takes it all): held at the bound
    lopt = P.optimal_fiber_length
    mid = 0.5 * (lts + lts * (1 + BIC.tendon_strain_from_force(0.01 * fal0)))
    alt = BIC.equilibrium(mid, 0.01, velocity=-3.0 * lopt)
    assert alt.clamped is True and alt.fiber_length == 0.0 and alt.fiber_velocity == 0.0


def test_pennated_clamp_is_at_the_maximum_pennation_angle():
    """TRIlong (φ0 = 12°): l_min = h/sin φ_max, φ = φ_max, the tendon at l_mt − l_min·cos
    φ_max; scalar input gives a bool and a str."""
    tri = get_muscle("TRIlong")
    c, p = tri.constants, tri.params
    h = p.optimal_fiber_length * math.sin(p.pennation_angle_at_optimal)
    assert c.lmin == pytest.approx(h / math.sin(p.maximum_pennation_angle), rel=1e-15)
    base = p.tendon_slack_length + c.lmin * c.cos_max  # shorter: no fiber fits
    for lmt, a in ((base - 0.002, 0.5), (base, 0.01), (base + 1e-4, 1.0)):
        eq = tri.equilibrium(lmt, a)
        assert eq.clamped is True and eq.bound == "maximum_pennation_angle"
        assert eq.fiber_length == c.lmin and eq.pennation_angle == p.maximum_pennation_angle
        assert eq.tendon_length == lmt - c.lmin * c.cos_max
        assert eq.active_fiber_force == eq.fiber_force == eq.fiber_velocity == 0.0
        assert eq.force_velocity_multiplier == 1.0
        fl = tri.active_force_length(c.lmin / p.optimal_fiber_length)
        assert eq.residual == pytest.approx(
            a * fl * c.cos_max * p.max_isometric_force - eq.tendon_force, rel=1e-12)
        assert eq.residual > 0
    # far enough from tendon slack, the same activation balances
    free = tri.equilibrium(base + 0.05, 1.0)
    assert free.clamped is False and free.bound == "" and abs(free.residual) < 1e-6
    assert free.fiber_length > c.lmin


def test_rigid_tendon_clamps_where_no_fiber_fits():
    tri = get_muscle("TRIlong")
    c = tri.constants
    base = tri.params.tendon_slack_length + c.lmin * c.cos_max
    r = tri.equilibrium([base - 0.01, base + 0.01], 1.0, velocity=-0.2, tendon="rigid")
    assert r.clamped.tolist() == [True, False]
    assert r.fiber_length[0] == c.lmin and r.tendon_force[0] == 0.0
    assert r.fiber_velocity[0] == 0.0 and r.active_fiber_force[0] == 0.0
    assert r.tendon_length[0] == pytest.approx(base - 0.01 - c.lmin * c.cos_max, abs=1e-16)
    assert r.residual[0] > 0 and r.residual[1] == 0.0
    assert math.hypot(base + 0.01 - tri.params.tendon_slack_length, c.h) == pytest.approx(
        r.fiber_length[1], rel=1e-15)


def test_shortest_fiber_is_opensims_in_every_case():
    """MuscleFixedWidthPennationModel: h/sin φ_max if φ_max > 0 (0 when straight), else
    0.01·l_opt."""
    assert BIC.constants.lmin == 0.0
    flat = model.Muscle(P.replace(maximum_pennation_angle=0.0))
    assert flat.constants.lmin == pytest.approx(0.01 * P.optimal_fiber_length, rel=1e-15)
    eq = flat.equilibrium(P.tendon_slack_length + 1e-4, 1.0)
    assert eq.clamped and eq.bound == "minimum_fiber_length"
    assert eq.fiber_length == flat.constants.lmin and eq.pennation_angle == 0.0


def test_convergence_error_only_for_non_convergence(monkeypatch):
    from nseca.muscle import equilibrium as eqmod

    monkeypatch.setattr(eqmod, "MAX_ITERATIONS", 1)
    with pytest.raises(ConvergenceError, match=r"did not converge.*musculotendon length 0\.4 m"):
        BIC.equilibrium(0.4, 1.0)
    BIC.equilibrium(0.27, 1.0)  # a clamped state needs no iteration


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"mt_length": 0.4, "activation": 1.2}, "activation"),
        ({"mt_length": 0.4, "activation": -0.01}, "activation"),
        ({"mt_length": float("nan"), "activation": 0.5}, "mt_length"),
        ({"mt_length": 0.4, "activation": float("nan")}, "activation"),
        ({"mt_length": -0.4, "activation": 0.5}, "mt_length"),
        ({"mt_length": 0.4, "activation": 0.5, "velocity": np.inf}, "velocity"),
        ({"mt_length": 0.4, "activation": 0.5, "tendon": "elastic"}, "tendon"),
    ],
)
def test_bad_equilibrium_inputs(kwargs, field):
    with pytest.raises(ParameterError) as exc:
        BIC.equilibrium(**kwargs)
    assert exc.value.field == field and field in str(exc.value)


def test_fiber_force_is_eq3_and_eq7_and_compiled_path_matches():
    rng = np.random.default_rng(1)
    n = model.COMPILED_THRESHOLD + 10
    for name in ("BIClong", "TRIlong"):
        m = get_muscle(name)
        p = m.params
        lm = rng.uniform(0.4, 1.9, n) * p.optimal_fiber_length
        vm = rng.uniform(-1.2, 1.5, n) * p.optimal_fiber_length * p.max_contraction_velocity
        a = rng.uniform(0, 1, n)
        big = m.fiber_force(lm, vm, a)  # compiled kernel
        small = m.fiber_force(lm[:1000], vm[:1000], a[:1000])  # NumPy
        for k, v in small.to_dict().items():
            assert np.allclose(np.asarray(getattr(big, k))[:1000], v, rtol=1e-13, atol=1e-12), k
        # Eq. 3 and Eq. 7 from the public curves
        ln, vn = lm / p.optimal_fiber_length, vm / (p.optimal_fiber_length * 10)
        ac = np.clip(a, p.minimum_activation, 1)
        assert np.allclose(big.active_force, ac * m.active_force_length(ln)
                           * m.force_velocity(vn, ac) * p.max_isometric_force, rtol=1e-12)
        assert np.allclose(big.passive_force, m.passive_force_length(ln) * p.max_isometric_force,
                           rtol=1e-12, atol=1e-12)
        assert np.array_equal(big.total_force, big.active_force + big.passive_force)
    with pytest.raises(ParameterError, match="fiber_length"):
        BIC.fiber_force(0.0, 0.0, 0.5)
    with pytest.raises(ParameterError, match="activation"):
        BIC.fiber_force(0.1, 0.0, 1.01)


def test_compiled_and_numpy_equilibrium_solvers_agree(monkeypatch):
    """The compiled per-state Newton and the NumPy sweep run the same iteration."""
    from nseca.muscle import equilibrium as eqmod

    rng = np.random.default_rng(7)
    n = eqmod.COMPILED_THRESHOLD + 5
    for name in ("BIClong", "TRIlong"):
        m = get_muscle(name)
        ln, a = rng.uniform(0.5, 1.8, n), rng.uniform(0.01, 1.0, n)
        lmt = np.array([_mt_length_for(m, x, y) for x, y in zip(ln, a, strict=True)])
        v = rng.uniform(-0.3, 0.3, n)
        fast = m.equilibrium(lmt, a)
        fast_v = m.equilibrium(lmt, a, velocity=v)
        monkeypatch.setattr(eqmod, "COMPILED_THRESHOLD", 10**12)
        slow = m.equilibrium(lmt, a)
        slow_v = m.equilibrium(lmt, a, velocity=v)
        monkeypatch.setattr(eqmod, "COMPILED_THRESHOLD", n - 5)
        # same arithmetic in a different order: 1e-12 relative
        assert np.allclose(fast.fiber_length, slow.fiber_length, rtol=1e-12, atol=0)
        assert np.allclose(fast_v.fiber_length, slow_v.fiber_length, rtol=1e-12, atol=0)
        # with a speed: forces balance and f_v agrees with the reported fiber speed (Eq. 6)
        assert np.max(np.abs(fast_v.residual)) <= 1e-8 * m.params.max_isometric_force
        vn = fast_v.fiber_velocity / (m.params.optimal_fiber_length * 10)
        assert np.allclose(m.force_velocity(vn, fast_v.activation),
                           fast_v.force_velocity_multiplier, rtol=1e-12)


def test_compiled_and_numpy_solvers_agree_on_clamped_states(monkeypatch):
    """The clamp is decided in NumPy before the compiled Newton: same states, same values."""
    from nseca.muscle import equilibrium as eqmod

    rng = np.random.default_rng(11)
    n = 2 * eqmod.COMPILED_THRESHOLD
    for name in ("BIClong", "TRIlong"):
        m = get_muscle(name)
        c, p = m.constants, m.params
        base = p.tendon_slack_length + c.lmin * c.cos_max
        lmt = base + p.optimal_fiber_length * rng.uniform(-0.05, 0.8, n)
        a = rng.uniform(0.01, 1.0, n)
        v = rng.uniform(-3.0, 3.0, n) * p.optimal_fiber_length
        fast = [m.equilibrium(lmt, a), m.equilibrium(lmt, a, velocity=v)]
        monkeypatch.setattr(eqmod, "COMPILED_THRESHOLD", 10**12)
        slow = [m.equilibrium(lmt, a), m.equilibrium(lmt, a, velocity=v)]
        monkeypatch.setattr(eqmod, "COMPILED_THRESHOLD", n // 2)
        for f, s in zip(fast, slow, strict=True):
            assert 0.05 * n < f.clamped.sum() < 0.5 * n
            assert np.array_equal(f.clamped, s.clamped) and np.array_equal(f.bound, s.bound)
            for k in ("fiber_length", "tendon_force", "active_fiber_force", "fiber_velocity"):
                assert np.allclose(getattr(f, k), getattr(s, k), rtol=1e-12, atol=1e-12), k
