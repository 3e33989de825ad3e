"""The virtual muscle of a pennated muscle: the actuator map (nseca.muscle.actuator_map) in
VirtualMuscle, its compiled kernel and the design target, in closed form and against
OpenSim 4.6's Thelen2003Muscle (arm26's TRIlong, TRIlat, TRImed and a constructed muscle
with φ0 = 0.5 rad).

The actuator extension x stands for the fiber projected on a rigid tendon with constant
thickness h = l_opt·sin φ0 (Eq. 1–2): x = √(l_m² − h²) − √(l_rest² − h²), v_m = ẋ·cos φ, and
the force the actuator renders is the fiber force along the tendon, (F_CE + F_PE)·cos φ.
The OpenSim states are built like tests/test_muscle_opensim.py's (its arm26 copy with the
activation floors OpenSim 4.6 needs, its one-muscle slider model).
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import opensim as osim  # a test dependency, imported as tests/test_muscle_opensim.py does
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nseca.design import passive_force
from nseca.emulation import VirtualMuscle, hill_total
from nseca.emulation.hill import HILL_CONSTANTS
from nseca.errors import ParameterError
from nseca.muscle import Muscle, get_muscle, load_osim
from nseca.muscle import actuator_map as amap
from nseca.muscle import kernels as mk
from test_muscle_opensim import _slider_model, copy_curve_properties

H = HILL_CONSTANTS.index
PENNATED = ("TRIlong", "TRIlat", "TRImed")
#: the constructed strongly pennated Thelen muscle: F0 [N], l_opt [m], l_ts [m], φ0 [rad]
STRONG = (1500.0, 0.06, 0.15, 0.5)
#: OpenSim's Thelen2003Muscle solves its equilibrium to |tendon − fiber·cos φ| ≤ 1e-8·F0
#: (computeInitialFiberEquilibrium); the tendon force may differ from the force of the
#: fiber length it returns by that much. 1e-6·F0 leaves two decades of margin (measured:
#: ≤ 1e-8·F0).
TENDON_TOL = 1e-6
#: The same function of the same fiber length (and velocity) on both sides, in double
#: precision: only rounding differs (measured: ~1e-15·F0).
ALONG_TOL = 1e-9


def strong_muscle(params):
    """nseca's twin of the constructed muscle: ``params`` (TRIlong's curves) with STRONG."""
    f0, lopt, lts, phi0 = STRONG
    return Muscle(params.replace(name="PENN05", max_isometric_force=f0,
                                 optimal_fiber_length=lopt, tendon_slack_length=lts,
                                 pennation_angle_at_optimal=phi0))


# ---- closed form --------------------------------------------------------------------------
@pytest.fixture(scope="module")
def tri():
    return get_muscle("TRIlong")


@pytest.fixture(scope="module")
def strong(tri):
    return strong_muscle(tri.params)


def test_pennated_muscles_are_accepted(tri):
    """VirtualMuscle takes the pennated arm26 muscles; a rest length below the shortest
    fiber (h/sin φ_max) is refused."""
    for name in PENNATED:
        vm = VirtualMuscle(name)
        assert vm.rest_length == vm.optimal_fiber_length
        assert "projected" in vm.to_dict()["mapping"]
    lmin = tri.constants.lmin
    assert lmin > 0
    with pytest.raises(ParameterError, match="rest_length"):
        VirtualMuscle(tri, rest_length=0.9 * lmin)
    VirtualMuscle(tri, rest_length=lmin)


@pytest.mark.parametrize("which", ["tri", "strong"])
def test_map_round_trip(which, request):
    """x → l_m → x and l_m → x → l_m to 1e-12 m over the whole map (fibers from l_min to
    2·l_opt, rest lengths l_opt and 1.2·l_opt); x = 0 is the rest length; below l_min the
    fiber is clamped there. Closed forms in double precision: rounding only."""
    m = request.getfixturevalue(which)
    lopt = m.params.optimal_fiber_length
    for lr in (lopt, 1.2 * lopt):
        vm = VirtualMuscle(m, rest_length=lr)
        lm = np.linspace(m.constants.lmin, 2.0 * lopt, 501)
        x = vm.extension(lm)
        np.testing.assert_allclose(vm.fiber_length(x), lm, rtol=0, atol=1e-12)
        xg = np.linspace(float(x[0]), float(x[-1]), 501)
        np.testing.assert_allclose(vm.extension(vm.fiber_length(xg)), xg, rtol=0, atol=1e-12)
        assert float(vm.fiber_length(0.0)) == pytest.approx(lr, rel=1e-14)
        assert np.all(np.diff(x) > 0)  # a longer fiber is a longer actuator
        assert float(vm.fiber_length(float(x[0]) - 0.01)) == pytest.approx(
            m.constants.lmin, rel=1e-12)
        # cos φ = p/l_m = √(1 − (h/l_m)²), the muscle's own pennation angle
        np.testing.assert_allclose(vm.cos_pennation(lm), np.cos(m.pennation_angle(lm)),
                                   rtol=1e-12, atol=0)


@settings(deadline=None, max_examples=200)
@given(lm_n=st.floats(0.3, 1.9), v=st.floats(-1.0, 1.0), a=st.floats(0.0, 1.0),
       s_f=st.floats(0.01, 2.0), sigma=st.floats(0.5, 20.0))
def test_power_identity(lm_n, v, a, s_f, sigma):
    """The power the actuator delivers is the fiber's: F_tendon·ẋ = F_fiber·v_m with
    F_tendon = forces(x, ẋ, a).total, F_fiber = s_F·(F_CE + F_PE) at (l_m(x), σ·v_m), v_m the
    emulated muscle's own fiber velocity ẋ·cos φ; and the curves see σ·ẋ·cos φ. Rounding
    only: 1e-12 relative (+1e-12 of s_F·F0·v_max·l_opt for cancelling products)."""
    m = strong_muscle(get_muscle("TRIlong").params)
    vm = VirtualMuscle(m, force_scale=s_f, time_scale=sigma)
    x = float(vm.extension(lm_n * m.params.optimal_fiber_length))
    lm = float(vm.fiber_length(x))
    cos = float(vm.cos_pennation(lm))
    v_m = v * cos
    assert float(vm.fiber_velocity(x, v)) == pytest.approx(sigma * v_m, rel=1e-14)
    f_tendon = vm.forces(x, v, a).total
    f_fiber = s_f * m.fiber_force(lm, sigma * v_m, a).total_force
    scale = vm.max_isometric_force * m.params.max_contraction_velocity \
        * m.params.optimal_fiber_length
    assert f_tendon * v == pytest.approx(f_fiber * v_m, rel=1e-12, abs=1e-12 * scale)
    assert f_tendon == pytest.approx(f_fiber * cos, rel=1e-12, abs=1e-12 * s_f * 1500.0)
    assert float(vm.actuator_velocity(x, sigma * v_m)) == pytest.approx(v, rel=1e-12,
                                                                         abs=1e-15)


def test_no_pennation_is_the_identity():
    """h = 0 (BIClong): every map is the paper's fiber-only mapping, bit for bit —
    l_m = l_rest + x, x = l_m − l_rest, forces = s_F·Muscle.fiber_force(l_rest + x, σ·ẋ, a),
    the kernel's pennation constants are 0 and its forces equal the formula without them,
    the design target is F0·f_PE((l_opt + Δl)/l_opt). Exact (rtol = atol = 0)."""
    m = get_muscle("BIClong")
    p = m.params
    assert amap.thickness(p) == 0.0
    vm = VirtualMuscle(m, force_scale=0.07, time_scale=3.0, rest_length=0.12)
    c = vm.kernel_constants()
    assert c[H.h] == 0.0 and c[H.p_min] == 0.0 and c[H.p_rest] == 0.12 == c[H.l_rest]
    x = np.linspace(-0.05, 0.07, 49)
    v = np.linspace(-0.4, 0.4, 49)
    assert np.array_equal(vm.fiber_length(x), 0.12 + x)
    assert np.array_equal(vm.extension(0.12 + x), (0.12 + x) - 0.12)
    assert np.array_equal(vm.cos_pennation(0.12 + x), np.ones_like(x))
    r = vm.forces(x, v, 0.6)
    ref = m.fiber_force(0.12 + x, v * 3.0, 0.6)
    for got, want in ((r.active, ref.active_force), (r.passive, ref.passive_force),
                      (r.total, ref.total_force)):
        assert np.array_equal(got, want * 0.07)
    # scalar in, float out (as before)
    assert isinstance(vm.forces(0.01, 0.0, 0.5).total, float)
    # the kernel without pennation: the formula of the fiber-only mapping, unchanged
    out = np.zeros(3)
    for xi, vi in zip(x, v, strict=True):
        hill_total(c, xi, vi, 0.6, out)
        ln = (c[H.l_rest] + xi) / c[H.l_opt]
        fal = mk.active_force_length(ln, c[H.gamma])
        fpe = mk.passive_force_length(ln, c[H.kpe], c[H.e0])
        fv = mk.force_velocity(vi / c[H.v_max], 0.6, c[H.af], c[H.flen], c[H.d], c[H.fv0],
                               c[H.w0], c[H.slope])
        assert out[0] == 0.6 * fal * fv * c[H.f0]
        assert out[1] == fpe * c[H.f0]
    dl = np.linspace(-0.02, 0.05, 71)
    assert np.array_equal(passive_force(m, dl, "fiber"),
                          p.max_isometric_force * np.asarray(
                              m.passive_force_length((p.optimal_fiber_length + dl)
                                                     / p.optimal_fiber_length)))


@pytest.mark.parametrize("which", ["tri", "strong"])
def test_kernel_matches_forces(which, request):
    """The compiled hill_total (the controller's per tick) = VirtualMuscle.forces for a
    pennated muscle over a grid of x (from below the l_min clamp to 1.7·l_opt), ẋ
    (concentric to the f_v extrapolation) and a (below the floor to 1), with force and time
    scales: 1e-12 relative, and 1e-12·s_F·F0 absolute where f_v → 0 near −v_max (there the
    last-ulp difference of cos φ, p/l_m in the kernel and √(l_m² − h²)/l_m in the map, is
    amplified by the curve's steepness; measured ≤ 2e-12 relative, ≤ 1e-14 N)."""
    m = request.getfixturevalue(which)
    lopt = m.params.optimal_fiber_length
    for s_f, sigma in ((1.0, 1.0), (0.04, 5.0)):
        vm = VirtualMuscle(m, force_scale=s_f, time_scale=sigma)
        c = vm.kernel_constants()
        x_lo = float(vm.extension(m.constants.lmin)) - 0.005
        xs = np.linspace(x_lo, float(vm.extension(1.7 * lopt)), 41)
        vs = np.linspace(-1.2, 1.2, 13) * m.params.max_contraction_velocity * lopt / sigma
        acts = np.array([0.0, 0.005, 0.1, 0.5, 1.0])
        X, V, A = np.meshgrid(xs, vs, acts, indexing="ij")
        ref = vm.forces(X, V, A)
        got = np.zeros((3, *X.shape))
        out = np.zeros(3)
        for i in np.ndindex(X.shape):
            hill_total(c, X[i], V[i], A[i], out)
            got[(slice(None), *i)] = out
        atol = 1e-12 * vm.max_isometric_force
        for k, want in enumerate((ref.active, ref.passive, ref.total)):
            np.testing.assert_allclose(got[k], want, rtol=1e-12, atol=atol)
        assert np.all(ref.total >= 0) and np.any(ref.passive > 0.5 * vm.max_isometric_force)


def test_design_target_is_the_virtual_muscles_passive_force(tri, strong):
    """The "fiber" design target of a pennated muscle is the passive force along the tendon
    at the virtual muscle's map: F0·f_PE(l_m(x)/l_opt)·cos φ = VirtualMuscle.forces(x, 0,
    ·).passive (the same closed form: 1e-12 relative), below the fiber-only
    F0·f_PE((l_opt + x)/l_opt)."""
    for m in (tri, strong):
        vm = VirtualMuscle(m)
        x = np.linspace(-0.01, 0.4 * m.params.optimal_fiber_length, 81)
        target = passive_force(m, x, "fiber")
        np.testing.assert_allclose(target, vm.forces(x, 0.0, 0.0).passive, rtol=1e-12,
                                   atol=1e-12 * m.params.max_isometric_force)
        fiber_only = m.params.max_isometric_force * m.passive_force_length(
            (m.params.optimal_fiber_length + x) / m.params.optimal_fiber_length)
        pos = fiber_only > 1.0
        assert pos.sum() > 20 and np.all(target[pos] < fiber_only[pos])


# ---- against OpenSim -----------------------------------------------------------------------
@pytest.fixture(scope="module")
def strong_slider(opensim_arm, tmp_path_factory):
    """The constructed muscle in OpenSim (TRIlong's curve properties, STRONG's F0, l_opt,
    l_ts, φ0) on the slider of tests/test_muscle_opensim.py, and nseca's muscle read back
    from that model written as an .osim (so both use the same parameters)."""
    model, _ = opensim_arm
    tri = osim.Thelen2003Muscle.safeDownCast(model.getMuscles().get("TRIlong"))
    src = osim.Thelen2003Muscle("PENN05", *STRONG)
    copy_curve_properties(src, tri)
    slider = _slider_model(src)
    path = tmp_path_factory.mktemp("penn05") / "penn05.osim"
    slider[0].printToXML(str(path))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a clean model: nothing to warn about
        (m,) = load_osim(path).values()
    p = m.params
    assert (p.max_isometric_force, p.optimal_fiber_length, p.tendon_slack_length,
            p.pennation_angle_at_optimal) == STRONG
    return (*slider, m)


def _along_tendon(mus, state):
    """OpenSim's view of one realized state (forces in N, lengths in m, speeds in m/s)."""
    return {"lm": mus.getFiberLength(state), "phi": mus.getPennationAngle(state),
            "tendon": mus.getTendonForce(state),
            "active": mus.getActiveFiberForceAlongTendon(state),
            "passive": mus.getPassiveFiberForceAlongTendon(state),
            "fv": mus.getForceVelocityMultiplier(state),
            "p": mus.getFiberLengthAlongTendon(state),
            "v_m": mus.getFiberVelocity(state), "xdot": mus.getFiberVelocityAlongTendon(state)}


def _equilibrated(model, state, mus, activation):
    """:func:`_along_tendon` after OpenSim equilibrates the posed ``state`` at
    ``activation``."""
    mus.setActivation(state, activation)
    model.equilibrateMuscles(state)
    model.realizeDynamics(state)
    return _along_tendon(mus, state)


def _compare_equilibria(m, rows, activations):
    """Max errors / F0 of nseca's VirtualMuscle(m) at OpenSim's fiber lengths, v = 0:
    total vs tendon force, passive vs the passive fiber force along the tendon, active vs
    the active fiber force along the tendon over its f_v (OpenSim's f_v absorbs its
    equilibrium residual: it inverts the force–velocity curve of the state, so its fiber
    forces along the tendon sum to the tendon force; a·f_l·F0·cos φ is the v-free part),
    and the map's projected fiber vs OpenSim's fiber length along the tendon [m]."""
    vm = VirtualMuscle(m)
    f0 = m.params.max_isometric_force
    lm = np.array([r["lm"] for r in rows])
    a = np.asarray(activations, dtype=float)
    x = vm.extension(lm)
    r = vm.forces(x, np.zeros_like(x), a)

    def col(k):
        return np.array([row[k] for row in rows])

    p_rest = vm.kernel_constants()[H.p_rest]
    return {"tendon": float(np.max(np.abs(r.total - col("tendon")))) / f0,
            "passive": float(np.max(np.abs(r.passive - col("passive")))) / f0,
            "active": float(np.max(np.abs(r.active - col("active") / col("fv")))) / f0,
            "projection_m": float(np.max(np.abs(x + p_rest - col("p")))),
            "phi": (float(col("phi").min()), float(col("phi").max())),
            "lm_norm": (float(lm.min() / m.params.optimal_fiber_length),
                        float(lm.max() / m.params.optimal_fiber_length))}


ACTIVATIONS = (0.1, 0.4, 0.7, 1.0)


@pytest.mark.parametrize("name", PENNATED)
def test_arm26_pennated_muscles_match_opensim(opensim_arm, ours, name):
    """arm26's pennated muscles at OpenSim equilibria (equilibrateMuscles, zero speed) over
    elbow 0–120° × shoulder 0° and 45° × activation 0.1–1: nseca's force along the tendon at
    OpenSim's fiber length, VirtualMuscle(m).forces(extension(l_m), 0, a), is OpenSim's
    tendon force within TENDON_TOL·F0 (OpenSim's equilibrium tolerance is 1e-8·F0) and its
    fiber forces along the tendon within ALONG_TOL·F0 (the same function of l_m; the active
    one without OpenSim's residual-absorbing f_v, see _compare_equilibria); the extension
    plus p(l_rest) is OpenSim's fiber length along the tendon to 1e-15 m."""
    model, state = opensim_arm
    mus = osim.Thelen2003Muscle.safeDownCast(model.getMuscles().get(name))
    coords = model.getCoordinateSet()
    elbow, shoulder = coords.get("r_elbow_flex"), coords.get("r_shoulder_elev")
    rows, acts = [], []
    for sh in (0.0, 45.0):
        for deg in (0.0, 30.0, 60.0, 90.0, 120.0):
            for a in ACTIVATIONS:
                shoulder.setValue(state, math.radians(sh))
                elbow.setValue(state, math.radians(deg))
                shoulder.setSpeedValue(state, 0.0)
                elbow.setSpeedValue(state, 0.0)
                rows.append(_equilibrated(model, state, mus, a))
                acts.append(a)
    err = _compare_equilibria(ours[name], rows, acts)
    assert err["phi"][0] > 0.12, err  # pennated throughout
    assert err["tendon"] <= TENDON_TOL, err
    assert err["passive"] <= ALONG_TOL and err["active"] <= ALONG_TOL, err
    assert err["projection_m"] <= 1e-15, err


def test_strongly_pennated_muscle_matches_opensim(strong_slider):
    """The constructed φ0 = 0.5 rad muscle on the slider: musculotendon lengths putting the
    fiber at ≈ 0.5–1.5·l_opt (φ up to ≈ 1.2 rad) × activation 0.1–1, equilibrated at zero
    speed; the same comparisons and tolerances as for arm26."""
    model, state, mus, m = strong_slider
    coord = model.getCoordinateSet().get("x")
    p = m.params
    lopt, lts = p.optimal_fiber_length, p.tendon_slack_length
    rows, acts = [], []
    for a in ACTIVATIONS:
        for ln in (0.5, 0.7, 0.9, 1.1, 1.3, 1.5):
            lm = ln * lopt
            cos = float(np.cos(m.pennation_angle(lm)))
            f = (a * m.active_force_length(ln) + m.passive_force_length(ln)) * cos
            coord.setValue(state, lm * cos + lts * (1.0 + m.tendon_strain_from_force(f)))
            coord.setSpeedValue(state, 0.0)
            rows.append(_equilibrated(model, state, mus, a))
            acts.append(a)
    err = _compare_equilibria(m, rows, acts)
    assert err["lm_norm"][0] < 0.6 and err["lm_norm"][1] > 1.4, err
    assert err["phi"][1] > 1.0, err
    assert err["tendon"] <= TENDON_TOL, err
    assert err["passive"] <= ALONG_TOL and err["active"] <= ALONG_TOL, err
    assert err["projection_m"] <= 1e-15, err


def test_velocity_map_matches_opensim(opensim_arm, ours, strong_slider):
    """Away from equilibrium (fiber-length states ±3 % around it, zero musculotendon speed)
    OpenSim gives the fiber a velocity; its fiber velocity along the tendon is the actuator
    velocity ẋ: v_m = ẋ·cos φ (to 1e-12 m/s) and nseca's forces(x, ẋ, a).total is OpenSim's
    fiber force along the tendon (active + passive) within ALONG_TOL·F0 — concentric,
    eccentric and extrapolated (states where OpenSim's inverted f_v is ≤ 0 are not forces
    and are skipped, as in tests/test_muscle_opensim.py)."""
    model, _ = opensim_arm
    tri = osim.Thelen2003Muscle.safeDownCast(model.getMuscles().get("TRIlong"))
    cases = [(*_slider_model(tri), ours["TRIlong"]), strong_slider]
    for smodel, state, mus, m in cases:
        vm = VirtualMuscle(m)
        p = m.params
        f0, lopt, lts = p.max_isometric_force, p.optimal_fiber_length, p.tendon_slack_length
        coord = smodel.getCoordinateSet().get("x")
        seen = {"shortening": 0, "lengthening": 0}
        worst_f = worst_v = 0.0
        for ln in (0.7, 1.0, 1.3):
            for a in (0.2, 1.0):
                coord.setValue(state, lts * 1.02 + ln * lopt * math.cos(
                    p.pennation_angle_at_optimal))
                coord.setSpeedValue(state, 0.0)
                mus.setActivation(state, a)
                smodel.equilibrateMuscles(state)
                l0 = mus.getFiberLength(state)
                for d in np.linspace(-0.03, 0.03, 9):
                    mus.setFiberLength(state, l0 * (1.0 + d))
                    smodel.realizeDynamics(state)
                    o = _along_tendon(mus, state)
                    if o["fv"] <= 0.0:
                        continue
                    x = float(vm.extension(o["lm"]))
                    worst_v = max(worst_v, abs(float(vm.fiber_velocity(x, o["xdot"]))
                                               - o["v_m"]))
                    got = vm.forces(x, o["xdot"], a).total
                    worst_f = max(worst_f, abs(got - o["active"] - o["passive"]) / f0)
                    if abs(o["v_m"]) > 1e-6:
                        seen["shortening" if o["v_m"] < 0 else "lengthening"] += 1
        assert min(seen.values()) >= 5, seen
        assert worst_v <= 1e-12, worst_v
        assert worst_f <= ALONG_TOL, worst_f
