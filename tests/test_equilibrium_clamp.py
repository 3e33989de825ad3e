"""Musculotendon equilibria at the fiber's lower bound against OpenSim 4.6's Thelen2003Muscle.

Where no fiber length balances fiber and tendon (the fiber force along the tendon exceeds
the tendon force even at the shortest fiber l_min, or l_mt − l_ts ≤ l_min·cos φ_max),
OpenSim returns the fiber at l_min (``initMuscleState``'s Warning_FiberAtLowerBound), and
its state then reports no fiber velocity, f_v = 1 and no active or total fiber force
unless the tendon pulls the fiber longer (``calcFiberVelocityInfo``,
``calcMuscleDynamicsInfo``). :func:`nseca.muscle.equilibrium.solve` returns the same
states (``clamped``/``bound``). Each state is compared with ``Model.equilibrateMuscles``
(``computeInitialFiberEquilibrium``) on a one-muscle slider model copying the muscle
(``_slider_model`` of tests/test_muscle_opensim.py): BIClong (straight, l_min = 0),
BIClong with φ_max = 0 (l_min = 0.01·l_opt), TRIlong (pennated, 12°) and the medial
gastrocnemius of the 92-muscle gait model (pennated, 17°), at and beyond the clamp, with
activations 0.01, 0.5, 1 and musculotendon speeds 0, ±1, ±3 l_opt/s; then random states
of a dozen muscles of the gait model.

Tolerance :data:`TOL` = 1e-5: relative for the fiber length and the pennation angle,
1e-5·F0 for forces, 1e-5·max(|v|, v_max·l_opt) for the fiber velocity. OpenSim stops its
Newton iteration at |F_T − F_M·cos φ| < 1e-8·F0 (we at 1e-10·F0), so forces agree to about
1e-8·F0 and lengths to that over the series stiffness, which the compliant toe of the
tendon and the steep pennation near φ_max amplify; the fiber velocity is OpenSim's
inverted f_v of that balance, amplified again by the flat extrapolated branch of f_v at
low activation. 1e-5 is the bound of the other OpenSim comparisons
(tests/test_muscle_opensim.py, EQ_RTOL). At a clamped state both sides are closed forms at
l_min and agree to rounding.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

osim = pytest.importorskip("opensim")

from nseca.muscle import EquilibriumResult, curves, load_osim  # noqa: E402
from shared_data import OPENSIM_DATA  # noqa: E402
from test_muscle_opensim import _slider_model  # noqa: E402

pytestmark = pytest.mark.usefixtures("opensim_quiet")

#: The 92-muscle gait model (OpenSim's gait2392, scaled to subject01).
GAIT = OPENSIM_DATA / "subject01_gait2392_scaled.osim"
TOL = 1e-5
#: OpenSim's equilibrium tolerance (computeInitialFiberEquilibrium), a fraction of F0.
OPENSIM_TOL = 1e-8
FIELDS = ("fiber_length", "pennation_angle", "tendon_force", "active_fiber_force",
          "fiber_velocity", "fiber_force", "passive_fiber_force")
#: A dozen muscles of the gait model, all pennated (5°–25°).
GAIT_MUSCLES = ("med_gas_r", "soleus_r", "semimem_r", "lat_gas_r", "tib_post_r",
                "flex_dig_r", "per_brev_r", "vas_int_r", "glut_med1_r", "rect_fem_r",
                "bifemsh_r", "tib_ant_r")


def _floored(m):
    """``m`` with the activation floors OpenSim 4.6 requires (≥ 0.01), as the OpenSim side."""
    p = m.params
    floor = max(p.minimum_activation, 0.01)
    return m.__class__(p.replace(minimum_activation=floor,
                                 min_control=max(p.min_control, floor)))


@pytest.fixture(scope="module")
def gait(opensim_quiet):
    """(OpenSim's gait model with its activation floors raised, nseca's muscles of it)."""
    from nseca.activation.opensim_so import load_model

    assert GAIT.is_file(), f"OpenSim test data missing: {GAIT}"
    model, _ = load_model(GAIT)
    model.initSystem()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # minimum_activation/min_control notes
        ours = load_osim(GAIT)
    return model, ours


def _os_muscle(model, name):
    return osim.Thelen2003Muscle.safeDownCast(model.getMuscles().get(name))


@pytest.fixture(scope="module", params=["BIClong", "BIClong, φ_max = 0", "TRIlong",
                                        "med_gas_r"])
def case(request, opensim_arm, ours, gait):
    """(OpenSim slider model, our muscle) of one constructed case."""
    if request.param == "med_gas_r":
        return _slider_model(_os_muscle(gait[0], "med_gas_r")), _floored(gait[1]["med_gas_r"])
    name = request.param.split(",")[0]
    slider, m = _slider_model(_os_muscle(opensim_arm[0], name)), ours[name]
    if "φ_max = 0" in request.param:
        model = slider[0]
        slider[2].set_maximum_pennation_angle(0.0)
        state = model.initSystem()
        slider = (model, state, _os_muscle(model, "m"))
        assert slider[2].getMinimumFiberLength() == pytest.approx(
            0.01 * m.params.optimal_fiber_length)
        m = m.__class__(m.params.replace(maximum_pennation_angle=0.0))
    return slider, m


def _opensim(slider, lmt, a, v, fiber_length=None):
    """OpenSim's view of each state: its equilibrium (``equilibrateMuscles``) or, given
    ``fiber_length``, its state at that fiber length. Returns (the fields, the distance of
    the state from OpenSim's own fixed point [N] (see below), whether OpenSim answered),
    with NaN rows where it raised."""
    model, state, mus = slider
    coord = model.getCoordinateSet().get("x")
    vscale = mus.getMaxContractionVelocity() * mus.getOptimalFiberLength()
    rows = []
    for i, (x, ai, vi) in enumerate(zip(lmt, a, v, strict=True)):
        coord.setValue(state, float(x))
        coord.setSpeedValue(state, float(vi))
        mus.setActivation(state, float(ai))
        try:
            if fiber_length is None:
                model.equilibrateMuscles(state)
            else:
                mus.setFiberLength(state, float(fiber_length[i]))
            model.realizeDynamics(state)
        except RuntimeError:  # MuscleCannotEquilibrate (Newton's 20 iterations)
            rows.append((math.nan,) * (len(FIELDS) + 3))
            continue
        # OpenSim's speed split at the state (initMuscleState's velocityFunc): the f_v it
        # gives, against the state's f_v (from the balance), times a·f_l·cos φ·F0
        km, kt = mus.getFiberStiffnessAlongTendon(state), mus.getTendonStiffness(state)
        dml = mus.getLengtheningSpeed(state)
        cos = math.cos(mus.getPennationAngle(state))
        taut = mus.getTendonLength(state) > mus.getTendonSlackLength()
        dtl = km / (km + kt) * dml if abs(km + kt) > 1e-14 and taut else dml
        rows.append((mus.getFiberLength(state), mus.getPennationAngle(state),
                     mus.getTendonForce(state), mus.getActiveFiberForce(state),
                     mus.getFiberVelocity(state), mus.getFiberForce(state),
                     mus.getPassiveFiberForce(state), (dml - dtl) * cos / vscale,
                     mus.getForceVelocityMultiplier(state),
                     mus.getActivation(state) * mus.getActiveForceLengthMultiplier(state)
                     * cos * mus.getMaxIsometricForce()))
    out = np.array(rows)
    ref = {f: out[:, i] for i, f in enumerate(FIELDS)}
    vn_split, fv, weight = out[:, len(FIELDS)], out[:, len(FIELDS) + 1], out[:, -1]
    ok = np.isfinite(out[:, 0])
    defect = np.full(len(out), math.nan)
    defect[ok] = np.abs(_fv(mus, vn_split[ok], np.asarray(a)[ok]) - fv[ok]) * weight[ok]
    return ref, defect, ok


def _fv(mus, vn, a):
    """OpenSim's f_v (``calcfvInv``) at normalized fiber speed ``vn``: through our curve,
    which tests/test_muscle_opensim.py checks against it to 1e-6 (1e-12 in practice)."""
    return curves.force_velocity(vn, np.maximum(a, mus.getMinimumActivation()), mus.get_Af(),
                                 mus.get_Flen(), mus.get_fv_linear_extrap_threshold())


def _errors(m, eq, ref, mask):
    """Per field, the largest difference over the states ``mask`` over its allowance, in
    units of TOL (≤ 1 passes): TOL relative for lengths and angles, TOL·F0 for forces,
    TOL·max(|v|, v_max·l_opt) for the fiber velocity plus OpenSim's force tolerance carried
    to it through the inverse f_v curve (OpenSim's fiber velocity is the inverse f_v of
    (f_SE/cos φ − f_PE)/(a·f_l) at a balance it meets to OPENSIM_TOL·F0)."""
    p = m.params
    f0, vmax = p.max_isometric_force, p.max_contraction_velocity * p.optimal_fiber_length
    out = {}
    for f in FIELDS:
        ours, theirs = np.asarray(getattr(eq, f))[mask], ref[f][mask]
        if f in ("fiber_length", "pennation_angle"):
            allow = TOL * np.abs(theirs)
        elif f == "fiber_velocity":
            a = np.asarray(eq.activation)[mask]
            weight = a * np.asarray(eq.active_force_length_multiplier)[mask] * np.cos(
                np.asarray(eq.pennation_angle)[mask])
            slope = curves.force_velocity_derivative(
                np.asarray(eq.normalized_fiber_velocity)[mask], a, p.af, p.flen,
                p.fv_linear_extrap_threshold)
            allow = (TOL * np.maximum(np.abs(theirs), vmax)
                     + vmax * OPENSIM_TOL / np.maximum(weight * slope, 1e-300))
        else:
            allow = np.full(theirs.shape, TOL * f0)
        d = np.abs(ours - theirs)
        ratio = np.where(d == 0.0, 0.0, d / np.where(allow > 0, allow, 1e-300))
        out[f] = float(TOL * np.max(ratio, initial=0.0))
    return out


def _check_against_opensim(slider, m, lmt, a, v):
    """Compare ``m.equilibrium`` with OpenSim's equilibria of the states; returns (our
    result, OpenSim's, where OpenSim answered, where its answer is compared, the worst
    errors there).

    Not compared with OpenSim's answer, but checked by OpenSim at our fiber length (the
    same fields and, but for the first kind, on the fixed point of OpenSim's speed split):
    - a musculotendon shortening faster than the fiber's maximum speed at the activation,
      v_mt·cos φ < −v_max·l_opt·(0.25 + 0.75·a): no balance keeps the tendon taut, the
      split jumps at tendon slack and neither OpenSim nor we have a fixed point;
    - where OpenSim's answer, away from l_min, is further than 100× its tolerance from its
      own fixed point (its Newton tests the balance at the f_v of the previous iterate);
    - where it stops at l_min = 0 of a straight muscle although a balance exists above
      (its dF_T/dl_m, calcDFseDlce, is 0/0 at l_m = 0 without pennation: the iterate
      never leaves 0).
    """
    c, p = m.constants, m.params
    f0, vmax = p.max_isometric_force, p.max_contraction_velocity * p.optimal_fiber_length
    ref, defect, ok = _opensim(slider, lmt, a, v)
    eq = m.equilibrium(lmt, a, velocity=v)
    overspeed = (v * np.cos(eq.pennation_angle)
                 < -vmax * (0.25 + 0.75 * np.asarray(eq.activation)))
    at_min = ok & (ref["fiber_length"] <= c.lmin)
    ours_at_min = np.asarray(eq.fiber_length) == c.lmin
    assert np.all(at_min | ~ours_at_min | ~ok | overspeed)  # no clamp where OpenSim balances
    stuck = at_min & ~ours_at_min & ~overspeed
    assert c.lmin == 0.0 or not stuck.any(), "only at a straight muscle's l_min = 0"
    proper = ok & ~stuck & ~overspeed & (at_min | (defect <= 100 * OPENSIM_TOL * f0))
    err = _errors(m, eq, ref, proper)
    assert max(err.values()) <= TOL, err
    clamped_os = at_min & (ref["fiber_velocity"] == 0.0) & (ref["fiber_force"] == 0.0)
    assert np.array_equal(eq.clamped[proper], clamped_os[proper])
    other = np.flatnonzero(ok & ~proper)
    if other.size:
        there, d_there, ok_there = _opensim(slider, lmt[other], a[other], v[other],
                                            np.asarray(eq.fiber_length)[other])
        assert ok_there.all()
        sub = EquilibriumResult(**{k: (x[other] if isinstance(x, np.ndarray) else x)
                                   for k, x in eq.to_dict().items()})
        err_there = _errors(m, sub, there, np.ones(other.size, dtype=bool))
        assert max(err_there.values()) <= TOL, err_there
        fixed = d_there <= 10 * OPENSIM_TOL * f0
        assert np.all(fixed | overspeed[other]), d_there
    return eq, ref, ok, proper, err


def _clamp_threshold(m, a):
    """The musculotendon length below which activation ``a`` clamps the isometric fiber:
    the tendon then carries (a·f_l + f_PE)·cos φ_max at l_min."""
    c = m.constants
    ln = c.lmin / c.lopt
    f = (a * m.active_force_length(ln) + m.passive_force_length(ln)) * c.cos_max
    return c.lts * (1.0 + m.tendon_strain_from_force(f)) + c.lmin * c.cos_max


def test_constructed_states_at_and_beyond_the_clamp_match_opensim(case):
    slider, m = case
    c, p = m.constants, m.params
    lopt = p.optimal_fiber_length
    base = c.lts + c.lmin * c.cos_max  # no fiber fits at or below it
    lmt, a, v = [], [], []
    for act in (0.01, 0.5, 1.0):
        star = _clamp_threshold(m, act)
        lengths = [base - 0.05 * lopt, base, 0.5 * (base + star), star - 0.002 * lopt,
                   star + 0.0005 * lopt, star + 0.002 * lopt, star + 0.005 * lopt,
                   star + 0.02 * lopt, star + 0.2 * lopt]
        for x in lengths:
            for speed in (0.0, -1.0, 1.0, -3.0, 3.0):
                lmt.append(x)
                a.append(act)
                v.append(speed * lopt)
    lmt, a, v = np.array(lmt), np.array(a), np.array(v)
    eq, ref, ok, proper, _ = _check_against_opensim(slider, m, lmt, a, v)
    # OpenSim answers every state but a few shortening ones near the bound (its Newton
    # does not converge in its 20 iterations there)
    assert ok.mean() > 0.95 and np.all(ok | (v < 0))
    at_min = ref["fiber_length"] <= c.lmin
    os_clamped = at_min & (ref["fiber_velocity"] == 0.0) & (ref["fiber_force"] == 0.0)
    print(f"{m.name}: {int(proper.sum())} of {lmt.size} states compared with OpenSim's answer")
    assert proper.sum() >= (0.9 if c.lmin > 0 else 0.75) * lmt.size
    # all three kinds occur: clamped, at l_min but pulled longer (lengthening), balanced
    assert eq.clamped.sum() >= 20
    lengthening = proper & at_min & ~os_clamped
    assert lengthening.sum() >= 2 and np.all(v[lengthening] > 0)
    assert np.all(eq.fiber_velocity[lengthening] > 0)
    assert (~at_min & proper).sum() >= 20
    # what a clamped state carries (EquilibriumResult's docstring)
    label = "maximum_pennation_angle" if c.h > 0 else "minimum_fiber_length"
    assert set(eq.bound[eq.clamped]) == {label} and set(eq.bound[~eq.clamped]) == {""}
    assert np.all(eq.residual[eq.clamped] >= 0.0)
    assert np.all(np.abs(eq.residual[~eq.clamped]) <= 1e-8 * p.max_isometric_force)


def test_medial_gastrocnemius_of_the_gait_model_at_0_3926_m(gait):
    """med_gas_r at l_mt 0.3926 m, activation 0.5: OpenSim 4.6 clamps the fiber at l_min =
    0.0176 m (φ_max = 84.3°) and reports the tendon's 3.0 N; so do we, at every speed, and
    with OpenSim's computeInitialFiberEquilibrium as with equilibrateMuscles."""
    model, muscles = gait
    m = _floored(muscles["med_gas_r"])
    slider = _slider_model(_os_muscle(model, "med_gas_r"))
    speeds = np.array([0.0, -0.18, -0.06, 0.06, 0.18])  # 0, ±1 and ±3 l_opt/s
    lmt, a = np.full(speeds.size, 0.3926), np.full(speeds.size, 0.5)
    ref, _, ok = _opensim(slider, lmt, a, speeds)
    assert ok.all()
    eq = m.equilibrium(lmt, a, velocity=speeds)
    assert eq.clamped.all() and set(eq.bound) == {"maximum_pennation_angle"}
    err = _errors(m, eq, ref, ok)
    assert max(err.values()) <= TOL, err
    assert eq.fiber_length[0] == pytest.approx(0.0176, abs=1e-4)
    assert eq.tendon_force[0] == pytest.approx(3.007, abs=1e-3)
    # computeInitialFiberEquilibrium on the muscle itself gives the same state
    sm, state, mus = slider
    sm.getCoordinateSet().get("x").setValue(state, 0.3926)
    sm.getCoordinateSet().get("x").setSpeedValue(state, 0.0)
    mus.setActivation(state, 0.5)
    mus.computeInitialFiberEquilibrium(state)
    sm.realizeDynamics(state)
    one = m.equilibrium(0.3926, 0.5)
    assert one.clamped is True
    assert one.fiber_length == mus.getFiberLength(state)
    assert one.pennation_angle == mus.getPennationAngle(state)
    assert one.tendon_force == pytest.approx(mus.getTendonForce(state), rel=TOL)
    assert one.active_fiber_force == mus.getActiveFiberForce(state) == 0.0


def test_random_states_of_the_gait_model_match_opensim(gait):
    """300 states per muscle for a dozen muscles of the gait model: half near the bound
    (l_mt within −0.05…0.4 l_opt of l_ts + l_min·cos φ_max), half over 0.2…1.8 l_opt;
    activation 0.01–1; 30 % isometric, the rest at speeds up to ±3 l_opt/s.

    Compared wherever OpenSim answers, clamped states included (see
    :func:`_check_against_opensim`). Where OpenSim raises (its Newton does not converge in
    20 iterations: shortening states only, ~0.1 %) there is nothing to compare."""
    model, muscles = gait
    rng = np.random.default_rng(2392)
    n = 300
    worst = dict.fromkeys(FIELDS, 0.0)
    counts = {"states": 0, "compared": 0, "clamped": 0, "raised": 0, "checked_at_ours": 0}
    for name in GAIT_MUSCLES:
        m = _floored(muscles[name])
        c, lopt = m.constants, m.params.optimal_fiber_length
        assert c.h > 0, name
        base = c.lts + c.lmin * c.cos_max
        lmt = np.concatenate([base + lopt * rng.uniform(-0.05, 0.4, n // 2),
                              c.lts + lopt * rng.uniform(0.2, 1.8, n - n // 2)])
        a = rng.uniform(0.01, 1.0, n)
        v = rng.uniform(-3.0, 3.0, n) * lopt
        v[rng.uniform(size=n) < 0.3] = 0.0
        eq, _, ok, proper, err = _check_against_opensim(
            _slider_model(_os_muscle(model, name)), m, lmt, a, v)
        assert np.all(v[~ok] < 0), name
        worst = {f: max(worst[f], err[f]) for f in FIELDS}
        counts["states"] += n
        counts["compared"] += int(proper.sum())
        counts["clamped"] += int(eq.clamped[proper].sum())
        counts["raised"] += int((~ok).sum())
        counts["checked_at_ours"] += int((ok & ~proper).sum())
    assert counts["raised"] + counts["checked_at_ours"] <= 0.01 * counts["states"], counts
    assert counts["clamped"] >= 200, counts
    print(f"gait model vs OpenSim: {counts}; worst error over TOL's allowance × TOL: "
          + ", ".join(f"{k} {x:.1e}" for k, x in worst.items()))


def test_compiled_path_clamps_the_same_states(gait, monkeypatch):
    """From COMPILED_THRESHOLD states on the balance is compiled; the clamp is decided in
    NumPy before: the same answers as the NumPy sweep (1e-12: the same iteration)."""
    from nseca.muscle import equilibrium as eqmod

    m = _floored(gait[1]["soleus_r"])
    c, lopt = m.constants, m.params.optimal_fiber_length
    rng = np.random.default_rng(5)
    k = eqmod.COMPILED_THRESHOLD * 2
    lmt = c.lts + c.lmin * c.cos_max + lopt * rng.uniform(-0.05, 0.6, k)
    a, v = rng.uniform(0.01, 1.0, k), rng.uniform(-3.0, 3.0, k) * lopt
    for speed in (0.0, v):
        big = m.equilibrium(lmt, a, velocity=speed)
        monkeypatch.setattr(eqmod, "COMPILED_THRESHOLD", 10**12)
        small = m.equilibrium(lmt, a, velocity=speed)
        monkeypatch.undo()
        assert (~big.clamped).sum() >= eqmod.COMPILED_THRESHOLD and big.clamped.sum() > 100
        assert np.array_equal(big.clamped, small.clamped)
        for f in ("fiber_length", "tendon_force", "active_fiber_force", "fiber_velocity"):
            assert np.allclose(getattr(big, f), getattr(small, f), rtol=1e-12, atol=1e-12), f
