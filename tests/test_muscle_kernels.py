"""The one compiled definition of the Thelen curves (nseca.muscle.kernels) against the NumPy
API (nseca.muscle.curves), which OpenSim checks (tests/test_muscle_opensim.py).

Both are written with the same operations, so they may differ only where NumPy's SIMD
``exp``/``expm1`` and the C library's (which numba calls) round differently: by a few ulp.
Tolerance: 8 ulp relative (1.8e-15), plus 1e-300 absolute for values that underflow.
"""

from __future__ import annotations

import numpy as np
import pytest

from nseca.muscle import curves, get_muscle
from nseca.muscle import kernels as mk

RTOL = 8 * np.finfo(float).eps
LN = np.linspace(0.3, 2.0, 1701)
EPS = np.linspace(-0.02, 0.1, 1201)
V = np.linspace(-1.2, 1.5, 2701)


def close(compiled, reference):
    np.testing.assert_allclose(compiled, reference, rtol=RTOL, atol=1e-300)


def each(f, xs, *args):
    return np.array([f(x, *args) for x in xs])


@pytest.mark.parametrize("name", ["BIClong", "TRIlong"])
def test_curves_equal_the_numpy_api(name):
    p = get_muscle(name).params
    close(each(mk.active_force_length, LN, p.kshape_active),
          curves.active_force_length(LN, p.kshape_active))
    close(each(mk.active_force_length_slope, LN, p.kshape_active),
          curves.active_force_length_derivative(LN, p.kshape_active))
    close(each(mk.passive_force_length, LN, p.kshape_passive, p.fmax_muscle_strain),
          curves.passive_force_length(LN, p.kshape_passive, p.fmax_muscle_strain))
    close(each(mk.passive_force_length_slope, LN, p.kshape_passive, p.fmax_muscle_strain),
          curves.passive_force_length_derivative(LN, p.kshape_passive, p.fmax_muscle_strain))
    e_toe, k_lin = curves.tendon_toe_constants(p.fmax_tendon_strain)
    close(each(mk.tendon_force_length, EPS, e_toe, k_lin),
          curves.tendon_force_length(EPS, p.fmax_tendon_strain))
    close(each(mk.tendon_force_length_slope, EPS, e_toe, k_lin),
          curves.tendon_force_length_derivative(EPS, p.fmax_tendon_strain))


@pytest.mark.parametrize("a", [0.01, 0.3, 1.0])
def test_force_velocity_equals_the_numpy_api(a):
    c = get_muscle("BIClong").constants
    k = c.fvk
    got = each(mk.force_velocity, V, a, k.af, k.flen, k.d, k.fv0, k.w0, k.slope)
    close(got, c.force_velocity(V, a))
    slope = each(mk.force_velocity_slope, V, a, k.af, k.flen, k.d, k.w0, k.slope)
    close(slope, curves._dfv_raw(V, a, k))


def test_fused_kernel_and_numpy_path_of_fiber_force_agree():
    m = get_muscle("TRIlong")  # pennated: the along-tendon rows too
    rng = np.random.default_rng(0)
    n = 200_000  # above the compiled threshold
    lm = rng.uniform(0.5, 1.8, n) * m.params.optimal_fiber_length
    vm = rng.uniform(-1.0, 1.0, n) * m.params.max_contraction_velocity * 0.134
    a = rng.uniform(0.0, 1.0, n)
    fast = m.fiber_force(lm, vm, a)
    for i in range(0, n, 20_000):  # the NumPy path, state by state
        slow = m.fiber_force(lm[i], vm[i], a[i])
        for f in ("active_force", "passive_force", "total_force", "force_along_tendon"):
            np.testing.assert_allclose(getattr(fast, f)[i], getattr(slow, f), rtol=RTOL)
