"""The muscle layer against OpenSim 4.6's Thelen2003Muscle (BIClong and TRIlong of arm26).

OpenSim 4.6 refuses arm26.osim as shipped (minimum_activation 0, min_control 1e-5); the
fixture copies it to a temporary folder and raises both to 0.01 explicitly, and our muscle
uses the same minimum_activation = 0.01 (every activation compared is ≥ 0.01 anyway).

Curves are compared on OpenSim *states*: a one-muscle slider model (ground → block) with
BIClong's properties as OpenSim read them from arm26.osim gives any musculotendon length;
setting the fiber-length state away from equilibrium makes OpenSim report f_l, f_PE, the
tendon strain and force, and (through its inverted force–velocity curve) the fiber
velocity and f_v at that consistent state, over the concentric, eccentric and extrapolated
branches. Equilibria come from ``Model.equilibrateMuscles``.
"""

from __future__ import annotations

import math
import re
import shutil
from pathlib import Path

import numpy as np
import opensim as osim  # a test dependency (pyproject [test]); the reference implementation
import pytest

from nseca.muscle import load_osim
from shared_data import OPENSIM_DATA

DATA = OPENSIM_DATA
ARM26 = DATA / "arm26.osim"

#: Curves are closed forms evaluated in double precision on both sides: 1e-6 relative is
#: the brief's bound (agreement is ~1e-12 in practice).
CURVE_RTOL = 1e-6
#: OpenSim's own equilibrium tolerance is 1e-8·F0 on the force balance; ours is 1e-10·F0.
EQ_RTOL = 1e-5


def _fixed_copy(tmp: Path) -> Path:
    """arm26.osim with minimum_activation and min_control raised to 0.01 (OpenSim 4.6 rule)."""
    text = ARM26.read_text()
    text, n1 = re.subn(r"<minimum_activation>\s*[^<]*</minimum_activation>",
                       "<minimum_activation>0.01</minimum_activation>", text)
    text, n2 = re.subn(r"<min_control>\s*[^<]*</min_control>",
                       "<min_control>0.01</min_control>", text)
    assert n1 == 6 and n2 == 6  # the six Thelen2003Muscle actuators
    out = tmp / "arm26_fixed.osim"
    out.write_text(text)
    return out


# the fixtures opensim_arm and ours live in conftest.py (shared with
# tests/test_emulation_pennation.py)


#: A Thelen2003Muscle's properties beyond F0, l_opt, l_ts and φ0 (its curves, dynamics
#: and limits).
CURVE_PROPERTIES = ("max_contraction_velocity", "activation_time_constant",
                    "deactivation_time_constant", "FmaxTendonStrain", "FmaxMuscleStrain",
                    "KshapeActive", "KshapePassive", "Af", "Flen", "fv_linear_extrap_threshold",
                    "maximum_pennation_angle", "minimum_activation")


def copy_curve_properties(dst, src) -> None:
    """Give OpenSim muscle ``dst`` the :data:`CURVE_PROPERTIES` and min_control of ``src``."""
    for prop in CURVE_PROPERTIES:
        dst.updPropertyByName(prop).assign(src.getPropertyByName(prop))
    dst.setMinControl(src.getMinControl())


def _slider_model(src):
    """A model whose only muscle copies ``src`` (an OpenSim Thelen2003Muscle), path length = q."""
    model = osim.Model()
    model.setGravity(osim.Vec3(0))
    body = osim.Body("block", 1.0, osim.Vec3(0), osim.Inertia(1e-3))
    joint = osim.SliderJoint("slider", model.getGround(), body)
    joint.updCoordinate().setName("x")
    model.addBody(body)
    model.addJoint(joint)
    mus = osim.Thelen2003Muscle("m", src.getMaxIsometricForce(), src.getOptimalFiberLength(),
                                src.getTendonSlackLength(),
                                src.getPennationAngleAtOptimalFiberLength())
    copy_curve_properties(mus, src)
    mus.addNewPathPoint("origin", model.getGround(), osim.Vec3(0))
    mus.addNewPathPoint("insertion", body, osim.Vec3(0))
    model.addForce(mus)
    state = model.initSystem()
    return model, state, osim.Thelen2003Muscle.safeDownCast(model.getMuscles().get("m"))


@pytest.fixture(scope="module")
def slider(opensim_arm):
    model, _ = opensim_arm
    src = osim.Thelen2003Muscle.safeDownCast(model.getMuscles().get("BIClong"))
    return _slider_model(src)


def _rel(a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    return np.abs(a - b) / np.maximum(np.abs(b), 1e-300)


def test_opensim_rejects_the_unmodified_file_and_load_osim_reports_it(tmp_path):
    osim.Logger.setLevelString("off")
    copy = tmp_path / "arm26.osim"
    shutil.copy(ARM26, copy)
    with pytest.raises(RuntimeError, match=r"[Mm]inimum activation"):
        osim.Model(str(copy)).initSystem()
    with pytest.warns(UserWarning, match=r"minimum_activation < 0\.01") as rec:
        muscles = load_osim(copy)
    assert any("min_control" in str(w.message) for w in rec)
    m = muscles["BIClong"]
    # kept, not changed
    assert m.params.minimum_activation == 0.0
    assert m.params.min_control == pytest.approx(1e-5)
    assert any("minimum_activation" in n for n in m.notes)
    assert any("min_control" in n for n in m.notes)


def test_parameters_match_what_opensim_reads(opensim_arm, ours):
    model, _ = opensim_arm
    for name, m in ours.items():
        o = osim.Thelen2003Muscle.safeDownCast(model.getMuscles().get(name))
        p = m.params
        pairs = [(p.max_isometric_force, o.getMaxIsometricForce()),
                 (p.optimal_fiber_length, o.getOptimalFiberLength()),
                 (p.tendon_slack_length, o.getTendonSlackLength()),
                 (p.pennation_angle_at_optimal, o.getPennationAngleAtOptimalFiberLength()),
                 (p.max_contraction_velocity, o.getMaxContractionVelocity()),
                 (p.fmax_tendon_strain, o.get_FmaxTendonStrain()),
                 (p.fmax_muscle_strain, o.get_FmaxMuscleStrain()),
                 (p.kshape_active, o.get_KshapeActive()),
                 (p.kshape_passive, o.get_KshapePassive()),
                 (p.af, o.get_Af()), (p.flen, o.get_Flen()),
                 (p.fv_linear_extrap_threshold, o.get_fv_linear_extrap_threshold()),
                 (p.maximum_pennation_angle, o.get_maximum_pennation_angle()),
                 (p.activation_time_constant, o.get_activation_time_constant()),
                 (p.deactivation_time_constant, o.get_deactivation_time_constant())]
        for ours_v, theirs in pairs:
            assert ours_v == theirs, name  # same decimal text → same double


def _states_over_fiber_lengths(slider, mt_length, activation, fiber_lengths):
    """OpenSim's view of the slider muscle at each fiber-length state (not equilibrium)."""
    model, state, mus = slider
    coord = model.getCoordinateSet().get("x")
    coord.setValue(state, mt_length)
    coord.setSpeedValue(state, 0.0)
    rows = []
    for lm in fiber_lengths:
        mus.setActivation(state, activation)
        mus.setFiberLength(state, float(lm))
        model.realizeDynamics(state)
        rows.append((mus.getFiberLength(state), mus.getActiveForceLengthMultiplier(state),
                     mus.getPassiveForceMultiplier(state), mus.getTendonStrain(state),
                     mus.getTendonForce(state), mus.getNormalizedFiberVelocity(state),
                     mus.getForceVelocityMultiplier(state), mus.getActivation(state),
                     mus.getLength(state)))
    return np.array(rows)


def test_force_length_curves_match_opensim(slider, ours):
    m = ours["BIClong"]
    lopt, lts = m.params.optimal_fiber_length, m.params.tendon_slack_length
    fibers = np.linspace(0.45, 1.85, 57) * lopt
    rows = _states_over_fiber_lengths(slider, lts * 1.2 + 1.9 * lopt, 0.6, fibers)
    lm, fal, fpe = rows[:, 0], rows[:, 1], rows[:, 2]
    assert np.allclose(lm, fibers, rtol=0, atol=0)
    assert _rel(m.active_force_length(lm / lopt), fal).max() <= CURVE_RTOL
    pos = fpe > 0
    assert pos.sum() > 20 and np.all(m.passive_force_length(lm[~pos] / lopt) == 0.0)
    assert _rel(m.passive_force_length(lm[pos] / lopt), fpe[pos]).max() <= CURVE_RTOL


def test_tendon_curve_matches_opensim(slider, ours):
    """Slack, toe (0 < ε ≤ ε_toe ≈ 0.61 ε0) and linear region up to ~3.6 ε0."""
    m = ours["BIClong"]
    lopt, lts = m.params.optimal_fiber_length, m.params.tendon_slack_length
    lmt = 1.05 * lts + lopt
    strains = np.linspace(-0.005, 0.12, 51)
    rows = _states_over_fiber_lengths(slider, lmt, 0.6, lmt - lts * (1.0 + strains))
    strain, ft = rows[:, 3], rows[:, 4]
    assert np.allclose(strain, strains, rtol=0, atol=1e-12)
    e_toe = m.tendon_strain_from_force(0.33)
    toe = (strain > 0) & (strain <= e_toe)
    lin = strain > e_toe
    assert toe.sum() >= 5 and lin.sum() >= 20 and np.any(strain <= 0)
    f0 = m.params.max_isometric_force
    pos = strain > 0
    assert _rel(f0 * m.tendon_force_length(strain[pos]), ft[pos]).max() <= CURVE_RTOL
    assert np.all(m.tendon_force_length(strain[~pos]) == 0.0)
    assert np.all(ft[~pos] == 0.0)


def test_force_velocity_matches_opensim_at_consistent_states(slider, ours):
    """f_v at the fiber velocity OpenSim derives for each state, across all three branches."""
    m = ours["BIClong"]
    lopt, lts = m.params.optimal_fiber_length, m.params.tendon_slack_length
    checked = {"concentric": 0, "eccentric": 0, "extrapolated": 0}
    for a in (0.05, 0.3, 1.0):
        lmt = lts * 1.02 + 1.0 * lopt
        eq = m.equilibrium(lmt, a)
        fibers = eq.fiber_length * (1.0 + np.linspace(-0.03, 0.03, 41))
        rows = _states_over_fiber_lengths(slider, lmt, a, fibers)
        vn, fv_os, a_os = rows[:, 5], rows[:, 6], rows[:, 7]
        ok = fv_os > 0  # below zero OpenSim's state-inverted f_v is not a force (we give 0)
        fv = m.force_velocity(vn[ok], a_os[ok])
        assert _rel(fv, fv_os[ok]).max() <= CURVE_RTOL
        checked["concentric"] += int(np.sum(fv_os[ok] < 1))
        checked["eccentric"] += int(np.sum((fv_os > 1) & (fv_os < 0.95 * 1.8)))
        checked["extrapolated"] += int(np.sum(fv_os > 0.95 * 1.8))
    assert min(checked.values()) >= 5, checked


def test_force_velocity_at_a_lengthening_speed_after_equilibration(slider, ours):
    """The brief's recipe: nonzero musculotendon speed, equilibrate, read v and f_v."""
    model, state, mus = slider
    m = ours["BIClong"]
    coord = model.getCoordinateSet().get("x")
    lopt, lts = m.params.optimal_fiber_length, m.params.tendon_slack_length
    got = []
    for speed in (-0.6, -0.2, -0.05, 0.05, 0.2, 0.6):
        coord.setValue(state, lts * 1.02 + 1.1 * lopt)
        coord.setSpeedValue(state, speed)
        mus.setActivation(state, 0.5)
        model.equilibrateMuscles(state)
        model.realizeDynamics(state)
        vn = mus.getNormalizedFiberVelocity(state)
        assert vn != 0.0
        got.append((m.force_velocity(vn, 0.5), mus.getForceVelocityMultiplier(state)))
        # and our speed-sharing equilibrium agrees with OpenSim's heuristic
        eq = m.equilibrium(coord.getValue(state), 0.5, velocity=speed)
        assert eq.fiber_length == pytest.approx(mus.getFiberLength(state), rel=EQ_RTOL)
        assert eq.tendon_force == pytest.approx(mus.getTendonForce(state), rel=EQ_RTOL)
    got = np.array(got)
    assert _rel(got[:, 0], got[:, 1]).max() <= CURVE_RTOL


def _opensim_equilibria(slider, lengths, activations):
    model, state, mus = slider
    coord = model.getCoordinateSet().get("x")
    out = []
    for lmt, a in zip(lengths, activations, strict=True):
        coord.setValue(state, float(lmt))
        coord.setSpeedValue(state, 0.0)
        mus.setActivation(state, float(a))
        model.equilibrateMuscles(state)
        model.realizeDynamics(state)
        out.append((mus.getFiberLength(state), mus.getTendonForce(state),
                    mus.getActiveFiberForce(state), mus.getPassiveFiberForce(state)))
    return np.array(out)


def test_equilibrium_matches_opensim_over_the_physiological_range(slider, ours):
    """Fiber 0.5–1.8 l_opt × activation 0.01–1: fiber length and tendon force ≤ 1e-5."""
    m = ours["BIClong"]
    lopt = m.params.optimal_fiber_length
    acts = np.array([0.01, 0.05, 0.2, 0.5, 0.8, 1.0])
    target = np.linspace(0.5, 1.8, 14)
    # musculotendon lengths that put the fiber at the target lengths (from our rigid guess)
    lmt, a = [], []
    for act in acts:
        for ln in target:
            f = act * m.active_force_length(ln) + m.passive_force_length(ln)
            lmt.append(ln * lopt + m.params.tendon_slack_length
                       * (1 + m.tendon_strain_from_force(f)))
            a.append(act)
    lmt, a = np.array(lmt), np.array(a)
    ref = _opensim_equilibria(slider, lmt, a)
    eq = m.equilibrium(lmt, a)
    assert eq.normalized_fiber_length.min() < 0.51 and eq.normalized_fiber_length.max() > 1.79
    assert _rel(eq.fiber_length, ref[:, 0]).max() <= EQ_RTOL
    assert _rel(eq.tendon_force, ref[:, 1]).max() <= EQ_RTOL
    assert _rel(eq.active_fiber_force, ref[:, 2]).max() <= EQ_RTOL
    passive = ref[:, 3] > 1e-3 * m.params.max_isometric_force
    assert _rel(eq.passive_fiber_force[passive], ref[passive, 3]).max() <= EQ_RTOL
    # rigid tendon: the fiber takes the whole stretch beyond the slack length
    rig = m.equilibrium(lmt, a, tendon="rigid")
    assert np.allclose(rig.fiber_length, lmt - m.params.tendon_slack_length, rtol=0,
                       atol=1e-15)
    assert np.all(rig.fiber_length > eq.fiber_length)


@pytest.mark.parametrize("name", ["BIClong", "TRIlong"])
def test_equilibrium_in_the_arm26_model_matches_opensim(opensim_arm, ours, name):
    """Musculotendon lengths of arm26 itself (elbow 0–120°); TRIlong is pennated (12°)."""
    model, state = opensim_arm
    mus = osim.Thelen2003Muscle.safeDownCast(model.getMuscles().get(name))
    elbow = model.getCoordinateSet().get("r_elbow_flex")
    m = ours[name]
    lmt, a, ref = [], [], []
    for deg in (0.0, 30.0, 60.0, 90.0, 120.0):
        for act in (0.02, 0.4, 1.0):
            elbow.setValue(state, math.radians(deg))
            mus.setActivation(state, act)
            model.equilibrateMuscles(state)
            model.realizeDynamics(state)
            lmt.append(mus.getLength(state))
            a.append(act)
            ref.append((mus.getFiberLength(state), mus.getTendonForce(state),
                        mus.getPennationAngle(state)))
    ref = np.array(ref)
    eq = m.equilibrium(np.array(lmt), np.array(a))
    assert _rel(eq.fiber_length, ref[:, 0]).max() <= EQ_RTOL
    assert _rel(eq.tendon_force, ref[:, 1]).max() <= EQ_RTOL
    if name == "TRIlong":
        assert ref[:, 2].min() > 0.15
        assert _rel(eq.pennation_angle, ref[:, 2]).max() <= EQ_RTOL
    # docs/conventions.md, "BIClong": the fiber is about 0.149 m at elbow 0° and 0.100 m
    # at 90° (hanging arm)
    # (OpenSim and we give 0.14858 m and 0.10055 m at activation 0.01)
    if name == "BIClong":
        low = m.equilibrium([lmt[0], lmt[9]], 0.01).fiber_length
        assert low == pytest.approx([0.149, 0.100], abs=1e-3)


def test_activation_dynamics_match_opensim(slider, ours):
    """da/dt of BIClong's first-order activation dynamics against the activation model of
    OpenSim's Thelen2003Muscle (MuscleFirstOrderActivationDynamicModel, with BIClong's
    τ_act = 0.01 s, τ_deact = 0.04 s and minimum_activation 0.01), activating and
    deactivating, including activations below the floor (both clamp them). Closed form on
    both sides: 1e-12 relative (agreement is to rounding)."""
    _, _, mus = slider
    model = mus.getActivationModel()
    m = ours["BIClong"]
    assert model.get_activation_time_constant() == m.params.activation_time_constant
    assert model.get_deactivation_time_constant() == m.params.deactivation_time_constant
    assert model.get_minimum_activation() == m.params.minimum_activation == 0.01
    grid = np.array([0.0, 0.005, 0.01, 0.05, 0.2, 0.5, 0.8, 0.99, 1.0])
    a, u = (x.ravel() for x in np.meshgrid(grid, grid))
    ref = np.array([model.calcDerivative(float(ai), float(ui)) for ai, ui in zip(a, u,
                                                                                  strict=True)])
    got = m.activation_derivative(a, u)
    assert np.sum(ref > 0) >= 20 and np.sum(ref < 0) >= 20
    assert np.allclose(got, ref, rtol=1e-12, atol=1e-12)
