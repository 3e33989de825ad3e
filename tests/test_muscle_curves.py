"""Muscle curves: closed-form identities, derivatives, inverses and domain properties."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nseca.errors import ParameterError
from nseca.muscle import (
    activation_derivative,
    activation_from_emg,
    activation_from_emg_derivative,
    activation_step,
    active_force_length,
    emg_from_activation,
    force_velocity,
    force_velocity_derivative,
    force_velocity_hill,
    force_velocity_inverse,
    get_muscle,
    passive_force_length,
    passive_force_length_inverse,
    simulate_activation,
    tendon_force_length,
    tendon_force_length_derivative,
    tendon_strain_from_force,
    tendon_toe_constants,
)

BIC = get_muscle("BIClong")
P = BIC.params
SETTINGS = settings(deadline=None, max_examples=60)


def central(f, x, h):
    return (f(x + h) - f(x - h)) / (2 * h)


def test_reference_values_of_biclong():
    # docs/conventions.md, "BIClong"
    assert (P.max_isometric_force, P.optimal_fiber_length, P.tendon_slack_length) == (
        624.3, 0.1157, 0.2723)
    assert (P.kshape_passive, P.fmax_muscle_strain, P.kshape_active, P.af, P.flen) == (
        4.0, 0.6, 0.5, 0.3, 1.8)
    assert (P.fmax_tendon_strain, P.activation_time_constant,
            P.deactivation_time_constant, P.max_contraction_velocity) == (0.033, 0.01, 0.04, 10.0)


def test_closed_form_anchor_points():
    # Eq. 5: f_l(1) = 1, f_l(1 ± sqrt(γ)) = 1/e (exact identity of the Gaussian)
    assert active_force_length(1.0, 0.5) == 1.0
    assert active_force_length(1 + math.sqrt(0.5), 0.5) == pytest.approx(math.exp(-1), rel=1e-15)
    # Thelen's passive curve: 0 at rest, 1 at l = 1 + ε0 (exact by construction)
    assert passive_force_length(1.0) == 0.0
    assert passive_force_length(1.6, 4.0, 0.6) == pytest.approx(1.0, rel=1e-14)
    # tendon: F_toe at ε_toe, 1 at ε0, and the exact toe constant ≈ 0.609·ε0 (Thelen's rounding)
    e_toe, k_lin = tendon_toe_constants(0.033)
    assert e_toe == pytest.approx(99 * 0.033 * math.e**3 / (166 * math.e**3 - 67), rel=1e-15)
    assert e_toe / 0.033 == pytest.approx(0.609, abs=5e-4)
    assert tendon_force_length(e_toe) == pytest.approx(0.33, rel=1e-14)
    assert tendon_force_length(0.033) == pytest.approx(1.0, rel=1e-14)
    # C¹ at the toe end: left derivative (toe) equals k_lin
    left = 0.33 * 3 / (e_toe * math.expm1(3.0)) * math.exp(3.0)
    assert left == pytest.approx(k_lin, rel=1e-13)
    # Eq. 6: isometric 1, zero force at −v_max, f_M asymptote
    assert force_velocity_hill(0.0) == 1.0
    assert force_velocity_hill(-1.0) == 0.0
    assert force_velocity_hill(1e9, 0.25, 1.8) == pytest.approx(1.8, rel=1e-8)
    # OpenSim form at a = 1 equals Eq. 6 with A_s = A_f below the extrapolation threshold
    v = np.linspace(-0.99, 0.05, 50)
    assert np.allclose(force_velocity(v, 1.0, 0.3, 1.8), force_velocity_hill(v, 0.3, 1.8),
                       rtol=1e-14, atol=0)
    # activation scaling: f_v = 0 at −(0.25 + 0.75a) v_max
    assert force_velocity(-(0.25 + 0.75 * 0.2), 0.2, 0.3, 1.8) == pytest.approx(0.0, abs=1e-15)


def test_fig2_numbers_follow_from_the_equations():
    # activation 1, v_n = −0.01, l = l_opt: F_CE = F0·(1 − 0.01)/(1 + 0.01/0.3)
    f = BIC.fiber_force(P.optimal_fiber_length, -0.01 * 10 * P.optimal_fiber_length, 1.0)
    assert f.active_force == pytest.approx(624.3 * 0.99 / (1 + 0.01 / 0.3), rel=1e-14)
    assert f.passive_force == 0.0


@SETTINGS
@given(st.floats(0.0, 3.0), st.floats(0.0, 3.0))
def test_passive_force_is_monotone_and_zero_at_and_below_rest(x, y):
    lo, hi = sorted((x, y))
    f_lo, f_hi = passive_force_length(lo), passive_force_length(hi)
    assert f_lo <= f_hi
    if hi <= 1.0:
        assert f_hi == 0.0
    if lo > 1.0 and hi > lo:
        assert f_hi > f_lo


@SETTINGS
@given(st.floats(0.3, 2.0))
def test_derivatives_match_finite_differences(x):
    h = 1e-6
    # tolerance: central difference error O(h² f''') plus rounding O(eps/h) ≈ 1e-9 relative
    assert BIC.active_force_length_derivative(x) == pytest.approx(
        central(BIC.active_force_length, x, h), rel=1e-6, abs=1e-8)
    if abs(x - 1.0) > 2 * h:  # the passive curve has a kink at l_opt
        assert BIC.passive_force_length_derivative(x) == pytest.approx(
            central(BIC.passive_force_length, x, h), rel=1e-6, abs=1e-8)
    eps = (x - 1.0) * 0.05  # strains −0.035 … 0.05
    e_toe, _ = tendon_toe_constants(0.033)
    if min(abs(eps), abs(eps - e_toe)) > 2 * 1e-8:
        assert tendon_force_length_derivative(eps) == pytest.approx(
            central(tendon_force_length, eps, 1e-8), rel=1e-5, abs=1e-6)


@SETTINGS
@given(st.floats(-1.5, 2.0), st.floats(0.0, 1.0))
def test_force_velocity_derivative_and_inverse(v, a):
    s = 0.25 + 0.75 * a
    w = v / s
    k_w0 = (1.71 - 1.0) * ((1.8 - 1.0) / (2 + 2 / 0.3)) / (1.8 - 1.71)
    h = 1e-7
    if min(abs(w), abs(w + 1), abs(w - k_w0)) > 1e-4:  # away from the branch joints
        num = (force_velocity(v + h, a, 0.3, 1.8) - force_velocity(v - h, a, 0.3, 1.8)) / (2 * h)
        assert force_velocity_derivative(v, a, 0.3, 1.8) == pytest.approx(num, rel=1e-5,
                                                                           abs=1e-7)
    fv = force_velocity(v, a, 0.3, 1.8)
    assert fv >= 0.0
    if w > -1.0:
        # inverse round trip: 1e-12 absolute (rational functions, no cancellation beyond eps)
        assert force_velocity_inverse(fv, a, 0.3, 1.8) == pytest.approx(v, abs=1e-12)


@SETTINGS
@given(st.floats(0.0, 3.0))
def test_tendon_and_passive_inverses_round_trip(f):
    eps = tendon_strain_from_force(f)
    assert tendon_force_length(eps) == pytest.approx(f, rel=1e-12, abs=1e-15)
    ln = passive_force_length_inverse(f)
    assert passive_force_length(ln) == pytest.approx(f, rel=1e-12, abs=1e-15)


@SETTINGS
@given(st.floats(0.0, 1.0), st.floats(-5.0, 0.0))
def test_emg_activation_eq4_round_trip_and_bounds(u, A):
    phi = activation_from_emg(u, A)
    assert -1e-15 <= phi <= 1 + 1e-15
    assert emg_from_activation(phi, A) == pytest.approx(u, abs=1e-9)
    if A < -1e-3 and 1e-4 < u < 1 - 1e-4:
        num = (activation_from_emg(u + 1e-7, A) - activation_from_emg(u - 1e-7, A)) / 2e-7
        assert activation_from_emg_derivative(u, A) == pytest.approx(num, rel=1e-5)


def test_emg_linear_limit_and_curvature():
    u = np.linspace(0, 1, 11)
    assert np.array_equal(activation_from_emg(u, 0.0), u)
    assert np.allclose(activation_from_emg(u, -1e-9), u, atol=1e-9)
    # A < 0 lifts the curve above the line (concave)
    assert np.all(activation_from_emg(u[1:-1], -2.0) > u[1:-1])


def test_activation_dynamics_opensim_form_and_exact_step():
    # da/dt = (u − a)/(τ_act(0.5 + 1.5a)) when activating, (u − a)(0.5 + 1.5a)/τ_deact otherwise
    assert activation_derivative(0.2, 1.0, 0.01, 0.04, 0.01) == pytest.approx(
        0.8 / (0.01 * (0.5 + 0.3)), rel=1e-15)
    assert activation_derivative(0.8, 0.0, 0.01, 0.04, 0.01) == pytest.approx(
        -0.8 * (0.5 + 1.2) / 0.04, rel=1e-15)
    # the floor: below a_min the activation is clamped
    assert activation_derivative(0.0, 0.0, 0.01, 0.04, 0.05) == pytest.approx(
        -0.05 * (0.5 + 0.075) / 0.04, rel=1e-15)
    # with τ constant over the step (a = u on the same side) the step is the exact solution
    a0, u, dt = 0.1, 0.9, 1e-9
    tau = 0.01 * (0.5 + 1.5 * a0)
    assert activation_step(a0, u, dt) == pytest.approx(u + (a0 - u) * math.exp(-dt / tau),
                                                       rel=1e-14)
    # simulate: a step of excitation rises monotonically toward 1 and is faster up than down
    t = np.linspace(0.0, 0.5, 501)
    exc = np.where(t < 0.25, 1.0, 0.0)
    a = simulate_activation(t, exc, 0.01)
    assert a[0] == 0.01 and np.all(np.diff(a[:250]) >= 0) and a[249] > 0.99
    assert np.all(np.diff(a[251:]) <= 0) and 0.01 <= a[-1] < 0.05
    # against a high-accuracy integration of the same ODE (scipy LSODA-free RK45, rtol 1e-10)
    from scipy.integrate import solve_ivp

    ref = [solve_ivp(lambda _t, y, uu=uu: [activation_derivative(min(max(y[0], 0.0), 1.0), uu)],
                     (t0, t0 + 0.25), [y0], rtol=1e-10, atol=1e-12, dense_output=True)
           for t0, y0, uu in ((0.0, 0.01, 1.0),)]
    up = ref[0].sol(t[:251])[0]
    # the 1 ms step is second order: within 5e-3 of the reference while activating (the
    # largest error is on the first step from rest, where a rises by 0.15 in one step)
    assert np.max(np.abs(up - a[:251])) < 5e-3


@pytest.mark.parametrize(
    ("call", "field"),
    [
        (lambda: active_force_length(float("nan")), "l_norm"),
        (lambda: passive_force_length([1.0, np.inf]), "l_norm"),
        (lambda: force_velocity(0.0, 1.5), "activation"),
        (lambda: force_velocity(0.0, -0.1), "activation"),
        (lambda: force_velocity(0.0, float("nan")), "activation"),
        (lambda: force_velocity_inverse(-0.5), "fv"),
        (lambda: tendon_strain_from_force(-1.0), "force"),
        (lambda: passive_force_length_inverse(-1.0), "force"),
        (lambda: activation_from_emg(1.2), "u"),
        (lambda: activation_from_emg(0.5, 2.0), "A"),
        (lambda: active_force_length(1.0, 0.0), "gamma"),
        (lambda: force_velocity_hill(0.0, 0.25, 1.0), "f_m"),
        (lambda: activation_derivative(0.5, 0.5, tau_act=0.0), "tau_act"),
        (lambda: BIC.force_velocity(0.0, 2.0), "activation"),
    ],
)
def test_bad_curve_inputs_name_the_argument(call, field):
    with pytest.raises(ParameterError) as exc:
        call()
    assert exc.value.field == field
    assert field in str(exc.value)
