"""Length and velocity of the virtual muscle from the sensors (Eq. 18) vs the true state."""

from __future__ import annotations

import math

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
    pulley damping, the cable stretch from the reference instead of the true tension) plus
    the KSF50 zero error's image |δ|·max(cos α + cos β), and velocity RMS error ≤ 0.6 mm/s
    (≈ 3 % of the 22 mm/s peak; noise through the 8 Hz third-order filter ≈ 0.1 mm/s plus
    the lag of higher derivatives).

    The twin's KSF50 reads δ + (1 + g)·(b − ξ) (docs/twin.md): no estimator knows the
    drawn plant's zero error δ, so Eq. 18 evaluates Δl at ξ − δ and the length is biased
    by Δl(ξ − δ) − Δl(ξ) ≈ δ·(cos α + cos β) (dΔl/dξ = −(cos α + cos β), ≈ 1.7–1.8 here:
    ≈ 0.33 mm for the drawn δ = 0.19 mm). With δ = 0 the old 0.3 mm holds (measured
    0.14 mm), and it holds here for the error less that bias (measured 0.13 mm)."""
    setup, r = contraction_log
    log = r.log
    model = setup.identified_model("improved")
    est = estimate_series(model, EstimatorSettings(), setup.dt, log["meas_spring_deflection"],
                          log["meas_motor_angle"], log["ctrl_force_ref"])
    sel = log.t >= r.preroll_s
    ex = (est["length"] - log["x_end"])[sel]
    ev = (est["velocity"] - log["v_end"])[sel]
    # the KSF50 zero error of the true (drawn) plant and its image in Δl(ξ)
    delta = setup.plant().profile.path.sensor_offset
    mech = setup.mechanism
    xi = log["xi"][sel]
    bias = np.asarray(mech.extension(xi - delta)) - np.asarray(mech.extension(xi))
    cos_sum = np.asarray(mech.cos_alpha(xi)) + np.asarray(mech.cos_beta(xi))
    assert np.max(np.abs(bias)) <= abs(delta) * np.max(cos_sum) + 1e-12
    assert np.max(np.abs(ex)) <= 3e-4 + abs(delta) * np.max(cos_sum)
    assert np.max(np.abs(ex - bias)) <= 3e-4  # all else as good as with a zeroed KSF50
    assert np.sqrt(np.mean(ev**2)) <= 6e-4
    # without the cable stretch the length is short by T/k_c (≈ 1.2 mm at ≈ 37 N), plus
    # the zero error's bias
    ex0 = (est["raw_length"] - log["x_end"])[sel]
    assert np.mean(ex0 - bias) == pytest.approx(-np.mean(log["tension"][sel]) / 3e4, rel=0.1)


def test_bad_settings():
    with pytest.raises(ParameterError, match="velocity_bandwidth"):
        EstimatorSettings(velocity_bandwidth=0.0)
    setup = ExperimentSetup()
    model = ControllerModel.from_profile(setup.profile, setup.mechanism)
    with pytest.raises(ParameterError, match="velocity_bandwidth"):
        EstimatorSettings(velocity_bandwidth=90.0).params(model, 1e-3)


def _stuck_pulley_motion(model, dt, n):
    """Noise-free sensors of a stuck pulley (ξ fixed) with a moving end: the end
    x_e(t) = x0 + v0·t + ½·A·t² and the motor θ_m(t) quadratic too, so the tension
    T = k_c·(x_e − r·θ_m/k_gear − Δl(ξ0)) changes while the KSF50 reads a constant; the
    current from the motor equation (Eq. 17, 23) with the model's own constants."""
    mech = model.mechanism
    t = np.arange(n) * dt
    xi0 = float(mech.xi_from_tension(20.0))
    rn = model.wheel_radius / model.gear_ratio
    x0, v0, acc = 0.01, -0.004, 0.002
    x = x0 + v0 * t + 0.5 * acc * t**2
    # the motor follows the end but not quite: T = 20 N + 30 N/s·t − 15 N/s²·t²
    tension = 20.0 + 30.0 * t - 15.0 * t**2
    dl0 = float(mech.extension(xi0))
    theta = (x - dl0 - tension / model.cable_stiffness) / rn
    om = np.gradient(theta, dt, edge_order=2)
    al = np.gradient(om, dt, edge_order=2)
    z = om / model.motor_friction_speed
    sg = z / np.sqrt(1.0 + z * z)
    tau_l = tension * rn
    g = 1.0 / model.gear_efficiency - 1.0
    cur = (tau_l * (1.0 - g * sg) - model.motor_viscous * om - model.motor_coulomb * sg
           - model.inertia * al) / model.torque_constant
    defl = np.full(n, mech.b - xi0)
    return t, x, acc * t + v0, tension, defl, theta, cur


def test_end_observer_sees_a_stuck_pulley_through_the_current():
    """Closed-form check of the current path: noise-free sensors of a stuck pulley whose
    end moves (the case Eq. 18 cannot see: the KSF50 is constant). The disturbance
    observer inverts the motor equation exactly for a quadratic θ_m (its second
    difference is exact), and the Kalman filter's lag-aware measurement row is exact for
    a constant-acceleration end, so after the transient (≫ the filter's ≈ 0.2 s time
    scale) the end position is recovered to 10 nm (measured 0.4 nm: round-off and the
    decayed transient; 0.3 mN of cable stretch) and the velocity to 1 µm/s (measured
    5 nm/s) — through a motor speed reversal (θ̇_m from −167 to +233 rad/s). The lagged
    current tension matches T(t − 2τ_q − dt) to 0.05 N (measured 0.013 N: Q is not a
    pure delay, its second-order term × T̈ = 30 N/s²). Eq. 18 on the same sensors misses
    the end motion entirely (it sees only θ_m)."""
    from nseca.emulation.end_observer import EndObserverSettings, observe_series

    setup = ExperimentSetup()
    model = ControllerModel.from_profile(setup.profile, setup.mechanism)
    dt = 1e-3
    t, x, v, tension, defl, theta, cur = _stuck_pulley_motion(model, dt, 4001)
    st = EndObserverSettings(bias_time=0.0)
    o = observe_series(model, st, dt, defl, theta, cur, float(tension[0]))
    late = t > 2.5
    assert np.max(np.abs(o["position"][late] - x[late])) < 1e-8
    assert np.max(np.abs(o["velocity"][late] - v[late])) < 1e-6
    # the current-path tension lags by Q (2τ_q) and one tick: compare with T(t − 2τ − dt)
    lag = 2 * st.dob_time + dt
    want = np.interp(t - lag, t, tension)
    assert np.max(np.abs(o["current_tension"][late] - want[late])) < 0.05
    # Eq. 18 alone: the length moves only with θ_m, off by the tension change / k_c
    eq18 = estimate_series(model, EstimatorSettings(), dt, defl, theta, np.zeros_like(t))
    miss = np.max(np.abs(eq18["raw_length"] - x))
    assert miss > 0.5 * (tension.max() - tension.min()) / model.cable_stiffness


def test_end_observer_velocity_measurement_lags_only_by_its_filters():
    """Step 2b on the same constructed motion, told the rendered force (the true tension):
    the measurement ṁ + Ṫ/k_c is v_e exactly in continuous time (Eq. 18 differentiated),
    so what is left is its filters' lag — the force's rate is taken one sample late and at
    the middle of its difference (1.5·dt) and through the first-order ``rate_time``, the
    tracking filter on m delays by ≈ 1.5 ticks (forward Euler) — times the rates'
    derivatives: |T̈|/k_c·(τ_r + 1.5·dt) + 1.5·dt·|m̈| (11 µm/s here; measured 5.5 µm/s,
    the Kalman gain weights it below 1). Without the rate filter the bound shrinks and so
    does the error (measured 3.0 µm/s)."""
    from nseca.emulation.end_observer import EndObserverSettings, observe_series

    setup = ExperimentSetup()
    model = ControllerModel.from_profile(setup.profile, setup.mechanism)
    dt = 1e-3
    t, x, v, tension, defl, theta, cur = _stuck_pulley_motion(model, dt, 4001)
    late = t > 2.5
    t_dd = 30.0  # |T̈| [N/s²] of the constructed tension
    m_dd = 0.002 + t_dd / model.cable_stiffness  # |m̈| = |A − T̈/k_c| [m/s²]
    errors = []
    for rate_time in (0.005, 0.0):
        st = EndObserverSettings(bias_time=0.0, rate_time=rate_time)
        o = observe_series(model, st, dt, defl, theta, cur, float(tension[0]),
                           force=tension)
        bound = t_dd / model.cable_stiffness * (rate_time + 1.5 * dt) + 1.5 * dt * m_dd
        err = float(np.max(np.abs(o["velocity"][late] - v[late])))
        assert err < bound
        assert np.max(np.abs(o["position"][late] - x[late])) < 1e-6
        errors.append(err)
    assert errors[1] < errors[0]
    with pytest.raises(ParameterError, match="force"):
        observe_series(model, EndObserverSettings(), dt, defl, theta, cur, 0.0,
                       force=tension[:-1])


def test_end_observer_bad_settings():
    from nseca.emulation.end_observer import EndObserverSettings, observe_series

    with pytest.raises(ParameterError, match="dob_time"):
        EndObserverSettings(dob_time=0.0)
    with pytest.raises(ParameterError, match="jerk_density"):
        EndObserverSettings(jerk_density=-1.0)
    with pytest.raises(ParameterError, match="fusion_time"):
        EndObserverSettings(fusion_time=math.nan)
    with pytest.raises(ParameterError, match="velocity_noise"):
        EndObserverSettings(velocity_noise=-1e-3)
    with pytest.raises(ParameterError, match="velocity_bandwidth"):
        EndObserverSettings(velocity_bandwidth=100.0).params(
            ControllerModel.from_profile(ExperimentSetup().profile,
                                         ExperimentSetup().mechanism), 1e-3)
    setup = ExperimentSetup()
    model = ControllerModel.from_profile(setup.profile, setup.mechanism)
    with pytest.raises(ParameterError, match="spring_deflection"):
        observe_series(model, EndObserverSettings(), 1e-3, np.zeros(3), np.zeros(4),
                       np.zeros(3), 0.0)
