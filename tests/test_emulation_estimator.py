"""Length and velocity of the virtual muscle from the sensors (Eq. 18) vs the true state."""

from __future__ import annotations

import numpy as np
import pytest

from nseca.control.model import ControllerModel
from nseca.emulation import EstimatorSettings, estimate_series
from nseca.errors import ParameterError
from nseca.sim.experiments.contraction import run_contraction
from nseca.sim.experiments.setup import ExperimentSetup


def test_exact_kinematics_recover_length_and_velocity():
    """Synthetic noiseless sensors of a known motion: ξ(t) and θ_m(t) built from Eq. 14 and
    Eq. 18 for x(t) = x0 + ½·A·t² (constant acceleration) at a tension F(t) = 10 + 3 sin t N.
    The raw length is exact (1e-12 m), and the type-3 tracking filter's velocity has no
    steady lag: after its transient (≫ 3/ω0) only the forward-Euler delay of ≈ 1.5 ticks
    remains."""
    setup = ExperimentSetup()
    model = ControllerModel.from_profile(setup.profile, setup.mechanism)
    mech = model.mechanism
    dt = 1e-3
    t = np.arange(3001) * dt
    acc = 0.004
    x = 0.01 + 0.5 * acc * t**2
    f = 10.0 + 3.0 * np.sin(t)
    xi = np.asarray(mech.xi_from_tension(f))
    defl = mech.b - xi
    theta = (x - np.asarray(mech.extension(xi)) - f / model.cable_stiffness) \
        * model.gear_ratio / model.wheel_radius
    est = estimate_series(model, EstimatorSettings(velocity_bandwidth=8.0), dt, defl, theta, f)
    # raw Eq. 18 (without the stretch) + this sample's stretch = the true position
    np.testing.assert_allclose(est["raw_length"] + f / model.cable_stiffness, x, atol=1e-12)
    # the velocity is that of Eq. 18 without the stretch (module docstring): ẋ − Ḟ/k_c
    late = t > 1.5
    v_want = acc * t - 3.0 * np.cos(t) / model.cable_stiffness
    err = np.max(np.abs(est["velocity"][late] - v_want[late]))
    # forward Euler delays the estimate by ≈ 1.5 ticks: error ≈ 1.5·A·dt = 6e-6 m/s; a
    # first-order filtered difference of 20 ms would lag by A·20 ms = 8e-5 m/s
    assert err < 2.0 * acc * dt


@pytest.fixture(scope="module")
def contraction_log():
    setup = ExperimentSetup()
    r = run_contraction(setup, "improved")
    return setup, r


def test_estimate_from_plant_sensors(contraction_log):
    """On the imperfect plant (noisy, quantized KSF50 with its 0.1 % bow, encoder, the
    controller's model with its spring rate 5 % off — which Δl(ξ) does not depend on),
    the estimate from the logged sensor samples vs the true end position and velocity over
    the contraction: |length error| ≤ 0.3 mm (KSF50 bow ≤ 50 µm·(cos α + cos β), noise,
    pulley damping, the cable stretch from the reference instead of the true tension) and
    velocity RMS error ≤ 0.6 mm/s (≈ 3 % of the 22 mm/s peak; noise through the 8 Hz
    third-order filter ≈ 0.1 mm/s plus the lag of higher derivatives)."""
    setup, r = contraction_log
    log = r.log
    model = setup.identified_model("improved")
    est = estimate_series(model, EstimatorSettings(), setup.dt, log["meas_spring_deflection"],
                          log["meas_motor_angle"], log["ctrl_force_ref"])
    sel = log.t >= r.preroll_s
    ex = (est["length"] - log["x_end"])[sel]
    ev = (est["velocity"] - log["v_end"])[sel]
    assert np.max(np.abs(ex)) <= 3e-4
    assert np.sqrt(np.mean(ev**2)) <= 6e-4
    # without the cable stretch the length is short by T/k_c (≈ 1.2 mm at ≈ 37 N)
    ex0 = (est["raw_length"] - log["x_end"])[sel]
    assert np.mean(ex0) == pytest.approx(-np.mean(log["tension"][sel]) / 3e4, rel=0.1)


def test_bad_settings():
    with pytest.raises(ParameterError, match="velocity_bandwidth"):
        EstimatorSettings(velocity_bandwidth=0.0)
    setup = ExperimentSetup()
    model = ControllerModel.from_profile(setup.profile, setup.mechanism)
    with pytest.raises(ParameterError, match="velocity_bandwidth"):
        EstimatorSettings(velocity_bandwidth=90.0).params(model, 1e-3)
