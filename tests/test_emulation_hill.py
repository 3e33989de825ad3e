"""The virtual muscle's Hill force: compiled per-tick kernel vs nseca.muscle directly."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nseca.emulation import VirtualMuscle, hill_total
from nseca.errors import ParameterError
from nseca.muscle import activation_from_emg, get_muscle

BIC = get_muscle("BIClong")


@settings(deadline=None, max_examples=200)
@given(x=st.floats(-0.06, 0.07), v=st.floats(-1.5, 1.5), a=st.floats(0.0, 1.0),
       s_f=st.floats(0.01, 2.0), sigma=st.floats(0.5, 20.0))
def test_kernel_matches_muscle_fiber_force(x, v, a, s_f, sigma):
    """hill_total (the controller's kernel) = s_F·Muscle.fiber_force(l_opt + x, σ·v, a):
    concentric, eccentric and the linear extrapolation; same formulas, so 1e-9 relative
    (round-off only)."""
    vm = VirtualMuscle("BIClong", force_scale=s_f, time_scale=sigma)
    out = np.zeros(3)
    hill_total(vm.kernel_constants(), x, v, a, out)
    r = BIC.fiber_force(BIC.params.optimal_fiber_length + x, sigma * v, a)
    for got, want in zip(out, (r.active_force, r.passive_force, r.total_force), strict=True):
        assert got == pytest.approx(s_f * want, rel=1e-9, abs=1e-9)


def test_forces_closed_form_points():
    """Closed-form values of Eq. 3, 5, 6, Thelen passive (F0 = 624.3 N, l_opt = 0.1157 m):
    at rest length and v = 0: F = a·F0; at 1.3·l_opt, v = 0: f_l = e^(−0.09/0.5),
    f_PE = (e^(4·0.3/0.6) − 1)/(e⁴ − 1); concentric at v_n = −0.1·(0.25 + 0.75a):
    f_v = 0.9/(1 + 0.1/0.3). Exact to 1e-12."""
    vm = VirtualMuscle("BIClong")
    f0, lopt = 624.3, 0.1157
    assert vm.forces(0.0, 0.0, 0.5).total == pytest.approx(0.5 * f0, rel=1e-12)
    r = vm.forces(0.3 * lopt, 0.0, 1.0)
    assert r.active == pytest.approx(f0 * math.exp(-0.09 / 0.5), rel=1e-12)
    assert r.passive == pytest.approx(f0 * math.expm1(2.0) / math.expm1(4.0), rel=1e-12)
    a = 0.4
    v = -0.1 * (0.25 + 0.75 * a) * 10 * lopt
    assert vm.forces(0.0, v, a).active == pytest.approx(a * f0 * 0.9 / (1 + 0.1 / 0.3),
                                                        rel=1e-12)
    # the slower emulated muscle gives the same force at σ times lower speed
    slow = VirtualMuscle("BIClong", time_scale=4.0)
    assert slow.forces(0.0, v / 4.0, a).total == pytest.approx(vm.forces(0.0, v, a).total,
                                                              rel=1e-12)
    # shortening force below isometric (force–velocity), lengthening above
    assert vm.forces(0.0, -0.05, 1.0).total < vm.forces(0.0, 0.0, 1.0).total \
        < vm.forces(0.0, 0.05, 1.0).total


def test_emg_through_eq4():
    """Eq. 4 with the muscle's A: the same function as nseca.muscle (identity check)."""
    vm = VirtualMuscle("BIClong", emg_shape=-2.0)
    u = np.linspace(0, 1, 11)
    np.testing.assert_allclose(vm.activation_from_emg(u), activation_from_emg(u, -2.0),
                               rtol=0, atol=0)


@pytest.mark.parametrize("kw, field", [({"force_scale": 0.0}, "force_scale"),
                                       ({"time_scale": -1.0}, "time_scale"),
                                       ({"rest_length": -0.1}, "rest_length"),
                                       ({"emg_shape": 1.0}, "emg_shape"),
                                       ({"muscle": 3}, "muscle")])
def test_bad_parameters(kw, field):
    with pytest.raises(ParameterError, match=field):
        VirtualMuscle(**kw)
